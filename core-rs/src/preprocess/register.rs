//! Registration of the recording to the model: `q ≈ D R p + t` with a rotation R, a per-axis scale D
//! and an offset t — the paper's two-marker per-axis scaling, or iterated nearest-node least squares
//! from a grid of starts (optionally anchored on markers whose names say what they are).

use super::kabsch;
use crate::error::{CoreError, Result};
use crate::physics::model::Model;
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// How the recording is registered to the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Registration {
    /// Iterated nearest-node least squares: rotation, translation and a scale per model axis fitted to
    /// all corresponded markers (default).
    LeastSquares,
    /// The paper's: per-axis scale from two markers' separation and their nodes', rest offset from `a`.
    TwoMarker {
        /// First marker name.
        a: String,
        /// Its node.
        node_a: u32,
        /// Second marker name.
        b: String,
        /// Its node.
        node_b: u32,
    },
}

/// The registration found.
#[derive(Debug, Clone, Serialize)]
pub struct RegistrationReport {
    /// `least-squares` or `two-marker`.
    pub method: String,
    /// Per-axis scale (model x, y, z), model metres per recording metre.
    pub scale: [f64; 3],
    /// Rotation (quaternion x, y, z, w), recording → model.
    pub rotation: [f64; 4],
    /// Translation (m).
    pub translation: [f64; 3],
    /// RMS distance of the corresponded rest markers to their nodes after registration (mm).
    pub rms_mm: f64,
}

/// Marker names (lower case, without `_`, `-`, `.` and spaces) that name a landmark, and the default
/// face's vertex at it (MediaPipe ids; subject's left at +x). Only a hint: used to anchor the
/// registration when at least 4 are recognised, never required.
pub const LANDMARK_HINTS: &[(&[&str], u32)] = &[
    (&["nosetip", "nosehead", "pronasale", "prn"], 1),
    (&["mouthup", "upperlip", "ulip", "lipup", "labiale superius", "ls"], 0),
    (&["mouthdown", "lowerlip", "llip", "lipdown", "labialeinferius", "li"], 17),
    (&["mouthlend", "mouthl", "lcorner", "leftcorner", "lmouth", "lipl", "lcheilion", "chl"], 291),
    (&["mouthrend", "mouthr", "rcorner", "rightcorner", "rmouth", "lipr", "rcheilion", "chr"], 61),
    (&["chin", "menton", "pogonion", "pg"], 152),
];

/// The landmark node a marker name names, if it names one of [`LANDMARK_HINTS`].
pub fn hint_node(name: &str) -> Option<u32> {
    let key: String =
        name.chars().filter(|c| !matches!(c, '_' | '-' | '.' | ' ')).collect::<String>().to_ascii_lowercase();
    LANDMARK_HINTS.iter().find(|(names, _)| names.contains(&key.as_str())).map(|h| h.1)
}

/// A registration `D R p + t`.
#[derive(Debug, Clone, Copy)]
pub struct Similarity {
    /// Rotation.
    pub r: DMat3,
    /// Per-axis scale (model axes).
    pub d: DVec3,
    /// Offset (m).
    pub t: DVec3,
}

impl Similarity {
    /// `D R p + t`.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        apply(self.r, self.d, self.t, p)
    }
    /// `D R v`: a displacement.
    pub fn linear(&self, v: DVec3) -> DVec3 {
        self.d * (self.r * v)
    }
}

/// Applies the registration: `D R p + t`.
pub fn apply(r: DMat3, d: DVec3, t: DVec3, p: DVec3) -> DVec3 {
    d * (r * p) + t
}

