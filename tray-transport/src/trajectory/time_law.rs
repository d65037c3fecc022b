//! Normalised rest-to-rest time laws s(t): [0, T] -> [0, 1].

use std::f64::consts::PI;

use super::{positive, TrajectoryError};

/// A rest-to-rest time law s(t) from 0 to 1 over a duration T.
///
/// `s(0) = 0`, `s(T) = 1`, `ds/dt = 0` at both ends. Outside `[0, T]` the law holds its end
/// value with all derivatives zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeLaw {
    /// Trapezoidal velocity: constant acceleration for `acceleration_time` \[s\], cruise, constant
    /// deceleration for `acceleration_time`. Peak rate 1 / (T - t_a). Acceleration jumps.
    Trapezoidal {
        /// Duration of each ramp t_a \[s\], `0 < t_a <= T/2`.
        acceleration_time: f64,
    },
    /// Trapezoidal velocity with sin^2-shaped acceleration ramps, so the acceleration is
    /// continuous: same cruise rate 1 / (T - t_a), peak acceleration twice the trapezoid's.
    SmoothTrapezoidal {
        /// Duration of each ramp t_a \[s\], `0 < t_a <= T/2`.
        acceleration_time: f64,
    },
    /// Quintic polynomial 10 tau^3 - 15 tau^4 + 6 tau^5 (tau = t/T): zero velocity and
    /// acceleration at both ends. Peak rate 15 / (8 T).
    Quintic,
}

/// The time law's value and derivatives at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TimeLawSample {
    /// s in [0, 1].
    pub s: f64,
    /// ds/dt [1/s].
    pub s_dot: f64,
    /// d^2s/dt^2 [1/s^2].
    pub s_ddot: f64,
    /// d^3s/dt^3 [1/s^3].
    pub s_dddot: f64,
}

impl TimeLaw {
    /// Checks the law's parameters against a duration `duration` \[s\].
    pub fn validate(&self, duration: f64) -> Result<(), TrajectoryError> {
        positive("duration", duration)?;
        match *self {
            Self::Trapezoidal { acceleration_time }
            | Self::SmoothTrapezoidal { acceleration_time } => {
                positive("acceleration_time", acceleration_time)?;
                if 2.0 * acceleration_time > duration {
                    return Err(TrajectoryError::InvalidParameter {
                        name: "acceleration_time",
                        value: acceleration_time,
                        reason: "two ramps must fit in the duration (t_a <= T/2)",
                    });
                }
                Ok(())
            }
            Self::Quintic => Ok(()),
        }
    }

    /// The largest ds/dt over `[0, duration]` [1/s].
    pub fn peak_rate(&self, duration: f64) -> f64 {
        match *self {
            Self::Trapezoidal { acceleration_time }
            | Self::SmoothTrapezoidal { acceleration_time } => 1.0 / (duration - acceleration_time),
            Self::Quintic => 15.0 / (8.0 * duration),
        }
    }

    /// Evaluates s and its derivatives at time `t` \[s\] for a law of length `duration` \[s\].
    ///
    /// The parameters must have passed [`TimeLaw::validate`] for `duration`.
    pub fn sample(&self, t: f64, duration: f64) -> TimeLawSample {
        if t <= 0.0 {
            return TimeLawSample::default();
        }
        if t >= duration {
            return TimeLawSample {
                s: 1.0,
                ..TimeLawSample::default()
            };
        }
        match *self {
            Self::Trapezoidal { acceleration_time } => {
                ramped(t, duration, acceleration_time, trapezoid_ramp)
            }
            Self::SmoothTrapezoidal { acceleration_time } => {
                ramped(t, duration, acceleration_time, smooth_ramp)
            }
            Self::Quintic => {
                let tau = t / duration;
                let (t2, t3) = (duration * duration, duration * duration * duration);
                TimeLawSample {
                    s: tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
                    s_dot: 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / duration,
                    s_ddot: 60.0 * tau * (1.0 + tau * (-3.0 + 2.0 * tau)) / t2,
                    s_dddot: 60.0 * (1.0 + tau * (-6.0 + 6.0 * tau)) / t3,
                }
            }
        }
    }
}

/// A ramp from rest to cruise rate `v` over `ta`, evaluated at `t` in `[0, ta]`.
type Ramp = fn(t: f64, ta: f64, v: f64) -> TimeLawSample;

