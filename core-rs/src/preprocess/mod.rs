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
pub mod jaw;
pub mod options;
pub mod register;
pub mod rigid;
pub mod signal;

pub use adapt::Adaptation;
pub use correspond::mobile_region;
pub use gaps::{fill_gaps, find_gaps, mask_glitches, Gap, Glitch};
pub use options::PrepareOptions;
pub use register::{Registration, RegistrationReport, LANDMARK_HINTS};
pub use rigid::{kabsch, remove_head_motion};
pub use signal::{filtfilt, lowpass, resample};

use crate::error::{CoreError, Result};
use crate::io::Trajectory;
use crate::physics::model::{JawPose, Model};
use glam::{DMat3, DQuat, DVec3};
use serde::Serialize;

/// A single-frame jump past this (m) is a tracking glitch, not motion.
pub const GLITCH_M: f64 = 0.02;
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
        self.data[f * 3 * m..(f + 1) * 3 * m].chunks(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect()
    }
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

/// Runs the preparation on a recording for a model: crop and units, gaps, head motion, anatomical frame,
/// amplitude, low-pass, resampling, registration, correspondences and roles, targets, jaw.
pub fn prepare(t0: &Trajectory, model: &Model, o: &PrepareOptions) -> Result<Prepared> {
    t0.validate()?;
    let mut warnings = t0.warnings.clone();
    let mut steps = Vec::new();
    let find = |name: &str, what: &str| -> Result<usize> {
        t0.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| bad(what, format!("no marker named `{name}` (the file has {})", list(&t0.names))))
    };
    let finds = |names: &[String], what: &str| -> Result<Vec<usize>> { names.iter().map(|h| find(h, what)).collect() };
    let rate_out = check(model, o)?;
    let (mut t, first) = crop(t0, o, &mut steps)?;
    let (n, m) = (t.frames(), t.markers());
    if let Some(rf) = o.reference_frame.filter(|rf| *rf >= n) {
        return Err(bad("reference_frame", format!("{rf} is past the last frame ({})", n - 1)));
    }
    // tracking glitches first, so that they become gaps (and can be filled) and never reach a fit
    let glitches = mask_glitches(&mut t, GLITCH_M, 1e3);
    if !glitches.is_empty() {
        let list: Vec<String> = glitches
            .iter()
            .take(8)
            .map(|g| format!("{} at frame {} ({:.0} mm)", g.marker, g.frame + first, g.jump_mm))
            .collect();
        warnings.push(format!(
            "{} single-frame jumps over {:.0} mm (tracking glitches) masked as missing: {}{}",
            glitches.len(),
            GLITCH_M * 1e3,
            list.join(", "),
            if glitches.len() > 8 { ", …" } else { "" }
        ));
    }
    let gaps = gaps_stage(&mut t, first, o, &mut steps);
    // the setup from the data: head, rest frame, axes, landmarks, jaw (names are never read)
    let fit = fitting_part(&t, o);
    let spread = auto::pair_spread(&fit);
    let f0 = o.reference_frame.unwrap_or_else(|| auto::fullest_frame(&fit));
    let frame0: Vec<DVec3> = (0..m).map(|k| pt(&t.data, m, f0, k)).collect();
    let present0: Vec<DVec3> = frame0.iter().copied().filter(|p| present(*p)).collect();
    let axes0 = if o.anatomical.is_empty() {
        auto::face_axes(&present0, auto::most_rigid_point(&spread, &frame0))
    } else {
        None
    };
    let face = |axes: &Option<auto::FaceAxes>, p: &[DVec3]| -> Vec<DVec3> {
        p.iter().map(|x| axes.map_or(*x, |a| a.r * (*x - a.origin))).collect()
    };
    // markers the user tracks or holds out are not the head, nor are the lips, corners and chin (the
    // landmarks of frame f0)
    let mut q0 = face(&axes0, &frame0);
    let marks0 = if axes0.is_some() { auto::landmarks(&q0, &spread) } else { auto::Landmarks::default() };
    let excluded: Vec<usize> = o
        .correspondences
        .iter()
        .map(|c| &c.0)
        .chain(&o.held_out)
        .filter_map(|n| t0.names.iter().position(|x| x == n))
        .chain(marks0.pairs().into_iter().filter(|p| p.1 != auto::NODE_NOSE_TIP).map(|p| p.0))
        .collect();
    let floor = marks0.nose_tip.map(|k| q0[k].y).or(marks0.upper_lip.map(|k| q0[k].y + 0.01));
    for &k in &excluded {
        q0[k] = DVec3::NAN;
    }
    let (head, head_from, head_rigidity_mm) = match &o.head {
        Some(h) => (finds(h, "head")?, if h.is_empty() { "none" } else { "options" }, None),
        None => match auto::head_set_upper(&fit, &spread, &q0, floor, f0) {
            Some(h) => (h.markers, "data", Some(h.rigidity_mm)),
            None => {
                warnings.push("no three markers of the upper face keep their distances within 3 mm: no head-motion correction (give --head if the head moved)".into());
                (Vec::new(), "none", None)
            }
        },
    };
    let mut head_residual_mm = Vec::new();
    // the head's own motion, kept to be re-applied to a stimulus: four points riding with the head
    // (its markers' centroid in frame f0, and 5 cm along each lab axis from it), put through the same
    // filtering and resampling as the markers (none with an anatomical frame)
    let mut head_track: Option<(Trajectory, [DVec3; 4])> = None;
    if !head.is_empty() {
        let (res, lost, poses) = rigid::remove_head_motion_with_poses(&mut t, &head, f0)?;
        head_residual_mm = res;
        let c = head.iter().map(|&k| pt(&t.data, m, f0, k)).sum::<DVec3>() / head.len() as f64;
        let refs = [c, c + DVec3::X * 0.05, c + DVec3::Y * 0.05, c + DVec3::Z * 0.05];
        if o.anatomical.is_empty() && c.is_finite() {
            let data = poses
                .iter()
                .flat_map(|p| {
                    refs.iter().flat_map(move |r| match p {
                        // where the point was in this frame: the inverse of the fit to the reference
                        Some((rot, tr)) => (rot.transpose() * (*r - *tr)).to_array(),
                        None => [f64::NAN; 3],
                    })
                })
                .collect();
            head_track = Some((
                Trajectory {
                    names: (0..4).map(|k| format!("head{k}")).collect(),
                    rate_hz: t.rate_hz,
                    units: t.units,
                    data,
                    warnings: Vec::new(),
                },
                refs,
            ));
        }
        if lost > 0 {
            warnings.push(format!("{lost} frames have fewer than 3 head markers: marked missing"));
        }
        let names: Vec<&str> = head.iter().map(|&k| t0.names[k].as_str()).collect();
        steps.push(format!(
            "head motion removed (rigid fit of {} to frame {f0}{})",
            names.join(", "),
            head_rigidity_mm
                .map(|r| format!("; found in the data, pairwise distances within {r:.2} mm"))
                .unwrap_or_default()
        ));
    }
    let fit = fitting_part(&t, o);
    let rf = o.reference_frame.unwrap_or_else(|| {
        auto::rest_frame(&fit, marks0.chin.zip(axes0).map(|(c, a)| (c, a.r.transpose() * DVec3::Y)))
    });
    if o.reference_frame.is_none() {
        steps.push(format!("rest frame {rf}{} (the most neutral posture: of the frames closest to every marker's median position, the jaw most closed)", if first > 0 { format!(" (file frame {})", rf + first) } else { String::new() }));
    }
    if !o.anatomical.is_empty() {
        let ids = finds(&o.anatomical, "anatomical")?;
        let ids: [usize; 3] = ids
            .try_into()
            .map_err(|_| bad("anatomical", "give three markers: origin, protrusion point, lateral point"))?;
        rigid::anatomical_frame(&mut t, ids, rf)?;
        steps.push(format!(
            "anatomical frame: origin {}, protrusion {}, lateral {}",
            o.anatomical[0], o.anatomical[1], o.anatomical[2]
        ));
    }
    if o.amplitude != 1.0 {
        scale_motion(&mut t, rf, o.amplitude);
        steps.push(format!("motion amplitude × {}", o.amplitude));
    }
    if let Some(fc) = o.lowpass_hz {
        lowpass(&mut t, fc)?;
        if let Some((h, _)) = head_track.as_mut() {
            lowpass(h, fc)?;
        }
        steps.push(format!("zero-phase low-pass at {fc} Hz (Butterworth, 2nd order each way)"));
    }
    // the rest pose (for registration and the rest offset) before resampling
    let rest: Vec<DVec3> = (0..m).map(|k| pt(&t.data, m, rf, k)).collect();
    let fit = fitting_part(&t, o);
    let motion = auto::motion(&fit, &rest);
    // the face's axes and landmarks at rest, from the data
    let axes = if o.anatomical.is_empty() {
        auto::face_axes(
            &rest.iter().copied().filter(|p| present(*p)).collect::<Vec<_>>(),
            axes0.map(|a| a.origin + a.r.transpose() * DVec3::Y),
        )
        .or(axes0)
    } else {
        None
    };
    let q = face(&axes, &rest);
    let marks = if axes.is_some() { auto::landmarks(&q, &spread) } else { auto::Landmarks::default() };
    let auto_jaw: Vec<usize> = if o.jaw.is_none() {
        auto::jaw_set(&fit, &rest, axes.map_or(DMat3::IDENTITY, |a| a.r), &q, &spread, &motion, &marks)
            .into_iter()
            .filter(|k| !head.contains(k))
            .collect()
    } else {
        Vec::new()
    };
    let moved = (0..n)
        .flat_map(|f| (0..m).map(move |k| (f, k)))
        .map(|(f, k)| pt(&t.data, m, f, k).distance(rest[k]))
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max);
    if moved < STILL_M {
        warnings.push(format!("the recording does not move: no marker is more than {:.3} mm from its place in the rest frame {rf} (nothing for the inversion to follow)", moved * 1e3));
    }
    let rs = if (t.rate_hz - rate_out).abs() > 1e-9 || o.time_scale != 1.0 {
        steps.push(format!(
            "resampled {} Hz → {rate_out} Hz{}",
            t.rate_hz,
            if o.time_scale != 1.0 { format!(", time × {}", o.time_scale) } else { String::new() }
        ));
        if let Some((h, _)) = head_track.as_mut() {
            *h = resample(h, rate_out, o.time_scale);
        }
        resample(&t, rate_out, o.time_scale)
    } else {
        t // moved, not copied: a 10-minute recording is 35 MB
    };
    let nout = rs.frames();
    // registration
    let held = finds(&o.held_out, "held_out")?;
    let mut chosen: Vec<(usize, u32)> = Vec::new();
    for (name, node) in &o.correspondences {
        let k = find(name, "correspondences")?;
        if *node as usize >= model.ns {
            return Err(bad(
                "correspondences",
                format!("node {node} for `{name}` is not an epidermal node (0 … {})", model.ns - 1),
            ));
        }
        chosen.push((k, *node));
    }
    let usable: Vec<usize> = (0..m).filter(|&k| present(rest[k])).collect();
    let region = mobile_region(model);
    if usable.len() < 3 {
        return Err(bad(
            "reference_frame",
            format!(
                "only {} markers are present in the reference frame {rf}; at least 3 are needed to register",
                usable.len()
            ),
        ));
    }
    let mut anchors: Vec<(usize, u32)> = if chosen.is_empty() { marks.pairs() } else { Vec::new() };
    let mut anchored_by = "the data";
    if anchors.len() < 3 && chosen.is_empty() && o.name_hints {
        let hinted: Vec<(usize, u32)> =
            usable.iter().filter_map(|&k| register::hint_node(&t0.names[k]).map(|v| (k, v))).collect();
        if hinted.len() >= 4 {
            (anchors, anchored_by) = (hinted, "marker names");
        }
    }
    let anchored =
        anchors.len() >= if anchored_by == "the data" { 3 } else { 4 } && o.registration == Registration::LeastSquares;
    if anchored {
        steps.push(format!(
            "registration anchored on landmarks found by {anchored_by}: {}",
            anchors.iter().map(|(k, v)| format!("{} → {v}", t0.names[*k])).collect::<Vec<_>>().join(", ")
        ));
    }
    let fixed: Vec<(usize, u32)> =
        if anchored { chosen.iter().chain(&anchors).copied().collect() } else { chosen.clone() };
    let (sim, method) = match &o.registration {
        Registration::TwoMarker { a, node_a, b, node_b } => {
            let (ka, kb) = (find(a, "registration.a")?, find(b, "registration.b")?);
            (register::two_marker(model, &rest, (a, ka, *node_a), (b, kb, *node_b))?, "two-marker")
        }
        Registration::LeastSquares => {
            // fitted in the face's axes (model axes up to a small rotation), then composed
            let rot = axes.map_or(DMat3::IDENTITY, |a| a.r);
            let rest_rot: Vec<DVec3> = rest.iter().map(|p| rot * *p).collect();
            let s = register::least_squares(
                model,
                &rest_rot,
                &usable,
                if anchored { &anchors } else { &chosen },
                anchored,
                &region,
            );
            (register::Similarity { r: s.r * rot, d: s.d, t: s.t }, "least-squares")
        }
    };
    // correspondences, roles, targets
    let (mut correspondences, rms_mm) =
        correspond::assign(model, &t0.names, &rest, &sim, &region, &head, &held, &chosen, &fixed);
    if !correspondences.iter().any(|c| c.role == Role::Tracked) {
        // not an error: the recording is prepared and the user assigns nodes by hand
        warnings.push("no marker lies within 10 mm of the model's moving skin after registration, so none is tracked yet: give correspondences by hand (in the app: pick a marker, then click the face; in the CLI: --track MARKER:NODE)".into());
    }
    let fit = if rms_mm.is_finite() { format!("RMS {rms_mm:.2} mm") } else { "no marker corresponded".into() };
    steps.push(format!("registered ({method}): scale {:.3} {:.3} {:.3}, {fit}", sim.d.x, sim.d.y, sim.d.z));
    let adapted =
        if o.adapt { Some(adapt::adaptation(model, &rest, &mut correspondences, o.adapt_smoothing_m)?) } else { None };
    let (data, hinge, jaw_sim) = match &adapted {
        None => (correspond::targets(model, &rs.data, nout, m, &rest, &sim, &correspondences), model.jaw.clone(), sim),
        Some((a, rigid, hinge)) => {
            let held = a.held_out_rest_residual_mm.map(|x| format!(", held-out markers {x:.2} mm")).unwrap_or_default();
            steps.push(format!("model adapted to the talker: warped onto {} markers at rest (registered rigidly, motion unscaled): tracked markers {:.2} mm from their nodes{held}", a.config.landmarks.len(), a.rest_residual_mm));
            (correspond::absolute_targets(&rs.data, nout, m, rigid), hinge.clone(), *rigid)
        }
    };
    let (jaw_ids, jaw_from) = match &o.jaw {
        // none chosen (`[]`): the jaw kept at rest, as asked ("options"); none found: "none"
        Some(j) => (finds(j, "jaw")?, "options"),
        None => {
            let from = if auto_jaw.is_empty() { "none" } else { "data" };
            (auto_jaw, from)
        }
    };
    let (jaw, jaw_dof, jaw_res) = if jaw_ids.is_empty() {
        (vec![JawPose::default(); nout], 1, vec![0.0; nout])
    } else {
        let names: Vec<&str> = jaw_ids.iter().map(|&k| t0.names[k].as_str()).collect();
        let (poses, three, res) =
            jaw::poses(&hinge, &rs.data, nout, m, &jaw_ids, &rest, &jaw_sim, rate_out, o.jaw_dof == 3, &mut warnings);
        let dof = if three { 3 } else { 1 };
        let how = if dof == 3 {
            "rotation, protrusion and lateral shift fitted to them as a rigid mandible"
        } else if o.jaw_dof == 1 {
            "rotation only (jaw_dof 1)"
        } else {
            "rotation only: fewer than 3 jaw markers spread over 10 mm, a translation cannot be told from a rotation"
        };
        steps.push(format!(
            "jaw pose from {}{}: {how}",
            names.join(", "),
            if jaw_from == "data" { " (found in the data: below the lips, riding with the chin)" } else { "" }
        ));
        (poses, dof, res)
    };
    let jaw_deg = summary(&jaw.iter().map(|v| v.angle.to_degrees()).collect::<Vec<_>>());
    let jaw_protrusion_mm = summary(&jaw.iter().map(|v| v.protrusion * 1e3).collect::<Vec<_>>());
    let jaw_lateral_mm = summary(&jaw.iter().map(|v| v.lateral * 1e3).collect::<Vec<_>>());
    let jaw_residual_mm = summary(&jaw_res.iter().map(|v| v * 1e3).collect::<Vec<_>>());
    let head_pose = head_track.map(|(h, refs)| head_poses(&h, &refs, &jaw_sim)).unwrap_or_default();
    let q = DQuat::from_mat3(&sim.r);
    let target_scale = if adapted.is_some() { [1.0; 3] } else { sim.d.to_array() };
    Ok(Prepared {
        target_scale,
        names: t0.names.clone(),
        rate_hz: rate_out,
        data,
        frames: nout,
        jaw,
        jaw_deg,
        jaw_dof,
        jaw_protrusion_mm,
        jaw_lateral_mm,
        jaw_residual_mm,
        head_pose,
        head_residual: summary(&head_residual_mm),
        head_residual_mm,
        gaps,
        registration: RegistrationReport {
            method: method.into(),
            scale: sim.d.to_array(),
            rotation: q.to_array(),
            translation: sim.t.to_array(),
            rms_mm,
        },
        correspondences,
        setup: Setup {
            head: head.iter().map(|&k| t0.names[k].clone()).collect(),
            head_from,
            head_rigidity_mm,
            rest_frame: rf,
            rest_from: if o.reference_frame.is_some() { "options" } else { "data" },
            jaw: jaw_ids.iter().map(|&k| t0.names[k].clone()).collect(),
            jaw_from,
            axes,
            landmarks: anchors.iter().map(|(k, v)| (t0.names[*k].clone(), *v)).collect(),
            landmarks_from: if anchored { anchored_by } else { "none" },
        },
        adapt: adapted.map(|a| a.0),
        steps,
        warnings,
    })
}
