//! The JavaScript surface: one [`Engine`] type (feature `wasm`).
//!
//! Boundary contract (mirrored in `web/src/worker/protocol.ts`):
//! - control plane as JSON strings (`new Engine(configJson)`, `infoJson()`, `defaultConfigJson()`);
//! - data plane as typed arrays: `triangleIndices()` → Uint32Array (3 per triangle, epidermal vertex
//!   ids); `writePositions(out)` fills a caller's Float32Array with the epidermal vertices, x y z per
//!   vertex, in metres; `writePositionsF64(out)` the same in Float64Array (tests);
//!   `writeMuscleLines(out)` fills 6 floats per muscle segment (start xyz, end xyz) and returns the
//!   segment count; `muscleSegmentOwners()` gives the muscle index of each segment;
//!   `activations()` → Float64Array of the filtered activities (one per control); `mirrorNodes()` → Uint32Array, each
//!   epidermal node's mirror partner;
//! - `stepFrame(commands: Float64Array(controls), jawAngleRad)` (or `stepFramePose(commands, angle, protrusionM,
//!   lateralM)`, the 3-DOF jaw) simulates one data frame (`infoJson().controls`
//!   values: 7 for the paper's muscle set);
//! - `snapshot()` → Uint8Array and `restore(bytes)` save and restore the dynamic state.
//!
//! Every error is a JS `Error` carrying [`CoreError`]'s message; nothing here panics on user input.
#![allow(non_snake_case)]

use crate::error::CoreError;
use crate::inversion::segments::{Part, SegmentRun};
use crate::inversion::track::InversionOptions;
use crate::physics::config::ModelConfig;
use crate::physics::integrator::{State, Workspace};
use crate::preprocess::PrepareOptions;
use crate::study::Study;
use glam::DVec3;
use wasm_bindgen::prelude::*;

mod bench;
mod calibrate;
mod correction;
mod geometry;
mod link;
mod segments;

fn js(e: CoreError) -> JsError {
    JsError::new(&e.to_string())
}

fn to_json(v: &impl serde::Serialize) -> Result<String, JsError> {
    serde_json::to_string(v).map_err(|e| JsError::new(&e.to_string()))
}

/// The face model with its current state, driven from JavaScript (one per worker). Everything about a
/// recording and its inversion is a [`Study`]'s (the CLI drives the same type); the `Engine` adds the
/// explorer's and the playback's state and the typed-array data plane.
///
/// ```
/// # #[cfg(feature = "wasm")] {
/// use facedyn_core::wasm::Engine;
/// let mut e = Engine::new(&Engine::configJsonFor("paper").unwrap()).unwrap();
/// let demo: serde_json::Value = serde_json::from_str(&e.loadExperiment1().unwrap()).unwrap();
/// assert_eq!(demo["frames"], 36);
/// e.startInversion("{}").unwrap();
/// let first: serde_json::Value = serde_json::from_str(&e.invertNextFrame().unwrap()).unwrap();
/// assert_eq!(first["frame"], 0);
/// assert_eq!(e.inversionCommands().len(), 7); // the demo runs on the paper's 7 controls
/// e.stepFrame(&[0.5; 7], 0.0).unwrap();
/// let mut out = vec![0f32; 3 * e.vertexCount() as usize];
/// e.writePositions(&mut out).unwrap();
/// assert!(out.iter().all(|v| v.is_finite()));
/// # }
/// ```
#[wasm_bindgen]
pub struct Engine {
    study: Study,
    ws: Workspace,
    state: State,
    drive: (Vec<Vec<f64>>, Vec<f64>),
    /// The explorer and playback run on the default face even when the study's is adapted.
    generic_view: bool,
    /// A segment of a parallel inversion being solved here (a pool worker), then its finished part.
    segment: Option<SegmentRun>,
    part: Option<Part>,
    /// Parts solved by other workers, to stitch after this engine's own inversion.
    parts: Vec<Part>,
    /// The blocks of frames of the part `addSegmentPart` completes next.
    part_frames: crate::inversion::segments::PartFrames,
    /// The recording's frame this engine's targets begin at (a segment worker's), for its part.
    segment_offset: usize,
    /// The features (commands, jaw) of the frame shown, for a profile's corrective, and whether it is
    /// drawn (`correction.rs`).
    shown_features: Option<Vec<f64>>,
    correction_shown: bool,
}

/// Correspondences as sent by the UI.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Correspondences {
    tracked: Vec<(usize, u32)>,
    #[serde(default, rename = "heldOut")]
    held_out: Vec<(usize, u32)>,
}

