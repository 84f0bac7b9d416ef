//! The evaluation of solved commands, used by [`crate::study::Study`]: replay, per-marker 3-D
//! correlation (eq. 7) for tracked and held-out markers apart, per-marker RMS, the Table III summary.

use crate::inversion::track::replay_nodes;
use crate::metrics::{corr3_checked, rms_between, rms_summary};
use crate::{Model, Result};
use glam::DVec3;
use serde::Serialize;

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
    /// RMS distance marker – node over the frames (mm).
    pub rms_mm: Option<f64>,
}

/// The evaluation of an inversion.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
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
    /// Table III summary of the per-frame RMS (mm).
    pub table3: Option<crate::metrics::RmsSummary>,
}

/// Per-frame targets of `pairs` (marker, node) from frames × markers points.
pub fn targets(traj: &[Vec<DVec3>], pairs: &[(usize, u32)]) -> Vec<Vec<DVec3>> {
    traj.iter().map(|f| pairs.iter().map(|&(m, _)| f[m]).collect()).collect()
}

/// `replayed[k][j]` is the position of `pairs[offset + j]`'s node at frame k.
fn fits(
    traj: &[Vec<DVec3>],
    replayed: &[Vec<DVec3>],
    names: &[String],
    pairs: &[(usize, u32)],
    offset: usize,
) -> Vec<MarkerFit> {
    let n = replayed.len();
    pairs
        .iter()
        .enumerate()
        .map(|(j, &(mk, node))| {
            let a: Vec<DVec3> = (0..n).map(|k| traj[k][mk] * 1000.0).collect();
            let b: Vec<DVec3> = (0..n).map(|k| replayed[k][offset + j] * 1000.0).collect();
            let complete = a.iter().all(|p| p.is_finite());
            let rho = if complete { corr3_checked(&a, &b) } else { None };
            let rms_mm = rms_between(&a, &b);
            MarkerFit { marker: names[mk].clone(), node, rho, rms_mm }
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

/// Replays `commands` from rest with `jaw` and compares with the recording.
pub fn evaluate<J: Copy + Into<crate::JawPose>>(
    model: &Model,
    traj: &[Vec<DVec3>],
    names: &[String],
    jaw: &[J],
    commands: &[Vec<f64>],
    rms_mm: &[f64],
    tracked: &[(usize, u32)],
    held_out: &[(usize, u32)],
) -> Result<Evaluation> {
    let nodes: Vec<u32> = tracked.iter().chain(held_out).map(|p| p.1).collect();
    let replayed = replay_nodes(model, &model.rest_state(), commands, &jaw[..commands.len()], &nodes)?;
    Ok(evaluate_states(traj, names, &replayed, rms_mm, tracked, held_out))
}

/// Compares the recording with node positions already at hand: `states[k][j]` is frame k's position of
/// the j-th node of `tracked` then `held_out` (e.g. kept by the inversion as it went: its states are
/// the replay's, bit for bit, so no second pass is needed).
pub fn evaluate_states(
    traj: &[Vec<DVec3>],
    names: &[String],
    states: &[Vec<DVec3>],
    rms_mm: &[f64],
    tracked: &[(usize, u32)],
    held_out: &[(usize, u32)],
) -> Evaluation {
    let n = states.len();
    let t = fits(traj, states, names, tracked, 0);
    let h = fits(traj, states, names, held_out, tracked.len());
    let tracked_mm: Vec<Vec<DVec3>> = tracked
        .iter()
        .map(|&(mk, _)| (0..n).map(|k| traj[k][mk] * 1000.0).filter(|p| p.is_finite()).collect())
        .collect();
    let table3 = if n > 1 && rms_mm.len() == n { Some(rms_summary(rms_mm, &tracked_mm)) } else { None };
    Evaluation { frames: n, mean_rho_tracked: mean(&t), mean_rho_held_out: mean(&h), tracked: t, held_out: h, table3 }
}
