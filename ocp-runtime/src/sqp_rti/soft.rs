//! Soft constraints: which bounds may be violated at a price (acados semantics).
//!
//! A soft row `lb <= g <= ub` becomes `lb - sl <= g <= ub + su`, `sl, su >= 0`, with the
//! cost `zl' sl + 1/2 sl' diag(Zl) sl + zu' su + 1/2 su' diag(Zu) su` added to the
//! objective (L1 terms `zl, zu`, L2 terms `Zl, Zu`). An L1 penalty larger than the
//! largest multiplier of the hard problem makes the relaxation exact: the slacks stay
//! zero whenever the hard problem is feasible.

use crate::error::Error;

/// A constraint row of a stage, named by kind and component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ConstraintRow {
    /// Bound on input component `i` (stages `0..N-1`).
    Input(usize),
    /// Bound on state component `i` (stages `1..N`; `x_0` is fixed).
    State(usize),
    /// Bound on path constraint `h_i(x, u, p)` (stages `0..N-1`).
    Path(usize),
    /// Bound on terminal constraint `h_N,i(x, p)` (stage `N`).
    TerminalPath(usize),
}

impl ConstraintRow {
    /// Name of the kind, for error messages.
    pub(crate) fn kind(self) -> &'static str {
        match self {
            ConstraintRow::Input(_) => "soft input bound",
            ConstraintRow::State(_) => "soft state bound",
            ConstraintRow::Path(_) => "soft path constraint",
            ConstraintRow::TerminalPath(_) => "soft terminal constraint",
        }
    }

    /// Component index.
    pub(crate) fn index(self) -> usize {
        match self {
            ConstraintRow::Input(i)
            | ConstraintRow::State(i)
            | ConstraintRow::Path(i)
            | ConstraintRow::TerminalPath(i) => i,
        }
    }

    /// Row of this constraint in the QP numbering of stage `k` (input bounds, state
    /// bounds, general rows), or `None` when it does not exist at that stage.
    pub(crate) fn qp_row(self, k: usize, n: usize, nx: usize, nu: usize) -> Option<usize> {
        match self {
            ConstraintRow::Input(i) => (k < n).then_some(i),
            ConstraintRow::State(i) => (k >= 1).then_some(if k < n { nu + i } else { i }),
            ConstraintRow::Path(i) => (k < n).then_some(nu + nx + i),
            // Stage N has no inputs: its state bounds, then its general rows.
            ConstraintRow::TerminalPath(i) => (k == n).then_some(nx + i),
        }
    }
}

/// A soft constraint with its penalties, the same at every stage where the row exists.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftConstraint {
    /// Which row is softened.
    pub row: ConstraintRow,
    /// L1 penalty on the lower slack `zl` (>= 0).
    pub l1_lower: f64,
    /// L1 penalty on the upper slack `zu` (>= 0).
    pub l1_upper: f64,
    /// L2 penalty on the lower slack `Zl` (>= 0).
    pub l2_lower: f64,
    /// L2 penalty on the upper slack `Zu` (>= 0).
    pub l2_upper: f64,
}

impl SoftConstraint {
    /// A soft row with the same L1 penalty `l1` and L2 penalty `l2` on both sides.
    pub fn new(row: ConstraintRow, l1: f64, l2: f64) -> Self {
        Self {
            row,
            l1_lower: l1,
            l1_upper: l1,
            l2_lower: l2,
            l2_upper: l2,
        }
    }

    /// Checks the component index against the model sizes and the penalties' signs.
    pub(crate) fn validate(
        &self,
        nx: usize,
        nu: usize,
        nh: usize,
        nhn: usize,
    ) -> Result<(), Error> {
        let size = match self.row {
            ConstraintRow::Input(_) => nu,
            ConstraintRow::State(_) => nx,
            ConstraintRow::Path(_) => nh,
            ConstraintRow::TerminalPath(_) => nhn,
        };
        let i = self.row.index();
        if i >= size {
            return Err(Error::IndexOutOfRange {
                what: self.row.kind(),
                index: i,
                size,
            });
        }
        let pens = [self.l1_lower, self.l1_upper, self.l2_lower, self.l2_upper];
        for (j, &v) in pens.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    what: "soft penalty (l1_lower, l1_upper, l2_lower, l2_upper)",
                    stage: 0,
                    index: j,
                    value: v,
                });
            }
            if v < 0.0 {
                return Err(Error::Negative {
                    what: "soft penalty (l1_lower, l1_upper, l2_lower, l2_upper)",
                    stage: 0,
                    index: j,
                    value: v,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qp_rows_follow_hpipm_numbering() {
        let (n, nx, nu) = (3, 4, 2);
        assert_eq!(ConstraintRow::Input(1).qp_row(0, n, nx, nu), Some(1));
        assert_eq!(ConstraintRow::Input(1).qp_row(n, n, nx, nu), None);
        assert_eq!(ConstraintRow::State(2).qp_row(0, n, nx, nu), None);
        assert_eq!(ConstraintRow::State(2).qp_row(1, n, nx, nu), Some(4));
        assert_eq!(ConstraintRow::State(2).qp_row(n, n, nx, nu), Some(2));
        assert_eq!(ConstraintRow::Path(0).qp_row(2, n, nx, nu), Some(6));
        assert_eq!(ConstraintRow::Path(0).qp_row(n, n, nx, nu), None);
        assert_eq!(ConstraintRow::TerminalPath(1).qp_row(n, n, nx, nu), Some(5));
        assert_eq!(
            ConstraintRow::TerminalPath(1).qp_row(n - 1, n, nx, nu),
            None
        );
    }

    #[test]
    fn validation_names_the_problem() {
        let s = SoftConstraint::new(ConstraintRow::State(4), 1.0, 0.0);
        assert!(matches!(
            s.validate(4, 1, 0, 0),
            Err(Error::IndexOutOfRange {
                index: 4,
                size: 4,
                ..
            })
        ));
        let s = SoftConstraint::new(ConstraintRow::Path(0), -1.0, 0.0);
        assert!(matches!(
            s.validate(4, 1, 1, 0),
            Err(Error::Negative { .. })
        ));
        let s = SoftConstraint::new(ConstraintRow::Input(0), 1.0, 2.0);
        assert!(s.validate(4, 1, 0, 0).is_ok());
        let s = SoftConstraint::new(ConstraintRow::TerminalPath(1), 1.0, 0.0);
        assert!(matches!(
            s.validate(4, 1, 0, 1),
            Err(Error::IndexOutOfRange { size: 1, .. })
        ));
        assert!(s.validate(4, 1, 0, 2).is_ok());
    }
}
