//! The per-frame dynamic inversion (PM section I.C, eqs. 3–4) and its frame loop.
//!
//! For frame k the saved state S_k is restored, one data frame is simulated with trial commands, and
//! the cost is E = Σ |n_i − m_i|² over the tracked nodes with a marker in that frame (a missing marker,
//! NaN, drops out), plus optional regularisation w_a Σ u² + w_d Σ (u − u_prev)² (weights in m², default
//! 0: the paper's cost). The previous frame's answer seeds the next; rest seeds the first. Frames are
//! numbered from 0 everywhere.

pub use super::options::{Constraint, InversionOptions, Solver, REAL_W_CHANGE, REAL_W_SIZE};
use super::Termination;
use crate::error::{CoreError, Result};
use crate::physics::integrator::{State, Workspace};
use crate::physics::model::{JawPose, Model};
use glam::DVec3;
use serde::Serialize;
use std::collections::VecDeque;

/// One frame's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct FrameReport {
    /// Data frame index (0-based).
    pub frame: usize,
    /// √(E/N) in mm over the tracked markers present.
    pub rms_mm: f64,
    /// Simulations of one frame spent on it.
    pub evals: usize,
    /// Solver iterations.
    pub iters: usize,
    /// Why the solver stopped on this frame.
    pub termination: Termination,
    /// The commands found (empty in a run's stored reports, [`InversionResult::reports`]: the run
    /// keeps them once, in [`InversionResult::commands`]).
    pub commands: Vec<f64>,
    /// The jaw angle solved with them (rad), when the inversion solves the jaw.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jaw_rad: Option<f64>,
    /// The frame's RMS over the tracked markers present in the **talker's** mm, with a profile's
    /// corrective added — the evaluation's figure for the frame (`Evaluation::frame_rms_mm`), set by the
    /// study that solved it (`rms_mm` is the solver's, in the targets' space: the model's mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rms_talker_mm: Option<f64>,
    /// The first frame a rewind solved again before this one (`rewind.rs`): what the caller recorded of
    /// the frames from it on (a trail, snapshots, progress) is out of date, the run's results are not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rewound_from: Option<usize>,
}

/// Why a run ended before its last frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// The simulation failed at `frame` from the previous frame's commands, and from every recovery
    /// seed after them (halfway to rest, rest): what the frames before left (the muscles' filtered
    /// activation, the jaw's pose) cannot be carried through the frame.
    DivergedAtSeed {
        /// Frame (0-based).
        frame: usize,
        /// Largest |command| of the seed.
        largest_command: f64,
    },
    /// The frame's fit passed a divergence limit.
    Diverged {
        /// Frame (0-based).
        frame: usize,
        /// Its RMS (mm).
        rms_mm: f64,
        /// Its largest |command|.
        largest_command: f64,
        /// The limits (mm, command).
        limits: (f64, f64),
    },
    /// The caller cancelled after `frames` frames.
    Cancelled {
        /// Frames solved.
        frames: usize,
    },
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Stop::DivergedAtSeed { frame, largest_command } => write!(
                f,
                "the inversion diverged at frame {frame}: the simulation fails there from the previous frame's commands (largest |command| {largest_command:.3e}) and from every safer start tried after them, rest included — the activation and the jaw's pose the frames before left cannot be carried through it (a take whose jaw reaches its protrusion or lateral bounds may run with the jaw's rotation alone: --jaw-dof 1, in the page jaw motion \"turn only\"); the {frame} frames before it are kept"
            ),
            Stop::Diverged { frame, rms_mm, largest_command, limits } => write!(
                f,
                "the inversion diverged at frame {frame}: RMS {rms_mm:.3e} mm, largest |command| {largest_command:.3e} (limits {} mm, {}); the {frame} frames before it are kept",
                limits.0, limits.1
            ),
            Stop::Cancelled { frames } => write!(f, "cancelled after {frames} frames"),
        }
    }
}

impl Stop {
    /// The stop of a run that began at frame `from` of a recording, in the recording's frames; a stop
    /// before `kept_from` (in a warm-up whose frames are dropped) is reported at `kept_from`, the frames
    /// before which are the ones kept.
    pub fn offset(&self, from: usize, kept_from: usize) -> Stop {
        let at = |f: usize| (from + f).max(kept_from);
        match self.clone() {
            Stop::DivergedAtSeed { frame, largest_command } => {
                Stop::DivergedAtSeed { frame: at(frame), largest_command }
            }
            Stop::Diverged { frame, rms_mm, largest_command, limits } => {
                Stop::Diverged { frame: at(frame), rms_mm, largest_command, limits }
            }
            Stop::Cancelled { frames } => Stop::Cancelled { frames: at(frames) },
        }
    }
}

