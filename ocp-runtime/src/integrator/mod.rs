//! Discretisation of the continuous-time dynamics: the map `x_{k+1} = F(x_k, u_k, p_k)`
//! over one shooting interval and its exact sensitivities `dF/dx`, `dF/du`.
//!
//! [`Erk`] is an explicit Runge-Kutta integrator (explicit Euler or the classical RK4)
//! with a fixed number of substeps. Its sensitivities are propagated forward through the
//! stages, as acados's ERK does: with `S = [dx/dx0  dx/du]` (nx x (nx + nu)) and stage
//! states `X_i = x + h sum_j a_ij K_j`,
//!
//! ```text
//! K_i  = f(X_i, u, p)
//! dK_i = f_x(X_i) (S + h sum_j a_ij dK_j) + [0  f_u(X_i)]
//! x   <- x + h sum_i b_i K_i,      S <- S + h sum_i b_i dK_i
//! ```
//!
//! which is the exact derivative of the discrete map (internal numerical
//! differentiation), not an approximation of the derivative of the exact flow. The
//! products with `f_x`, `f_u` skip their structural zeros (the model's sparsity consts).
//!
//! [`AffineErk`] wraps an [`Erk`] for models whose dynamics are affine in `(x, u)` at
//! fixed parameters: their map's Jacobians depend on `p` alone and are reused while `p`
//! stays the same (one sensitivity integration per SQP step when `p` is held over the
//! horizon).
//!
//! Second derivatives of the map, `sum_i w_i d^2 F_i / d(x, u)^2` for the exact-Hessian
//! SQP, come from a forward sweep that stores every stage point, a backward (adjoint)
//! sweep for the weights of every stage evaluation, and the model's weighted Hessians at
//! the stage points (see `second_order.rs`).
//!
//! A user-supplied discrete map implements [`DiscreteDynamics`] directly.
//!
//! Matrices are row-major slices, `jac[i * ncols + j] = d F_i / d in_j`. All buffers are
//! allocated by the constructor; integrating allocates nothing.

mod second_order;

use std::marker::PhantomData;

use crate::error::Error;
use crate::model::OcpModel;

/// A discrete-time dynamics map `x_next = F(x, u, p)` with exact sensitivities.
///
/// Implemented by [`Erk`] for every [`OcpModel`]; implement it yourself for a map you
/// know in closed form (an exact discretisation, a hand-written integrator, ...). The
/// model is passed in so that one integrator object can serve the solver that owns the
/// model. Slices have the model's lengths (`x`: NX, `u`: NU, `p`: NP, `x_next`: NX,
/// `jac_x`: NX x NX, `jac_u`: NX x NU, row-major); other lengths are a caller bug.
/// Implementations must not allocate.
pub trait DiscreteDynamics<M: OcpModel> {
    /// Writes `F(x, u, p)` into `x_next`.
    fn simulate(&mut self, model: &M, x: &[f64], u: &[f64], p: &[f64], x_next: &mut [f64]);

    /// Writes `F(x, u, p)` into `x_next` and its Jacobians `dF/dx` into `jac_x` and
    /// `dF/du` into `jac_u` (row-major).
    #[allow(clippy::too_many_arguments)]
    fn simulate_with_sensitivities(
        &mut self,
        model: &M,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        x_next: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    );

    /// Whether `dF/dx` and `dF/du` at the parameters `p` are, bit for bit, the ones the
    /// latest [`Self::simulate_with_sensitivities`] call wrote, at every `(x, u)`.
    ///
    /// When it answers `true`, a caller that kept the latest Jacobians may call
    /// [`Self::simulate`] alone and reuse them (the SQP linearisation copies the previous
    /// stage's `A_k`, `B_k` instead of integrating and transposing them again). The
    /// default answers `false`: the Jacobians are recomputed at every call. Must not
    /// allocate.
    fn sensitivities_repeat(&self, p: &[f64]) -> bool {
        let _ = p;
        false
    }

