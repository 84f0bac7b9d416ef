//! `prepare`, as a list of named stages: the recording is cropped and cleaned, the head found and its
//! motion removed, the rest frame chosen and the signal conditioned, the face's axes, landmarks and jaw
//! markers found at rest, the recording resampled, registered to the model and corresponded, the targets
//! made (on the adapted face if asked), and the jaw's pose fitted. Each stage is a function of what the
//! stages before it left in a [`Work`]; `prepare` only composes them.

use super::auto::{self, FaceAxes, Landmarks};
use super::head;
use super::{
    adapt, bad, check, correspond, crop, fitting_part, gaps_stage, head_poses, jaw, list, mask_glitches, mask_spikes,
    present, pt, register, rigid, scale_motion, summary, warn_masked, Correspondence, PrepareOptions, Prepared,
    Registration, RegistrationReport, Role, Setup, GLITCH_M, SPIKE_M, STILL_M,
};
use super::{lowpass, resample};
use crate::error::Result;
use crate::io::Trajectory;
use crate::physics::model::{Jaw, JawPose, Model};
use glam::{DMat3, DQuat, DVec3};

/// The recording as the stages leave it, the options, and the report's lines so far.
pub(crate) struct Work<'a> {
    t0: &'a Trajectory,
    o: &'a PrepareOptions,
    /// The recording being prepared (metres, cropped; resampled at the end).
    t: Trajectory,
    /// The first file frame kept.
    first: usize,
    steps: Vec<String>,
    warnings: Vec<String>,
}

impl Work<'_> {
    fn find(&self, name: &str, what: &str) -> Result<usize> {
        self.t0
            .names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| bad(what, format!("no marker named `{name}` (the file has {})", list(&self.t0.names))))
    }
    fn finds(&self, names: &[String], what: &str) -> Result<Vec<usize>> {
        names.iter().map(|h| self.find(h, what)).collect()
    }
    fn markers(&self) -> usize {
        self.t0.names.len()
    }
}

/// Points in the face's axes (`None`: as they are).
fn in_face(axes: &Option<FaceAxes>, p: &[DVec3]) -> Vec<DVec3> {
    p.iter().map(|x| axes.map_or(*x, |a| a.r * (*x - a.origin))).collect()
}

/// Stage 1: the options checked, the frame range kept in metres, one-frame tracking glitches masked
/// (so that they become gaps and never reach a fit). Returns the work and the output rate.
fn begin<'a>(t0: &'a Trajectory, model: &Model, o: &'a PrepareOptions) -> Result<(Work<'a>, f64)> {
    t0.validate()?;
    let rate_out = check(model, o)?;
    let mut steps = Vec::new();
    let (mut t, first) = crop(t0, o, &mut steps)?;
    let n = t.frames();
    if let Some(rf) = o.reference_frame.filter(|rf| *rf >= n) {
        return Err(bad("reference_frame", format!("{rf} is past the last frame ({})", n - 1)));
    }
    let mut warnings = t0.warnings.clone();
    let glitches = mask_glitches(&mut t, GLITCH_M, 1e3);
    let what = format!("single-frame jumps over {:.0} mm (tracking glitches)", GLITCH_M * 1e3);
    warn_masked(&mut warnings, &glitches, first, &what);
    let spikes = mask_spikes(&mut t, SPIKE_M, 1e3);
    let what =
        format!("samples over {:.0} mm off their marker's path for a frame or two (tracking spikes)", SPIKE_M * 1e3);
    warn_masked(&mut warnings, &spikes, first, &what);
    Ok((Work { t0, o, t, first, steps, warnings }, rate_out))
}

/// What the head's stage found: the head markers and where they came from, the pair spreads and the
/// first look at the face (frame `f0`'s axes and landmarks), all from the fitting part.
struct HeadSetup {
    head: Vec<usize>,
    head_from: &'static str,
    head_rigidity_mm: Option<f64>,
    head_rule: Option<&'static str>,
    spread: Vec<f64>,
    /// The markers on a rigid body (`head::rigid_body_markers`), left out of the face's axes and
    /// landmarks.
    off_face: Vec<bool>,
    f0: usize,
    axes0: Option<FaceAxes>,
    marks0: Landmarks,
}

