//! Shifting the plan and the QP warm start one stage forward between sampling instants.

use nalgebra::DVector;

use super::SqpRti;
use crate::integrator::DiscreteDynamics;
use crate::model::OcpModel;
use crate::qp::QpSolver;

impl<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> SqpRti<M, D, Q> {
    /// Shifts the plan one stage: `x_k <- x_{k+1}` (`k < N`), `u_k <- u_{k+1}`
    /// (`k < N - 1`), `u_{N-1}` repeated, `x_N <- F(x_{N-1}, u_{N-1}, p_{N-1})` with the
    /// new data. The QP multipliers and slacks shift alike (the last stages keep theirs)
    /// and the primal step is reset to zero, so that the warm start is the previous
    /// solution seen one interval later. Allocates nothing.
    pub(super) fn shift(&mut self) {
        let (n, nx, nu, np) = (self.mem.n, M::NX, M::NU, M::NP);
        self.mem.x.copy_within(nx.., 0);
        if n > 1 {
            self.mem.u.copy_within(nu.., 0);
        }
        {
            let (head, x_n) = self.mem.x.split_at_mut(n * nx);
            let x_last = &head[(n - 1) * nx..];
            let u_last = &self.mem.u[(n - 1) * nu..n * nu];
            let p_last = &self.mem.p[(n - 1) * np..n * np];
            self.dynamics
                .simulate(&self.model, x_last, u_last, p_last, &mut x_n[..nx]);
        }
        if !self.mem.x[n * nx..].iter().all(|v| v.is_finite()) {
            // A diverging simulation of the appended interval: repeat the last state.
            self.mem.x.copy_within((n - 1) * nx..n * nx, n * nx);
        }

        let sol = &mut self.qp_sol;
        shift_stages(&mut sol.pi);
        shift_stages(&mut sol.lam_lower);
        shift_stages(&mut sol.lam_upper);
        shift_stages(&mut sol.sl);
        shift_stages(&mut sol.su);
        for v in sol.x.iter_mut().chain(sol.u.iter_mut()) {
            v.fill(0.0);
        }
        let m = &mut self.multipliers;
        shift_stages(&mut m.pi);
        shift_stages(&mut m.lam_lower);
        shift_stages(&mut m.lam_upper);
    }
}

/// `v[k] <- v[k + 1]` wherever the two stages have the same size; the others keep
/// their values.
fn shift_stages(v: &mut [DVector<f64>]) {
    for k in 0..v.len().saturating_sub(1) {
        let (head, tail) = v.split_at_mut(k + 1);
        if head[k].len() == tail[0].len() {
            head[k].copy_from(&tail[0]);
        }
    }
}
