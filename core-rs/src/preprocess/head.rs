//! The head markers, found in the data alone: a rigid set of ≥ 3 markers of the upper face (pairwise
//! distances constant over the take, robust to gaps: percentiles over the frames where both are
//! present) relative to which the rest of the face moves least ([`head_set_upper`]).

use super::auto::{pct, sample};
use super::{kabsch, present, pt};
use crate::io::Trajectory;
use glam::DVec3;
use serde::Serialize;

/// The frames the head statistics use: every fifth of the sampled frames.
fn scoring_frames(t: &Trajectory) -> Vec<usize> {
    sample(t.frames()).into_iter().step_by(5).collect()
}

/// The head markers found.
#[derive(Debug, Clone, Serialize)]
pub struct HeadSet {
    /// Marker indices, ascending.
    pub markers: Vec<usize>,
    /// The largest pairwise distance spread within the set (mm): how rigid it is.
    pub rigidity_mm: f64,
}

/// A set's largest pairwise spread.
fn worst(s: &[f64], m: usize, set: &[usize], k: usize) -> f64 {
    set.iter().map(|&i| s[i * m + k]).fold(0.0, |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) })
}

/// Every marker's 95th-percentile distance (m) from its place in frame `f0` once the rigid fit of
/// `set` to `f0` is applied, over `frames` (NaN for a marker never present in both).
fn residuals(t: &Trajectory, set: &[usize], f0: usize, frames: &[usize]) -> Vec<f64> {
    let m = t.markers();
    let reference: Vec<DVec3> = set.iter().map(|&k| pt(&t.data, m, f0, k)).collect();
    let mut per: Vec<Vec<f64>> = vec![Vec::new(); m];
    for &f in frames {
        let (a, b): (Vec<DVec3>, Vec<DVec3>) = set
            .iter()
            .zip(&reference)
            .map(|(&k, r)| (pt(&t.data, m, f, k), *r))
            .filter(|(p, r)| present(*p) && present(*r))
            .unzip();
        let Some((r, tr)) = (if a.len() >= 3 { kabsch(&a, &b, &vec![1.0; a.len()]) } else { None }) else {
            continue;
        };
        for (k, v) in per.iter_mut().enumerate() {
            let (p, q) = (pt(&t.data, m, f, k), pt(&t.data, m, f0, k));
            if present(p) && present(q) {
                v.push((r * p + tr).distance(q));
            }
        }
    }
    per.into_iter().map(|mut v| if v.is_empty() { f64::NAN } else { pct(&mut v, 0.95) }).collect()
}

/// How much the other markers move relative to `set` (m): the median over the markers outside the
/// set of their [`residuals`].
fn residual_motion(t: &Trajectory, set: &[usize], f0: usize, frames: &[usize]) -> f64 {
    let r = residuals(t, set, f0, frames);
    let mut med: Vec<f64> = (0..r.len()).filter(|k| !set.contains(k) && !r[*k].is_nan()).map(|k| r[k]).collect();
    if med.is_empty() {
        f64::INFINITY
    } else {
        pct(&mut med, 0.5)
    }
}

/// The head markers, among the upper face — at or above `floor` (m, in face axes `q`: the nose tip's
/// height, else 10 mm above the upper lip, when the landmarks show them), else at or above the median
/// height of the markers; skin below
/// moves with the mouth and the jaw, and a face whose lower half happens to keep still must not be
/// taken for the skull. Markers whose `q` is NaN are not candidates. Of the rigid sets (≥ 3 markers, not collinear, pairwise
/// distances within 0.5 … 3 mm, grown greedily from every pair), the one relative to which the rest of
/// the face moves least — skin moves on the skull by millimetres, so the skull is the frame that
/// explains the most motion. A larger set wins a near tie (within 5 %). `f0` is the reference frame.
pub fn head_set_upper(t: &Trajectory, spread: &[f64], q: &[DVec3], floor: Option<f64>, f0: usize) -> Option<HeadSet> {
    let mut ys: Vec<f64> = q.iter().filter(|p| present(**p)).map(|p| p.y).collect();
    if ys.len() < 3 {
        return None;
    }
    let ymed = floor.unwrap_or_else(|| pct(&mut ys, 0.5));
    let m = t.markers();
    let upper: Vec<bool> = (0..m).map(|k| present(q[k]) && q[k].y >= ymed && present(pt(&t.data, m, f0, k))).collect();
    let mut candidates: Vec<(Vec<usize>, f64)> = Vec::new();
    let mut tol = 0.0005;
    while tol <= 0.003 + 1e-12 {
        for i in 0..m {
            for j in i + 1..m {
                if !(upper[i] && upper[j]) || !(spread[i * m + j] <= tol) {
                    continue;
                }
                let mut set = vec![i, j];
                while let Some((k, _)) = (0..m)
                    .filter(|k| upper[*k] && !set.contains(k))
                    .map(|k| (k, worst(spread, m, &set, k)))
                    .filter(|(_, w)| *w <= tol)
                    .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                {
                    set.push(k);
                }
                set.sort_unstable();
                let p: Vec<DVec3> = set.iter().map(|&k| q[k]).collect();
                let c = p.iter().copied().sum::<DVec3>() / p.len() as f64;
                let area = p
                    .iter()
                    .map(|a| p.iter().map(|b| (*a - c).cross(*b - c).length()).fold(0.0, f64::max))
                    .fold(0.0, f64::max);
                if set.len() >= 3 && area > 1e-4 && !candidates.iter().any(|(s, _)| *s == set) {
                    let w = set
                        .iter()
                        .flat_map(|&a| set.iter().map(move |&b| (a, b)))
                        .filter(|(a, b)| a < b)
                        .map(|(a, b)| spread[a * m + b])
                        .fold(0.0, f64::max);
                    candidates.push((set, w));
                }
            }
        }
        tol *= 1.5;
    }
    let frames = scoring_frames(t);
    let scored: Vec<(Vec<usize>, f64, f64)> = candidates
        .into_iter()
        .map(|(s, w)| {
            let e = residual_motion(t, &s, f0, &frames);
            (s, w, e)
        })
        .collect();
    let emin = scored.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
    scored
        .into_iter()
        .filter(|c| c.2 <= emin * 1.05)
        .max_by(|a, b| a.0.len().cmp(&b.0.len()).then(b.2.total_cmp(&a.2)).then(b.0.cmp(&a.0)))
        .map(|(s, w, _)| HeadSet { markers: s, rigidity_mm: w * 1e3 })
}
