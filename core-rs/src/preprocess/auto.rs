//! Setting a recording up from its data alone — nothing here reads a marker's name.
//!
//! - [`pair_spread`]: how much each pair of markers' distance varies over the take, the ground of the
//!   head set ([`super::head`]) and the landmarks;
//! - [`rest_frame`]: the most neutral posture, the frame closest to every marker's median position after
//!   head correction;
//! - [`jaw_set`]: markers that move as one rigid body relative to the head, and far;
//! - [`face_axes`]: up, forward and lateral from the data (head above the moving markers, the face's
//!   mirror plane, the midline in front of the sides), whatever the recording's axis convention;
//! - [`landmarks`]: on the midline from top to bottom, the nose tip, the upper and lower lip and the chin,
//!   and the mouth corners beside the lips — the anchors of the registration.
//!
//! Each choice is reported with the figure it rests on, so a user can see and override it.

use super::{present, pt};
use crate::io::Trajectory;
use glam::{DMat3, DVec3};
use serde::Serialize;

/// At most this many frames (evenly spaced) are used for the statistics: a 10-minute take is sampled.
const SAMPLE_FRAMES: usize = 1500;

/// Frames sampled evenly from `n`.
pub(super) fn sample(n: usize) -> Vec<usize> {
    if n <= SAMPLE_FRAMES {
        (0..n).collect()
    } else {
        (0..SAMPLE_FRAMES).map(|i| i * (n - 1) / (SAMPLE_FRAMES - 1)).collect()
    }
}

pub(super) fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    crate::math::metrics::quantile(v, p)
}

/// For every pair of markers, how much their distance varies over the take (m): the 97.5th minus the
/// 2.5th percentile over the sampled frames where both are present (NaN with fewer than 10 such frames).
/// Row-major `m × m`, symmetric, 0 on the diagonal.
pub fn pair_spread(t: &Trajectory) -> Vec<f64> {
    let (m, frames) = (t.markers(), sample(t.frames()));
    let mut s = vec![0.0; m * m];
    let mut d = Vec::with_capacity(frames.len());
    for i in 0..m {
        for j in i + 1..m {
            d.clear();
            for &f in &frames {
                let (a, b) = (pt(&t.data, m, f, i), pt(&t.data, m, f, j));
                if present(a) && present(b) {
                    d.push(a.distance(b));
                }
            }
            let v = if d.len() < 10 { f64::NAN } else { pct(&mut d, 0.975) - pct(&mut d, 0.025) };
            s[i * m + j] = v;
            s[j * m + i] = v;
        }
    }
    s
}

/// Every marker's median position over the sampled frames (NaN when never present).
pub fn median_pose(t: &Trajectory) -> Vec<DVec3> {
    let (m, frames) = (t.markers(), sample(t.frames()));
    let mut c: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    (0..m)
        .map(|k| {
            for v in c.iter_mut() {
                v.clear();
            }
            for &f in &frames {
                let p = pt(&t.data, m, f, k);
                if present(p) {
                    for a in 0..3 {
                        c[a].push(p[a]);
                    }
                }
            }
            if c[0].is_empty() {
                DVec3::NAN
            } else {
                DVec3::new(pct(&mut c[0], 0.5), pct(&mut c[1], 0.5), pct(&mut c[2], 0.5))
            }
        })
        .collect()
}

