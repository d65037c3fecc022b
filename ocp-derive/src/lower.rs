//! Lowering of one role function into a DAG with its value and Jacobian nodes.

use std::collections::HashMap;

use crate::check::RoleSig;
use crate::dag::{Dag, NodeId};
use crate::diff::{self, Mode};
use crate::interp::{Interp, Value};
use crate::parse::{Arg, Module, Role};
use crate::shape::StructInfo;

/// A role function as a graph: outputs and `jac[i][j] = d out_i / d (x, u)_j`.
pub struct Lowered {
    pub role: Role,
    pub dag: Dag,
    pub outputs: Vec<NodeId>,
    /// Rows over outputs, columns over x (NX) then u (NU; absent for the terminal residual).
    pub jac: Vec<Vec<NodeId>>,
    pub mode: Mode,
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

/// Evaluates a role function symbolically and differentiates it.
pub fn lower(
    module: &Module,
    structs: &HashMap<Arg, StructInfo>,
    sig: &RoleSig,
    dims: Dims,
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
    Ok(Lowered {
        role: sig.role,
        dag,
        outputs,
        jac,
        mode,
    })
}