/// Fits `q ≈ D R p + t` (D diagonal) by alternating: per-axis scale and offset given R; R by Kabsch
/// between p and D⁻¹(q − t).
pub fn fit_similarity(p: &[DVec3], q: &[DVec3], r0: DMat3, d0: DVec3) -> (DMat3, DVec3, DVec3) {
    let w = vec![1.0; p.len()];
    let (mut r, mut d) = (r0, d0);
    let mut t = DVec3::ZERO;
    for _ in 0..30 {
        let rp: Vec<DVec3> = p.iter().map(|x| r * *x).collect();
        let n = p.len() as f64;
        let mut dd = [0.0; 3];
        let mut tt = [0.0; 3];
        for a in 0..3 {
            let mx = rp.iter().map(|v| v[a]).sum::<f64>() / n;
            let my = q.iter().map(|v| v[a]).sum::<f64>() / n;
            let sxx: f64 = rp.iter().map(|v| (v[a] - mx).powi(2)).sum();
            let sxy: f64 = rp.iter().zip(q).map(|(v, u)| (v[a] - mx) * (u[a] - my)).sum();
            // Per-axis scale bounded to 0.8 … 1.25 of the mean so that a flat marker cloud cannot collapse an axis (nearest-node fits slide along the shallow face and would squash its depth); talkers' proportions differ less.
            dd[a] = if sxx > 1e-12 { sxy / sxx } else { 1.0 };
            tt[a] = my - dd[a] * mx;
        }
        // a degenerate cloud (three markers, nearly collinear) can ask for a negative scale — a mirror
        // image — or none, and a few markers on a curved patch can shrink onto one node: the mean scale
        // stays within 0.5 … 2 (adult faces differ from the default one by far less)
        let mean = ((dd[0] + dd[1] + dd[2]) / 3.0).abs().clamp(0.5, 2.0);
        for a in 0..3 {
            dd[a] = dd[a].clamp(0.8 * mean, 1.25 * mean);
        }
        d = DVec3::from_array(dd);
        for a in 0..3 {
            let mx = rp.iter().map(|v| v[a]).sum::<f64>() / n;
            let my = q.iter().map(|v| v[a]).sum::<f64>() / n;
            tt[a] = my - dd[a] * mx;
        }
        t = DVec3::from_array(tt);
        let back: Vec<DVec3> = q.iter().map(|u| (*u - t) / d).collect();
        if let Some((rn, _)) = kabsch(p, &back, &w) {
            // Kabsch returns the rotation with a translation; re-fit t on the next pass.
            r = rn;
        }
    }
    (r, d, t)
}

/// Bounding box of points.
pub fn bbox(it: impl Iterator<Item = DVec3>) -> (DVec3, DVec3) {
    it.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p)))
}

/// The paper's registration: per-axis scale from the separation of markers `ka`, `kb` (rest positions
/// `rest`) and of their nodes, offset so that `ka` lands on its node.
pub fn two_marker(
    model: &Model,
    rest: &[DVec3],
    (a, ka, node_a): (&str, usize, u32),
    (b, kb, node_b): (&str, usize, u32),
) -> Result<Similarity> {
    for nd in [node_a, node_b] {
        if nd as usize >= model.ns {
            return Err(CoreError::arg("registration", format!("node {nd} is not an epidermal node")));
        }
    }
    let (pa, pb) = (rest[ka], rest[kb]);
    if !(pa.is_finite() && pb.is_finite()) {
        return Err(CoreError::arg("registration", format!("`{a}` or `{b}` is missing in the reference frame")));
    }
    let (qa, qb) = (model.rest[node_a as usize], model.rest[node_b as usize]);
    let (dp, dq) = (pb - pa, qb - qa);
    let mut s = [f64::NAN; 3];
    for i in 0..3 {
        if dp[i].abs() > 0.005 && dq[i].abs() > 0.005 {
            s[i] = dq[i] / dp[i];
        }
    }
    let good: Vec<f64> = s.iter().copied().filter(|v| v.is_finite() && *v > 0.0).collect();
    if good.is_empty() {
        return Err(CoreError::arg("registration", format!("`{a}` and `{b}` are less than 5 mm apart on every axis (or on opposite sides from their nodes): they cannot set a scale")));
    }
    let mean = good.iter().sum::<f64>() / good.len() as f64;
    let d = DVec3::from_array(s.map(|v| if v.is_finite() && v > 0.0 { v } else { mean }));
    Ok(Similarity { r: DMat3::IDENTITY, d, t: qa - d * pa })
}