impl Serialize for Stop {
    /// As its message (what the UI shows).
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// A whole inversion.
#[derive(Debug, Clone, Default, Serialize)]
pub struct InversionResult {
    /// Commands per frame solved (as many as frames completed).
    pub commands: Vec<Vec<f64>>,
    /// Per-frame reports, their `commands` left empty (they are `commands`: a second copy was 5.8 MB of
    /// a 10-minute run, which a browser's module memory keeps for good).
    pub reports: Vec<FrameReport>,
    /// Total one-frame simulations.
    pub evals: usize,
    /// Why the run stopped early, if it did (divergence, cancel); serialised as its message.
    pub stopped: Option<Stop>,
    /// Frames that failed from their usual seed and were solved from a safer one, in order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub recoveries: Vec<Recovery>,
}

/// A frame recovered: it failed from its usual seed (`cause`) and was solved from `seed`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recovery {
    /// Frame (0-based; in the recording's frames once a segment's result is stitched).
    pub frame: usize,
    /// The seed that solved it: `previous answer`, `halfway to rest` or `rest`; or a rewind's account
    /// of itself (`rewound N frames: …`, `rewind.rs`).
    pub seed: String,
    /// Why the usual seed failed.
    pub cause: String,
}

/// Marker targets in the model's frame: for each frame, one position per tracked node (NaN = missing),
/// and the jaw angle (rad).
pub struct Targets<'a> {
    /// Tracked node ids (epidermal nodes).
    pub nodes: &'a [u32],
    /// Per frame, per tracked node, the marker position (m).
    pub positions: &'a [Vec<DVec3>],
    /// Per frame, the jaw angle at its end (rad).
    pub jaw: &'a [JawPose],
}

/// RMS (mm) of `nodes` of `s` against `target` (NaN = missing, dropped); 0 with no marker present.
pub fn frame_rms_mm(s: &State, nodes: &[u32], target: &[DVec3]) -> f64 {
    let at: Vec<DVec3> = nodes.iter().map(|&v| s.x[v as usize]).collect();
    crate::math::metrics::rms_between(target, &at).map_or(0.0, |r| r * 1000.0)
}

/// A frame as it was about to be solved: its start, the solver's variables, its targets and jaw.
#[derive(Debug, Clone)]
pub(super) struct Start {
    pub(super) frame: usize,
    pub(super) state: State,
    pub(super) u: Vec<f64>,
    pub(super) target: Vec<DVec3>,
    pub(super) jaw: JawPose,
}

/// The stretch being solved again under a ceiling.
#[derive(Debug, Clone)]
pub(super) struct Ceiling {
    /// index into the ceilings tried (`rewind.rs`)
    pub(super) level: usize,
    /// the last frame it holds for
    pub(super) until: usize,
    /// the commands' upper bound meanwhile (the options keep their own)
    pub(super) value: f64,
}

/// The run as it was before its first rewind: put back if the rewinds fail too.
#[derive(Debug, Clone)]
pub(super) struct Before {
    pub(super) commands: Vec<Vec<f64>>,
    pub(super) reports: Vec<FrameReport>,
    pub(super) recoveries: Vec<Recovery>,
    pub(super) cur: State,
}

/// A rewind's memory (`rewind.rs`): the last frames' starts, the active ceiling, what was solved again.
#[derive(Debug, Clone, Default)]
pub(super) struct Rewinds {
    pub(super) starts: VecDeque<Start>,
    pub(super) ceiling: Option<Ceiling>,
    pub(super) before: Option<Before>,
    /// The frames solved again since the caller last took them: each frame's positions of every node.
    pub(super) resolved: Vec<(usize, Vec<DVec3>)>,
}

/// A running inversion: solves one frame per call (so that a worker can report progress and cancel
/// between frames), seeding each frame with the previous answer.
#[derive(Debug, Clone)]
pub struct Inversion {
    pub(super) opt: InversionOptions,
    pub(super) nodes: Vec<u32>,
    pub(super) ws: Workspace,
    pub(super) cur: State,
    pub(super) trial: State,
    pub(super) best: State,
    pub(super) u: Vec<f64>,
    pub(super) jac: Option<Vec<f64>>,
    pub(super) direc: Option<Vec<Vec<f64>>>,
    pub(super) done: bool,
    /// The last frames' starts and the active ceiling, for a rewind (`rewind.rs`).
    pub(super) rewinds: Rewinds,
    /// Everything solved so far.
    pub result: InversionResult,
}

