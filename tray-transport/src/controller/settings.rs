//! Settings of the tray MPC, each with a documented default, and their validation.

pub use super::safety::SafetySettings;

/// How the MPC moves along the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PathMode {
    /// Path following with time scaling: the path coordinate s is a state of the OCP, its
    /// speed tracks the commanded speed capped by the time-optimal planner's profile, and
    /// the controller slows down along the path where the commanded timing is infeasible.
    /// Default.
    #[default]
    Following,
    /// The paper's fixed-time tracking: s = f t (the reference played at the commanded
    /// speed f whatever the constraints; the tracking error grows where they bind). The
    /// safety net, when it acts, releases s and slows down along the path.
    FixedTime,
}

/// Where the matrices of (2) and (8) come from along the horizon.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParameterMode {
    /// Held over the horizon on a level tray, re-evaluated at every stage while tilting
    /// ([`ControllerSettings::parameters_held`]). Default.
    #[default]
    Auto,
    /// The paper's choice: computed from the measured state at every control step and held
    /// constant over the horizon.
    HeldOverHorizon,
    /// Re-evaluated at every stage along the previous (shifted) predicted trajectory.
    StageVarying,
}

/// Which OCP the MPC solves for the same control task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// The paper's: extended state (tau, q, q-dot, Lambda), 37 states, Lambda integrated
    /// with eq. (7), Lambda >= 0 as soft state bounds ([`super::ocp`]). Default.
    #[default]
    Paper,
    /// Lambda eliminated: 21 states (tau, q, q-dot), Lambda an affine function of the
    /// state under the same frozen matrices, Lambda >= 0 as 16 soft general constraints,
    /// the F/T measurement fed back as an offset ([`super::ocp_reduced`]).
    Reduced,
}

/// Which contact force distributions the non-sliding constraint admits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ContactForces {
    /// The paper's: the minimum-norm distribution Lambda = (G F-hat)^+ F_o must be
    /// `>= lambda_margin` component-wise (16 rows). Default.
    #[default]
    MinimumNorm,
    /// Any distribution: some Lambda >= 0 with G F-hat Lambda = F_o must exist, i.e. the
    /// object wrench lies in the contact wrench cone of the friction pyramids, kept
    /// `lambda_margin` (wrench units) inside each of its faces. The minimum-norm part plus
    /// any null-space component of G F-hat: what the pyramids allow. Needs
    /// [`Formulation::Reduced`], whose contact rows are general constraints.
    NullSpace,
}

/// How many edges each contact's friction pyramid has in the controller's non-sliding
/// constraint with [`ContactForces::NullSpace`]: the pyramids are inscribed in the true
/// (circular) cones, so more edges give the controller more of the friction there is (in
/// the directions between two edges of four, mu cos(pi / 4) = 0.71 mu; of eight,
/// mu cos(pi / 8) = 0.92 mu), at the price of more rows (the contact wrench cone's faces:
/// 26 with four edges, 108 with eight).
///
/// Lambda, its reference and the offset-free feedback stay the paper's 16 coefficients of the
/// four-edge pyramids: a wrench in the eight-edge cone is carried by some non-negative
/// combination of the eight-edge pyramids' edges, which the rows check, and the minimum-norm
/// four-edge Lambda is only the wrench's coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ConeEdges {
    /// Four edges per pyramid, the paper's. Default.
    #[default]
    Four,
    /// Eight edges per pyramid (the null-space contact forces only).
    Eight,
}

impl ConeEdges {
    /// The number of edges, 4 or 8.
    pub fn count(self) -> usize {
        match self {
            Self::Four => 4,
            Self::Eight => 8,
        }
    }
}

/// How the MPC treats the tray's orientation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum TrayOrientation {
    /// The paper's: the tray follows the level reference's joint path, its tilt error
    /// J_tilt (q - q*) weighted with `weights.tilt`. Default.
    #[default]
    Level,
    /// The tray may tilt into the motion within a limit: the tracking errors become
    /// task-space ones (the object's position and the tray's yaw, [`TiltSettings`]), the tilt
    /// is a weighted preference for level, kept within `max_tilt` by soft rows, and the
    /// planner's envelope is the tilting bound at `planned_tilt`. Needs
    /// [`Formulation::Reduced`] (the tilt limit is general rows).
    Tilting(TiltSettings),
}

