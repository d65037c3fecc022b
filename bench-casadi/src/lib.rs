//! CasADi's generated C for the tray OCPs (`casadi/tray_casadi.c`, written by
//! `tools/casadi_jacobians.py`: the same functions as `tray_transport::controller::ocp` and
//! `ocp_reduced`, declared again with CasADi SX), called through its C interface, to compare
//! ocp-derive's generated Jacobians with. Each function computes the value and its dense
//! Jacobians in x and u, row-major, the layout of the Rust functions.

use std::os::raw::c_int;

/// CasADi's integer type in the generated code (`long long int`).
type CasadiInt = i64;

type Eval = unsafe extern "C" fn(
    arg: *const *const f64,
    res: *const *mut f64,
    iw: *mut CasadiInt,
    w: *mut f64,
    mem: c_int,
) -> c_int;
type Work = unsafe extern "C" fn(
    sz_arg: *mut CasadiInt,
    sz_res: *mut CasadiInt,
    sz_iw: *mut CasadiInt,
    sz_w: *mut CasadiInt,
) -> c_int;
type SparsityOut = unsafe extern "C" fn(i: CasadiInt) -> *const CasadiInt;

/// The CasADi functions: for each, its variant, its three C symbols (evaluation, work
/// sizes, output sparsity) and what it is.
macro_rules! casadi_functions {
    ($($variant:ident => $eval:ident, $work:ident, $sparsity:ident, $doc:literal;)*) => {
        extern "C" {
            $(
                fn $eval(a: *const *const f64, r: *const *mut f64, iw: *mut CasadiInt, w: *mut f64, mem: c_int) -> c_int;
                fn $work(a: *mut CasadiInt, r: *mut CasadiInt, iw: *mut CasadiInt, w: *mut CasadiInt) -> c_int;
                fn $sparsity(i: CasadiInt) -> *const CasadiInt;
            )*
        }

        /// The generated functions.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum Function {
            $(#[doc = $doc] $variant,)*
        }

        impl Function {
            fn symbols(self) -> (Eval, Work, SparsityOut) {
                match self {
                    $(Self::$variant => ($eval, $work, $sparsity),)*
                }
            }
        }
    };
}

casadi_functions! {
    PaperDynamics => paper_dynamics_jac, paper_dynamics_jac_work, paper_dynamics_jac_sparsity_out,
        "The paper formulation's dynamics (40 states, 8 inputs).";
    PaperResidual => paper_residual_jac, paper_residual_jac_work, paper_residual_jac_sparsity_out,
        "Its stage residual (49 rows).";
    ReducedDynamics => reduced_dynamics_jac, reduced_dynamics_jac_work, reduced_dynamics_jac_sparsity_out,
        "The reduced formulation's dynamics (24 states).";
    ReducedResidual => reduced_residual_jac, reduced_residual_jac_work, reduced_residual_jac_sparsity_out,
        "Its stage residual (49 rows).";
    ReducedConstraints => reduced_constraints_jac, reduced_constraints_jac_work, reduced_constraints_jac_sparsity_out,
        "Its general rows (26 contact rows, 8 tilt-limit rows).";
    PaperDynamicsSparse => paper_dynamics_jac_sparse, paper_dynamics_jac_sparse_work, paper_dynamics_jac_sparse_sparsity_out,
        "`PaperDynamics` with CasADi's sparse Jacobians (non-zeros only).";
    PaperResidualSparse => paper_residual_jac_sparse, paper_residual_jac_sparse_work, paper_residual_jac_sparse_sparsity_out,
        "`PaperResidual`, sparse.";
    ReducedDynamicsSparse => reduced_dynamics_jac_sparse, reduced_dynamics_jac_sparse_work, reduced_dynamics_jac_sparse_sparsity_out,
        "`ReducedDynamics`, sparse.";
    ReducedResidualSparse => reduced_residual_jac_sparse, reduced_residual_jac_sparse_work, reduced_residual_jac_sparse_sparsity_out,
        "`ReducedResidual`, sparse.";
    ReducedConstraintsSparse => reduced_constraints_jac_sparse, reduced_constraints_jac_sparse_work, reduced_constraints_jac_sparse_sparsity_out,
        "`ReducedConstraints`, sparse.";
}