/// The most neutral frame of a head-corrected recording: among the fullest frames ([`fullest_frames`]:
/// a marker missing at rest has no rest position, so none of its displacements can be a target), of
/// the frames whose markers are closest to their median positions (RMS over the markers present, a
/// missing one counted at the largest distance of that frame; the best quarter), the one with the jaw
/// most closed — `chin` (marker, the face's up) highest — or, without a chin, the closest of all. The
/// first on a tie.
pub fn rest_frame(t: &Trajectory, chin: Option<(usize, DVec3)>) -> usize {
    let (m, n) = (t.markers(), t.frames());
    let med = median_pose(t);
    let full = fullest_frames(t);
    let score = |f: usize| -> Option<f64> {
        let mut worst: f64 = 0.0;
        let (mut sum, mut cnt, mut missing) = (0.0, 0usize, 0usize);
        for (k, q) in med.iter().enumerate() {
            if !present(*q) {
                continue;
            }
            let p = pt(&t.data, m, f, k);
            if present(p) {
                let d = p.distance_squared(*q);
                worst = worst.max(d);
                sum += d;
                cnt += 1;
            } else {
                missing += 1;
            }
        }
        (cnt >= 3).then(|| ((sum + missing as f64 * worst) / (cnt + missing) as f64).sqrt())
    };
    let scores: Vec<(usize, f64)> = (0..n).filter(|&f| full[f]).filter_map(|f| score(f).map(|s| (f, s))).collect();
    if scores.is_empty() {
        return 0;
    }
    let mut sorted: Vec<f64> = scores.iter().map(|s| s.1).collect();
    let cut = pct(&mut sorted, 0.25);
    let closest = scores.iter().min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0))).map_or(0, |s| s.0);
    match chin {
        Some((c, up)) => scores
            .iter()
            .filter(|(f, s)| *s <= cut && present(pt(&t.data, m, *f, c)))
            .max_by(|a, b| {
                pt(&t.data, m, a.0, c).dot(up).total_cmp(&pt(&t.data, m, b.0, c).dot(up)).then(b.0.cmp(&a.0))
            })
            .map_or(closest, |s| s.0),
        None => closest,
    }
}

/// Each marker's motion about `rest` (m): the 95th percentile of its distance from it over the sampled
/// frames (0 when never present).
pub fn motion(t: &Trajectory, rest: &[DVec3]) -> Vec<f64> {
    let (m, frames) = (t.markers(), sample(t.frames()));
    (0..m)
        .map(|k| {
            let mut d: Vec<f64> = frames
                .iter()
                .map(|&f| pt(&t.data, m, f, k))
                .filter(|p| present(*p) && present(rest[k]))
                .map(|p| p.distance(rest[k]))
                .collect();
            if d.is_empty() {
                0.0
            } else {
                pct(&mut d, 0.95)
            }
        })
        .collect()
}

/// Fewer markers than this do not show a face's shape: the recording's axes are taken as the model's.
pub const MIN_AXES_MARKERS: usize = 8;

/// The face's axes found in one frame's marker positions.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FaceAxes {
    /// Recording → face rotation: rows are the subject's left (x), up (y) and forward (z), in the
    /// recording's axes.
    #[serde(skip)]
    pub r: DMat3,
    /// A point on the mirror plane (recording axes, m).
    #[serde(skip)]
    pub origin: DVec3,
    /// The face's up in the recording's axes.
    pub up: [f64; 3],
    /// The face's forward (toward a viewer) in the recording's axes.
    pub forward: [f64; 3],
    /// RMS distance (mm) of the markers' mirror images to the nearest marker: how symmetric the set is
    /// about the plane found.
    pub mirror_residual_mm: f64,
    /// How up's sign was chosen: `lab-axis` (the recording's vertical axis, Y or Z, positive up) or
    /// `head` (the side of the most rigid markers).
    pub up_from: &'static str,
}

/// Trimmed mean (the best 80 %) of each point's squared distance from its mirror image about the plane
/// `n·p = d` to the nearest point.
fn mirror_cost(p: &[DVec3], n: DVec3, d: f64) -> f64 {
    let mut e: Vec<f64> = p
        .iter()
        .map(|a| {
            let m = *a - n * (2.0 * (n.dot(*a) - d));
            p.iter().map(|b| b.distance_squared(m)).fold(f64::INFINITY, f64::min)
        })
        .collect();
    e.sort_by(f64::total_cmp);
    let k = ((e.len() as f64) * 0.8).ceil().max(1.0) as usize;
    e[..k].iter().sum::<f64>() / k as f64
}

/// Unit vectors spread evenly over the half sphere z ≥ 0 (a Fibonacci lattice).
fn hemisphere(count: usize) -> Vec<DVec3> {
    let g = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let z = (i as f64 + 0.5) / count as f64;
            let r = (1.0 - z * z).sqrt();
            let a = g * i as f64;
            DVec3::new(r * libm::cos(a), r * libm::sin(a), z)
        })
        .collect()
}

