//! A frame's first Gauss-Newton step taken from a predicted residual instead of a simulated one
//! (`InversionOptions::predict_first_step`, off by default): fewer forward frames per data frame.
//!
//! A frame's usual search simulates its seed (the previous commands extrapolated) only to learn the
//! residual its first step is computed from; on a real take that step then gains less than 0.1 % of
//! the cost in most frames, so most frames cost two simulations. The seed's residual can be predicted
//! without one: the tracked nodes keep the velocity they had over the last frame (2 y₋₁ − y₋₂) and
//! move by the carried Jacobian times the seed's change of the variables; the regularisation rows
//! are exact. The step from that prediction is simulated, its point becomes the frame's start, and
//! the search goes on from there while a next step is predicted to gain at least
//! [`STOP_AFTER_PREDICTED_STEP`] of the cost. The frame after a busy one ([`BUSY_FRAME_EVALUATIONS`])
//! or a badly missed one ([`MISSED_FRAME_RATIO`]), and every [`SEEDED_EVERY`]th, simulates its seed.
//! Every residual the search keeps is a simulated one: a wrong prediction costs accuracy in the step
//! it chose, never a figure for a point not simulated.
//!
//! Measured on the four AnimFace takes (default face, test parts, talker's mm; three runs each, with
//! the Jacobian's difference step at 0.8, 1.0 and 1.2 × 10⁻³, to see each figure's spread; 2026-12-25),
//! means of the three, Jaw / Cheeks / Eyebrows / Nose: evaluations per frame 2.30 / 2.44 / 2.26 / 3.39
//! → 1.86 / 1.60 / 1.87 / 2.84; test RMS median 1.932 / 3.681 / 1.745 / 4.189 → 1.933 / 3.643 / 1.752 /
//! 4.206 mm; held-out ρ 0.680 / 0.789 / 0.114 / 0.577 → 0.684 / 0.782 / 0.104 / 0.572 (the usual
//! search's own spread over the three runs: RMS ±0.4 / 0.8 / 0.2 / 1.0 %, ρ ±0.1 / 0.4 / 40 / 0.6 %).
//! The seed's residual is predicted to 0.02–0.07 mm RMS (against 1.6 mm of residual). Designs
//! measured and not kept: no rule for the frame after a busy one (NoseMoCap 4.18 / 4.79 / 4.34 mm);
//! the busy rule alone (4.44 / 4.15 / 4.23); a quadratic extrapolation of the nodes (4.33 / 5.37 /
//! 4.22); Broyden's update from the predicted step (the prediction's error then enters the Jacobian:
//! NoseMoCap 8.9 mm); a predicted step on every other frame only (2.07 / 1.82 / 1.93 / 2.85
//! evaluations).
//!
//! With a seed simulated every eighth frame too (2026-12-25, one run; the usual search, then the
//! prediction without and with it): evaluations per frame 2.27 / 2.46 / 2.20 / 3.44 → 1.84 / 1.63 /
//! 1.91 / 2.79 → 1.97 / 1.74 / 1.90 / 2.71, test RMS median 1.936 / 3.700 / 1.745 / 4.190 → 1.932 /
//! 3.671 / 1.751 / 4.235 → 1.931 / 3.588 / 1.765 / 4.184 mm, held-out ρ 0.679 / 0.792 / 0.166 / 0.578
//! → 0.689 / 0.788 / 0.180 / 0.564 → 0.683 / 0.786 / 0.080 / 0.565; and JawMoCap's 600 frames in two
//! segments as close to the sequential run as the usual search's ([`SEEDED_EVERY`]).
//!
//! Why it is not the default: a calibration fitted to the commands it gives fits worse (a node-made
//! take, `tests/it/calibrate.rs`: 0.920 mm on its test part against 0.772; 0.849 without the
//! seeded frames), NoseMoCap's held-out ρ is 2 % lower, and on Experiment 1 (exact targets, the
//! paper's cost) frames end early: RMS median 0.0005 → 0.09 mm.

use super::problem::{Problem, Residuals};
use super::track::Inversion;
use glam::DVec3;

/// What a predicted step needs of a frame's problem (the frame's problem in `frame.rs`).
pub(super) trait Predictable: Residuals {
    /// The markers the frame is fitted to (NaN = missing), one per tracked node.
    fn targets(&self) -> &[DVec3];
    /// The previous frame's answer (the variables the change is reckoned from).
    fn previous(&self) -> &[f64];
    /// The regularisation rows at `x` appended to `r` (no simulation: they weigh the variables only).
    fn regularisation_rows(&self, x: &[f64], r: &mut Vec<f64>);
}

/// After the predicted step a frame stops when the next step's predicted relative decrease of the
/// cost is below this (or the options' `min_predicted_decrease`, the larger). Measured, each without
/// the two rules below, with 1e-3
/// (1.16 / 1.12 / 1.11 / 1.16 evaluations per frame, JawMoCap's test RMS 1.94 → 2.11 mm), 1e-4 (1.47
/// … 1.59; EyebrowsMoCap 1.75 → 1.88), 1e-5 (kept) and 1e-6 (2.05 / 1.96 / 2.12 / 2.94: the gain gone).
pub(super) const STOP_AFTER_PREDICTED_STEP: f64 = 1e-5;

