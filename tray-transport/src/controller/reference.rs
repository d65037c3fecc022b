//! The controller's reference along the path: each stage's reference block (see
//! [`super::ocp`]'s module docs), the commanded path speed and its cap by the
//! time-optimal planner.
//!
//! The reference is a function of the path state: q*(s), q-dot* = q'(s) s-dot,
//! tau* = a(s) s-ddot + b(s) s-dot^2 + c(s) + d(s) s-dot (the combined inverse dynamics of
//! eq. (1), with the joint damping when the controller compensates it) and
//! Lambda* = (G F-hat)^+ F_o* with F_o* = A(s) s-ddot + B(s) s-dot^2 + C(s) the object
//! wrench of the reference motion ([`crate::path::PathDynamics`]). The path speed to track
//! is s-dot_ref(s) = min(f, beta s-dot_max(s)) with f the commanded speed factor and
//! s-dot_max the time-optimal profile of the controller's own constraint set (joint
//! velocity and torque limits, Lambda >= margin at mu_ctrl): the profile is the fastest any
//! controller could follow the path, and it brakes for corners long before the MPC's
//! 80 ms horizon could see them.

use nalgebra::SMatrix;

use super::ocp::{reference_offsets as off, LAMBDA, NX_ARM, N_LAMBDA, Q, QD, TAU};
use super::params::ParameterBuilder;
use super::settings::{ConeEdges, ContactForces, ControllerSettings, TrayOrientation};
use super::system::{TraySystem, NQ};
use crate::object::ContactModel8;
use crate::path::TrayPath;
use crate::planner::{
    plan, ArmLimits, ContactCondition, PlannerError, PlannerSettings, TimeOptimalProfile,
};

/// The path, the controller's contact map and the speed cap: everything a stage's
/// reference block is computed from. Allocated at construction; allocation-free queries.
#[derive(Debug, Clone)]
pub struct PathReference {
    path: TrayPath,
    pinv: SMatrix<f64, N_LAMBDA, 6>,
    profile: TimeOptimalProfile,
    beta: f64,
    contact: ContactCondition,
}

impl PathReference {
    /// The reference along `path` for the controller of `settings`: Lambda* with the
    /// controller's minimum-norm map (mu_ctrl), and the speed cap beta times the
    /// time-optimal profile of the controller's own constraint set: joint velocities at
    /// `velocity_limit_fraction` of the URDF's, the URDF's torques (less the damping
    /// allowance), when `non_sliding` the controller's contact model (Lambda >=
    /// `lambda_margin` on the minimum-norm distribution, or the object wrench
    /// `lambda_margin` inside every face of the contact wrench cone for
    /// [`ContactForces::NullSpace`], the MPC's own contact rows, of the pyramids with
    /// `cone_edges`; with a tilting tray the
    /// tilting bound at its `planned_tilt`), s-dot <= `max_path_speed`.
    pub fn new(
        system: &TraySystem,
        path: TrayPath,
        params: &ParameterBuilder,
        settings: &ControllerSettings,
    ) -> Result<Self, PlannerError> {
        let chain = system.chain();
        let limits = ArmLimits {
            velocity: chain.velocity_limits() * settings.velocity_limit_fraction,
            torque: chain.effort_limits(),
            damping: chain.damping(),
        };
        let contact = match (
            settings.non_sliding,
            settings.contact_forces,
            settings.orientation,
        ) {
            (false, _, _) => ContactCondition::None,
            (true, _, TrayOrientation::Tilting(t)) => ContactCondition::Tilting {
                max_tilt: t
                    .planned_tilt
                    .unwrap_or_else(|| params.contacts().lean_angle().min(t.max_tilt)),
            },
            (true, ContactForces::MinimumNorm, _) => ContactCondition::MinimumNorm {
                margin: settings.lambda_margin,
            },
            (true, ContactForces::NullSpace, _) => ContactCondition::ConeExists {
                margin: settings.lambda_margin,
            },
        };
        let rows = match settings.cone_edges {
            ConeEdges::Four => contact.rows(params.contacts())?,
            ConeEdges::Eight => contact.rows(&ContactModel8::like(params.contacts()))?,
        };
        let planner = PlannerSettings {
            max_path_speed: settings.max_path_speed,
            ..PlannerSettings::default()
        };
        let profile = plan(&path, &limits, rows.as_ref(), &planner)?;
        Ok(Self {
            path,
            pinv: *params.contacts().grasp_edges_pinv(),
            profile,
            beta: settings.speed_fraction(),
            contact,
        })
    }

    /// The path.
    pub fn path(&self) -> &TrayPath {
        &self.path
    }

    /// The time-optimal profile of the controller's constraint set.
    pub fn profile(&self) -> &TimeOptimalProfile {
        &self.profile
    }

    /// The contact condition of [`Self::profile`].
    pub fn contact(&self) -> ContactCondition {
        self.contact
    }

