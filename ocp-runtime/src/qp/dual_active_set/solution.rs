//! The solver's result written into a [`QpSolution`]: inputs and states, multipliers of
//! both sides of every row, soft slacks, and the costates by the backward recursion of
//! stationarity in `x` (with the signs of [`crate::qp::kkt_residuals`]).

// Index loops mirror the stage/row notation.
#![allow(clippy::needless_range_loop)]

use super::working_set::Mode;
use super::{DualActiveSet, Row, RowState};
use crate::linalg::dense;
use crate::qp::{OcpQp, QpSolution};

impl DualActiveSet {
    /// Writes the primal point, multipliers, slacks and costates into `sol`.
    pub(super) fn write_solution(&self, qp: &OcpQp, sol: &mut QpSolution) {
        let d = &qp.dims;
        let (nn, nx, nu) = (d.n, d.nx, d.nu);
        sol.x[0].copy_from(&qp.x0);
        for k in 0..nn {
            sol.u[k]
                .as_mut_slice()
                .copy_from_slice(&self.u[k * nu..(k + 1) * nu]);
            sol.x[k + 1]
                .as_mut_slice()
                .copy_from_slice(&self.x[(k + 1) * nx..(k + 2) * nx]);
        }
        for k in 0..=nn {
            sol.lam_lower[k].fill(0.0);
            sol.lam_upper[k].fill(0.0);
            sol.sl[k].fill(0.0);
            sol.su[k].fill(0.0);
        }
        let mut put = |row: &Row, sigma: f64, lam: f64| {
            let l = lam.max(0.0);
            if sigma > 0.0 {
                sol.lam_upper[row.k][row.i] = l;
            } else {
                sol.lam_lower[row.k][row.i] = l;
            }
        };
        for j in 0..self.ws.len {
            let row = &self.rows[self.ws.row[j]];
            match self.ws.mode[j] {
                Mode::Equality => {
                    // A free multiplier: its sign picks the side.
                    let l = self.ws.lambda[j];
                    put(row, self.ws.sigma[j] * l.signum(), l.abs());
                }
                _ => put(row, self.ws.sigma[j], self.ws.lambda[j]),
            }
        }
        for (r, row) in self.rows.iter().enumerate() {
            if let RowState::AtPenalty { sigma, rho } = self.state[r] {
                put(row, sigma, rho);
            }
        }
        // Slacks: the violations of the soft rows.
        for (r, row) in self.rows.iter().enumerate() {
            if let Some(j) = row.soft {
                let v = self.val[r];
                sol.sl[row.k][j] = (row.lb - v).max(0.0);
                sol.su[row.k][j] = (v - row.ub).max(0.0);
            }
        }
        // Costates: pi_{k-1} = Q_k x_k + q_k + S_k' u_k + A_k' pi_k + constraint terms.
        let isa = self.cond.isa;
        for k in (1..=nn).rev() {
            let nuk = d.nu_at(k);
            let (left, right) = sol.pi.split_at_mut(k);
            let p = left[k - 1].as_mut_slice();
            p.copy_from_slice(qp.q_grad[k].as_slice());
            dense::gemv_add(
                isa,
                nx,
                nx,
                qp.q_hess[k].as_slice(),
                nx,
                sol.x[k].as_slice(),
                p,
            );
            for i in 0..nx {
                p[i] += sol.lam_upper[k][nuk + i] - sol.lam_lower[k][nuk + i];
            }
            if k < nn {
                dense::gemv_t_add(
                    isa,
                    nu,
                    nx,
                    qp.s_cross[k].as_slice(),
                    nu,
                    sol.u[k].as_slice(),
                    p,
                );
                dense::gemv_t_add(isa, nx, nx, qp.a[k].as_slice(), nx, right[0].as_slice(), p);
            }
            for gr in 0..d.ng[k] {
                let l = sol.lam_upper[k][nuk + nx + gr] - sol.lam_lower[k][nuk + nx + gr];
                if l != 0.0 {
                    for i in 0..nx {
                        p[i] += qp.c[k][(gr, i)] * l;
                    }
                }
            }
        }
    }
}
