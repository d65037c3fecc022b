//! Hand-written test models with exact Jacobians: a damped pendulum (with a power
//! constraint) and a cart-pole. Shared by the integrator,
//! SQP and allocation tests.
#![allow(dead_code)]

use ocp_runtime::{OcpModel, Sparsity};

/// Damped pendulum, `theta = 0` hanging down: x = [theta, omega], u = [torque].
/// `omega' = -(g / l) sin(theta) - d omega + tau / (m l^2)`; y = [theta, omega, tau],
/// yN = [theta, omega], h = [tau * omega] (mechanical power).
#[derive(Debug, Clone, Copy)]
pub struct Pendulum;

pub const PEND_G: f64 = 9.81;
pub const PEND_L: f64 = 1.0;
pub const PEND_M: f64 = 1.0;
pub const PEND_D: f64 = 0.1;

impl OcpModel for Pendulum {
    const NX: usize = 2;
    const NU: usize = 1;
    const NP: usize = 0;
    const NY: usize = 3;
    const NYN: usize = 2;
    const NH: usize = 1;
    const DYNAMICS_JAC_X: Sparsity = Sparsity::new(2, 2, &[(0, 1), (1, 0), (1, 1)]);
    const DYNAMICS_JAC_U: Sparsity = Sparsity::new(2, 1, &[(1, 0)]);
    const STAGE_RESIDUAL_JAC_X: Sparsity = Sparsity::new(3, 2, &[(0, 0), (1, 1)]);
    const STAGE_RESIDUAL_JAC_U: Sparsity = Sparsity::new(3, 1, &[(2, 0)]);
    const TERMINAL_RESIDUAL_JAC_X: Sparsity = Sparsity::new(2, 2, &[(0, 0), (1, 1)]);
    const CONSTRAINTS_JAC_X: Sparsity = Sparsity::new(1, 2, &[(0, 1)]);
    const CONSTRAINTS_JAC_U: Sparsity = Sparsity::new(1, 1, &[(0, 0)]);

    fn dynamics(&self, x: &[f64], u: &[f64], _p: &[f64], f: &mut [f64]) {
        f[0] = x[1];
        f[1] = -(PEND_G / PEND_L) * x[0].sin() - PEND_D * x[1] + u[0] / (PEND_M * PEND_L * PEND_L);
    }

    fn dynamics_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        f: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.dynamics(x, u, p, f);
        jac_x.copy_from_slice(&[0.0, 1.0, -(PEND_G / PEND_L) * x[0].cos(), -PEND_D]);
        jac_u.copy_from_slice(&[0.0, 1.0 / (PEND_M * PEND_L * PEND_L)]);
    }

    fn stage_residual(&self, x: &[f64], u: &[f64], _p: &[f64], y: &mut [f64]) {
        y.copy_from_slice(&[x[0], x[1], u[0]]);
    }

    fn stage_residual_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        y: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.stage_residual(x, u, p, y);
        jac_x.copy_from_slice(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        jac_u.copy_from_slice(&[0.0, 0.0, 1.0]);
    }

    fn terminal_residual(&self, x: &[f64], _p: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
    }

    fn terminal_residual_jacobian(&self, x: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64]) {
        self.terminal_residual(x, p, y);
        jac_x.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
    }

    fn constraints(&self, x: &[f64], u: &[f64], _p: &[f64], h: &mut [f64]) {
        h[0] = u[0] * x[1];
    }

    fn constraints_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        h: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.constraints(x, u, p, h);
        jac_x.copy_from_slice(&[0.0, u[0]]);
        jac_u[0] = x[1];
    }
}

/// Cart-pole, `theta = 0` hanging down, `theta = pi` upright:
/// x = [p, theta, v, omega], u = [force], p = [m_cart, m_pole, l, g];
/// y = [p, theta, v, omega, force], yN = x. No path constraints.
#[derive(Debug, Clone, Copy)]
pub struct CartPole;

/// Parameters of the cart-pole in the tests: m_cart, m_pole, l, g.
pub const CARTPOLE_PARAMS: [f64; 4] = [1.0, 0.1, 0.8, 9.81];

const EYE4_NZ: &[(usize, usize)] = &[(0, 0), (1, 1), (2, 2), (3, 3)];

