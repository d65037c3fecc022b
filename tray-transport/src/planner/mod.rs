//! The time-optimal path parameterisation of the tray's path: TOPP-RA (Pham and Pham,
//! "A new approach to time-optimal path parameterization based on reachability analysis",
//! IEEE T-RO 2018).
//!
//! Along the path coordinate s (see [`crate::path`]) with x = s-dot^2 and u = s-ddot, every
//! constraint at a grid point s_i is a half-plane in (u, x) (`constraints.rs`): joint velocity,
//! joint torque with the full rigid-body dynamics of arm, tray and object, and the contact
//! condition on the object wrench, in either contact model ([`ContactCondition`]). With x
//! piecewise linear in s (u constant on each segment, x_{i+1} = x_i + 2 Delta_i u_i):
//!
//! 1. backward pass: the controllable sets K_i = {x_i : some u_i feasible at s_i takes
//!    x_i into K_{i+1}}, from K_N = {x_end}: one small LP per grid point (here: the feasible
//!    polygon of the grid point cut by the two half-planes of K_{i+1}, its x-range);
//! 2. forward pass: from x_0 = x_start, the largest feasible u_i that stays controllable.
//!
//! The result is time-optimal for the discretised problem (constraints collocated at the
//! grid points); the duration is sum 2 Delta_i / (s-dot_i + s-dot_{i+1}).

mod cone;
mod constraints;
mod polygon;

pub use cone::{ConeError, WrenchCone};
pub use constraints::{ArmLimits, ConstraintFamily, ContactRows};
pub use polygon::{HalfPlane, Polygon};

use nalgebra::Vector6;

use crate::object::ContactModel;
use crate::path::TrayPath;
use constraints::{rows_at, ConstraintRow};

/// The contact condition the planner keeps along the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactCondition {
    /// No contact condition: the arm's limits only.
    None,
    /// The paper's non-sliding constraint (5) on the minimum-norm distribution:
    /// Lambda = (G F-hat)^+ F_o >= margin (N).
    MinimumNorm {
        /// Margin on every Lambda component (N).
        margin: f64,
    },
    /// The object wrench is a non-negative combination of the pyramids' edges
    /// (F_o in the contact wrench cone, [`WrenchCone`]): what the pyramids allow, with
    /// `-h_i . F_o >= margin` on each face (h_i its unit outer normal), the rows the
    /// null-space controller keeps (`margin` 0: exactly the cone).
    ConeExists {
        /// Distance kept inside every face of the cone (wrench units, N and N m).
        margin: f64,
    },
    /// An upper bound on what tilting the tray allows: the force part f of F_o (the
    /// gravito-inertial force the tray must apply) within `max_tilt + alpha` of the
    /// level tray's normal, alpha = min(atan mu, the object's tipping angle)
    /// ([`ContactModel::tipping_angle`]), i.e. inside the cone within which a tray tilted
    /// by up to `max_tilt` (rad) towards f keeps the object from sliding and from tipping
    /// over. A relaxation: it ignores the rest of the torque part (torsion, the moments of
    /// the object's angular acceleration), the rotation the tilt itself adds to the
    /// object's motion and the joint limits of the tilted configurations (the planner's
    /// joint rows stay those of the level path); the cone is replaced by the 32-sided
    /// pyramid circumscribing it. With `max_tilt = 0` it is the circular cone's force
    /// condition for the level tray (and the tipping condition of a force without torque).
    Tilting {
        /// The largest tilt of the tray (rad), in [0, pi/2).
        max_tilt: f64,
    },
}

/// Faces of the circumscribed pyramid of [`ContactCondition::Tilting`].
const TILT_FACES: usize = 32;