    /// Whether [`Self::weighted_hessian`] gives second derivatives. The default answers
    /// `false`; solvers that need them refuse such a map at construction.
    fn has_hessian(&self, model: &M) -> bool {
        let _ = model;
        false
    }

    /// Writes the weighted Hessian `sum_i w_i d^2 F_i / d(x, u)^2` (`w`: NX) into `hess`
    /// ((NX + NU) x (NX + NU), row-major, symmetric). The default (no second derivatives,
    /// see [`Self::has_hessian`]) fills it with NaN. Must not allocate.
    #[allow(clippy::too_many_arguments)]
    fn weighted_hessian(
        &mut self,
        model: &M,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        w: &[f64],
        hess: &mut [f64],
    ) {
        let _ = (model, x, u, p, w);
        hess.fill(f64::NAN);
    }
}

/// The Butcher tableau of an explicit Runge-Kutta method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErkMethod {
    /// Explicit (forward) Euler, order 1, one stage.
    Euler,
    /// The classical fourth-order Runge-Kutta method, four stages.
    Rk4,
}

impl ErkMethod {
    /// Number of stages.
    pub const fn stages(self) -> usize {
        match self {
            ErkMethod::Euler => 1,
            ErkMethod::Rk4 => 4,
        }
    }

    /// Coefficient `a_ij` (stage `i` from stage `j < i`) of the tableau.
    const fn a(self, i: usize, j: usize) -> f64 {
        match self {
            ErkMethod::Euler => 0.0,
            ErkMethod::Rk4 => {
                if j + 1 == i && i < 3 {
                    0.5
                } else if j + 1 == i && i == 3 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// Weight `b_i` of the tableau.
    const fn b(self, i: usize) -> f64 {
        match self {
            ErkMethod::Euler => 1.0,
            ErkMethod::Rk4 => {
                if i == 0 || i == 3 {
                    1.0 / 6.0
                } else {
                    1.0 / 3.0
                }
            }
        }
    }
}

/// Explicit Runge-Kutta integrator over one shooting interval of length `dt` split into
/// `num_steps` equal substeps, with forward sensitivities (see the module docs).
///
/// Holds its workspace, sized for `M` at construction (about `(stages + 3) * NX * (NX + NU)`
/// doubles); integrating allocates nothing. Time-invariant over the interval: `u` and `p`
/// are held constant (zero-order hold).
#[derive(Debug, Clone)]
pub struct Erk<M: OcpModel> {
    method: ErkMethod,
    dt: f64,
    num_steps: usize,
    /// Current state of the substep loop (NX).
    x: Vec<f64>,
    /// Current sensitivity `[dx/dx0 dx/du]` (NX x NV, row-major).
    s: Vec<f64>,
    /// Stage state (NX).
    x_stage: Vec<f64>,
    /// Stage sensitivity (NX x NV).
    s_stage: Vec<f64>,
    /// Stage derivatives `K_i` (stages x NX).
    k: Vec<f64>,
    /// Stage derivative sensitivities `dK_i` (stages x NX x NV).
    dk: Vec<f64>,
    /// `f_x` at the stage point (NX x NX).
    fx: Vec<f64>,
    /// `f_u` at the stage point (NX x NU).
    fu: Vec<f64>,
    /// Columns of the structural non-zeros of `f_x`, row by row (sorted, no repeats).
    nz_x: Vec<usize>,
    /// Start of each row's columns in `nz_x` (NX + 1 entries).
    nz_x_start: Vec<usize>,
    /// Workspace of the second derivatives.
    second: second_order::Workspace,
    _model: PhantomData<fn() -> M>,
}

impl<M: OcpModel> Erk<M> {
    /// An integrator of the given method over `dt` seconds with `num_steps` substeps.
    ///
    /// Allocates its workspace. Fails if `dt` is not finite and positive or `num_steps`
    /// is zero.
    pub fn new(method: ErkMethod, dt: f64, num_steps: usize) -> Result<Self, Error> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::InvalidSetting {
                name: "dt",
                reason: "the interval length must be finite and > 0",
            });
        }
        if num_steps == 0 {
            return Err(Error::InvalidSetting {
                name: "num_steps",
                reason: "at least one substep is needed",
            });
        }
        let (nx, nu) = (M::NX, M::NU);
        let nv = nx + nu;
        let ns = method.stages();
        let mut nz_x = M::DYNAMICS_JAC_X.nonzeros.to_vec();
        nz_x.sort_unstable();
        nz_x.dedup();
        let mut nz_x_start = vec![0; nx + 1];
        for &(r, _) in &nz_x {
            nz_x_start[r + 1] += 1;
        }
        for r in 0..nx {
            nz_x_start[r + 1] += nz_x_start[r];
        }
        Ok(Self {
            method,
            dt,
            num_steps,
            x: vec![0.0; nx],
            s: vec![0.0; nx * nv],
            x_stage: vec![0.0; nx],
            s_stage: vec![0.0; nx * nv],
            k: vec![0.0; ns * nx],
            dk: vec![0.0; ns * nx * nv],
            fx: vec![0.0; nx * nx],
            fu: vec![0.0; nx * nu],
            nz_x: nz_x.iter().map(|&(_, c)| c).collect(),
            nz_x_start,
            second: second_order::Workspace::new(nx, nu, ns, num_steps),
            _model: PhantomData,
        })
    }

