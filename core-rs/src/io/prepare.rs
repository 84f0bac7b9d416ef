//! From a recording to an inversion target (issue #4, steps 2–5): head-motion correction, an optional
//! anatomical frame, gaps (report, optional fill), manipulation (amplitude about rest, time scale, frame
//! range), resampling to the model's rate with an optional zero-phase low-pass, registration to the
//! model (the paper's two-marker per-axis scaling or a least-squares rigid + per-axis-scale fit), default
//! correspondences by nearest epidermal node, and the jaw angle per frame from jaw markers.
//!
//! The target handed to the inversion follows the paper (section IV.A): a corresponded marker's target
//! is its node's rest position plus the registered *displacement* of the marker from its rest frame, so
//! the model at rest matches the talker at rest exactly and only motion is fitted.

use super::{Trajectory, Units};
use crate::error::{CoreError, Result};
use crate::model::Model;
use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

fn bad(name: &str, reason: impl Into<String>) -> CoreError {
    CoreError::arg(name, reason)
}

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

/// What `prepare` does. All fields optional in JSON (`{}` = defaults).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PrepareOptions {
    /// Head markers (≥ 3) for head-motion correction; empty = none. Default: empty.
    pub head: Vec<String>,
    /// Frame the head (and the rest pose) is referred to, 0-based. Default 0.
    pub reference_frame: usize,
    /// Anatomical frame `[origin, protrusion point, lateral point]` (e.g. the bite plane); empty = the
    /// recording's own axes (which must be Y up, X lateral, +Z toward the viewer).
    pub anatomical: Vec<String>,
    /// First and last frame kept (0-based, inclusive, in the file's frames). Default: all.
    pub frame_range: Option<[usize; 2]>,
    /// Fill gaps up to this many frames by cubic interpolation (0 = never). Default 0. Bounds 0 … 1000.
    pub fill_gaps: usize,
    /// Scale of marker motion about the rest frame (1 = as recorded). Default 1. Bounds 0 … 5.
    pub amplitude: f64,
    /// Playback time scale (2 = twice as slow, 0.5 = twice as fast). Default 1. Bounds 0.1 … 10.
    pub time_scale: f64,
    /// Zero-phase Butterworth low-pass cutoff (Hz), applied at the file's rate; None = none. Bounds:
    /// 0 < cutoff < rate / 2.
    pub lowpass_hz: Option<f64>,
    /// Rate to resample to (Hz); None = the model's frame rate.
    pub rate_hz: Option<f64>,
    /// Registration method. Default least squares.
    pub registration: Registration,
    /// Corresponded markers: name → epidermal node. Empty = suggested (nearest node, mobile region).
    pub correspondences: Vec<(String, u32)>,
    /// Markers kept out of the fit and reported apart. Default none.
    pub held_out: Vec<String>,
    /// Jaw markers whose rotation about the hinge gives the jaw angle; empty = jaw at rest.
    pub jaw: Vec<String>,
    /// Units to assume when the file's are wrong. Default: the file's.
    pub units: Option<Units>,
    /// Anchor the least-squares registration on markers whose names say what they are (see
    /// [`LANDMARK_HINTS`]) when at least 4 are found and no correspondences are given. Default true.
    pub name_hints: bool,
}

/// Marker names (lower case, without `_`, `-`, `.` and spaces) that name a landmark, and the default
/// face's vertex at it (MediaPipe ids; subject's left at +x). Used only to anchor the registration.
pub const LANDMARK_HINTS: &[(&[&str], u32)] = &[
    (&["nosetip", "nosehead", "pronasale", "prn"], 1),
    (&["mouthup", "upperlip", "ulip", "lipup", "labiale superius", "ls"], 0),
    (&["mouthdown", "lowerlip", "llip", "lipdown", "labialeinferius", "li"], 17),
    (&["mouthlend", "mouthl", "lcorner", "leftcorner", "lmouth", "lipl", "lcheilion", "chl"], 291),
    (&["mouthrend", "mouthr", "rcorner", "rightcorner", "rmouth", "lipr", "rcheilion", "chr"], 61),
    (&["chin", "menton", "pogonion", "pg"], 152),
];

fn hint_node(name: &str) -> Option<u32> {
    let key: String = name.chars().filter(|c| !matches!(c, '_' | '-' | '.' | ' ')).collect::<String>().to_ascii_lowercase();
    LANDMARK_HINTS.iter().find(|(names, _)| names.contains(&key.as_str())).map(|h| h.1)
}

impl Default for PrepareOptions {
    fn default() -> Self {
        PrepareOptions {
            head: Vec::new(),
            reference_frame: 0,
            anatomical: Vec::new(),
            frame_range: None,
            fill_gaps: 0,
            amplitude: 1.0,
            time_scale: 1.0,
            lowpass_hz: None,
            rate_hz: None,
            registration: Registration::LeastSquares,
            correspondences: Vec::new(),
            held_out: Vec::new(),
            jaw: Vec::new(),
            units: None,
            name_hints: true,
        }
    }
}

