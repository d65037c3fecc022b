//! Planar Coulomb sliding of the object on the tray, integrated when the slip check fails.
//!
//! State: the object's offset s (m) on the tray from where it was placed and its slip
//! velocity v = s-dot (m/s), both in the tray plane (x_T, y_T). Model: a point mass m on the
//! tray plane. With f = m R^T (a - g) the body force the object needs to move rigidly with the
//! tray (tangential part f_t, normal part f_n), the relative acceleration in the tray frame is
//!
//! ```text
//! s-ddot = (F_fric - f_t) / m,   F_fric = -mu f_n v / |v|  (sliding),
//! ```
//!
//! and at rest (v = 0) the object stays while |f_t| <= mu f_n, otherwise it starts sliding
//! opposite to the force it would need, with the kinetic friction mu f_n along f_t. Sliding
//! stops (v = 0) when a step would reverse v and the static condition holds again.
//! A needed normal force f_n <= 0 means the object lifts off the tray: it is lost.
//! Neglected: the tray's rotation (Coriolis and centrifugal terms of the moving tray frame,
//! small for a level tray with small angular velocity), tipping, and the reaction of the
//! sliding object on the arm (0.236 kg against the arm's tens of kg). Semi-implicit Euler at
//! the plant step.

use nalgebra::{Vector2, Vector3};

/// The object's sliding state on the tray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingObject {
    mass: f64,
    mu: f64,
    offset: Vector2<f64>,
    velocity: Vector2<f64>,
    max_displacement: f64,
    fell_off: bool,
}

/// Half the edge of the shipped model's square tray (m): an object whose offset exceeds it
/// has left the tray (the sliding integration stops there).
pub const TRAY_HALF_WIDTH: f64 = 0.1;

impl SlidingObject {
    /// An object of `mass` (kg) with Coulomb coefficient `mu`, at rest where it was placed.
    pub fn new(mass: f64, mu: f64) -> Self {
        Self {
            mass,
            mu,
            offset: Vector2::zeros(),
            velocity: Vector2::zeros(),
            max_displacement: 0.0,
            fell_off: false,
        }
    }

    /// Offset from the initial place on the tray (m, tray x/y).
    pub fn offset(&self) -> Vector2<f64> {
        self.offset
    }

    /// Slip velocity (m/s, tray x/y).
    pub fn velocity(&self) -> Vector2<f64> {
        self.velocity
    }

    /// Whether the object is sliding now.
    pub fn is_sliding(&self) -> bool {
        self.velocity.norm() > 0.0
    }

    /// Distance from the initial place (m).
    pub fn displacement(&self) -> f64 {
        self.offset.norm()
    }

    /// Whether the object has left the tray: slid off (offset beyond [`TRAY_HALF_WIDTH`]
    /// along x or y) or lifted off (the tray would have to pull it down).
    pub fn fell_off(&self) -> bool {
        self.fell_off
    }

    /// Largest distance from the initial place so far (m).
    pub fn max_displacement(&self) -> f64 {
        self.max_displacement
    }

    /// The tangential force the contact actually transmits for the needed body force
    /// `force` (N, in {O}): the needed one while sticking, the kinetic friction while sliding.
    pub fn transmitted_tangential(&self, force: &Vector3<f64>) -> Vector2<f64> {
        let f_t = Vector2::new(force.x, force.y);
        let limit = self.mu * force.z.max(0.0);
        if self.is_sliding() {
            -self.velocity.normalize() * limit
        } else if f_t.norm() > limit {
            f_t.normalize() * limit
        } else {
            f_t
        }
    }

    /// Advances the state by `dt` (s) given the body force `force` (N, in {O}, z = tray
    /// normal) the object needs to move rigidly with the tray, and whether the slip check
    /// found that force inside the friction cones.
    pub fn step(&mut self, force: &Vector3<f64>, sticks: bool, dt: f64) {
        if self.fell_off {
            return;
        }
        if force.z <= 0.0 {
            // The tray would have to pull the object down: it lifts off and is lost.
            self.fell_off = true;
            self.velocity = Vector2::zeros();
            return;
        }
        let f_t = Vector2::new(force.x, force.y);
        let limit = self.mu * force.z.max(0.0);
        if !self.is_sliding() {
            if sticks || f_t.norm() <= limit {
                return;
            }
            // Onset: kinetic friction along the needed force, the rest accelerates the
            // object backwards relative to the tray.
            let acc = -(f_t - f_t.normalize() * limit) / self.mass;
            self.velocity = acc * dt;
        } else {
            let dir = self.velocity.normalize();
            let acc = -(f_t + dir * limit) / self.mass;
            let v_new = self.velocity + acc * dt;
            if v_new.dot(&self.velocity) <= 0.0 && f_t.norm() <= limit {
                self.velocity = Vector2::zeros();
                return;
            }
            self.velocity = v_new;
        }
        self.offset += self.velocity * dt;
        self.max_displacement = self.max_displacement.max(self.offset.norm());
        if self.offset.amax() > TRAY_HALF_WIDTH {
            self.fell_off = true;
            self.velocity = Vector2::zeros();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sticks_inside_the_cone_and_slides_with_coulomb_deceleration_outside() {
        let (m, mu, g) = (0.236, 0.2, 9.81);
        let mut o = SlidingObject::new(m, mu);
        // Tray accelerating at 1 m/s^2 < mu g: the object sticks.
        o.step(&Vector3::new(m * 1.0, 0.0, m * g), true, 1e-3);
        assert_eq!(o.displacement(), 0.0);
        // 3 m/s^2 > mu g for 0.1 s: relative acceleration -(3 - mu g) along x.
        for _ in 0..100 {
            o.step(&Vector3::new(m * 3.0, 0.0, m * g), false, 1e-3);
        }
        let a_rel = 3.0 - mu * g;
        assert!((o.velocity().x + a_rel * 0.1).abs() < 1e-3 * a_rel * 0.1 + 1e-9);
        assert!((o.offset().x + 0.5 * a_rel * 0.01).abs() < 2e-2 * 0.5 * a_rel * 0.01);
        assert!(o.velocity().y == 0.0 && o.is_sliding());
        // Tray at constant velocity: friction decelerates it at mu g until it stops.
        let v0 = o.velocity().norm();
        let t_stop = v0 / (mu * g);
        let steps = (t_stop / 1e-3).ceil() as usize + 2;
        for _ in 0..steps {
            o.step(&Vector3::new(0.0, 0.0, m * g), true, 1e-3);
        }
        assert!(!o.is_sliding());
        let expected = 0.5 * a_rel * 0.01 + v0 * v0 / (2.0 * mu * g);
        assert!((o.displacement() - expected).abs() < 0.02 * expected);
        assert!(o.max_displacement() >= o.displacement());
    }
}