/// The face's axes from the positions `p` of one frame (only present markers) and, for up's sign
/// when the recording's axes give none, `rigid_point` (the centroid of the most rigid markers).
///
/// Lateral: the normal of the mirror plane (a search over the half sphere, then a pattern search on the
/// normal and the offset). Up: the long axis of the markers projected on the mirror plane. Forward: the
/// short one, signed so that the markers off the midline lie behind those on it (a face is convex).
/// Up's sign: when it lies within 35° of the recording's Y or Z axis, that axis' positive direction
/// (every motion-capture convention puts up along +Y or +Z); otherwise toward `rigid_point`. `None`
/// with fewer than [`MIN_AXES_MARKERS`] markers, or when the mirror plane leaves the markers' mirror
/// images more than 15 % of the set's size from any marker (not a face's two sides).
pub fn face_axes(p: &[DVec3], rigid_point: Option<DVec3>) -> Option<FaceAxes> {
    if p.len() < MIN_AXES_MARKERS {
        return None;
    }
    let c = p.iter().copied().sum::<DVec3>() / p.len() as f64;
    let mut best = (DVec3::X, c.x, f64::INFINITY);
    for n in hemisphere(1500) {
        let e = mirror_cost(p, n, n.dot(c));
        if e < best.2 {
            best = (n, n.dot(c), e);
        }
    }
    // pattern search: tilt the normal about two perpendicular axes, shift the plane
    let (mut n, mut d, mut e) = best;
    let (mut step_a, mut step_d) = (0.05, 0.005);
    while step_a > 1e-4 {
        let (u, v) = n.any_orthonormal_pair();
        let mut improved = false;
        for (dn, dd) in [
            (u * step_a, 0.0),
            (-u * step_a, 0.0),
            (v * step_a, 0.0),
            (-v * step_a, 0.0),
            (DVec3::ZERO, step_d),
            (DVec3::ZERO, -step_d),
        ] {
            let n2 = (n + dn).normalize();
            let e2 = mirror_cost(p, n2, d + dd);
            if e2 < e {
                (n, d, e, improved) = (n2, d + dd, e2, true);
            }
        }
        if !improved {
            step_a *= 0.5;
            step_d *= 0.5;
        }
    }
    // the profile: principal axes of the points projected onto the mirror plane
    let q: Vec<DVec3> = p.iter().map(|a| *a - n * (n.dot(*a) - d)).collect();
    let qc = q.iter().copied().sum::<DVec3>() / q.len() as f64;
    let (u, v) = n.any_orthonormal_pair();
    let (mut suu, mut suv, mut svv) = (0.0, 0.0, 0.0);
    for a in &q {
        let (x, y) = ((*a - qc).dot(u), (*a - qc).dot(v));
        suu += x * x;
        suv += x * y;
        svv += y * y;
    }
    let th = 0.5 * libm::atan2(2.0 * suv, suu - svv);
    let mut up = u * libm::cos(th) + v * libm::sin(th);
    let mut fwd = n.cross(up).normalize();
    // convexity: depth falls with the distance from the midline
    let lat: Vec<f64> = p.iter().map(|a| (n.dot(*a) - d).abs()).collect();
    let dep: Vec<f64> = p.iter().map(|a| fwd.dot(*a)).collect();
    let (ml, md) = (lat.iter().sum::<f64>() / lat.len() as f64, dep.iter().sum::<f64>() / dep.len() as f64);
    let cov: f64 = lat.iter().zip(&dep).map(|(a, b)| (a - ml) * (b - md)).sum();
    if cov > 0.0 {
        fwd = -fwd;
    }
    let axis = if up.y.abs() >= up.z.abs() { 1 } else { 2 };
    let up_from = if up[axis].abs() > libm::cos(35f64.to_radians()) {
        if up[axis] < 0.0 {
            up = -up;
        }
        "lab-axis"
    } else {
        if rigid_point.is_some_and(|h| (h - qc).dot(up) < 0.0) {
            up = -up;
        }
        "head"
    };
    let size = p.iter().map(|a| a.distance(c)).fold(0.0, f64::max);
    if e.sqrt() > 0.15 * size {
        return None;
    }
    let x = up.cross(fwd).normalize();
    let r = DMat3::from_cols(x, up, fwd).transpose();
    Some(FaceAxes {
        r,
        origin: qc,
        up: up.to_array(),
        forward: fwd.to_array(),
        mirror_residual_mm: e.sqrt() * 1e3,
        up_from,
    })
}

/// The default face's vertices (MediaPipe ids) the landmarks stand for.
pub const NODE_NOSE_TIP: u32 = 1;
/// Upper lip, midline.
pub const NODE_UPPER_LIP: u32 = 0;
/// Lower lip, midline.
pub const NODE_LOWER_LIP: u32 = 17;
/// Chin.
pub const NODE_CHIN: u32 = 152;
/// Mouth corner on the subject's left (+x).
pub const NODE_CORNER_LEFT: u32 = 291;
/// Mouth corner on the subject's right.
pub const NODE_CORNER_RIGHT: u32 = 61;

