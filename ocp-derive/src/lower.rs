//! Lowering of one role function into a DAG with its value and Jacobian nodes.

use std::collections::HashMap;

use crate::check::RoleSig;
use crate::dag::{Dag, NodeId};
use crate::diff::{self, Mode};
use crate::interp::{Interp, Value};
use crate::parse::{Arg, Module, Role};
use crate::shape::StructInfo;

/// A role function as a graph: outputs, `jac[i][j] = d out_i / d (x, u)_j` and, when asked
/// for, the weighted Hessian `hess[j][k] = d^2 (sum_i w_i out_i) / d (x, u)_j d (x, u)_k`.
pub struct Lowered {
    pub role: Role,
    pub dag: Dag,
    pub outputs: Vec<NodeId>,
    /// Rows over outputs, columns over x (NX) then u (NU; absent for the terminal roles).
    pub jac: Vec<Vec<NodeId>>,
    pub mode: Mode,
    /// Symmetric, over the Jacobian's columns. The weights `w` are DAG variables after x, u
    /// and p ([`Dims::first_weight`]); a cost has the single weight 1 (no variable).
    pub hess: Option<Vec<Vec<NodeId>>>,
}

/// Sizes of the three argument structs.
#[derive(Debug, Clone, Copy)]
pub struct Dims {
    pub nx: usize,
    pub nu: usize,
    pub np: usize,
}

impl Dims {
    pub fn of(structs: &HashMap<Arg, StructInfo>) -> Dims {
        let size = |a| structs.get(&a).map_or(0, |s: &StructInfo| s.size);
        Dims {
            nx: size(Arg::State),
            nu: size(Arg::Input),
            np: size(Arg::Params),
        }
    }

    /// First DAG variable of the output weights of a weighted Hessian (after x, u, p).
    pub fn first_weight(self) -> usize {
        self.nx + self.nu + self.np
    }

    /// First DAG variable of an argument struct: x, then u, then p.
    fn first_var(self, a: Arg) -> u32 {
        let first = match a {
            Arg::State => 0,
            Arg::Input => self.nx,
            Arg::Params => self.nx + self.nu,
        };
        u32::try_from(first).expect("model has fewer than 2^32 variables")
    }
}

/// Evaluates a role function symbolically and differentiates it, twice when `hessian` is set.
pub fn lower(
    module: &Module,
    structs: &HashMap<Arg, StructInfo>,
    sig: &RoleSig,
    dims: Dims,
    hessian: bool,
) -> syn::Result<Lowered> {
    let mut interp = Interp::new(module, structs);
    let args = sig
        .args
        .iter()
        .map(|&a| interp.struct_of_vars(a, dims.first_var(a)))
        .collect();
    let at = &module.fns[sig.role.name()].sig.ident;
    let value: Value = interp.call(sig.role.name(), args, at)?;
    let mut outputs = Vec::with_capacity(sig.outputs);
    value.flatten(&mut outputs);
    let mut dag = interp.dag;
    let ncols = if sig.role.has_input() {
        dims.nx + dims.nu
    } else {
        dims.nx
    };
    let wrt: Vec<NodeId> = (0..ncols)
        .map(|j| dag.var(u32::try_from(j).expect("fewer than 2^32 variables")))
        .collect();
    let (jac, mode) = diff::jacobian(&mut dag, &outputs, &wrt);
    let hess = hessian.then(|| weighted_hessian(&mut dag, sig.role, &jac, &wrt, dims));
    Ok(Lowered {
        role: sig.role,
        dag,
        outputs,
        jac,
        mode,
        hess,
    })
}

/// The Hessian of `sum_i w_i out_i` from the Jacobian rows: the gradient `sum_i w_i jac[i]`
/// differentiated once more (forward or reverse, whichever is smaller), symmetrised so that
/// `hess[j][k]` and `hess[k][j]` are the same node.
fn weighted_hessian(
    dag: &mut Dag,
    role: Role,
    jac: &[Vec<NodeId>],
    wrt: &[NodeId],
    dims: Dims,
) -> Vec<Vec<NodeId>> {
    let gradient: Vec<NodeId> = if role.is_cost() {
        jac[0].clone()
    } else {
        let first = dims.first_weight();
        let weights: Vec<NodeId> = (0..jac.len())
            .map(|i| dag.var(u32::try_from(first + i).expect("fewer than 2^32 variables")))
            .collect();
        (0..wrt.len())
            .map(|j| {
                let mut acc = dag.num(0.0);
                for (row, &w) in jac.iter().zip(&weights) {
                    let term = dag.mul(w, row[j]);
                    acc = dag.add(acc, term);
                }
                acc
            })
            .collect()
    };
    let (mut hess, _) = diff::jacobian(dag, &gradient, wrt);
    // Both triangles hold mathematically equal entries; keep the lower one's node.
    #[allow(clippy::needless_range_loop)] // (j, k) and (k, j) of one matrix
    for j in 0..wrt.len() {
        for k in 0..j {
            hess[k][j] = hess[j][k];
        }
    }
    hess
}