/// Assembles accelerate / cruise / decelerate from a ramp shape; the deceleration mirrors the
/// ramp: s(T - r) = 1 - s_ramp(r).
fn ramped(t: f64, duration: f64, ta: f64, ramp: Ramp) -> TimeLawSample {
    let v = 1.0 / (duration - ta);
    if t < ta {
        ramp(t, ta, v)
    } else if t <= duration - ta {
        TimeLawSample {
            s: v * (t - 0.5 * ta),
            s_dot: v,
            s_ddot: 0.0,
            s_dddot: 0.0,
        }
    } else {
        let r = ramp(duration - t, ta, v);
        TimeLawSample {
            s: 1.0 - r.s,
            s_dot: r.s_dot,
            s_ddot: -r.s_ddot,
            s_dddot: r.s_dddot,
        }
    }
}

/// Constant acceleration v / ta.
fn trapezoid_ramp(t: f64, ta: f64, v: f64) -> TimeLawSample {
    let a = v / ta;
    TimeLawSample {
        s: 0.5 * a * t * t,
        s_dot: a * t,
        s_ddot: a,
        s_dddot: 0.0,
    }
}

/// Acceleration A sin^2(pi t / ta) with A = 2 v / ta: continuous at both ends of the ramp.
fn smooth_ramp(t: f64, ta: f64, v: f64) -> TimeLawSample {
    let a = 2.0 * v / ta;
    let w = 2.0 * PI / ta;
    let (sin, cos) = (w * t).sin_cos();
    TimeLawSample {
        s: a * (0.25 * t * t + (cos - 1.0) / (2.0 * w * w)),
        s_dot: a * (0.5 * t - sin / (2.0 * w)),
        s_ddot: a * 0.5 * (1.0 - cos),
        s_dddot: a * 0.5 * w * sin,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAWS: [TimeLaw; 3] = [
        TimeLaw::Trapezoidal {
            acceleration_time: 0.3,
        },
        TimeLaw::SmoothTrapezoidal {
            acceleration_time: 0.4,
        },
        TimeLaw::Quintic,
    ];

    #[test]
    fn boundary_values_and_rest() {
        for law in LAWS {
            let d = 1.7;
            law.validate(d).unwrap();
            let a = law.sample(1e-12, d);
            let b = law.sample(d - 1e-12, d);
            assert!(
                a.s.abs() < 1e-9 && a.s_dot.abs() < 1e-9,
                "{law:?} start {a:?}"
            );
            assert!(
                (b.s - 1.0).abs() < 1e-9 && b.s_dot.abs() < 1e-9,
                "{law:?} end {b:?}"
            );
            assert_eq!(law.sample(-1.0, d), TimeLawSample::default());
            assert_eq!(law.sample(d + 1.0, d).s, 1.0);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let d = 1.7;
        let h = 1e-6;
        for law in LAWS {
            let mut t = 0.013;
            while t < d - 0.013 {
                let (m, c, p) = (law.sample(t - h, d), law.sample(t, d), law.sample(t + h, d));
                assert!(
                    (c.s_dot - (p.s - m.s) / (2.0 * h)).abs() < 1e-6,
                    "{law:?} t={t}"
                );
                assert!(
                    (c.s_ddot - (p.s_dot - m.s_dot) / (2.0 * h)).abs() < 1e-4,
                    "{law:?} t={t}"
                );
                if !matches!(law, TimeLaw::Trapezoidal { .. }) {
                    let fd = (p.s_ddot - m.s_ddot) / (2.0 * h);
                    assert!((c.s_dddot - fd).abs() < 1e-3, "{law:?} t={t}");
                }
                t += 0.0371;
            }
        }
    }

    #[test]
    fn peak_rate_is_the_maximum_rate() {
        let d = 2.0;
        for law in LAWS {
            let max = (0..=2000)
                .map(|i| law.sample(d * i as f64 / 2000.0, d).s_dot)
                .fold(0.0, f64::max);
            assert!((max - law.peak_rate(d)).abs() < 1e-6, "{law:?}: {max}");
        }
    }

    #[test]
    fn smooth_ramp_acceleration_is_continuous() {
        let (d, ta) = (2.0, 0.5);
        let law = TimeLaw::SmoothTrapezoidal {
            acceleration_time: ta,
        };
        for t in [ta, d - ta] {
            let (a, b) = (law.sample(t - 1e-9, d), law.sample(t + 1e-9, d));
            assert!((a.s_ddot - b.s_ddot).abs() < 1e-6);
            assert!((a.s - b.s).abs() < 1e-8);
        }
    }

    #[test]
    fn ramps_longer_than_half_the_duration_are_rejected() {
        let law = TimeLaw::Trapezoidal {
            acceleration_time: 0.6,
        };
        assert!(law.validate(1.0).is_err());
        assert!(TimeLaw::Quintic.validate(0.0).is_err());
    }
}
