//! Second derivatives of the explicit Runge-Kutta map: `sum_i w_i d^2 F_i / d(x, u)^2`.
//!
//! The map is a composition of linear steps (stage points `X = x + h sum_j a_ij K_j`,
//! updates `x <- x + h sum_i b_i K_i`) and nonlinear stage evaluations `K = f(X, u)`.
//! Second derivatives enter only through the nonlinear ones, so with `T = d(X, u) / d(x0, u)`
//! (`[S_stage; 0 I]`, the forward sensitivity of the stage point) and `kbar` the adjoint of
//! the stage's `K` (the derivative of `w' F` with respect to it),
//!
//! ```text
//! d^2 (w' F) / d(x0, u)^2 = sum over stage evaluations of  T' (sum_i kbar_i d^2 f_i) T
//! ```
//!
//! The forward sweep stores every stage point, its sensitivity and `f_x` there; the
//! backward sweep runs the adjoints `kbar_i = h b_i xbar + sum_{l > i} h a_li f_x(X_l)' kbar_l`
//! (and `xbar <- xbar + sum_i f_x(X_i)' kbar_i` per substep); the model's weighted Hessian
//! at each stage point is then mapped through `T`. This is the exact second derivative of
//! the discrete map (acados's forward-over-adjoint gives the same), computed densely: it
//! serves the exact-Hessian SQP, not the real-time Gauss-Newton path.

use super::Erk;
use crate::model::OcpModel;

/// Buffers of the second-order sweeps, allocated with the integrator.
#[derive(Debug, Clone)]
pub(super) struct Workspace {
    /// Stage points `X` of every stage evaluation (nodes x NX).
    x: Vec<f64>,
    /// Their sensitivities `dX / d(x0, u)` (nodes x NX x NV).
    s: Vec<f64>,
    /// `f_x` at them (nodes x NX x NX).
    fx: Vec<f64>,
    /// Adjoints `kbar` of every stage evaluation (nodes x NX).
    kbar: Vec<f64>,
    /// `f_x' kbar` per stage of the current substep (stages x NX).
    xbar_stage: Vec<f64>,
    /// Adjoint of the substep's state (NX).
    xbar: Vec<f64>,
    /// Stage derivative sensitivities of the current substep (stages x NX x NV).
    dk: Vec<f64>,
    /// `f_u` at the current stage point (NX x NU).
    fu: Vec<f64>,
    /// The model's weighted Hessian at a stage point, and its product with `T` (NV x NV).
    hf: Vec<f64>,
    ht: Vec<f64>,
}

impl Workspace {
    pub(super) fn new(nx: usize, nu: usize, stages: usize, num_steps: usize) -> Self {
        let nv = nx + nu;
        let nodes = stages * num_steps;
        Self {
            x: vec![0.0; nodes * nx],
            s: vec![0.0; nodes * nx * nv],
            fx: vec![0.0; nodes * nx * nx],
            kbar: vec![0.0; nodes * nx],
            xbar_stage: vec![0.0; stages * nx],
            xbar: vec![0.0; nx],
            dk: vec![0.0; stages * nx * nv],
            fu: vec![0.0; nx * nu],
            hf: vec![0.0; nv * nv],
            ht: vec![0.0; nv * nv],
        }
    }
}