impl OcpModel for CartPole {
    const NX: usize = 4;
    const NU: usize = 1;
    const NP: usize = 4;
    const NY: usize = 5;
    const NYN: usize = 4;
    const NH: usize = 0;
    const DYNAMICS_JAC_X: Sparsity =
        Sparsity::new(4, 4, &[(0, 2), (1, 3), (2, 1), (2, 3), (3, 1), (3, 3)]);
    const DYNAMICS_JAC_U: Sparsity = Sparsity::new(4, 1, &[(2, 0), (3, 0)]);
    const STAGE_RESIDUAL_JAC_X: Sparsity = Sparsity {
        rows: 5,
        cols: 4,
        nonzeros: EYE4_NZ,
    };
    const STAGE_RESIDUAL_JAC_U: Sparsity = Sparsity::new(5, 1, &[(4, 0)]);
    const TERMINAL_RESIDUAL_JAC_X: Sparsity = Sparsity {
        rows: 4,
        cols: 4,
        nonzeros: EYE4_NZ,
    };
    const CONSTRAINTS_JAC_X: Sparsity = Sparsity::new(0, 4, &[]);
    const CONSTRAINTS_JAC_U: Sparsity = Sparsity::new(0, 1, &[]);

    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64], f: &mut [f64]) {
        let (mc, mp, l, g) = (p[0], p[1], p[2], p[3]);
        let (s, c) = x[1].sin_cos();
        let w = x[3];
        let den = mc + mp * s * s;
        f[0] = x[2];
        f[1] = w;
        f[2] = (u[0] + mp * s * (l * w * w + g * c)) / den;
        f[3] = (-u[0] * c - mp * l * w * w * c * s - (mc + mp) * g * s) / (l * den);
    }

    fn dynamics_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        f: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.dynamics(x, u, p, f);
        let (mc, mp, l, g) = (p[0], p[1], p[2], p[3]);
        let (s, c) = x[1].sin_cos();
        let w = x[3];
        let fu = u[0];
        let den = mc + mp * s * s;
        let dden = 2.0 * mp * s * c;
        let n1 = fu + mp * l * w * w * s + mp * g * s * c;
        let dn1_dth = mp * l * w * w * c + mp * g * (c * c - s * s);
        let dn1_dw = 2.0 * mp * l * w * s;
        let n2 = -fu * c - mp * l * w * w * c * s - (mc + mp) * g * s;
        let dn2_dth = fu * s - mp * l * w * w * (c * c - s * s) - (mc + mp) * g * c;
        let dn2_dw = -2.0 * mp * l * w * c * s;
        jac_x.fill(0.0);
        jac_x[2] = 1.0;
        jac_x[4 + 3] = 1.0;
        jac_x[8 + 1] = (dn1_dth * den - n1 * dden) / (den * den);
        jac_x[8 + 3] = dn1_dw / den;
        jac_x[12 + 1] = (dn2_dth * den - n2 * dden) / (l * den * den);
        jac_x[12 + 3] = dn2_dw / (l * den);
        jac_u.copy_from_slice(&[0.0, 0.0, 1.0 / den, -c / (l * den)]);
    }

    fn stage_residual(&self, x: &[f64], u: &[f64], _p: &[f64], y: &mut [f64]) {
        y[..4].copy_from_slice(x);
        y[4] = u[0];
    }

    fn stage_residual_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        y: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.stage_residual(x, u, p, y);
        jac_x.fill(0.0);
        for i in 0..4 {
            jac_x[i * 4 + i] = 1.0;
        }
        jac_u.copy_from_slice(&[0.0, 0.0, 0.0, 0.0, 1.0]);
    }

    fn terminal_residual(&self, x: &[f64], _p: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
    }

    fn terminal_residual_jacobian(&self, x: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64]) {
        self.terminal_residual(x, p, y);
        jac_x.fill(0.0);
        for i in 0..4 {
            jac_x[i * 4 + i] = 1.0;
        }
    }

    fn constraints(&self, _x: &[f64], _u: &[f64], _p: &[f64], _h: &mut [f64]) {}

    fn constraints_jacobian(
        &self,
        _x: &[f64],
        _u: &[f64],
        _p: &[f64],
        _h: &mut [f64],
        _jac_x: &mut [f64],
        _jac_u: &mut [f64],
    ) {
    }
}

/// Plant simulation for closed-loop tests: RK4 with many small substeps over `dt`.
pub fn simulate_plant<M: OcpModel>(model: &M, x: &mut [f64], u: &[f64], p: &[f64], dt: f64) {
    let steps = 20;
    let h = dt / steps as f64;
    let nx = M::NX;
    let mut k = [vec![0.0; nx], vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]];
    let mut xs = vec![0.0; nx];
    for _ in 0..steps {
        for i in 0..4 {
            let c = [0.0, 0.5, 0.5, 1.0][i];
            for j in 0..nx {
                xs[j] = x[j] + if i > 0 { h * c * k[i - 1][j] } else { 0.0 };
            }
            let (ki, _) = k.split_at_mut(i + 1);
            model.dynamics(&xs, u, p, &mut ki[i]);
        }
        for j in 0..nx {
            x[j] += h / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
        }
    }
}