/// One gap: a marker missing for `length` frames from `first`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gap {
    /// Marker name.
    pub marker: String,
    /// First missing frame (0-based, file frames).
    pub first: usize,
    /// Number of frames missing.
    pub length: usize,
    /// Whether it was filled.
    pub filled: bool,
}

/// Role of a marker in the inversion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// In the cost.
    Tracked,
    /// Compared, not fitted.
    HeldOut,
    /// Head reference.
    Head,
    /// Not used (outside the model's moving region or too far from the skin).
    Unused,
}

/// A marker's correspondence.
#[derive(Debug, Clone, Serialize)]
pub struct Correspondence {
    /// Marker index.
    pub marker: usize,
    /// Marker name.
    pub name: String,
    /// Nearest (or chosen) epidermal node.
    pub node: u32,
    /// Distance from the registered rest marker to the node (mm).
    pub distance_mm: f64,
    /// Role.
    pub role: Role,
}

/// Summary statistics of a series (mm).
#[derive(Debug, Clone, Serialize, Default)]
pub struct Summary {
    /// Minimum.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

fn summary(v: &[f64]) -> Summary {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return Summary::default();
    }
    s.sort_by(f64::total_cmp);
    let q = |p: f64| crate::metrics::quantile(&s, p);
    Summary { min: s[0], median: q(0.5), p95: q(0.95), max: s[s.len() - 1] }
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

/// What `prepare` produced and did.
#[derive(Debug, Clone, Serialize)]
pub struct Prepared {
    /// Marker names (all markers of the file).
    pub names: Vec<String>,
    /// Output frame rate (Hz).
    pub rate_hz: f64,
    /// Targets in the model frame (m), frames × markers × 3, NaN = missing. Corresponded markers carry
    /// node rest + registered displacement; others their registered positions.
    #[serde(skip)]
    pub data: Vec<f64>,
    /// Number of output frames.
    pub frames: usize,
    /// Jaw angle per output frame (rad), zeros when no jaw markers.
    #[serde(skip)]
    pub jaw: Vec<f64>,
    /// Jaw angle summary (degrees): min / median / p95 / max.
    pub jaw_deg: Summary,
    /// Head-fit residual per file frame (mm RMS over head markers), empty without head correction.
    #[serde(skip)]
    pub head_residual_mm: Vec<f64>,
    /// Its summary.
    pub head_residual: Summary,
    /// Every gap of the (cropped) recording.
    pub gaps: Vec<Gap>,
    /// Registration.
    pub registration: RegistrationReport,
    /// One per marker.
    pub correspondences: Vec<Correspondence>,
    /// Steps applied, in order, for the stimulus description.
    pub steps: Vec<String>,
    /// Warnings.
    pub warnings: Vec<String>,
}

impl Prepared {
    /// `(marker, node)` pairs of a role.
    pub fn pairs(&self, role: Role) -> Vec<(usize, u32)> {
        self.correspondences.iter().filter(|c| c.role == role).map(|c| (c.marker, c.node)).collect()
    }
    /// The report as JSON: every serialised field plus `head_residual_mm_per_frame` (null where the
    /// head fit failed). What `facedyn prepare --json` prints and the wasm `prepare` returns.
    pub fn report_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        v["head_residual_mm_per_frame"] = self.head_residual_mm.iter().map(|x| if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null }).collect();
        v
    }

    /// Frame `f`'s targets as points.
    pub fn frame(&self, f: usize) -> Vec<DVec3> {
        let m = self.names.len();
        self.data[f * 3 * m..(f + 1) * 3 * m].chunks(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect()
    }
}

fn pt(data: &[f64], m: usize, f: usize, k: usize) -> DVec3 {
    let i = (f * m + k) * 3;
    DVec3::new(data[i], data[i + 1], data[i + 2])
}
fn set(data: &mut [f64], m: usize, f: usize, k: usize, p: DVec3) {
    let i = (f * m + k) * 3;
    data[i] = p.x;
    data[i + 1] = p.y;
    data[i + 2] = p.z;
}
fn present(p: DVec3) -> bool {
    p.is_finite()
}

/// Weighted best rotation R and translation t with `R a + t ≈ b` (Horn's quaternion method; the
/// eigenvector by Jacobi rotations — hand-written: 40 lines against a linear-algebra dependency).
pub fn kabsch(a: &[DVec3], b: &[DVec3], w: &[f64]) -> Option<(DMat3, DVec3)> {
    let ws: f64 = w.iter().sum();
    if a.len() < 3 || !(ws > 0.0) {
        return None;
    }
    let ca = a.iter().zip(w).map(|(p, &k)| *p * k).sum::<DVec3>() / ws;
    let cb = b.iter().zip(w).map(|(p, &k)| *p * k).sum::<DVec3>() / ws;
    let mut s = [[0.0f64; 3]; 3];
    for ((p, q), &k) in a.iter().zip(b).zip(w) {
        let (p, q) = (*p - ca, *q - cb);
        let (pa, qa) = (p.to_array(), q.to_array());
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += k * pa[i] * qa[j];
            }
        }
    }
    let (sxx, sxy, sxz, syx, syy, syz, szx, szy, szz) = (s[0][0], s[0][1], s[0][2], s[1][0], s[1][1], s[1][2], s[2][0], s[2][1], s[2][2]);
    let mut n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let v = top_eigenvector4(&mut n);
    let q = DQuat::from_xyzw(v[1], v[2], v[3], v[0]).normalize();
    if !q.is_finite() {
        return None;
    }
    let r = DMat3::from_quat(q);
    Some((r, cb - r * ca))
}