fn write_f32(points: &[DVec3], out: &mut [f32]) -> Result<(), JsError> {
    if out.len() != 3 * points.len() {
        return Err(js(CoreError::arg(
            "out",
            format!("expected a Float32Array of {} values, got {}", 3 * points.len(), out.len()),
        )));
    }
    for (v, p) in points.iter().enumerate() {
        out[3 * v] = p.x as f32;
        out[3 * v + 1] = p.y as f32;
        out[3 * v + 2] = p.z as f32;
    }
    Ok(())
}

impl Engine {
    /// An engine on a study, at rest on its face.
    fn on(study: Study) -> Engine {
        let (ws, state) = (study.model().workspace(), study.model().rest_state());
        Engine {
            study,
            ws,
            state,
            drive: (Vec::new(), Vec::new()),
            generic_view: false,
            segment: None,
            part: None,
            parts: Vec::new(),
            part_frames: Default::default(),
            segment_offset: 0,
            shown_features: None,
            correction_shown: true,
        }
    }

    /// The face the explorer and playback run on: the study's (the talker's once adapted), or the
    /// default one when asked.
    fn shown(&self) -> &crate::Model {
        if self.generic_view {
            self.study.generic_model()
        } else {
            self.study.model()
        }
    }

    /// The explorer's and playback's state on the shown face, at rest.
    fn sync_model(&mut self) {
        let m = self.shown();
        let (ws, state) = (m.workspace(), m.rest_state());
        self.ws = ws;
        self.state = state;
    }
}

#[wasm_bindgen]
impl Engine {
    /// Builds the model from a JSON config (`{"version":1}` is the default face).
    #[wasm_bindgen(constructor)]
    pub fn new(config_json: &str) -> Result<Engine, JsError> {
        let cfg = ModelConfig::from_json(config_json).map_err(js)?;
        let study = Study::new(&cfg).map_err(js)?;
        Ok(Engine::on(study))
    }

    /// Builds the default face from a JSON config and the face adapted to a talker from the warp's
    /// landmarks — `nodes` (epidermal node ids) and `xyz` (their places on the talker at rest, 3 per node,
    /// model frame, m) — with the thin-plate spline's `smoothing_m`; playback and the explorer run on the
    /// talker's face (`setShowGenericFace` switches to the default). The landmarks come as numbers, not
    /// JSON, so that a stimulus link's face is rebuilt bit for bit.
    pub fn newAdapted(config_json: &str, nodes: &[u32], xyz: &[f64], smoothing_m: f64) -> Result<Engine, JsError> {
        let cfg = ModelConfig::from_json(config_json).map_err(js)?;
        if xyz.len() != 3 * nodes.len() {
            return Err(js(CoreError::arg(
                "xyz",
                format!("{} values for {} landmark nodes (3 each)", xyz.len(), nodes.len()),
            )));
        }
        let landmarks = nodes.iter().zip(xyz.chunks(3)).map(|(&n, p)| (n, [p[0], p[1], p[2]])).collect();
        let study =
            Study::with_adaptation(&cfg, crate::physics::config::AdaptConfig { landmarks, smoothing_m }).map_err(js)?;
        Ok(Engine::on(study))
    }

    /// The full default config as JSON (every parameter with its default value).
    pub fn defaultConfigJson() -> String {
        serde_json::to_string(&ModelConfig::default()).unwrap_or_default()
    }

    /// The full config of the default face with a muscle set (`paper` or `face`), as JSON: what
    /// `new Engine(…)` takes to build that face.
    pub fn configJsonFor(set: &str) -> Result<String, JsError> {
        let set = crate::physics::config::MuscleSet::parse(set).map_err(js)?;
        to_json(&ModelConfig::with_muscles(set))
    }

    /// The inversion's options for a recording (`InversionOptions::default()`: Gauss-Newton in the box,
    /// `w_size` and `w_change` chosen by held-out error on the four AnimFace takes), as JSON: what the
    /// page's form takes for a recording, so that the page never keeps its own copy of the numbers.
    pub fn recordingInversionOptionsJson() -> Result<String, JsError> {
        to_json(&InversionOptions::default())
    }

    /// Model counts and settings as JSON (see `ModelInfo`).
    pub fn infoJson(&self) -> String {
        serde_json::to_string(&self.study.model().info()).unwrap_or_default()
    }

