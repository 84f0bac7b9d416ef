//! The inversion's options: the solver, the constraint, the cost's regularisation weights and the
//! solvers' tolerances, each with its default and bounds; `validate` names the field at fault.

use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// Which minimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    /// Powell's direction set with Brent line searches (the paper's method).
    Powell,
    /// Bounded Gauss-Newton / Levenberg-Marquardt with a Jacobian reused across frames (default).
    #[default]
    GaussNewton,
}

impl Solver {
    /// From its name (`powell`, `gauss-newton`).
    pub fn parse(s: &str) -> Result<Solver> {
        match s {
            "powell" => Ok(Solver::Powell),
            "gauss-newton" => Ok(Solver::GaussNewton),
            o => Err(CoreError::arg("solver", format!("expected powell or gauss-newton, got `{o}`"))),
        }
    }
}

/// How commands are constrained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Constraint {
    /// Unconstrained (PM's first analysis).
    None,
    /// PM eq. (4): E′ = 10⁶ (1 + |Σ negative commands|) when a command is negative.
    Positive,
    /// A box [lower, upper] on every command, handled inside the solver (default).
    #[default]
    Bounds,
}

impl Constraint {
    /// From its name (`none`, `positive`, `bounds`).
    pub fn parse(s: &str) -> Result<Constraint> {
        match s {
            "none" => Ok(Constraint::None),
            "positive" => Ok(Constraint::Positive),
            "bounds" => Ok(Constraint::Bounds),
            o => Err(CoreError::arg("constraint", format!("expected none, positive or bounds, got `{o}`"))),
        }
    }
}