fn top_eigenvector4(a: &mut [[f64; 4]; 4]) -> [f64; 4] {
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4).flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j))).map(|(i, j)| a[i][j] * a[i][j]).sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let best = (0..4).max_by(|&i, &j| a[i][i].total_cmp(&a[j][j])).unwrap_or(0);
    [v[0][best], v[1][best], v[2][best], v[3][best]]
}

/// Removes head motion in place: each frame's head markers (indices, ≥ 3 present) are rigidly fitted
/// (Kabsch) to frame `rf`'s and the fit is applied to every marker. Returns the per-frame residual of the
/// head fit (RMS over the head markers, in the trajectory's units × 1000 — mm for data in metres; NaN
/// where fewer than 3 head markers are present, in which case the frame is marked missing) and the
/// number of such frames.
pub fn remove_head_motion(t: &mut Trajectory, head: &[usize], rf: usize) -> Result<(Vec<f64>, usize)> {
    let (m, n) = (t.markers(), t.frames());
    if head.len() < 3 {
        return Err(bad("head", format!("{} head markers; at least 3 are needed for a rigid fit", head.len())));
    }
    if rf >= n {
        return Err(bad("reference_frame", format!("{rf} is past the last frame ({})", n.saturating_sub(1))));
    }
    let reference: Vec<DVec3> = head.iter().map(|&k| pt(&t.data, m, rf, k)).collect();
    if reference.iter().any(|p| !present(*p)) {
        return Err(bad("head", format!("a head marker is missing in the reference frame {rf}")));
    }
    let mut out = Vec::with_capacity(n);
    let mut lost = 0;
    for f in 0..n {
        let (a, b): (Vec<DVec3>, Vec<DVec3>) = head.iter().zip(&reference).map(|(&k, r)| (pt(&t.data, m, f, k), *r)).filter(|(p, _)| present(*p)).unzip();
        let fit = if a.len() >= 3 { kabsch(&a, &b, &vec![1.0; a.len()]) } else { None };
        match fit {
            Some((r, tr)) => {
                let res = (a.iter().zip(&b).map(|(p, q)| (r * *p + tr - *q).length_squared()).sum::<f64>() / a.len() as f64).sqrt();
                out.push(res * 1e3);
                for k in 0..m {
                    let p = pt(&t.data, m, f, k);
                    if present(p) {
                        set(&mut t.data, m, f, k, r * p + tr);
                    }
                }
            }
            None => {
                lost += 1;
                out.push(f64::NAN);
                for k in 0..m {
                    set(&mut t.data, m, f, k, DVec3::NAN);
                }
            }
        }
    }
    Ok((out, lost))
}

/// Gaps of every marker: runs of missing frames.
pub fn find_gaps(t: &Trajectory) -> Vec<Gap> {
    let (m, n) = (t.markers(), t.frames());
    let mut out = Vec::new();
    for k in 0..m {
        let mut f = 0;
        while f < n {
            if !present(pt(&t.data, m, f, k)) {
                let s = f;
                while f < n && !present(pt(&t.data, m, f, k)) {
                    f += 1;
                }
                out.push(Gap { marker: t.names[k].clone(), first: s, length: f - s, filled: false });
            } else {
                f += 1;
            }
        }
    }
    out
}

/// Fills interior gaps of up to `max_len` frames by cubic Hermite interpolation from the two frames on
/// each side (linear when only one is present). Returns how many gaps were filled; marks them in `gaps`.
pub fn fill_gaps(t: &mut Trajectory, gaps: &mut [Gap], max_len: usize) -> usize {
    let (m, n) = (t.markers(), t.frames());
    let mut filled = 0;
    for g in gaps.iter_mut() {
        if g.length > max_len || g.first == 0 || g.first + g.length >= n {
            continue;
        }
        let Some(k) = t.names.iter().position(|x| *x == g.marker) else { continue };
        let (a, b) = (g.first - 1, g.first + g.length);
        let pa = pt(&t.data, m, a, k);
        let pb = pt(&t.data, m, b, k);
        let span = (b - a) as f64;
        let va = if a >= 1 && present(pt(&t.data, m, a - 1, k)) { pa - pt(&t.data, m, a - 1, k) } else { (pb - pa) / span };
        let vb = if b + 1 < n && present(pt(&t.data, m, b + 1, k)) { pt(&t.data, m, b + 1, k) - pb } else { (pb - pa) / span };
        for f in g.first..b {
            let s = (f - a) as f64 / span;
            let (h00, h10, h01, h11) = (2.0 * s.powi(3) - 3.0 * s * s + 1.0, s.powi(3) - 2.0 * s * s + s, -2.0 * s.powi(3) + 3.0 * s * s, s.powi(3) - s * s);
            let p = pa * h00 + va * span * h10 + pb * h01 + vb * span * h11;
            set(&mut t.data, m, f, k, p);
        }
        g.filled = true;
        filled += 1;
    }
    filled
}

