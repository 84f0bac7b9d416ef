//! From a recording to an inversion target: each stage in its own module, composed by [`prepare`].
//!
//! - [`gaps`]: runs of missing frames, reported and optionally filled;
//! - [`rigid`]: Kabsch and head-motion removal (and the anatomical frame);
//! - [`signal`]: zero-phase low-pass and resampling (shared with the EMG path);
//! - [`register`]: recording → model (two-marker or least squares);
//! - [`correspond`]: the moving region, nearest nodes, roles and targets;
//! - [`jaw`]: the jaw angle from jaw markers;
//! - [`auto`]: the setup found in the data (head, rest frame, axes, landmarks, jaw);
//! - [`adapt`]: the default face warped onto the talker;
//! - [`options`]: [`PrepareOptions`].
//!
//! The target handed to the inversion follows the paper (section IV.A): a corresponded marker's target
//! is its node's rest position plus the registered *displacement* of the marker from its rest frame, so
//! the model at rest matches the talker at rest exactly and only motion is fitted.

pub mod adapt;
pub mod auto;
pub mod correspond;
pub mod gaps;
pub mod head;
pub mod jaw;
pub mod options;
mod prepare;
pub mod register;
pub mod rigid;
pub mod signal;

pub use adapt::Adaptation;
pub use correspond::mobile_region;
pub(crate) use gaps::warn_masked;
pub use gaps::{fill_gaps, find_gaps, mask_glitches, mask_spikes, Gap, Glitch};
pub use options::PrepareOptions;
pub use prepare::prepare;
pub use register::{Registration, RegistrationReport, LANDMARK_HINTS};
pub use rigid::{kabsch, remove_head_motion};
pub use signal::{filtfilt, lowpass, resample};

use crate::error::{CoreError, Result};
use crate::io::Trajectory;
use crate::physics::model::{JawPose, Model};
use glam::{DQuat, DVec3};
use serde::Serialize;

/// A single-frame jump past this (m) is a tracking glitch, not motion.
pub const GLITCH_M: f64 = 0.02;
/// A sample this far (m) from its marker's running median over ±30 ms, plus 10 × the marker's median
/// deviation, is a tracking spike ([`mask_spikes`]): the four AnimFace takes' largest deviation is
/// 2.5 mm (a blink), a two-frame reflection on a head marker is enough to turn the whole face.
pub const SPIKE_M: f64 = 0.006;
/// A recording whose markers all stay within this (m) of the rest frame does not move.
pub const STILL_M: f64 = 1e-5;

