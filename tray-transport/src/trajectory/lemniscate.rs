//! The lemniscate-like figure-eight in a vertical plane (the paper's Fig. 5).
//!
//! The path is a closed uniform periodic cubic B-spline, so it is C2 everywhere and lies inside
//! the convex hull of its control polygon ("enclosed by its control points"). The
//! [`LEMNISCATE_CONTROL_POINTS`] control points are taken on the lemniscate of Gerono
//! (x, y) = (cos th, sin th cos th) at th_i = pi/2 - 2 pi i / m, then scaled per axis so that
//! the spline itself spans exactly `width` x `height`. Because the control polygon is point
//! symmetric about the crossing, the spline passes exactly through the centre at the spline
//! parameter u = 0 and u = m/2: the path starts and ends at rest at the crossing (the black
//! dot), first runs up into the lobe on the +u side, crosses the centre and closes the lobe on
//! the -u side.
//!
//! Time law: u(t) = m s(t) with a rest-to-rest [`TimeLaw`] (by default a trapezoid with sin^2
//! ramps of 1 s, so velocity and acceleration are continuous and the speed is roughly constant
//! in the middle of the run).

use nalgebra::{Point3, UnitQuaternion, Vector2, Vector3};

use super::{positive, PoseSample, TimeLaw, Trajectory, TrajectoryError};

/// Number of B-spline control points m of the figure-eight.
pub const LEMNISCATE_CONTROL_POINTS: usize = 12;

/// Parameters of the [`Lemniscate`] trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LemniscateParams {
    /// Centre (crossing point) of the figure-eight, also its start and end point, world \[m\].
    pub centre: Point3<f64>,
    /// Constant tray orientation along the path.
    pub orientation: UnitQuaternion<f64>,
    /// Normal of the path's plane, world frame (need not be unit). The in-plane axes are
    /// e_u = normalise(n x z) (horizontal; x if n is vertical) and e_v = e_u x n_hat (up for
    /// a vertical plane).
    pub normal: Vector3<f64>,
    /// Extent of the path along e_u \[m\] (both lobes).
    pub width: f64,
    /// Extent of the path along e_v \[m\].
    pub height: f64,
    /// Total duration T \[s\] (5.5 s in the paper).
    pub duration: f64,
    /// Time law of the spline parameter.
    pub time_law: TimeLaw,
}

impl Default for LemniscateParams {
    /// The paper's 5.5 s figure-eight, 0.6 m wide and 0.3 m high, in the world x-z plane.
    fn default() -> Self {
        Self {
            centre: Point3::origin(),
            orientation: UnitQuaternion::identity(),
            normal: Vector3::y(),
            width: 0.6,
            height: 0.3,
            duration: 5.5,
            time_law: TimeLaw::SmoothTrapezoidal {
                acceleration_time: 1.0,
            },
        }
    }
}

/// The figure-eight trajectory from a closed cubic B-spline.
#[derive(Clone, Debug)]
pub struct Lemniscate {
    params: LemniscateParams,
    /// Control points relative to the centre, world frame \[m\].
    control_points: [Vector3<f64>; LEMNISCATE_CONTROL_POINTS],
    /// In-plane unit axes e_u, e_v.
    axes: [Vector3<f64>; 2],
}

/// Point and derivatives with respect to the spline parameter u.
struct SplinePoint {
    c: Vector3<f64>,
    c1: Vector3<f64>,
    c2: Vector3<f64>,
    c3: Vector3<f64>,
}

impl Lemniscate {
    /// Builds the figure-eight; checks the parameters (finite centre, non-zero normal,
    /// positive sizes, valid time law).
    pub fn new(params: LemniscateParams) -> Result<Self, TrajectoryError> {
        let width = positive("width", params.width)?;
        let height = positive("height", params.height)?;
        params.time_law.validate(params.duration)?;
        if !params.centre.coords.iter().all(|c| c.is_finite()) {
            return Err(TrajectoryError::InvalidParameter {
                name: "centre",
                value: params.centre.coords.norm(),
                reason: "must be finite",
            });
        }
        let n_norm = params.normal.norm();
        if !(n_norm.is_finite() && n_norm > 1e-12) {
            return Err(TrajectoryError::InvalidParameter {
                name: "normal",
                value: n_norm,
                reason: "must be a finite non-zero vector",
            });
        }
        let n = params.normal / n_norm;
        let horizontal = n.cross(&Vector3::z());
        let eu = if horizontal.norm() > 1e-9 {
            horizontal.normalize()
        } else {
            Vector3::x()
        };
        let ev = eu.cross(&n);
        let m = LEMNISCATE_CONTROL_POINTS;
        let unit: [Vector2<f64>; LEMNISCATE_CONTROL_POINTS] = std::array::from_fn(|i| {
            let th = std::f64::consts::FRAC_PI_2 - std::f64::consts::TAU * i as f64 / m as f64;
            Vector2::new(th.cos(), th.sin() * th.cos())
        });
        // Extents of the spline of the unit control points, by dense sampling (construction only).
        let (mut max_u, mut max_v) = (0.0_f64, 0.0_f64);
        let samples = 64 * m;
        for k in 0..samples {
            let u = m as f64 * k as f64 / samples as f64;
            let p = eval_planar(&unit, u);
            max_u = max_u.max(p.x.abs());
            max_v = max_v.max(p.y.abs());
        }
        let (su, sv) = (0.5 * width / max_u, 0.5 * height / max_v);
        let control_points = std::array::from_fn(|i| eu * (unit[i].x * su) + ev * (unit[i].y * sv));
        Ok(Self {
            params,
            control_points,
            axes: [eu, ev],
        })
    }

