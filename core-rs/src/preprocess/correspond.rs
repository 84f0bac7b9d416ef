//! Correspondences: the model's moving region, nearest epidermal nodes, each marker's role, and the
//! inversion targets (a corresponded marker's target is its node's rest position plus the registered
//! displacement of the marker from its rest frame, PM section IV.A).

use super::register::Similarity;
use super::{present, Correspondence, Role};
use crate::physics::model::Model;
use glam::DVec3;

/// Epidermal nodes the model can move: those displaced more than 3 mm after 0.4 s of every control at
/// full command, plus the mandible (jaw weight > 0.05). With the paper's muscles that is the lower face;
/// with the whole face's, the brows, eyelids, nose and cheeks too. Markers elsewhere (the forehead's top,
/// the temples, the ears) are not tracked by default: no muscle moves them. When the model does not
/// survive every control at once (a config with stronger muscles: the orbicularis oris at 6 N blew up
/// at frame 16 of 24), the union of each control held alone — before, the region silently shrank to
/// the mandible and every other marker went untracked.
pub fn mobile_region(model: &Model) -> Vec<bool> {
    let ns = model.ns;
    let mut ws = model.workspace();
    let frames = (0.4 * model.config.integrator.frame_rate_hz).ceil() as usize;
    let mut moved = vec![false; ns];
    let mut drive = |cmd: &[f64]| {
        let mut s = model.rest_state();
        for _ in 0..frames {
            if model.step_frame(&mut ws, &mut s, cmd, 0.0).is_err() {
                return false;
            }
        }
        for (v, m) in moved.iter_mut().enumerate() {
            *m |= s.x[v].distance(model.rest[v]) > 3e-3;
        }
        true
    };
    if !drive(&vec![1.0; model.nc()]) {
        for c in 0..model.nc() {
            let mut cmd = vec![0.0; model.nc()];
            cmd[c] = 1.0;
            drive(&cmd);
        }
    }
    (0..ns).map(|v| model.jaw.weight.get(v).is_some_and(|w| *w > 0.05) || moved[v]).collect()
}

/// The epidermal node nearest to `p` and its distance (m): [`Model::nearest_node`].
pub fn nearest_node(model: &Model, p: DVec3) -> (u32, f64) {
    model.nearest_node(p)
}

/// Each marker's node and role, and the RMS (mm) of the tracked markers' rest distances to their
/// nodes. `head` and `held` are marker indices; `chosen` the user's correspondences (if any, only they
/// are tracked); `fixed` the pairs whose node is set (chosen, or anchored by name); otherwise a marker
/// within 10 mm of the moving skin is tracked.
#[allow(clippy::too_many_arguments)]
pub fn assign(
    model: &Model,
    names: &[String],
    rest: &[DVec3],
    sim: &Similarity,
    region: &[bool],
    head: &[usize],
    held: &[usize],
    chosen: &[(usize, u32)],
    fixed: &[(usize, u32)],
) -> (Vec<Correspondence>, f64) {
    let mut correspondences = Vec::new();
    let mut sq = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let reg = sim.apply(rest[k]);
        let (node, dist) = match fixed.iter().find(|c| c.0 == k) {
            Some(c) => (c.1, if present(reg) { reg.distance(model.rest[c.1 as usize]) } else { f64::NAN }),
            None if present(reg) => nearest_node(model, reg),
            None => (0, f64::NAN),
        };
        let role = if head.contains(&k) {
            Role::Head
        } else if held.contains(&k) {
            Role::HeldOut
        } else if !chosen.is_empty() {
            if chosen.iter().any(|c| c.0 == k) {
                Role::Tracked
            } else {
                Role::Unused
            }
        } else if region[node as usize] && (fixed.iter().any(|c| c.0 == k) || (dist.is_finite() && dist < 0.01)) {
            Role::Tracked
        } else {
            Role::Unused
        };
        if role == Role::Tracked && dist.is_finite() {
            sq.push(dist * dist);
        }
        correspondences.push(Correspondence { marker: k, name: name.clone(), node, distance_mm: dist * 1e3, role });
    }
    let rms_mm = if sq.is_empty() { f64::NAN } else { (sq.iter().sum::<f64>() / sq.len() as f64).sqrt() * 1e3 };
    (correspondences, rms_mm)
}

/// The inversion targets (m, frames × markers × 3, NaN = missing) made in place from the resampled
/// data `data` (frames × `m` × 3): tracked and held-out markers are their node's rest plus the registered
/// displacement from `rest`; the others with a correspondence their registered positions; a marker
/// without one is missing.
pub fn targets_in_place(
    model: &Model,
    data: &mut [f64],
    m: usize,
    rest: &[DVec3],
    sim: &Similarity,
    correspondences: &[Correspondence],
) {
    // each marker's correspondence (the last, if one were given twice)
    let mut of: Vec<Option<&Correspondence>> = vec![None; m];
    for c in correspondences {
        of[c.marker] = Some(c);
    }
    for frame in data.chunks_exact_mut(m * 3) {
        for (k, v) in frame.chunks_exact_mut(3).enumerate() {
            let p = DVec3::new(v[0], v[1], v[2]);
            let out = match of[k] {
                Some(c) if present(p) => match c.role {
                    Role::Tracked | Role::HeldOut if present(rest[k]) => {
                        model.rest[c.node as usize] + sim.linear(p - rest[k])
                    }
                    Role::Tracked | Role::HeldOut => DVec3::NAN,
                    _ => sim.apply(p),
                },
                _ => DVec3::NAN,
            };
            v.copy_from_slice(&out.to_array());
        }
    }
}

/// The targets of an adapted model made in place: every marker where it is, registered rigidly (m,
/// frames × markers × 3, NaN = missing) — the adapted face sits on the markers at rest, so their motion
/// is used as it is.
pub fn absolute_targets_in_place(data: &mut [f64], rigid: &Similarity) {
    for v in data.chunks_exact_mut(3) {
        let p = DVec3::new(v[0], v[1], v[2]);
        let out = if present(p) { rigid.apply(p) } else { DVec3::NAN };
        v.copy_from_slice(&out.to_array());
    }
}
