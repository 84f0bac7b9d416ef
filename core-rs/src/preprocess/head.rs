//! The head markers, found in the data alone: a rigid set of ≥ 3 markers of the upper face (pairwise
//! distances constant over the take, robust to gaps: percentiles over the frames where both are
//! present) — a rigid body when there is one (markers whose distances vary no more than their own
//! frame-to-frame noise: a headband, glasses, a head-mounted frame), else the set relative to which
//! the rest of the face moves least ([`head_set_upper`]).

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
    /// Which rule chose it: `rigid body` or `least residual motion`.
    pub rule: &'static str,
}

/// A pair of markers is on one rigid body when its distance's spread (the 95 % range,
/// [`super::auto::pair_spread`]) is at most this many times its frame-to-frame noise
/// ([`distance_jitter`]). White noise alone gives 2 × 1.96 ≈ 3.9; measured on JawMoCap with a
/// synthetic headband (0.1 mm noise per coordinate): 3.7–4.0 at its 60 Hz, 8.1–9.0 once resampled to
/// 100 Hz by linear interpolation (which smooths the noise); the skin pairs of the four AnimFace takes
/// 65 and more (their forehead markers' distances drift by 0.9–2.4 mm over a take on 0.004–0.03 mm of
/// noise). Skin that keeps its distances within its noise moves rigidly with the head and counts as
/// head (JawMoCap's forehead with 0.1 mm of noise added). Heavily filtered data (little frame-to-frame
/// noise left) fail it and fall back to the other rule.
const RIGID_NOISE_RATIO: f64 = 12.0;

/// ... and at most this spread (m): beyond a millimetre, a set is skin, however noisy the system.
const RIGID_BODY_MAX_SPREAD: f64 = 0.001;

/// A rigid body whose markers all stay within this (m, 95th percentile) of their median place in the
/// room does not move: an object standing there, not a head rig (a seated talker's head sways by more).
const STILL_BODY_M: f64 = 0.001;

/// For every pair of markers, the frame-to-frame noise of their distance (m): the RMS of the
/// distance's second difference over the consecutive frames about the sampled ones, over √6 (white
/// noise of σ per frame has a second difference of RMS σ √6); NaN with fewer than 10 such triples.
/// Row-major `m × m`.
pub(super) fn distance_jitter(t: &Trajectory) -> Vec<f64> {
    let (m, n) = (t.markers(), t.frames());
    let centres: Vec<usize> = sample(n).into_iter().filter(|&f| f >= 1 && f + 1 < n).collect();
    let mut out = vec![f64::NAN; m * m];
    for i in 0..m {
        for j in i + 1..m {
            let dist = |f: usize| {
                let (a, b) = (pt(&t.data, m, f, i), pt(&t.data, m, f, j));
                if present(a) && present(b) {
                    a.distance(b)
                } else {
                    f64::NAN
                }
            };
            let (mut sum, mut count) = (0.0, 0usize);
            for &f in &centres {
                let dd = dist(f + 1) - 2.0 * dist(f) + dist(f - 1);
                if dd.is_finite() {
                    sum += dd * dd;
                    count += 1;
                }
            }
            if count >= 10 {
                let v = (sum / count as f64 / 6.0).sqrt();
                out[i * m + j] = v;
                out[j * m + i] = v;
            }
        }
    }
    out
}

/// Whether a set of markers spans a plane (not collinear): the largest triangle on its centroid
/// exceeds 1e-4 m² (10 cm² — three markers a few centimetres apart).
fn spans_a_plane(set: &[usize], q: &[DVec3]) -> bool {
    let p: Vec<DVec3> = set.iter().map(|&k| q[k]).collect();
    let c = p.iter().copied().sum::<DVec3>() / p.len() as f64;
    let area =
        p.iter().map(|a| p.iter().map(|b| (*a - c).cross(*b - c).length()).fold(0.0, f64::max)).fold(0.0, f64::max);
    set.len() >= 3 && area > 1e-4
}

