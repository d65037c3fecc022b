//! `#[ocp]`: declare an optimal-control problem as a Rust module and get exact, unrolled
//! residuals and Jacobians generated at compile time.
//!
//! See the [`ocp`] attribute for what a module may contain and what is generated.
//!
//! ```
//! #[ocp_derive::ocp]
//! pub mod decay {
//!     pub struct State { pub x: f64 }
//!     pub struct Input { pub u: f64 }
//!     pub struct Params { pub k: f64 }
//!     pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
//!         State { x: -p.k * x.x * x.x + u.u }
//!     }
//!     pub fn stage_residual(x: &State, u: &Input, _p: &Params) -> [f64; 2] { [x.x, u.u] }
//!     pub fn terminal_residual(x: &State, _p: &Params) -> [f64; 1] { [x.x] }
//! }
//!
//! // Values and exact Jacobians over fixed-size arrays, row-major.
//! let (f, df_dx, df_du) = decay::dynamics_jacobian(&[2.0], &[0.5], &[3.0]);
//! assert_eq!(f, [-3.0 * 4.0 + 0.5]);
//! assert_eq!(df_dx, [[-2.0 * 3.0 * 2.0]]);
//! assert_eq!(df_du, [[1.0]]);
//! // The structural non-zeros, and the model for `ocp-runtime`.
//! assert_eq!(decay::DYNAMICS_JAC_X.nonzeros, &[(0, 0)]);
//! assert_eq!(<decay::Model as ocp_runtime::OcpModel>::NX, 1);
//! ```

mod check;
mod dag;
mod diff;
mod emit;
mod expand;
mod interp;
mod lower;
mod parse;
mod shape;

use proc_macro::TokenStream;

/// Reads an optimal-control problem written as a module and emits its exact Jacobians.
///
/// What the module declares (every struct field is `f64` or a fixed-size array of them;
/// `Params` may be left out, and so may an argument a function does not need):
///
/// | item | required | signature |
/// |---|---|---|
/// | `pub struct State { .. }` | yes | the state `x` |
/// | `pub struct Input { .. }` | no | the input `u` (none: NU = 0) |
/// | `pub struct Params { .. }` | no | the parameters `p` (none: NP = 0) |
/// | `pub fn dynamics` | yes | `(x: &State, u: &Input, p: &Params) -> State`, the ODE `x-dot = f(x, u, p)` |
/// | `pub fn stage_residual` | no | `(x: &State, u: &Input, p: &Params) -> [f64; NY]`, the least-squares stage cost `1/2 ||y - y_ref||^2_W` |
/// | `pub fn terminal_residual` | no | `(x: &State, p: &Params) -> [f64; NYN]`, the terminal cost |
/// | `pub fn constraints` | no | `(x: &State, u: &Input, p: &Params) -> [f64; NH]`, path constraints `lh <= h <= uh` at stages `0..N-1` |
/// | `pub fn terminal_constraints` | no | `(x: &State, p: &Params) -> [f64; NHN]`, constraints `lhN <= h_N <= uhN` at stage N |
/// | `pub fn stage_cost` | no | `(x: &State, u: &Input, p: &Params) -> f64`, a general stage cost added to the least-squares one (its gradient and Hessian are generated) |
/// | `pub fn terminal_cost` | no | `(x: &State, p: &Params) -> f64`, a general terminal cost |
/// | other `fn`s, `const`s | no | helpers the bodies call (inlined) and constants they read |
///
/// Arguments, comma-separated: `#[ocp(crate = path)]` names the runtime crate when it is
/// not `::ocp_runtime` (a renamed dependency, or a re-export); `#[ocp(hessians)]` also
/// generates second derivatives (below), which the exact-Hessian SQP and general costs
/// need.
///
/// The module stays as written (it is plain `f64` Rust) and gains, beside its items:
///
/// - `pub const NX, NU, NP, NY, NYN, NH, NHN: usize`;
/// - `to_array(&self) -> [f64; N]` / `from_array(&[f64; N]) -> Self` on `State`, `Input`,
///   `Params` (fields in declaration order, arrays row-major);
/// - `dynamics_jacobian(x, u, p) -> ([f64; NX], [[f64; NX]; NX], [[f64; NU]; NX])`,
///   `stage_residual_jacobian(x, u, p)`, `terminal_residual_jacobian(x, p)` and, when
///   declared, `constraints_jacobian(x, u, p)`, `terminal_constraints_jacobian(x, p)`:
///   value and Jacobians over fixed-size arrays,
///   row-major, `jac[i][j] = d out_i / d in_j`;
/// - `DYNAMICS_JAC_X`, `DYNAMICS_JAC_U`, `STAGE_RESIDUAL_JAC_X`, ... : the structural
///   non-zeros of each Jacobian as `ocp_runtime::Sparsity` consts;
/// - with `hessians`: `dynamics_hessian(x, u, p, w) -> [[f64; NX + NU]; NX + NU]`, the
///   weighted Hessian `sum_i w_i d^2 f_i / d(x, u)^2` (`w`: one weight per output; likewise
///   `stage_residual_hessian`, `constraints_hessian`, and over `x` alone
///   `terminal_residual_hessian`, `terminal_constraints_hessian`), with the sparsity of
///   each as `DYNAMICS_HESS`, ...;
/// - for a declared `stage_cost` (with or without `hessians`):
///   `stage_cost_derivatives(x, u, p) -> (f64, gradient, Hessian)` and `STAGE_COST_HESS`
///   (likewise `terminal_cost_derivatives(x, p)`);
/// - `pub struct Model;` implementing `ocp_runtime::OcpModel`.
///
/// Function bodies may use `let` / `let mut`, assignment and compound assignment, numeric
/// literals and `const`s, unary `-`, `+ - * /`, the `f64` methods
/// `sin cos tan exp ln sqrt powi powf abs tanh atan2 min max`, field access, array literals
/// and `[v; N]`, indexing with compile-time indices, `for i in a..b` with constant bounds
/// (unrolled), `if` / `else` (with `else if` chains) and calls to non-generic functions of the
/// module (inlined). Anything else is a compile error at the offending tokens.
///
/// An `if` whose condition is known at expansion time (compares integers: loop counters,
/// indices, `usize` consts) expands only the branch taken, so `if i + 1 < N { x[i + 1] }`
/// is fine. A condition on `f64` values (`<`, `<=`, `>`, `>=`, combined with `&&`, `||`, `!`)
/// evaluates both branches and selects each result and each variable assigned in them, so
/// the generated code stays branch-free; `==` and `!=` on `f64` are rejected (a switch on
/// exact equality has no useful derivative), `a <= b` is read as `!(b < a)` (differs from
/// Rust only when an operand is NaN), and both branches must leave integer variables equal.
///
/// Derivatives are exact (symbolic, forward or reverse over the expression DAG, whichever
/// emits less code). Non-smooth functions get one-sided derivatives: `abs` has derivative
/// `signum(x)` (`+1` at `0.0`), `a.min(b)` / `a.max(b)` the derivative of the selected
/// argument (of `a` at ties), an `if` on `f64` the derivative of the branch taken (of the
/// `else` branch at the switching point of `<`). Where a derivative is undefined (`sqrt` at 0, division by
/// zero, `ln` at 0) the generated code evaluates to what the `f64` formula gives there,
/// infinities or NaN. Algebraic simplification treats `x * 0` as `0` and `x - x` as `0`
/// even where `x` is infinite or NaN.
#[proc_macro_attribute]
pub fn ocp(attr: TokenStream, item: TokenStream) -> TokenStream {
    expand::expand(attr.into(), item.into()).into()
}
