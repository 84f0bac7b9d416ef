//! PM section II, Experiment 1: synthetic triangle-wave commands on all 16 muscles, 11 nodes tracked on
//! one side, 8 held out on the other; inversion, replay, and Tables I–III beside the paper's numbers.

use crate::error::Result;
use crate::physics::config::{ModelConfig, MuscleSet};

use crate::inversion::track::{invert, replay, InversionOptions, Targets};
use crate::math::metrics::{corr3, pearson, rms_between, rms_summary, RmsSummary};
use crate::physics::model::Model;
use glam::DVec3;
use serde::Serialize;

/// Tracked nodes: right side (x < 0) and midline around the lips, chin and cheek (MediaPipe ids).
pub const TRACKED: [u32; 11] = [0, 37, 40, 61, 57, 17, 84, 181, 205, 199, 208];
/// Held-out nodes: left side (x > 0), mirror images of right-side ones (ids of 37, 40, 61, 57, 84, 181,
/// 205, 208 mirrored).
pub const HELD_OUT: [u32; 8] = [267, 270, 291, 287, 314, 405, 425, 428];

/// The paper's Table I (Pearson r, synthetic vs inverted activity, no constraint), by our control order.
pub const PAPER_TABLE1: [(&str, f64); 7] =
    [("LLS", 0.14), ("LAO+ZYG", -0.02), ("DAO", 0.28), ("DLI", 0.43), ("MENT", 0.38), ("OOS", 0.14), ("OOI", 0.65)];

/// The 36-sample triangle wave (0, 1/6, …, 1, …, 1/6) × 3.
pub fn triangle_wave() -> Vec<f64> {
    let one: Vec<f64> = (0..12).map(|k| if k <= 6 { k as f64 / 6.0 } else { (12 - k) as f64 / 6.0 }).collect();
    one.iter().cycle().take(36).copied().collect()
}

/// Experiment 1's results.
#[derive(Debug, Clone, Serialize)]
pub struct Experiment1 {
    /// Solver options used.
    pub options: InversionOptions,
    /// Table I: per control, Pearson r between the synthetic and the inverted commands, with the paper's.
    pub table1: Vec<Table1Row>,
    /// Table II: 3-D correlations (eq. 7) of the replayed against the synthetic node trajectories.
    pub table2: Table2,
    /// Table III: the per-frame RMS distribution (mm) and the movement amplitude (mm).
    pub table3: RmsSummary,
    /// The paper's Table III for the same experiment (no constraint / positive constraint).
    pub paper_table3: serde_json::Value,
    /// Mean one-frame simulations per data frame.
    pub evals_per_frame: f64,
    /// Frames inverted.
    pub frames: usize,
    /// Early stop, if any.
    pub stopped: Option<crate::inversion::track::Stop>,
    /// The inverted commands.
    pub commands: Vec<Vec<f64>>,
    /// Per frame: (RMS mm reached by the solver, evaluations).
    pub frames_report: Vec<(f64, usize)>,
}

/// A row of Table I.
#[derive(Debug, Clone, Serialize)]
pub struct Table1Row {
    /// Control.
    pub control: String,
    /// Our r.
    pub r: f64,
    /// The paper's r.
    pub paper: f64,
}

/// Table II.
#[derive(Debug, Clone, Serialize)]
pub struct Table2 {
    /// Tracked nodes: (landmark id, ρ).
    pub tracked: Vec<(u32, f64)>,
    /// Held-out nodes: (landmark id, ρ).
    pub held_out: Vec<(u32, f64)>,
    /// Mean over the tracked nodes (paper 0.895).
    pub mean_tracked: f64,
    /// Mean over the held-out nodes (paper 0.851).
    pub mean_held_out: f64,
}