/// The rigid bodies among the `candidate` markers (at places `q`), from the pair spreads and their
/// frame-to-frame noise (`jitter`, [`distance_jitter`]): sets grown from every pair on one rigid body
/// (`RIGID_NOISE_RATIO`), a marker joining when it is on one with every member; ≥ 3 markers spanning
/// a plane, each once, with its largest spread (m).
fn rigid_bodies(spread: &[f64], jitter: &[f64], candidate: &[bool], q: &[DVec3]) -> Vec<(Vec<usize>, f64)> {
    let m = q.len();
    let rigid = |a: usize, b: usize| {
        let (s, j) = (spread[a * m + b], jitter[a * m + b]);
        s <= RIGID_BODY_MAX_SPREAD && s <= RIGID_NOISE_RATIO * j
    };
    let mut bodies: Vec<(Vec<usize>, f64)> = Vec::new();
    for i in 0..m {
        for j in i + 1..m {
            if !(candidate[i] && candidate[j] && rigid(i, j)) {
                continue;
            }
            let set = grow(spread, m, [i, j], |set, k| candidate[k] && set.iter().all(|&a| rigid(a, k)));
            if spans_a_plane(&set, q) && !bodies.iter().any(|(b, _)| *b == set) {
                let w = set_spread(spread, m, &set);
                bodies.push((set, w));
            }
        }
    }
    bodies
}

/// The markers on a rigid body (a headband, glasses, a jaw splint: not skin) of the markers present
/// at `p` (their places in one frame): the face's axes and landmarks are found without them.
pub fn rigid_body_markers(spread: &[f64], jitter: &[f64], p: &[DVec3]) -> Vec<bool> {
    let candidate: Vec<bool> = p.iter().map(|x| present(*x)).collect();
    let mut on = vec![false; p.len()];
    for (set, _) in rigid_bodies(spread, jitter, &candidate, p) {
        set.into_iter().for_each(|k| on[k] = true);
    }
    on
}

/// The largest rigid body among the `candidate` markers ([`rigid_bodies`]), then the most rigid.
fn rigid_body(spread: &[f64], jitter: &[f64], candidate: &[bool], q: &[DVec3]) -> Option<(Vec<usize>, f64)> {
    rigid_bodies(spread, jitter, candidate, q)
        .into_iter()
        .min_by(|a, b| b.0.len().cmp(&a.0.len()).then(a.1.total_cmp(&b.1)).then(a.0.cmp(&b.0)))
}

/// A set grown greedily from the pair `seed`: while some marker `joins` it, the one whose largest
/// spread to the set is least (the lowest index on a tie) is added. Sorted.
fn grow(spread: &[f64], m: usize, seed: [usize; 2], joins: impl Fn(&[usize], usize) -> bool) -> Vec<usize> {
    let mut set = seed.to_vec();
    while let Some((k, _)) = (0..m)
        .filter(|&k| !set.contains(&k) && joins(&set, k))
        .map(|k| (k, worst(spread, m, &set, k)))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
    {
        set.push(k);
    }
    set.sort_unstable();
    set
}

/// A set's largest pairwise spread (m).
fn set_spread(spread: &[f64], m: usize, set: &[usize]) -> f64 {
    set.iter().map(|&a| worst(spread, m, set, a)).fold(0.0, f64::max)
}

