//! The safety net: when the plan needs the non-sliding slack, the tracking degrades, the
//! tray tilts, the QP keeps failing or the F/T sensor drops out, the controller slows
//! down along the path and, if that does not recover, brings the arm to rest with the
//! object on the tray.
//!
//! The net scales the commanded path speed by a factor in [0, 1]:
//!
//! - `Nominal`: factor 1 (ramping back up at the slow-down rate after a recovery);
//! - `Slowing`: a trigger fired; the factor ramps down to 0 over `slow_down_time`, so the
//!   MPC decelerates along the path (its planner cap keeps the braking feasible). When no
//!   trigger fires for `recovery_time` the net returns to `Nominal`;
//! - `Stopping`: triggers persisted for `stop_after`, or a severe one fired (tilt or
//!   tracking error beyond twice its limit): factor 0 at once, the MPC brings the path
//!   speed and the arm to rest;
//! - `Stopped`: at rest; the net holds it there (latched, the run is over).
//!
//! Every step reports the state and the triggers that fired; the counts are kept.

/// Settings of the safety net, each with its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetySettings {
    /// Whether the net acts at all. Default `true`.
    pub enabled: bool,
    /// A plan whose non-sliding slack exceeds this (N) fires `Slack`. Default 1e-3.
    pub slack_tolerance: f64,
    /// The object farther than this from its reference point on the path (m) fires
    /// `Tracking`. Default 0.03.
    pub tracking_bound: f64,
    /// The tray normal tilted from the reference's by more than this (rad) beyond the tilt
    /// the controller may use (none on a level tray, `max_tilt` when tilting) fires `Tilt`.
    /// Default 20 degrees.
    pub tilt_limit: f64,
    /// This many consecutive failed QPs fire `QpFailures`. Default 3.
    pub qp_failure_limit: usize,
    /// This many consecutive F/T dropouts (a non-finite wrench) fire `Dropouts`. Default 12
    /// (about 0.1 s at 8 ms).
    pub dropout_limit: usize,
    /// Time to ramp the speed factor from 1 to 0 (s). Default 0.5.
    pub slow_down_time: f64,
    /// Time without a trigger after which `Slowing` returns to `Nominal` (s). Default 0.3.
    pub recovery_time: f64,
    /// Time in `Slowing` without recovery after which the net stops (s). Default 1.5.
    pub stop_after: f64,
    /// `Stopping` becomes `Stopped` when the path speed and every joint speed are below
    /// this (s-dot and rad/s). Default 1e-3.
    pub rest_speed: f64,
}

impl Default for SafetySettings {
    fn default() -> Self {
        Self {
            enabled: true,
            slack_tolerance: 1e-3,
            tracking_bound: 0.03,
            tilt_limit: 20f64.to_radians(),
            qp_failure_limit: 3,
            dropout_limit: 12,
            slow_down_time: 0.5,
            recovery_time: 0.3,
            stop_after: 1.5,
            rest_speed: 1e-3,
        }
    }
}

/// The state of the safety net.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SafetyState {
    /// Following the commanded speed.
    #[default]
    Nominal,
    /// Decelerating along the path after a trigger.
    Slowing,
    /// Bringing the path and the arm to rest.
    Stopping,
    /// At rest, held.
    Stopped,
}

/// What fired in one step (bit flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SafetyTriggers(u8);

impl SafetyTriggers {
    /// The plan needed the non-sliding slack.
    pub const SLACK: Self = Self(1);
    /// The tracking error exceeded its bound.
    pub const TRACKING: Self = Self(2);
    /// The tray tilted beyond its limit.
    pub const TILT: Self = Self(4);
    /// The QP failed repeatedly.
    pub const QP_FAILURES: Self = Self(8);
    /// The F/T sensor dropped out for too long.
    pub const DROPOUTS: Self = Self(16);
    /// A severe trigger (tilt or tracking beyond twice the limit): stop at once.
    pub const SEVERE: Self = Self(32);

    /// Whether nothing fired.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether every flag of `other` is set.
    pub fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// The names of the set flags, comma separated.
    pub fn names(self) -> String {
        let all = [
            (Self::SLACK, "slack"),
            (Self::TRACKING, "tracking"),
            (Self::TILT, "tilt"),
            (Self::QP_FAILURES, "qp_failures"),
            (Self::DROPOUTS, "ft_dropouts"),
            (Self::SEVERE, "severe"),
        ];
        all.iter()
            .filter(|(f, _)| self.contains(*f))
            .map(|(_, n)| *n)
            .collect::<Vec<_>>()
            .join(",")
    }
}

