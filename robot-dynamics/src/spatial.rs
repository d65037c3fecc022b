//! Spatial-vector algebra in Pinocchio's ordering: motion `[v; w]`, force `[f; n]`.
//!
//! All quantities here are expressed in one frame (the algorithms use the world frame with the
//! reference point at the world origin), so no frame transformations are needed between bodies.

use nalgebra::{Isometry3, Matrix3, Matrix6, Vector3, Vector6};

/// Linear part of a spatial vector.
#[inline]
pub(crate) fn lin(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// Angular part of a spatial vector.
#[inline]
pub(crate) fn ang(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

/// Stack `[a; b]`.
#[inline]
pub(crate) fn stack(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a[0], a[1], a[2], b[0], b[1], b[2])
}

/// Motion cross product `m1 x m2 = [w1 x v2 + v1 x w2; w1 x w2]`.
#[inline]
pub(crate) fn motion_cross(m1: &Vector6<f64>, m2: &Vector6<f64>) -> Vector6<f64> {
    let (v1, w1, v2, w2) = (lin(m1), ang(m1), lin(m2), ang(m2));
    stack(&(w1.cross(&v2) + v1.cross(&w2)), &w1.cross(&w2))
}

/// Force cross product `m x* f = [w x f; w x n + v x f]`.
#[inline]
pub(crate) fn force_cross(m: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (v, w, fl, n) = (lin(m), ang(m), lin(f), ang(f));
    stack(&w.cross(&fl), &(w.cross(&n) + v.cross(&fl)))
}

/// Matrix of `m2 -> m x m2`.
#[inline]
fn motion_cross_matrix(m: &Vector6<f64>) -> Matrix6<f64> {
    let (wx, vx) = (ang(m).cross_matrix(), lin(m).cross_matrix());
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&wx);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&vx);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&wx);
    out
}

/// Matrix of `m -> m x* f` for a fixed force `f` (Pinocchio's `addForceCrossMatrix` block).
#[inline]
fn force_cross_bar_matrix(f: &Vector6<f64>) -> Matrix6<f64> {
    let (fx, nx) = (lin(f).cross_matrix(), ang(f).cross_matrix());
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-fx));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-fx));
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-nx));
    out
}

/// 6x6 spatial inertia about the world origin of a body at world pose `pose`.
///
/// `mass` in kg, `com` in the body frame (m), `inertia` about the COM in body axes (kg m^2).
pub(crate) fn spatial_inertia_world(
    pose: &Isometry3<f64>,
    mass: f64,
    com: &Vector3<f64>,
    inertia: &Matrix3<f64>,
) -> Matrix6<f64> {
    let c = pose * nalgebra::Point3::from(*com);
    let r = pose.rotation.to_rotation_matrix();
    let ic = r.matrix() * inertia * r.matrix().transpose();
    let cx = c.coords.cross_matrix();
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * mass));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-mass * cx));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(mass * cx));
    out.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(ic - mass * cx * cx));
    out
}

/// Coriolis factor of one body, `B = 1/2 (v x* I - I v x) + 1/2 (I v) x-bar*`.
///
/// With it `C = sum_i J_i^T (I_i J-dot_i + B_i J_i)` is the Christoffel-consistent Coriolis matrix
/// (Echeandia and Wensing, "Numerical methods to compute the Coriolis matrix and Christoffel
/// symbols for rigid-body systems", 2021); Pinocchio's `computeCoriolisMatrix` uses the same `B`.
pub(crate) fn coriolis_factor(inertia: &Matrix6<f64>, v: &Vector6<f64>) -> Matrix6<f64> {
    let vx = motion_cross_matrix(v);
    // v x* = -(v x)^T
    let variation = -vx.transpose() * inertia - inertia * vx;
    let h = inertia * v;
    0.5 * (variation + force_cross_bar_matrix(&h))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(a: [f64; 6]) -> Vector6<f64> {
        Vector6::from_column_slice(&a)
    }

    #[test]
    fn cross_matrices_match_cross_products() {
        let a = m([0.3, -1.2, 0.5, 0.7, 0.1, -0.4]);
        let b = m([-0.2, 0.9, 1.1, -0.6, 0.8, 0.25]);
        assert!((motion_cross_matrix(&a) * b - motion_cross(&a, &b)).norm() < 1e-14);
        assert!((-motion_cross_matrix(&a).transpose() * b - force_cross(&a, &b)).norm() < 1e-14);
        assert!((force_cross_bar_matrix(&b) * a - force_cross(&a, &b)).norm() < 1e-14);
    }

    #[test]
    fn coriolis_factor_gives_bias_and_half_inertia_rate() {
        let pose = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.4, 0.2, -0.1));
        let i = spatial_inertia_world(
            &pose,
            1.7,
            &Vector3::new(0.02, -0.01, 0.05),
            &Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.015)),
        );
        let v = m([0.3, -1.2, 0.5, 0.7, 0.1, -0.4]);
        let b = coriolis_factor(&i, &v);
        // B v = v x* (I v): the gyroscopic bias of the body.
        assert!((b * v - force_cross(&v, &(i * v))).norm() < 1e-13);
        // I-dot - 2 B is skew-symmetric, with I-dot = v x* I - I v x.
        let vx = motion_cross_matrix(&v);
        let idot = -vx.transpose() * i - i * vx;
        let s = idot - 2.0 * b;
        assert!((s + s.transpose()).norm() < 1e-13);
    }
}