impl ContactCondition {
    /// The rows w . F_o >= bound of this condition for `contacts`.
    pub fn rows<const K: usize, const NL: usize>(
        &self,
        contacts: &ContactModel<K, NL>,
    ) -> Result<Option<ContactRows>, ConeError> {
        Ok(match *self {
            Self::None => None,
            Self::MinimumNorm { margin } => {
                let p = contacts.grasp_edges_pinv();
                Some(ContactRows {
                    rows: (0..NL).map(|r| p.row(r).transpose()).collect(),
                    bounds: vec![margin; NL],
                })
            }
            Self::Tilting { max_tilt } => {
                if !(0.0..std::f64::consts::FRAC_PI_2).contains(&max_tilt) {
                    return Err(ConeError::TiltOutOfRange {
                        degrees: max_tilt.to_degrees(),
                    });
                }
                // Half-angle of the cone the force may lie in, below 90 degrees.
                let alpha = contacts.lean_angle();
                let half = (max_tilt + alpha).min(89.0_f64.to_radians());
                let t = half.tan();
                // (cos phi, sin phi) . f_xy <= t f_z for every face: every f in the cone
                // satisfies it (the polygon's apothem is the cone's radius).
                let rows = (0..TILT_FACES)
                    .map(|j| {
                        let phi = 2.0 * std::f64::consts::PI * j as f64 / TILT_FACES as f64;
                        Vector6::new(-phi.cos(), -phi.sin(), t, 0.0, 0.0, 0.0)
                    })
                    .collect();
                Some(ContactRows {
                    rows,
                    bounds: vec![0.0; TILT_FACES],
                })
            }
            Self::ConeExists { margin } => {
                let gens: Vec<Vector6<f64>> = contacts
                    .grasp_edges()
                    .column_iter()
                    .map(|c| c.into_owned())
                    .collect();
                let cone = WrenchCone::from_generators(&gens)?;
                Some(ContactRows {
                    rows: cone.facets().iter().map(|h| -h).collect(),
                    bounds: vec![margin; cone.facets().len()],
                })
            }
        })
    }

    /// A short name for tables and file names.
    pub fn name(&self) -> &'static str {
        match self {
            Self::None => "arm limits only",
            Self::MinimumNorm { .. } => "minimum-norm Lambda >= 0",
            Self::ConeExists { .. } => "some Lambda >= 0 exists",
            Self::Tilting { .. } => {
                "tilt bound: the force within max tilt + min(atan mu, tipping angle) of the normal"
            }
        }
    }
}

/// Settings of the planner, each with its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerSettings {
    /// Fraction of the joint velocity limits planned with. Default 1.
    pub velocity_fraction: f64,
    /// Fraction of the joint torque limits planned with. Default 1.
    pub torque_fraction: f64,
    /// Upper bound on s-dot (the speed factor over the nominal timing). Default 20.
    pub max_path_speed: f64,
    /// s-dot at the start of the path. Default 0 (at rest).
    pub start_speed: f64,
    /// s-dot at the end of the path. Default 0 (at rest).
    pub end_speed: f64,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            velocity_fraction: 1.0,
            torque_fraction: 1.0,
            max_path_speed: 20.0,
            start_speed: 0.0,
            end_speed: 0.0,
        }
    }
}

/// Why no profile could be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlannerError {
    /// A setting is out of range.
    #[error("invalid planner setting `{name}` = {value}: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// The valid range.
        reason: &'static str,
    },
    /// At some grid point no path speed satisfies the constraints (e.g. the static torque
    /// or the resting object's contact forces already violate them).
    #[error("the path cannot be traversed: no feasible path speed at s = {s:.4} (grid point {index}); the constraints fail even at rest or cannot be reached")]
    Infeasible {
        /// Path coordinate of the grid point.
        s: f64,
        /// Grid index.
        index: usize,
    },
    /// The contact wrench cone could not be computed.
    #[error(transparent)]
    Cone(#[from] ConeError),
}

/// A time-optimal profile s-dot(s) on the planner's grid.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeOptimalProfile {
    s: Vec<f64>,
    x: Vec<f64>,
    u: Vec<f64>,
    t: Vec<f64>,
    mvc: Vec<f64>,
    controllable: Vec<(f64, f64)>,
    binding: Vec<Option<ConstraintFamily>>,
}

impl TimeOptimalProfile {
    /// Duration T_min of the profile (s).
    pub fn duration(&self) -> f64 {
        *self.t.last().unwrap_or(&0.0)
    }

    /// The grid s_i.
    pub fn grid(&self) -> &[f64] {
        &self.s
    }

    /// s-dot at the grid points.
    pub fn speeds(&self) -> Vec<f64> {
        self.x.iter().map(|x| x.max(0.0).sqrt()).collect()
    }

    /// x = s-dot^2 at the grid points.
    pub fn squared_speeds(&self) -> &[f64] {
        &self.x
    }

    /// u = s-ddot on each segment [s_i, s_i+1].
    pub fn accelerations(&self) -> &[f64] {
        &self.u
    }

    /// Time at the grid points (s).
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// The largest s-dot the constraints of each grid point allow on their own (the
    /// maximum velocity curve).
    pub fn max_velocity_curve(&self) -> Vec<f64> {
        self.mvc.iter().map(|x| x.max(0.0).sqrt()).collect()
    }

    /// The controllable sets K_i as s-dot ranges.
    pub fn controllable_speeds(&self) -> Vec<(f64, f64)> {
        self.controllable
            .iter()
            .map(|&(a, b)| (a.max(0.0).sqrt(), b.max(0.0).sqrt()))
            .collect()
    }

