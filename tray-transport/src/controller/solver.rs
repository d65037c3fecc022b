//! The SQP-RTI solver of one tray OCP behind one interface: the MPC holds whichever
//! generated model its settings pick (the paper's 40 states, the reduced 24 with the
//! four-edge or the eight-edge pyramids' rows) as a `Box<dyn TraySqp<QS>>`, and each
//! formulation's own work (its parameters, its rows, its Lambda) is keyed on the layout, not
//! on the model's type.

use ocp_runtime::qp::{OcpQp, QpSolution, QpSolver};
use ocp_runtime::{DiscreteDynamics, Error, OcpModel, SqpRti, SqpStats, SqpStatus};

/// What the MPC asks of its SQP-RTI solver, for any model and discretisation (each method
/// is [`SqpRti`]'s of the same name). Allocation-free where `SqpRti`'s is. `Send`, so that
/// the MPC can run in a thread of its own.
pub(crate) trait TraySqp<QS: QpSolver>: Send {
    fn set_state_bounds_all(&mut self, lb: &[f64], ub: &[f64]) -> Result<(), Error>;
    fn set_state_bounds(&mut self, k: usize, lb: &[f64], ub: &[f64]) -> Result<(), Error>;
    fn set_input_bounds_all(&mut self, lb: &[f64], ub: &[f64]) -> Result<(), Error>;
    fn set_path_bounds_all(&mut self, lh: &[f64], uh: &[f64]) -> Result<(), Error>;
    fn set_weight_diag_all(&mut self, w: &[f64]) -> Result<(), Error>;
    fn set_terminal_weight_diag(&mut self, w: &[f64]) -> Result<(), Error>;
    fn set_params(&mut self, k: usize, p: &[f64]) -> Result<(), Error>;
    fn initialize(&mut self, x: &[f64], u: &[f64]) -> Result<(), Error>;
    fn set_state_guess(&mut self, k: usize, x: &[f64]) -> Result<(), Error>;
    /// Prepare + feedback at `x0`: the first input and the status.
    fn step(&mut self, x0: &[f64]) -> Result<(&[f64], SqpStatus), Error>;
    fn state_plan(&self, k: usize) -> &[f64];
    fn qp(&self) -> &OcpQp;
    fn qp_solution(&self) -> &QpSolution;
    fn qp_solver(&self) -> &QS;
    fn stats(&self) -> &SqpStats;
}

impl<M: OcpModel, D: DiscreteDynamics<M>, QS: QpSolver> TraySqp<QS> for SqpRti<M, D, QS>
where
    Self: Send,
{
    fn set_state_bounds_all(&mut self, lb: &[f64], ub: &[f64]) -> Result<(), Error> {
        SqpRti::set_state_bounds_all(self, lb, ub)
    }
    fn set_state_bounds(&mut self, k: usize, lb: &[f64], ub: &[f64]) -> Result<(), Error> {
        SqpRti::set_state_bounds(self, k, lb, ub)
    }
    fn set_input_bounds_all(&mut self, lb: &[f64], ub: &[f64]) -> Result<(), Error> {
        SqpRti::set_input_bounds_all(self, lb, ub)
    }
    fn set_path_bounds_all(&mut self, lh: &[f64], uh: &[f64]) -> Result<(), Error> {
        SqpRti::set_path_bounds_all(self, lh, uh)
    }
    fn set_weight_diag_all(&mut self, w: &[f64]) -> Result<(), Error> {
        SqpRti::set_weight_diag_all(self, w)
    }
    fn set_terminal_weight_diag(&mut self, w: &[f64]) -> Result<(), Error> {
        SqpRti::set_terminal_weight_diag(self, w)
    }
    fn set_params(&mut self, k: usize, p: &[f64]) -> Result<(), Error> {
        SqpRti::set_params(self, k, p)
    }
    fn initialize(&mut self, x: &[f64], u: &[f64]) -> Result<(), Error> {
        SqpRti::initialize(self, x, u)
    }
    fn set_state_guess(&mut self, k: usize, x: &[f64]) -> Result<(), Error> {
        SqpRti::set_state_guess(self, k, x)
    }
    fn step(&mut self, x0: &[f64]) -> Result<(&[f64], SqpStatus), Error> {
        SqpRti::step(self, x0).map(|out| (out.u0, out.status))
    }
    fn state_plan(&self, k: usize) -> &[f64] {
        SqpRti::state_plan(self, k)
    }
    fn qp(&self) -> &OcpQp {
        SqpRti::qp(self)
    }
    fn qp_solution(&self) -> &QpSolution {
        SqpRti::qp_solution(self)
    }
    fn qp_solver(&self) -> &QS {
        SqpRti::qp_solver(self)
    }
    fn stats(&self) -> &SqpStats {
        SqpRti::stats(self)
    }
}