impl Inversion {
    /// Starts an inversion of the tracked epidermal `nodes` from `start` (usually rest).
    pub fn new(model: &Model, start: &State, nodes: &[u32], opt: &InversionOptions) -> Result<Self> {
        if nodes.is_empty() {
            return Err(CoreError::arg("nodes", "at least one tracked node is needed"));
        }
        if let Some(n) = nodes.iter().find(|&&n| n as usize >= model.ns) {
            return Err(CoreError::arg("nodes", format!("node {n} is not an epidermal node (0..{})", model.ns)));
        }
        opt.validate()?;
        Ok(Inversion {
            opt: opt.clone(),
            nodes: nodes.to_vec(),
            ws: model.workspace(),
            cur: start.clone(),
            trial: start.clone(),
            best: start.clone(),
            // the commands, then (a solved jaw) its variable at ½: still
            u: if opt.solve_jaw == Some(true) {
                [vec![0.0; model.nc()], vec![0.5]].concat()
            } else {
                vec![0.0; model.nc()]
            },
            jac: None,
            direc: None,
            done: false,
            rewinds: Default::default(),
            result: InversionResult {
                commands: Vec::new(),
                reports: Vec::new(),
                evals: 0,
                stopped: None,
                recoveries: Vec::new(),
            },
        })
    }

    /// Resumes a run whose first frames were solved before (e.g. an inversion interrupted by a page
    /// reload): replays `done` commands with their jaw angles and targets, recording each frame's RMS,
    /// so that the next `solve_frame` continues from the same state and seed. (The Broyden Jacobian or
    /// Powell directions are rebuilt on the next frame, so the continuation is equivalent, not
    /// bit-identical, to an uninterrupted run.)
    pub fn resume<J: Copy + Into<JawPose>>(
        model: &Model,
        start: &State,
        nodes: &[u32],
        opt: &InversionOptions,
        done: &[Vec<f64>],
        targets: &[Vec<DVec3>],
        jaw: &[J],
    ) -> Result<Self> {
        let mut inv = Inversion::new(model, start, nodes, opt)?;
        if done.len() > targets.len() || done.len() > jaw.len() {
            return Err(CoreError::arg(
                "done",
                format!("{} solved frames but only {} targets / {} jaw angles", done.len(), targets.len(), jaw.len()),
            ));
        }
        for (k, c) in done.iter().enumerate() {
            if !c.iter().all(|v| v.is_finite()) {
                return Err(CoreError::arg("done", format!("frame {k}: non-finite command")));
            }
            if c.len() != model.nc() {
                return Err(CoreError::arg(
                    "done",
                    format!("frame {k}: {} commands for {} controls", c.len(), model.nc()),
                ));
            }
            let pose: JawPose = jaw[k].into();
            let jaw_rad = if inv.solves_jaw() {
                // the jaw's angle was solved with these commands and is not saved with them: solved
                // again for them alone (a 1-D Gauss-Newton), so that the run goes on from the same place
                let a = inv.solve_jaw_alone(model, c, &targets[k], pose);
                model.step_frame(&mut inv.ws, &mut inv.cur, c, JawPose { angle: a, ..pose })?;
                Some(a)
            } else {
                model.step_frame(&mut inv.ws, &mut inv.cur, c, pose)?;
                None
            };
            let rms_mm = frame_rms_mm(&inv.cur, nodes, &targets[k]);
            inv.result.commands.push(c.clone());
            inv.result.reports.push(FrameReport {
                frame: k,
                rms_mm,
                evals: 0,
                iters: 0,
                termination: Termination::Replayed,
                commands: Vec::new(),
                jaw_rad,
                rms_talker_mm: None,
                rewound_from: None,
            });
            inv.u[..c.len()].copy_from_slice(c);
        }
        inv.best.copy_from(&inv.cur);
        Ok(inv)
    }

    /// Whether the jaw's angle is solved beside the commands (`InversionOptions::solve_jaw`).
    pub fn solves_jaw(&self) -> bool {
        self.opt.solve_jaw == Some(true)
    }

