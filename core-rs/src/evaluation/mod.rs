//! The evaluation of solved commands, used by [`crate::study::Study`]: per-marker 3-D correlation
//! (eq. 7) for tracked and held-out markers apart, per-marker RMS, the Table III summary — all in the
//! **talker's millimetres** (the targets' displacements divided by the scale the preparation gave them,
//! whatever face is used; the model's millimetres only in `table3_model_mm`) — and, with a test split,
//! the same figures for the training and the test part beside the data-only floor ([`floor`]).

pub mod floor;
pub mod split;

use crate::inversion::track::replay_nodes;
use crate::math::metrics::{corr3_checked, rms_between, rms_summary_of_sds, sd3, RmsSummary};
use crate::{Model, Result};
use floor::{frame_rms, median, PcaFloor};
use glam::DVec3;
use serde::Serialize;
pub use split::{Split, SplitOptions};

/// A command at or above this share of its upper bound counts as at the bound.
pub const AT_BOUND: f64 = 0.98;

/// The size of the second data-only floor reported beside the one with the fit's own number of free
/// numbers: 7, where the paper's 11–20 % of the movement sits on unseen time.
pub const SMALL_FLOOR_K: usize = 7;

/// One marker's fit.
#[derive(Debug, Clone, Serialize)]
pub struct MarkerFit {
    /// Marker name.
    pub marker: String,
    /// Node it is compared with.
    pub node: u32,
    /// 3-D correlation (eq. 7) between the marker and node trajectories (None when undefined: a
    /// marker missing in some frame, or fewer than 3 frames).
    pub rho: Option<f64>,
    /// RMS distance marker – node over the frames (mm, talker's).
    pub rms_mm: Option<f64>,
}

/// The figures of one part of a split take (mm, talker's).
#[derive(Debug, Clone, Serialize)]
pub struct Part {
    /// Its frames, `[first, end)`.
    pub frames: [usize; 2],
    /// Table III summary of the per-frame RMS of the tracked markers, and their movement.
    pub table3: Option<RmsSummary>,
    /// The RMS median over the whole take's movement (the scale the paper's percentages use; a quiet
    /// test part would look worse over its own).
    pub rms_over_movement: Option<f64>,
    /// The RMS median over the part's own movement (`table3.movement`).
    pub rms_over_part_movement: Option<f64>,
    /// Mean ρ of the tracked markers over the part.
    pub mean_rho_tracked: Option<f64>,
    /// Mean ρ of the held-out markers over the part.
    pub mean_rho_held_out: Option<f64>,
    /// RMS median (per frame over the held-out markers) of the held-out markers.
    pub held_out_rms_mm: Option<f64>,
    /// The free numbers per frame of the fit (commands + jaw degrees of freedom): the floor's k.
    pub pca_k: usize,
    /// The data-only floor with `pca_k` components learned on the training part: its RMS median.
    pub pca_floor_mm: Option<f64>,
    /// The RMS median over the floor.
    pub over_pca_floor: Option<f64>,
    /// The floor with [`SMALL_FLOOR_K`] components: its RMS median.
    pub pca7_mm: Option<f64>,
    /// The floor's prediction of the held-out markers from the tracked ones: its RMS median.
    pub pca_held_out_rms_mm: Option<f64>,
    /// The held-out markers' RMS over the floor's prediction's.
    pub held_out_over_pca: Option<f64>,
    /// The share of the part's frames in which some command is at its bound (≥ [`AT_BOUND`]).
    pub commands_at_bound: Option<f64>,
}

/// The evaluation of an inversion.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    /// `"talker_mm"`: every figure but `table3_model_mm` is in the talker's millimetres.
    pub units: &'static str,
    /// Frames evaluated.
    pub frames: usize,
    /// Tracked markers.
    pub tracked: Vec<MarkerFit>,
    /// Held-out markers.
    pub held_out: Vec<MarkerFit>,
    /// Mean ρ of tracked markers (those defined).
    pub mean_rho_tracked: Option<f64>,
    /// Mean ρ of held-out markers.
    pub mean_rho_held_out: Option<f64>,
    /// Table III summary of the per-frame RMS of the tracked markers (mm, talker's).
    pub table3: Option<RmsSummary>,
    /// Each frame's RMS over the tracked markers present (mm, talker's; null: none present): the
    /// series `table3` summarises, and what the page plots.
    pub frame_rms_mm: Vec<Option<f64>>,
    /// The same in the model's millimetres (what the inversion minimised; equal to `table3` on the
    /// adapted face, whose motion is unscaled).
    pub table3_model_mm: Option<RmsSummary>,
    /// The training part's figures, with a test split.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub train: Option<Part>,
    /// The test part's figures, with a test split.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub test: Option<Part>,
    /// With a profile's corrective: the fit without it and its share of the motion.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub corrective: Option<CorrectiveShare>,
}