/// Stage 2: the head markers — given, or the rigid set of the upper face found in the data, never a
/// marker the user tracks or holds out nor the lips, corners and chin of frame `f0`.
fn find_head(w: &mut Work) -> Result<HeadSetup> {
    let (o, m) = (w.o, w.markers());
    let fit = fitting_part(&w.t, o);
    let spread = auto::pair_spread(&fit);
    let f0 = o.reference_frame.unwrap_or_else(|| auto::fullest_frame(&fit));
    let frame0: Vec<DVec3> = (0..m).map(|k| pt(&w.t.data, m, f0, k)).collect();
    let jitter = head::distance_jitter(&fit);
    let off_face = head::rigid_body_markers(&spread, &jitter, &frame0);
    let axes0 = if o.anatomical.is_empty() {
        auto::face_axes(&head::present_skin(&frame0, &off_face), auto::most_rigid_point(&spread, &frame0))
    } else {
        None
    };
    let mut q0 = in_face(&axes0, &frame0);
    let marks0 =
        if axes0.is_some() { auto::landmarks(&head::skin(&q0, &off_face), &spread) } else { Landmarks::default() };
    let excluded: Vec<usize> = o
        .correspondences
        .iter()
        .map(|c| &c.0)
        .chain(&o.held_out)
        .filter_map(|n| w.t0.names.iter().position(|x| x == n))
        .chain(marks0.pairs().into_iter().filter(|p| p.1 != auto::NODE_NOSE_TIP).map(|p| p.0))
        .collect();
    let heights = (marks0.nose_tip.map(|k| q0[k].y), marks0.upper_lip.map(|k| q0[k].y));
    for &k in &excluded {
        q0[k] = DVec3::NAN;
    }
    let (head, head_from, head_rigidity_mm, head_rule) = match &o.head {
        Some(h) => (w.finds(h, "head")?, if h.is_empty() { "none" } else { "options" }, None, None),
        None => match head::head_set(&fit, &spread, &jitter, &q0, heights, f0, &mut w.warnings) {
            Some(h) => (h.markers, "data", Some(h.rigidity_mm), Some(h.rule)),
            None => {
                w.warnings.push("no three markers of the upper face keep their distances within 3 mm: no head-motion correction (give --head if the head moved)".into());
                (Vec::new(), "none", None, None)
            }
        },
    };
    Ok(HeadSetup { head, head_from, head_rigidity_mm, head_rule, spread, off_face, f0, axes0, marks0 })
}

/// The head's own motion, kept to be re-applied to a stimulus: four points riding with the head and
/// where they are in the reference frame.
type HeadTrack = Option<(Trajectory, [DVec3; 4])>;

/// Stage 3: the head's motion removed by a per-frame rigid fit of its markers to frame `f0`; returns
/// the fit's residual per frame and the head's own motion as four points riding with it (its markers'
/// centroid in frame `f0` and 5 cm along each lab axis from it; none with an anatomical frame), which
/// then go through the same filtering and resampling as the markers.
fn remove_head(w: &mut Work, hs: &HeadSetup) -> Result<(Vec<f64>, HeadTrack)> {
    let (head, f0, m) = (&hs.head, hs.f0, w.markers());
    if head.is_empty() {
        return Ok((Vec::new(), None));
    }
    let (res, lost, poses) = rigid::remove_head_motion_with_poses(&mut w.t, head, f0)?;
    let c = head.iter().map(|&k| pt(&w.t.data, m, f0, k)).sum::<DVec3>() / head.len() as f64;
    let refs = [c, c + DVec3::X * 0.05, c + DVec3::Y * 0.05, c + DVec3::Z * 0.05];
    let mut track = None;
    if w.o.anatomical.is_empty() && c.is_finite() {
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
        let names = (0..4).map(|k| format!("head{k}")).collect();
        track = Some((
            Trajectory {
                names,
                rate_hz: w.t.rate_hz,
                units: w.t.units,
                data,
                warnings: Vec::new(),
                not_markers: Vec::new(),
            },
            refs,
        ));
    }
    if lost > 0 {
        w.warnings.push(format!("{lost} frames have fewer than 3 head markers: marked missing"));
    }
    let names: Vec<&str> = head.iter().map(|&k| w.t0.names[k].as_str()).collect();
    w.steps.push(format!(
        "head motion removed (rigid fit of {} to frame {f0}{})",
        names.join(", "),
        hs.head_rigidity_mm
            .map(|r| format!(
                "; found in the data ({}), pairwise distances within {r:.2} mm",
                hs.head_rule.unwrap_or("")
            ))
            .unwrap_or_default()
    ));
    Ok((res, track))
}