/// Options of an inversion. Weights are in m² (the cost's unit) per unit command². Read from JSON
/// with every field optional (`{}` = the defaults) and unknown fields refused; [`Self::validate`] names
/// the field that is out of its bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InversionOptions {
    /// Solver. Default `gauss-newton`.
    pub solver: Solver,
    /// Constraint mode. Default `bounds`.
    pub constraint: Constraint,
    /// Box for `Bounds` (and the Gauss-Newton projection under `Positive`): default [0, 1]. Bounds:
    /// finite, lower ≤ upper.
    pub lower: f64,
    /// Upper bound of the box. Default 1.
    pub upper: f64,
    /// Weight of Σ u² (activation size: the effort term of static optimisation), m². Default 1e-6
    /// ([`REAL_W_SIZE`]; 0 in [`InversionOptions::new`], the paper's cost). Bounds: 0 … [`MAX_WEIGHT_M2`].
    pub w_size: f64,
    /// Weight of Σ (u − u_prev)² (change from the previous frame), m². Default 1e-7
    /// ([`REAL_W_CHANGE`]; 0 in [`InversionOptions::new`], the paper's cost). Bounds: 0 … [`MAX_WEIGHT_M2`].
    pub w_change: f64,
    /// Weight of Σ (u − 2 u_prev + u_prev2)² (the commands' second difference: a discrete
    /// minimum-acceleration cost, after the paper's section V suggestion of minimum-jerk costs), m².
    /// Default 0. Bounds: 0 … [`MAX_WEIGHT_M2`].
    pub w_accel: f64,
    /// Powell's fractional tolerance on a sweep's cost decrease (NR ftol). Default 1e-8. Bounds: (0, 1).
    pub powell_ftol: f64,
    /// Powell's fractional line-search tolerance. Default 1e-6, not NR linmin's 2e-4: on Experiment 1,
    /// 2e-4 let Powell settle, from the first frame past the command bound, on command mixes off the
    /// true path (RMS 0.013 mm, then growing to 0.5 mm as the filter state drifted); at 1e-6 it stays on
    /// it (≤ 0.0001 mm). For 7 activations 1e-5 … 1e-6 is the usual advice. Bounds: (0, 0.1).
    pub powell_line_tol: f64,
    /// Evaluation budget per frame; `null` = the solver's default (Powell 4000, Gauss-Newton 40).
    /// Bounds: 1 … 1e6.
    pub max_evals_per_frame: Option<usize>,
    /// Gauss-Newton stops a frame once its tracking RMS is below this (mm). Default 0 (off): on
    /// Experiment 1, stopping at 2 µm left activation-filter state errors that later frames could not
    /// undo (33 residuals, 7 unknowns) and the RMS median rose from 0.0005 to 0.07 mm. Bounds: ≥ 0.
    pub tol_rms_mm: f64,
    /// Gauss-Newton: also update the Jacobian (Broyden) from rejected steps. Default true.
    pub broyden_on_reject: bool,
    /// Gauss-Newton: rejected steps with a carried-over Jacobian before it is recomputed by finite
    /// differences (7 evaluations). Default 4 (Experiment 1: 2 → 9.3 evaluations per frame, 4 with the
    /// update from rejected steps → 7.3, at the same fit). Bounds: 1 … 100.
    pub rejects_before_refresh: usize,
    /// Gauss-Newton: a frame stops (converged) when the next step's predicted relative decrease of the
    /// cost (by the linear model with the current Jacobian) is below this, from its second iteration
    /// on; 0 = off. Default 0 for recordings, 0.1 in [`InversionOptions::new`] (the paper's cost).
    /// Measured 2026-12-15: on Experiment 1, 0.01 cuts 7.31 → 4.75 evaluations per frame at the same fit
    /// (RMS median 0.00024 → 0.00021 mm, ρ 0.997 both, Table I within 0.05). Measured 2026-12-25, 0.01
    /// against 0.1: on Experiment 1's 36 frames 4.89 → 4.19 evaluations per frame, Table III median
    /// 2.6e-4 → 4.7e-5 mm and max 0.363 → 0.148, Table I mean r 0.770 → 0.899, held-out ρ 0.990 → 0.999;
    /// on 12, 24 and 30 frames of it 6.75 / 5.75 / 5.37 → 5.75 / 4.83 / 4.53 evaluations at a fit as
    /// good or better; the warped synthetic talker of `tests/it/adapt.rs` 0.064 → 0.044 mm. A frame
    /// driven to a residual of 1e-13 m by steps that each gain little picks, among the commands that fit
    /// its end positions equally (they pin the command weakly: docs/inversion.md), one that the next
    /// frames must undo. Larger thresholds are a draw from the chaotic spread: 0.3 and 0.5 save more on
    /// Experiment 1 (4.11, 3.92 evaluations per frame, max 0.176, 0.114 mm) but fit the warped talker at
    /// 0.058 and 0.103 mm, and 0.2 left one of its controls at r 0.18. On the four AnimFace takes 0.01
    /// ran 1.6× faster (2026-12-15) but fitted worse (EyebrowsMoCap RMS median 1.70 → 1.84 mm, held-out
    /// ρ 0.61 → 0.56), and 0.1 did too (2026-12-25: NoseMoCap's test RMS +2.2 %, docs/inversion.md): a
    /// Jacobian carried over 20 redundant controls under-predicts what a real take's frame can still
    /// gain. Bounds: 0 … 0.5.
    pub min_predicted_decrease: f64,
    /// Gauss-Newton: take a frame's first step from a residual predicted by the last frames' motion
    /// and the carried Jacobian instead of simulating its seed (`inversion/predict.rs`). Default
    /// false. Measured on the four AnimFace takes (one run): 13–29 % fewer evaluations per frame
    /// (2.20–3.44 → 1.74–2.71), the test RMS median within 1.2 % (CheeksMoCap's 3 % lower), held-out ρ
    /// within 2.2 % (but EyebrowsMoCap's, ~0.1 either way); a segment of a long take fits as close to
    /// the sequential run as the usual search's does (every eighth frame simulates its seed). A
    /// calibration on its commands fits worse (a node-made talker's test part 0.920 mm against 0.772),
    /// and exact targets are fitted less closely (Experiment 1's RMS median 0.0005 → 0.09 mm).
    pub predict_first_step: bool,
    /// Solve the jaw's angle per frame as one more unknown beside the commands (within the jaw's range
    /// and its speed limit; its translation stays as given): `true` / `false` force it; `null` (default)
    /// = when the recording has no jaw markers (the study decides; an inversion outside a study keeps
    /// the jaw as given). The solved angles replace the study's jaw series.
    pub solve_jaw: Option<bool>,
    /// The run stops as diverged when a frame's RMS exceeds this (mm). Default 20. Bounds: > 0.
    pub divergence_rms_mm: f64,
    /// ... or when a command's magnitude exceeds this. Default 1000. Bounds: > 0.
    pub divergence_command: f64,
}

/// The largest regularisation weight (m²): at 1 m² a command of 0.001 costs as much as a 1 mm miss, so
/// every command is held at rest; beyond it a weight only hides a typing error. The page and the CLI
/// show the message of this one check.
pub const MAX_WEIGHT_M2: f64 = 1.0;

/// The default for recordings: Gauss-Newton in the box [0, 1] with `w_size` = [`REAL_W_SIZE`], `w_change`
/// = [`REAL_W_CHANGE`] and no predicted-decrease stop (see `min_predicted_decrease`).
impl Default for InversionOptions {
    fn default() -> Self {
        InversionOptions {
            w_size: REAL_W_SIZE,
            w_change: REAL_W_CHANGE,
            min_predicted_decrease: 0.0,
            ..InversionOptions::new(Solver::GaussNewton, Constraint::Bounds)
        }
    }
}