/// What a profile's corrective adds: the same commands on the physics alone, and the correction's
/// size (mm, talker's).
#[derive(Debug, Clone, Serialize)]
pub struct CorrectiveShare {
    /// Table III of the tracked markers without the corrective.
    pub without_table3: Option<RmsSummary>,
    /// The training part's RMS median without it.
    pub without_train_rms_mm: Option<f64>,
    /// The test part's RMS median without it.
    pub without_test_rms_mm: Option<f64>,
    /// The test part's held-out RMS median without it.
    pub without_test_held_out_rms_mm: Option<f64>,
    /// The correction at the tracked markers: per-frame RMS, median over the test part (over all frames
    /// without a split).
    pub correction_rms_mm: Option<f64>,
    /// That over the take's movement.
    pub correction_over_movement: Option<f64>,
}

impl CorrectiveShare {
    /// The share from the evaluation without the corrective and the corrections (frames × tracked
    /// markers, m, model frame) over `frames`.
    pub fn new(without: &Evaluation, c: &Compare, corrections: &[Vec<DVec3>], frames: std::ops::Range<usize>) -> Self {
        let zero = vec![DVec3::ZERO; c.tracked.len()];
        let mut rms: Vec<f64> = frames
            .filter_map(|k| {
                let mm: Vec<DVec3> = corrections[k][..c.tracked.len()].iter().map(|v| *v / c.scale * 1000.0).collect();
                frame_rms(&mm, &zero)
            })
            .collect();
        let correction_rms_mm = median(&mut rms);
        CorrectiveShare {
            without_table3: without.table3.clone(),
            without_train_rms_mm: without.train.as_ref().and_then(|p| p.table3.as_ref().map(|t| t.median)),
            without_test_rms_mm: without.test.as_ref().and_then(|p| p.table3.as_ref().map(|t| t.median)),
            without_test_held_out_rms_mm: without.test.as_ref().and_then(|p| p.held_out_rms_mm),
            correction_over_movement: ratio(correction_rms_mm, without.table3.as_ref().map(|t| t.movement)),
            correction_rms_mm,
        }
    }
}

/// What an evaluation compares: the targets (frames × markers, model frame, m), the marker names, the
/// scale the targets' displacements carry (model metres per talker metre, per model axis), the
/// (marker, node) pairs, and with a split the commands and the fit's free numbers per frame.
pub struct Compare<'a> {
    /// The targets.
    pub targets: &'a [Vec<DVec3>],
    /// Marker names.
    pub names: &'a [String],
    /// [`crate::preprocess::Prepared::target_scale`] (1 for targets already in the talker's units).
    pub scale: DVec3,
    /// Tracked pairs.
    pub tracked: &'a [(usize, u32)],
    /// Held-out pairs.
    pub held_out: &'a [(usize, u32)],
    /// The test split, if any.
    pub split: Option<Split>,
    /// The free numbers per frame (the floor's k).
    pub free: usize,
}

/// Per-frame targets of `pairs` (marker, node) from frames × markers points.
pub fn targets(traj: &[Vec<DVec3>], pairs: &[(usize, u32)]) -> Vec<Vec<DVec3>> {
    traj.iter().map(|f| pairs.iter().map(|&(m, _)| f[m]).collect()).collect()
}

/// The points of both sides in the talker's mm, frames × pairs, for tracked and held-out, read from
/// the targets and the states where they are (the same arithmetic, without a copy: 0.5 KB a frame on a
/// face's markers, 19 MB of a 10-minute run's module memory for good in a browser); only the floors of
/// a split take read the data as series (`data`).
struct TalkerPoints<'a> {
    targets: &'a [Vec<DVec3>],
    pairs: [&'a [(usize, u32)]; 2],
    states: &'a [Vec<DVec3>],
    /// where each side's nodes begin in a state (tracked, then held-out)
    offset: [usize; 2],
    width: [usize; 2],
    scale: DVec3,
}

