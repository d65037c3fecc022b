//! The transported object: a homogeneous-looking cuboid resting flat on the tray.
//!
//! Frames: {T} is the tray surface frame (origin on the tray's top surface, z_T the
//! outward surface normal). {O} is the object frame of the paper (Fig. 2): origin at the
//! object's centre of mass, axes along the cuboid's edges, z_O = z_T because the object
//! rests flat on its bottom face. The robot's "object frame" (whose Jacobian feeds
//! [`CombinedDynamics`](super::CombinedDynamics)) must be this {O}, i.e. placed at
//! [`Cuboid::pose_on_tray`] relative to {T}.

use nalgebra::{Isometry3, Matrix3, Matrix6, Translation3, UnitQuaternion, Vector3};

use super::ObjectError;

/// Number of contact points n_c: the four vertices of the bottom face (paper, sec. II.A).
pub const NUM_CONTACTS: usize = 4;

/// A cuboid object on the tray: size, mass, inertia, friction and where it sits.
///
/// All quantities SI (m, kg, kg m^2). The inertia is about the centre of mass, in {O}.
/// Constructed values are validated; the struct is `Copy` and holds no heap data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cuboid {
    size: Vector3<f64>,
    mass: f64,
    inertia: Matrix3<f64>,
    friction_coefficient: f64,
    pose_on_tray: Isometry3<f64>,
}

impl Cuboid {
    /// The paper's object: 60 x 60 x 70 mm, 0.236 kg, I_o = diag(4.5375e-5) kg m^2, mu = 0.2,
    /// centred on the tray.
    pub fn paper() -> Self {
        Self::new(
            Vector3::new(0.060, 0.060, 0.070),
            0.236,
            Matrix3::from_diagonal_element(4.5375e-5),
            0.2,
        )
        .expect("the paper's object data are valid")
    }

    /// A cuboid with edge lengths `size` (x_O, y_O, z_O; m), `mass` (kg), `inertia` about
    /// its centre of mass in {O} (kg m^2) and Coulomb friction coefficient `mu` against the
    /// tray, centred on the tray (origin of {O} at height size.z / 2 above the origin of {T}).
    ///
    /// Errors when a size, the mass or mu is not finite and positive, or the inertia is not
    /// symmetric positive definite with principal moments satisfying the triangle inequality.
    pub fn new(
        size: Vector3<f64>,
        mass: f64,
        inertia: Matrix3<f64>,
        mu: f64,
    ) -> Result<Self, ObjectError> {
        for (value, what) in size.iter().zip([
            "cuboid size along x",
            "cuboid size along y",
            "cuboid size along z",
        ]) {
            positive(*value, what)?;
        }
        positive(mass, "cuboid mass")?;
        positive(mu, "friction coefficient mu")?;
        check_inertia(&inertia, "cuboid inertia about its centre of mass")?;
        Ok(Self {
            size,
            mass,
            inertia,
            friction_coefficient: mu,
            pose_on_tray: Isometry3::from_parts(
                Translation3::new(0.0, 0.0, 0.5 * size.z),
                UnitQuaternion::identity(),
            ),
        })
    }

    /// The inertia of a solid homogeneous cuboid of this size and mass about its centre:
    /// diag(b^2 + c^2, a^2 + c^2, a^2 + b^2) m / 12. A convenience for objects other than
    /// the paper's (which is hollow and has a smaller inertia).
    pub fn solid_inertia(size: &Vector3<f64>, mass: f64) -> Matrix3<f64> {
        let s2 = size.component_mul(size);
        Matrix3::from_diagonal(&Vector3::new(s2.y + s2.z, s2.x + s2.z, s2.x + s2.y)) * (mass / 12.0)
    }

    /// The same object placed with its bottom-face centre at (x, y) on the tray surface
    /// (m, in {T}) and turned by `yaw` (rad) about the tray normal z_T.
    ///
    /// Errors when a value is not finite. Whether the object still lies inside the tray's
    /// outline is the caller's business (the tray's size is not part of this model).
    pub fn placed_at(mut self, x: f64, y: f64, yaw: f64) -> Result<Self, ObjectError> {
        if !(x.is_finite() && y.is_finite() && yaw.is_finite()) {
            return Err(ObjectError::NotFinite {
                what: "object placement (x, y, yaw) on the tray",
            });
        }
        self.pose_on_tray = Isometry3::from_parts(
            Translation3::new(x, y, 0.5 * self.size.z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        );
        Ok(self)
    }

    /// Edge lengths along x_O, y_O, z_O (m).
    pub fn size(&self) -> Vector3<f64> {
        self.size
    }

    /// Mass m_o (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Inertia I_o about the centre of mass, in {O} (kg m^2).
    pub fn inertia(&self) -> Matrix3<f64> {
        self.inertia
    }

    /// Coulomb friction coefficient mu between object and tray.
    pub fn friction_coefficient(&self) -> f64 {
        self.friction_coefficient
    }

    /// Pose of {O} in {T} (tray surface frame): ^T T_O, maps {O} coordinates to {T}.
    pub fn pose_on_tray(&self) -> Isometry3<f64> {
        self.pose_on_tray
    }

    /// The n_c = 4 bottom vertices p_{o,c_i} in {O} (m), counter-clockwise seen from
    /// above starting at (+x, +y): (+,+), (-,+), (-,-), (+,-), all at z = -size.z / 2.
    pub fn contact_points(&self) -> [Vector3<f64>; NUM_CONTACTS] {
        let h = 0.5 * self.size;
        [
            Vector3::new(h.x, h.y, -h.z),
            Vector3::new(-h.x, h.y, -h.z),
            Vector3::new(-h.x, -h.y, -h.z),
            Vector3::new(h.x, -h.y, -h.z),
        ]
    }

    /// Body-frame mass/inertia matrix M_o = diag(m_o I_3, I_o) of eq. (2), 6 x 6, for the
    /// twist ordering (linear; angular) in {O} about the centre of mass. Constant.
    pub fn mass_matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::from_diagonal_element(self.mass));
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.inertia);
        m
    }
}

