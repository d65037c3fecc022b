//! Lambda from a measured F/T wrench: remove the tray's own dynamics, move to {O}.
//!
//! Setup: a six-axis force/torque sensor with frame {S} sits between the robot's flange
//! and the tray. Convention of [`FtMeasurement`]: the wrench the flange side exerts on the
//! tray side, force and moment (about the origin of {S}) both in {S}, as most sensors
//! report it (a resting tray of weight W then reads f_z = +W in a z-up sensor frame). A
//! sensor that reports the opposite (the wrench on the flange) is handled by negating
//! both force and moment before calling.
//!
//! The tray is a rigid body of mass m_t, centre of mass c (in {S}) and inertia I_t (about
//! c, in {S}). With everything in {S} (omega, alpha its angular velocity and acceleration,
//! a the acceleration of the origin of {S}, g_s the gravity), its Newton-Euler equations
//! with the object's reaction -F_o give
//!
//! ```text
//!   R_SO f_o = f_s + m_t (g_s - a_c),                  a_c = a + alpha x c + omega x (omega x c),
//!   R_SO tau_o + p_SO x (R_SO f_o) = tau_s + c x m_t (g_s - a_c) - I_t alpha - omega x I_t omega,
//! ```
//!
//! where ^S T_O = (R_SO, p_SO) is the pose of {O} in {S}. This gives the object body wrench
//! F_o = (f_o, tau_o) in {O} about its origin, and Lambda = (G F-hat_c)^+ F_o.

use nalgebra::{Isometry3, Matrix3, SVector, Vector3, Vector6};

use super::cuboid::{check_inertia, positive};
use super::{ContactModel, ObjectError};

/// One F/T reading: the wrench flange -> tray, in {S} about the origin of {S}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtMeasurement {
    /// Force (N) in {S}.
    pub force: Vector3<f64>,
    /// Moment (N m) about the origin of {S}, in {S}.
    pub torque: Vector3<f64>,
}

/// The tray's rigid-body inertia, as seen from the sensor frame {S}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrayInertia {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl TrayInertia {
    /// A tray of `mass` (kg) with centre of mass `com` (m, in {S}) and inertia `inertia`
    /// about the centre of mass (kg m^2, in {S}).
    ///
    /// Errors when the mass is not finite and positive, `com` is not finite, or the inertia
    /// is not a physical (SPD, triangle-inequality) inertia.
    pub fn new(mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Result<Self, ObjectError> {
        positive(mass, "tray mass")?;
        if com.iter().any(|v| !v.is_finite()) {
            return Err(ObjectError::NotFinite {
                what: "tray centre of mass",
            });
        }
        check_inertia(&inertia, "tray inertia about its centre of mass")?;
        Ok(Self { mass, com, inertia })
    }

    /// Mass m_t (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Centre of mass c in {S} (m).
    pub fn com(&self) -> Vector3<f64> {
        self.com
    }

    /// Inertia about the centre of mass, in {S} (kg m^2).
    pub fn inertia(&self) -> Matrix3<f64> {
        self.inertia
    }
}

/// The motion of the sensor frame {S} (rigidly attached to the tray), all in world {W}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrayMotion {
    /// ^W R_S (world from sensor).
    pub rotation: Matrix3<f64>,
    /// Angular velocity of the tray in world (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// Angular acceleration of the tray in world (rad/s^2).
    pub angular_acceleration: Vector3<f64>,
    /// Classical acceleration of the origin of {S} in world (m/s^2), gravity not included.
    pub linear_acceleration: Vector3<f64>,
}