/// A frame after one that took more simulations than this simulates its seed (the usual search): a
/// frame that needed more than one step after its prediction (a Jacobian gone stale) is not followed
/// by another prediction, and the seed's step updates the Jacobian.
const BUSY_FRAME_EVALUATIONS: usize = 2;

/// A frame after one whose RMS is above this many times the median of the last [`RECENT_FRAMES`]
/// frames' simulates its seed: where the face misses the markers by far more than it usually does
/// (NoseMoCap's frames 700–790: 9 mm against 3–4), predicted steps leave the stretch more slowly
/// (NoseMoCap's test RMS 4.19 → 4.27 mm without this rule, 4.21 with it; 1.25 × gave 4.21 at 0.1 more
/// evaluations per frame on every take).
const MISSED_FRAME_RATIO: f64 = 1.5;

/// Every this many frames (of the run's own count) a frame simulates its seed: the usual search's two
/// simulations give the carried Jacobian a secant from this frame's own start, which predicted frames
/// do not (their step's residual is not compared with a simulated one). Without it a run remembers
/// its start for longer: JawMoCap's 600 frames in two segments (`tests/it/segments.rs`), the second
/// segment's skin 0.363 mm (median) from the sequential run's, against 0.158 with it (the sequential
/// run resumed at the boundary: 0.139; the usual search 0.195 against its own 0.124). Every 2nd
/// frame 0.182, every 4th 0.183, every 8th 0.158 (kept: the fewest simulations).
const SEEDED_EVERY: usize = 8;

/// The frames whose median RMS a frame's is compared with ([`MISSED_FRAME_RATIO`]; from the 30th on).
const RECENT_FRAMES: usize = 300;

impl Inversion {
    /// The tracked nodes' positions at the end of the next frame (`frame`) if they kept the velocity
    /// of the last one: 2 y₋₁ − y₋₂ from the current state and the previous frame's start. None before
    /// two frames are solved in a row (at the start, after a rewind) and after a busy frame
    /// ([`BUSY_FRAME_EVALUATIONS`]).
    pub(super) fn extrapolated_nodes(&self, frame: usize) -> Option<Vec<DVec3>> {
        let starts = &self.rewinds.starts;
        let n = starts.len();
        let in_a_row = frame >= 2 && n >= 2 && starts[n - 1].frame == frame && starts[n - 2].frame + 1 == frame;
        let busy = self.result.reports.last().is_none_or(|r| r.evals > BUSY_FRAME_EVALUATIONS);
        if !in_a_row || busy || frame % SEEDED_EVERY == 0 || self.last_frame_missed() {
            return None;
        }
        let before = &starts[n - 2].state.x;
        Some(self.nodes.iter().map(|&v| self.cur.x[v as usize] * 2.0 - before[v as usize]).collect())
    }

    /// Whether the last frame's RMS is above [`MISSED_FRAME_RATIO`] × the recent frames' median.
    fn last_frame_missed(&self) -> bool {
        let reports = &self.result.reports;
        let k = reports.len();
        if k < 30 {
            return false;
        }
        let mut recent: Vec<f64> = reports[k.saturating_sub(RECENT_FRAMES)..].iter().map(|r| r.rms_mm).collect();
        let mid = recent.len() / 2;
        let (_, median, _) = recent.select_nth_unstable_by(mid, f64::total_cmp);
        reports[k - 1].rms_mm > MISSED_FRAME_RATIO * *median
    }
}

/// The residuals predicted at `x` (the seed) from the extrapolated nodes `at`: per present marker
/// the extrapolated node plus the Jacobian `j` (the solver's rows, m × n) times the change `x − prev`,
/// minus the marker; then the regularisation rows, exact.
fn predicted_residuals<P: Predictable>(fp: &P, x: &[f64], at: &[DVec3], j: &[f64]) -> Vec<f64> {
    let n = x.len();
    let dx: Vec<f64> = x.iter().zip(fp.previous()).map(|(a, b)| a - b).collect();
    let mut r = Vec::with_capacity(j.len() / n.max(1));
    for (k, m) in fp.targets().iter().enumerate() {
        if m.is_finite() {
            let d = at[k] - *m;
            r.extend_from_slice(&[d.x, d.y, d.z]);
        }
    }
    for (i, ri) in r.iter_mut().enumerate() {
        *ri += (0..n).map(|c| j[i * n + c] * dx[c]).sum::<f64>();
    }
    fp.regularisation_rows(x, &mut r);
    r
}

/// The first step from the residuals predicted at the seed `x`, simulated: its point and residuals
/// (accepted as the frame's start), or None when its simulation fails or gives another residual
/// count (the caller then simulates the seed, as without a prediction).
pub(super) fn simulate_predicted_step<P: Predictable>(
    pb: &mut Problem<P>,
    x: &[f64],
    at: &[DVec3],
    j: &[f64],
    bounds: Option<(f64, f64)>,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let rp = predicted_residuals(&pb.inner, x, at, j);
    if rp.len() * x.len() != j.len() {
        return None;
    }
    let d = super::gauss_newton::damped_step(j, &rp, x, 1e-9, bounds);
    let clamp = |v: f64| bounds.map_or(v, |(lo, hi)| v.clamp(lo, hi));
    let x1: Vec<f64> = x.iter().zip(&d).map(|(a, s)| clamp(a + s)).collect();
    let mut r = Vec::new();
    (pb.residuals(&x1, &mut r) && r.len() == rp.len()).then(|| {
        pb.accept();
        (x1, r)
    })
}