    /// Replaces what was solved (a run stitched from segments keeps the last one's state and seed).
    pub(crate) fn set_result(&mut self, r: InversionResult) {
        self.done = r.stopped.is_some();
        self.result = r;
    }

    /// The state reached after the last solved frame.
    pub fn state(&self) -> &State {
        &self.cur
    }

    /// The tracked nodes.
    pub fn nodes(&self) -> &[u32] {
        &self.nodes
    }

    /// The options.
    pub fn options(&self) -> &InversionOptions {
        &self.opt
    }

    /// True once the run has stopped (divergence, cancel); further calls return `Ok(None)`.
    pub fn stopped(&self) -> bool {
        self.done
    }

    /// Ends the run as cancelled (what is solved is kept).
    pub fn cancel(&mut self) {
        if !self.done {
            self.done = true;
            self.result.stopped = Some(Stop::Cancelled { frames: self.result.commands.len() });
        }
    }

    /// Solves the next frame: `target` holds one marker position per tracked node (NaN = missing),
    /// `jaw` the jaw angle (rad) at the frame's end. Returns the frame's report, or `None` when the
    /// run stopped (see `result.stopped`).
    pub fn solve_frame(
        &mut self,
        model: &Model,
        target: &[DVec3],
        jaw: impl Into<JawPose>,
    ) -> Result<Option<FrameReport>> {
        self.solve_frame_pose(model, target, jaw.into())
    }
}

/// Inverts every frame of `targets` from `start`. `progress` is called after each frame and may return
/// false to cancel (what is done is kept).
pub fn invert(
    model: &Model,
    start: &State,
    targets: &Targets,
    opt: &InversionOptions,
    progress: &mut dyn FnMut(&FrameReport) -> bool,
) -> Result<InversionResult> {
    let frames = targets.positions.len();
    if targets.jaw.len() != frames {
        return Err(CoreError::arg("targets.jaw", format!("{} jaw angles for {frames} frames", targets.jaw.len())));
    }
    let mut inv = Inversion::new(model, start, targets.nodes, opt)?;
    for k in 0..frames {
        match inv.solve_frame(model, &targets.positions[k], targets.jaw[k])? {
            None => break,
            Some(rep) => {
                if !progress(&rep) {
                    inv.cancel();
                    break;
                }
            }
        }
    }
    Ok(inv.result)
}

/// Replays commands from `start`, calling `each(frame, state)` after every frame.
pub fn replay_with<J: Copy + Into<JawPose>>(
    model: &Model,
    start: &State,
    commands: &[Vec<f64>],
    jaw: &[J],
    each: &mut dyn FnMut(usize, &State),
) -> Result<()> {
    if jaw.len() < commands.len() {
        return Err(CoreError::arg("jaw", format!("{} jaw angles for {} frames", jaw.len(), commands.len())));
    }
    let mut ws = model.workspace();
    let mut s = start.clone();
    for (k, c) in commands.iter().enumerate() {
        model.step_frame(&mut ws, &mut s, c, jaw[k])?;
        each(k, &s);
    }
    Ok(())
}

/// Replays commands from `start` keeping only the given nodes: per frame, their positions (m). Memory
/// is frames × nodes, not frames × vertices (a 10-minute recording replayed whole would be 400 MB).
pub fn replay_nodes<J: Copy + Into<JawPose>>(
    model: &Model,
    start: &State,
    commands: &[Vec<f64>],
    jaw: &[J],
    nodes: &[u32],
) -> Result<Vec<Vec<DVec3>>> {
    if let Some(n) = nodes.iter().find(|&&n| n as usize >= model.ns) {
        return Err(CoreError::arg("nodes", format!("node {n} is not an epidermal node")));
    }
    let mut out = Vec::with_capacity(commands.len());
    replay_with(model, start, commands, jaw, &mut |_, s| out.push(nodes.iter().map(|&n| s.x[n as usize]).collect()))?;
    Ok(out)
}

/// Replays commands from `start` (the animation): epidermal positions after each frame.
pub fn replay<J: Copy + Into<JawPose>>(
    model: &Model,
    start: &State,
    commands: &[Vec<f64>],
    jaw: &[J],
) -> Result<Vec<Vec<DVec3>>> {
    let mut out = Vec::with_capacity(commands.len());
    replay_with(model, start, commands, jaw, &mut |_, s| out.push(s.x[..model.ns].to_vec()))?;
    Ok(out)
}