    /// Simulates one data frame with one command per control and the jaw angle (rad) reached at its end.
    pub fn stepFrame(&mut self, commands: &[f64], jaw_angle_rad: f64) -> Result<(), JsError> {
        self.stepFramePose(commands, jaw_angle_rad, 0.0, 0.0)
    }

    /// Simulates one data frame with the jaw's whole pose reached at its end: the angle (rad), the
    /// protrusion and the lateral shift (m).
    pub fn stepFramePose(
        &mut self,
        commands: &[f64],
        jaw_angle_rad: f64,
        protrusion_m: f64,
        lateral_m: f64,
    ) -> Result<(), JsError> {
        let m = if self.generic_view { self.study.generic_model() } else { self.study.model() };
        let pose = crate::JawPose { angle: jaw_angle_rad, protrusion: protrusion_m, lateral: lateral_m };
        m.step_frame(&mut self.ws, &mut self.state, commands, pose).map_err(js)?;
        self.correct_for(commands, pose);
        Ok(())
    }

    /// Runs the shared deterministic random drive (see `probe::random_drive`) for `frames` frames from rest.
    pub fn simulateRandom(&mut self, frames: u32, seed: u32) -> Result<(), JsError> {
        self.reset();
        let (cmds, jaws) = crate::physics::probe::random_drive(
            frames as usize,
            seed as u64,
            self.study.model().jaw.range[1],
            self.study.model().nc(),
        );
        for k in 0..frames as usize {
            self.stepFrame(&cmds[k], jaws[k])?;
        }
        Ok(())
    }

    /// Runs the paper's Experiment 1 (`solver`: "powell" | "gauss-newton"; `constraint`: "none" |
    /// "positive" | "bounds") and returns its report as JSON (Tables I–III, evaluations per frame).
    pub fn experiment1Json(solver: &str, constraint: &str) -> Result<String, JsError> {
        use crate::inversion::track::{Constraint, Solver};
        let opt = InversionOptions::new(Solver::parse(solver).map_err(js)?, Constraint::parse(constraint).map_err(js)?);
        to_json(&crate::experiment::experiment1(&opt).map_err(js)?)
    }

    /// The paper's cost for a solver and constraint as `InversionOptions` JSON (what Experiment 1 runs:
    /// no regularisation), for `startInversion` on `loadExperiment1`'s targets.
    pub fn paperInversionOptionsJson(solver: &str, constraint: &str) -> Result<String, JsError> {
        use crate::inversion::track::{Constraint, Solver};
        to_json(&InversionOptions::new(Solver::parse(solver).map_err(js)?, Constraint::parse(constraint).map_err(js)?))
    }