/// Zero-phase low-pass of one series in place: a second-order Butterworth run forwards and backwards
/// (4th-order magnitude, no lag), with odd reflection of 3 × fs / fc samples at each end (as filtfilt
/// does). Series shorter than 4 samples are left alone. The caller checks 0 < fc < fs / 2.
pub fn filtfilt(x: &mut [f64], fs: f64, cutoff_hz: f64) {
    if x.len() < 4 {
        return;
    }
    let wc = (std::f64::consts::PI * cutoff_hz / fs).tan();
    let k1 = std::f64::consts::SQRT_2 * wc;
    let k2 = wc * wc;
    let a0 = 1.0 + k1 + k2;
    let (b0, b1, b2) = (k2 / a0, 2.0 * k2 / a0, k2 / a0);
    let (a1, a2) = (2.0 * (k2 - 1.0) / a0, (1.0 - k1 + k2) / a0);
    let run = |x: &[f64]| -> Vec<f64> {
        let mut y = Vec::with_capacity(x.len());
        let (mut x1, mut x2, mut y1, mut y2) = (x[0], x[0], x[0], x[0]);
        for &v in x {
            let o = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = v;
            y2 = y1;
            y1 = o;
            y.push(o);
        }
        y
    };
    let pad = (3 * (fs / cutoff_hz).ceil() as usize).min(x.len() - 1);
    let l = x.len() - 1;
    let mut ext = Vec::with_capacity(x.len() + 2 * pad);
    for i in (1..=pad).rev() {
        ext.push(2.0 * x[0] - x[i]);
    }
    ext.extend_from_slice(x);
    for i in 1..=pad {
        ext.push(2.0 * x[l] - x[l - i]);
    }
    let mut y = run(&ext);
    y.reverse();
    let mut z = run(&y);
    z.reverse();
    x.copy_from_slice(&z[pad..pad + x.len()]);
}

/// [`filtfilt`] over each run of present samples of every marker coordinate.
pub fn lowpass(t: &mut Trajectory, cutoff_hz: f64) -> Result<()> {
    let fs = t.rate_hz;
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < fs / 2.0) {
        return Err(bad("lowpass_hz", format!("{cutoff_hz} Hz: the cutoff must be above 0 and below half the rate ({} Hz)", fs / 2.0)));
    }
    let (m, n) = (t.markers(), t.frames());
    for k in 0..m {
        for a in 0..3 {
            let mut f = 0;
            while f < n {
                if !t.data[(f * m + k) * 3 + a].is_finite() {
                    f += 1;
                    continue;
                }
                let s = f;
                while f < n && t.data[(f * m + k) * 3 + a].is_finite() {
                    f += 1;
                }
                let mut seg: Vec<f64> = (s..f).map(|g| t.data[(g * m + k) * 3 + a]).collect();
                filtfilt(&mut seg, fs, cutoff_hz);
                for (i, g) in (s..f).enumerate() {
                    t.data[(g * m + k) * 3 + a] = seg[i];
                }
            }
        }
    }
    Ok(())
}

/// Resamples to `rate_out` with output frame j at file time `j / rate_out / time_scale`… i.e. playback
/// time scaled by `time_scale`. Catmull-Rom cubic between present samples, linear at the ends of a run,
/// missing when either neighbour is missing.
pub fn resample(t: &Trajectory, rate_out: f64, time_scale: f64) -> Trajectory {
    let (m, n) = (t.markers(), t.frames());
    let duration = (n - 1) as f64 / t.rate_hz * time_scale;
    let nout = (duration * rate_out + 1e-9).floor() as usize + 1;
    let mut data = vec![f64::NAN; nout * m * 3];
    for j in 0..nout {
        let u = j as f64 / rate_out / time_scale * t.rate_hz;
        let i = (u.floor() as usize).min(n - 1);
        let s = u - i as f64;
        for k in 0..m {
            let p1 = pt(&t.data, m, i, k);
            let p = if s < 1e-12 || i + 1 >= n {
                p1
            } else {
                let p2 = pt(&t.data, m, i + 1, k);
                let p0 = if i >= 1 { pt(&t.data, m, i - 1, k) } else { DVec3::NAN };
                let p3 = if i + 2 < n { pt(&t.data, m, i + 2, k) } else { DVec3::NAN };
                if !(present(p1) && present(p2)) {
                    DVec3::NAN
                } else if present(p0) && present(p3) {
                    let (s2, s3) = (s * s, s * s * s);
                    (p1 * 2.0 + (p2 - p0) * s + (p0 * 2.0 - p1 * 5.0 + p2 * 4.0 - p3) * s2 + (p1 * 3.0 - p0 - p2 * 3.0 + p3) * s3) * 0.5
                } else {
                    p1.lerp(p2, s)
                }
            };
            set(&mut data, m, j, k, p);
        }
    }
    Trajectory { names: t.names.clone(), rate_hz: rate_out, units: t.units, data, warnings: Vec::new() }
}

