//! The JavaScript surface: one [`Engine`] type (feature `wasm`).
//!
//! Boundary contract (mirrored in `web/src/worker/protocol.ts`):
//! - control plane as JSON strings (`new Engine(configJson)`, `infoJson()`, `defaultConfigJson()`);
//! - data plane as typed arrays: `triangleIndices()` → Uint32Array (3 per triangle, epidermal vertex
//!   ids); `writePositions(out)` fills a caller's Float32Array with the epidermal vertices, x y z per
//!   vertex, in metres; `writePositionsF64(out)` the same in Float64Array (tests);
//!   `writeMuscleLines(out)` fills 6 floats per muscle segment (start xyz, end xyz) and returns the
//!   segment count; `muscleSegmentOwners()` gives the muscle index of each segment;
//!   `activations()` → Float64Array of the 7 filtered activities;
//! - `stepFrame(commands: Float64Array(7), jawAngleRad)` simulates one data frame;
//! - `snapshot()` → Uint8Array and `restore(bytes)` save and restore the dynamic state.
//!
//! Every error is a JS `Error` carrying [`CoreError`]'s message; nothing here panics on user input.
#![allow(non_snake_case)]

use crate::config::ModelConfig;
use crate::error::CoreError;
use crate::face::Face;
use crate::integrator::{State, NC};
use glam::DVec3;
use wasm_bindgen::prelude::*;

fn js(e: CoreError) -> JsError {
    JsError::new(&e.to_string())
}

/// The face model with its current state, driven from JavaScript (one per worker).
#[wasm_bindgen]
pub struct Engine {
    face: Face,
    drive: (Vec<[f64; NC]>, Vec<f64>),
    /// Loaded trajectory: per frame, per marker, position (m, model frame; NaN = missing).
    traj: Vec<Vec<DVec3>>,
    marker_names: Vec<String>,
    rate_hz: f64,
    /// (marker index, epidermal node) pairs used in the inversion and held out of it.
    tracked: Vec<(usize, u32)>,
    held_out: Vec<(usize, u32)>,
    /// Jaw angle per loaded frame (rad).
    jaw: Vec<f64>,
    /// The last imported recording (file units), kept so that `prepare` can be re-run with new options.
    raw: Option<crate::io::Trajectory>,
    inversion: Option<crate::inversion::track::Inversion>,
}

/// Correspondences as sent by the UI.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Correspondences {
    tracked: Vec<(usize, u32)>,
    #[serde(default, rename = "heldOut")]
    held_out: Vec<(usize, u32)>,
}

const SNAPSHOT_MAGIC: &[u8; 4] = b"FDS1";

#[wasm_bindgen]
impl Engine {
    /// Builds the model from a JSON config (`{"version":1}` is the default face).
    #[wasm_bindgen(constructor)]
    pub fn new(config_json: &str) -> Result<Engine, JsError> {
        let cfg = ModelConfig::from_json(config_json).map_err(js)?;
        Ok(Engine {
            face: Face::new(&cfg).map_err(js)?,
            drive: (Vec::new(), Vec::new()),
            traj: Vec::new(),
            marker_names: Vec::new(),
            rate_hz: 0.0,
            tracked: Vec::new(),
            held_out: Vec::new(),
            jaw: Vec::new(),
            raw: None,
            inversion: None,
        })
    }

    /// The full default config as JSON (every parameter with its default value).
    pub fn defaultConfigJson() -> String {
        serde_json::to_string(&ModelConfig::default()).unwrap_or_default()
    }

    /// Model counts and settings as JSON (see `ModelInfo`).
    pub fn infoJson(&self) -> String {
        serde_json::to_string(&self.face.model.info()).unwrap_or_default()
    }

    /// Epidermal vertex count (length of `writePositions`'s array is 3 × this).
    pub fn vertexCount(&self) -> u32 {
        self.face.model.ns as u32
    }

    /// Triangle indices of the epidermis, 3 per triangle.
    pub fn triangleIndices(&self) -> Vec<u32> {
        self.face.model.surface.triangles.iter().flatten().copied().collect()
    }