impl<M: OcpModel> Erk<M> {
    /// `sum_i w_i d^2 F_i / d(x, u)^2` into `hess` (NV x NV, row-major); see the module docs.
    // Index loops: the same indices run over several row-major blocks.
    #[allow(clippy::needless_range_loop, clippy::too_many_arguments)]
    pub(super) fn second_order(
        &mut self,
        model: &M,
        x0: &[f64],
        u: &[f64],
        p: &[f64],
        w: &[f64],
        hess: &mut [f64],
    ) {
        let (nx, nu) = (M::NX, M::NU);
        let nv = nx + nu;
        let ns = self.method.stages();
        let h = self.dt / self.num_steps as f64;
        let method = self.method;
        let ws = &mut self.second;

        // Forward: stage points, their sensitivities and f_x, for every stage evaluation.
        self.x.copy_from_slice(x0);
        for (r, row) in self.s.chunks_exact_mut(nv.max(1)).enumerate() {
            row.fill(0.0);
            row[r] = 1.0;
        }
        for step in 0..self.num_steps {
            for i in 0..ns {
                let node = step * ns + i;
                let xs = &mut ws.x[node * nx..(node + 1) * nx];
                let ss = &mut ws.s[node * nx * nv..(node + 1) * nx * nv];
                xs.copy_from_slice(&self.x);
                ss.copy_from_slice(&self.s);
                for j in 0..i {
                    let a = method.a(i, j);
                    if a == 0.0 {
                        continue;
                    }
                    let kj = &self.k[j * nx..(j + 1) * nx];
                    for (xv, kv) in xs.iter_mut().zip(kj) {
                        *xv += h * a * kv;
                    }
                    let dkj = &ws.dk[j * nx * nv..(j + 1) * nx * nv];
                    for (sv, dv) in ss.iter_mut().zip(dkj) {
                        *sv += h * a * dv;
                    }
                }
                let fx = &mut ws.fx[node * nx * nx..(node + 1) * nx * nx];
                model.dynamics_jacobian(
                    xs,
                    u,
                    p,
                    &mut self.k[i * nx..(i + 1) * nx],
                    fx,
                    &mut ws.fu,
                );
                // dK_i = f_x S_stage + [0 f_u].
                let dki = &mut ws.dk[i * nx * nv..(i + 1) * nx * nv];
                for r in 0..nx {
                    let drow = &mut dki[r * nv..(r + 1) * nv];
                    drow.fill(0.0);
                    for c in 0..nx {
                        let v = fx[r * nx + c];
                        if v != 0.0 {
                            for (d, s) in drow.iter_mut().zip(&ss[c * nv..(c + 1) * nv]) {
                                *d += v * s;
                            }
                        }
                    }
                    for c in 0..nu {
                        drow[nx + c] += ws.fu[r * nu + c];
                    }
                }
            }
            for i in 0..ns {
                let hb = h * method.b(i);
                for (xv, kv) in self.x.iter_mut().zip(&self.k[i * nx..(i + 1) * nx]) {
                    *xv += hb * kv;
                }
                for (sv, dv) in self
                    .s
                    .iter_mut()
                    .zip(&ws.dk[i * nx * nv..(i + 1) * nx * nv])
                {
                    *sv += hb * dv;
                }
            }
        }

        // Backward: the adjoint kbar of every stage evaluation.
        ws.xbar.copy_from_slice(w);
        for step in (0..self.num_steps).rev() {
            for i in (0..ns).rev() {
                let node = step * ns + i;
                let hb = h * method.b(i);
                let (kbar_all, xbar) = (&mut ws.kbar, &ws.xbar);
                let kbar = &mut kbar_all[node * nx..(node + 1) * nx];
                for r in 0..nx {
                    kbar[r] = hb * xbar[r];
                }
                for l in i + 1..ns {
                    let a = method.a(l, i);
                    if a != 0.0 {
                        let xl = &ws.xbar_stage[l * nx..(l + 1) * nx];
                        for r in 0..nx {
                            kbar[r] += h * a * xl[r];
                        }
                    }
                }
                // f_x(X_i)' kbar_i.
                let fx = &ws.fx[node * nx * nx..(node + 1) * nx * nx];
                let xi = &mut ws.xbar_stage[i * nx..(i + 1) * nx];
                xi.fill(0.0);
                for r in 0..nx {
                    let kr = kbar[r];
                    if kr != 0.0 {
                        for c in 0..nx {
                            xi[c] += fx[r * nx + c] * kr;
                        }
                    }
                }
            }
            for i in 0..ns {
                for r in 0..nx {
                    ws.xbar[r] += ws.xbar_stage[i * nx + r];
                }
            }
        }

        // Sum of T' Hf T over the stage evaluations, T = [S_stage; 0 I].
        hess.fill(0.0);
        for node in 0..self.num_steps * ns {
            let xs = &ws.x[node * nx..(node + 1) * nx];
            let ss = &ws.s[node * nx * nv..(node + 1) * nx * nv];
            let kbar = &ws.kbar[node * nx..(node + 1) * nx];
            model.dynamics_hessian(xs, u, p, kbar, &mut ws.hf);
            // ht = Hf T: column c of T is (S_stage[:, c]; e_{c - nx} when c >= nx).
            for a in 0..nv {
                let hrow = &ws.hf[a * nv..(a + 1) * nv];
                for c in 0..nv {
                    let mut v = 0.0;
                    for b in 0..nx {
                        v += hrow[b] * ss[b * nv + c];
                    }
                    if c >= nx {
                        v += hrow[c];
                    }
                    ws.ht[a * nv + c] = v;
                }
            }
            // hess += T' ht.
            for r in 0..nv {
                for c in 0..nv {
                    let mut v = 0.0;
                    for b in 0..nx {
                        v += ss[b * nv + r] * ws.ht[b * nv + c];
                    }
                    if r >= nx {
                        v += ws.ht[r * nv + c];
                    }
                    hess[r * nv + c] += v;
                }
            }
        }
        // Exactly symmetric (the two triangles differ by rounding in the products above).
        for r in 0..nv {
            for c in 0..r {
                let v = 0.5 * (hess[r * nv + c] + hess[c * nv + r]);
                hess[r * nv + c] = v;
                hess[c * nv + r] = v;
            }
        }
    }
}