/// Landmarks found among the markers (indices), each `None` when the marker set has none.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Landmarks {
    /// The most forward marker on the midline, well in front of those below it.
    pub nose_tip: Option<usize>,
    /// The upper of the two vertically adjacent midline markers below the nose (at most 45 mm apart)
    /// whose distance changes most (the lips part), by at least 1 mm.
    pub upper_lip: Option<usize>,
    /// The lower of them.
    pub lower_lip: Option<usize>,
    /// The lowest midline marker, ≥ 10 mm below the lower lip.
    pub chin: Option<usize>,
    /// The first marker out from the midline (8 … 45 mm) at the mouth's mid-height (within a quarter of
    /// the lips' distance, at least 4 mm), subject's left.
    pub corner_left: Option<usize>,
    /// Subject's right.
    pub corner_right: Option<usize>,
}

impl Landmarks {
    /// Every landmark found as `(marker, node)`.
    pub fn pairs(&self) -> Vec<(usize, u32)> {
        [
            (self.nose_tip, NODE_NOSE_TIP),
            (self.upper_lip, NODE_UPPER_LIP),
            (self.lower_lip, NODE_LOWER_LIP),
            (self.chin, NODE_CHIN),
            (self.corner_left, NODE_CORNER_LEFT),
            (self.corner_right, NODE_CORNER_RIGHT),
        ]
        .into_iter()
        .filter_map(|(k, v)| k.map(|k| (k, v)))
        .collect()
    }
}

/// Within this distance (m) of the mirror plane a marker is on the midline.
const MIDLINE_M: f64 = 0.006;
/// Up to this distance (m), a marker that has no mirror partner is on the midline too: the lower face's
/// midline can sit a few millimetres off the plane the whole face's symmetry gives (AnimFace's NoseMoCap:
/// the upper lip's marker 6.1 mm off it, its neighbours 18 mm out on either side).
const MIDLINE_UNPAIRED_M: f64 = 0.012;

/// Whether marker `k` (face axes, x lateral) is on the midline: within [`MIDLINE_M`] of the mirror plane,
/// or within [`MIDLINE_UNPAIRED_M`] and the marker nearest its mirror image is itself.
fn on_midline(q: &[DVec3], k: usize) -> bool {
    let p = q[k];
    if !present(p) || p.x.abs() >= MIDLINE_UNPAIRED_M {
        return false;
    }
    if p.x.abs() < MIDLINE_M {
        return true;
    }
    let image = DVec3::new(-p.x, p.y, p.z);
    let own = image.distance(p);
    q.iter().enumerate().all(|(j, r)| j == k || !present(*r) || r.distance(image) > own)
}