    /// Explicit Euler over `dt` with `num_steps` substeps.
    pub fn euler(dt: f64, num_steps: usize) -> Result<Self, Error> {
        Self::new(ErkMethod::Euler, dt, num_steps)
    }

    /// Classical RK4 over `dt` with `num_steps` substeps.
    pub fn rk4(dt: f64, num_steps: usize) -> Result<Self, Error> {
        Self::new(ErkMethod::Rk4, dt, num_steps)
    }

    /// Interval length in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Number of substeps per interval.
    pub fn num_steps(&self) -> usize {
        self.num_steps
    }

    /// The Runge-Kutta method.
    pub fn method(&self) -> ErkMethod {
        self.method
    }

    /// Stage state `X_i = x + h sum_{j<i} a_ij K_j` into `x_stage`.
    fn stage_state(&mut self, i: usize, h: f64) {
        let nx = M::NX;
        self.x_stage.copy_from_slice(&self.x);
        for j in 0..i {
            let a = self.method.a(i, j);
            if a != 0.0 {
                let kj = &self.k[j * nx..(j + 1) * nx];
                for (xs, kv) in self.x_stage.iter_mut().zip(kj) {
                    *xs += h * a * kv;
                }
            }
        }
    }
}

impl<M: OcpModel> DiscreteDynamics<M> for Erk<M> {
    /// Second derivatives need the model's (`#[ocp(hessians)]`).
    fn has_hessian(&self, model: &M) -> bool {
        let _ = model;
        M::HAS_HESSIANS
    }

    fn weighted_hessian(
        &mut self,
        model: &M,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        w: &[f64],
        hess: &mut [f64],
    ) {
        self.second_order(model, x, u, p, w, hess);
    }

    fn simulate(&mut self, model: &M, x: &[f64], u: &[f64], p: &[f64], x_next: &mut [f64]) {
        let nx = M::NX;
        let ns = self.method.stages();
        let h = self.dt / self.num_steps as f64;
        self.x.copy_from_slice(x);
        for _ in 0..self.num_steps {
            for i in 0..ns {
                self.stage_state(i, h);
                model.dynamics(&self.x_stage, u, p, &mut self.k[i * nx..(i + 1) * nx]);
            }
            for i in 0..ns {
                let hb = h * self.method.b(i);
                for (xv, kv) in self.x.iter_mut().zip(&self.k[i * nx..(i + 1) * nx]) {
                    *xv += hb * kv;
                }
            }
        }
        x_next.copy_from_slice(&self.x);
    }

