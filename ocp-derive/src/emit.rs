//! Code generation: straight-line `f64` code, one temporary per live DAG node.
//!
//! Variables are read as `x[i]`, `u[i]`, `p[i]` from fixed-size arrays, constants are inlined,
//! every other live node becomes one temporary (declared in groups, assigned once), except
//! products fused into the sum that is their only use; outputs and the Jacobians are written
//! into flat row-major arrays. Each Jacobian has two cores: one writes its structural
//! non-zeros only (what the solver calls), the other every entry once, in memory order (the
//! dense API). Structural zeros are never computed.

use std::collections::HashMap;

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use crate::dag::{Binary, Dag, Node, NodeId, Unary};
use crate::lower::{Dims, Lowered};
use crate::parse::{Arg, Role};
use crate::shape::{Shape, StructInfo};

/// Lints that straight-line generated code trips and that say nothing about the user's code.
fn allow() -> TokenStream {
    quote!(#[allow(unused_variables, unused_parens, clippy::all, clippy::pedantic, clippy::nursery)])
}

fn operand(dag: &Dag, id: NodeId, dims: Dims) -> TokenStream {
    match dag.node(id) {
        Node::Const(bits) => float(f64::from_bits(bits)),
        Node::Var(k) => {
            let k = k as usize;
            if k < dims.nx {
                let i = Literal::usize_unsuffixed(k);
                quote!(x[#i])
            } else if k < dims.nx + dims.nu {
                let i = Literal::usize_unsuffixed(k - dims.nx);
                quote!(u[#i])
            } else if k < dims.first_weight() {
                let i = Literal::usize_unsuffixed(k - dims.nx - dims.nu);
                quote!(p[#i])
            } else {
                let i = Literal::usize_unsuffixed(k - dims.first_weight());
                quote!(w[#i])
            }
        }
        _ => {
            let v = format_ident!("v{}", id);
            quote!(#v)
        }
    }
}

/// An `f64` literal token, parenthesised when negative; infinities and NaN by name.
pub fn float(v: f64) -> TokenStream {
    if v.is_nan() {
        quote!(f64::NAN)
    } else if v.is_infinite() {
        if v > 0.0 {
            quote!(f64::INFINITY)
        } else {
            quote!(f64::NEG_INFINITY)
        }
    } else if v < 0.0 {
        let l = Literal::f64_suffixed(-v);
        quote!((-#l))
    } else {
        let l = Literal::f64_suffixed(v);
        quote!(#l)
    }
}

/// Temporaries declared by one `let` in a generated body.
const LET_GROUP: usize = 256;

/// Straight-line code for `writes` (`target = node;`): one temporary for every live non-leaf
/// node, assigned in topological order, then the writes in order. (Placing each write right
/// after its assignment measured about 2x slower: grouped, adjacent stores vectorise.)
///
/// A product used once, by a sum or a difference, is fused into it: `__ocp_fma(a, b, c)`,
/// which is `a.mul_add(b, c)` where the build targets FMA hardware (`-C target-cpu=native`
/// on a current x86-64, aarch64) and `a * b + c`, the unfused expression, elsewhere.
fn body(dag: &Dag, writes: &[(TokenStream, NodeId)], dims: Dims) -> TokenStream {
    let live = dag.live(writes.iter().map(|w| w.1));
    let fused = fused_products(dag, &live, writes);
    let mut names = Vec::new();
    let mut assigns = TokenStream::new();
    for (id, &is_live) in live.iter().enumerate() {
        if !is_live || fused[id] {
            continue;
        }
        let id = id as NodeId;
        let o = |c: NodeId| operand(dag, c, dims);
        // The factors of a fused product.
        let factors = |c: NodeId| match dag.node(c) {
            Node::Binary(Binary::Mul, a, b) if fused[c as usize] => Some((o(a), o(b))),
            _ => None,
        };
        let rhs = match dag.node(id) {
            Node::Const(_) | Node::Var(_) => continue,
            Node::Unary(op, a) => {
                let a = o(a);
                match op {
                    Unary::Neg => quote!(-#a),
                    Unary::Sin => quote!(#a.sin()),
                    Unary::Cos => quote!(#a.cos()),
                    Unary::Tan => quote!(#a.tan()),
                    Unary::Exp => quote!(#a.exp()),
                    Unary::Ln => quote!(#a.ln()),
                    Unary::Sqrt => quote!(#a.sqrt()),
                    Unary::Tanh => quote!(#a.tanh()),
                    Unary::Abs => quote!(#a.abs()),
                    Unary::Signum => quote!(#a.signum()),
                }
            }
            Node::Binary(Binary::Add, a, b) if factors(b).is_some() || factors(a).is_some() => {
                match (factors(a), factors(b)) {
                    (_, Some((m1, m2))) => {
                        let a = o(a);
                        quote!(__ocp_fma(#m1, #m2, #a))
                    }
                    (Some((m1, m2)), None) => {
                        let b = o(b);
                        quote!(__ocp_fma(#m1, #m2, #b))
                    }
                    (None, None) => unreachable!("guarded"),
                }
            }
            Node::Binary(Binary::Sub, a, b) if factors(b).is_some() || factors(a).is_some() => {
                match (factors(a), factors(b)) {
                    (_, Some((m1, m2))) => {
                        let a = o(a);
                        quote!(__ocp_fma(-#m1, #m2, #a))
                    }
                    (Some((m1, m2)), None) => {
                        let b = o(b);
                        quote!(__ocp_fma(#m1, #m2, -#b))
                    }
                    (None, None) => unreachable!("guarded"),
                }
            }
            Node::Binary(op, a, b) => {
                let (a, b) = (o(a), o(b));
                match op {
                    Binary::Add => quote!(#a + #b),
                    Binary::Sub => quote!(#a - #b),
                    Binary::Mul => quote!(#a * #b),
                    Binary::Div => quote!(#a / #b),
                    Binary::Powf => quote!(#a.powf(#b)),
                    Binary::Atan2 => quote!(#a.atan2(#b)),
                    Binary::Min => quote!(#a.min(#b)),
                    Binary::Max => quote!(#a.max(#b)),
                }
            }
            Node::Powi(a, n) => {
                let a = o(a);
                let n = Literal::i32_unsuffixed(n);
                quote!(#a.powi(#n))
            }
            Node::IfLt(a, b, t, e) => {
                let (a, b, t, e) = (o(a), o(b), o(t), o(e));
                quote!(if #a < #b { #t } else { #e })
            }
        };
        let v = format_ident!("v{}", id);
        assigns.extend(quote!(#v = #rhs;));
        names.push(v);
    }
    // Temporaries are declared in groups and assigned afterwards, not one `let` per node: every
    // `let` opens a lexical scope nested in the previous one, and with debug info on LLVM's DWARF
    // writer recurses once per scope, which overflows rustc's stack on models of tens of
    // thousands of nodes. Grouped, the nesting depth is the node count over the group size.
    let mut out = TokenStream::new();
    for group in names.chunks(LET_GROUP) {
        let tys = group.iter().map(|_| quote!(f64));
        out.extend(quote!(let (#(#group,)*): (#(#tys,)*);));
    }
    out.extend(assigns);
    for (target, node) in writes {
        let t = operand(dag, *node, dims);
        out.extend(quote!(#target = #t;));
    }
    out
}

/// The products fused into the sum or difference that is their only use (see [`body`]):
/// for each live `a + b` or `a - b`, its second operand if that is a product used once,
/// else its first. A product that is also written out, or read twice, keeps its temporary.
fn fused_products(dag: &Dag, live: &[bool], writes: &[(TokenStream, NodeId)]) -> Vec<bool> {
    let mut uses = vec![0u32; live.len()];
    for (id, &is_live) in live.iter().enumerate() {
        if is_live {
            for c in crate::dag::children(dag.node(id as NodeId)) {
                uses[c as usize] += 1;
            }
        }
    }
    for w in writes {
        uses[w.1 as usize] += 1;
    }
    let fusable =
        |c: NodeId| matches!(dag.node(c), Node::Binary(Binary::Mul, _, _)) && uses[c as usize] == 1;
    let mut fused = vec![false; live.len()];
    for (id, &is_live) in live.iter().enumerate() {
        if !is_live {
            continue;
        }
        if let Node::Binary(Binary::Add | Binary::Sub, a, b) = dag.node(id as NodeId) {
            if fusable(b) {
                fused[b as usize] = true;
            } else if fusable(a) {
                fused[a as usize] = true;
            }
        }
    }
    fused
}

/// The fused multiply-add the generated bodies call (see [`body`]).
fn fma_helper() -> TokenStream {
    quote! {
        /// `a * b + c`: one rounding with FMA hardware enabled at build time, the plain
        /// expression otherwise (never a software `fma`).
        #[inline(always)]
        #[allow(dead_code)]
        fn __ocp_fma(a: f64, b: f64, c: f64) -> f64 {
            #[cfg(target_feature = "fma")]
            {
                a.mul_add(b, c)
            }
            #[cfg(not(target_feature = "fma"))]
            {
                a * b + c
            }
        }
    }
}

/// Names of the generated items of one role.
struct Names {
    role: Role,
}

impl Names {
    fn n(&self) -> Ident {
        Ident::new(
            match self.role {
                Role::Dynamics => "NX",
                Role::StageResidual => "NY",
                Role::TerminalResidual => "NYN",
                Role::Constraints => "NH",
                Role::TerminalConstraints => "NHN",
                Role::StageCost | Role::TerminalCost => unreachable!("costs are scalar"),
            },
            Span::call_site(),
        )
    }
    fn hess_core(&self) -> Ident {
        format_ident!("__ocp_{}_hessian", self.role.name())
    }
    fn hess_public(&self) -> Ident {
        format_ident!("{}_hessian", self.role.name())
    }
    fn hess_sparsity(&self) -> Ident {
        format_ident!("{}_HESS", self.role.name().to_uppercase())
    }
    fn value_core(&self) -> Ident {
        format_ident!("__ocp_{}_value", self.role.name())
    }
    fn jac_core(&self) -> Ident {
        format_ident!("__ocp_{}_jacobian", self.role.name())
    }
    fn dense_core(&self) -> Ident {
        format_ident!("__ocp_{}_jacobian_dense", self.role.name())
    }
    fn public(&self) -> Ident {
        format_ident!("{}_jacobian", self.role.name())
    }
    fn sparsity(&self, wrt: &str) -> Ident {
        format_ident!("{}_JAC_{}", self.role.name().to_uppercase(), wrt)
    }
    fn has_u(&self) -> bool {
        self.role.has_input()
    }
}

/// One Jacobian entry to write: its array (`jac_x` or `jac_u`), flat row-major index, node.
struct Entry {
    array: &'static str,
    index: usize,
    node: NodeId,
}

/// The structural non-zeros of the Jacobians, `jac_x[i * NX + j]` (and `jac_u[i * NU + j]`),
/// row by row: each row's `jac_x` entries, then its `jac_u` entries.
fn jacobian_entries(l: &Lowered, dims: Dims) -> Vec<Entry> {
    let mut entries = Vec::new();
    for (i, row) in l.jac.iter().enumerate() {
        for (j, &e) in row.iter().enumerate() {
            if l.dag.constant(e) == Some(0.0) {
                continue;
            }
            let (array, index) = if j < dims.nx {
                ("jac_x", i * dims.nx + j)
            } else {
                ("jac_u", i * dims.nu + (j - dims.nx))
            };
            entries.push(Entry {
                array,
                index,
                node: e,
            });
        }
    }
    entries
}

/// Every entry of the dense Jacobians: `jac_x` whole, then `jac_u` whole (without an input,
/// `jac_x` only), row-major.
fn dense_jacobian_entries(l: &Lowered, dims: Dims, has_u: bool) -> Vec<Entry> {
    let nu = if has_u { dims.nu } else { 0 };
    let mut entries = Vec::new();
    for (array, cols) in [("jac_x", 0..dims.nx), ("jac_u", dims.nx..dims.nx + nu)] {
        let width = cols.len();
        for (i, row) in l.jac.iter().enumerate() {
            for j in cols.clone() {
                entries.push(Entry {
                    array,
                    index: i * width + (j - cols.start),
                    node: row[j],
                });
            }
        }
    }
    entries
}

/// Zero runs at least this long in a dense Jacobian are written by one `fill` (a `memset`
/// the compiler vectorises to the CPU's widest stores) instead of entry by entry.
const ZERO_RUN: usize = 8;

/// Runs of at least this many entries that are consecutive parameters are written by one
/// `copy_from_slice` (a `memcpy`): the Jacobian of an affine map whose matrix is a parameter,
/// as in constraint rows H_x x + H_u u + h_0.
const COPY_RUN: usize = 16;

/// Index of parameter `id` in `p`, if it is one.
fn parameter(dag: &Dag, id: NodeId, dims: Dims) -> Option<usize> {
    match dag.node(id) {
        Node::Var(k) if (k as usize) >= dims.nx + dims.nu && (k as usize) < dims.first_weight() => {
            Some(k as usize - dims.nx - dims.nu)
        }
        _ => None,
    }
}

/// The writes of `entries`, each entry once: bulk operations for runs of consecutive
/// entries (a `fill(0.0)` of at least [`ZERO_RUN`] structural zeros, a `copy_from_slice` of
/// at least [`COPY_RUN`] consecutive parameters), and per-entry writes of the rest. (A zero
/// fill of the whole array followed by the non-zeros measured up to 1.3x slower on the tray's
/// 40-state dynamics, a second pass over the non-zeros' cache lines; every entry by its own
/// store left 1469 scalar zero stores in the same model, 80 ns of its 232 under native flags;
/// the reduced tray OCP's 34 rows of parameters, copied entry by entry, took 1.2 times
/// CasADi's time at `-O3`.)
fn bulk_writes(dag: &Dag, dims: Dims, entries: &[Entry]) -> (TokenStream, Writes) {
    let mut bulk = TokenStream::new();
    let mut rest = Vec::new();
    // The length of the run starting at `k` whose entries satisfy `next(prev, this)`.
    let run = |k: usize, next: &dyn Fn(&Entry, &Entry) -> bool| {
        let mut end = k + 1;
        while end < entries.len()
            && entries[end].array == entries[k].array
            && entries[end].index == entries[end - 1].index + 1
            && next(&entries[end - 1], &entries[end])
        {
            end += 1;
        }
        end - k
    };
    let zero = |e: &Entry| dag.constant(e.node) == Some(0.0);
    let mut k = 0;
    while k < entries.len() {
        let e = &entries[k];
        let array = format_ident!("{}", e.array);
        let a = Literal::usize_unsuffixed(e.index);
        if zero(e) {
            let len = run(k, &|_, b| zero(b));
            if len >= ZERO_RUN {
                let b = Literal::usize_unsuffixed(e.index + len);
                bulk.extend(quote!(#array[#a..#b].fill(0.0);));
                k += len;
                continue;
            }
        } else if let Some(first) = parameter(dag, e.node, dims) {
            let len = run(k, &|prev, this| match (
                parameter(dag, prev.node, dims),
                parameter(dag, this.node, dims),
            ) {
                (Some(p), Some(q)) => q == p + 1,
                _ => false,
            });
            if len >= COPY_RUN {
                let b = Literal::usize_unsuffixed(e.index + len);
                let (c, d) = (
                    Literal::usize_unsuffixed(first),
                    Literal::usize_unsuffixed(first + len),
                );
                bulk.extend(quote!(#array[#a..#b].copy_from_slice(&p[#c..#d]);));
                k += len;
                continue;
            }
        }
        rest.push((quote!(#array[#a]), e.node));
        k += 1;
    }
    (bulk, rest)
}

/// Row-major structural non-zeros of `jac[.][cols]` as `(row, col)` pairs.
fn nonzeros(l: &Lowered, cols: std::ops::Range<usize>) -> Vec<(usize, usize)> {
    let mut nz = Vec::new();
    for (i, row) in l.jac.iter().enumerate() {
        for j in cols.clone() {
            if l.dag.constant(row[j]) != Some(0.0) {
                nz.push((i, j - cols.start));
            }
        }
    }
    nz
}

fn sparsity_const(
    name: &Ident,
    rows: &TokenStream,
    cols: &TokenStream,
    nz: &[(usize, usize)],
    what: &str,
) -> TokenStream {
    let pairs = nz.iter().map(|&(r, c)| {
        let (r, c) = (Literal::usize_unsuffixed(r), Literal::usize_unsuffixed(c));
        quote!((#r, #c))
    });
    let doc = format!("Structural non-zeros of {what} ({rows} x {cols}), row-major; every other entry is identically zero.");
    quote! {
        #[doc = #doc]
        pub const #name: __ocp_runtime::Sparsity = __ocp_runtime::Sparsity {
            rows: #rows,
            cols: #cols,
            nonzeros: &[#(#pairs),*],
        };
    }
}

/// Everything generated for one role: sparsity consts, the two cores, the public function.
/// `l` is `None` for an undeclared residual (empty output).
fn role_items(role: Role, l: Option<&Lowered>, dims: Dims) -> TokenStream {
    let names = Names { role };
    let n = names.n();
    let nx = quote!(NX);
    let nu = quote!(NU);
    let value_core = names.value_core();
    let jac_core = names.jac_core();
    let dense_core = names.dense_core();
    let allow = allow();
    // An undeclared role: empty outputs; its dense core only fills the (empty) Jacobians.
    let mut dense_body = if names.has_u() {
        quote!(jac_x.fill(0.0); jac_u.fill(0.0);)
    } else {
        quote!(jac_x.fill(0.0);)
    };
    let (value_body, jac_body, nz_x, nz_u, mode) = match l {
        Some(l) => {
            let values: Writes = l
                .outputs
                .iter()
                .enumerate()
                .map(|(i, &o)| {
                    let i = Literal::usize_unsuffixed(i);
                    (quote!(out[#i]), o)
                })
                .collect();
            let value_body = body(&l.dag, &values, dims);
            let mut writes = values.clone();
            let (bulk, rest) = bulk_writes(&l.dag, dims, &jacobian_entries(l, dims));
            writes.extend(rest);
            let mut jac_body = body(&l.dag, &writes, dims);
            jac_body.extend(bulk);
            let mut writes = values;
            let entries = dense_jacobian_entries(l, dims, names.has_u());
            let (bulk, rest) = bulk_writes(&l.dag, dims, &entries);
            writes.extend(rest);
            dense_body = body(&l.dag, &writes, dims);
            dense_body.extend(bulk);
            let nz_x = nonzeros(l, 0..dims.nx);
            let nz_u = if names.has_u() {
                nonzeros(l, dims.nx..dims.nx + dims.nu)
            } else {
                Vec::new()
            };
            (value_body, jac_body, nz_x, nz_u, format!("{:?}", l.mode))
        }
        None => (quote!(), quote!(), Vec::new(), Vec::new(), "no".to_string()),
    };
    let mode_doc = format!(
        "Generated code; derivatives in {} mode.",
        mode.to_lowercase()
    );
    let fname = role.name();
    let sx = names.sparsity("X");
    let n_ident = quote!(#n);
    let nx_ident = quote!(NX);
    let nu_ident = quote!(NU);
    let mut items = sparsity_const(&sx, &n_ident, &nx_ident, &nz_x, &format!("d {fname} / d x"));
    let conv = quote! {
        let x: &[f64; #nx] = x.try_into().expect("x must have length NX");
        let p: &[f64; NP] = p.try_into().expect("p must have length NP");
        let out: &mut [f64; #n] = out.try_into().expect("output must have the model's length");
    };
    if names.has_u() {
        let su = names.sparsity("U");
        items.extend(sparsity_const(
            &su,
            &n_ident,
            &nu_ident,
            &nz_u,
            &format!("d {fname} / d u"),
        ));
        items.extend(quote! {
            #allow
            fn #value_core(x: &[f64], u: &[f64], p: &[f64], out: &mut [f64]) {
                #conv
                let u: &[f64; #nu] = u.try_into().expect("u must have length NU");
                #value_body
            }
        });
        // The two Jacobian cores: the structural non-zeros, and every entry in order.
        let dense_doc =
            "Generated code: the value and every entry of the dense Jacobians, each written once.";
        for (name, doc, body) in [
            (&jac_core, mode_doc.as_str(), &jac_body),
            (&dense_core, dense_doc, &dense_body),
        ] {
            items.extend(quote! {
                #allow
                #[doc = #doc]
                fn #name(
                    x: &[f64], u: &[f64], p: &[f64],
                    out: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64],
                ) {
                    #conv
                    let u: &[f64; #nu] = u.try_into().expect("u must have length NU");
                    let jac_x: &mut [f64; #n * #nx] = jac_x.try_into().expect("jac_x must have length rows * NX");
                    let jac_u: &mut [f64; #n * #nu] = jac_u.try_into().expect("jac_u must have length rows * NU");
                    #body
                }
            });
        }
        let declared = l.is_some() || role != Role::Constraints;
        if declared {
            let public = names.public();
            let doc = format!(
                "Value of `{fname}` and its exact Jacobians `(value, d/dx, d/du)`, row-major: `jac[i][j] = d out_i / d in_j`. Straight-line generated code, no allocation."
            );
            items.extend(quote! {
                #[doc = #doc]
                #[inline]
                pub fn #public(x: &[f64; NX], u: &[f64; NU], p: &[f64; NP]) -> ([f64; #n], [[f64; NX]; #n], [[f64; NU]; #n]) {
                    // Built in place in the return value (no copy of the arrays on return).
                    let mut r = ([0.0; #n], [[0.0; NX]; #n], [[0.0; NU]; #n]);
                    #jac_core(x, u, p, &mut r.0, r.1.as_flattened_mut(), r.2.as_flattened_mut());
                    r
                }
            });
        }
    } else {
        let public = names.public();
        let doc = format!(
            "Value of `{fname}` and its exact Jacobian `(value, d/dx)`, row-major: `jac[i][j] = d out_i / d x_j`. Straight-line generated code, no allocation."
        );
        let public_fn = if l.is_some() || role != Role::TerminalConstraints {
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn #public(x: &[f64; NX], p: &[f64; NP]) -> ([f64; #n], [[f64; NX]; #n]) {
                    let mut r = ([0.0; #n], [[0.0; NX]; #n]);
                    #jac_core(x, p, &mut r.0, r.1.as_flattened_mut());
                    r
                }
            }
        } else {
            quote!()
        };
        items.extend(quote! {
            #allow
            fn #value_core(x: &[f64], p: &[f64], out: &mut [f64]) {
                #conv
                #value_body
            }
            #allow
            #[doc = #mode_doc]
            fn #jac_core(x: &[f64], p: &[f64], out: &mut [f64], jac_x: &mut [f64]) {
                #conv
                let jac_x: &mut [f64; #n * #nx] = jac_x.try_into().expect("jac_x must have length rows * NX");
                #jac_body
            }
            #allow
            #[doc = "Generated code: the value and every entry of the dense Jacobian, each written once."]
            fn #dense_core(x: &[f64], p: &[f64], out: &mut [f64], jac_x: &mut [f64]) {
                #conv
                let jac_x: &mut [f64; #n * #nx] = jac_x.try_into().expect("jac_x must have length rows * NX");
                #dense_body
            }
            #public_fn
        });
    }
    items
}

/// Assignments of generated expressions to DAG nodes (`target[i] = node`).
type Writes = Vec<(TokenStream, NodeId)>;

/// Writes of the structural non-zeros of a symmetric Hessian into `target[j * n + k]`,
/// with its non-zeros as `(j, k)` pairs.
fn hessian_writes(l: &Lowered, target: &TokenStream) -> (Writes, Vec<(usize, usize)>) {
    let hess = l.hess.as_ref().expect("lowered with its Hessian");
    let n = hess.len();
    let mut writes = Vec::new();
    let mut nz = Vec::new();
    for (j, row) in hess.iter().enumerate() {
        for (k, &e) in row.iter().enumerate() {
            if l.dag.constant(e) == Some(0.0) {
                continue;
            }
            let idx = Literal::usize_unsuffixed(j * n + k);
            writes.push((quote!(#target[#idx]), e));
            nz.push((j, k));
        }
    }
    (writes, nz)
}

/// The weighted Hessian of one role (`#[ocp(hessians)]`): its sparsity const, the core
/// writing the structural non-zeros, the public function. `l` is `None` for an undeclared
/// role (a zero Hessian).
fn hessian_items(role: Role, l: Option<&Lowered>, dims: Dims) -> TokenStream {
    let names = Names { role };
    let n_out = names.n();
    let core = names.hess_core();
    let public = names.hess_public();
    let sparsity = names.hess_sparsity();
    let allow = allow();
    let fname = role.name();
    let (body_tokens, nz) = match l {
        Some(l) => {
            let (writes, nz) = hessian_writes(l, &quote!(hess));
            (body(&l.dag, &writes, dims), nz)
        }
        None => (quote!(), Vec::new()),
    };
    let size = if role.has_input() {
        quote!(NX + NU)
    } else {
        quote!(NX)
    };
    let mut items = sparsity_const(
        &sparsity,
        &size,
        &size,
        &nz,
        &format!("the weighted Hessian of {fname} (symmetric, both triangles)"),
    );
    let conv = quote! {
        let x: &[f64; NX] = x.try_into().expect("x must have length NX");
        let p: &[f64; NP] = p.try_into().expect("p must have length NP");
        let w: &[f64; #n_out] = w.try_into().expect("w must have one weight per output");
        let hess: &mut [f64; (#size) * (#size)] =
            hess.try_into().expect("hess must have length n * n");
    };
    let doc = format!(
        "Hessian of `sum_i w[i] * {fname}_i` over `(x{u})`, exact, symmetric, row-major. Straight-line generated code, no allocation.",
        u = if role.has_input() { ", u" } else { "" }
    );
    if role.has_input() {
        items.extend(quote! {
            #allow
            fn #core(x: &[f64], u: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
                #conv
                let u: &[f64; NU] = u.try_into().expect("u must have length NU");
                #body_tokens
            }
            #[doc = #doc]
            #[inline]
            pub fn #public(x: &[f64; NX], u: &[f64; NU], p: &[f64; NP], w: &[f64; #n_out]) -> [[f64; NX + NU]; NX + NU] {
                let mut h = [[0.0; NX + NU]; NX + NU];
                #core(x, u, p, w, h.as_flattened_mut());
                h
            }
        });
    } else {
        items.extend(quote! {
            #allow
            fn #core(x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
                #conv
                #body_tokens
            }
            #[doc = #doc]
            #[inline]
            pub fn #public(x: &[f64; NX], p: &[f64; NP], w: &[f64; #n_out]) -> [[f64; NX]; NX] {
                let mut h = [[0.0; NX]; NX];
                #core(x, p, w, h.as_flattened_mut());
                h
            }
        });
    }
    items
}

/// A scalar cost (`stage_cost`, `terminal_cost`): the Hessian's sparsity const, the value
/// core, the core writing value, gradient and Hessian, and the public function. Nothing for
/// an undeclared cost (`l` is `None`; the trait's default is a zero cost).
fn cost_items(role: Role, l: Option<&Lowered>, dims: Dims) -> TokenStream {
    let names = Names { role };
    let fname = role.name();
    let value_core = names.value_core();
    let deriv_core = format_ident!("__ocp_{}_derivatives", fname);
    let public = format_ident!("{}_derivatives", fname);
    let sparsity = names.hess_sparsity();
    let allow = allow();
    let Some(l) = l else {
        return TokenStream::new();
    };
    let out0 = (quote!(out[0]), l.outputs[0]);
    let value_body = body(&l.dag, std::slice::from_ref(&out0), dims);
    let mut writes = vec![out0];
    for (j, &e) in l.jac[0].iter().enumerate() {
        if l.dag.constant(e) != Some(0.0) {
            let j = Literal::usize_unsuffixed(j);
            writes.push((quote!(grad[#j]), e));
        }
    }
    let (hw, nz) = hessian_writes(l, &quote!(hess));
    writes.extend(hw);
    let deriv_body = body(&l.dag, &writes, dims);
    let (size, u_text) = if role.has_input() {
        (quote!(NX + NU), ", u")
    } else {
        (quote!(NX), "")
    };
    let mut items = sparsity_const(
        &sparsity,
        &size,
        &size,
        &nz,
        &format!("the Hessian of {fname} (symmetric, both triangles)"),
    );
    let conv = quote! {
        let x: &[f64; NX] = x.try_into().expect("x must have length NX");
        let p: &[f64; NP] = p.try_into().expect("p must have length NP");
    };
    let conv_d = quote! {
        let grad: &mut [f64; #size] = grad.try_into().expect("grad must have length n");
        let hess: &mut [f64; (#size) * (#size)] =
            hess.try_into().expect("hess must have length n * n");
    };
    let doc = format!(
        "Value of `{fname}`, its exact gradient over `(x{u_text})` and its exact Hessian (symmetric, row-major). Straight-line generated code, no allocation."
    );
    if role.has_input() {
        items.extend(quote! {
            #allow
            fn #value_core(x: &[f64], u: &[f64], p: &[f64]) -> f64 {
                #conv
                let u: &[f64; NU] = u.try_into().expect("u must have length NU");
                let mut out = [0.0_f64; 1];
                #value_body
                out[0]
            }
            #allow
            fn #deriv_core(x: &[f64], u: &[f64], p: &[f64], grad: &mut [f64], hess: &mut [f64]) -> f64 {
                #conv
                let u: &[f64; NU] = u.try_into().expect("u must have length NU");
                #conv_d
                let mut out = [0.0_f64; 1];
                #deriv_body
                out[0]
            }
            #[doc = #doc]
            #[inline]
            pub fn #public(x: &[f64; NX], u: &[f64; NU], p: &[f64; NP]) -> (f64, [f64; NX + NU], [[f64; NX + NU]; NX + NU]) {
                let mut r = (0.0, [0.0; NX + NU], [[0.0; NX + NU]; NX + NU]);
                r.0 = #deriv_core(x, u, p, &mut r.1, r.2.as_flattened_mut());
                r
            }
        });
    } else {
        items.extend(quote! {
            #allow
            fn #value_core(x: &[f64], p: &[f64]) -> f64 {
                #conv
                let mut out = [0.0_f64; 1];
                #value_body
                out[0]
            }
            #allow
            fn #deriv_core(x: &[f64], p: &[f64], grad: &mut [f64], hess: &mut [f64]) -> f64 {
                #conv
                #conv_d
                let mut out = [0.0_f64; 1];
                #deriv_body
                out[0]
            }
            #[doc = #doc]
            #[inline]
            pub fn #public(x: &[f64; NX], p: &[f64; NP]) -> (f64, [f64; NX], [[f64; NX]; NX]) {
                let mut r = (0.0, [0.0; NX], [[0.0; NX]; NX]);
                r.0 = #deriv_core(x, p, &mut r.1, r.2.as_flattened_mut());
                r
            }
        });
    }
    items
}

/// Element access paths of a shape, in flat order: `[i][j]...` suffixes.
fn element_paths(s: &Shape, prefix: TokenStream, out: &mut Vec<TokenStream>) {
    match s {
        Shape::Scalar => out.push(prefix),
        Shape::Array(n, inner) => {
            for i in 0..*n {
                let i = Literal::usize_unsuffixed(i);
                element_paths(inner, quote!(#prefix[#i]), out);
            }
        }
    }
}

fn array_literal(s: &Shape, next: &mut usize) -> TokenStream {
    match s {
        Shape::Scalar => {
            let i = Literal::usize_unsuffixed(*next);
            *next += 1;
            quote!(a[#i])
        }
        Shape::Array(n, inner) => {
            let items: Vec<_> = (0..*n).map(|_| array_literal(inner, next)).collect();
            quote!([#(#items),*])
        }
    }
}

/// `to_array` / `from_array` on one argument struct.
fn conversions(arg: Arg, info: &StructInfo) -> TokenStream {
    let ident = &info.ident;
    let n = Ident::new(
        match arg {
            Arg::State => "NX",
            Arg::Input => "NU",
            Arg::Params => "NP",
        },
        Span::call_site(),
    );
    let mut paths = Vec::new();
    for f in &info.fields {
        let fi = &f.ident;
        element_paths(&f.shape, quote!(self.#fi), &mut paths);
    }
    let idx = (0..paths.len()).map(Literal::usize_unsuffixed);
    let mut next = 0;
    let inits = info.fields.iter().map(|f| {
        let fi = &f.ident;
        let lit = array_literal(&f.shape, &mut next);
        quote!(#fi: #lit)
    });
    let allow = allow();
    let doc_to =
        format!("Flattens into `[f64; {n}]`: fields in declaration order, arrays row-major.");
    let doc_from =
        format!("Rebuilds from `[f64; {n}]` laid out as [`{ident}::to_array`] writes it.");
    quote! {
        #allow
        impl #ident {
            #[doc = #doc_to]
            pub fn to_array(&self) -> [f64; #n] {
                let mut a = [0.0; #n];
                #(a[#idx] = #paths;)*
                a
            }
            #[doc = #doc_from]
            pub fn from_array(a: &[f64; #n]) -> Self {
                #ident { #(#inits),* }
            }
        }
    }
}

/// All generated items of the module; the weighted Hessians of the non-cost roles when
/// `hessians` is set.
pub fn items(
    structs: &HashMap<Arg, StructInfo>,
    lowered: &[Lowered],
    outputs: &HashMap<Role, usize>,
    hessians: bool,
) -> TokenStream {
    let dims = Dims::of(structs);
    let size = |r| outputs.get(&r).copied().unwrap_or(0);
    let lit = Literal::usize_unsuffixed;
    let (nx, nu, np) = (lit(dims.nx), lit(dims.nu), lit(dims.np));
    let (ny, nyn, nh, nhn) = (
        lit(size(Role::StageResidual)),
        lit(size(Role::TerminalResidual)),
        lit(size(Role::Constraints)),
        lit(size(Role::TerminalConstraints)),
    );
    let mut out = quote! {
        /// Number of states (length of `State::to_array`).
        pub const NX: usize = #nx;
        /// Number of inputs (length of `Input::to_array`; 0 without `Input`).
        pub const NU: usize = #nu;
        /// Number of parameters (length of `Params::to_array`; 0 without `Params`).
        pub const NP: usize = #np;
        /// Length of the stage residual `stage_residual(x, u, p)` (0 when not declared).
        pub const NY: usize = #ny;
        /// Length of the terminal residual `terminal_residual(x, p)` (0 when not declared).
        pub const NYN: usize = #nyn;
        /// Number of path constraints `constraints(x, u, p)` (0 when not declared).
        pub const NH: usize = #nh;
        /// Number of terminal constraints `terminal_constraints(x, p)` (0 when not declared).
        pub const NHN: usize = #nhn;
    };
    for arg in Arg::ALL {
        if let Some(info) = structs.get(&arg) {
            out.extend(conversions(arg, info));
        }
    }
    let find = |r: Role| lowered.iter().find(|l| l.role == r);
    for role in Role::ALL {
        if role.is_cost() {
            out.extend(cost_items(role, find(role), dims));
            continue;
        }
        out.extend(role_items(role, find(role), dims));
        if hessians {
            out.extend(hessian_items(role, find(role), dims));
        }
    }
    out.extend(dynamics_params(find(Role::Dynamics), dims));
    out.extend(fma_helper());
    out.extend(model_impl(
        hessians,
        find(Role::StageCost).is_some(),
        find(Role::TerminalCost).is_some(),
    ));
    out
}

/// `DYNAMICS_PARAMS`: the parameters the dynamics read (the `Var` leaves of its outputs
/// beyond x and u), so that integrators caching on `p` compare only those.
fn dynamics_params(l: Option<&Lowered>, dims: Dims) -> TokenStream {
    let mut used = Vec::new();
    if let Some(l) = l {
        let live = l.dag.live(l.outputs.iter().copied());
        let first = dims.nx + dims.nu;
        for (id, &alive) in live.iter().enumerate() {
            if let (true, Node::Var(n)) = (alive, l.dag.node(id as NodeId)) {
                let n = n as usize;
                if n >= first {
                    used.push(n - first);
                }
            }
        }
    }
    used.sort_unstable();
    used.dedup();
    let lits = used.iter().map(|&i| Literal::usize_unsuffixed(i));
    let doc = format!(
        "Indices of the {} parameters (of NP) the dynamics read, ascending.",
        used.len()
    );
    quote! {
        #[doc = #doc]
        pub const DYNAMICS_PARAMS: &[usize] = &[#(#lits),*];
    }
}

/// The `OcpModel` items of the weighted Hessians (`#[ocp(hessians)]`).
fn hessian_impl() -> TokenStream {
    quote! {
        const HAS_HESSIANS: bool = true;
        const DYNAMICS_HESS: __ocp_runtime::Sparsity = DYNAMICS_HESS;
        const STAGE_RESIDUAL_HESS: __ocp_runtime::Sparsity = STAGE_RESIDUAL_HESS;
        const TERMINAL_RESIDUAL_HESS: __ocp_runtime::Sparsity = TERMINAL_RESIDUAL_HESS;
        const CONSTRAINTS_HESS: __ocp_runtime::Sparsity = CONSTRAINTS_HESS;
        const TERMINAL_CONSTRAINTS_HESS: __ocp_runtime::Sparsity = TERMINAL_CONSTRAINTS_HESS;
        fn dynamics_hessian(&self, x: &[f64], u: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
            hess.fill(0.0);
            __ocp_dynamics_hessian(x, u, p, w, hess)
        }
        fn stage_residual_hessian(&self, x: &[f64], u: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
            hess.fill(0.0);
            __ocp_stage_residual_hessian(x, u, p, w, hess)
        }
        fn terminal_residual_hessian(&self, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
            hess.fill(0.0);
            __ocp_terminal_residual_hessian(x, p, w, hess)
        }
        fn constraints_hessian(&self, x: &[f64], u: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
            hess.fill(0.0);
            __ocp_constraints_hessian(x, u, p, w, hess)
        }
        fn terminal_constraints_hessian(&self, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
            hess.fill(0.0);
            __ocp_terminal_constraints_hessian(x, p, w, hess)
        }
    }
}

/// The `OcpModel` items of a declared cost.
fn cost_impl(role: Role) -> TokenStream {
    if role.has_input() {
        quote! {
            const HAS_STAGE_COST: bool = true;
            const STAGE_COST_HESS: __ocp_runtime::Sparsity = STAGE_COST_HESS;
            fn stage_cost(&self, x: &[f64], u: &[f64], p: &[f64]) -> f64 {
                __ocp_stage_cost_value(x, u, p)
            }
            fn stage_cost_derivatives(&self, x: &[f64], u: &[f64], p: &[f64], grad: &mut [f64], hess: &mut [f64]) -> f64 {
                grad.fill(0.0);
                hess.fill(0.0);
                __ocp_stage_cost_derivatives(x, u, p, grad, hess)
            }
        }
    } else {
        quote! {
            const HAS_TERMINAL_COST: bool = true;
            const TERMINAL_COST_HESS: __ocp_runtime::Sparsity = TERMINAL_COST_HESS;
            fn terminal_cost(&self, x: &[f64], p: &[f64]) -> f64 {
                __ocp_terminal_cost_value(x, p)
            }
            fn terminal_cost_derivatives(&self, x: &[f64], p: &[f64], grad: &mut [f64], hess: &mut [f64]) -> f64 {
                grad.fill(0.0);
                hess.fill(0.0);
                __ocp_terminal_cost_derivatives(x, p, grad, hess)
            }
        }
    }
}

fn model_impl(hessians: bool, stage_cost: bool, terminal_cost: bool) -> TokenStream {
    let allow = allow();
    let hessian_items = if hessians { hessian_impl() } else { quote!() };
    let stage_cost_items = if stage_cost {
        cost_impl(Role::StageCost)
    } else {
        quote!()
    };
    let terminal_cost_items = if terminal_cost {
        cost_impl(Role::TerminalCost)
    } else {
        quote!()
    };
    quote! {
        /// The model as an `ocp_runtime::OcpModel`: slice-based evaluation of the
        /// generated functions, for the solver runtime.
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
        pub struct Model;

        #allow
        impl __ocp_runtime::OcpModel for Model {
            const NX: usize = NX;
            const NU: usize = NU;
            const NP: usize = NP;
            const NY: usize = NY;
            const NYN: usize = NYN;
            const NH: usize = NH;
            const NHN: usize = NHN;
            const DYNAMICS_JAC_X: __ocp_runtime::Sparsity = DYNAMICS_JAC_X;
            const DYNAMICS_JAC_U: __ocp_runtime::Sparsity = DYNAMICS_JAC_U;
            const STAGE_RESIDUAL_JAC_X: __ocp_runtime::Sparsity = STAGE_RESIDUAL_JAC_X;
            const STAGE_RESIDUAL_JAC_U: __ocp_runtime::Sparsity = STAGE_RESIDUAL_JAC_U;
            const TERMINAL_RESIDUAL_JAC_X: __ocp_runtime::Sparsity = TERMINAL_RESIDUAL_JAC_X;
            const CONSTRAINTS_JAC_X: __ocp_runtime::Sparsity = CONSTRAINTS_JAC_X;
            const CONSTRAINTS_JAC_U: __ocp_runtime::Sparsity = CONSTRAINTS_JAC_U;
            const TERMINAL_CONSTRAINTS_JAC_X: __ocp_runtime::Sparsity = TERMINAL_CONSTRAINTS_JAC_X;
            const DYNAMICS_PARAMS: ::core::option::Option<&'static [usize]> =
                ::core::option::Option::Some(DYNAMICS_PARAMS);
            #hessian_items
            #stage_cost_items
            #terminal_cost_items

            fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64], f: &mut [f64]) {
                __ocp_dynamics_value(x, u, p, f)
            }
            fn dynamics_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], f: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                __ocp_dynamics_jacobian_dense(x, u, p, f, jac_x, jac_u)
            }
            fn dynamics_jacobian_nonzeros(&self, x: &[f64], u: &[f64], p: &[f64], f: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                // The core writes exactly the structural non-zeros (DYNAMICS_JAC_*).
                __ocp_dynamics_jacobian(x, u, p, f, jac_x, jac_u)
            }
            fn stage_residual(&self, x: &[f64], u: &[f64], p: &[f64], y: &mut [f64]) {
                __ocp_stage_residual_value(x, u, p, y)
            }
            fn stage_residual_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                __ocp_stage_residual_jacobian_dense(x, u, p, y, jac_x, jac_u)
            }
            fn stage_residual_jacobian_nonzeros(&self, x: &[f64], u: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                __ocp_stage_residual_jacobian(x, u, p, y, jac_x, jac_u)
            }
            fn terminal_residual(&self, x: &[f64], p: &[f64], y: &mut [f64]) {
                __ocp_terminal_residual_value(x, p, y)
            }
            fn terminal_residual_jacobian(&self, x: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64]) {
                __ocp_terminal_residual_jacobian_dense(x, p, y, jac_x)
            }
            fn terminal_residual_jacobian_nonzeros(&self, x: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64]) {
                __ocp_terminal_residual_jacobian(x, p, y, jac_x)
            }
            fn constraints(&self, x: &[f64], u: &[f64], p: &[f64], h: &mut [f64]) {
                __ocp_constraints_value(x, u, p, h)
            }
            fn constraints_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], h: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                __ocp_constraints_jacobian_dense(x, u, p, h, jac_x, jac_u)
            }
            fn constraints_jacobian_nonzeros(&self, x: &[f64], u: &[f64], p: &[f64], h: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                // The core writes exactly the structural non-zeros (CONSTRAINTS_JAC_*).
                __ocp_constraints_jacobian(x, u, p, h, jac_x, jac_u)
            }
            fn terminal_constraints(&self, x: &[f64], p: &[f64], h: &mut [f64]) {
                __ocp_terminal_constraints_value(x, p, h)
            }
            fn terminal_constraints_jacobian(&self, x: &[f64], p: &[f64], h: &mut [f64], jac_x: &mut [f64]) {
                __ocp_terminal_constraints_jacobian_dense(x, p, h, jac_x)
            }
        }
    }
}