/// Landmarks from positions in face axes `q` (a prepared take's: every marker's median position) (x left, y up, z forward, m; NaN = absent) and
/// the pair spreads (how the lips part). Thresholds are in millimetres of an adult face.
pub fn landmarks(q: &[DVec3], spread: &[f64]) -> Landmarks {
    let m = q.len();
    let mut l = Landmarks::default();
    let mut mid: Vec<usize> = (0..m).filter(|&k| on_midline(q, k)).collect();
    mid.sort_by(|a, b| q[*b].y.total_cmp(&q[*a].y).then(a.cmp(b)));
    // the nose tip: the most forward midline marker, 8 mm in front of every midline marker below it
    // that is within 60 mm (the lips and chin sit behind it)
    if let Some(&k) = mid.iter().max_by(|a, b| q[**a].z.total_cmp(&q[**b].z).then(b.cmp(a))) {
        let below = mid.iter().filter(|&&j| q[j].y < q[k].y - 0.005 && q[j].y > q[k].y - 0.06);
        if below.clone().count() > 0 && below.clone().all(|&j| q[j].z < q[k].z - 0.008) {
            l.nose_tip = Some(k);
        }
    }
    let lower: Vec<usize> =
        mid.iter().copied().filter(|&j| l.nose_tip.is_none_or(|n| q[j].y < q[n].y - 0.005)).collect();
    // the corners of a pair: the first marker out from the midline on each side at the pair's mid-height
    let corners = |a: usize, b: usize| {
        let (mid, band) = ((q[a].y + q[b].y) * 0.5, ((q[a].y - q[b].y).abs() * 0.25).max(0.004));
        let side = |s: f64| {
            (0..m)
                .filter(|&k| present(q[k]) && q[k].x * s > 0.008 && q[k].x * s < 0.045 && (q[k].y - mid).abs() <= band)
                .min_by(|i, j| (q[*i].x * s).total_cmp(&(q[*j].x * s)).then(i.cmp(j)))
        };
        (side(1.0), side(-1.0))
    };
    // the lips: the adjacent pair that parts most, of the pairs with a marker on each side at their
    // mid-height (the mouth has corners; the lower lip and the chin do not, and with the depressors and
    // the mentalis in the skin they can part more than closed lips over a short take), else of them all
    let mut best = (0.001, false, None);
    for w in lower.windows(2) {
        let (a, b) = (w[0], w[1]);
        let gap = q[a].distance(q[b]);
        let parting = spread[a * m + b];
        let sides = corners(a, b);
        let cornered = sides.0.is_some() && sides.1.is_some();
        if (0.003..0.045).contains(&gap)
            && parting.is_finite()
            && parting > 0.001
            && (cornered, parting) > (best.1, best.0)
        {
            best = (parting, cornered, Some((a, b, sides)));
        }
    }
    if let (_, _, Some((a, b, sides))) = best {
        l.upper_lip = Some(a);
        l.lower_lip = Some(b);
        l.chin = lower.last().copied().filter(|&c| q[c].y < q[b].y - 0.01);
        (l.corner_left, l.corner_right) = sides;
    }
    l
}

/// The frames with the most markers present that are at least 5 % of the take: those where as many
/// markers are present as in the fullest frame, or, when they are fewer, one marker fewer, and so on.
pub fn fullest_frames(t: &Trajectory) -> Vec<bool> {
    let (m, n) = (t.markers(), t.frames());
    let count: Vec<usize> = (0..n).map(|f| (0..m).filter(|&k| present(pt(&t.data, m, f, k))).count()).collect();
    let mut at_least = vec![0usize; m + 2];
    for &c in &count {
        at_least[c] += 1;
    }
    for c in (0..=m).rev() {
        at_least[c] += at_least[c + 1];
    }
    let need = (n as f64 * 0.05).ceil() as usize;
    let c = (0..=m).rev().find(|&c| at_least[c] >= need.max(1)).unwrap_or(0);
    count.iter().map(|&k| k >= c).collect()
}

/// The frame with the most markers present (the first of them).
pub fn fullest_frame(t: &Trajectory) -> usize {
    let m = t.markers();
    (0..t.frames())
        .max_by_key(|&f| ((0..m).filter(|&k| present(pt(&t.data, m, f, k))).count(), std::cmp::Reverse(f)))
        .unwrap_or(0)
}

/// The centroid of the most rigid three markers (the tightest triangle by largest pairwise spread).
pub fn most_rigid_point(spread: &[f64], pos: &[DVec3]) -> Option<DVec3> {
    let m = pos.len();
    let mut best = (f64::INFINITY, None);
    for i in 0..m {
        for j in i + 1..m {
            for k in j + 1..m {
                let w = spread[i * m + j].max(spread[i * m + k]).max(spread[j * m + k]);
                if w < best.0 && present(pos[i]) && present(pos[j]) && present(pos[k]) {
                    best = (w, Some((pos[i] + pos[j] + pos[k]) / 3.0));
                }
            }
        }
    }
    best.1
}

