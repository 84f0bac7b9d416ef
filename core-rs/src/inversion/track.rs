//! The per-frame dynamic inversion (PM section I.C, eqs. 3–4) and its frame loop.
//!
//! For frame k the saved state S_k is restored, one data frame is simulated with trial commands, and
//! the cost is E = Σ |n_i − m_i|² over the tracked nodes with a marker in that frame (a missing marker,
//! NaN, drops out), plus optional regularisation w_a Σ u² + w_d Σ (u − u_prev)² (weights in m², default
//! 0: the paper's cost). The previous frame's answer seeds the next; rest seeds the first. Frames are
//! numbered from 0 everywhere.

use super::gauss_newton::{gauss_newton, GaussNewtonOptions};
pub use super::options::{Constraint, InversionOptions, Solver, REAL_W_CHANGE, REAL_W_SIZE};
use super::powell::{powell, PowellOptions};
use super::problem::{Problem, Residuals};
use super::Termination;
use crate::error::{CoreError, Result};
use crate::physics::integrator::{State, Workspace};
use crate::physics::model::{JawPose, Model};
use glam::DVec3;
use serde::Serialize;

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
    /// The commands found.
    pub commands: Vec<f64>,
    /// The jaw angle solved with them (rad), when the inversion solves the jaw.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jaw_rad: Option<f64>,
}

/// The jaw's angle as an unknown of a frame (`InversionOptions::solve_jaw`): a variable v ∈ [0, 1] beside
/// the commands maps to the angle `from + (2v − 1) · step`, clamped to the jaw's range — so that the box
/// that bounds the commands also keeps the jaw within its speed limit (`step`, just under one frame's
/// travel at the limit). v = ½ holds the jaw still.
#[derive(Debug, Clone, Copy)]
struct JawUnknown {
    from: f64,
    step: f64,
    range: [f64; 2],
}

impl JawUnknown {
    fn angle(&self, v: f64) -> f64 {
        (self.from + (2.0 * v.clamp(0.0, 1.0) - 1.0) * self.step).clamp(self.range[0], self.range[1])
    }
}

/// Weight (m²) of (v − ½)² for a solved jaw: a jaw the markers do not pin stays still rather than drift
/// (full speed, v = 1, weighs 0.16 mm of residual; the lips' response to it is millimetres).
const JAW_STILL_WEIGHT: f64 = 1e-7;

/// Why a run ended before its last frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// The simulation failed already with the previous frame's commands, at `frame`.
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
                "the inversion diverged at frame {frame}: the previous frame's commands (largest |command| {largest_command:.3e}) make the simulation fail; the {frame} frames before it are kept"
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
#[derive(Debug, Clone, Serialize)]
pub struct InversionResult {
    /// Commands per frame solved (as many as frames completed).
    pub commands: Vec<Vec<f64>>,
    /// Per-frame reports.
    pub reports: Vec<FrameReport>,
    /// Total one-frame simulations.
    pub evals: usize,
    /// Why the run stopped early, if it did (divergence, cancel); serialised as its message.
    pub stopped: Option<Stop>,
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

/// The per-frame problem: restores `start` into `trial` and simulates one frame; `accept` keeps the
/// trial state as the frame's best. Counts simulations.
struct FrameProblem<'a> {
    model: &'a Model,
    ws: &'a mut Workspace,
    start: &'a State,
    trial: &'a mut State,
    best: &'a mut State,
    nodes: &'a [u32],
    target: &'a [DVec3],
    jaw: JawPose,
    /// The jaw's angle as the last unknown (after the commands), when it is solved.
    jaw_var: Option<JawUnknown>,
    prev: Vec<f64>,
    prev2: Vec<f64>,
    opt: &'a InversionOptions,
    sims: usize,
}

impl Residuals for FrameProblem<'_> {
    /// Residuals (tracked nodes − markers, 3 per present marker, then regularisation rows) into `r`;
    /// false when the simulation failed.
    // one copy (the solvers call it from several places): the wasm module's size
    #[inline(never)]
    fn residuals(&mut self, x: &[f64], r: &mut Vec<f64>) -> bool {
        self.sims += 1;
        r.clear();
        self.trial.copy_from(self.start);
        // the commands, and the jaw's angle when it is an unknown too (the last variable)
        let (u, jaw, v) = match self.jaw_var {
            Some(j) => {
                (&x[..x.len() - 1], JawPose { angle: j.angle(x[x.len() - 1]), ..self.jaw }, Some(x[x.len() - 1]))
            }
            None => (x, self.jaw, None),
        };
        if self.model.step_frame(self.ws, self.trial, u, jaw).is_err() {
            return false;
        }
        for (k, &n) in self.nodes.iter().enumerate() {
            let m = self.target[k];
            if m.is_finite() {
                let d = self.trial.x[n as usize] - m;
                r.extend_from_slice(&[d.x, d.y, d.z]);
            }
        }
        // the regularisation weighs the commands only (`prev`, `prev2` hold them first)
        if self.opt.w_size > 0.0 {
            let s = self.opt.w_size.sqrt();
            r.extend(u.iter().map(|v| s * v));
        }
        if self.opt.w_change > 0.0 {
            let s = self.opt.w_change.sqrt();
            r.extend(u.iter().zip(&self.prev).map(|(v, p)| s * (v - p)));
        }
        if self.opt.w_accel > 0.0 {
            let s = self.opt.w_accel.sqrt();
            r.extend(u.iter().zip(self.prev.iter().zip(&self.prev2)).map(|(v, (p, q))| s * (v - 2.0 * p + q)));
        }
        if let Some(v) = v {
            r.push(JAW_STILL_WEIGHT.sqrt() * (v - 0.5));
        }
        true
    }

    fn accept(&mut self) {
        self.best.copy_from(self.trial);
    }
}