    fn simulate_with_sensitivities(
        &mut self,
        model: &M,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        x_next: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        let (nx, nu) = (M::NX, M::NU);
        let nv = nx + nu;
        let ns = self.method.stages();
        let h = self.dt / self.num_steps as f64;
        let nz_u = M::DYNAMICS_JAC_U.nonzeros;

        self.x.copy_from_slice(x);
        // S = [I 0], row by row.
        for (r, row) in self.s.chunks_exact_mut(nv.max(1)).enumerate() {
            row.fill(0.0);
            row[r] = 1.0;
        }
        for step in 0..self.num_steps {
            for i in 0..ns {
                // Stage point and its sensitivity S_stage = S + h sum_j a_ij dK_j (S
                // itself when no a_ij is non-zero: read in place, not copied).
                self.stage_state(i, h);
                let mut stage_is_s = true;
                for j in 0..i {
                    let a = self.method.a(i, j);
                    if a == 0.0 {
                        continue;
                    }
                    let dkj = &self.dk[j * nx * nv..(j + 1) * nx * nv];
                    if stage_is_s {
                        for ((sv, s), dv) in self.s_stage.iter_mut().zip(&self.s).zip(dkj) {
                            *sv = s + h * a * dv;
                        }
                        stage_is_s = false;
                    } else {
                        for (sv, dv) in self.s_stage.iter_mut().zip(dkj) {
                            *sv += h * a * dv;
                        }
                    }
                }
                // Only the structural non-zeros of f_x, f_u are read.
                model.dynamics_jacobian_nonzeros(
                    &self.x_stage,
                    u,
                    p,
                    &mut self.k[i * nx..(i + 1) * nx],
                    &mut self.fx,
                    &mut self.fu,
                );
                let s_stage = if stage_is_s { &self.s } else { &self.s_stage };
                // dK_i = f_x S_stage + [0 f_u], over the structural non-zeros only, row by
                // row: the first non-zero of a row sets it (as `0 + v s`, the sum the
                // zeroed row would give), the others add.
                let dki = &mut self.dk[i * nx * nv..(i + 1) * nx * nv];
                let first_stage = step == 0 && i == 0; // S_stage = [I 0]: f_x itself
                for (r, drow) in dki.chunks_exact_mut(nv.max(1)).enumerate() {
                    let nz_row = &self.nz_x[self.nz_x_start[r]..self.nz_x_start[r + 1]];
                    let fx_row = &self.fx[r * nx..(r + 1) * nx];
                    match nz_row.split_first() {
                        Some((&c0, rest)) if !first_stage => {
                            let (v, src) = (fx_row[c0], &s_stage[c0 * nv..(c0 + 1) * nv]);
                            for (d, s) in drow.iter_mut().zip(src) {
                                *d = 0.0 + v * s;
                            }
                            for &c in rest {
                                let (v, src) = (fx_row[c], &s_stage[c * nv..(c + 1) * nv]);
                                for (d, s) in drow.iter_mut().zip(src) {
                                    *d += v * s;
                                }
                            }
                        }
                        _ => {
                            drow.fill(0.0);
                            if first_stage {
                                for &c in nz_row {
                                    drow[c] = fx_row[c];
                                }
                            }
                        }
                    }
                }
                for &(r, c) in nz_u {
                    dki[r * nv + nx + c] += self.fu[r * nu + c];
                }
            }
            for i in 0..ns {
                let hb = h * self.method.b(i);
                for (xv, kv) in self.x.iter_mut().zip(&self.k[i * nx..(i + 1) * nx]) {
                    *xv += hb * kv;
                }
                for (sv, dv) in self
                    .s
                    .iter_mut()
                    .zip(&self.dk[i * nx * nv..(i + 1) * nx * nv])
                {
                    *sv += hb * dv;
                }
            }
        }
        x_next.copy_from_slice(&self.x);
        for r in 0..nx {
            jac_x[r * nx..(r + 1) * nx].copy_from_slice(&self.s[r * nv..r * nv + nx]);
            jac_u[r * nu..(r + 1) * nu].copy_from_slice(&self.s[r * nv + nx..(r + 1) * nv]);
        }
    }
}