/// The C compiler flags CasADi's code was built with.
pub const C_FLAGS: &str = env!("CASADI_C_FLAGS");

/// The generated Rust function of a dense CasADi function, through the `OcpModel` trait:
/// `(x, u, p, value, d/dx, d/du)`.
pub type Generated = fn(&[f64], &[f64], &[f64], &mut [f64], &mut [f64], &mut [f64]);

/// One compared function: the dense and the sparse CasADi variant, ocp-derive's full and
/// non-zeros-only function (what the SQP calls), and the sizes `(NX, NP, rows)` (NU = 8).
#[derive(Clone, Copy)]
pub struct Case {
    /// What it is, for tables.
    pub name: &'static str,
    /// CasADi, dense outputs.
    pub dense: Function,
    /// CasADi, its own sparse Jacobians.
    pub sparse: Function,
    /// ocp-derive, every entry written.
    pub ours: Generated,
    /// ocp-derive, the structural non-zeros only.
    pub ours_nonzeros: Generated,
    /// States.
    pub nx: usize,
    /// Parameters.
    pub np: usize,
    /// Output rows.
    pub rows: usize,
}

/// Inputs of both tray models.
pub const NU: usize = 8;

/// The five compared functions.
pub fn cases() -> [Case; 5] {
    use ocp_runtime::OcpModel;
    use tray_transport::controller::ocp::tray;
    use tray_transport::controller::ocp_reduced::tray_reduced;
    [
        Case {
            name: "paper dynamics (40 x 48)",
            dense: Function::PaperDynamics,
            sparse: Function::PaperDynamicsSparse,
            ours: |x, u, p, v, a, b| tray::Model.dynamics_jacobian(x, u, p, v, a, b),
            ours_nonzeros: |x, u, p, v, a, b| {
                tray::Model.dynamics_jacobian_nonzeros(x, u, p, v, a, b)
            },
            nx: 40,
            np: 570,
            rows: 40,
        },
        Case {
            name: "paper stage residual (49 x 48)",
            dense: Function::PaperResidual,
            sparse: Function::PaperResidualSparse,
            ours: |x, u, p, v, a, b| tray::Model.stage_residual_jacobian(x, u, p, v, a, b),
            ours_nonzeros: |x, u, p, v, a, b| {
                tray::Model.stage_residual_jacobian_nonzeros(x, u, p, v, a, b)
            },
            nx: 40,
            np: 570,
            rows: 49,
        },
        Case {
            name: "reduced dynamics (24 x 32)",
            dense: Function::ReducedDynamics,
            sparse: Function::ReducedDynamicsSparse,
            ours: |x, u, p, v, a, b| tray_reduced::Model.dynamics_jacobian(x, u, p, v, a, b),
            ours_nonzeros: |x, u, p, v, a, b| {
                tray_reduced::Model.dynamics_jacobian_nonzeros(x, u, p, v, a, b)
            },
            nx: 24,
            np: 1672,
            rows: 24,
        },
        Case {
            name: "reduced stage residual (49 x 32)",
            dense: Function::ReducedResidual,
            sparse: Function::ReducedResidualSparse,
            ours: |x, u, p, v, a, b| tray_reduced::Model.stage_residual_jacobian(x, u, p, v, a, b),
            ours_nonzeros: |x, u, p, v, a, b| {
                tray_reduced::Model.stage_residual_jacobian_nonzeros(x, u, p, v, a, b)
            },
            nx: 24,
            np: 1672,
            rows: 49,
        },
        Case {
            name: "reduced general rows (34 x 32)",
            dense: Function::ReducedConstraints,
            sparse: Function::ReducedConstraintsSparse,
            ours: |x, u, p, v, a, b| tray_reduced::Model.constraints_jacobian(x, u, p, v, a, b),
            ours_nonzeros: |x, u, p, v, a, b| {
                tray_reduced::Model.constraints_jacobian_nonzeros(x, u, p, v, a, b)
            },
            nx: 24,
            np: 1672,
            rows: 34,
        },
    ]
}

