//! Contacts at the bottom vertices, polyhedral friction cones, F-hat_c (eq. 4), the grasp
//! matrix G and the minimum-norm map (G F-hat_c)^+ of eq. (7).
//!
//! All contact quantities are expressed in the object frame {O} (origin at the centre of
//! mass, z_O the tray normal; see [`cuboid`](super::cuboid)). A contact force f_{c_i} is the
//! force the tray exerts on the object at vertex p_{o,c_i}; the object body wrench
//! F_o = (f_o, tau_o) is their resultant about the origin of {O}: F_o = G F_c.
//!
//! Sizes are const generics: `K` edges per cone and `NL = 4 K` entries of Lambda. Stable
//! Rust cannot write `4 * K` as a matrix dimension, so both are parameters and `NL == 4 K`
//! is checked at compile time (a post-monomorphisation `const` assertion). This keeps
//! every matrix on the stack with its size in the type: the MPC's state has the Lambda
//! block at a size fixed by its `#[ocp]` model anyway, and the hot path (Lambda from a
//! wrench, forces from Lambda) is a fixed-size mat-vec with no heap and no size checks.

use nalgebra::{Cholesky, Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

use super::cuboid::{positive, NUM_CONTACTS};
use super::{Cuboid, ObjectError};

/// Length 3 n_c of the stacked contact-force vector F_c.
pub const NUM_FORCE_COMPONENTS: usize = 3 * NUM_CONTACTS;

/// The contact model with the paper's k = 4 edges per cone (Lambda in R^16).
pub type PaperContactModel = ContactModel<4, 16>;

/// The contact model with k = 8 edges per cone (Lambda in R^32).
pub type ContactModel8 = ContactModel<8, 32>;

/// Contacts at the n_c = 4 bottom vertices with K-edge inscribed friction pyramids.
///
/// Holds, all in {O} and computed once at construction (no heap): the contact points, the
/// edge matrix F-hat_c (12 x NL, eq. 4), the grasp matrix G (6 x 12), their product
/// G F-hat_c (6 x NL) and its Moore-Penrose inverse (NL x 6). Lambda is ordered as in
/// eq. (3): (lambda_{c_1,1}, ..., lambda_{c_1,K}, lambda_{c_2,1}, ...).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactModel<const K: usize, const NL: usize> {
    points: [Vector3<f64>; NUM_CONTACTS],
    mu: f64,
    edges: SMatrix<f64, NUM_FORCE_COMPONENTS, NL>,
    grasp: SMatrix<f64, 6, NUM_FORCE_COMPONENTS>,
    grasp_edges: SMatrix<f64, 6, NL>,
    grasp_edges_pinv: SMatrix<f64, NL, 6>,
}

impl<const K: usize, const NL: usize> ContactModel<K, NL> {
    const SIZES_OK: () = assert!(
        K >= 3 && NL == NUM_CONTACTS * K,
        "ContactModel<K, NL> needs K >= 3 edges per cone and NL == 4 * K"
    );

    /// The contact model of `cuboid`: its bottom vertices and friction coefficient.
    pub fn new(cuboid: &Cuboid) -> Result<Self, ObjectError> {
        Self::from_points(cuboid.contact_points(), cuboid.friction_coefficient())
    }

    /// The contact model of another one's contact points and friction coefficient with `K`
    /// edges per pyramid (e.g. the eight-edge pyramids of the paper's four-edge model).
    pub fn like<const K2: usize, const NL2: usize>(other: &ContactModel<K2, NL2>) -> Self {
        Self::from_points(other.points, other.mu)
            // G F-hat has the rank of G whenever each pyramid's edges span R^3, as any K >= 3
            // edges on a circular cone do: the other model's points and mu passed the checks.
            .expect("a valid contact model's points and mu make a valid model with K edges")
    }