/// An explicit Runge-Kutta discretisation for dynamics that are affine in `(x, u)` at
/// fixed parameters, `f(x, u, p) = A_c(p) x + B_c(p) u + c(p)`: its sensitivities depend
/// on `p` only, so they are computed once per distinct parameter vector and reused.
///
/// For such a model the Jacobians of the ERK map `F` are the same at every `(x, u)`
/// (Runge-Kutta methods are linear in `f`), so the cached ones are exact, not an
/// approximation: with the paper's parameters held over the horizon every stage of an
/// SQP linearisation shares one `p`, and the forward sensitivities (the bulk of the
/// integration cost) run once per step instead of once per stage. `F` itself is always
/// integrated (a few `f` evaluations). A model that is not affine gets stale Jacobians:
/// check it once with [`Self::affinity_defect`].
///
/// The cache is keyed on the parameters the dynamics read ([`OcpModel::DYNAMICS_PARAMS`];
/// all of them when the model does not say), so parameters that enter only the costs or the
/// constraints, such as stage-varying references, may differ between stages and still hit.
///
/// Allocates its workspace and the cache (NP + NX (NX + NU) doubles) at construction;
/// integrating allocates nothing.
#[derive(Debug, Clone)]
pub struct AffineErk<M: OcpModel> {
    erk: Erk<M>,
    /// Parameters the cached Jacobians belong to (NP; only the `key` runs are compared).
    p_cached: Vec<f64>,
    /// The runs `start..end` of parameter indices the dynamics read.
    key: Vec<std::ops::Range<usize>>,
    /// `dF/dx` at `p_cached` (NX x NX, row-major).
    jac_x: Vec<f64>,
    /// `dF/du` at `p_cached` (NX x NU, row-major).
    jac_u: Vec<f64>,
    /// Whether the cache holds the Jacobians of some `p`.
    valid: bool,
    /// Sensitivity integrations run (cache misses) since construction.
    misses: usize,
}

impl<M: OcpModel> AffineErk<M> {
    /// Wraps `erk` (its method, interval and substeps) with the Jacobian cache.
    pub fn new(erk: Erk<M>) -> Self {
        Self {
            erk,
            p_cached: vec![0.0; M::NP],
            key: parameter_runs(M::DYNAMICS_PARAMS, M::NP),
            jac_x: vec![0.0; M::NX * M::NX],
            jac_u: vec![0.0; M::NX * M::NU],
            valid: false,
            misses: 0,
        }
    }

    /// The wrapped integrator.
    pub fn erk(&self) -> &Erk<M> {
        &self.erk
    }

    /// Number of sensitivity integrations run so far (calls whose `p` differed,
    /// bitwise, from the previous call's in a parameter the dynamics read).
    pub fn sensitivity_evaluations(&self) -> usize {
        self.misses
    }