/// Stage 4: the rest frame — given, or the most neutral posture of the fitting part.
fn rest_frame(w: &mut Work, hs: &HeadSetup) -> usize {
    let o = w.o;
    let fit = fitting_part(&w.t, o);
    let rf = o.reference_frame.unwrap_or_else(|| {
        auto::rest_frame(&fit, hs.marks0.chin.zip(hs.axes0).map(|(c, a)| (c, a.r.transpose() * DVec3::Y)))
    });
    if o.reference_frame.is_none() {
        let file = if w.first > 0 { format!(" (file frame {})", rf + w.first) } else { String::new() };
        w.steps.push(format!("rest frame {rf}{file} (the most neutral posture: of the frames closest to every marker's median position, the jaw most closed)"));
    }
    rf
}

/// Stage 5: the signal conditioned — an anatomical frame, the motion's amplitude about the rest frame,
/// a zero-phase low-pass (the head's motion too).
fn condition(w: &mut Work, rf: usize, head_track: &mut HeadTrack) -> Result<()> {
    let o = w.o;
    if !o.anatomical.is_empty() {
        let ids = w.finds(&o.anatomical, "anatomical")?;
        let ids: [usize; 3] = ids
            .try_into()
            .map_err(|_| bad("anatomical", "give three markers: origin, protrusion point, lateral point"))?;
        rigid::anatomical_frame(&mut w.t, ids, rf)?;
        w.steps.push(format!(
            "anatomical frame: origin {}, protrusion {}, lateral {}",
            o.anatomical[0], o.anatomical[1], o.anatomical[2]
        ));
    }
    if o.amplitude != 1.0 {
        scale_motion(&mut w.t, rf, o.amplitude);
        w.steps.push(format!("motion amplitude × {}", o.amplitude));
    }
    if let Some(fc) = o.lowpass_hz {
        lowpass(&mut w.t, fc)?;
        if let Some((h, _)) = head_track.as_mut() {
            lowpass(h, fc)?;
        }
        w.steps.push(format!("zero-phase low-pass at {fc} Hz (Butterworth, 2nd order each way)"));
    }
    Ok(())
}

/// The face at rest: the rest pose (lab axes, metres), the face's axes and landmarks there, and the
/// jaw markers found in the data.
struct FaceAtRest {
    rest: Vec<DVec3>,
    axes: Option<FaceAxes>,
    marks: Landmarks,
    auto_jaw: Vec<usize>,
}