/// Jaw markers: below the lower lip, moving at least 2 mm, and keeping their distance to the chin
/// within 2 mm or a third of the chin's own motion (they ride on the mandible with it); at least 3 of
/// them, turning as one body (the rigid fit from the rest frame: a rotation of at least 2° at the 95th
/// percentile, about the face's lateral axis within 45°, its residual at most 40 % of the markers'
/// displacement, medians over the frames) — skin that muscles pull about is not a jaw. `face_r` is
/// the face's axes. Needs the chin and lower-lip
/// landmarks. `t` is the head-corrected recording, `rest` its rest positions.
pub fn jaw_set(
    t: &Trajectory,
    rest: &[DVec3],
    face_r: DMat3,
    q: &[DVec3],
    spread: &[f64],
    motion: &[f64],
    l: &Landmarks,
) -> Vec<usize> {
    let (Some(chin), Some(ll)) = (l.chin, l.lower_lip) else { return Vec::new() };
    let m = q.len();
    if motion[chin] < 0.002 {
        return Vec::new();
    }
    let tol = (motion[chin] / 3.0).max(0.002);
    let mut v = vec![chin];
    v.extend((0..m).filter(|&k| {
        k != chin && present(q[k]) && q[k].y < q[ll].y - 0.005 && motion[k] >= 0.002 && spread[k * m + chin] <= tol
    }));
    if v.len() < 3 {
        return Vec::new();
    }
    // per sampled frame: the rigid fit's rotation angle, its axis along the face's lateral axis, and
    // its residual against the displacement
    let (mut turn, mut lateral, mut misfit) = (Vec::new(), Vec::new(), Vec::new());
    for f in sample(t.frames()) {
        let (a, b): (Vec<DVec3>, Vec<DVec3>) =
            v.iter().map(|&k| (pt(&t.data, m, f, k), rest[k])).filter(|(p, r)| present(*p) && present(*r)).unzip();
        let Some((r, tr)) = (if a.len() >= 3 { super::kabsch(&a, &b, &vec![1.0; a.len()]) } else { None }) else {
            continue;
        };
        let angle = libm::acos(((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0));
        turn.push(angle);
        let moved = (a.iter().zip(&b).map(|(p, q)| p.distance_squared(*q)).sum::<f64>() / a.len() as f64).sqrt();
        if moved > 0.001 && angle > 1f64.to_radians() {
            let axis = DVec3::new(r.y_axis.z - r.z_axis.y, r.z_axis.x - r.x_axis.z, r.x_axis.y - r.y_axis.x)
                .normalize_or_zero();
            lateral.push((face_r * axis).x.abs());
            let res = (a.iter().zip(&b).map(|(p, q)| (r * *p + tr).distance_squared(*q)).sum::<f64>() / a.len() as f64)
                .sqrt();
            misfit.push(res / moved);
        }
    }
    let turns = !turn.is_empty() && pct(&mut turn, 0.95) >= 2f64.to_radians();
    let about_lateral = !lateral.is_empty() && pct(&mut lateral, 0.5) >= 0.7;
    let rigid = !misfit.is_empty() && pct(&mut misfit, 0.5) <= 0.4;
    if !(turns && about_lateral && rigid) {
        return Vec::new();
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A face in face axes (m) whose upper lip's marker sits 6.5 mm off the mirror plane, as NoseMoCap's
    /// does, with markers 18 mm out on either side of it.
    fn face() -> Vec<DVec3> {
        vec![
            DVec3::new(0.0, 0.058, 0.016),     // 0 brows' centre
            DVec3::new(0.002, 0.004, 0.045),   // 1 nose tip
            DVec3::new(0.0065, -0.022, 0.026), // 2 upper lip, off the plane
            DVec3::new(-0.018, -0.027, 0.022), // 3 upper lip, right
            DVec3::new(0.025, -0.023, 0.020),  // 4 upper lip, left
            DVec3::new(0.004, -0.062, 0.021),  // 5 lower lip
            DVec3::new(0.030, -0.044, 0.012),  // 6 corner, left
            DVec3::new(-0.031, -0.046, 0.012), // 7 corner, right
            DVec3::new(0.002, -0.087, 0.008),  // 8 chin
        ]
    }

    #[test]
    fn an_unpaired_marker_a_few_mm_off_the_plane_is_on_the_midline_and_a_mirrored_pair_is_not() {
        let q = face();
        let m = q.len();
        let mut spread = vec![0.0005; m * m];
        spread[2 * m + 5] = 0.010;
        spread[5 * m + 2] = 0.010;
        let l = landmarks(&q, &spread);
        assert_eq!(
            (l.nose_tip, l.upper_lip, l.lower_lip, l.chin, l.corner_left, l.corner_right),
            (Some(1), Some(2), Some(5), Some(8), Some(6), Some(7))
        );
        // the same marker with a mirror partner at −6.5 mm: two paramedian markers, neither on the midline
        let mut paired = q.clone();
        paired.push(DVec3::new(-0.0065, -0.022, 0.026));
        assert!(!on_midline(&paired, 2) && !on_midline(&paired, m));
        assert!(on_midline(&paired, 5) && !on_midline(&paired, 6), "within 6 mm always; a corner never");
    }
}