/// The default `w_size` (m²) for recordings, the effort term (Σ u², as static optimisation in
/// biomechanics minimises activation): 20 controls are redundant on ~20 markers, and without it
/// antagonists co-contracted at full command for free. Chosen by held-out error on the four AnimFace
/// takes with `w_change` = 1e-7 (README, "Regularisation", one run each, 2026-12-16, model 0.2.0): 0 →
/// mean held-out RMS 2.40 mm, ρ 0.854; 3e-7 → 2.32, 0.868; **1e-6 → 2.33, 0.870**; 3e-6 → 2.42, 0.866;
/// 1e-5 → 2.57, 0.860. At 1e-6 CheeksMoCap's commands sit at the bound 1 in 5 % of the frames (21 %
/// without), jump by more than 0.5 between frames in 0.02 % of the steps (2.8 %), and the inversion runs
/// about 1.3× faster (fewer rejected steps).
pub const REAL_W_SIZE: f64 = 1e-6;

/// The default `w_change` (m²) for recordings, chosen by held-out error on the four AnimFace takes
/// (README, "Regularisation"): 0 → mean held-out RMS 2.97 mm and ρ 0.69; 1e-7 → 2.86 mm and 0.79 (the
/// best of 0, 1e-7, 1e-6, 1e-5 and of `w_accel` 1e-7 … 1e-5); commands then follow the data instead of
/// jumping between the bounds. Synthetic data made by the model itself (Experiment 1) are exactly
/// identifiable and use the paper's unregularised cost ([`InversionOptions::new`]).
pub const REAL_W_CHANGE: f64 = 1e-7;

impl InversionOptions {
    /// The paper's cost for a solver and constraint: no regularisation (`w_size` = `w_change` =
    /// `w_accel` = 0) — what Experiment 1 uses.
    pub fn new(solver: Solver, constraint: Constraint) -> Self {
        InversionOptions {
            solver,
            constraint,
            lower: 0.0,
            upper: 1.0,
            w_size: 0.0,
            w_change: 0.0,
            w_accel: 0.0,
            powell_ftol: 1e-8,
            powell_line_tol: 1e-6,
            max_evals_per_frame: None,
            tol_rms_mm: 0.0,
            broyden_on_reject: true,
            rejects_before_refresh: 4,
            min_predicted_decrease: 0.1,
            predict_first_step: false,
            solve_jaw: None,
            divergence_rms_mm: 20.0,
            divergence_command: 1000.0,
        }
    }

    /// From JSON (`{}` = defaults); an unknown or malformed field is refused with its path, then
    /// [`Self::validate`].
    pub fn from_json(text: &str) -> Result<Self> {
        let o: InversionOptions = crate::error::from_json_fields(text, "options")?;
        o.validate()?;
        Ok(o)
    }

    /// The evaluation budget per frame.
    pub fn max_evals(&self) -> usize {
        self.max_evals_per_frame.unwrap_or(if self.solver == Solver::Powell { 4000 } else { 40 })
    }

    /// Checks every field against its bounds; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let field = |name: &str, ok: bool, what: String| {
            if ok {
                Ok(())
            } else {
                Err(CoreError::arg(format!("options.{name}"), what))
            }
        };
        field(
            "lower",
            self.lower.is_finite() && self.upper.is_finite() && self.lower <= self.upper,
            format!("lower {} must be finite and ≤ upper {}", self.lower, self.upper),
        )?;
        for (name, w) in [("w_size", self.w_size), ("w_change", self.w_change), ("w_accel", self.w_accel)] {
            field(
                name,
                (0.0..=MAX_WEIGHT_M2).contains(&w),
                format!("{w}: a weight is between 0 and {MAX_WEIGHT_M2} m²"),
            )?;
        }
        field(
            "powell_ftol",
            self.powell_ftol > 0.0 && self.powell_ftol < 1.0,
            format!("{}: must be in (0, 1)", self.powell_ftol),
        )?;
        field(
            "powell_line_tol",
            self.powell_line_tol > 0.0 && self.powell_line_tol < 0.1,
            format!("{}: must be in (0, 0.1)", self.powell_line_tol),
        )?;
        field(
            "max_evals_per_frame",
            (1..=1_000_000).contains(&self.max_evals()),
            format!("{}: must be 1 … 1000000", self.max_evals()),
        )?;
        field(
            "tol_rms_mm",
            self.tol_rms_mm >= 0.0 && self.tol_rms_mm.is_finite(),
            format!("{}: must be ≥ 0 mm", self.tol_rms_mm),
        )?;
        field(
            "rejects_before_refresh",
            (1..=100).contains(&self.rejects_before_refresh),
            format!("{}: must be 1 … 100", self.rejects_before_refresh),
        )?;
        field(
            "min_predicted_decrease",
            (0.0..=0.5).contains(&self.min_predicted_decrease),
            format!("{}: must be 0 … 0.5", self.min_predicted_decrease),
        )?;
        field(
            "divergence_rms_mm",
            self.divergence_rms_mm > 0.0,
            format!("{}: must be > 0 mm", self.divergence_rms_mm),
        )?;
        field("divergence_command", self.divergence_command > 0.0, format!("{}: must be > 0", self.divergence_command))
    }
}