pub(crate) fn bad(name: &str, reason: impl Into<String>) -> CoreError {
    CoreError::arg(name, reason)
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

/// What the preparation chose and where from (`data`, `options`, `none`): a user reads it and
/// corrects any of it with the options of the same name.
#[derive(Debug, Clone, Serialize)]
pub struct Setup {
    /// Head markers.
    pub head: Vec<String>,
    /// Where they came from.
    pub head_from: &'static str,
    /// Found in the data: the largest pairwise distance spread within the set (mm).
    pub head_rigidity_mm: Option<f64>,
    /// Found in the data: the rule that chose them — `rigid body` (markers whose distances vary
    /// within their own noise: a headband, glasses) or `least residual motion` (the skin set relative
    /// to which the rest of the face moves least).
    pub head_rule: Option<&'static str>,
    /// The rest frame (0-based, in the kept frames).
    pub rest_frame: usize,
    /// Where it came from.
    pub rest_from: &'static str,
    /// Jaw markers.
    pub jaw: Vec<String>,
    /// Where they came from: `data` (found), `options` (chosen; `[]` keeps the jaw at rest) or `none`
    /// (none found in the data: the inversion then solves the jaw, `InversionOptions::solve_jaw`).
    pub jaw_from: &'static str,
    /// The face's axes found in the data (absent with an anatomical frame).
    pub axes: Option<auto::FaceAxes>,
    /// The landmarks that anchored the registration: marker → node.
    pub landmarks: Vec<(String, u32)>,
    /// `data`, `marker names` or `none`.
    pub landmarks_from: &'static str,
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

pub(crate) fn summary(v: &[f64]) -> Summary {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return Summary::default();
    }
    s.sort_by(f64::total_cmp);
    let q = |p: f64| crate::math::metrics::quantile(&s, p);
    Summary { min: s[0], median: q(0.5), p95: q(0.95), max: s[s.len() - 1] }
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
    /// Jaw pose per output frame (angle rad, protrusion and lateral shift m), zeros when no jaw markers.
    #[serde(skip)]
    pub jaw: Vec<JawPose>,
    /// Jaw angle summary (degrees): min / median / p95 / max.
    pub jaw_deg: Summary,
    /// The jaw's degrees of freedom used: 3 (rotation and translation fitted to the jaw markers) or 1.
    pub jaw_dof: u8,
    /// Jaw protrusion summary (mm); zeros with 1 DOF.
    pub jaw_protrusion_mm: Summary,
    /// Jaw lateral shift summary (mm).
    pub jaw_lateral_mm: Summary,
    /// How far the jaw markers lie from where the fitted pose puts them (mm per frame, summary): what a
    /// rigid mandible (with the model's degrees of freedom) does not explain.
    pub jaw_residual_mm: Summary,
    /// The head's own motion per output frame, in the model's frame: the rigid motion (unit quaternion
    /// x y z w, then a translation in m) that takes the face from its place in the reference frame to
    /// where the head was — what a stimulus re-applies. Empty without head-motion correction (or with an
    /// anatomical frame); a frame whose head fit failed keeps the last pose.
    #[serde(skip)]
    pub head_pose: Vec<[f64; 7]>,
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
    /// What was chosen for the recording (from the data or the options), so a user can correct it.
    pub setup: Setup,
    /// The adaptation to the talker, when asked for.
    pub adapt: Option<Adaptation>,
    /// How the targets' displacements were scaled along each model axis (model metres per talker metre):
    /// the registration's per-axis scale on the default face, 1 on the adapted face (motion unscaled).
    /// Dividing a target-space difference by it gives the talker's millimetres (the evaluation does).
    pub target_scale: [f64; 3],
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
        v["head_residual_mm_per_frame"] = self
            .head_residual_mm
            .iter()
            .map(|x| if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null })
            .collect();
        v
    }

    /// Frame `f`'s targets as points.
    pub fn frame(&self, f: usize) -> Vec<DVec3> {
        let m = self.names.len();
        points(&self.data[f * 3 * m..(f + 1) * 3 * m])
    }

    /// Takes the points out as per-frame positions (the same as [`Prepared::frame`] of every frame),
    /// handing the flat buffer back to the allocator as it is read — from its end, a tenth at a time — so
    /// that the two copies never coexist whole (a 10-minute recording is 35 MB; in wasm, memory once
    /// grown is never returned, so the preparation's peak is what a page keeps).
    pub fn take_frames(&mut self) -> Vec<Vec<DVec3>> {
        let m3 = 3 * self.names.len();
        let mut data = std::mem::take(&mut self.data);
        let frames = data.len().checked_div(m3).unwrap_or(0);
        let chunk = (frames / 10).max(1);
        let mut out = Vec::with_capacity(frames);
        for f in (0..frames).rev() {
            out.push(points(&data[f * m3..(f + 1) * m3]));
            data.truncate(f * m3);
            if f % chunk == 0 {
                data.shrink_to_fit();
            }
        }
        out.reverse();
        out
    }
}