impl TalkerPoints<'_> {
    /// Frame `k`'s data of the `j`-th pair of `side`.
    fn datum(&self, side: usize, k: usize, j: usize) -> DVec3 {
        self.targets[k][self.pairs[side][j].0] / self.scale * 1000.0
    }
    /// Frame `k`'s data of every pair of `side`.
    fn data_frame(&self, side: usize, k: usize) -> Vec<DVec3> {
        (0..self.width[side]).map(|j| self.datum(side, k, j)).collect()
    }
    /// Every frame's data of `side`.
    fn data(&self, side: usize) -> Vec<Vec<DVec3>> {
        (0..self.states.len()).map(|k| self.data_frame(side, k)).collect()
    }
    /// Frame `k`'s fit of the `j`-th pair of `side`.
    fn fit(&self, side: usize, k: usize, j: usize) -> DVec3 {
        self.states[k][self.offset[side] + j] / self.scale * 1000.0
    }
    /// Frame `k`'s fit of every pair of `side`.
    fn fit_frame(&self, side: usize, k: usize) -> Vec<DVec3> {
        (0..self.width[side]).map(|j| self.fit(side, k, j)).collect()
    }
}

impl Compare<'_> {
    fn talker_points<'s>(&'s self, states: &'s [Vec<DVec3>]) -> TalkerPoints<'s> {
        TalkerPoints {
            targets: self.targets,
            pairs: [self.tracked, self.held_out],
            states,
            offset: [0, self.tracked.len()],
            width: [self.tracked.len(), self.held_out.len()],
            scale: self.scale,
        }
    }
}

/// Each pair's fit over `frames`.
fn fits(
    p: &TalkerPoints,
    side: usize,
    names: &[String],
    pairs: &[(usize, u32)],
    frames: std::ops::Range<usize>,
) -> Vec<MarkerFit> {
    pairs
        .iter()
        .enumerate()
        .map(|(j, &(mk, node))| {
            let a: Vec<DVec3> = frames.clone().map(|k| p.datum(side, k, j)).collect();
            let b: Vec<DVec3> = frames.clone().map(|k| p.fit(side, k, j)).collect();
            // over the frames where the marker is present (a recording's gaps), when they are at
            // least half of the part's: a correlation over a few frames would say little
            let (a_, b_): (Vec<DVec3>, Vec<DVec3>) =
                a.iter().zip(&b).filter(|(x, y)| x.is_finite() && y.is_finite()).map(|(x, y)| (*x, *y)).unzip();
            let rho = if 2 * a_.len() >= a.len() { corr3_checked(&a_, &b_) } else { None };
            MarkerFit { marker: names[mk].clone(), node, rho, rms_mm: rms_between(&a, &b) }
        })
        .collect()
}

fn mean(v: &[MarkerFit]) -> Option<f64> {
    let r: Vec<f64> = v.iter().filter_map(|f| f.rho).collect();
    if r.is_empty() {
        None
    } else {
        Some(r.iter().sum::<f64>() / r.len() as f64)
    }
}

/// Table III over `frames`: the tracked markers' per-frame RMS and their movement.
fn table3(p: &TalkerPoints, frames: std::ops::Range<usize>) -> Option<RmsSummary> {
    let rms: Vec<f64> = frames.clone().filter_map(|k| frame_rms(&p.data_frame(0, k), &p.fit_frame(0, k))).collect();
    let markers = if p.states.is_empty() { 0 } else { p.width[0] };
    // one marker's series at a time: the standard deviation of each that moves
    let sds: Vec<f64> = (0..markers)
        .map(|j| frames.clone().map(|k| p.datum(0, k, j)).filter(|q| q.is_finite()).collect::<Vec<_>>())
        .filter(|t| t.len() > 1)
        .map(|t| sd3(&t))
        .collect();
    (rms.len() > 1 && !sds.is_empty()).then(|| rms_summary_of_sds(&rms, sds.into_iter()))
}

fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    a.zip(b).map(|(a, b)| a / b).filter(|r| r.is_finite())
}