impl TrayOrientation {
    /// Tilting with the default [`TiltSettings`] and the largest tilt `max_tilt` (rad).
    pub fn tilting(max_tilt: f64) -> Self {
        Self::Tilting(TiltSettings {
            max_tilt,
            ..TiltSettings::default()
        })
    }

    /// The largest tilt the controller may use (0 on a level tray).
    pub fn max_tilt(&self) -> f64 {
        match self {
            Self::Level => 0.0,
            Self::Tilting(t) => t.max_tilt,
        }
    }
}

/// Settings of [`TrayOrientation::Tilting`].
///
/// The joint-space tracking rows T (q - q*) and T_v (q-dot - q-dot*) of the OCP get the
/// metrics T' T = M + eps I and T_v' T_v = M + eps_v I, M = J_p' J_p / l^2 + j_z' j_z + n n',
/// with J_p the object frame's linear Jacobian (world), j_z its angular row about the level
/// normal, n the unit null vector of its 6 x 7 Jacobian (the arm's self-motion) and
/// l = `task_length`: a position error of l costs what a joint error of 1 rad costs on a
/// level tray, the yaw and the self-motion as a joint, and the two tilt directions only
/// `eps` = `joint_weight` (their rates `eps_v` = `rate_weight`). The tilt rows
/// J_tilt (q - q*) - t* carry `preference` instead of `weights.tilt`: a pull towards the
/// tilt reference t* (`alignment` of the lean that puts the gravito-inertial force of the
/// reference motion along the normal; level at rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltSettings {
    /// The largest tilt of the tray from level (rad), in (0, pi/2). Default 30 deg.
    pub max_tilt: f64,
    /// The tilt the planner's braking envelope assumes (rad), at most `max_tilt`
    /// ([`crate::planner::ContactCondition::Tilting`]). Default `None`: the object's lean
    /// angle alpha = min(atan mu, tipping angle), capped at `max_tilt`. The envelope is an
    /// upper bound on what tilting allows, so the margin is planning with less tilt than
    /// the controller may use; and a tilt up to alpha holds the object even at rest, so
    /// a planned stop never needs the tray to come back level faster than it can (with
    /// half of a 30 deg limit the tall object's lemniscate ended 80 mm off its end, the
    /// tray tilted past the tipping angle at rest).
    pub planned_tilt: Option<f64>,
    /// Weight on the tilt error J_tilt (q - q*) - t* while tilting (1 / rad^2), t* the tilt
    /// reference. Default 300.
    pub preference: f64,
    /// The path speed weight while tilting, in place of `weights.path_speed`. Default 10,
    /// the level tray's. 30 followed the speed reference more closely and was 2 % faster on
    /// the shipped lemniscates, but on sixteen random waypoint paths at x3 (the paper's and
    /// the tall object) it left the path by up to 36 mm at sharp turns and let a corner
    /// unload, where 10 stayed within 19 mm, held, and was faster in total (26.0 s against
    /// 26.9 s): the planner's tilting bound does not see the tilted arm's joint speeds, and
    /// a plan that follows it closely runs ahead of what the arm can do.
    pub path_speed: f64,
    /// beta while tilting, in place of `planner_speed_fraction`. Default 1: the margin
    /// of the tilting envelope is the tilt it holds back (`planned_tilt` below
    /// `max_tilt`), not a fraction of its speed, which would also slow the stretches where
    /// the joint velocity limits bind (the MPC keeps those itself).
    pub speed_fraction: f64,
    /// How far the tilt reference t* leans the tray into the reference motion, in [0, 1]:
    /// 1 puts the normal along the gravito-inertial force the object needs (no friction
    /// needed to first order, as in an "upright" controller), 0 asks for level. At rest
    /// t* is level whatever the value. Default 1.
    pub alignment: f64,
    /// The length l of the task-space metric (m). Default 0.5.
    pub task_length: f64,
    /// eps: the joint-space part of the position metric (what holds the tilt directions
    /// besides the preference). Default 1e-2.
    pub joint_weight: f64,
    /// eps_v: the joint-space part of the velocity metric T_v, the damping of the tilt
    /// rates. Default 3e-2.
    pub rate_weight: f64,
    /// eps and eps_v on the stages past the path's end, where the reference is at rest and
    /// there is nothing to lean for: the tray comes back level as the object comes to rest.
    /// Default 0.1 (the tilt's weight ten times, its rate's three times the moving one's).
    /// On the lemniscate at x3 the tray was still 6 deg from level when the path ended and
    /// took 0.17 s to settle with the moving weights; with 1 (a level tray's weight) the
    /// tray levelled before the arm had stopped, which needed the lean, and overshot.
    pub rest_weight: f64,
    /// L1 penalty of the soft tilt-limit rows. Default 1e4.
    pub slack_l1: f64,
    /// L2 penalty of the soft tilt-limit rows. Default 1e6.
    pub slack_l2: f64,
}