/// Stage 6: the face at rest, from the data (before resampling): its axes, landmarks and jaw markers;
/// a recording that does not move is warned about.
fn face_at_rest(w: &mut Work, hs: &HeadSetup, rf: usize) -> FaceAtRest {
    let (o, m, n) = (w.o, w.markers(), w.t.frames());
    let rest: Vec<DVec3> = (0..m).map(|k| pt(&w.t.data, m, rf, k)).collect();
    let fit = fitting_part(&w.t, o);
    let motion = auto::motion(&fit, &rest);
    let axes = if o.anatomical.is_empty() {
        auto::face_axes(
            &head::present_skin(&rest, &hs.off_face),
            hs.axes0.map(|a| a.origin + a.r.transpose() * DVec3::Y),
        )
        .or(hs.axes0)
    } else {
        None
    };
    let q = in_face(&axes, &rest);
    // a marker's identity is the take's, not a frame's: the landmarks are found on every marker's median
    // position over the fitting part (one frame's posture, even the most neutral, can carry the upper
    // lip 9 mm off the midline)
    let typical = head::skin(&in_face(&axes, &auto::median_pose(&fit)), &hs.off_face);
    let marks = if axes.is_some() { auto::landmarks(&typical, &hs.spread) } else { Landmarks::default() };
    let auto_jaw: Vec<usize> = if o.jaw.is_none() {
        auto::jaw_set(&fit, &rest, axes.map_or(DMat3::IDENTITY, |a| a.r), &q, &hs.spread, &motion, &marks)
            .into_iter()
            .filter(|k| !hs.head.contains(k))
            .collect()
    } else {
        Vec::new()
    };
    drop(fit);
    let moved = (0..n)
        .flat_map(|f| (0..m).map(move |k| (f, k)))
        .map(|(f, k)| pt(&w.t.data, m, f, k).distance(rest[k]))
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max);
    if moved < STILL_M {
        w.warnings.push(format!("the recording does not move: no marker is more than {:.3} mm from its place in the rest frame {rf} (nothing for the inversion to follow)", moved * 1e3));
    }
    FaceAtRest { rest, axes, marks, auto_jaw }
}

/// Stage 7: the recording (and the head's motion) at the output rate and time scale; the recording is
/// moved, not copied, when no resampling is needed (a 10-minute recording is 35 MB).
fn resample_to(w: &mut Work, rate_out: f64, head_track: &mut HeadTrack) -> Trajectory {
    let o = w.o;
    let units = w.t.units;
    let t = std::mem::replace(
        &mut w.t,
        Trajectory {
            names: Vec::new(),
            rate_hz: rate_out,
            units,
            data: Vec::new(),
            warnings: Vec::new(),
            not_markers: Vec::new(),
        },
    );
    if (t.rate_hz - rate_out).abs() <= 1e-9 && o.time_scale == 1.0 {
        return t;
    }
    let scaled = if o.time_scale != 1.0 { format!(", time × {}", o.time_scale) } else { String::new() };
    w.steps.push(format!("resampled {} Hz → {rate_out} Hz{scaled}", t.rate_hz));
    if let Some((h, _)) = head_track.as_mut() {
        *h = resample(h, rate_out, o.time_scale);
    }
    resample(&t, rate_out, o.time_scale)
}

/// The registration and what chose it.
struct Registered {
    sim: register::Similarity,
    method: &'static str,
    held: Vec<usize>,
    chosen: Vec<(usize, u32)>,
    fixed: Vec<(usize, u32)>,
    anchors: Vec<(usize, u32)>,
    anchored_by: &'static str,
    anchored: bool,
    region: Vec<bool>,
}

/// The user's correspondences, checked.
fn chosen_pairs(w: &Work, model: &Model) -> Result<Vec<(usize, u32)>> {
    let mut chosen = Vec::new();
    for (name, node) in &w.o.correspondences {
        let k = w.find(name, "correspondences")?;
        if *node as usize >= model.ns {
            return Err(bad(
                "correspondences",
                format!("node {node} for `{name}` is not an epidermal node (0 … {})", model.ns - 1),
            ));
        }
        chosen.push((k, *node));
    }
    Ok(chosen)
}