    /// Which constraint family binds on each segment (`None`: none at its start, the
    /// profile is limited by what it must brake for further on, or nothing binds).
    pub fn binding(&self) -> &[Option<ConstraintFamily>] {
        &self.binding
    }

    /// Share of the profile's time each family binds.
    pub fn binding_shares(&self) -> Vec<(ConstraintFamily, f64)> {
        let total = self.duration();
        let mut out = Vec::new();
        for fam in [
            ConstraintFamily::Velocity,
            ConstraintFamily::Torque,
            ConstraintFamily::Contact,
            ConstraintFamily::PathSpeed,
        ] {
            let t: f64 = (0..self.u.len())
                .filter(|&i| self.binding[i] == Some(fam))
                .map(|i| self.t[i + 1] - self.t[i])
                .sum();
            // (`+ 0.0`: an empty float sum is -0.0.)
            out.push((fam, if total > 0.0 { t / total + 0.0 } else { 0.0 }));
        }
        out
    }

    /// s-dot at `s` (exact between grid points: x is linear in s), clamped to the path.
    pub fn speed_at(&self, s: f64) -> f64 {
        let (i, ds) = self.segment(s);
        (self.x[i] + 2.0 * self.u[i] * ds).max(0.0).sqrt()
    }

    /// The largest s-dot at `s` from which the rest of the path is still feasible: the
    /// upper end of the controllable set K(s) (x linear between grid points). Unlike
    /// [`Self::speed_at`] it does not include the acceleration from the start speed: it is
    /// the braking envelope of everything ahead (corners, the end at rest).
    pub fn controllable_speed_at(&self, s: f64) -> f64 {
        let (i, ds) = self.segment(s);
        if self.u.is_empty() {
            return self.controllable[0].1.max(0.0).sqrt();
        }
        let h = self.s[i + 1] - self.s[i];
        let t = if h > 0.0 { ds / h } else { 0.0 };
        let x = self.controllable[i].1 * (1.0 - t) + self.controllable[i + 1].1 * t;
        x.max(0.0).sqrt()
    }

    /// s-ddot at `s` (the segment's constant).
    pub fn acceleration_at(&self, s: f64) -> f64 {
        self.u[self.segment(s).0]
    }

    /// The time at which the profile reaches `s`.
    pub fn time_at(&self, s: f64) -> f64 {
        let (i, ds) = self.segment(s);
        let (a, b) = (self.x[i].max(0.0).sqrt(), self.speed_at(s));
        if a + b > 0.0 {
            self.t[i] + 2.0 * ds / (a + b)
        } else {
            self.t[i]
        }
    }

    fn segment(&self, s: f64) -> (usize, f64) {
        let n = self.u.len();
        if n == 0 || s.is_nan() || s <= self.s[0] {
            return (0, 0.0);
        }
        let i = self
            .s
            .partition_point(|&g| g <= s)
            .saturating_sub(1)
            .min(n - 1);
        (i, (s - self.s[i]).min(self.s[i + 1] - self.s[i]))
    }
}