    /// The planner's grid point before the end (S for a grid of one segment).
    pub fn last_grid_point(&self) -> f64 {
        let g = self.profile.grid();
        g[g.len().saturating_sub(2)]
    }

    /// Path length S.
    pub fn length(&self) -> f64 {
        self.path.length()
    }

    /// The largest path speed the reference asks for at `s`: beta times the upper end of
    /// the planner's controllable set there (the braking envelope of the path ahead; the
    /// acceleration from rest is the MPC's own).
    pub fn speed_limit(&self, s: f64) -> f64 {
        self.beta * self.profile.controllable_speed_at(s)
    }

    /// The time the path takes at the commanded speed `f` capped by the planner,
    /// the integral of ds / min(f, beta s-dot_max(s)) over the planner's grid (s-dot
    /// taken at segment midpoints).
    pub fn commanded_time(&self, f: f64) -> f64 {
        let g = self.profile.grid();
        g.windows(2)
            .map(|w| {
                let v = f.min(self.speed_limit(0.5 * (w[0] + w[1])));
                if v > 0.0 {
                    (w[1] - w[0]) / v
                } else {
                    f64::INFINITY
                }
            })
            .sum()
    }

    /// Writes the reference block (`reference_offsets::LEN` entries) of a stage
    /// linearised at `s_bar`, tracking the path speed `speed_ref`. Allocation-free.
    pub fn write_block(&self, s_bar: f64, speed_ref: f64, out: &mut [f64]) {
        let j = self.path.joints().sample(s_bar);
        let d = self.path.dynamics().sample(s_bar);
        let la = self.pinv * d.wrench_a;
        let lb = self.pinv * d.wrench_b;
        let lc = self.pinv * d.wrench_c;
        out[off::S_BAR] = s_bar;
        for i in 0..NQ {
            out[off::Q + i] = j.q[i];
            out[off::DQ + i] = j.dq[i];
            out[off::DDQ + i] = j.ddq[i];
            out[off::TAU_A + i] = d.torque_a[i];
            out[off::TAU_B + i] = d.torque_b[i];
            out[off::TAU_C + i] = d.torque_c[i];
            out[off::TAU_D + i] = d.torque_d[i];
        }
        for i in 0..N_LAMBDA {
            out[off::LAMBDA_A + i] = la[i];
            out[off::LAMBDA_B + i] = lb[i];
            out[off::LAMBDA_C + i] = lc[i];
        }
        out[off::SPEED] = speed_ref;
    }

    /// The tilt reference t* of a stage at `s_bar` for the path speed `sd` and acceleration
    /// `sdd` of the reference motion: the tilt vector (world x, y; see
    /// [`super::ocp_reduced::TiltRows`]) t* = alignment (-f_y, f_x) / |f| rotated to world
    /// axes, with f = A_f sdd + B_f sd^2 + C_f the force the tray applies to the object (the
    /// force part of the reference's object wrench, in {O} of the level reference): with
    /// `alignment` 1 the tilt vector e_z x n of the normal n = f / |f| (the gravito-inertial
    /// force along the normal, no friction needed), 0 level. (Dividing by the static normal
    /// force m g instead leaned 15 % too little where the path also accelerates downwards,
    /// as the lemniscate's end does.) Zero when f would lift the object (f_z <= 0); scaled
    /// down to `max_norm` when longer. Allocation-free.
    pub fn tilt_reference(
        &self,
        s_bar: f64,
        sd: f64,
        sdd: f64,
        alignment: f64,
        max_norm: f64,
    ) -> [f64; 2] {
        let d = self.path.dynamics().sample(s_bar);
        let f = d.wrench(sd, sdd);
        if f[2] <= 0.0 {
            return [0.0; 2];
        }
        let norm_f = f.fixed_rows::<3>(0).norm();
        let r = self.path.geometry().pose(s_bar).rotation;
        let t = r * nalgebra::Vector3::new(-f[1], f[0], 0.0) * (alignment / norm_f);
        let norm = t.x.hypot(t.y);
        let scale = if norm > max_norm {
            max_norm / norm
        } else {
            1.0
        };
        [t.x * scale, t.y * scale]
    }

    /// The reference extended state x* = (tau*, q*, q-dot*, Lambda*) at path state
    /// (s, s-dot, s-ddot). Allocation-free.
    pub fn arm_state(&self, s: f64, sd: f64, sdd: f64) -> [f64; NX_ARM] {
        let j = self.path.joints().sample(s);
        let d = self.path.dynamics().sample(s);
        let tau = d.torque(sd, sdd);
        let lambda = self.pinv * d.wrench(sd, sdd);
        let mut x = [0.0; NX_ARM];
        for i in 0..NQ {
            x[TAU + i] = tau[i];
            x[Q + i] = j.q[i];
            x[QD + i] = j.dq[i] * sd;
        }
        for i in 0..N_LAMBDA {
            x[LAMBDA + i] = lambda[i];
        }
        x
    }
}