    /// Texture coordinates, 2 per epidermal vertex.
    pub fn uvs(&self) -> Vec<f32> {
        self.face.model.surface.uv.iter().flat_map(|u| [u[0] as f32, u[1] as f32]).collect()
    }

    /// Simulates one data frame with 7 commands and the jaw angle (rad) reached at its end.
    pub fn stepFrame(&mut self, commands: &[f64], jaw_angle_rad: f64) -> Result<(), JsError> {
        self.face.step_frame(commands, jaw_angle_rad).map_err(js)
    }

    /// Runs the shared deterministic random drive (see `probe::random_drive`) for `frames` frames from rest.
    pub fn simulateRandom(&mut self, frames: u32, seed: u32) -> Result<(), JsError> {
        self.face.reset();
        let (cmds, jaws) = crate::probe::random_drive(frames as usize, seed as u64, self.face.model.jaw.range[1]);
        for k in 0..frames as usize {
            self.face.step_frame(&cmds[k], jaws[k]).map_err(js)?;
        }
        Ok(())
    }

    /// Prepares the shared random drive for `stepPrepared` (benchmarks time each frame from JS).
    pub fn prepareRandomDrive(&mut self, frames: u32, seed: u32) {
        self.drive = crate::probe::random_drive(frames as usize, seed as u64, self.face.model.jaw.range[1]);
    }

    /// Steps frame `k` of the prepared drive.
    pub fn stepPrepared(&mut self, k: u32) -> Result<(), JsError> {
        let k = k as usize;
        if k >= self.drive.0.len() {
            return Err(js(CoreError::arg("k", format!("the prepared drive has {} frames", self.drive.0.len()))));
        }
        let (c, j) = (self.drive.0[k], self.drive.1[k]);
        self.face.step_frame(&c, j).map_err(js)
    }

    /// Runs the paper's Experiment 1 (`solver`: "powell" | "gauss-newton"; `constraint`: "none" |
    /// "positive" | "bounds") and returns its report as JSON (Tables I–III, evaluations per frame).
    pub fn experiment1Json(solver: &str, constraint: &str) -> Result<String, JsError> {
        use crate::inversion::track::{Constraint, InversionOptions, Solver};
        let s = match solver {
            "powell" => Solver::Powell,
            "gauss-newton" => Solver::GaussNewton,
            o => return Err(js(CoreError::arg("solver", format!("expected powell or gauss-newton, got `{o}`")))),
        };
        let c = match constraint {
            "none" => Constraint::None,
            "positive" => Constraint::Positive,
            "bounds" => Constraint::Bounds,
            o => return Err(js(CoreError::arg("constraint", format!("expected none, positive or bounds, got `{o}`")))),
        };
        let r = crate::experiment::experiment1(&InversionOptions::new(s, c)).map_err(js)?;
        serde_json::to_string(&r).map_err(|e| JsError::new(&e.to_string()))
    }