/// A fixed, generic point of length `n` (no zeros, no ones).
pub fn point(n: usize, seed: f64) -> Vec<f64> {
    (0..n).map(|i| ((i as f64 + 1.0) * seed).sin()).collect()
}

/// One CasADi function with its work arrays, allocated once.
#[derive(Debug)]
pub struct CasadiJacobian {
    eval: Eval,
    sparsity: SparsityOut,
    iw: Vec<CasadiInt>,
    w: Vec<f64>,
}

impl CasadiJacobian {
    /// The function `f` with work arrays of the sizes it asks for.
    pub fn new(f: Function) -> Self {
        let (eval, work, sparsity) = f.symbols();
        let (mut a, mut r, mut iw, mut w) = (0, 0, 0, 0);
        // SAFETY: the generated `_work` writes four integers.
        let status = unsafe { work(&mut a, &mut r, &mut iw, &mut w) };
        assert_eq!(status, 0, "casadi work query failed");
        assert!(a == 3 && r == 3, "three arguments and three results");
        Self {
            eval,
            sparsity,
            iw: vec![0; iw as usize],
            w: vec![0.0; w as usize],
        }
    }

    /// Number of entries the function writes into output `i` (0 value, 1 d/dx, 2 d/du):
    /// the non-zeros of its sparsity pattern (every entry for the dense functions).
    pub fn output_len(&self, i: usize) -> usize {
        // SAFETY: the generated `_sparsity_out` returns CasADi's pattern for i < 3:
        // `[rows, cols, 1]` when dense, else the compressed columns `[rows, cols,
        // colind[0..=cols], row[..]]` (colind[0] = 0).
        unsafe {
            let sp = (self.sparsity)(i as CasadiInt);
            let (rows, cols) = (*sp as usize, *sp.add(1) as usize);
            if *sp.add(2) == 1 {
                rows * cols
            } else {
                *sp.add(2 + cols) as usize
            }
        }
    }

    /// `(value, d/dx, d/du)` at `(x, u, p)` into the three buffers (row-major Jacobians).
    /// The slices must have the function's sizes (checked by the caller's types in the
    /// benches; a short slice is undefined behaviour in the C code, hence `unsafe`).
    ///
    /// # Safety
    /// Every slice must hold at least as many entries as the function reads or writes.
    pub unsafe fn eval(
        &mut self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        value: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        let args = [x.as_ptr(), u.as_ptr(), p.as_ptr()];
        let res = [value.as_mut_ptr(), jac_x.as_mut_ptr(), jac_u.as_mut_ptr()];
        let status = (self.eval)(
            args.as_ptr(),
            res.as_ptr(),
            self.iw.as_mut_ptr(),
            self.w.as_mut_ptr(),
            0,
        );
        debug_assert_eq!(status, 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same(a: &[f64], b: &[f64], what: &str) {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= 1e-12 * (1.0 + x.abs()),
                "{what}[{i}]: {x} vs {y}"
            );
        }
    }

    /// CasADi's dense functions and the generated Rust ones agree at several points: the
    /// two sides of the benchmark compute the same thing.
    #[test]
    fn casadi_and_ocp_derive_compute_the_same_jacobians() {
        for seed in [0.37, 1.13, 2.71] {
            for c in cases() {
                let (x, u, p) = (
                    point(c.nx, seed),
                    point(NU, seed * 0.7),
                    point(c.np, seed * 0.3),
                );
                let (mut v, mut jx, mut ju) = (
                    vec![0.0; c.rows],
                    vec![0.0; c.rows * c.nx],
                    vec![0.0; c.rows * NU],
                );
                let (mut w, mut kx, mut ku) = (v.clone(), jx.clone(), ju.clone());
                (c.ours)(&x, &u, &p, &mut v, &mut jx, &mut ju);
                let mut cas = CasadiJacobian::new(c.dense);
                // SAFETY: the buffers have the function's sizes.
                unsafe { cas.eval(&x, &u, &p, &mut w, &mut kx, &mut ku) };
                same(&v, &w, &format!("{} value", c.name));
                same(&jx, &kx, &format!("{} d/dx", c.name));
                same(&ju, &ku, &format!("{} d/du", c.name));
            }
        }
    }
}