    /// A contact model for arbitrary contact points (in {O}, m) sharing the contact normal
    /// z_O and friction coefficient `mu`.
    ///
    /// Errors when mu is not finite and positive, a point is not finite, or the points do
    /// not let the cones span all six wrench directions (e.g. all collinear).
    pub fn from_points(points: [Vector3<f64>; NUM_CONTACTS], mu: f64) -> Result<Self, ObjectError> {
        #[allow(clippy::let_unit_value)]
        let () = Self::SIZES_OK;
        positive(mu, "friction coefficient mu")?;
        if points.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
            return Err(ObjectError::NotFinite {
                what: "contact points",
            });
        }
        let cone = friction_cone_edges::<K>(mu);
        let mut edges = SMatrix::<f64, NUM_FORCE_COMPONENTS, NL>::zeros();
        let mut grasp = SMatrix::<f64, 6, NUM_FORCE_COMPONENTS>::zeros();
        for (i, p) in points.iter().enumerate() {
            edges.fixed_view_mut::<3, K>(3 * i, K * i).copy_from(&cone);
            grasp
                .fixed_view_mut::<3, 3>(0, 3 * i)
                .copy_from(&Matrix3::identity());
            grasp
                .fixed_view_mut::<3, 3>(3, 3 * i)
                .copy_from(&p.cross_matrix());
        }
        let grasp_edges = grasp * edges;
        // Full row rank 6 => (G F)^+ = (G F)^T ((G F)(G F)^T)^-1, the minimum-norm right inverse.
        let gram: Matrix6<f64> = grasp_edges * grasp_edges.transpose();
        let chol = Cholesky::new(gram).ok_or(ObjectError::RankDeficientGrasp)?;
        // Reject near-singular Gram matrices too (relative to their largest diagonal).
        let l = chol.l();
        let dmax = (0..6).map(|i| l[(i, i)]).fold(0.0_f64, f64::max);
        let dmin = (0..6).map(|i| l[(i, i)]).fold(f64::INFINITY, f64::min);
        if dmin.is_nan() || dmin <= 1e-6 * dmax {
            return Err(ObjectError::RankDeficientGrasp);
        }
        let grasp_edges_pinv = chol.solve(&grasp_edges).transpose();
        Ok(Self {
            points,
            mu,
            edges,
            grasp,
            grasp_edges,
            grasp_edges_pinv,
        })
    }

    /// Contact points p_{o,c_i} in {O} (m).
    pub fn points(&self) -> &[Vector3<f64>; NUM_CONTACTS] {
        &self.points
    }

    /// Friction coefficient mu of the true (circular) cones.
    pub fn friction_coefficient(&self) -> f64 {
        self.mu
    }

    /// The lean angle alpha = min(atan mu, [`Self::tipping_angle`]): how far the
    /// gravito-inertial force may lean from the contact normal with the object kept in
    /// place and upright (by a force through the centre of mass, torsion aside).
    pub fn lean_angle(&self) -> f64 {
        self.mu.atan().min(self.tipping_angle())
    }

    /// The tipping angle: how far the gravito-inertial force on the object (through its
    /// centre of mass, the origin of {O}) may lean from the contact normal before it points
    /// outside the support polygon, the smallest over the polygon's edges of
    /// atan(distance of the centre's projection from the edge / its height above the
    /// contact plane). 0 when the centre is not above the polygon's interior. With the
    /// angle atan(mu) of the friction cones, min(atan mu, tipping angle) is the angle within
    /// which a force along the lean keeps the object upright and in place.
    pub fn tipping_angle(&self) -> f64 {
        let height = -self.points.iter().map(|p| p.z).sum::<f64>() / NUM_CONTACTS as f64;
        // The convex hull of the contact points' (x, y), counter-clockwise (monotone chain).
        let mut pts: Vec<(f64, f64)> = self.points.iter().map(|p| (p.x, p.y)).collect();
        pts.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
            (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
        };
        let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * pts.len());
        for pass in 0..2 {
            let start = hull.len();
            let ordered: Vec<(f64, f64)> = if pass == 0 {
                pts.clone()
            } else {
                pts.iter().rev().copied().collect()
            };
            for p in ordered {
                while hull.len() >= start + 2
                    && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
                {
                    hull.pop();
                }
                hull.push(p);
            }
            hull.pop();
        }
        if hull.len() < 3 || height <= 0.0 {
            return 0.0;
        }
        let mut distance = f64::INFINITY;
        for i in 0..hull.len() {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            // Signed distance of the origin inside the edge (counter-clockwise hull).
            distance = distance.min(cross(a, b, (0.0, 0.0)) / len);
        }
        distance.max(0.0).atan2(height)
    }

    /// F-hat_c of eq. (4): block diagonal, 12 x NL, column (K i + j) is the unit edge
    /// f-hat_{c_i, j} of contact i in {O}.
    pub fn friction_cone_edges(&self) -> &SMatrix<f64, NUM_FORCE_COMPONENTS, NL> {
        &self.edges
    }

    /// The grasp matrix G (6 x 12): F_o = G F_c, block i = [I_3; skew(p_{o,c_i})].
    pub fn grasp_matrix(&self) -> &SMatrix<f64, 6, NUM_FORCE_COMPONENTS> {
        &self.grasp
    }

    /// The product G F-hat_c (6 x NL): F_o = G F-hat_c Lambda.
    pub fn grasp_edges(&self) -> &SMatrix<f64, 6, NL> {
        &self.grasp_edges
    }

    /// The Moore-Penrose inverse (G F-hat_c)^+ (NL x 6) used in eq. (7): Lambda of minimum
    /// two-norm among all Lambda with G F-hat_c Lambda = F_o.
    pub fn grasp_edges_pinv(&self) -> &SMatrix<f64, NL, 6> {
        &self.grasp_edges_pinv
    }

    /// Minimum-norm Lambda with G F-hat_c Lambda = `wrench` (the object body wrench F_o in
    /// {O}: force in N, moment about the origin of {O} in N m). Allocation-free.
    pub fn lambda_from_wrench(&self, wrench: &Vector6<f64>) -> SVector<f64, NL> {
        self.grasp_edges_pinv * wrench
    }

    /// The object body wrench G F-hat_c Lambda (force N; moment about {O} N m; in {O}).
    pub fn wrench_from_lambda(&self, lambda: &SVector<f64, NL>) -> Vector6<f64> {
        self.grasp_edges * lambda
    }

    /// The stacked contact forces F_c = F-hat_c Lambda of eq. (3), in {O} (N).
    pub fn contact_forces(&self, lambda: &SVector<f64, NL>) -> SVector<f64, NUM_FORCE_COMPONENTS> {
        self.edges * lambda
    }
}

