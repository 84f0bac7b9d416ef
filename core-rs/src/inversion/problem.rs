//! The problem wrapper every solver sees (argmin's `Problem`): it counts evaluations, holds the
//! evaluation budget and says when the budget ran out, so that a capped run reports
//! [`Termination::MaxEvaluations`](super::Termination) instead of looking converged.
//!
//! A cost evaluation past the budget is refused (+∞, Powell's line searches then cannot move). A
//! residual evaluation is never refused: Gauss-Newton checks [`Problem::has_budget`] before each
//! iteration and finishes the iteration it started (a Jacobian refresh is 7 evaluations), so a frame
//! can exceed its budget by at most one iteration.

/// Something to minimise. A failed evaluation (a diverging simulation) returns +∞ (or NaN).
pub trait CostFunction {
    /// Cost at `x`.
    fn cost(&mut self, x: &[f64]) -> f64;
}

impl<F: FnMut(&[f64]) -> f64> CostFunction for F {
    fn cost(&mut self, x: &[f64]) -> f64 {
        self(x)
    }
}

/// A residual vector to drive to zero in the least-squares sense (Gauss-Newton's problem).
pub trait Residuals {
    /// Writes the residuals at `x` into `r` (cleared first); false when the evaluation failed.
    fn residuals(&mut self, x: &[f64], r: &mut Vec<f64>) -> bool;
    /// Called when the point last evaluated becomes the solver's best (the caller keeps its state).
    fn accept(&mut self) {}
}

/// A problem with an evaluation counter and a budget. Past the budget, [`Problem::cost`] returns +∞
/// without evaluating and [`Problem::exhausted`] is true; [`Problem::residuals`] counts only.
#[derive(Debug)]
pub struct Problem<P> {
    /// The wrapped problem.
    pub inner: P,
    evals: usize,
    budget: usize,
    refused: bool,
}

impl<P> Problem<P> {
    /// Wraps `inner` with a budget of `budget` evaluations.
    pub fn new(inner: P, budget: usize) -> Self {
        Problem { inner, evals: 0, budget, refused: false }
    }
    /// Evaluations made.
    pub fn evals(&self) -> usize {
        self.evals
    }
    /// True once the budget is spent (a cost evaluation was refused, or residual evaluations reached it).
    pub fn exhausted(&self) -> bool {
        self.refused || self.evals >= self.budget
    }
    /// True while evaluations are left.
    pub fn has_budget(&self) -> bool {
        self.evals < self.budget
    }
    fn take(&mut self) -> bool {
        if self.evals >= self.budget {
            self.refused = true;
            return false;
        }
        self.evals += 1;
        true
    }
}

impl<P: CostFunction> Problem<P> {
    /// The cost at `x`, or +∞ past the budget.
    pub fn cost(&mut self, x: &[f64]) -> f64 {
        if !self.take() {
            return f64::INFINITY;
        }
        self.inner.cost(x)
    }
}

impl<P: Residuals> Problem<P> {
    /// The residuals at `x` (counted, never refused); false when the evaluation failed.
    pub fn residuals(&mut self, x: &[f64], r: &mut Vec<f64>) -> bool {
        self.evals += 1;
        self.inner.residuals(x, r)
    }
    /// Forwards [`Residuals::accept`].
    pub fn accept(&mut self) {
        self.inner.accept()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_is_counted_and_its_end_reported() {
        let mut calls = 0;
        let mut p = Problem::new(
            |x: &[f64]| {
                calls += 1;
                x[0] * x[0]
            },
            3,
        );
        assert_eq!(p.cost(&[2.0]), 4.0);
        assert!(!p.exhausted());
        p.cost(&[1.0]);
        p.cost(&[1.0]);
        assert_eq!(p.evals(), 3);
        assert!(!p.has_budget() && p.exhausted());
        assert_eq!(p.cost(&[1.0]), f64::INFINITY);
        assert!(p.exhausted());
        assert_eq!(p.evals(), 3);
        drop(p);
        assert_eq!(calls, 3, "no evaluation past the budget");
    }
}