impl FrameProblem<'_> {
    fn present(&self) -> usize {
        self.target.iter().filter(|m| m.is_finite()).count()
    }
}

fn tracking_cost(r: &[f64], n3: usize) -> f64 {
    r[..n3].iter().map(|v| v * v).sum()
}

/// RMS (mm) of `nodes` of `s` against `target` (NaN = missing, dropped); 0 with no marker present.
pub fn frame_rms_mm(s: &State, nodes: &[u32], target: &[DVec3]) -> f64 {
    let at: Vec<DVec3> = nodes.iter().map(|&v| s.x[v as usize]).collect();
    crate::math::metrics::rms_between(target, &at).map_or(0.0, |r| r * 1000.0)
}

/// A running inversion: solves one frame per call (so that a worker can report progress and cancel
/// between frames), seeding each frame with the previous answer.
#[derive(Debug, Clone)]
pub struct Inversion {
    opt: InversionOptions,
    nodes: Vec<u32>,
    ws: Workspace,
    cur: State,
    trial: State,
    best: State,
    u: Vec<f64>,
    jac: Option<Vec<f64>>,
    direc: Option<Vec<Vec<f64>>>,
    done: bool,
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
            result: InversionResult { commands: Vec::new(), reports: Vec::new(), evals: 0, stopped: None },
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
                commands: c.clone(),
                jaw_rad,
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

    /// The jaw's unknown for the frame after the current state.
    fn jaw_unknown(&self, model: &Model) -> JawUnknown {
        // a hair under one frame's travel at the speed limit (the integrator refuses more)
        let step = model.jaw.max_speed / model.config.integrator.frame_rate_hz * (1.0 - 1e-6);
        JawUnknown { from: self.cur.jaw, step, range: model.jaw.range }
    }

