//! Standard probes of the forward model, shared by the CLI, the tests and the benchmark:
//! per-control anatomy (displacement of landmarks under full activation) and the jaw.

use crate::error::Result;
use crate::physics::config::ModelConfig;
use crate::physics::face::Face;
use crate::physics::model::{JawPose, Model};
use crate::physics::profile::{Phase, PhaseTimer};

use glam::DVec3;
use serde::Serialize;

/// Landmarks whose motion the anatomy probe reports (MediaPipe ids).
pub const PROBE_LANDMARKS: [(&str, u32); 22] = [
    ("corner_R", 61),
    ("corner_L", 291),
    ("upper_lip", 0),
    ("upper_lip_R", 40),
    ("upper_lip_L", 270),
    ("lower_lip", 17),
    ("lower_lip_R", 181),
    ("lower_lip_L", 405),
    ("chin", 199),
    ("chin_low", 152),
    ("brow_R", 105),
    ("brow_L", 334),
    ("inner_brow_R", 107),
    ("inner_brow_L", 336),
    ("upper_lid_R", 159),
    ("upper_lid_L", 386),
    ("lower_lid_R", 145),
    ("lower_lid_L", 374),
    ("nose_wing_R", 129),
    ("nose_wing_L", 358),
    ("cheek_R", 205),
    ("cheek_L", 425),
];

/// Displacement (mm) of each probe landmark after holding one control at full command.
#[derive(Debug, Clone, Serialize)]
pub struct ControlProbe {
    /// Control index.
    pub control: usize,
    /// Control name.
    pub name: String,
    /// (landmark name, id, displacement x y z in mm).
    pub landmarks: Vec<(String, u32, [f64; 3])>,
    /// Largest epidermal displacement anywhere (mm).
    pub max_mm: f64,
}

/// Holds control `c` at `level` for `frames` frames from rest; returns epidermal displacements (m).
pub fn hold_control(face: &mut Face, c: usize, level: f64, frames: usize) -> Result<Vec<DVec3>> {
    face.reset();
    let mut cmd = vec![0.0; face.model.nc()];
    cmd[c] = level;
    for _ in 0..frames {
        face.step_frame(&cmd, 0.0)?;
    }
    let ns = face.model.ns;
    Ok((0..ns).map(|v| face.state.x[v] - face.model.rest[v]).collect())
}

/// The anatomy probe for every control at full activation held for 0.5 s.
pub fn anatomy(config: &ModelConfig) -> Result<Vec<ControlProbe>> {
    let mut face = Face::new(config)?;
    let frames = (0.5 * config.integrator.frame_rate_hz).round() as usize;
    let mut out = Vec::new();
    for c in 0..face.model.nc() {
        let d = hold_control(&mut face, c, 1.0, frames)?;
        let max_mm = d.iter().map(|v| v.length()).fold(0.0, f64::max) * 1000.0;
        out.push(ControlProbe {
            control: c,
            name: face.model.control_names()[c].clone(),
            landmarks: PROBE_LANDMARKS
                .iter()
                .map(|&(n, id)| (n.to_string(), id, (d[id as usize] * 1000.0).to_array()))
                .collect(),
            max_mm,
        });
    }
    Ok(out)
}

/// The deterministic random drive shared by the CLI (`facedyn simulate`), the benchmark and the wasm
/// agreement test: commands uniform in [0, 1] changed every frame, the jaw a bounded random walk
/// (0 … min(jaw max, 0.3 rad)). SplitMix64, so that every platform draws the same numbers.
pub fn random_drive(frames: usize, seed: u64, jaw_max: f64, nc: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut cmds = Vec::with_capacity(frames);
    let mut jaws = Vec::with_capacity(frames);
    let mut jaw: f64 = 0.0;
    for _ in 0..frames {
        let mut c = vec![0.0; nc];
        c.iter_mut().for_each(|v| *v = next());
        cmds.push(c);
        jaw = (jaw + (next() - 0.5) * 0.02).clamp(0.0, jaw_max.min(0.3));
        jaws.push(jaw);
    }
    (cmds, jaws)
}

/// A forward frame's time by phase (ms per 60 Hz frame, the mean over the frames timed, one core).
#[derive(Debug, Clone, Serialize)]
pub struct ForwardProfile {
    /// Frames timed (after 20 frames of warm-up).
    pub frames: usize,
    /// ms per frame, per phase ([`Phase::key`]).
    pub phases_ms: std::collections::BTreeMap<&'static str, f64>,
    /// Their sum: a one-core frame, with the clock's own cost in it.
    pub total_ms: f64,
}

/// Profiles `frames` frames of `model` under the benchmark's random drive (seed 7, as
/// `bench-forward` and `Engine.prepareRandomDrive`), from rest, timed by `clock` (ms).
pub fn profile_forward(model: &Model, frames: usize, clock: impl FnMut() -> f64) -> Result<ForwardProfile> {
    let (cmds, jaws) = crate::physics::probe::random_drive(frames, 7, model.jaw.range[1], model.nc());
    let mut timer = PhaseTimer::new(clock);
    let mut ws = model.workspace();
    let mut state = model.rest_state();
    for k in 0..frames.min(20) {
        model.step_frame_lapped(&mut ws, &mut state, &cmds[k], JawPose::from(jaws[k]), &mut timer)?;
    }
    state = model.rest_state();
    timer.ms = [0.0; Phase::ALL.len()];
    for k in 0..frames {
        timer.restart();
        model.step_frame_lapped(&mut ws, &mut state, &cmds[k], JawPose::from(jaws[k]), &mut timer)?;
    }
    let per = |ms: f64| ms / frames.max(1) as f64;
    let phases_ms = Phase::ALL.iter().map(|&p| (p.key(), per(timer.ms[p as usize]))).collect();
    Ok(ForwardProfile { frames, phases_ms, total_ms: per(timer.ms.iter().sum()) })
}