/// One part's figures beside the floors learned on the training part.
fn part(
    c: &Compare,
    p: &TalkerPoints,
    data: &[Vec<Vec<DVec3>>; 2],
    frames: std::ops::Range<usize>,
    floors: &[Option<PcaFloor>; 2],
    commands: &[Vec<f64>],
    take_movement: Option<f64>,
) -> Part {
    let t3 = table3(p, frames.clone());
    let held = fits(p, 1, c.names, c.held_out, frames.clone());
    let tracked = fits(p, 0, c.names, c.tracked, frames.clone());
    let held_out_rms_mm = median(
        &mut frames.clone().filter_map(|k| frame_rms(&p.data_frame(1, k), &p.fit_frame(1, k))).collect::<Vec<_>>(),
    );
    let judge = |f: &Option<PcaFloor>| f.as_ref().and_then(|f| f.judge(&data[0], &data[1], frames.clone()));
    let (big, small) = (judge(&floors[0]), judge(&floors[1]));
    let rms = t3.as_ref().map(|t| t.median);
    let pca_floor_mm = big.map(|f| f.rms_median_mm);
    let pca_held_out_rms_mm = big.and_then(|f| f.held_out_rms_mm);
    let cmds = &commands[frames.start.min(commands.len())..frames.end.min(commands.len())];
    Part {
        frames: [frames.start, frames.end],
        rms_over_movement: ratio(rms, take_movement),
        rms_over_part_movement: t3.as_ref().map(|t| t.median / t.movement).filter(|r| r.is_finite()),
        table3: t3,
        mean_rho_tracked: mean(&tracked),
        mean_rho_held_out: mean(&held),
        held_out_over_pca: ratio(held_out_rms_mm, pca_held_out_rms_mm),
        held_out_rms_mm,
        pca_k: floors[0].as_ref().map_or(c.free, |f| f.k),
        over_pca_floor: ratio(rms, pca_floor_mm),
        pca_floor_mm,
        pca7_mm: small.map(|f| f.rms_median_mm),
        pca_held_out_rms_mm,
        commands_at_bound: (!cmds.is_empty())
            .then(|| cmds.iter().filter(|u| u.iter().any(|&v| v >= AT_BOUND)).count() as f64 / cmds.len() as f64),
    }
}

/// Replays `commands` from rest with `jaw` and compares with the recording; `rms_mm` per frame in the
/// model's mm (the inversion's; empty: none) for `table3_model_mm`.
pub fn evaluate<J: Copy + Into<crate::JawPose>>(
    model: &Model,
    c: &Compare,
    jaw: &[J],
    commands: &[Vec<f64>],
    rms_mm: &[f64],
) -> Result<Evaluation> {
    let nodes: Vec<u32> = c.tracked.iter().chain(c.held_out).map(|p| p.1).collect();
    let replayed = replay_nodes(model, &model.rest_state(), commands, &jaw[..commands.len()], &nodes)?;
    Ok(evaluate_states(c, &replayed, commands, rms_mm))
}

/// Compares the recording with node positions already at hand: `states[k][j]` is frame k's position of
/// the j-th node of `tracked` then `held_out` (e.g. kept by the inversion as it went: its states are
/// the replay's, bit for bit, so no second pass is needed).
pub fn evaluate_states(c: &Compare, states: &[Vec<DVec3>], commands: &[Vec<f64>], rms_mm: &[f64]) -> Evaluation {
    let n = states.len();
    let p = c.talker_points(states);
    let tracked = fits(&p, 0, c.names, c.tracked, 0..n);
    let held_out = fits(&p, 1, c.names, c.held_out, 0..n);
    // the model's mm: one marker's series at a time
    let model_sd = |&(mk, _): &(usize, u32)| {
        sd3(&(0..n).map(|k| c.targets[k][mk] * 1000.0).filter(|p| p.is_finite()).collect::<Vec<_>>())
    };
    let table3_model_mm =
        (n > 1 && rms_mm.len() == n).then(|| rms_summary_of_sds(rms_mm, c.tracked.iter().map(model_sd)));
    // a split judges only what was inverted: both parts must lie in the frames solved
    let split = c.split.filter(|s| s.test[1] <= n);
    let table3 = table3(&p, 0..n);
    let frame_rms_mm = (0..n).map(|k| frame_rms(&p.data_frame(0, k), &p.fit_frame(0, k))).collect();
    let movement = table3.as_ref().map(|t| t.movement);
    let (train, test) = match split {
        Some(s) => {
            let data = [p.data(0), p.data(1)];
            let floors = [c.free, SMALL_FLOOR_K].map(|k| PcaFloor::learn(&data[0], &data[1], s.train(), k));
            let judge = |r| part(c, &p, &data, r, &floors, commands, movement);
            (Some(judge(s.train())), Some(judge(s.test())))
        }
        None => (None, None),
    };
    Evaluation {
        units: "talker_mm",
        frames: n,
        mean_rho_tracked: mean(&tracked),
        mean_rho_held_out: mean(&held_out),
        table3,
        frame_rms_mm,
        table3_model_mm,
        tracked,
        held_out,
        train,
        test,
        corrective: None,
    }
}