/// Errors unless `value` is finite and > 0.
pub(crate) fn positive(value: f64, what: &'static str) -> Result<(), ObjectError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ObjectError::NotPositive { what, value })
    }
}

/// Errors unless `inertia` is finite, symmetric, positive definite, and its principal
/// moments satisfy the triangle inequality (I_1 <= I_2 + I_3 and permutations).
pub(crate) fn check_inertia(inertia: &Matrix3<f64>, what: &'static str) -> Result<(), ObjectError> {
    if inertia.iter().any(|v| !v.is_finite()) {
        return Err(ObjectError::NotFinite { what });
    }
    let scale = inertia.amax().max(f64::MIN_POSITIVE);
    if (inertia - inertia.transpose()).amax() > 1e-9 * scale {
        return Err(ObjectError::BadInertia {
            what,
            reason: "not symmetric",
        });
    }
    let eig = inertia.symmetric_eigenvalues();
    if eig.iter().any(|&l| l <= 0.0) {
        return Err(ObjectError::BadInertia {
            what,
            reason: "not positive definite",
        });
    }
    let sum = eig.sum();
    if eig.iter().any(|&l| l > sum - l + 1e-12 * scale) {
        return Err(ObjectError::BadInertia {
            what,
            reason: "principal moments violate the triangle inequality",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_object_has_paper_data() {
        let c = Cuboid::paper();
        assert_relative_eq!(c.size(), Vector3::new(0.06, 0.06, 0.07));
        assert_eq!(c.mass(), 0.236);
        assert_eq!(c.friction_coefficient(), 0.2);
        assert_relative_eq!(c.inertia(), Matrix3::from_diagonal_element(4.5375e-5));
        // The bottom face lies on the tray surface: contact points at z_T = 0.
        for p in c.contact_points() {
            assert_relative_eq!((c.pose_on_tray() * nalgebra::Point3::from(p)).z, 0.0);
        }
    }

    #[test]
    fn bad_data_is_rejected_with_the_culprit_named() {
        let i = Matrix3::from_diagonal_element(1e-4);
        let e = Cuboid::new(Vector3::new(0.1, -0.1, 0.1), 1.0, i, 0.2).unwrap_err();
        assert!(e.to_string().contains("size along y"), "{e}");
        assert!(Cuboid::new(Vector3::repeat(0.1), 0.0, i, 0.2).is_err());
        assert!(Cuboid::new(Vector3::repeat(0.1), 1.0, i, f64::NAN).is_err());
        let e = Cuboid::new(Vector3::repeat(0.1), 1.0, -i, 0.2).unwrap_err();
        assert!(e.to_string().contains("positive definite"), "{e}");
        let lopsided = Matrix3::from_diagonal(&Vector3::new(1.0, 0.1, 0.1));
        let e = Cuboid::new(Vector3::repeat(0.1), 1.0, lopsided, 0.2).unwrap_err();
        assert!(e.to_string().contains("triangle"), "{e}");
        let mut asym = i;
        asym[(0, 1)] = 1e-5;
        assert!(Cuboid::new(Vector3::repeat(0.1), 1.0, asym, 0.2).is_err());
    }

    #[test]
    fn placement_moves_and_turns_the_object_on_the_surface() {
        let c = Cuboid::paper().placed_at(0.1, -0.05, 0.3).unwrap();
        let t = c.pose_on_tray();
        assert_relative_eq!(t.translation.vector, Vector3::new(0.1, -0.05, 0.035));
        assert_relative_eq!(t.rotation.angle(), 0.3, epsilon = 1e-12);
        assert!(Cuboid::paper().placed_at(f64::INFINITY, 0.0, 0.0).is_err());
    }

    #[test]
    fn solid_inertia_matches_the_textbook_formula() {
        let i = Cuboid::solid_inertia(&Vector3::new(1.0, 2.0, 3.0), 12.0);
        assert_relative_eq!(i, Matrix3::from_diagonal(&Vector3::new(13.0, 10.0, 5.0)));
        let m = Cuboid::paper().mass_matrix();
        assert_relative_eq!(m[(2, 2)], 0.236);
        assert_relative_eq!(m[(5, 5)], 4.5375e-5);
        assert_eq!(m[(0, 3)], 0.0);
    }
}
