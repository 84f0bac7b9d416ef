//! The per-frame dynamic inversion (PM section I.C) and the minimisers behind it, laid out as argmin
//! lays out a solver library:
//!
//! - [`problem`]: the [`Problem`](problem::Problem) wrapper (evaluation counting, the budget, its stop)
//!   and the two problem traits, [`CostFunction`](problem::CostFunction) and
//!   [`Residuals`](problem::Residuals);
//! - [`line_search`]: NR's `mnbrak` and `brent`;
//! - [`powell`]: Powell's direction set (the paper's method), with an optional box;
//! - [`gauss_newton`]: bounded Gauss-Newton / Levenberg-Marquardt with a carried Jacobian;
//!   `predict.rs`: a frame's first step from a predicted residual (an option);
//! - [`options`]: [`InversionOptions`](options::InversionOptions), with the solver and constraint;
//! - [`track`]: the face's frame problem, the stepwise [`Inversion`](track::Inversion) and the frame loop;
//!   `rewind.rs`: a run gone back past a frame no start gets through, the stretch solved again under a
//!   lower command ceiling;
//! - [`segments`]: one long recording cut into segments inverted apart (on several cores) and stitched.
//!
//! Every solver returns a typed [`Termination`], carried in each frame's report to the CLI and the UI.

mod frame;
pub mod gauss_newton;
pub mod line_search;
pub mod options;
pub mod powell;
mod predict;
pub mod problem;
mod rewind;
pub mod segments;
pub mod track;

use serde::{Deserialize, Serialize};

/// Why a solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Termination {
    /// The relative decrease of the cost fell below the solver's tolerance.
    Converged,
    /// The cost reached zero, or the tracking tolerance.
    TargetReached,
    /// The step became negligible (e.g. every variable held at a bound).
    SmallStep,
    /// The evaluation budget was spent.
    MaxEvaluations,
    /// The iteration cap was reached.
    MaxIterations,
    /// The damping grew past its limit without an accepted step.
    DampingLimit,
    /// A finite-difference Jacobian could not be formed (a simulation failed).
    JacobianFailed,
    /// Not solved: the frame's commands were given (a resumed run replays its solved frames).
    Replayed,
}

impl Termination {
    /// The kebab-case name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Termination::Converged => "converged",
            Termination::TargetReached => "target-reached",
            Termination::SmallStep => "small-step",
            Termination::MaxEvaluations => "max-evaluations",
            Termination::MaxIterations => "max-iterations",
            Termination::DampingLimit => "damping-limit",
            Termination::JacobianFailed => "jacobian-failed",
            Termination::Replayed => "replayed",
        }
    }
}

impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