impl Default for TiltSettings {
    fn default() -> Self {
        let max_tilt = 30f64.to_radians();
        Self {
            max_tilt,
            planned_tilt: None,
            preference: 300.0,
            path_speed: 10.0,
            speed_fraction: 1.0,
            alignment: 1.0,
            task_length: 0.5,
            joint_weight: 1e-2,
            rate_weight: 3e-2,
            rest_weight: 0.1,
            slack_l1: 1e4,
            slack_l2: 1e6,
        }
    }
}

/// Which A, B, C of eq. (8) drive Lambda in the prediction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ContactRates {
    /// The exact derivative of F_o along (1) with frozen matrices (the object module's
    /// `contact_rate_matrices_derived`). Default.
    #[default]
    Derived,
    /// Eq. (8) as printed in the paper.
    Printed,
}

/// Diagonal weights of the costs (6), in the solver's `0.5 ||y - y_ref||^2_W` form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// On tau - tau* (1 / (N m)^2). Default 1e-3.
    pub tau: f64,
    /// On q - q* (1 / rad^2). Default 2e4.
    pub q: f64,
    /// On q-dot - q-dot* (1 / (rad/s)^2). Default 50.
    pub qd: f64,
    /// On Lambda - Lambda* (1 / N^2). Default 1e-2.
    pub lambda: f64,
    /// On tau-dot, the input effort R (1 / (N m/s)^2). Default 2e-5: with q-dot free at
    /// node 1 (see `ControllerSettings::velocity_bound_first_stage`) a near-free jerk lets
    /// the plan defer the braking at a velocity bound step after step, while a large R
    /// lags the reference's own torque rate (the cost tracks tau-dot against 0).
    pub tau_dot: f64,
    /// On the tray's tilt error J_tilt (q - q*) (1 / rad^2). Default 2e5.
    pub tilt: f64,
    /// Q_e = factor * Q on the terminal state. Default 10.
    pub terminal_factor: f64,
    /// On the path speed error s-dot - s-dot_ref (dimensionless s-dot). Default 10.
    pub path_speed: f64,
    /// On the path acceleration s-ddot. Default 1e-3.
    pub path_acceleration: f64,
    /// On the path jerk, the path coordinate's input. Default 1e-6.
    pub path_jerk: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            tau: 1e-3,
            q: 2e4,
            qd: 50.0,
            lambda: 1e-2,
            tau_dot: 2e-5,
            tilt: 2e5,
            terminal_factor: 10.0,
            path_speed: 10.0,
            path_acceleration: 1e-3,
            path_jerk: 1e-6,
        }
    }
}