    /// Largest entry-wise difference between the map's Jacobians at `(x1, u1)` and at
    /// `(x2, u2)` for the same `p`, relative to `1 + |entry|`: zero up to rounding exactly
    /// when the model is affine in `(x, u)` there. Allocates (a check, not for the loop).
    #[allow(clippy::too_many_arguments)]
    pub fn affinity_defect(
        &mut self,
        model: &M,
        x1: &[f64],
        u1: &[f64],
        x2: &[f64],
        u2: &[f64],
        p: &[f64],
    ) -> f64 {
        let (nx, nu) = (M::NX, M::NU);
        let mut f = vec![0.0; nx];
        let (mut ax1, mut bu1) = (vec![0.0; nx * nx], vec![0.0; nx * nu]);
        let (mut ax2, mut bu2) = (vec![0.0; nx * nx], vec![0.0; nx * nu]);
        self.erk
            .simulate_with_sensitivities(model, x1, u1, p, &mut f, &mut ax1, &mut bu1);
        self.erk
            .simulate_with_sensitivities(model, x2, u2, p, &mut f, &mut ax2, &mut bu2);
        ax1.iter()
            .zip(&ax2)
            .chain(bu1.iter().zip(&bu2))
            .map(|(a, b)| (a - b).abs() / (1.0 + a.abs()))
            .fold(0.0, f64::max)
    }
}

impl<M: OcpModel> AffineErk<M> {
    /// Whether the cache holds the Jacobians of exactly `p` (bitwise comparison of the
    /// parameters the dynamics read: the same values, not merely close ones).
    fn cache_hit(&self, p: &[f64]) -> bool {
        self.valid
            && p.len() == self.p_cached.len()
            && self
                .key
                .iter()
                .all(|r| crate::linalg::bitwise_equal(&self.p_cached[r.clone()], &p[r.clone()]))
    }
}

impl<M: OcpModel> DiscreteDynamics<M> for AffineErk<M> {
    fn simulate(&mut self, model: &M, x: &[f64], u: &[f64], p: &[f64], x_next: &mut [f64]) {
        self.erk.simulate(model, x, u, p, x_next);
    }

    /// The map of affine dynamics is affine: its Hessian is zero.
    fn has_hessian(&self, model: &M) -> bool {
        let _ = model;
        true
    }

    fn weighted_hessian(
        &mut self,
        model: &M,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        w: &[f64],
        hess: &mut [f64],
    ) {
        let _ = (model, x, u, p, w);
        hess.fill(0.0);
    }

    /// `true` exactly when `p` equals (bitwise) the parameters of the cached Jacobians:
    /// every call writes the cached ones, and the cache changes only on a miss.
    fn sensitivities_repeat(&self, p: &[f64]) -> bool {
        self.cache_hit(p)
    }

    fn simulate_with_sensitivities(
        &mut self,
        model: &M,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        x_next: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        if self.cache_hit(p) {
            self.erk.simulate(model, x, u, p, x_next);
        } else {
            self.erk.simulate_with_sensitivities(
                model,
                x,
                u,
                p,
                x_next,
                &mut self.jac_x,
                &mut self.jac_u,
            );
            self.p_cached.copy_from_slice(p);
            self.valid = true;
            self.misses += 1;
        }
        copy_rows(jac_x, &self.jac_x, M::NX);
        copy_rows(jac_u, &self.jac_u, M::NU);
    }
}

/// The ascending indices `used` (all of `0..np` when `None`) as maximal runs of
/// consecutive indices.
fn parameter_runs(used: Option<&[usize]>, np: usize) -> Vec<std::ops::Range<usize>> {
    let Some(used) = used else {
        return std::iter::once(0..np).filter(|r| !r.is_empty()).collect();
    };
    let mut runs: Vec<std::ops::Range<usize>> = Vec::new();
    for &i in used.iter().filter(|&&i| i < np) {
        match runs.last_mut() {
            Some(r) if r.end == i => r.end = i + 1,
            _ => runs.push(i..i + 1),
        }
    }
    runs
}

/// `dst.copy_from_slice(src)` in rows of `len` entries: copies below glibc's `rep movsb`
/// threshold (2 KiB) take the vector path, about as fast as one long copy and a small
/// fraction of its instruction count.
fn copy_rows(dst: &mut [f64], src: &[f64], len: usize) {
    for (d, s) in dst.chunks_mut(len.max(1)).zip(src.chunks(len.max(1))) {
        d.copy_from_slice(s);
    }
}