impl std::ops::BitOr for SafetyTriggers {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        Self(self.0 | rhs.0)
    }
}

impl std::ops::BitOrAssign for SafetyTriggers {
    fn bitor_assign(&mut self, rhs: Self) {
        self.0 |= rhs.0;
    }
}

/// What the net watches in one control step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SafetyMonitors {
    /// Largest non-sliding slack of the latest plan (N).
    pub slack: f64,
    /// Distance of the object from its reference point on the path (m).
    pub tracking_error: f64,
    /// Angle between the tray normal and the reference's beyond the controller's own tilt
    /// limit (rad; the whole angle on a level tray).
    pub tilt: f64,
    /// Whether the latest QP failed.
    pub qp_failed: bool,
    /// Whether the latest F/T reading was a dropout.
    pub dropout: bool,
    /// The path speed s-dot.
    pub path_speed: f64,
    /// The largest joint speed (rad/s).
    pub joint_speed: f64,
}

/// The safety net's memory.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyNet {
    settings: SafetySettings,
    state: SafetyState,
    factor: f64,
    calm_for: f64,
    slowing_for: f64,
    qp_failures: usize,
    dropouts: usize,
    fired: SafetyTriggers,
    trigger_steps: usize,
}

impl SafetyNet {
    /// A net in `Nominal` with factor 1.
    pub fn new(settings: SafetySettings) -> Self {
        Self {
            settings,
            state: SafetyState::Nominal,
            factor: 1.0,
            calm_for: 0.0,
            slowing_for: 0.0,
            qp_failures: 0,
            dropouts: 0,
            fired: SafetyTriggers::default(),
            trigger_steps: 0,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &SafetySettings {
        &self.settings
    }

    /// The current state.
    pub fn state(&self) -> SafetyState {
        self.state
    }

    /// The factor on the commanded path speed, in [0, 1].
    pub fn speed_factor(&self) -> f64 {
        self.factor
    }

    /// Every trigger that fired so far.
    pub fn fired(&self) -> SafetyTriggers {
        self.fired
    }

    /// Number of steps in which some trigger fired.
    pub fn trigger_steps(&self) -> usize {
        self.trigger_steps
    }

    /// Advances the net by one control step of `dt` with this step's monitors; returns the
    /// triggers that fired.
    pub fn update(&mut self, m: &SafetyMonitors, dt: f64) -> SafetyTriggers {
        let s = self.settings;
        self.qp_failures = if m.qp_failed { self.qp_failures + 1 } else { 0 };
        self.dropouts = if m.dropout { self.dropouts + 1 } else { 0 };
        let mut t = SafetyTriggers::default();
        if !s.enabled {
            return t;
        }
        if m.slack > s.slack_tolerance {
            t |= SafetyTriggers::SLACK;
        }
        if m.tracking_error > s.tracking_bound {
            t |= SafetyTriggers::TRACKING;
        }
        if m.tilt > s.tilt_limit {
            t |= SafetyTriggers::TILT;
        }
        if self.qp_failures >= s.qp_failure_limit {
            t |= SafetyTriggers::QP_FAILURES;
        }
        if self.dropouts >= s.dropout_limit {
            t |= SafetyTriggers::DROPOUTS;
        }
        if m.tilt > 2.0 * s.tilt_limit || m.tracking_error > 2.0 * s.tracking_bound {
            t |= SafetyTriggers::SEVERE;
        }
        if !t.is_empty() {
            self.fired |= t;
            self.trigger_steps += 1;
        }
        let rate = dt / s.slow_down_time.max(dt);
        match self.state {
            SafetyState::Nominal => {
                if t.contains(SafetyTriggers::SEVERE) {
                    self.stop();
                } else if !t.is_empty() {
                    self.state = SafetyState::Slowing;
                    self.slowing_for = 0.0;
                    self.calm_for = 0.0;
                    self.factor = (self.factor - rate).max(0.0);
                } else {
                    self.factor = (self.factor + rate).min(1.0);
                }
            }
            SafetyState::Slowing => {
                self.slowing_for += dt;
                if t.contains(SafetyTriggers::SEVERE) {
                    self.stop();
                } else if t.is_empty() {
                    self.calm_for += dt;
                    if self.calm_for >= s.recovery_time {
                        self.state = SafetyState::Nominal;
                    }
                } else {
                    self.calm_for = 0.0;
                    if self.slowing_for >= s.stop_after {
                        self.stop();
                    }
                }
                if self.state == SafetyState::Slowing {
                    self.factor = (self.factor - rate).max(0.0);
                }
            }
            SafetyState::Stopping => {
                if m.path_speed.abs() < s.rest_speed && m.joint_speed < s.rest_speed {
                    self.state = SafetyState::Stopped;
                }
            }
            SafetyState::Stopped => {}
        }
        t
    }

    fn stop(&mut self) {
        self.state = SafetyState::Stopping;
        self.factor = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn calm() -> SafetyMonitors {
        SafetyMonitors {
            path_speed: 1.0,
            joint_speed: 1.0,
            ..Default::default()
        }
    }

    #[test]
    fn a_brief_trigger_slows_down_and_recovers() {
        let mut net = SafetyNet::new(SafetySettings::default());
        let dt = 0.008;
        let bad = SafetyMonitors {
            slack: 0.01,
            ..calm()
        };
        for _ in 0..10 {
            assert_eq!(net.update(&bad, dt), SafetyTriggers::SLACK);
        }
        assert_eq!(net.state(), SafetyState::Slowing);
        let f = net.speed_factor();
        assert!(f < 1.0 - 9.0 * dt / 0.5 && f > 0.0, "{f}");
        let mut steps = 0;
        while net.state() != SafetyState::Nominal {
            assert!(net.update(&calm(), dt).is_empty());
            steps += 1;
            assert!(steps < 1000);
        }
        assert!((steps as f64 * dt - 0.3).abs() <= dt + 1e-12);
        for _ in 0..200 {
            net.update(&calm(), dt);
        }
        assert_eq!(net.speed_factor(), 1.0);
        assert_eq!(net.trigger_steps(), 10);
        assert_eq!(net.fired(), SafetyTriggers::SLACK);
    }

    #[test]
    fn persistent_or_severe_triggers_stop_and_stay_stopped() {
        let dt = 0.008;
        let mut net = SafetyNet::new(SafetySettings::default());
        let tilted = SafetyMonitors {
            tilt: 25f64.to_radians(),
            ..calm()
        };
        let mut steps = 0;
        while net.state() != SafetyState::Stopping {
            net.update(&tilted, dt);
            steps += 1;
        }
        assert!((steps as f64 * dt - 1.5).abs() <= 2.0 * dt, "{steps}");
        assert_eq!(net.speed_factor(), 0.0);
        let rest = SafetyMonitors::default();
        net.update(&rest, dt);
        assert_eq!(net.state(), SafetyState::Stopped);
        net.update(&calm(), dt);
        assert_eq!(net.state(), SafetyState::Stopped);
        assert_eq!(net.speed_factor(), 0.0);

        let mut net = SafetyNet::new(SafetySettings::default());
        let flipped = SafetyMonitors {
            tilt: 1.0,
            ..calm()
        };
        let t = net.update(&flipped, dt);
        assert!(t.contains(SafetyTriggers::TILT) && t.contains(SafetyTriggers::SEVERE));
        assert_eq!(net.state(), SafetyState::Stopping);
        assert_eq!(t.names(), "tilt,severe");
    }

    #[test]
    fn counters_need_consecutive_failures_and_a_disabled_net_never_acts() {
        let dt = 0.008;
        let mut net = SafetyNet::new(SafetySettings::default());
        let fail = SafetyMonitors {
            qp_failed: true,
            ..calm()
        };
        net.update(&fail, dt);
        net.update(&fail, dt);
        net.update(&calm(), dt);
        net.update(&fail, dt);
        assert_eq!(net.state(), SafetyState::Nominal);
        net.update(&fail, dt);
        assert_eq!(net.update(&fail, dt), SafetyTriggers::QP_FAILURES);
        let mut off = SafetyNet::new(SafetySettings {
            enabled: false,
            ..Default::default()
        });
        let flipped = SafetyMonitors {
            tilt: 3.0,
            ..calm()
        };
        assert!(off.update(&flipped, dt).is_empty());
        assert_eq!(off.speed_factor(), 1.0);
    }
}