/// Flat x, y, z triples as points.
fn points(xyz: &[f64]) -> Vec<DVec3> {
    xyz.chunks(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect()
}

/// Each frame's head pose in the model's frame from the four points riding with the head (`refs`: where
/// they are in the reference frame, lab units) mapped by the registration: the rigid fit from their
/// reference places to their places in the frame (the best rigid one when the registration scales).
fn head_poses(h: &Trajectory, refs: &[DVec3; 4], sim: &register::Similarity) -> Vec<[f64; 7]> {
    let a: Vec<DVec3> = refs.iter().map(|p| sim.apply(*p)).collect();
    let mut last = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    (0..h.frames())
        .map(|f| {
            let b: Vec<DVec3> = (0..4).map(|k| sim.apply(pt(&h.data, 4, f, k))).collect();
            if b.iter().all(|p| p.is_finite()) {
                if let Some((r, t)) = kabsch(&a, &b, &[1.0; 4]) {
                    let q = DQuat::from_mat3(&r).normalize();
                    last = [q.x, q.y, q.z, q.w, t.x, t.y, t.z];
                }
            }
            last
        })
        .collect()
}

pub(crate) fn pt(data: &[f64], m: usize, f: usize, k: usize) -> DVec3 {
    let i = (f * m + k) * 3;
    DVec3::new(data[i], data[i + 1], data[i + 2])
}
pub(crate) fn set(data: &mut [f64], m: usize, f: usize, k: usize, p: DVec3) {
    let i = (f * m + k) * 3;
    data[i] = p.x;
    data[i + 1] = p.y;
    data[i + 2] = p.z;
}
pub(crate) fn present(p: DVec3) -> bool {
    p.is_finite()
}

fn list(names: &[String]) -> String {
    if names.len() <= 12 {
        names.join(", ")
    } else {
        format!("{}, … ({} markers)", names[..12].join(", "), names.len())
    }
}

/// The options' bounds; returns the output rate.
fn check(model: &Model, o: &PrepareOptions) -> Result<f64> {
    o.validate()?;
    let rate_out = o.rate_hz.unwrap_or(model.config.integrator.frame_rate_hz);
    if !(rate_out.is_finite() && rate_out > 0.0 && rate_out <= 2000.0) {
        return Err(bad("rate_hz", format!("{rate_out}: must be a positive rate up to 2000 Hz")));
    }
    Ok(rate_out)
}

/// The frame range of `t0` in metres; returns it and the first frame kept.
fn crop(t0: &Trajectory, o: &PrepareOptions, steps: &mut Vec<String>) -> Result<(Trajectory, usize)> {
    let (n0, m) = (t0.frames(), t0.markers());
    let (first, last) = match o.frame_range {
        Some([a, b]) => {
            if a > b || b >= n0 {
                return Err(bad(
                    "frame_range",
                    format!("[{a}, {b}] is not within the recording's frames 0 … {}", n0 - 1),
                ));
            }
            (a, b)
        }
        None => (0, n0 - 1),
    };
    let mut t = Trajectory {
        names: t0.names.clone(),
        rate_hz: t0.rate_hz,
        units: o.units.unwrap_or(t0.units),
        data: t0.data[first * 3 * m..(last + 1) * 3 * m].to_vec(),
        warnings: Vec::new(),
        not_markers: Vec::new(),
    };
    if o.frame_range.is_some() {
        steps.push(format!("frames {first} … {last} of {n0}"));
    }
    if t.frames() < 2 {
        return Err(bad("frame_range", "at least 2 frames are needed"));
    }
    let unit = t.units.to_metres();
    for v in t.data.iter_mut() {
        *v *= unit;
    }
    Ok((t, first))
}

/// Gaps of the cropped recording in file frames, filled up to `o.fill_gaps` frames.
fn gaps_stage(t: &mut Trajectory, first: usize, o: &PrepareOptions, steps: &mut Vec<String>) -> Vec<Gap> {
    let mut gaps = find_gaps(t);
    if o.fill_gaps > 0 {
        let k = fill_gaps(t, &mut gaps, o.fill_gaps);
        steps.push(format!("filled {k} gaps of ≤ {} frames", o.fill_gaps));
    }
    for g in gaps.iter_mut() {
        g.first += first;
    }
    gaps
}

/// The frames the data-driven setup may look at: the whole recording, or (with `o.fit_until_s`) a copy
/// of its first part, so that a test part chooses nothing (its frame indices are the recording's).
fn fitting_part<'a>(t: &'a Trajectory, o: &PrepareOptions) -> std::borrow::Cow<'a, Trajectory> {
    let n = t.frames();
    let keep = o.fit_until_s.map_or(n, |s| ((s * t.rate_hz + 1e-9).floor() as usize + 1).clamp(2, n));
    if keep >= n {
        return std::borrow::Cow::Borrowed(t);
    }
    let m = t.markers();
    std::borrow::Cow::Owned(Trajectory {
        names: t.names.clone(),
        rate_hz: t.rate_hz,
        units: t.units,
        data: t.data[..keep * m * 3].to_vec(),
        warnings: Vec::new(),
        not_markers: Vec::new(),
    })
}

/// Motion about frame `rf` scaled by `amplitude`.
fn scale_motion(t: &mut Trajectory, rf: usize, amplitude: f64) {
    let (m, n) = (t.markers(), t.frames());
    for f in 0..n {
        for k in 0..m {
            let (p, r) = (pt(&t.data, m, f, k), pt(&t.data, m, rf, k));
            if present(p) && present(r) {
                set(&mut t.data, m, f, k, r + (p - r) * amplitude);
            }
        }
    }
}
