//! The model adapted to the talker: the default face warped onto the markers at rest.

use super::{bad, kabsch, present, register, Correspondence, Role};
use crate::error::Result;
use crate::physics::model::{Jaw, Model};
use glam::DVec3;
use serde::Serialize;

/// The model adapted to the talker: the warp's landmarks, and how well the adapted face sits on the
/// markers at rest.
#[derive(Debug, Clone, Serialize)]
pub struct Adaptation {
    /// The warp (`ModelConfig::adapt`).
    pub config: crate::physics::config::AdaptConfig,
    /// RMS distance (mm) of the tracked markers at rest to their warped nodes (0 up to the smoothing).
    pub rest_residual_mm: f64,
    /// RMS distance (mm) of the held-out markers at rest to the nearest node of the warped face (they
    /// are not in the warp: how well it predicts the skin between landmarks); `None` without any.
    pub held_out_rest_residual_mm: Option<f64>,
}

/// The rigid registration (no scale) of the tracked markers at rest onto their nodes, and the warp of
/// the default face onto the talker: every marker at rest that is not held out (tracked, head and unused
/// ones alike: the whole face's shape) takes its node — one marker per node, the nearer — onto it. The
/// held-out markers then take the nearest node of the warped face, and their distance to it says how well
/// the warp predicts the skin where it was not fitted.
pub(crate) fn adaptation(
    model: &Model,
    rest: &[DVec3],
    correspondences: &mut [Correspondence],
    smoothing_m: f64,
) -> Result<(Adaptation, register::Similarity, Jaw)> {
    let tracked: Vec<&Correspondence> =
        correspondences.iter().filter(|c| c.role == Role::Tracked && present(rest[c.marker])).collect();
    if tracked.len() < 4 {
        return Err(bad(
            "adapt",
            format!("{} tracked markers at rest: at least 4 are needed to adapt the model", tracked.len()),
        ));
    }
    let a: Vec<DVec3> = tracked.iter().map(|c| rest[c.marker]).collect();
    let b: Vec<DVec3> = tracked.iter().map(|c| model.rest[c.node as usize]).collect();
    let (r, t) =
        kabsch(&a, &b, &vec![1.0; a.len()]).ok_or_else(|| bad("adapt", "the tracked markers are collinear"))?;
    let rigid = register::Similarity { r, d: DVec3::ONE, t };
    // one landmark per node: the tracked marker, else the nearest other marker
    let mut by_node: std::collections::BTreeMap<u32, (bool, f64, DVec3)> = std::collections::BTreeMap::new();
    for c in correspondences.iter().filter(|c| c.role != Role::HeldOut && present(rest[c.marker])) {
        let p = rigid.apply(rest[c.marker]);
        let key = (c.role == Role::Tracked, -p.distance(model.rest[c.node as usize]));
        let better = by_node.get(&c.node).is_none_or(|(t, d, _)| (key.0, key.1) > (*t, *d));
        if better {
            by_node.insert(c.node, (key.0, key.1, p));
        }
    }
    let landmarks: Vec<(u32, [f64; 3])> = by_node.iter().map(|(n, (_, _, p))| (*n, p.to_array())).collect();
    let src: Vec<DVec3> = landmarks.iter().map(|(n, _)| model.rest[*n as usize]).collect();
    let dst: Vec<DVec3> = landmarks.iter().map(|(_, p)| DVec3::from_array(*p)).collect();
    let f = crate::math::warp::Tps::fit(&src, &dst, smoothing_m)?;
    let rms = |d: &[f64]| (!d.is_empty()).then(|| (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt() * 1e3);
    let rest_residual_mm = rms(&tracked
        .iter()
        .map(|c| f.apply(model.rest[c.node as usize]).distance(rigid.apply(rest[c.marker])))
        .collect::<Vec<_>>())
    .unwrap_or(0.0);
    let warped: Vec<DVec3> = (0..model.ns).map(|v| f.apply(model.rest[v])).collect();
    let mut held = Vec::new();
    for c in correspondences.iter_mut().filter(|c| c.role == Role::HeldOut && present(rest[c.marker])) {
        let p = rigid.apply(rest[c.marker]);
        let (v, d) = warped
            .iter()
            .enumerate()
            .map(|(v, q)| (v, q.distance(p)))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap_or((0, f64::NAN));
        c.node = v as u32;
        c.distance_mm = d * 1e3;
        held.push(d);
    }
    let mut hinge = model.jaw.clone();
    hinge.axis = (f.jacobian(hinge.point) * hinge.axis).normalize_or_zero();
    hinge.point = f.apply(hinge.point);
    let config = crate::physics::config::AdaptConfig { landmarks, smoothing_m };
    Ok((Adaptation { config, rest_residual_mm, held_out_rest_residual_mm: rms(&held) }, rigid, hinge))
}