/// Epidermal nodes the model can move, below the nose tip (MediaPipe vertex 1): those displaced more than
/// 3 mm after 0.4 s of every control at full command, plus the mandible (jaw weight > 0.05). Markers
/// elsewhere (brows, eyes, forehead) are not tracked by default: the model has no muscle for them.
pub fn mobile_region(model: &Model) -> Vec<bool> {
    let ns = model.ns;
    let mut ws = model.workspace();
    let mut s = model.rest_state();
    let full = [1.0; crate::NC];
    let frames = (0.4 * model.config.integrator.frame_rate_hz).ceil() as usize;
    let mut ok = true;
    for _ in 0..frames {
        if model.step_frame(&mut ws, &mut s, &full, 0.0).is_err() {
            ok = false;
            break;
        }
    }
    let nose_y = model.rest.get(1).map_or(f64::INFINITY, |p| p.y);
    (0..ns).map(|v| model.rest[v].y < nose_y && (model.jaw.weight.get(v).is_some_and(|w| *w > 0.05) || (ok && s.x[v].distance(model.rest[v]) > 3e-3))).collect()
}

fn nearest_node(model: &Model, p: DVec3) -> (u32, f64) {
    let mut best = (0u32, f64::INFINITY);
    for v in 0..model.ns {
        let d = model.rest[v].distance_squared(p);
        if d < best.1 {
            best = (v as u32, d);
        }
    }
    (best.0, best.1.sqrt())
}

/// Applies the registration: `D R p + t`.
fn apply(r: DMat3, d: DVec3, t: DVec3, p: DVec3) -> DVec3 {
    d * (r * p) + t
}