    /// Loads a marker trajectory already in the model's frame: `data` is frames × markers × 3 (metres;
    /// NaN = missing), `names_json` a JSON array of marker names, `rate_hz` the frame rate (it must be the
    /// model's, see `infoJson().frame_rate_hz`). Clears correspondences and any inversion.
    pub fn loadTrajectory(&mut self, data: &[f64], names_json: &str, rate_hz: f64) -> Result<u32, JsError> {
        let names: Vec<String> =
            serde_json::from_str(names_json).map_err(|e| js(CoreError::arg("names", e.to_string())))?;
        let m = names.len().max(1);
        if data.is_empty() || data.len() % (3 * m) != 0 {
            return Err(js(CoreError::arg("data", format!("{} values is not frames × {m} markers × 3", data.len()))));
        }
        let frames = data.chunks(3 * m).map(|f| f.chunks(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect()).collect();
        let n = self.study.load_targets(names, rate_hz, frames).map_err(js)?;
        self.sync_model();
        Ok(n as u32)
    }

    /// Imports a marker file's bytes (`format`: "auto" sniffs the content; or c3d, trc, ndi, ndi-float,
    /// csv; `rate_hz` > 0 is used for a CSV without a time column). Returns the summary JSON (format,
    /// markers, frames, rate, units, missing samples, names, warnings, gaps). The recording is kept for
    /// `prepare`; what was loaded before stays until `prepare` succeeds. Errors name line, column or byte.
    pub fn importFile(&mut self, bytes: &[u8], format: &str, rate_hz: f64) -> Result<String, JsError> {
        let f = crate::io::Format::parse(format).map_err(js)?;
        let csv = crate::io::csv::CsvOptions {
            rate_hz: if rate_hz > 0.0 && rate_hz.is_finite() { Some(rate_hz) } else { None },
            units: None,
        };
        let (fmt, t) = self.study.import(bytes, f, &csv).map_err(js)?;
        let mut v = crate::io::summary_json(fmt, t);
        v["gaps"] = serde_json::to_value(crate::preprocess::find_gaps(t)).unwrap_or_default();
        Ok(v.to_string())
    }

    /// Prepares the imported recording (`PrepareOptions` JSON, `{}` = defaults: no head correction, the
    /// model's rate, least-squares registration, suggested correspondences) and loads it as the
    /// inversion target with the suggested tracked / held-out markers and the jaw angles. Returns the
    /// report JSON (steps, head-fit residual per frame, gaps, registration, correspondences with roles,
    /// warnings). On error nothing loaded before is lost.
    pub fn prepare(&mut self, options_json: &str) -> Result<String, JsError> {
        let o = PrepareOptions::from_json(options_json).map_err(js)?;
        let report = self.study.prepare(&o).map_err(js)?.report_json().to_string();
        self.sync_model();
        Ok(report)
    }

    /// Loads Experiment 1's synthetic recording (the demo): 36 frames of the triangle wave on all
    /// muscles, markers on 11 tracked nodes (right side and midline) and 8 held-out nodes (left side),
    /// named `n<id>`, jaw at rest. Returns `{"frames", "names", "tracked", "heldOut", "synthetic"}` (the
    /// synthetic commands, frames × controls, for Table I).
    pub fn loadExperiment1(&mut self) -> Result<String, JsError> {
        let synth = self.study.load_experiment1().map_err(js)?;
        self.sync_model();
        let s = &self.study;
        Ok(serde_json::json!({"frames": s.frames(), "names": s.names(), "tracked": s.tracked(), "heldOut": s.held_out(), "synthetic": synth}).to_string())
    }

    /// Fills `out` (3 × vertexCount) with the epidermis of the running inversion's last solved frame.
    pub fn writeInversionPositions(&self, out: &mut [f32]) -> Result<(), JsError> {
        let Some(inv) = self.study.inversion() else {
            return Err(js(CoreError::arg("inversion", "no inversion running")));
        };
        write_f32(&self.inversion_positions(&inv.state().x[..self.study.model().ns]), out)
    }

    /// The loaded targets (model frame, metres), frames × markers × 3, NaN = missing.
    pub fn targets(&self) -> Vec<f64> {
        xyz(self.study.targets())
    }

    /// Fills `out` (Float32Array, a whole number of frames × markers × 3) with the loaded targets from
    /// frame `from` on (m, NaN = missing). The page reads them in blocks of frames: the argument is
    /// copied into the module's memory and back, so a 10-minute recording's 17.7 MB at once would
    /// raise the module's memory, which never shrinks, by as much.
    pub fn writeTargetsF32(&self, from: u32, out: &mut [f32]) -> Result<(), JsError> {
        let targets = self.study.targets();
        let per = 3 * self.study.names().len();
        let from = from as usize;
        let frames = out.len() / per.max(1);
        if per == 0 || out.len() != frames * per || from + frames > targets.len() {
            return Err(js(CoreError::arg(
                "out",
                format!(
                    "{} values from frame {from} are not whole frames of the {} loaded ({per} values each)",
                    out.len(),
                    targets.len()
                ),
            )));
        }
        for (frame, o) in targets[from..from + frames].iter().zip(out.chunks_exact_mut(per)) {
            write_f32(frame, o)?;
        }
        Ok(())
    }

    /// Number of markers of the loaded targets.
    pub fn markerCount(&self) -> usize {
        self.study.names().len()
    }

    /// The jaw angle per loaded frame (rad).
    pub fn jawSeries(&self) -> Vec<f64> {
        self.study.jaw_angles()
    }

    /// The jaw's translation per loaded frame, protrusion then lateral shift (m), 2 per frame; empty
    /// when the jaw never translates (a 1-DOF jaw).
    pub fn jawShiftSeries(&self) -> Vec<f64> {
        if !self.study.jaw_translates() {
            return Vec::new();
        }
        self.study.jaw().iter().flat_map(|p| p.shift()).collect()
    }

    /// Sets the jaw angle per loaded frame (rad; length = frames), e.g. from a stimulus link; the jaw
    /// does not translate.
    pub fn setJawSeries(&mut self, jaw: &[f64]) -> Result<(), JsError> {
        self.study.set_jaw_angles(jaw.to_vec()).map_err(js)
    }

    /// Sets the jaw's whole pose per loaded frame: the angles (rad; length = frames) and the
    /// translations (protrusion, lateral shift, m; 2 per frame, or empty for none).
    pub fn setJawPoses(&mut self, angles: &[f64], shifts: &[f64]) -> Result<(), JsError> {
        if !shifts.is_empty() && shifts.len() != 2 * angles.len() {
            return Err(js(CoreError::arg(
                "jaw_shift",
                format!(
                    "{} values for {} frames: 2 per frame (protrusion, lateral) or none",
                    shifts.len(),
                    angles.len()
                ),
            )));
        }
        let sh = |k: usize, q: usize| shifts.get(2 * k + q).copied().unwrap_or(0.0);
        self.study
            .set_jaw(
                angles
                    .iter()
                    .enumerate()
                    .map(|(k, &angle)| crate::JawPose { angle, protrusion: sh(k, 0), lateral: sh(k, 1) })
                    .collect(),
            )
            .map_err(js)
    }

    /// Sets `{"tracked": [[marker, node], ...], "heldOut": [[marker, node], ...]}` (epidermal node ids).
    pub fn setCorrespondences(&mut self, json: &str) -> Result<(), JsError> {
        let c: Correspondences =
            serde_json::from_str(json).map_err(|e| js(CoreError::arg("correspondences", e.to_string())))?;
        self.study.set_correspondences(c.tracked, c.held_out).map_err(js)
    }

    /// Starts an inversion from rest with `InversionOptions` JSON (`{}` = defaults: Gauss-Newton in the
    /// box [0, 1]; unknown fields are refused, bad values named).
    pub fn startInversion(&mut self, options_json: &str) -> Result<(), JsError> {
        let opt = InversionOptions::from_json(options_json).map_err(js)?;
        // parts or blocks of an earlier parallel run that ended without its stitch are not this run's
        self.parts.clear();
        self.part_frames = Default::default();
        self.study.start_inversion(&opt).map_err(js)
    }

    /// Starts an inversion that continues one interrupted after `done.length / controls` frames (`done`:
    /// the solved commands, frames × controls): they are replayed and the next `invertNextFrame` solves the frame
    /// after them. Same options as `startInversion`.
    pub fn resumeInversion(&mut self, options_json: &str, done: &[f64]) -> Result<(), JsError> {
        let opt = InversionOptions::from_json(options_json).map_err(js)?;
        let nc = self.study.model().nc();
        if done.len() % nc != 0 {
            return Err(js(CoreError::arg("done", format!("{} values is not frames × {nc} controls", done.len()))));
        }
        let cmds: Vec<Vec<f64>> = done.chunks(nc).map(|c| c.to_vec()).collect();
        self.study.resume_inversion(&opt, &cmds).map_err(js)
    }

    /// Inverts the next frame; returns its report as JSON (`frame` 0-based, `rms_mm`, `evals`, `iters`,
    /// `termination`, `commands`), or "null" when every frame is done or the run stopped (see
    /// `inversionReportJson().stopped`).
    pub fn invertNextFrame(&mut self) -> Result<String, JsError> {
        match self.study.step().map_err(js)? {
            Some(rep) => to_json(&rep),
            None => Ok("null".into()),
        }
    }

    /// The solved commands so far, frames × controls.
    pub fn inversionCommands(&self) -> Vec<f64> {
        self.study.commands().concat()
    }

    /// The solved commands of frames `from` … `to` (clamped to the frames solved), frames × controls:
    /// a long run's read out a block at a time (its whole 5.8 MB at once would stay in the module's
    /// memory for good).
    pub fn inversionCommandsRange(&self, from: u32, to: u32) -> Vec<f64> {
        let c = self.study.commands();
        let to = (to as usize).min(c.len());
        c[(from as usize).min(to)..to].concat()
    }

    /// The inversion's report as JSON (`Study::report`: the schema `facedyn invert --json` prints, in
    /// docs/report.md): the run, the evaluation in the talker's millimetres, what the preparation chose.
    pub fn inversionReportJson(&self) -> Result<String, JsError> {
        self.study.report_json().map_err(js)
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.state = self.shown().rest_state();
        self.shown_features = None;
    }

    /// Runs the explorer and playback on the default face (`true`) or the study's (the talker's when
    /// adapted): the same commands replayed on another face. Back at rest.
    pub fn setShowGenericFace(&mut self, on: bool) {
        self.generic_view = on;
        self.sync_model();
    }

    /// The head's own motion per prepared frame (7 each: unit quaternion x y z w, translation m; the
    /// model's frame), what a stimulus re-applies; empty without head-motion correction.
    pub fn headPose(&self) -> Vec<f64> {
        self.study.prepared().map(|p| p.head_pose.iter().flatten().copied().collect()).unwrap_or_default()
    }

    /// True when the study's face is adapted to a talker (so that the default face differs from it).
    pub fn isAdapted(&self) -> bool {
        self.study.is_adapted()
    }

    /// Frames simulated since rest.
    pub fn frame(&self) -> f64 {
        self.state.frame as f64
    }

    /// Current jaw angle (rad).
    pub fn jawAngle(&self) -> f64 {
        self.state.jaw
    }

    /// Current jaw translation: protrusion then lateral shift (m).
    pub fn jawShift(&self) -> Vec<f64> {
        self.state.jaw_shift.to_vec()
    }

    /// Filtered activity M of every control.
    pub fn activations(&self) -> Vec<f64> {
        self.state.act.to_vec()
    }

    /// Fills `out` (length 3 × vertexCount) with the epidermal positions in metres.
    pub fn writePositions(&self, out: &mut [f32]) -> Result<(), JsError> {
        write_f32(&self.shown_positions(), out)
    }

    /// Like `writePositions`, in f64 (for exact comparisons).
    pub fn writePositionsF64(&self, out: &mut [f64]) -> Result<(), JsError> {
        let ns = self.shown().ns;
        if out.len() != 3 * ns {
            return Err(js(CoreError::arg(
                "out",
                format!("expected a Float64Array of {} values, got {}", 3 * ns, out.len()),
            )));
        }
        for (v, p) in self.shown_positions().iter().enumerate() {
            out[3 * v..3 * v + 3].copy_from_slice(&p.to_array());
        }
        Ok(())
    }

    /// A motion file of points other tools open: `format` `c3d` (Intel float C3D) or `trc` (OpenSim's, as
    /// UTF-8), the points named by `names_json` (a JSON array of strings), at `rate_hz`, from `data_mm`
    /// (frames × points × 3, mm). Refused: an unknown format, names that are not unique, data that is not
    /// frames × points × 3, a rate that is not positive.
    pub fn motionFile(format: &str, names_json: &str, rate_hz: f64, data_mm: &[f64]) -> Result<Vec<u8>, JsError> {
        let names: Vec<String> = serde_json::from_str(names_json)
            .map_err(|e| js(CoreError::arg("names", format!("a JSON array of strings: {e}"))))?;
        let t = crate::io::Trajectory {
            names,
            rate_hz,
            units: crate::io::Units::Mm,
            data: data_mm.to_vec(),
            warnings: Vec::new(),
            not_markers: Vec::new(),
        };
        t.validate().map_err(js)?;
        match format {
            "c3d" => crate::io::c3d::write(&t).map_err(js),
            "trc" => Ok(crate::io::trc::write(&t, "facedyn.trc").into_bytes()),
            f => Err(js(CoreError::arg("format", format!("`{f}`: c3d or trc")))),
        }
    }

    /// The dynamic state as bytes ("FDS2", node count, then little-endian f64s).
    pub fn snapshot(&self) -> Vec<u8> {
        crate::physics::snapshot::encode(&self.state)
    }

    /// The running inversion's state after its last solved frame, in `snapshot`'s format: playback can
    /// restore it (the inversion's states are the replay's, bit for bit).
    pub fn inversionSnapshot(&self) -> Result<Vec<u8>, JsError> {
        let inv = self.study.inversion().ok_or_else(|| js(CoreError::arg("inversion", "no inversion running")))?;
        Ok(crate::physics::snapshot::encode(inv.state()))
    }

    /// Restores a state saved by `snapshot` on a model of the same size.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), JsError> {
        let s = crate::physics::snapshot::decode(bytes, &self.state).map_err(js)?;
        self.state.copy_from(&s);
        // the frame's corrective follows its commands: `correctFor` (or the next step) gives them
        self.shown_features = None;
        Ok(())
    }
}

/// Points per frame as one flat array (x, y, z of each in turn), allocated once at its size: a
/// collected `flat_map` grows by doubling, up to twice its size for a 10-minute recording's frames.
pub(crate) fn xyz<P: AsRef<[DVec3]>>(frames: &[P]) -> Vec<f64> {
    let n: usize = frames.iter().map(|f| 3 * f.as_ref().len()).sum();
    let mut out = Vec::with_capacity(n);
    for p in frames.iter().flat_map(|f| f.as_ref()) {
        out.extend_from_slice(&p.to_array());
    }
    out
}