/// Settings of [`super::TrayMpc`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerSettings {
    /// Horizon N (shooting intervals). Default 10 (the paper's).
    pub horizon: usize,
    /// Control cycle and shooting interval dt (s). Default 0.008 (the paper's 8 ms).
    pub dt: f64,
    /// RK4 steps per shooting interval in the prediction. Default 1.
    pub integrator_steps: usize,
    /// Cost weights.
    pub weights: Weights,
    /// Enforce the non-sliding constraint Lambda >= 0 (5). Default `true`; `false` is the
    /// baseline MPC without the constraint (`--no-nonsliding`).
    pub non_sliding: bool,
    /// L1 penalty on the slack of the soft Lambda >= 0 (per N). Default 1e3.
    pub lambda_slack_l1: f64,
    /// L2 penalty on the slack of the soft Lambda >= 0 (per N^2). Default 1e5.
    pub lambda_slack_l2: f64,
    /// Margin of the non-sliding constraint: the MPC plans with Lambda >= lambda_margin (N)
    /// instead of (5)'s Lambda >= 0 (soft, with the slack penalties above). Default 0.005 N
    /// (3 % of the resting object's 0.147 N per edge): it covers the one-step error of the
    /// Lambda row of (7), whose frozen matrices omit the rates of J_o, J_o-dot, C_o and
    /// n-tilde along the motion (docs/design/tray-transport.md).
    pub lambda_margin: f64,
    /// Friction safety factor: the controller plans with mu_ctrl = factor * mu. Default 1.
    pub friction_factor: f64,
    /// Where the matrices of (2)/(8) come from along the horizon. Default
    /// [`ParameterMode::Auto`]: held on a level tray (the paper's choice), per stage with a
    /// tilting tray ([`TrayOrientation::Tilting`]), which turns the object frame by several
    /// degrees within a horizon: with the matrices held a tall object's corner unloaded for
    /// 5 steps on the lemniscate at x3 while the tray tilted back at 80 deg/s.
    pub parameter_mode: ParameterMode,
    /// Which contact-rate matrices of (8). Default derived.
    pub contact_rates: ContactRates,
    /// Add the URDF's joint viscous damping to C-tilde in the prediction (the plant has
    /// it). Default `true`.
    pub compensate_damping: bool,
    /// Torque-rate bound as the time (s) to ramp a joint through its full effort limit:
    /// |tau-dot_i| <= effort_i / time. Default 0.05 s.
    pub torque_rate_time: f64,
    /// Fraction of the URDF velocity limits used as the MPC's q-dot bound. Default 0.995:
    /// node 1 is not bounded (see `velocity_bound_first_stage`), so the plant can pass the
    /// planned bound a little while it arrives at it; the back-off keeps it within the URDF
    /// limit.
    pub velocity_limit_fraction: f64,
    /// First shooting node whose q-dot is bounded (1..=N; the nodes before it leave q-dot
    /// free). Default 2, the relative degree of q-dot with respect to the jerk input
    /// (u -> tau -> q-ddot -> q-dot): q-dot_1 depends on u_0 only through dt^2/2
    /// M-tilde^-1 u_0, so a bound active at node 1 fixes u_0 by that one row, an
    /// output-deadbeat law that cancels the sampled double integrator's zero at z = -1 and
    /// makes q-ddot, tau-dot and Lambda chatter with period 2 dt while the bound is active.
    /// From node 2 on, u_0 and u_1 both act. The price: node 1 can pass the bound, hence
    /// the effort weight and the `velocity_limit_fraction` back-off.
    pub velocity_bound_first_stage: usize,
    /// Which OCP: the paper's 37-state one or the reduced 21-state one. Default paper.
    /// ([`ContactRates`] only matters for the paper's; the reduced one has no rates.)
    pub formulation: Formulation,
    /// The contact model of the non-sliding constraint (and of the planner's speed cap).
    /// Default [`ContactForces::MinimumNorm`], the paper's.
    pub contact_forces: ContactForces,
    /// The friction pyramids' edges in the null-space contact rows and the planner's cone
    /// (four, the paper's, by default; eight with [`ContactForces::NullSpace`] only).
    pub cone_edges: ConeEdges,
    /// Level tray (default, the paper's) or tilting into the motion.
    pub orientation: TrayOrientation,
    /// Path following (default) or the paper's fixed-time tracking.
    pub path_mode: PathMode,
    /// The commanded speed factor f: the path speed s-dot asked for (1 is the nominal
    /// timing of the trajectory). Default 1.
    pub commanded_speed: f64,
    /// beta: the path speed asked for is at most beta times the time-optimal planner's
    /// profile of the controller's own constraints (velocity, torque, Lambda >= margin at
    /// mu_ctrl), leaving the feedback a margin. Default 0.95.
    pub planner_speed_fraction: f64,
    /// Upper bound on s-dot in the OCP and the planner. Default 10.
    pub max_path_speed: f64,
    /// L1 penalty of the soft path-state bounds (s <= S + the run-out, s-dot >= 0). Default 1e4.
    pub path_slack_l1: f64,
    /// L2 penalty of the soft path-state bounds. Default 1e6.
    pub path_slack_l2: f64,
    /// Gain of the filter of the measured Lambda's disturbance, in (0, 1]: the MPC's
    /// initial Lambda is the model's Lambda of the measured (tau, q, q-dot) plus
    /// d = measured - model, low-pass filtered, d <- d + gain (d_measured - d). 1 feeds the
    /// measurement back raw, as the paper does. Default 0.1: with the plant's model the
    /// disturbance is the model error (mass, friction, wrench bias), slow, while a raw
    /// reading with 0.1 N of F/T noise is off by tenths of a newton, which the MPC answers
    /// with torque rates.
    pub lambda_filter_gain: f64,
    /// The safety net.
    pub safety: SafetySettings,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            horizon: 10,
            dt: 0.008,
            integrator_steps: 1,
            weights: Weights::default(),
            non_sliding: true,
            lambda_slack_l1: 1e3,
            lambda_slack_l2: 1e5,
            lambda_margin: 0.005,
            friction_factor: 1.0,
            parameter_mode: ParameterMode::Auto,
            contact_rates: ContactRates::Derived,
            compensate_damping: true,
            torque_rate_time: 0.05,
            velocity_limit_fraction: 0.995,
            velocity_bound_first_stage: 2,
            formulation: Formulation::Paper,
            contact_forces: ContactForces::MinimumNorm,
            cone_edges: ConeEdges::Four,
            orientation: TrayOrientation::Level,
            path_mode: PathMode::Following,
            commanded_speed: 1.0,
            planner_speed_fraction: 0.95,
            max_path_speed: 10.0,
            path_slack_l1: 1e4,
            path_slack_l2: 1e6,
            lambda_filter_gain: 0.1,
            safety: SafetySettings::default(),
        }
    }
}