    /// Loads a marker trajectory already in the model's frame: `data` is frames × markers × 3 (metres;
    /// NaN = missing), `names_json` a JSON array of marker names, `rate_hz` the frame rate (it must be the
    /// model's, see `infoJson().frame_rate_hz`). Clears correspondences and any inversion.
    pub fn loadTrajectory(&mut self, data: &[f64], names_json: &str, rate_hz: f64) -> Result<u32, JsError> {
        let names: Vec<String> = serde_json::from_str(names_json).map_err(|e| js(CoreError::arg("names", e.to_string())))?;
        let m = names.len();
        if m == 0 {
            return Err(js(CoreError::arg("names", "no marker")));
        }
        if data.is_empty() || data.len() % (3 * m) != 0 {
            return Err(js(CoreError::arg("data", format!("{} values is not frames × {m} markers × 3", data.len()))));
        }
        let model_rate = self.face.model.config.integrator.frame_rate_hz;
        if !(rate_hz.is_finite() && (rate_hz - model_rate).abs() < 1e-9) {
            return Err(js(CoreError::arg("rate_hz", format!("{rate_hz} Hz; the model runs at {model_rate} Hz (resample first)"))));
        }
        if let Some(i) = data.iter().position(|v| v.is_infinite()) {
            return Err(js(CoreError::arg("data", format!("value {i} is infinite"))));
        }
        self.traj = data.chunks(3 * m).map(|f| f.chunks(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect()).collect();
        self.marker_names = names;
        self.rate_hz = rate_hz;
        self.tracked.clear();
        self.held_out.clear();
        self.jaw = vec![0.0; self.traj.len()];
        self.inversion = None;
        Ok(self.traj.len() as u32)
    }

    /// Imports a marker file's bytes (`format`: "auto" sniffs the content; or c3d, trc, ndi, ndi-float,
    /// csv; `rate_hz` > 0 is used for a CSV without a time column). Returns the summary JSON (format,
    /// markers, frames, rate, units, missing samples, names, warnings, gaps). The recording is kept for
    /// `prepare`; what was loaded before stays until `prepare` succeeds. Errors name line, column or byte.
    pub fn importFile(&mut self, bytes: &[u8], format: &str, rate_hz: f64) -> Result<String, JsError> {
        let f = crate::io::Format::parse(format).map_err(js)?;
        let csv = crate::io::csv::CsvOptions { rate_hz: if rate_hz > 0.0 && rate_hz.is_finite() { Some(rate_hz) } else { None }, units: None };
        let (fmt, t) = crate::io::read_bytes(bytes, f, &csv).map_err(js)?;
        let mut v = crate::io::summary_json(fmt, &t);
        v["gaps"] = serde_json::to_value(crate::io::prepare::find_gaps(&t)).unwrap_or_default();
        self.raw = Some(t);
        Ok(v.to_string())
    }

    /// Prepares the imported recording (`PrepareOptions` JSON, `{}` = defaults: no head correction, the
    /// model's rate, least-squares registration, suggested correspondences) and loads it as the
    /// inversion target with the suggested tracked / held-out markers and the jaw angles. Returns the
    /// report JSON (steps, head-fit residual per frame, gaps, registration, correspondences with roles,
    /// warnings). On error nothing loaded before is lost.
    pub fn prepare(&mut self, options_json: &str) -> Result<String, JsError> {
        let raw = self.raw.as_ref().ok_or_else(|| js(CoreError::arg("prepare", "import a file first")))?;
        let de = &mut serde_json::Deserializer::from_str(options_json);
        let o: crate::io::prepare::PrepareOptions = serde_path_to_error::deserialize(de).map_err(|e| js(CoreError::arg(&format!("options.{}", e.path()), e.inner().to_string())))?;
        let p = crate::io::prepare::prepare(raw, &self.face.model, &o).map_err(js)?;
        let model_rate = self.face.model.config.integrator.frame_rate_hz;
        if (p.rate_hz - model_rate).abs() > 1e-9 {
            return Err(js(CoreError::arg("rate_hz", format!("{} Hz; the model runs at {model_rate} Hz", p.rate_hz))));
        }
        self.traj = (0..p.frames).map(|f| p.frame(f)).collect();
        self.marker_names = p.names.clone();
        self.rate_hz = p.rate_hz;
        self.tracked = p.pairs(crate::io::prepare::Role::Tracked);
        self.held_out = p.pairs(crate::io::prepare::Role::HeldOut);
        self.jaw = p.jaw.clone();
        self.inversion = None;
        Ok(p.report_json().to_string())
    }

    /// Loads Experiment 1's synthetic recording (the demo): 36 frames of the triangle wave on all
    /// muscles, markers on 11 tracked nodes (right side and midline) and 8 held-out nodes (left side),
    /// named `n<id>`, jaw at rest. Returns `{"frames", "names", "tracked", "heldOut", "synthetic"}` (the
    /// synthetic commands, frames × 7, for Table I).
    pub fn loadExperiment1(&mut self) -> Result<String, JsError> {
        use crate::experiment::{synthetic_recording, HELD_OUT, TRACKED};
        let (synth, markers) = synthetic_recording(&self.face.model).map_err(js)?;
        self.traj = markers;
        self.marker_names = TRACKED.iter().chain(HELD_OUT.iter()).map(|n| format!("n{n}")).collect();
        self.rate_hz = self.face.model.config.integrator.frame_rate_hz;
        self.tracked = TRACKED.iter().enumerate().map(|(k, &n)| (k, n)).collect();
        self.held_out = HELD_OUT.iter().enumerate().map(|(k, &n)| (TRACKED.len() + k, n)).collect();
        self.jaw = vec![0.0; self.traj.len()];
        self.inversion = None;
        Ok(serde_json::json!({"frames": self.traj.len(), "names": self.marker_names, "tracked": self.tracked, "heldOut": self.held_out, "synthetic": synth}).to_string())
    }

    /// Fills `out` (3 × vertexCount) with the epidermis of the running inversion's last solved frame.
    pub fn writeInversionPositions(&self, out: &mut [f32]) -> Result<(), JsError> {
        let ns = self.face.model.ns;
        let Some(inv) = self.inversion.as_ref() else { return Err(js(CoreError::arg("inversion", "no inversion running"))) };
        if out.len() != 3 * ns {
            return Err(js(CoreError::arg("out", format!("expected {} values, got {}", 3 * ns, out.len()))));
        }
        for (v, p) in inv.state().x[..ns].iter().enumerate() {
            out[3 * v] = p.x as f32;
            out[3 * v + 1] = p.y as f32;
            out[3 * v + 2] = p.z as f32;
        }
        Ok(())
    }

    /// The loaded targets (model frame, metres), frames × markers × 3, NaN = missing.
    pub fn targets(&self) -> Vec<f64> {
        self.traj.iter().flat_map(|f| f.iter().flat_map(|p| p.to_array())).collect()
    }

    /// Fills `out` (Float32Array, frames × markers × 3) with the loaded targets (m, NaN = missing),
    /// without the intermediate Float64Array of `targets()` (35 MB for a 10-minute recording).
    pub fn writeTargetsF32(&self, out: &mut [f32]) -> Result<(), JsError> {
        let n: usize = self.traj.iter().map(|f| 3 * f.len()).sum();
        if out.len() != n {
            return Err(js(CoreError::arg("out", format!("expected {n} values, got {}", out.len()))));
        }
        let mut i = 0;
        for p in self.traj.iter().flatten() {
            out[i] = p.x as f32;
            out[i + 1] = p.y as f32;
            out[i + 2] = p.z as f32;
            i += 3;
        }
        Ok(())
    }

    /// Number of markers of the loaded targets.
    pub fn markerCount(&self) -> usize {
        self.marker_names.len()
    }

    /// The jaw angle per loaded frame (rad).
    pub fn jawSeries(&self) -> Vec<f64> {
        self.jaw.clone()
    }

    /// Sets the jaw angle per loaded frame (rad; length = frames), e.g. from a stimulus link.
    pub fn setJawSeries(&mut self, jaw: &[f64]) -> Result<(), JsError> {
        if jaw.len() != self.traj.len() {
            return Err(js(CoreError::arg("jaw", format!("{} angles for {} frames", jaw.len(), self.traj.len()))));
        }
        if let Some(i) = jaw.iter().position(|v| !v.is_finite()) {
            return Err(js(CoreError::arg("jaw", format!("angle {i} is not finite"))));
        }
        self.jaw = jaw.to_vec();
        self.inversion = None;
        Ok(())
    }

    /// Sets `{"tracked": [[marker, node], ...], "heldOut": [[marker, node], ...]}` (epidermal node ids).
    pub fn setCorrespondences(&mut self, json: &str) -> Result<(), JsError> {
        let c: Correspondences = serde_json::from_str(json).map_err(|e| js(CoreError::arg("correspondences", e.to_string())))?;
        let m = self.marker_names.len();
        let ns = self.face.model.ns as u32;
        for (list, what) in [(&c.tracked, "tracked"), (&c.held_out, "heldOut")] {
            for &(mk, node) in list.iter() {
                if mk >= m {
                    return Err(js(CoreError::arg(what, format!("marker {mk} does not exist ({m} markers loaded)"))));
                }
                if node >= ns {
                    return Err(js(CoreError::arg(what, format!("node {node} is not an epidermal node (0..{ns})"))));
                }
            }
        }
        if c.tracked.is_empty() {
            return Err(js(CoreError::arg("tracked", "at least one tracked marker is needed")));
        }
        self.tracked = c.tracked;
        self.held_out = c.held_out;
        self.inversion = None;
        Ok(())
    }

    /// Starts an inversion from rest with options JSON (`InversionOptions` fields; `{}` or
    /// `{"solver":"gauss-newton","constraint":"bounds"}` for the defaults).
    pub fn startInversion(&mut self, options_json: &str) -> Result<(), JsError> {
        use crate::inversion::track::Inversion;
        if self.tracked.is_empty() {
            return Err(js(CoreError::arg("correspondences", "load a trajectory and set correspondences first")));
        }
        let opt = inversion_options(options_json)?;
        let nodes: Vec<u32> = self.tracked.iter().map(|t| t.1).collect();
        let rest = self.face.model.rest_state();
        self.inversion = Some(Inversion::new(&self.face.model, &rest, &nodes, &opt).map_err(js)?);
        Ok(())
    }

    /// Starts an inversion that continues one interrupted after `done.length / 7` frames (`done`: the
    /// solved commands, frames × 7): they are replayed and the next `invertNextFrame` solves the frame
    /// after them. Same options as `startInversion`.
    pub fn resumeInversion(&mut self, options_json: &str, done: &[f64]) -> Result<(), JsError> {
        if self.tracked.is_empty() {
            return Err(js(CoreError::arg("correspondences", "load a trajectory and set correspondences first")));
        }
        let opt = inversion_options(options_json)?;
        if done.len() % NC != 0 {
            return Err(js(CoreError::arg("done", format!("{} values is not frames × {NC}", done.len()))));
        }
        let cmds: Vec<[f64; NC]> = done.chunks(NC).map(|c| std::array::from_fn(|i| c[i])).collect();
        let nodes: Vec<u32> = self.tracked.iter().map(|t| t.1).collect();
        let targets = crate::pipeline::targets(&self.traj, &self.tracked);
        let rest = self.face.model.rest_state();
        self.inversion = Some(crate::inversion::track::Inversion::resume(&self.face.model, &rest, &nodes, &opt, &cmds, &targets, &self.jaw).map_err(js)?);
        Ok(())
    }

    /// Inverts the next frame; returns its report as JSON, or "null" when every frame is done or the run
    /// stopped (see `inversionReportJson().stopped`).
    pub fn invertNextFrame(&mut self) -> Result<String, JsError> {
        let Some(inv) = self.inversion.as_mut() else {
            return Err(js(CoreError::arg("inversion", "call startInversion first")));
        };
        let k = inv.result.commands.len();
        if k >= self.traj.len() || inv.stopped() {
            return Ok("null".into());
        }
        let target: Vec<DVec3> = self.tracked.iter().map(|&(mk, _)| self.traj[k][mk]).collect();
        let jaw = self.jaw.get(k).copied().unwrap_or(0.0);
        match inv.solve_frame(&self.face.model, &target, jaw).map_err(js)? {
            Some(rep) => serde_json::to_string(&rep).map_err(|e| JsError::new(&e.to_string())),
            None => Ok("null".into()),
        }
    }

    /// The solved commands so far, frames × 7.
    pub fn inversionCommands(&self) -> Vec<f64> {
        self.inversion.as_ref().map(|i| i.result.commands.iter().flatten().copied().collect()).unwrap_or_default()
    }

    /// Replays the solved commands and reports, as JSON: per-frame RMS (mm), the Table III summary, the 3-D
    /// correlation (eq. 7) of every tracked and held-out marker, evaluations, and why the run stopped.
    pub fn inversionReportJson(&self) -> Result<String, JsError> {
        let Some(inv) = self.inversion.as_ref() else {
            return Err(js(CoreError::arg("inversion", "call startInversion first")));
        };
        let cmds = &inv.result.commands;
        let rms: Vec<f64> = inv.result.reports.iter().map(|r| r.rms_mm).collect();
        let ev = crate::pipeline::evaluate(&self.face.model, &self.traj, &self.marker_names, &self.jaw, cmds, &rms, &self.tracked, &self.held_out).map_err(js)?;
        Ok(serde_json::json!({
            "frames": cmds.len(), "total_frames": self.traj.len(), "evals": inv.result.evals, "stopped": inv.result.stopped,
            "rms_mm": rms, "table3": ev.table3, "tracked": ev.tracked, "held_out": ev.held_out,
            "mean_rho_tracked": ev.mean_rho_tracked, "mean_rho_held_out": ev.mean_rho_held_out,
        })
        .to_string())
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.face.reset();
    }

    /// Frames simulated since rest.
    pub fn frame(&self) -> f64 {
        self.face.state.frame as f64
    }

    /// Current jaw angle (rad).
    pub fn jawAngle(&self) -> f64 {
        self.face.state.jaw
    }

    /// Filtered activity M of the 7 controls.
    pub fn activations(&self) -> Vec<f64> {
        self.face.state.act.to_vec()
    }

    /// Fills `out` (length 3 × vertexCount) with the epidermal positions in metres.
    pub fn writePositions(&self, out: &mut [f32]) -> Result<(), JsError> {
        let ns = self.face.model.ns;
        if out.len() != 3 * ns {
            return Err(js(CoreError::arg("out", format!("expected a Float32Array of {} values, got {}", 3 * ns, out.len()))));
        }
        for (v, p) in self.face.state.x[..ns].iter().enumerate() {
            out[3 * v] = p.x as f32;
            out[3 * v + 1] = p.y as f32;
            out[3 * v + 2] = p.z as f32;
        }
        Ok(())
    }

    /// Like `writePositions`, in f64 (for exact comparisons).
    pub fn writePositionsF64(&self, out: &mut [f64]) -> Result<(), JsError> {
        let ns = self.face.model.ns;
        if out.len() != 3 * ns {
            return Err(js(CoreError::arg("out", format!("expected a Float64Array of {} values, got {}", 3 * ns, out.len()))));
        }
        for (v, p) in self.face.state.x[..ns].iter().enumerate() {
            out[3 * v..3 * v + 3].copy_from_slice(&p.to_array());
        }
        Ok(())
    }

    /// Number of muscle line segments (origin→insertion, or one per chain link).
    pub fn muscleSegmentCount(&self) -> u32 {
        self.face.model.muscle_segments(&self.face.state.x).len() as u32
    }

    /// Muscle index of each segment.
    pub fn muscleSegmentOwners(&self) -> Vec<u32> {
        self.face.model.muscle_segments(&self.face.state.x).iter().map(|s| s.0 as u32).collect()
    }

    /// Fills `out` (6 floats per segment) with the segments' end points; returns the segment count.
    pub fn writeMuscleLines(&self, out: &mut [f32]) -> Result<u32, JsError> {
        let segs = self.face.model.muscle_segments(&self.face.state.x);
        if out.len() != 6 * segs.len() {
            return Err(js(CoreError::arg("out", format!("expected {} values, got {}", 6 * segs.len(), out.len()))));
        }
        for (k, (_, a, b)) in segs.iter().enumerate() {
            for (c, v) in a.to_array().iter().chain(b.to_array().iter()).enumerate() {
                out[6 * k + c] = *v as f32;
            }
        }
        Ok(segs.len() as u32)
    }

    /// The dynamic state as bytes ("FDS1", node count, then little-endian f64s).
    pub fn snapshot(&self) -> Vec<u8> {
        encode_state(&self.face.state)
    }

    /// The running inversion's state after its last solved frame, in `snapshot`'s format: playback can
    /// restore it (the inversion's states are the replay's, bit for bit).
    pub fn inversionSnapshot(&self) -> Result<Vec<u8>, JsError> {
        let inv = self.inversion.as_ref().ok_or_else(|| js(CoreError::arg("inversion", "no inversion running")))?;
        Ok(encode_state(inv.state()))
    }

    /// Restores a state saved by `snapshot` on a model of the same size.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), JsError> {
        let n = self.face.state.x.len();
        let want = 16 + n * 48 + 8 * (3 * NC + 1);
        let bad = |r: String| js(CoreError::Decode { what: "snapshot".into(), reason: r });
        if bytes.len() < 16 || &bytes[..4] != SNAPSHOT_MAGIC {
            return Err(bad("not a facedyn snapshot (bad magic)".into()));
        }
        let count = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]) as usize;
        if count != n || bytes.len() != want {
            return Err(bad(format!("snapshot has {count} nodes and {} bytes; this model needs {n} nodes and {want} bytes", bytes.len())));
        }
        let mut frame = [0u8; 8];
        frame.copy_from_slice(&bytes[8..16]);
        let mut off = 16;
        let mut get = || {
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[off..off + 8]);
            off += 8;
            f64::from_le_bytes(b)
        };
        let mut s = State { frame: u64::from_le_bytes(frame), ..self.face.state.clone() };
        for k in 0..2 * n {
            let p = DVec3::new(get(), get(), get());
            if k < n {
                s.x[k] = p;
            } else {
                s.v[k - n] = p;
            }
        }
        for k in 0..NC {
            s.filt_y[k] = get();
            s.act[k] = get();
            s.command[k] = get();
        }
        s.jaw = get();
        if s.x.iter().chain(&s.v).any(|p| !p.is_finite()) {
            return Err(bad("snapshot holds non-finite values".into()));
        }
        self.face.restore(&s);
        Ok(())
    }
}

