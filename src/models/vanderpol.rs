/// Van der Pol oscillator, with second derivatives.
///
/// State `(x1, x2)`, input `u`: `x1' = (1 - x2^2) x1 - x2 + u`, `x2' = x1` (CasADi's
/// classic direct multiple-shooting example). The stage residual is `(x1, x2, u)`, the
/// terminal one `(x1, x2)`; the path constraint `x1` (bound it below, e.g. by `-0.25`) is
/// also declared at the terminal stage, so that it holds at every stage `1..=N`.
#[ocp_derive::ocp(hessians)]
pub mod vanderpol {
    /// The oscillator's two states.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// First state (the one that is constrained).
        pub x1: f64,
        /// Second state.
        pub x2: f64,
    }

    /// The forcing.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Forcing term of `x1'`.
        pub u: f64,
    }

    /// Continuous-time dynamics `x' = f(x, u)`.
    pub fn dynamics(x: &State, u: &Input) -> State {
        State {
            x1: (1.0 - x.x2 * x.x2) * x.x1 - x.x2 + u.u,
            x2: x.x1,
        }
    }

    /// Stage residual: both states and the input.
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 3] {
        [x.x1, x.x2, u.u]
    }

    /// Terminal residual: both states.
    pub fn terminal_residual(x: &State) -> [f64; 2] {
        [x.x1, x.x2]
    }

    /// The constrained state, at stages `0..N` (stage 0 reads the fixed `x0` only).
    pub fn constraints(x: &State, _u: &Input) -> [f64; 1] {
        [x.x1]
    }

    /// The same row at stage `N`.
    pub fn terminal_constraints(x: &State) -> [f64; 1] {
        [x.x1]
    }
}