    /// The parameters this path was built from.
    pub fn params(&self) -> &LemniscateParams {
        &self.params
    }

    /// The B-spline control points, world frame \[m\] (the polygon enclosing the path).
    pub fn control_points(&self) -> [Point3<f64>; LEMNISCATE_CONTROL_POINTS] {
        std::array::from_fn(|i| self.params.centre + self.control_points[i])
    }

    /// The in-plane unit axes (e_u horizontal, e_v), world frame.
    pub fn plane_axes(&self) -> [Vector3<f64>; 2] {
        self.axes
    }

    /// Point on the path at spline parameter `u` in `[0, m]` (periodic), world frame \[m\].
    pub fn point_at_parameter(&self, u: f64) -> Point3<f64> {
        self.params.centre + self.spline(u).c
    }

    fn spline(&self, u: f64) -> SplinePoint {
        let m = LEMNISCATE_CONTROL_POINTS;
        let u = u.rem_euclid(m as f64);
        let i = (u.floor() as usize).min(m - 1);
        let w = u - i as f64;
        let (b, b1, b2, b3) = basis(w);
        let mut out = SplinePoint {
            c: Vector3::zeros(),
            c1: Vector3::zeros(),
            c2: Vector3::zeros(),
            c3: Vector3::zeros(),
        };
        for r in 0..4 {
            let p = &self.control_points[(i + m + r - 1) % m];
            out.c += p * b[r];
            out.c1 += p * b1[r];
            out.c2 += p * b2[r];
            out.c3 += p * b3[r];
        }
        out
    }
}

/// Uniform cubic B-spline basis on a segment and its first three derivatives at local `w`.
#[allow(clippy::type_complexity)]
fn basis(w: f64) -> ([f64; 4], [f64; 4], [f64; 4], [f64; 4]) {
    let v = 1.0 - w;
    (
        [
            v * v * v / 6.0,
            (3.0 * w * w * w - 6.0 * w * w + 4.0) / 6.0,
            (-3.0 * w * w * w + 3.0 * w * w + 3.0 * w + 1.0) / 6.0,
            w * w * w / 6.0,
        ],
        [
            -0.5 * v * v,
            0.5 * (3.0 * w * w - 4.0 * w),
            0.5 * (-3.0 * w * w + 2.0 * w + 1.0),
            0.5 * w * w,
        ],
        [v, 3.0 * w - 2.0, 1.0 - 3.0 * w, w],
        [-1.0, 3.0, -3.0, 1.0],
    )
}

fn eval_planar(points: &[Vector2<f64>; LEMNISCATE_CONTROL_POINTS], u: f64) -> Vector2<f64> {
    let m = LEMNISCATE_CONTROL_POINTS;
    let i = (u.floor() as usize).min(m - 1);
    let (b, ..) = basis(u - i as f64);
    (0..4).map(|r| points[(i + m + r - 1) % m] * b[r]).sum()
}

impl Trajectory for Lemniscate {
    fn sample(&self, t: f64) -> PoseSample {
        let d = self.params.duration;
        let m = LEMNISCATE_CONTROL_POINTS as f64;
        let law = self.params.time_law.sample(t, d);
        let sp = self.spline(m * law.s);
        let (u1, u2, u3) = (m * law.s_dot, m * law.s_ddot, m * law.s_dddot);
        PoseSample {
            time: t.clamp(0.0, d),
            position: self.params.centre.coords + sp.c,
            velocity: sp.c1 * u1,
            acceleration: sp.c2 * (u1 * u1) + sp.c1 * u2,
            jerk: sp.c3 * (u1 * u1 * u1) + sp.c2 * (3.0 * u1 * u2) + sp.c1 * u3,
            orientation: self.params.orientation,
            angular_velocity: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
        }
    }

    fn duration(&self) -> f64 {
        self.params.duration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_passes_through_the_centre_at_start_and_half_way() {
        let l = Lemniscate::new(LemniscateParams::default()).unwrap();
        let m = LEMNISCATE_CONTROL_POINTS as f64;
        for u in [0.0, 0.5 * m, m] {
            assert!(l.spline(u).c.norm() < 1e-12, "u={u}");
        }
    }

    #[test]
    fn spline_derivatives_match_finite_differences() {
        let l = Lemniscate::new(LemniscateParams::default()).unwrap();
        let h = 1e-6;
        for k in 0..97 {
            let u = 0.0123 + k as f64 * 0.1234;
            let (a, c, b) = (l.spline(u - h), l.spline(u), l.spline(u + h));
            assert!((c.c1 - (b.c - a.c) / (2.0 * h)).norm() < 1e-7);
            assert!((c.c2 - (b.c1 - a.c1) / (2.0 * h)).norm() < 1e-6);
            // c3 is constant on each segment: skip points next to knots.
            if (u - u.round()).abs() > 2.0 * h {
                assert!((c.c3 - (b.c2 - a.c2) / (2.0 * h)).norm() < 1e-5);
            }
        }
    }
}