/// `InversionOptions` from the UI's JSON (`solver`, `constraint`, `w_size`, `w_change`; `{}` = defaults).
fn inversion_options(options_json: &str) -> Result<crate::inversion::track::InversionOptions, JsError> {
    use crate::inversion::track::{Constraint, InversionOptions, Solver};
    let v: serde_json::Value = serde_json::from_str(options_json).map_err(|e| js(CoreError::arg("options", e.to_string())))?;
    let solver: Solver = serde_json::from_value(v.get("solver").cloned().unwrap_or(serde_json::json!("gauss-newton"))).map_err(|e| js(CoreError::arg("options.solver", e.to_string())))?;
    let constraint: Constraint = serde_json::from_value(v.get("constraint").cloned().unwrap_or(serde_json::json!("bounds"))).map_err(|e| js(CoreError::arg("options.constraint", e.to_string())))?;
    let mut opt = InversionOptions::new(solver, constraint);
    if let Some(w) = v.get("w_size").and_then(|x| x.as_f64()) {
        opt.w_size = w;
    }
    if let Some(w) = v.get("w_change").and_then(|x| x.as_f64()) {
        opt.w_change = w;
    }
    Ok(opt)
}

fn encode_state(s: &State) -> Vec<u8> {
    let mut out = Vec::with_capacity(16 + s.x.len() * 48 + 8 * (3 * NC + 2));
    out.extend_from_slice(SNAPSHOT_MAGIC);
    out.extend_from_slice(&(s.x.len() as u32).to_le_bytes());
    out.extend_from_slice(&s.frame.to_le_bytes());
    let mut put = |v: f64| out.extend_from_slice(&v.to_le_bytes());
    for p in s.x.iter().chain(&s.v) {
        put(p.x);
        put(p.y);
        put(p.z);
    }
    for k in 0..NC {
        put(s.filt_y[k]);
        put(s.act[k]);
        put(s.command[k]);
    }
    put(s.jaw);
    out
}