/// TOPP-RA on the grid of `path` (every grid point; the constraints hold at the grid
/// points, so a coarse grid is conservative where the path turns sharply: the shipped
/// zigzag's T_min is 2.45 s on an 8 ms grid, 2.35 s on 2 ms, 2.33 s on 1 ms) with the arm
/// limits `limits` and the contact rows `contact` (from [`ContactCondition::rows`]).
/// Allocates the polygons and the profile; not for the control loop.
pub fn plan(
    path: &TrayPath,
    limits: &ArmLimits,
    contact: Option<&ContactRows>,
    settings: &PlannerSettings,
) -> Result<TimeOptimalProfile, PlannerError> {
    for (name, v) in [
        ("velocity_fraction", settings.velocity_fraction),
        ("torque_fraction", settings.torque_fraction),
        ("max_path_speed", settings.max_path_speed),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(PlannerError::InvalidSetting {
                name,
                value: v,
                reason: "must be finite and positive",
            });
        }
    }
    for (name, v) in [
        ("start_speed", settings.start_speed),
        ("end_speed", settings.end_speed),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(PlannerError::InvalidSetting {
                name,
                value: v,
                reason: "must be finite and >= 0",
            });
        }
    }
    let limits = ArmLimits {
        velocity: limits.velocity * settings.velocity_fraction,
        torque: limits.torque * settings.torque_fraction,
        damping: limits.damping,
    };
    let joints = path.joints();
    let n_points = joints.len();
    let s: Vec<f64> = (0..n_points).map(|i| joints.grid_point(i)).collect();
    let x_cap = settings.max_path_speed * settings.max_path_speed * 1.0001;
    let mut rows: Vec<Vec<ConstraintRow>> = Vec::with_capacity(n_points);
    let mut polygons: Vec<Polygon> = Vec::with_capacity(n_points);
    let mut buf = Vec::new();
    for i in 0..n_points {
        rows_at(
            &joints.at_grid(i),
            path.dynamics().at_grid(i),
            &limits,
            contact,
            settings.max_path_speed,
            &mut buf,
        );
        let mut poly = Polygon::rectangle(-U_BOX, U_BOX, 0.0, x_cap);
        for r in &buf {
            poly.clip(&r.plane, CLIP_TOLERANCE);
        }
        rows.push(buf.clone());
        polygons.push(poly);
    }
    let mvc: Vec<f64> = polygons
        .iter()
        .map(|p| p.x_range().map_or(f64::NAN, |r| r.1))
        .collect();
    // Backward pass.
    let x_end = settings.end_speed * settings.end_speed;
    let mut controllable = vec![(0.0, 0.0); n_points];
    let last = n_points - 1;
    match polygons[last].x_range() {
        Some((lo, hi)) if x_end >= lo - 1e-9 && x_end <= hi + 1e-9 => {
            controllable[last] = (x_end, x_end)
        }
        _ => {
            return Err(PlannerError::Infeasible {
                s: s[last],
                index: last,
            })
        }
    }
    for i in (0..last).rev() {
        let d2 = 2.0 * (s[i + 1] - s[i]);
        let (klo, khi) = controllable[i + 1];
        let mut poly = polygons[i].clone();
        let upper = HalfPlane::new(d2, 1.0, khi);
        let lower = HalfPlane::new(-d2, -1.0, -klo);
        poly.clip(&upper, CLIP_TOLERANCE);
        poly.clip(&lower, CLIP_TOLERANCE);
        controllable[i] = poly
            .x_range()
            .ok_or(PlannerError::Infeasible { s: s[i], index: i })?;
    }
    let x_start = settings.start_speed * settings.start_speed;
    let (k0lo, k0hi) = controllable[0];
    if x_start < k0lo - 1e-9 || x_start > k0hi + 1e-9 {
        return Err(PlannerError::Infeasible { s: s[0], index: 0 });
    }
    // Forward pass.
    let mut x = vec![0.0; n_points];
    let mut u = vec![0.0; last];
    let mut binding = vec![None; last];
    x[0] = x_start;
    for i in 0..last {
        let d2 = 2.0 * (s[i + 1] - s[i]);
        let (xlo, xhi) = polygons[i].x_range().unwrap_or((0.0, 0.0));
        let xi = x[i].clamp(xlo, xhi);
        let (ul, uh) = polygons[i]
            .u_range_at(xi, 1e-9 * xhi.max(1.0))
            .unwrap_or((0.0, 0.0));
        let (klo, khi) = controllable[i + 1];
        let (kl, kh) = ((klo - xi) / d2, (khi - xi) / d2);
        let lower = ul.max(kl);
        let ui = uh.min(kh).max(lower);
        u[i] = ui;
        x[i + 1] = (x[i] + d2 * ui).clamp(klo.max(0.0), khi.max(klo).max(0.0));
        binding[i] = rows[i]
            .iter()
            .filter(|r| r.plane.slack(ui, xi) <= 1e-6 * scale(&r.plane))
            .map(|r| r.family)
            .next();
    }
    let mut t = vec![0.0; n_points];
    for i in 0..last {
        let v = x[i].max(0.0).sqrt() + x[i + 1].max(0.0).sqrt();
        t[i + 1] = t[i]
            + if v > 0.0 {
                2.0 * (s[i + 1] - s[i]) / v
            } else {
                f64::INFINITY
            };
    }
    Ok(TimeOptimalProfile {
        s,
        x,
        u,
        t,
        mvc,
        controllable,
        binding,
    })
}

/// Half-width of the u box every feasible polygon starts from (s-ddot, units of s / s^2).
const U_BOX: f64 = 1e6;

/// The scale of a half-plane's coefficients (for relative tolerances).
fn scale(h: &HalfPlane) -> f64 {
    h.a.abs().max(h.b.abs()).max(h.c.abs()).max(1e-300)
}

/// Relative tolerance of the polygon clipping (see [`Polygon::clip`]).
const CLIP_TOLERANCE: f64 = 1e-12;