/// Experiment 1's synthetic recording on `model`: the triangle-wave commands (frames × 7) and, per frame,
/// the positions of the tracked then the held-out nodes (m).
pub fn synthetic_recording(model: &Model) -> Result<(Vec<Vec<f64>>, Vec<Vec<DVec3>>)> {
    let synth: Vec<Vec<f64>> = triangle_wave().iter().map(|&w| vec![w; model.nc()]).collect();
    let frames = replay(model, &model.rest_state(), &synth, &vec![0.0; synth.len()])?;
    let markers =
        frames.iter().map(|f| TRACKED.iter().chain(HELD_OUT.iter()).map(|&n| f[n as usize]).collect()).collect();
    Ok((synth, markers))
}

/// Runs Experiment 1 on the default face with the given inversion options.
pub fn experiment1(opt: &InversionOptions) -> Result<Experiment1> {
    experiment1_frames(opt, 36)
}

/// Experiment 1 on the first `frames` (≤ 36) samples of the wave.
pub fn experiment1_frames(opt: &InversionOptions, frames: usize) -> Result<Experiment1> {
    let model = Model::new(&ModelConfig::with_muscles(MuscleSet::Paper))?;
    let rest = model.rest_state();
    let wave: Vec<f64> = triangle_wave().into_iter().take(frames.clamp(3, 36)).collect();
    let synth: Vec<Vec<f64>> = wave.iter().map(|&w| vec![w; model.nc()]).collect();
    let jaw = vec![crate::JawPose::default(); wave.len()];
    let original = replay(&model, &rest, &synth, &jaw)?;
    let positions: Vec<Vec<DVec3>> =
        original.iter().map(|f| TRACKED.iter().map(|&n| f[n as usize]).collect()).collect();
    let targets = Targets { nodes: &TRACKED, positions: &positions, jaw: &jaw };
    let res = invert(&model, &rest, &targets, opt, &mut |_| true)?;
    let n = res.commands.len();
    let resynth = replay(&model, &rest, &res.commands, &jaw[..n])?;
    let traj = |frames: &[Vec<DVec3>], id: u32| -> Vec<DVec3> {
        frames[..n].iter().map(|f| f[id as usize] * 1000.0).collect()
    };
    let table1 = (0..model.nc())
        .map(|c| {
            let inv: Vec<f64> = res.commands.iter().map(|u| u[c]).collect();
            Table1Row {
                control: model.control_names()[c].clone(),
                r: pearson(&wave[..n], &inv),
                paper: PAPER_TABLE1[c].1,
            }
        })
        .collect();
    let rho = |ids: &[u32]| -> Vec<(u32, f64)> {
        ids.iter().map(|&id| (id, corr3(&traj(&original, id), &traj(&resynth, id)))).collect()
    };
    let tracked = rho(&TRACKED);
    let held_out = rho(&HELD_OUT);
    let mean = |v: &[(u32, f64)]| v.iter().map(|x| x.1).sum::<f64>() / v.len() as f64;
    // per-frame RMS of the replay against the synthetic markers (tracked nodes), mm
    let nodes = |f: &[DVec3]| -> Vec<DVec3> { TRACKED.iter().map(|&id| f[id as usize]).collect() };
    let rms: Vec<f64> =
        (0..n).map(|k| rms_between(&nodes(&original[k]), &nodes(&resynth[k])).unwrap_or(0.0) * 1000.0).collect();
    let tracked_mm: Vec<Vec<DVec3>> = TRACKED.iter().map(|&id| traj(&original, id)).collect();
    Ok(Experiment1 {
        options: opt.clone(),
        table1,
        table2: Table2 { mean_tracked: mean(&tracked), mean_held_out: mean(&held_out), tracked, held_out },
        table3: if n > 1 {
            rms_summary(&rms, &tracked_mm)
        } else {
            RmsSummary { min: 0.0, q1: 0.0, median: 0.0, q3: 0.0, max: 0.0, movement: 0.0 }
        },
        paper_table3: serde_json::json!({"none": {"median": 0.293, "max": 0.490}, "positive": {"median": 0.339, "max": 0.663}, "movement": 2.024}),
        evals_per_frame: res.evals as f64 / n.max(1) as f64,
        frames: n,
        stopped: res.stopped,
        frames_report: res.reports.iter().map(|r| (r.rms_mm, r.evals)).collect(),
        commands: res.commands,
    })
}