/// The object body wrench F_o (in {O}: force N, moment about the origin of {O} N m) from an
/// F/T reading, after removing the tray's own dynamics (see the module docs).
///
/// `object_in_sensor` is ^S T_O, `gravity` the gravity vector in world (m/s^2).
pub fn measured_object_wrench(
    measurement: &FtMeasurement,
    tray: &TrayInertia,
    motion: &TrayMotion,
    object_in_sensor: &Isometry3<f64>,
    gravity: &Vector3<f64>,
) -> Vector6<f64> {
    let rt = motion.rotation.transpose();
    let w = rt * motion.angular_velocity;
    let alpha = rt * motion.angular_acceleration;
    let a = rt * motion.linear_acceleration;
    let g = rt * gravity;
    let c = tray.com;
    let a_c = a + alpha.cross(&c) + w.cross(&w.cross(&c));
    let net = tray.mass * (g - a_c);
    let force_s = measurement.force + net;
    let moment_s =
        measurement.torque + c.cross(&net) - tray.inertia * alpha - w.cross(&(tray.inertia * w));
    let r_so = object_in_sensor.rotation.to_rotation_matrix();
    let p_so = object_in_sensor.translation.vector;
    let f_o = r_so.transpose() * force_s;
    let tau_o = r_so.transpose() * (moment_s - p_so.cross(&force_s));
    Vector6::new(f_o.x, f_o.y, f_o.z, tau_o.x, tau_o.y, tau_o.z)
}

impl<const K: usize, const NL: usize> ContactModel<K, NL> {
    /// Lambda fed back to the MPC from an F/T reading: (G F-hat_c)^+ F_o with F_o from
    /// [`measured_object_wrench`]. Allocation-free.
    pub fn lambda_from_measurement(
        &self,
        measurement: &FtMeasurement,
        tray: &TrayInertia,
        motion: &TrayMotion,
        object_in_sensor: &Isometry3<f64>,
        gravity: &Vector3<f64>,
    ) -> SVector<f64, NL> {
        self.lambda_from_wrench(&measured_object_wrench(
            measurement,
            tray,
            motion,
            object_in_sensor,
            gravity,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Rotation3, Translation3, UnitQuaternion};

    /// A tray at rest, rotated and offset: the sensor carries tray + object weight, and
    /// what is left for the object is exactly its weight, expressed in {O}.
    #[test]
    fn resting_tray_leaves_the_object_weight() {
        let tray = TrayInertia::new(
            0.8,
            Vector3::new(0.01, -0.02, 0.015),
            Matrix3::from_diagonal(&Vector3::new(2e-3, 3e-3, 4e-3)),
        )
        .unwrap();
        let r_ws = Rotation3::from_euler_angles(0.1, -0.2, 0.5);
        let q_so = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3);
        let pose = Isometry3::from_parts(Translation3::new(0.05, 0.02, 0.06), q_so);
        let g = Vector3::new(0.0, 0.0, -9.81);
        let (m_o, g_s) = (0.236, r_ws.inverse() * g);
        let p = pose.translation.vector;
        let meas = FtMeasurement {
            force: -(tray.mass() + m_o) * g_s,
            torque: -(tray.com().cross(&(tray.mass() * g_s)) + p.cross(&(m_o * g_s))),
        };
        let motion = TrayMotion {
            rotation: r_ws.into_inner(),
            angular_velocity: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
            linear_acceleration: Vector3::zeros(),
        };
        let f = measured_object_wrench(&meas, &tray, &motion, &pose, &g);
        let expected = -m_o * (q_so.inverse() * g_s);
        assert_relative_eq!(f.fixed_rows::<3>(0).into_owned(), expected, epsilon = 1e-12);
        assert_relative_eq!(
            f.fixed_rows::<3>(3).into_owned(),
            Vector3::zeros(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn bad_tray_data_is_rejected() {
        assert!(TrayInertia::new(0.0, Vector3::zeros(), Matrix3::identity()).is_err());
        assert!(TrayInertia::new(1.0, Vector3::repeat(f64::NAN), Matrix3::identity()).is_err());
        assert!(TrayInertia::new(1.0, Vector3::zeros(), -Matrix3::identity()).is_err());
    }
}