/// The largest spread between marker `k` and the members of `set` (infinite when one is unknown).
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
/// height of the markers; skin below moves with the mouth and the jaw, and a face whose lower half
/// happens to keep still must not be taken for the skull. Markers whose `q` is NaN are not candidates.
/// A rigid body there (≥ 3 markers spanning a plane whose distances vary within their own noise,
/// [`RIGID_NOISE_RATIO`]; the largest) is the head — unless it stands still in the room
/// ([`STILL_BODY_M`]) while the face moves on it more than twice as much as on the best set below
/// (an object beside a head that moves). Else, of the rigid sets (≥ 3
/// markers, not collinear, pairwise distances within 0.5 … 3 mm, grown greedily from every pair), the
/// one relative to which the rest of the face moves least — skin moves on the skull by millimetres,
/// so the skull is the frame that explains the most motion; a larger set wins a near tie (within
/// 5 %). `f0` is the reference frame.
pub fn head_set_upper(
    t: &Trajectory,
    spread: &[f64],
    jitter: &[f64],
    q: &[DVec3],
    floor: Option<f64>,
    f0: usize,
) -> Option<HeadSet> {
    let mut ys: Vec<f64> = q.iter().filter(|p| present(**p)).map(|p| p.y).collect();
    if ys.len() < 3 {
        return None;
    }
    let ymed = floor.unwrap_or_else(|| pct(&mut ys, 0.5));
    let m = t.markers();
    let upper: Vec<bool> = (0..m).map(|k| present(q[k]) && q[k].y >= ymed && present(pt(&t.data, m, f0, k))).collect();
    let frames = scoring_frames(t);
    let body = |(set, w): (Vec<usize>, f64)| HeadSet { markers: set, rigidity_mm: w * 1e3, rule: "rigid body" };
    // a rigid body that moves rides the head; one standing in the room is the head's frame only while
    // the head keeps still: then the face moves on it little more than on the best skin set (below)
    let still_body = rigid_body(spread, jitter, &upper, q);
    if let Some((set, _)) = &still_body {
        let motion = super::auto::motion(t, &super::auto::median_pose(t));
        if !set.iter().all(|&k| motion[k] <= STILL_BODY_M) {
            return still_body.map(body);
        }
    }
    let mut candidates: Vec<(Vec<usize>, f64)> = Vec::new();
    let mut tol = 0.0005;
    while tol <= 0.003 + 1e-12 {
        for i in 0..m {
            for j in i + 1..m {
                if !(upper[i] && upper[j]) || !(spread[i * m + j] <= tol) {
                    continue;
                }
                let set = grow(spread, m, [i, j], |set, k| upper[k] && worst(spread, m, set, k) <= tol);
                if spans_a_plane(&set, q) && !candidates.iter().any(|(s, _)| *s == set) {
                    let w = set_spread(spread, m, &set);
                    candidates.push((set, w));
                }
            }
        }
        tol *= 1.5;
    }
    let scored: Vec<(Vec<usize>, f64, f64)> = candidates
        .into_iter()
        .map(|(s, w)| {
            let e = residual_motion(t, &s, f0, &frames);
            (s, w, e)
        })
        .collect();
    let emin = scored.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
    if let Some((set, w)) = still_body.filter(|(set, _)| residual_motion(t, set, f0, &frames) <= 2.0 * emin) {
        return Some(body((set, w)));
    }
    scored
        .into_iter()
        .filter(|c| c.2 <= emin * 1.05)
        .max_by(|a, b| a.0.len().cmp(&b.0.len()).then(b.2.total_cmp(&a.2)).then(b.0.cmp(&a.0)))
        .map(|(s, w, _)| HeadSet { markers: s, rigidity_mm: w * 1e3, rule: "least residual motion" })
}

/// The head set found in the data, among the markers above the nose tip (else 10 mm above the upper
/// lip; the heights of frame `f0`'s landmarks, in the face's axes); when none is rigid there (a
/// layout without forehead markers), among those at or above the markers' median height — the nose
/// and the cheeks — with a warning that says so.
pub(super) fn head_set(
    fit: &Trajectory,
    spread: &[f64],
    jitter: &[f64],
    q0: &[DVec3],
    (nose_tip_y, upper_lip_y): (Option<f64>, Option<f64>),
    f0: usize,
    warnings: &mut Vec<String>,
) -> Option<HeadSet> {
    let floor = nose_tip_y.or(upper_lip_y.map(|y| y + 0.01));
    if let Some(h) = head_set_upper(fit, spread, jitter, q0, floor, f0) {
        return Some(h);
    }
    // the markers at or above the median height (the rule without landmarks), when that is lower
    let mut ys: Vec<f64> = q0.iter().filter(|p| present(**p)).map(|p| p.y).collect();
    if ys.len() < 3 || !floor.is_some_and(|f| super::auto::pct(&mut ys, 0.5) < f) {
        return None;
    }
    let h = head_set_upper(fit, spread, jitter, q0, None, f0)?;
    let names: Vec<&str> = h.markers.iter().map(|&k| fit.names[k].as_str()).collect();
    warnings.push(format!("no three markers of the upper face keep their distances within 3 mm: the head markers are taken from lower down ({}: the nose, the cheeks), whose skin moves a little with the face — give --head if the head moved", names.join(", ")));
    Some(h)
}

/// The places `p` of the markers on skin: those on a rigid body (`off`: a headband, glasses, a jaw
/// splint) NaN — unless fewer than the face's axes need would be left, then `p` as it is.
pub(super) fn skin(p: &[DVec3], off: &[bool]) -> Vec<DVec3> {
    let left = p.iter().zip(off).filter(|(x, o)| present(**x) && !**o).count();
    if left < super::auto::MIN_AXES_MARKERS {
        return p.to_vec();
    }
    p.iter().zip(off).map(|(x, o)| if *o { DVec3::NAN } else { *x }).collect()
}

/// The markers of [`skin`] that are present.
pub(super) fn present_skin(p: &[DVec3], off: &[bool]) -> Vec<DVec3> {
    skin(p, off).into_iter().filter(|x| present(*x)).collect()
}
