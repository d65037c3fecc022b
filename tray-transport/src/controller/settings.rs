//! Settings of the tray MPC, each with a documented default, and their validation.

/// Where the matrices of (2) and (8) come from along the horizon.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParameterMode {
    /// The paper's choice: computed from the measured state at every control step and held
    /// constant over the horizon.
    #[default]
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
    /// On tau-dot, the input effort R (1 / (N m/s)^2). Default 1e-7.
    pub tau_dot: f64,
    /// On the tray's tilt error J_tilt (q - q*) (1 / rad^2). Default 2e5.
    pub tilt: f64,
    /// Q_e = factor * Q on the terminal state. Default 10.
    pub terminal_factor: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            tau: 1e-3,
            q: 2e4,
            qd: 50.0,
            lambda: 1e-2,
            tau_dot: 1e-7,
            tilt: 2e5,
            terminal_factor: 10.0,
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
    /// baseline MPC of the issue (`--no-nonsliding`).
    pub non_sliding: bool,
    /// L1 penalty on the slack of the soft Lambda >= 0 (per N). Default 1e3.
    pub lambda_slack_l1: f64,
    /// L2 penalty on the slack of the soft Lambda >= 0 (per N^2). Default 1e5.
    pub lambda_slack_l2: f64,
    /// Friction safety factor: the controller plans with mu_ctrl = factor * mu. Default 1.
    pub friction_factor: f64,
    /// Where the matrices of (2)/(8) come from along the horizon. Default held.
    pub parameter_mode: ParameterMode,
    /// Which contact-rate matrices of (8). Default derived.
    pub contact_rates: ContactRates,
    /// Add the URDF's joint viscous damping to C-tilde in the prediction (the plant has
    /// it). Default `true`.
    pub compensate_damping: bool,
    /// Torque-rate bound as the time (s) to ramp a joint through its full effort limit:
    /// |tau-dot_i| <= effort_i / time. Default 0.05 s.
    pub torque_rate_time: f64,
    /// Fraction of the URDF velocity limits used as the MPC's q-dot bound. Default 1.
    pub velocity_limit_fraction: f64,
    /// Which OCP: the paper's 37-state one or the reduced 21-state one. Default paper.
    /// ([`ContactRates`] only matters for the paper's; the reduced one has no rates.)
    pub formulation: Formulation,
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
            friction_factor: 1.0,
            parameter_mode: ParameterMode::HeldOverHorizon,
            contact_rates: ContactRates::Derived,
            compensate_damping: true,
            torque_rate_time: 0.05,
            velocity_limit_fraction: 1.0,
            formulation: Formulation::Paper,
        }
    }
}

/// A setting out of its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid controller setting `{name}` = {value}: {reason}")]
pub struct SettingsError {
    /// Setting name.
    pub name: &'static str,
    /// Offending value.
    pub value: f64,
    /// The valid range.
    pub reason: &'static str,
}

impl ControllerSettings {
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
        ] {
            nonneg(name, v)?;
        }
        positive("torque_rate_time", self.torque_rate_time)?;
        if !(self.friction_factor > 0.0 && self.friction_factor <= 1.0) {
            return Err(SettingsError {
                name: "friction_factor",
                value: self.friction_factor,
                reason: "must be in (0, 1]: the controller plans with at most the believed mu",
            });
        }
        if !(self.velocity_limit_fraction > 0.0 && self.velocity_limit_fraction <= 1.0) {
            return Err(SettingsError {
                name: "velocity_limit_fraction",
                value: self.velocity_limit_fraction,
                reason: "must be in (0, 1]",
            });
        }
        Ok(())
    }
}

/// Riccati interior-point settings for the tray MPC's real-time iterations.
///
/// The defaults, except that a warm start is kept when its dynamics defect is no worse
/// than a cold start's (`warm_start_defect_ratio = 1`): each RTI step hands the QP a zero
/// primal step with the shifted multipliers and slacks, whose defect equals the cold
/// start's after the jump of x0; the default ratio 0.5 would start every step cold and
/// cost about 50 % more iterations on the paper's trajectories (17.1 vs 11.5 on the
/// rectangle).
pub fn rti_qp_settings() -> ocp_runtime::qp::IpmSettings {
    ocp_runtime::qp::IpmSettings {
        warm_start_defect_ratio: 1.0,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
