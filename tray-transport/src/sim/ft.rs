//! The simulated six-axis F/T sensor between flange and tray.
//!
//! From the plant's motion (q, q-dot, q-ddot) and the wrench F_o the tray exerts on the
//! object, the reading is what a sensor frame {S} carrying the tray measures (the inverse of
//! the object module's [`measured_object_wrench`](crate::object::measured_object_wrench)):
//!
//! ```text
//! f_s   = R_SO f_o - m_t (g_s - a_c)
//! tau_s = R_SO tau_o + p_SO x (R_SO f_o) - c x m_t (g_s - a_c) + I_t alpha + omega x I_t omega
//! ```
//!
//! plus optional zero-mean Gaussian noise (seeded, reproducible). The controller turns the
//! reading back into Lambda with the object module (tray dynamics removed, (G F-hat)^+).

use nalgebra::{Isometry3, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::controller::system::{JointVector, TraySystem, NQ};
use crate::object::{FtMeasurement, ObjectError, TrayInertia, TrayMotion};
use crate::robot::{ChainError, FrameId, Workspace, IIWA14_FT_SENSOR_FRAME};

/// Standard deviations of the sensor noise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WrenchNoise {
    /// Per force component (N). Default 0.
    pub force_std: f64,
    /// Per moment component (N m). Default 0.
    pub torque_std: f64,
}

/// The sensor: its frame, the tray it carries, the object's pose in it, the noise source.
#[derive(Debug, Clone)]
pub struct FtSensor {
    frame: FrameId,
    tray: TrayInertia,
    object_in_sensor: Isometry3<f64>,
    noise: WrenchNoise,
    rng: ChaCha8Rng,
}

/// Why the sensor model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SensorError {
    /// The sensor frame is missing from the robot model.
    #[error("F/T sensor frame: {0}")]
    Chain(#[from] ChainError),
    /// The tray inertia from the URDF is not physical.
    #[error("tray inertia behind the F/T sensor: {0}")]
    Object(#[from] ObjectError),
}

impl FtSensor {
    /// The sensor of the shipped model (frame `ft_sensor`, tray inertia from the URDF) for
    /// `system`'s object, with `noise` drawn from a ChaCha8 stream seeded by `seed`.
    pub fn new(system: &TraySystem, noise: WrenchNoise, seed: u64) -> Result<Self, SensorError> {
        let chain = system.chain();
        let frame = chain.frame_id(IIWA14_FT_SENSOR_FRAME)?;
        let rb = chain.rigid_subtree_inertia(frame);
        let tray = TrayInertia::new(rb.mass, rb.com, rb.inertia)?;
        let mut ws = system.workspace();
        let q = JointVector::zeros();
        let w_s = chain.frame_placement(&mut ws, &q, frame, &Isometry3::identity());
        let w_o = system.object_pose(&mut ws, &q);
        Ok(Self {
            frame,
            tray,
            object_in_sensor: w_s.inverse() * w_o,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// The tray inertia the sensor carries.
    pub fn tray(&self) -> &TrayInertia {
        &self.tray
    }

    /// ^S T_O, the object's pose in the sensor frame.
    pub fn object_in_sensor(&self) -> &Isometry3<f64> {
        &self.object_in_sensor
    }

    /// The sensor frame's motion at `(q, q-dot, q-ddot)`, world axes.
    pub fn motion(
        &self,
        system: &TraySystem,
        ws: &mut Workspace<NQ>,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
    ) -> TrayMotion {
        let fk = system
            .chain()
            .frame_kinematics(ws, q, qd, self.frame, &Isometry3::identity());
        let acc = fk.jacobian * qdd + fk.acceleration_bias;
        TrayMotion {
            rotation: fk.placement.rotation.to_rotation_matrix().into_inner(),
            angular_velocity: fk.velocity.fixed_rows::<3>(3).into_owned(),
            angular_acceleration: acc.fixed_rows::<3>(3).into_owned(),
            linear_acceleration: acc.fixed_rows::<3>(0).into_owned(),
        }
    }

    /// The reading for tray motion `motion` and object wrench `object_wrench` (in {O}),
    /// gravity `gravity` (world), with noise.
    pub fn read(
        &mut self,
        motion: &TrayMotion,
        object_wrench: &Vector6<f64>,
        gravity: &Vector3<f64>,
    ) -> FtMeasurement {
        let rt = motion.rotation.transpose();
        let w = rt * motion.angular_velocity;
        let alpha = rt * motion.angular_acceleration;
        let a = rt * motion.linear_acceleration;
        let g = rt * gravity;
        let c = self.tray.com();
        let inertia = self.tray.inertia();
        let a_c = a + alpha.cross(&c) + w.cross(&w.cross(&c));
        let net = self.tray.mass() * (g - a_c);
        let r_so = self.object_in_sensor.rotation.to_rotation_matrix();
        let p_so = self.object_in_sensor.translation.vector;
        let f_o = Vector3::new(object_wrench[0], object_wrench[1], object_wrench[2]);
        let tau_o = Vector3::new(object_wrench[3], object_wrench[4], object_wrench[5]);
        let force_s = r_so * f_o;
        let moment_s = r_so * tau_o + p_so.cross(&force_s);
        let mut force = force_s - net;
        let mut torque = moment_s - c.cross(&net) + inertia * alpha + w.cross(&(inertia * w));
        if self.noise.force_std > 0.0 || self.noise.torque_std > 0.0 {
            for i in 0..3 {
                force[i] += self.noise.force_std * self.standard_normal();
                torque[i] += self.noise.torque_std * self.standard_normal();
            }
        }
        FtMeasurement { force, torque }
    }

    /// One standard normal draw (Box-Muller).
    fn standard_normal(&mut self) -> f64 {
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::object::{measured_object_wrench, Cuboid};

    /// Reading then removing the tray dynamics gives back the object wrench.
    #[test]
    fn reading_inverts_the_object_modules_compensation() {
        let sys = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let mut sensor = FtSensor::new(&sys, WrenchNoise::default(), 1).unwrap();
        let mut ws = sys.workspace();
        let q = JointVector::from_column_slice(&crate::ik::START_CONFIGURATION);
        let qd = JointVector::from_fn(|i, _| 0.3 * (i as f64).sin());
        let qdd = JointVector::from_fn(|i, _| 2.0 * (i as f64).cos());
        let motion = sensor.motion(&sys, &mut ws, &q, &qd, &qdd);
        let f_o = Vector6::new(0.1, -0.2, 2.3, 0.01, -0.02, 0.003);
        let m = sensor.read(&motion, &f_o, &sys.gravity());
        let back = measured_object_wrench(
            &m,
            sensor.tray(),
            &motion,
            sensor.object_in_sensor(),
            &sys.gravity(),
        );
        assert!((back - f_o).norm() < 1e-10, "{back:?}");
        // A resting tray with nothing on it reads its own weight upwards in a level frame.
        let rest = sensor.motion(
            &sys,
            &mut ws,
            &q,
            &JointVector::zeros(),
            &JointVector::zeros(),
        );
        let m = sensor.read(&rest, &Vector6::zeros(), &sys.gravity());
        let up = rest.rotation * m.force;
        assert!((up.z - sensor.tray().mass() * 9.81).abs() < 1e-9);
    }
}