/// Stage 8: the recording registered to the model at rest — the paper's two-marker scaling, or least
/// squares anchored on the landmarks the data show (or, failing them, on marker names that say what
/// they are).
fn register_to(w: &mut Work, model: &Model, face: &FaceAtRest, rf: usize) -> Result<Registered> {
    let (o, rest) = (w.o, &face.rest);
    let held = w.finds(&o.held_out, "held_out")?;
    let chosen = chosen_pairs(w, model)?;
    let usable: Vec<usize> = (0..w.markers()).filter(|&k| present(rest[k])).collect();
    let region = super::mobile_region(model);
    if usable.len() < 3 {
        return Err(bad(
            "reference_frame",
            format!(
                "only {} markers are present in the reference frame {rf}; at least 3 are needed to register",
                usable.len()
            ),
        ));
    }
    // a landmark (found on the take's median pose) missing from the reference frame anchors nothing
    let mut anchors: Vec<(usize, u32)> = if chosen.is_empty() {
        face.marks.pairs().into_iter().filter(|p| present(rest[p.0])).collect()
    } else {
        Vec::new()
    };
    let mut anchored_by = "the data";
    if anchors.len() < 3 && chosen.is_empty() && o.name_hints {
        let hinted: Vec<(usize, u32)> =
            usable.iter().filter_map(|&k| register::hint_node(&w.t0.names[k]).map(|v| (k, v))).collect();
        if hinted.len() >= 4 {
            (anchors, anchored_by) = (hinted, "marker names");
        }
    }
    let anchored =
        anchors.len() >= if anchored_by == "the data" { 3 } else { 4 } && o.registration == Registration::LeastSquares;
    if anchored {
        w.steps.push(format!(
            "registration anchored on landmarks found by {anchored_by}: {}",
            anchors.iter().map(|(k, v)| format!("{} → {v}", w.t0.names[*k])).collect::<Vec<_>>().join(", ")
        ));
    }
    let fixed: Vec<(usize, u32)> =
        if anchored { chosen.iter().chain(&anchors).copied().collect() } else { chosen.clone() };
    let (sim, method) = match &o.registration {
        Registration::TwoMarker { a, node_a, b, node_b } => {
            let (ka, kb) = (w.find(a, "registration.a")?, w.find(b, "registration.b")?);
            (register::two_marker(model, rest, (a, ka, *node_a), (b, kb, *node_b))?, "two-marker")
        }
        Registration::LeastSquares => {
            // fitted in the face's axes (model axes up to a small rotation), then composed
            let rot = face.axes.map_or(DMat3::IDENTITY, |a| a.r);
            let rest_rot: Vec<DVec3> = rest.iter().map(|p| rot * *p).collect();
            let pairs = if anchored { &anchors } else { &chosen };
            let s = register::least_squares(model, &rest_rot, &usable, pairs, anchored, &region);
            (register::Similarity { r: s.r * rot, d: s.d, t: s.t }, "least-squares")
        }
    };
    if !(sim.r.is_finite() && sim.d.is_finite() && sim.t.is_finite()) {
        let why = format!("no finite {method} registration from the markers of the reference frame {rf}: give another with --rest-frame, or correspondences");
        return Err(bad("registration", why));
    }
    Ok(Registered { sim, method, held, chosen, fixed, anchors, anchored_by, anchored, region })
}

/// Stage 9: each marker's node and role, and the RMS (mm) of the tracked markers' rest distances.
fn correspond_to(
    w: &mut Work,
    model: &Model,
    face: &FaceAtRest,
    reg: &Registered,
    head: &[usize],
) -> Result<(Vec<Correspondence>, f64)> {
    let (correspondences, rms_mm) = correspond::assign(
        model,
        &w.t0.names,
        &face.rest,
        &reg.sim,
        &reg.region,
        head,
        &reg.held,
        &reg.chosen,
        &reg.fixed,
    );
    if !correspondences.iter().any(|c| c.role == Role::Tracked) {
        // not an error: the recording is prepared and the user assigns nodes by hand
        w.warnings.push("no marker lies within 10 mm of the model's moving skin after registration, so none is tracked yet: give correspondences by hand (in the app: pick a marker, then click the face; in the CLI: --track MARKER:NODE)".into());
    }
    let fit = if rms_mm.is_finite() { format!("RMS {rms_mm:.2} mm") } else { "no marker corresponded".into() };
    let d = reg.sim.d;
    w.steps.push(format!("registered ({}): scale {:.3} {:.3} {:.3}, {fit}", reg.method, d.x, d.y, d.z));
    Ok((correspondences, rms_mm))
}