/// Least-squares registration of the rest markers `usable` (positions `rest`) to the model's epidermis.
/// `pairs` are markers whose nodes are fixed: with ≥ 3 of them given by the user only they are fitted,
/// and so are landmarks found in the data (`landmarks`) that include both mouth corners (nodes 61 and
/// 291); landmarks without them (the midline leaves the lateral scale open) anchor the fit and every
/// other marker takes its nearest node (each anchor counted three times). Recording
/// axes = model axes up to a small rotation (the face's axes found in the data) and a talker about the
/// model's size. Starts: x centred on the midline, the front-most marker 0 … 30 mm behind the face's
/// front, the cloud's vertical centre anywhere on the face in 10 mm steps; each start is refined by
/// nearest-node least squares and the one with the smallest RMS kept. Then, without user pairs, the
/// markers on the moving skin (`region`) alone (and the anchors) are refitted: the mouth and chin
/// matter more than the brows, and talkers' proportions differ between the upper and lower face.
pub fn least_squares(
    model: &Model,
    rest: &[DVec3],
    usable: &[usize],
    pairs: &[(usize, u32)],
    landmarks: bool,
    region: &[bool],
) -> Similarity {
    let (lo, hi) = bbox(usable.iter().map(|&k| rest[k]));
    let (flo, fhi) = bbox((0..model.ns).map(|v| model.rest[v]));
    // both corners with the midline fix every axis: the anchors alone are fitted, as a user's pairs
    let user = pairs.len() >= 3 && (!landmarks || [61, 291].iter().all(|n| pairs.iter().any(|p| p.1 == *n)));
    let anchored = pairs.len() >= 3;
    let only_pairs: Vec<usize> = pairs.iter().map(|c| c.0).collect();
    let with_anchors = |set: &[usize]| -> Vec<usize> {
        let mut v: Vec<usize> = set.iter().copied().filter(|k| !only_pairs.contains(k)).collect();
        for _ in 0..3 {
            v.extend(&only_pairs);
        }
        v
    };
    let fit_set: Vec<usize> = if user {
        only_pairs.clone()
    } else if anchored {
        with_anchors(usable)
    } else {
        usable.to_vec()
    };
    let icp = |fit_set: &[usize], mut r: DMat3, mut d: DVec3, mut tr: DVec3, iters: usize| {
        let p: Vec<DVec3> = fit_set.iter().map(|&k| rest[k]).collect();
        for _ in 0..iters {
            let q: Vec<DVec3> = fit_set
                .iter()
                .map(|&k| match pairs.iter().find(|c| c.0 == k) {
                    Some(c) => model.rest[c.1 as usize],
                    None => model.rest[model.nearest_node(apply(r, d, tr, rest[k])).0 as usize],
                })
                .collect();
            (r, d, tr) = fit_similarity(&p, &q, r, d);
        }
        let e = p.iter().map(|x| model.nearest_node(apply(r, d, tr, *x)).1.powi(2)).sum::<f64>();
        (r, d, tr, e)
    };
    let mut best = (DMat3::IDENTITY, DVec3::ONE, DVec3::ZERO, f64::INFINITY);
    if anchored {
        // the anchors alone place the face; then the others join
        let c = icp(&only_pairs, DMat3::IDENTITY, DVec3::ONE, DVec3::ZERO, 12);
        best = if user { c } else { icp(&fit_set, c.0, c.1, c.2, 1) };
    } else {
        let cy = (lo.y + hi.y) * 0.5;
        let mut y = flo.y;
        while y <= fhi.y + 1e-9 {
            for dz in [0.0, -0.01, -0.02, -0.03] {
                let t0 = DVec3::new(-(lo.x + hi.x) * 0.5, y - cy, fhi.z + dz - hi.z);
                let c = icp(&fit_set, DMat3::IDENTITY, DVec3::ONE, t0, 4);
                if c.3 < best.3 {
                    best = c;
                }
            }
            y += 0.01;
        }
    }
    let (mut r, mut d, mut tr, _) = icp(&fit_set, best.0, best.1, best.2, 12);
    if !user {
        let lower: Vec<usize> = usable
            .iter()
            .copied()
            .filter(|&k| region[model.nearest_node(apply(r, d, tr, rest[k])).0 as usize])
            .collect();
        if lower.len() >= 4 {
            let set = if anchored { with_anchors(&lower) } else { lower };
            (r, d, tr, _) = icp(&set, r, d, tr, 12);
        }
    }
    Similarity { r, d, t: tr }
}