    /// The jaw angle that best fits `target` after one frame of commands `c` from the current state,
    /// the commands fixed: four Gauss-Newton steps on the jaw's variable alone (finite differences).
    fn solve_jaw_alone(&mut self, model: &Model, c: &[f64], target: &[DVec3], pose: JawPose) -> f64 {
        let ju = self.jaw_unknown(model);
        let mut fp = FrameProblem {
            model,
            ws: &mut self.ws,
            start: &self.cur,
            trial: &mut self.trial,
            best: &mut self.best,
            nodes: &self.nodes,
            target,
            jaw: pose,
            jaw_var: Some(ju),
            prev: Vec::new(),
            prev2: Vec::new(),
            opt: &self.opt,
            sims: 0,
        };
        let mut x = [c, &[0.5]].concat();
        let n = x.len() - 1;
        let (mut r0, mut r1) = (Vec::new(), Vec::new());
        for _ in 0..4 {
            if !fp.residuals(&x, &mut r0) {
                break;
            }
            let h = if x[n] + 1e-3 > 1.0 { -1e-3 } else { 1e-3 };
            let mut xh = x.clone();
            xh[n] += h;
            if !fp.residuals(&xh, &mut r1) || r1.len() != r0.len() {
                break;
            }
            let (mut jr, mut jj) = (0.0, 0.0);
            for (a, b) in r0.iter().zip(&r1) {
                let j = (b - a) / h;
                jr += j * a;
                jj += j * j;
            }
            if jj < 1e-30 {
                break;
            }
            x[n] = (x[n] - jr / jj).clamp(0.0, 1.0);
        }
        ju.angle(x[n])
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

    /// [`Inversion::solve_frame`] with the jaw's pose (one copy of the solver, whatever the caller's type).
    pub fn solve_frame_pose(&mut self, model: &Model, target: &[DVec3], jaw: JawPose) -> Result<Option<FrameReport>> {
        if self.done {
            return Ok(None);
        }
        if target.len() != self.nodes.len() {
            return Err(CoreError::arg(
                "target",
                format!("{} positions for {} tracked nodes", target.len(), self.nodes.len()),
            ));
        }
        let k = self.result.commands.len();
        let (opt, lo, hi) = (&self.opt, self.opt.lower, self.opt.upper);
        let mut u = self.u.clone();
        // the frame before the previous one (the previous one again at the start: no acceleration)
        let prev2 = if k >= 2 { self.result.commands[k - 2].clone() } else { u.clone() };
        let jaw_var = self.solves_jaw().then(|| self.jaw_unknown(model));
        let nc = model.nc();
        let mut fp = FrameProblem {
            model,
            ws: &mut self.ws,
            start: &self.cur,
            trial: &mut self.trial,
            best: &mut self.best,
            nodes: &self.nodes,
            target,
            jaw,
            jaw_var,
            prev: u.clone(),
            prev2,
            opt,
            sims: 0,
        };
        let n_present = fp.present();
        let n3 = 3 * n_present;
        let iters;
        let termination;
        let mut r = Vec::new();
        match opt.solver {
            Solver::Powell => {
                let positive = opt.constraint == Constraint::Positive;
                let po = PowellOptions {
                    ftol: opt.powell_ftol,
                    line_tol: opt.powell_line_tol,
                    max_iter: 200,
                    bounds: if opt.constraint == Constraint::Bounds {
                        Some((vec![lo; u.len()], vec![hi; u.len()]))
                    } else {
                        None
                    },
                };
                let res = {
                    let mut rr = Vec::new();
                    let fp = &mut fp;
                    let cost = |x: &[f64]| -> f64 {
                        if positive && x.iter().any(|v| *v < 0.0) {
                            return 1e6 * (1.0 + x.iter().filter(|v| **v < 0.0).sum::<f64>().abs());
                        }
                        if !fp.residuals(x, &mut rr) {
                            return f64::INFINITY;
                        }
                        rr.iter().map(|v| v * v).sum()
                    };
                    let mut pb = Problem::new(cost, opt.max_evals());
                    powell(&mut pb, &u, self.direc.take(), &po)
                };
                iters = res.iters;
                termination = res.termination;
                self.direc = Some(res.direc);
                u.copy_from_slice(&res.x);
                if !fp.residuals(&u, &mut r) {
                    r.clear();
                }
                fp.accept();
            }
            Solver::GaussNewton => {
                let bounds = if matches!(opt.constraint, Constraint::Bounds | Constraint::Positive) {
                    Some((lo, hi))
                } else {
                    None
                };
                let clamp = |v: f64| if let Some((lo, hi)) = bounds { v.clamp(lo, hi) } else { v };
                // seed: the previous answer extrapolated linearly from the two before (a smooth command
                // series is then seeded closer than by the previous answer alone)
                let n_done = self.result.commands.len();
                let x: Vec<f64> = if n_done >= 2 {
                    let (a, b) = (&self.result.commands[n_done - 1], &self.result.commands[n_done - 2]);
                    // (a solved jaw's variable, its velocity, is seeded with the last one)
                    (0..a.len()).map(|c| clamp(2.0 * a[c] - b[c])).chain(u[a.len()..].iter().copied()).collect()
                } else {
                    u.iter().map(|v| clamp(*v)).collect()
                };
                let mut pb = Problem::new(fp, opt.max_evals());
                if !pb.residuals(&x, &mut r) {
                    self.result.evals += pb.inner.sims;
                    self.result.stopped = Some(Stop::DivergedAtSeed {
                        frame: k,
                        largest_command: u.iter().map(|v| v.abs()).fold(0.0, f64::max),
                    });
                    self.done = true;
                    return Ok(None);
                }
                pb.accept();
                let go = GaussNewtonOptions {
                    bounds,
                    tol_cost: (opt.tol_rms_mm / 1000.0).powi(2) * n_present as f64,
                    tol_rows: n3,
                    broyden_on_reject: opt.broyden_on_reject,
                    rejects_before_refresh: opt.rejects_before_refresh,
                    fd_step: 1e-3,
                    min_predicted_decrease: opt.min_predicted_decrease,
                };
                let res = gauss_newton(&mut pb, x, r, &mut self.jac, &go);
                (iters, termination, r) = (res.iters, res.termination, res.r);
                u.copy_from_slice(&res.x);
                fp = pb.inner;
            }
        }
        let evals = fp.sims;
        self.result.evals += evals;
        let tracked = if r.len() >= n3 { tracking_cost(&r, n3) } else { f64::INFINITY };
        let rms_mm = if n_present > 0 { (tracked / n_present as f64).sqrt() * 1000.0 } else { 0.0 };
        let big = u[..nc].iter().map(|v| v.abs()).fold(0.0, f64::max);
        if !rms_mm.is_finite()
            || rms_mm > opt.divergence_rms_mm
            || big > opt.divergence_command
            || !u.iter().all(|v| v.is_finite())
        {
            self.done = true;
            self.result.stopped = Some(Stop::Diverged {
                frame: k,
                rms_mm,
                largest_command: big,
                limits: (opt.divergence_rms_mm, opt.divergence_command),
            });
            return Ok(None);
        }
        self.cur.copy_from(&self.best);
        self.u.copy_from_slice(&u);
        let jaw_rad = self.solves_jaw().then_some(self.cur.jaw);
        let commands = u[..nc].to_vec();
        let rep = FrameReport { frame: k, rms_mm, evals, iters, termination, commands: commands.clone(), jaw_rad };
        self.result.commands.push(commands);
        self.result.reports.push(rep.clone());
        Ok(Some(rep))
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