/// Fits `q ≈ D R p + t` (D diagonal) by alternating: per-axis scale and offset given R; R by Kabsch
/// between p and D⁻¹(q − t).
fn fit_similarity(p: &[DVec3], q: &[DVec3], r0: DMat3, d0: DVec3) -> (DMat3, DVec3, DVec3) {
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
            // Per-axis scale bounded to ±40 % of the mean so that a flat marker cloud cannot collapse an axis.
            dd[a] = if sxx > 1e-12 { sxy / sxx } else { 1.0 };
            tt[a] = my - dd[a] * mx;
        }
        let mean = (dd[0] + dd[1] + dd[2]) / 3.0;
        for a in 0..3 {
            dd[a] = dd[a].clamp(0.6 * mean, 1.4 * mean);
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

/// Runs the preparation on a recording for a model.
pub fn prepare(t0: &Trajectory, model: &Model, o: &PrepareOptions) -> Result<Prepared> {
    t0.validate()?;
    let mut warnings = t0.warnings.clone();
    let mut steps = Vec::new();
    let find = |name: &str, what: &str| -> Result<usize> {
        t0.names.iter().position(|n| n == name).ok_or_else(|| bad(what, format!("no marker named `{name}` (the file has {})", list(&t0.names))))
    };
    if !(o.amplitude.is_finite() && (0.0..=5.0).contains(&o.amplitude)) {
        return Err(bad("amplitude", format!("{}: must be between 0 and 5", o.amplitude)));
    }
    if !(o.time_scale.is_finite() && (0.1..=10.0).contains(&o.time_scale)) {
        return Err(bad("time_scale", format!("{}: must be between 0.1 and 10", o.time_scale)));
    }
    if o.fill_gaps > 1000 {
        return Err(bad("fill_gaps", format!("{} frames: at most 1000", o.fill_gaps)));
    }
    let rate_out = o.rate_hz.unwrap_or(model.config.integrator.frame_rate_hz);
    if !(rate_out.is_finite() && rate_out > 0.0 && rate_out <= 2000.0) {
        return Err(bad("rate_hz", format!("{rate_out}: must be a positive rate up to 2000 Hz")));
    }
    // Crop.
    let n0 = t0.frames();
    let m = t0.markers();
    let (first, last) = match o.frame_range {
        Some([a, b]) => {
            if a > b || b >= n0 {
                return Err(bad("frame_range", format!("[{a}, {b}] is not within the recording's frames 0 … {}", n0 - 1)));
            }
            (a, b)
        }
        None => (0, n0 - 1),
    };
    let mut t = Trajectory { names: t0.names.clone(), rate_hz: t0.rate_hz, units: o.units.unwrap_or(t0.units), data: t0.data[first * 3 * m..(last + 1) * 3 * m].to_vec(), warnings: Vec::new() };
    if o.frame_range.is_some() {
        steps.push(format!("frames {first} … {last} of {n0}"));
    }
    let n = t.frames();
    if n < 2 {
        return Err(bad("frame_range", "at least 2 frames are needed"));
    }
    // Metres.
    let unit = t.units.to_metres();
    for v in t.data.iter_mut() {
        *v *= unit;
    }
    let rf = o.reference_frame;
    if rf >= n {
        return Err(bad("reference_frame", format!("{rf} is past the last frame ({})", n - 1)));
    }
    // Gaps.
    let mut gaps = find_gaps(&t);
    for g in gaps.iter_mut() {
        g.first += first;
    }
    if o.fill_gaps > 0 {
        let mut local: Vec<Gap> = gaps.iter().map(|g| Gap { first: g.first - first, ..g.clone() }).collect();
        let k = fill_gaps(&mut t, &mut local, o.fill_gaps);
        for (g, l) in gaps.iter_mut().zip(&local) {
            g.filled = l.filled;
        }
        steps.push(format!("filled {k} gaps of ≤ {} frames", o.fill_gaps));
    }
    // Head-motion correction.
    let mut head_residual_mm = Vec::new();
    let head: Vec<usize> = o.head.iter().map(|h| find(h, "head")).collect::<Result<_>>()?;
    if !head.is_empty() {
        let (res, lost) = remove_head_motion(&mut t, &head, rf)?;
        head_residual_mm = res;
        if lost > 0 {
            warnings.push(format!("{lost} frames have fewer than 3 head markers: marked missing"));
        }
        steps.push(format!("head motion removed (rigid fit of {} to frame {rf})", o.head.join(", ")));
    }
    // Anatomical frame.
    if !o.anatomical.is_empty() {
        if o.anatomical.len() != 3 {
            return Err(bad("anatomical", "give three markers: origin, protrusion point, lateral point"));
        }
        let ids: Vec<usize> = o.anatomical.iter().map(|h| find(h, "anatomical")).collect::<Result<_>>()?;
        let [po, pp, pl] = [0, 1, 2].map(|i| pt(&t.data, m, rf, ids[i]));
        if ![po, pp, pl].iter().all(|p| present(*p)) {
            return Err(bad("anatomical", format!("an anatomical marker is missing in frame {rf}")));
        }
        let z = (pp - po).normalize_or_zero();
        let x = (pl - po - z * (pl - po).dot(z)).normalize_or_zero();
        if z == DVec3::ZERO || x == DVec3::ZERO {
            return Err(bad("anatomical", "the three anatomical markers are collinear"));
        }
        let y = z.cross(x);
        let r = DMat3::from_cols(x, y, z).transpose();
        for f in 0..n {
            for k in 0..m {
                let p = pt(&t.data, m, f, k);
                if present(p) {
                    set(&mut t.data, m, f, k, r * (p - po));
                }
            }
        }
        steps.push(format!("anatomical frame: origin {}, protrusion {}, lateral {}", o.anatomical[0], o.anatomical[1], o.anatomical[2]));
    }
    // Amplitude about the reference (rest) frame.
    if o.amplitude != 1.0 {
        for f in 0..n {
            for k in 0..m {
                let (p, r) = (pt(&t.data, m, f, k), pt(&t.data, m, rf, k));
                if present(p) && present(r) {
                    set(&mut t.data, m, f, k, r + (p - r) * o.amplitude);
                }
            }
        }
        steps.push(format!("motion amplitude × {}", o.amplitude));
    }
    if let Some(fc) = o.lowpass_hz {
        lowpass(&mut t, fc)?;
        steps.push(format!("zero-phase low-pass at {fc} Hz (Butterworth, 2nd order each way)"));
    }
    // Rest pose (for registration and the rest offset) before resampling.
    let rest: Vec<DVec3> = (0..m).map(|k| pt(&t.data, m, rf, k)).collect();
    let rs = if (t.rate_hz - rate_out).abs() > 1e-9 || o.time_scale != 1.0 {
        steps.push(format!("resampled {} Hz → {rate_out} Hz{}", t.rate_hz, if o.time_scale != 1.0 { format!(", time × {}", o.time_scale) } else { String::new() }));
        resample(&t, rate_out, o.time_scale)
    } else {
        t // moved, not copied: a 10-minute recording is 35 MB
    };
    let nout = rs.frames();

    // Registration.
    let held: Vec<usize> = o.held_out.iter().map(|h| find(h, "held_out")).collect::<Result<_>>()?;
    let mut chosen: Vec<(usize, u32)> = Vec::new();
    for (name, node) in &o.correspondences {
        let k = find(name, "correspondences")?;
        if *node as usize >= model.ns {
            return Err(bad("correspondences", format!("node {node} for `{name}` is not an epidermal node (0 … {})", model.ns - 1)));
        }
        chosen.push((k, *node));
    }
    let usable: Vec<usize> = (0..m).filter(|&k| present(rest[k])).collect();
    let region = mobile_region(model);
    if usable.len() < 3 {
        return Err(bad("reference_frame", format!("only {} markers are present in the reference frame {rf}; at least 3 are needed to register", usable.len())));
    }
    let anchors: Vec<(usize, u32)> = if chosen.is_empty() && o.name_hints { usable.iter().filter_map(|&k| hint_node(&t0.names[k]).map(|v| (k, v))).collect() } else { Vec::new() };
    let anchored = anchors.len() >= 4 && o.registration == Registration::LeastSquares;
    if anchored {
        steps.push(format!("registration anchored on {}", anchors.iter().map(|(k, v)| format!("{} → {v}", t0.names[*k])).collect::<Vec<_>>().join(", ")));
    }
    let fixed: Vec<(usize, u32)> = if anchored { chosen.iter().chain(&anchors).copied().collect() } else { chosen.clone() };
    let (r, d, tr, method) = match &o.registration {
        Registration::TwoMarker { a, node_a, b, node_b } => {
            let (ka, kb) = (find(a, "registration.a")?, find(b, "registration.b")?);
            for nd in [node_a, node_b] {
                if *nd as usize >= model.ns {
                    return Err(bad("registration", format!("node {nd} is not an epidermal node")));
                }
            }
            let (pa, pb) = (rest[ka], rest[kb]);
            if !(present(pa) && present(pb)) {
                return Err(bad("registration", format!("`{a}` or `{b}` is missing in the reference frame")));
            }
            let (qa, qb) = (model.rest[*node_a as usize], model.rest[*node_b as usize]);
            let (dp, dq) = (pb - pa, qb - qa);
            let mut s = [f64::NAN; 3];
            for i in 0..3 {
                if dp[i].abs() > 0.005 && dq[i].abs() > 0.005 {
                    s[i] = dq[i] / dp[i];
                }
            }
            let good: Vec<f64> = s.iter().copied().filter(|v| v.is_finite() && *v > 0.0).collect();
            if good.is_empty() {
                return Err(bad("registration", format!("`{a}` and `{b}` are less than 5 mm apart on every axis (or on opposite sides from their nodes): they cannot set a scale")));
            }
            let mean = good.iter().sum::<f64>() / good.len() as f64;
            let d = DVec3::from_array(s.map(|v| if v.is_finite() && v > 0.0 { v } else { mean }));
            let tr = qa - d * pa;
            (DMat3::IDENTITY, d, tr, "two-marker")
        }
        Registration::LeastSquares => {
            // Recording axes = model axes (Y up, X lateral, +Z toward the viewer) and a talker about the
            // model's size. Starts: x centred on the midline, the front-most marker 0 … 30 mm behind the
            // face's front, the cloud's vertical centre anywhere on the face in 10 mm steps; each start is
            // refined by nearest-node least squares and the one with the smallest RMS kept.
            let (lo, hi) = bbox(usable.iter().map(|&k| rest[k]));
            let (flo, fhi) = bbox((0..model.ns).map(|v| model.rest[v]));
            let chosen: Vec<(usize, u32)> = if anchored { anchors.clone() } else { chosen.clone() };
            let fit_set: Vec<usize> = if chosen.len() >= 3 { chosen.iter().map(|c| c.0).collect() } else { usable.clone() };
            let icp = |fit_set: &[usize], mut r: DMat3, mut d: DVec3, mut tr: DVec3, iters: usize| {
                let p: Vec<DVec3> = fit_set.iter().map(|&k| rest[k]).collect();
                for _ in 0..iters {
                    let q: Vec<DVec3> = fit_set
                        .iter()
                        .map(|&k| match chosen.iter().find(|c| c.0 == k) {
                            Some(c) => model.rest[c.1 as usize],
                            None => model.rest[nearest_node(model, apply(r, d, tr, rest[k])).0 as usize],
                        })
                        .collect();
                    (r, d, tr) = fit_similarity(&p, &q, r, d);
                }
                let e = p.iter().map(|x| nearest_node(model, apply(r, d, tr, *x)).1.powi(2)).sum::<f64>();
                (r, d, tr, e)
            };
            let mut best = (DMat3::IDENTITY, DVec3::ONE, DVec3::ZERO, f64::INFINITY);
            let cy = (lo.y + hi.y) * 0.5;
            let mut y = flo.y;
            while y <= fhi.y + 1e-9 {
                for dz in [0.0, -0.01, -0.02, -0.03] {
                    let t0 = DVec3::new(-(lo.x + hi.x) * 0.5, y - cy, fhi.z + dz - hi.z);
                    let c = icp(&fit_set, DMat3::IDENTITY, DVec3::ONE, t0, if chosen.len() >= 3 { 1 } else { 4 });
                    if c.3 < best.3 {
                        best = c;
                    }
                }
                y += 0.01;
            }
            let (mut r, mut d, mut tr, _) = icp(&fit_set, best.0, best.1, best.2, 12);
            // Then the markers on the moving skin alone: the mouth and chin matter more than the brows,
            // and talkers' proportions differ between the upper and lower face.
            if chosen.len() < 3 {
                let lower: Vec<usize> = fit_set.iter().copied().filter(|&k| region[nearest_node(model, apply(r, d, tr, rest[k])).0 as usize]).collect();
                if lower.len() >= 4 {
                    (r, d, tr, _) = icp(&lower, r, d, tr, 12);
                }
            }
            (r, d, tr, "least-squares")
        }
    };
    // Correspondences and roles.
    let mut correspondences = Vec::new();
    let mut sq = Vec::new();
    for k in 0..m {
        let reg = apply(r, d, tr, rest[k]);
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
            if chosen.iter().any(|c| c.0 == k) { Role::Tracked } else { Role::Unused }
        } else if region[node as usize] && (fixed.iter().any(|c| c.0 == k) || (dist.is_finite() && dist < 0.01)) {
            Role::Tracked
        } else {
            Role::Unused
        };
        if role == Role::Tracked && dist.is_finite() {
            sq.push(dist * dist);
        }
        correspondences.push(Correspondence { marker: k, name: t0.names[k].clone(), node, distance_mm: dist * 1e3, role });
    }
    if !correspondences.iter().any(|c| c.role == Role::Tracked) {
        return Err(bad("correspondences", "no marker lies within 10 mm of the model's moving skin after registration: choose correspondences by hand"));
    }
    let rms_mm = if sq.is_empty() { f64::NAN } else { (sq.iter().sum::<f64>() / sq.len() as f64).sqrt() * 1e3 };
    let q = DQuat::from_mat3(&r);
    steps.push(format!("registered ({method}): scale {:.3} {:.3} {:.3}, RMS {:.2} mm", d.x, d.y, d.z, rms_mm));
    // Targets.
    let lin = |p: DVec3| d * (r * p);
    let mut data = vec![f64::NAN; nout * m * 3];
    for f in 0..nout {
        for c in &correspondences {
            let k = c.marker;
            let p = pt(&rs.data, m, f, k);
            if !present(p) {
                continue;
            }
            let out = if c.role == Role::Tracked || c.role == Role::HeldOut {
                if !present(rest[k]) {
                    continue;
                }
                model.rest[c.node as usize] + lin(p - rest[k])
            } else {
                apply(r, d, tr, p)
            };
            set(&mut data, m, f, k, out);
        }
    }
    // Jaw angle.
    let jaw_ids: Vec<usize> = o.jaw.iter().map(|h| find(h, "jaw")).collect::<Result<_>>()?;
    let mut jaw = vec![0.0; nout];
    if !jaw_ids.is_empty() {
        let hinge = &model.jaw;
        let ax = hinge.axis;
        let mut lastgood = 0.0;
        for (f, jf) in jaw.iter_mut().enumerate() {
            let mut sum = 0.0;
            let mut cnt = 0;
            for &k in &jaw_ids {
                let p = pt(&rs.data, m, f, k);
                if !(present(p) && present(rest[k])) {
                    continue;
                }
                let (a0, a1) = (apply(r, d, tr, rest[k]) - hinge.point, apply(r, d, tr, p) - hinge.point);
                let (u, v) = (a0 - ax * a0.dot(ax), a1 - ax * a1.dot(ax));
                if u.length() < 1e-4 || v.length() < 1e-4 {
                    continue;
                }
                // Signed angle about the axis: positive as `Jaw::rotation` turns.
                sum += u.cross(v).dot(ax).atan2(u.dot(v));
                cnt += 1;
            }
            *jf = if cnt > 0 { sum / cnt as f64 } else { lastgood };
            lastgood = *jf;
        }
        let (lo, hi) = (hinge.range[0], hinge.range[1]);
        let clipped = jaw.iter().filter(|v| **v < lo || **v > hi).count();
        if clipped > 0 {
            warnings.push(format!("jaw angle outside the model's range [{:.1}°, {:.1}°] in {clipped} frames: clipped", lo.to_degrees(), hi.to_degrees()));
            for v in jaw.iter_mut() {
                *v = v.clamp(lo, hi);
            }
        }
        let max_step = hinge.max_speed / rate_out;
        let mut fast = 0;
        for f in 1..nout {
            let dlt = jaw[f] - jaw[f - 1];
            if dlt.abs() > max_step {
                fast += 1;
                jaw[f] = jaw[f - 1] + dlt.signum() * max_step;
            }
        }
        if fast > 0 {
            warnings.push(format!("jaw faster than {:.0}°/s in {fast} frames: slew-limited", hinge.max_speed.to_degrees()));
        }
        steps.push(format!("jaw angle from {}", o.jaw.join(", ")));
    }
    let jaw_deg = summary(&jaw.iter().map(|v| v.to_degrees()).collect::<Vec<_>>());
    Ok(Prepared {
        names: t0.names.clone(),
        rate_hz: rate_out,
        data,
        frames: nout,
        jaw,
        jaw_deg,
        head_residual: summary(&head_residual_mm),
        head_residual_mm,
        gaps,
        registration: RegistrationReport { method: method.into(), scale: d.to_array(), rotation: q.to_array(), translation: tr.to_array(), rms_mm },
        correspondences,
        steps,
        warnings,
    })
}

fn bbox(it: impl Iterator<Item = DVec3>) -> (DVec3, DVec3) {
    it.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p)))
}

fn list(names: &[String]) -> String {
    if names.len() <= 12 {
        names.join(", ")
    } else {
        format!("{}, … ({} markers)", names[..12].join(", "), names.len())
    }
}