/// A setting out of its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid controller setting `{name}`{}: {reason}", shown_value(*.value))]
pub struct SettingsError {
    /// Setting name.
    pub name: &'static str,
    /// Offending value (NaN for a setting that is not a number, or a combination).
    pub value: f64,
    /// The valid range.
    pub reason: &'static str,
}

/// ` = value` for a numeric setting, nothing for a choice (NaN).
fn shown_value(value: f64) -> String {
    if value.is_nan() {
        String::new()
    } else {
        format!(" = {value}")
    }
}

impl ControllerSettings {
    /// Whether the matrices of (2)/(8) are held over the horizon: `parameter_mode` with
    /// [`ParameterMode::Auto`] resolved (held on a level tray, per stage while tilting).
    pub fn parameters_held(&self) -> bool {
        match self.parameter_mode {
            ParameterMode::HeldOverHorizon => true,
            ParameterMode::StageVarying => false,
            ParameterMode::Auto => matches!(self.orientation, TrayOrientation::Level),
        }
    }

    /// beta, the fraction of the planner's envelope the path speed is capped at:
    /// `planner_speed_fraction`, or the tilt settings' `speed_fraction` while tilting.
    pub fn speed_fraction(&self) -> f64 {
        match &self.orientation {
            TrayOrientation::Level => self.planner_speed_fraction,
            TrayOrientation::Tilting(t) => t.speed_fraction,
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(SettingsError {
                    name,
                    value,
                    reason: "must be finite and positive",
                })
            }
        };
        let nonneg = |name, value: f64| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(SettingsError {
                    name,
                    value,
                    reason: "must be finite and >= 0",
                })
            }
        };
        if self.contact_forces == ContactForces::NullSpace
            && self.formulation != Formulation::Reduced
        {
            return Err(SettingsError {
                name: "contact_forces",
                value: f64::NAN,
                reason: "NullSpace needs formulation = Reduced (its contact rows are the \
                         reduced OCP's general constraints)",
            });
        }
        if self.cone_edges != ConeEdges::Four && self.contact_forces != ContactForces::NullSpace {
            return Err(SettingsError {
                name: "cone_edges",
                value: self.cone_edges.count() as f64,
                reason: "more pyramid edges need contact_forces = NullSpace (the minimum-norm \
                         rows are the 16 coefficients of the four-edge pyramids)",
            });
        }
        if let TrayOrientation::Tilting(t) = &self.orientation {
            if self.formulation != Formulation::Reduced {
                return Err(SettingsError {
                    name: "orientation",
                    value: f64::NAN,
                    reason: "Tilting needs formulation = Reduced (its tilt limit is the \
                             reduced OCP's general rows)",
                });
            }
            if !(t.max_tilt > 0.0 && t.max_tilt < std::f64::consts::FRAC_PI_2) {
                return Err(SettingsError {
                    name: "orientation.max_tilt",
                    value: t.max_tilt,
                    reason: "must be in (0, pi/2) rad",
                });
            }
            if let Some(p) = t.planned_tilt {
                if !(p >= 0.0 && p <= t.max_tilt) {
                    return Err(SettingsError {
                        name: "orientation.planned_tilt",
                        value: p,
                        reason: "must be in [0, max_tilt]",
                    });
                }
            }
            for (name, v) in [
                ("orientation.preference", t.preference),
                ("orientation.path_speed", t.path_speed),
                ("orientation.joint_weight", t.joint_weight),
                ("orientation.rate_weight", t.rate_weight),
                ("orientation.slack_l1", t.slack_l1),
                ("orientation.slack_l2", t.slack_l2),
            ] {
                nonneg(name, v)?;
            }
            positive("orientation.task_length", t.task_length)?;
            if !(t.speed_fraction > 0.0 && t.speed_fraction <= 1.0) {
                return Err(SettingsError {
                    name: "orientation.speed_fraction",
                    value: t.speed_fraction,
                    reason: "must be in (0, 1]",
                });
            }
            if !(0.0..=1.0).contains(&t.alignment) {
                return Err(SettingsError {
                    name: "orientation.alignment",
                    value: t.alignment,
                    reason: "must be in [0, 1]",
                });
            }
            for (name, v) in [
                ("orientation.joint_weight", t.joint_weight),
                ("orientation.rate_weight", t.rate_weight),
                ("orientation.rest_weight", t.rest_weight),
            ] {
                if v <= 0.0 {
                    return Err(SettingsError {
                        name,
                        value: v,
                        reason: "must be positive (the metric must be positive definite)",
                    });
                }
            }
        }
        positive("horizon", self.horizon as f64)?;
        positive("dt", self.dt)?;
        positive("integrator_steps", self.integrator_steps as f64)?;
        let w = &self.weights;
        for (name, v) in [
            ("weights.tau", w.tau),
            ("weights.q", w.q),
            ("weights.qd", w.qd),
            ("weights.lambda", w.lambda),
            ("weights.tau_dot", w.tau_dot),
            ("weights.tilt", w.tilt),
            ("weights.terminal_factor", w.terminal_factor),
            ("lambda_slack_l1", self.lambda_slack_l1),
            ("lambda_slack_l2", self.lambda_slack_l2),
            ("lambda_margin", self.lambda_margin),
            ("weights.path_speed", w.path_speed),
            ("weights.path_acceleration", w.path_acceleration),
            ("weights.path_jerk", w.path_jerk),
            ("path_slack_l1", self.path_slack_l1),
            ("path_slack_l2", self.path_slack_l2),
        ] {
            nonneg(name, v)?;
        }
        positive("torque_rate_time", self.torque_rate_time)?;
        positive("commanded_speed", self.commanded_speed)?;
        positive("max_path_speed", self.max_path_speed)?;
        let fraction = |name, value: f64, reason| {
            if value > 0.0 && value <= 1.0 {
                Ok(())
            } else {
                Err(SettingsError {
                    name,
                    value,
                    reason,
                })
            }
        };
        fraction(
            "friction_factor",
            self.friction_factor,
            "must be in (0, 1]: the controller plans with at most the believed mu",
        )?;
        for (name, v) in [
            ("velocity_limit_fraction", self.velocity_limit_fraction),
            ("lambda_filter_gain", self.lambda_filter_gain),
            ("planner_speed_fraction", self.planner_speed_fraction),
        ] {
            fraction(name, v, "must be in (0, 1]")?;
        }
        let sf = &self.safety;
        for (name, v) in [
            ("safety.slack_tolerance", sf.slack_tolerance),
            ("safety.tracking_bound", sf.tracking_bound),
            ("safety.tilt_limit", sf.tilt_limit),
            ("safety.slow_down_time", sf.slow_down_time),
            ("safety.recovery_time", sf.recovery_time),
            ("safety.stop_after", sf.stop_after),
            ("safety.rest_speed", sf.rest_speed),
        ] {
            positive(name, v)?;
        }
        for (name, v) in [
            ("safety.qp_failure_limit", sf.qp_failure_limit),
            ("safety.dropout_limit", sf.dropout_limit),
        ] {
            positive(name, v as f64)?;
        }
        if !(1..=self.horizon).contains(&self.velocity_bound_first_stage) {
            return Err(SettingsError {
                name: "velocity_bound_first_stage",
                value: self.velocity_bound_first_stage as f64,
                reason: "must be in 1..=horizon",
            });
        }
        Ok(())
    }
}