/// The K unit edge vectors of the inscribed friction pyramid, columns of a 3 x K matrix.
///
/// Edge j is (mu cos theta_j, mu sin theta_j, 1) / sqrt(1 + mu^2) with theta_j = 2 pi j / K,
/// in the contact frame (z = contact normal). Each edge lies on the circular cone
/// ||f_t|| = mu f_n, so their conic hull is inside it: Lambda >= 0 implies no sliding.
pub fn friction_cone_edges<const K: usize>(mu: f64) -> SMatrix<f64, 3, K> {
    let scale = 1.0 / (1.0 + mu * mu).sqrt();
    SMatrix::<f64, 3, K>::from_fn(|r, j| {
        let theta = std::f64::consts::TAU * j as f64 / K as f64;
        scale
            * match r {
                0 => mu * theta.cos(),
                1 => mu * theta.sin(),
                _ => 1.0,
            }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn edges_are_unit_vectors_on_the_circular_cone() {
        let mu = 0.2;
        let e = friction_cone_edges::<8>(mu);
        for c in e.column_iter() {
            assert_relative_eq!(c.norm(), 1.0, epsilon = 1e-14);
            assert_relative_eq!(c.xy().norm(), mu * c.z, epsilon = 1e-14);
        }
    }

    #[test]
    fn grasp_matrix_maps_a_vertex_force_to_force_and_moment() {
        let m = PaperContactModel::new(&Cuboid::paper()).unwrap();
        let mut fc = SVector::<f64, 12>::zeros();
        fc.fixed_rows_mut::<3>(3)
            .copy_from(&Vector3::new(0.0, 0.0, 1.0));
        let w = m.grasp_matrix() * fc;
        // Vertex 1 is (-0.03, 0.03, -0.035): moment p x f = (0.03, 0.03, 0).
        assert_relative_eq!(
            w,
            Vector6::new(0.0, 0.0, 1.0, 0.03, 0.03, 0.0),
            epsilon = 1e-15
        );
    }

    #[test]
    fn pinv_is_a_right_inverse_of_minimum_norm() {
        let m = PaperContactModel::new(&Cuboid::paper()).unwrap();
        let prod = m.grasp_edges() * m.grasp_edges_pinv();
        assert_relative_eq!(prod, Matrix6::identity(), epsilon = 1e-10);
        // Minimum norm: the pinv's columns lie in the row space of G F-hat_c, i.e. the
        // projector (G F)^+ (G F) leaves them unchanged.
        let proj = m.grasp_edges_pinv() * m.grasp_edges();
        assert_relative_eq!(
            proj * m.grasp_edges_pinv(),
            *m.grasp_edges_pinv(),
            epsilon = 1e-9
        );
    }

    #[test]
    fn collinear_points_are_rank_deficient() {
        let p = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::new(0.2, 0.0, 0.0),
            Vector3::new(0.3, 0.0, 0.0),
        ];
        assert_eq!(
            PaperContactModel::from_points(p, 0.2).unwrap_err(),
            ObjectError::RankDeficientGrasp
        );
        assert!(PaperContactModel::from_points([Vector3::zeros(); 4], -1.0).is_err());
    }
}