/// What the jaw's stage fits to, and how the targets are made.
struct Targets {
    hinge: Jaw,
    jaw_sim: register::Similarity,
    adapted: Option<Adapted>,
}

type Adapted = (adapt::Adaptation, register::Similarity, Jaw);

/// Stage 10: how the targets are made — displacements from rest scaled onto the default face's nodes,
/// or, with `adapt`, the face warped onto the markers at rest and the motion used unscaled.
fn targets(
    w: &mut Work,
    model: &Model,
    face: &FaceAtRest,
    reg: &Registered,
    correspondences: &mut [Correspondence],
) -> Result<Targets> {
    let adapted = if w.o.adapt {
        Some(adapt::adaptation(model, &face.rest, correspondences, w.o.adapt_smoothing_m)?)
    } else {
        None
    };
    Ok(match adapted {
        None => Targets { hinge: model.jaw.clone(), jaw_sim: reg.sim, adapted: None },
        Some((a, rigid, hinge)) => {
            let held = a.held_out_rest_residual_mm.map(|x| format!(", held-out markers {x:.2} mm")).unwrap_or_default();
            w.steps.push(format!("model adapted to the talker: warped onto {} markers at rest (registered rigidly, motion unscaled): tracked markers {:.2} mm from their nodes{held}", a.config.landmarks.len(), a.rest_residual_mm));
            Targets { hinge: hinge.clone(), jaw_sim: rigid, adapted: Some((a, rigid, hinge)) }
        }
    })
}

/// Stage 12: the recording's data turned into the targets in place (the last stage that reads it: a
/// 10-minute recording is 35 MB, and a second buffer for the targets set the preparation's peak).
fn into_targets(
    model: &Model,
    face: &FaceAtRest,
    reg: &Registered,
    tg: &Targets,
    mut data: Vec<f64>,
    m: usize,
    correspondences: &[Correspondence],
) -> Vec<f64> {
    match &tg.adapted {
        None => correspond::targets_in_place(model, &mut data, m, &face.rest, &reg.sim, correspondences),
        Some((_, rigid, _)) => correspond::absolute_targets_in_place(&mut data, rigid),
    }
    data
}

/// The jaw's pose per frame, its markers and where they came from.
struct JawFit {
    ids: Vec<usize>,
    from: &'static str,
    poses: Vec<JawPose>,
    dof: u8,
    residual: Vec<f64>,
}

/// Stage 11: the jaw's pose per frame from its markers (given, or found in the data): rotation about
/// the hinge, and with three markers spread over 10 mm its protrusion and sideways shift.
fn jaw_pose(w: &mut Work, face: &FaceAtRest, tg: &Targets, rs: &Trajectory, rate_out: f64) -> Result<JawFit> {
    let (o, nout, m) = (w.o, rs.frames(), w.markers());
    let (ids, from) = match &o.jaw {
        // none chosen (`[]`): the jaw kept at rest, as asked ("options"); none found: "none"
        Some(j) => (w.finds(j, "jaw")?, "options"),
        None => (face.auto_jaw.clone(), if face.auto_jaw.is_empty() { "none" } else { "data" }),
    };
    if ids.is_empty() {
        return Ok(JawFit { ids, from, poses: vec![JawPose::default(); nout], dof: 1, residual: vec![0.0; nout] });
    }
    let names: Vec<&str> = ids.iter().map(|&k| w.t0.names[k].as_str()).collect();
    let (poses, three, residual) = jaw::poses(
        &tg.hinge,
        &rs.data,
        nout,
        m,
        &ids,
        &face.rest,
        &tg.jaw_sim,
        rate_out,
        o.jaw_dof == 3,
        &mut w.warnings,
    );
    let dof = if three { 3 } else { 1 };
    let how = if dof == 3 {
        "rotation, protrusion and lateral shift fitted to them as a rigid mandible"
    } else if o.jaw_dof == 1 {
        "rotation only (jaw_dof 1)"
    } else {
        "rotation only: fewer than 3 jaw markers spread over 10 mm, a translation cannot be told from a rotation"
    };
    let found = if from == "data" { " (found in the data: below the lips, riding with the chin)" } else { "" };
    w.steps.push(format!("jaw pose from {}{found}: {how}", names.join(", ")));
    Ok(JawFit { ids, from, poses, dof, residual })
}