/// The tray MPC's QP solver: the structured solver `ocp_runtime`'s rule picks for the
/// QP's dimensions ([`SolverChoice::for_dims`](ocp_runtime::qp::SolverChoice::for_dims)): for
/// the tray's 40 (24) states and 8 inputs the dual active set in its real-time settings,
/// backed by the Riccati IPM for the solves it stops on, up to N = 40; the Riccati IPM alone
/// at longer horizons. The CLI's default backend.
pub type TrayQpSolver = ocp_runtime::qp::RealTimeQp;

/// Builds [`TrayQpSolver`] for `qp`'s dimensions (the error names the setting refused).
pub fn rti_qp_solver(qp: &ocp_runtime::qp::OcpQp) -> Result<TrayQpSolver, String> {
    ocp_runtime::qp::RealTimeQp::new(&qp.dims).map_err(|e| format!("real-time QP solver: {e}"))
}

/// The dual active set backed by the Riccati IPM (both in their real-time settings) whatever
/// the horizon: [`rti_qp_solver`]'s choice at the tray's usual horizons, forced.
pub fn dual_active_set_qp_solver(qp: &ocp_runtime::qp::OcpQp) -> Result<TrayQpSolver, String> {
    ocp_runtime::qp::RealTimeQp::with_choice(&qp.dims, ocp_runtime::qp::SolverChoice::DualActiveSet)
        .map_err(|e| format!("dual active set: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Auto` holds the matrices on a level tray and re-evaluates them per stage while
    /// tilting; the explicit modes mean what they say either way.
    #[test]
    fn auto_parameters_follow_the_orientation() {
        let level = ControllerSettings::default();
        let tilting = ControllerSettings {
            orientation: TrayOrientation::tilting(0.5),
            ..level
        };
        assert!(level.parameters_held() && !tilting.parameters_held());
        for s in [level, tilting] {
            let held = ControllerSettings {
                parameter_mode: ParameterMode::HeldOverHorizon,
                ..s
            };
            let varying = ControllerSettings {
                parameter_mode: ParameterMode::StageVarying,
                ..s
            };
            assert!(held.parameters_held() && !varying.parameters_held());
        }
    }

    #[test]
    fn defaults_validate_and_bad_values_are_named() {
        assert!(ControllerSettings::default().validate().is_ok());
        let bad = ControllerSettings {
            friction_factor: 1.2,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().name, "friction_factor");
        let bad = ControllerSettings {
            dt: 0.0,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().name, "dt");
        let bad = ControllerSettings {
            lambda_margin: -0.01,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().name, "lambda_margin");
        let bad = ControllerSettings {
            velocity_bound_first_stage: 11,
            ..Default::default()
        };
        assert_eq!(
            bad.validate().unwrap_err().name,
            "velocity_bound_first_stage"
        );
    }
}
