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
        self.inversion = None;
        Ok(self.traj.len() as u32)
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
        use crate::inversion::track::{Constraint, Inversion, InversionOptions, Solver};
        if self.tracked.is_empty() {
            return Err(js(CoreError::arg("correspondences", "load a trajectory and set correspondences first")));
        }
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
        let nodes: Vec<u32> = self.tracked.iter().map(|t| t.1).collect();
        let rest = self.face.model.rest_state();
        self.inversion = Some(Inversion::new(&self.face.model, &rest, &nodes, &opt).map_err(js)?);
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
        match inv.solve_frame(&self.face.model, &target, 0.0).map_err(js)? {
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
        let n = cmds.len();
        let model = &self.face.model;
        let replayed = crate::inversion::track::replay(model, &model.rest_state(), cmds, &vec![0.0; n]).map_err(js)?;
        let corr = |list: &[(usize, u32)]| -> Vec<serde_json::Value> {
            list.iter()
                .map(|&(mk, node)| {
                    let a: Vec<DVec3> = (0..n).map(|k| self.traj[k][mk] * 1000.0).collect();
                    let b: Vec<DVec3> = (0..n).map(|k| replayed[k][node as usize] * 1000.0).collect();
                    let rho = if n > 2 && a.iter().all(|p| p.is_finite()) { crate::metrics::corr3(&a, &b) } else { f64::NAN };
                    serde_json::json!({"marker": self.marker_names[mk], "node": node, "rho": if rho.is_finite() { serde_json::json!(rho) } else { serde_json::Value::Null }})
                })
                .collect()
        };
        let rms: Vec<f64> = inv.result.reports.iter().map(|r| r.rms_mm).collect();
        let tracked_mm: Vec<Vec<DVec3>> = self.tracked.iter().map(|&(mk, _)| (0..n).map(|k| self.traj[k][mk] * 1000.0).filter(|p| p.is_finite()).collect()).collect();
        let table3 = if n > 1 { serde_json::to_value(crate::metrics::rms_summary(&rms, &tracked_mm)).ok() } else { None };
        Ok(serde_json::json!({
            "frames": n, "total_frames": self.traj.len(), "evals": inv.result.evals, "stopped": inv.result.stopped,
            "rms_mm": rms, "table3": table3, "tracked": corr(&self.tracked), "held_out": corr(&self.held_out),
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
        let s = &self.face.state;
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