/// Runs the preparation on a recording for a model: crop and units, gaps, head motion, rest frame,
/// anatomical frame, amplitude, low-pass, the face at rest, resampling, registration, correspondences and
/// roles, the targets' making, jaw, the targets.
pub fn prepare(t0: &Trajectory, model: &Model, o: &PrepareOptions) -> Result<Prepared> {
    let (mut w, rate_out) = begin(t0, model, o)?;
    let gaps = gaps_stage(&mut w.t, w.first, o, &mut w.steps);
    let hs = find_head(&mut w)?;
    let (head_residual_mm, mut head_track) = remove_head(&mut w, &hs)?;
    let rf = rest_frame(&mut w, &hs);
    condition(&mut w, rf, &mut head_track)?;
    let face = face_at_rest(&mut w, &hs, rf);
    let rs = resample_to(&mut w, rate_out, &mut head_track);
    let reg = register_to(&mut w, model, &face, rf)?;
    let (mut correspondences, rms_mm) = correspond_to(&mut w, model, &face, &reg, &hs.head)?;
    let tg = targets(&mut w, model, &face, &reg, &mut correspondences)?;
    let jf = jaw_pose(&mut w, &face, &tg, &rs, rate_out)?;
    let frames = rs.frames();
    let data = into_targets(model, &face, &reg, &tg, rs.data, w.markers(), &correspondences);
    let names = |ids: &[usize]| ids.iter().map(|&k| t0.names[k].clone()).collect();
    let per = |f: &dyn Fn(&JawPose) -> f64| summary(&jf.poses.iter().map(f).collect::<Vec<_>>());
    let sim = reg.sim;
    Ok(Prepared {
        target_scale: if tg.adapted.is_some() { [1.0; 3] } else { sim.d.to_array() },
        names: t0.names.clone(),
        rate_hz: rate_out,
        frames,
        jaw_deg: per(&|v| v.angle.to_degrees()),
        jaw_protrusion_mm: per(&|v| v.protrusion * 1e3),
        jaw_lateral_mm: per(&|v| v.lateral * 1e3),
        jaw_residual_mm: summary(&jf.residual.iter().map(|v| v * 1e3).collect::<Vec<_>>()),
        jaw_dof: jf.dof,
        head_pose: head_track.map(|(h, refs)| head_poses(&h, &refs, &tg.jaw_sim)).unwrap_or_default(),
        head_residual: summary(&head_residual_mm),
        head_residual_mm,
        gaps,
        registration: RegistrationReport {
            method: reg.method.into(),
            scale: sim.d.to_array(),
            rotation: DQuat::from_mat3(&sim.r).to_array(),
            translation: sim.t.to_array(),
            rms_mm,
        },
        correspondences,
        setup: Setup {
            head: names(&hs.head),
            head_from: hs.head_from,
            head_rigidity_mm: hs.head_rigidity_mm,
            head_rule: hs.head_rule,
            rest_frame: rf,
            rest_from: if o.reference_frame.is_some() { "options" } else { "data" },
            jaw: names(&jf.ids),
            jaw_from: jf.from,
            axes: face.axes,
            landmarks: reg.anchors.iter().map(|(k, v)| (t0.names[*k].clone(), *v)).collect(),
            landmarks_from: if reg.anchored { reg.anchored_by } else { "none" },
        },
        adapt: tg.adapted.map(|a| a.0),
        data,
        jaw: jf.poses,
        steps: w.steps,
        warnings: w.warnings,
    })
}
