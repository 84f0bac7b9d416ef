//! The inversion's report: one typed schema that `facedyn invert --json`, `facedyn batch` (each take's
//! `<name>.report.json`) and the page (`Engine.inversionReportJson`) all emit. Its fields are documented
//! once, here, and in docs/report.md.

use super::Study;
use crate::error::{CoreError, Result};
use crate::evaluation::Evaluation;
use crate::inversion::track::{Recovery, Stop};
use crate::inversion::Termination;
use crate::physics::model::JawPose;
use crate::preprocess::{Gap, RegistrationReport, Setup, Summary};
use serde::Serialize;

/// What an inversion gave: its run, its evaluation (the talker's millimetres, the test part and its
/// floors when the preparation split the take) and what the preparation chose.
#[derive(Debug, Clone, Serialize)]
pub struct Report<'a> {
    /// The recording's file, when the report is written by the command line (else absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Frames inverted (from frame 0).
    pub frames: usize,
    /// Frames of the targets.
    pub total_frames: usize,
    /// Wall-clock seconds of the inversion, when the caller timed it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    /// Frames per second over `seconds`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames_per_second: Option<f64>,
    /// Forward simulations of a frame, in all.
    pub evals: usize,
    /// `evals` per frame inverted.
    pub evals_per_frame: f64,
    /// Why the run ended before its last frame (a message), or null.
    pub stopped: Option<&'a Stop>,
    /// Frames solved again from a safer seed.
    pub recoveries: &'a [Recovery],
    /// Each frame's RMS distance of the tracked markers to their nodes after its solve (mm, the targets'
    /// space: the model's millimetres on the default face).
    pub rms_mm: Vec<f64>,
    /// Why the solver stopped on each frame.
    pub termination: Vec<Termination>,
    /// The jaw the commands play with over the frames inverted.
    pub jaw: JawSpan,
    /// The fit in the talker's millimetres: every marker's ρ and RMS, Table III, the training and test
    /// parts with their data-only floors (see [`Evaluation`]).
    pub evaluation: Evaluation,
    /// With a synthetic recording's true commands: per control, Pearson r with the inverted ones (the
    /// paper's Table I); else null.
    pub table1: Option<Vec<(String, Option<f64>)>>,
    /// What the preparation chose and measured; null for targets loaded already prepared (the demo).
    pub preparation: Option<PreparationSummary<'a>>,
}

/// `[min, max]` of each jaw component over the frames inverted (null over no frame).
#[derive(Debug, Clone, Serialize)]
pub struct JawSpan {
    /// Whether the inversion solved the jaw beside the commands (no jaw markers).
    pub solved: bool,
    /// Opening angle (degrees).
    pub deg: Option<[f64; 2]>,
    /// Protrusion (mm).
    pub protrusion_mm: Option<[f64; 2]>,
    /// Lateral shift (mm).
    pub lateral_mm: Option<[f64; 2]>,
}

/// The preparation's choices and figures, without its per-frame series.
#[derive(Debug, Clone, Serialize)]
pub struct PreparationSummary<'a> {
    /// What was chosen (from the data or the options).
    pub setup: &'a Setup,
    /// Steps applied, in order.
    pub steps: &'a [String],
    /// The registration onto the face.
    pub registration: &'a RegistrationReport,
    /// The warp onto the talker, when the face was adapted.
    pub adapt: Option<AdaptSummary>,
    /// The head fit's residual (mm).
    pub head_residual: &'a Summary,
    /// Jaw angle (degrees).
    pub jaw_deg: &'a Summary,
    /// The jaw's degrees of freedom (1 or 3).
    pub jaw_dof: u8,
    /// Jaw protrusion (mm).
    pub jaw_protrusion_mm: &'a Summary,
    /// Jaw lateral shift (mm).
    pub jaw_lateral_mm: &'a Summary,
    /// The jaw markers' distance from the fitted rigid pose (mm).
    pub jaw_residual_mm: &'a Summary,
    /// The recording's gaps.
    pub gaps: &'a [Gap],
    /// Warnings.
    pub warnings: &'a [String],
}

/// The warp onto the talker, in figures.
#[derive(Debug, Clone, Serialize)]
pub struct AdaptSummary {
    /// Landmarks of the warp.
    pub landmarks: usize,
    /// RMS distance of the tracked markers at rest to their warped nodes (mm).
    pub rest_residual_mm: f64,
    /// The same for the held-out markers to the nearest warped node (mm).
    pub held_out_rest_residual_mm: Option<f64>,
}

impl Study {
    /// The inversion's report; `file` and `seconds` when the caller has them.
    pub fn report(&self, file: Option<String>, seconds: Option<f64>) -> Result<Report<'_>> {
        let inv = self.inversion.as_ref().ok_or_else(|| CoreError::arg("inversion", "start an inversion first"))?;
        let r = &inv.result;
        let done = r.commands.len();
        Ok(Report {
            file,
            frames: done,
            total_frames: self.frames(),
            seconds,
            frames_per_second: seconds.map(|s| done as f64 / s.max(1e-9)),
            evals: r.evals,
            evals_per_frame: r.evals as f64 / done.max(1) as f64,
            stopped: r.stopped.as_ref(),
            recoveries: &r.recoveries,
            rms_mm: r.reports.iter().map(|x| x.rms_mm).collect(),
            termination: r.reports.iter().map(|x| x.termination).collect(),
            jaw: self.jaw_span(inv.solves_jaw(), done),
            evaluation: self.evaluate()?,
            table1: self.table1(),
            preparation: self.prepared().map(preparation_summary),
        })
    }

    /// The report as JSON text.
    pub fn report_json(&self) -> Result<String> {
        serde_json::to_string(&self.report(None, None)?).map_err(|e| CoreError::arg("report", e.to_string()))
    }

    fn jaw_span(&self, solved: bool, frames: usize) -> JawSpan {
        let poses = &self.targets.jaw[..frames.min(self.targets.jaw.len())];
        let span = |f: &dyn Fn(&JawPose) -> f64| -> Option<[f64; 2]> {
            poses.iter().map(f).fold(None, |a, v| Some(a.map_or([v, v], |[lo, hi]| [lo.min(v), hi.max(v)])))
        };
        JawSpan {
            solved,
            deg: span(&|p| p.angle.to_degrees()),
            protrusion_mm: span(&|p| p.protrusion * 1e3),
            lateral_mm: span(&|p| p.lateral * 1e3),
        }
    }
}

fn preparation_summary(p: &crate::preprocess::Prepared) -> PreparationSummary<'_> {
    PreparationSummary {
        setup: &p.setup,
        steps: &p.steps,
        registration: &p.registration,
        adapt: p.adapt.as_ref().map(|a| AdaptSummary {
            landmarks: a.config.landmarks.len(),
            rest_residual_mm: a.rest_residual_mm,
            held_out_rest_residual_mm: a.held_out_rest_residual_mm,
        }),
        head_residual: &p.head_residual,
        jaw_deg: &p.jaw_deg,
        jaw_dof: p.jaw_dof,
        jaw_protrusion_mm: &p.jaw_protrusion_mm,
        jaw_lateral_mm: &p.jaw_lateral_mm,
        jaw_residual_mm: &p.jaw_residual_mm,
        gaps: &p.gaps,
        warnings: &p.warnings,
    }
}
