//! The per-frame dynamic inversion (PM section I.C, eqs. 3–4) and its frame loop.
//!
//! For frame k the saved state S_k is restored, one data frame is simulated with trial commands, and
//! the cost is E = Σ |n_i − m_i|² over the tracked nodes with a marker in that frame (a missing marker,
//! NaN, drops out), plus optional regularisation w_a Σ u² + w_d Σ (u − u_prev)² (weights in m², default
//! 0: the paper's cost). The previous frame's answer seeds the next; rest seeds the first.

use super::{powell, solve_spd, PowellOptions};
use crate::error::{CoreError, Result};
use crate::integrator::{State, Workspace, NC};
use crate::model::Model;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Which minimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    /// Powell's direction set with Brent line searches (the paper's method).
    Powell,
    /// Bounded Gauss-Newton / Levenberg-Marquardt with a Jacobian reused across frames (default).
    GaussNewton,
}

/// How commands are constrained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Constraint {
    /// Unconstrained (PM's first analysis).
    None,
    /// PM eq. (4): E′ = 10⁶ (1 + |Σ negative commands|) when a command is negative.
    Positive,
    /// A box [lower, upper] on every command, handled inside the solver.
    Bounds,
}

/// Options of an inversion. Weights are in m² (the cost's unit) per unit command².
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InversionOptions {
    /// Solver.
    pub solver: Solver,
    /// Constraint mode.
    pub constraint: Constraint,
    /// Box for `Bounds` (and the Gauss-Newton projection under `Positive`): default [0, 1].
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Weight of Σ u² (activation size). Default 0.
    pub w_size: f64,
    /// Weight of Σ (u − u_prev)² (change from the previous frame). Default 0.
    pub w_change: f64,
    /// Powell's fractional tolerance on a sweep's cost decrease (NR ftol). Default 1e-8.
    pub powell_ftol: f64,
    /// Powell's fractional line-search tolerance. Default 1e-6, not NR linmin's 2e-4: on Experiment 1,
    /// 2e-4 let Powell settle, from the first frame past the command bound, on command mixes off the
    /// true path (RMS 0.013 mm, then growing to 0.5 mm as the filter state drifted); at 1e-6 it stays on
    /// it (≤ 0.0001 mm). MODEL.md 7.3 advises 1e-5–1e-6 for 7-D activations.
    pub powell_line_tol: f64,
    /// Evaluation cap per frame (Powell default 4000, Gauss-Newton 40).
    pub max_evals_per_frame: usize,
    /// Gauss-Newton stops a frame once its tracking RMS is below this (mm). Default 0 (off): on
    /// Experiment 1, stopping at 2 µm left activation-filter state errors that later frames could not
    /// undo (33 residuals, 7 unknowns) and the RMS median rose from 0.0005 to 0.07 mm.
    pub tol_rms_mm: f64,
    /// Gauss-Newton: also update the Jacobian (Broyden) from rejected steps. Default true.
    pub broyden_on_reject: bool,
    /// Gauss-Newton: rejected steps with a carried-over Jacobian before it is recomputed by finite
    /// differences (7 evaluations). Default 4 (Experiment 1: 2 → 9.3 evaluations per frame, 4 with the
    /// update from rejected steps → 7.3, at the same fit).
    pub rejects_before_refresh: usize,
    /// The run stops as diverged when a frame's RMS exceeds this (mm). Default 20.
    pub divergence_rms_mm: f64,
    /// ... or when a command's magnitude exceeds this. Default 1000.
    pub divergence_command: f64,
}

impl InversionOptions {
    /// Defaults for a solver and constraint.
    pub fn new(solver: Solver, constraint: Constraint) -> Self {
        InversionOptions {
            solver,
            constraint,
            lower: 0.0,
            upper: 1.0,
            w_size: 0.0,
            w_change: 0.0,
            powell_ftol: 1e-8,
            powell_line_tol: 1e-6,
            max_evals_per_frame: if solver == Solver::Powell { 4000 } else { 40 },
            tol_rms_mm: 0.0,
            broyden_on_reject: true,
            rejects_before_refresh: 4,
            divergence_rms_mm: 20.0,
            divergence_command: 1000.0,
        }
    }
}

/// One frame's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct FrameReport {
    /// Data frame index (1-based: the frame reached).
    pub frame: usize,
    /// √(E/N) in mm over the tracked markers present.
    pub rms_mm: f64,
    /// Simulations of one frame spent on it.
    pub evals: usize,
    /// Solver iterations.
    pub iters: usize,
    /// The commands found.
    pub commands: [f64; NC],
}

/// A whole inversion.
#[derive(Debug, Clone, Serialize)]
pub struct InversionResult {
    /// Commands per frame solved (as many as frames completed).
    pub commands: Vec<[f64; NC]>,
    /// Per-frame reports.
    pub reports: Vec<FrameReport>,
    /// Total one-frame simulations.
    pub evals: usize,
    /// Why the run stopped early, if it did (divergence, cancel).
    pub stopped: Option<String>,
}

/// Marker targets in the model's frame: for each frame, one position per tracked node (NaN = missing),
/// and the jaw angle (rad).
pub struct Targets<'a> {
    /// Tracked node ids (epidermal nodes).
    pub nodes: &'a [u32],
    /// Per frame, per tracked node, the marker position (m).
    pub positions: &'a [Vec<DVec3>],
    /// Per frame, the jaw angle at its end (rad).
    pub jaw: &'a [f64],
}

/// The per-frame problem: restores `start` into `trial` and simulates one frame. Counts evaluations.
struct FrameProblem<'a> {
    model: &'a Model,
    ws: &'a mut Workspace,
    start: &'a State,
    trial: &'a mut State,
    nodes: &'a [u32],
    target: &'a [DVec3],
    jaw: f64,
    prev: [f64; NC],
    opt: &'a InversionOptions,
    evals: usize,
}

impl FrameProblem<'_> {
    /// Residuals (tracked nodes − markers, 3 per present marker, then regularisation rows) into `r`;
    /// returns false when the simulation failed.
    fn residuals(&mut self, u: &[f64], r: &mut Vec<f64>) -> bool {
        self.evals += 1;
        r.clear();
        self.trial.copy_from(self.start);
        if self.model.step_frame(self.ws, self.trial, u, self.jaw).is_err() {
            return false;
        }
        for (k, &n) in self.nodes.iter().enumerate() {
            let m = self.target[k];
            if m.is_finite() {
                let d = self.trial.x[n as usize] - m;
                r.extend_from_slice(&[d.x, d.y, d.z]);
            }
        }
        if self.opt.w_size > 0.0 {
            let s = self.opt.w_size.sqrt();
            r.extend(u.iter().map(|v| s * v));
        }
        if self.opt.w_change > 0.0 {
            let s = self.opt.w_change.sqrt();
            r.extend(u.iter().zip(&self.prev).map(|(v, p)| s * (v - p)));
        }
        true
    }

    fn present(&self) -> usize {
        self.target.iter().filter(|m| m.is_finite()).count()
    }
}

fn tracking_cost(r: &[f64], n3: usize) -> f64 {
    r[..n3].iter().map(|v| v * v).sum()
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
    u: [f64; NC],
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
        if !(opt.lower <= opt.upper) || !opt.lower.is_finite() || !opt.upper.is_finite() {
            return Err(CoreError::arg("bounds", format!("lower {} must be ≤ upper {}", opt.lower, opt.upper)));
        }
        if !(opt.w_size >= 0.0 && opt.w_change >= 0.0) {
            return Err(CoreError::arg("weights", "regularisation weights must be ≥ 0"));
        }
        Ok(Inversion {
            opt: opt.clone(),
            nodes: nodes.to_vec(),
            ws: model.workspace(),
            cur: start.clone(),
            trial: start.clone(),
            best: start.clone(),
            u: [0.0; NC],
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
    pub fn resume(model: &Model, start: &State, nodes: &[u32], opt: &InversionOptions, done: &[[f64; NC]], targets: &[Vec<DVec3>], jaw: &[f64]) -> Result<Self> {
        let mut inv = Inversion::new(model, start, nodes, opt)?;
        if done.len() > targets.len() || done.len() > jaw.len() {
            return Err(CoreError::arg("done", format!("{} solved frames but only {} targets / {} jaw angles", done.len(), targets.len(), jaw.len())));
        }
        for (k, c) in done.iter().enumerate() {
            if !c.iter().all(|v| v.is_finite()) {
                return Err(CoreError::arg("done", format!("frame {}: non-finite command", k + 1)));
            }
            model.step_frame(&mut inv.ws, &mut inv.cur, c, jaw[k])?;
            let (mut sq, mut n) = (0.0, 0usize);
            for (i, &v) in nodes.iter().enumerate() {
                let m = targets[k].get(i).copied().unwrap_or(DVec3::NAN);
                if m.is_finite() {
                    sq += inv.cur.x[v as usize].distance_squared(m);
                    n += 1;
                }
            }
            let rms_mm = if n > 0 { (sq / n as f64).sqrt() * 1000.0 } else { 0.0 };
            inv.result.commands.push(*c);
            inv.result.reports.push(FrameReport { frame: k + 1, rms_mm, evals: 0, iters: 0, commands: *c });
            inv.u = *c;
        }
        inv.best.copy_from(&inv.cur);
        Ok(inv)
    }

    /// The state reached after the last solved frame.
    pub fn state(&self) -> &State {
        &self.cur
    }

    /// True once the run has stopped (divergence); further calls return `Ok(None)`.
    pub fn stopped(&self) -> bool {
        self.done
    }

    /// Solves the next frame: `target` holds one marker position per tracked node (NaN = missing),
    /// `jaw` the jaw angle (rad) at the frame's end. Returns the frame's report, or `None` when the
    /// run stopped (see `result.stopped`).
    pub fn solve_frame(&mut self, model: &Model, target: &[DVec3], jaw: f64) -> Result<Option<FrameReport>> {
        if self.done {
            return Ok(None);
        }
        if target.len() != self.nodes.len() {
            return Err(CoreError::arg("target", format!("{} positions for {} tracked nodes", target.len(), self.nodes.len())));
        }
        let k = self.result.commands.len();
        let (opt, lo, hi) = (&self.opt, self.opt.lower, self.opt.upper);
        let mut u = self.u;
        let (jac, direc, best) = (&mut self.jac, &mut self.direc, &mut self.best);
        let mut pb = FrameProblem { model, ws: &mut self.ws, start: &self.cur, trial: &mut self.trial, nodes: &self.nodes, target, jaw, prev: u, opt, evals: 0 };
        let n_present = pb.present();
        let n3 = 3 * n_present;
        let mut iters = 0;
        let mut r = Vec::new();
        match opt.solver {
            Solver::Powell => {
                let positive = opt.constraint == Constraint::Positive;
                let mut rr = Vec::new();
                let mut cost = |x: &[f64]| -> f64 {
                    if positive && x.iter().any(|v| *v < 0.0) {
                        return 1e6 * (1.0 + x.iter().filter(|v| **v < 0.0).sum::<f64>().abs());
                    }
                    if !pb.residuals(x, &mut rr) {
                        return f64::INFINITY;
                    }
                    rr.iter().map(|v| v * v).sum()
                };
                let po = PowellOptions {
                    ftol: opt.powell_ftol,
                    line_tol: opt.powell_line_tol,
                    max_iter: 200,
                    bounds: if opt.constraint == Constraint::Bounds { Some((vec![lo; NC], vec![hi; NC])) } else { None },
                };
                let mut capped = CappedObjective { f: &mut cost, left: opt.max_evals_per_frame };
                let res = powell(&mut capped, &u, direc.take(), &po);
                iters = res.iters;
                *direc = Some(res.direc);
                u.copy_from_slice(&res.x);
                if !pb.residuals(&u, &mut r) {
                    r.clear();
                }
                best.copy_from(pb.trial);
            }
            Solver::GaussNewton => {
                let project = matches!(opt.constraint, Constraint::Bounds | Constraint::Positive);
                let clamp = |v: f64| if project { v.clamp(lo, hi) } else { v };
                // seed: the previous answer extrapolated linearly from the two before (a smooth command
                // series is then seeded closer than by the previous answer alone)
                let n_done = self.result.commands.len();
                let mut x: Vec<f64> = if n_done >= 2 {
                    let (a, b) = (self.result.commands[n_done - 1], self.result.commands[n_done - 2]);
                    (0..NC).map(|c| clamp(2.0 * a[c] - b[c])).collect()
                } else {
                    u.iter().map(|v| clamp(*v)).collect()
                };
                if !pb.residuals(&x, &mut r) {
                    self.result.evals += pb.evals;
                    self.result.stopped = Some(format!(
                        "the inversion diverged at frame {}: the previous frame's commands (largest |command| {:.3e}) make the simulation fail; the {} frames before it are kept",
                        k + 1,
                        u.iter().map(|v| v.abs()).fold(0.0, f64::max),
                        k
                    ));
                    self.done = true;
                    return Ok(None);
                }
                best.copy_from(pb.trial);
                let mut cost = r.iter().map(|v| v * v).sum::<f64>();
                let m = r.len();
                let mut fresh = false;
                let fd = |pb: &mut FrameProblem, x: &[f64], r0: &[f64]| -> Option<Vec<f64>> {
                    let mut j = vec![0.0; r0.len() * NC];
                    let mut rr = Vec::new();
                    for c in 0..NC {
                        let h = 1e-3;
                        let mut xp = x.to_vec();
                        // step into the box
                        xp[c] = if project && x[c] + h > hi { x[c] - h } else { x[c] + h };
                        let dh = xp[c] - x[c];
                        if !pb.residuals(&xp, &mut rr) || rr.len() != r0.len() {
                            return None;
                        }
                        for i in 0..r0.len() {
                            j[i * NC + c] = (rr[i] - r0[i]) / dh;
                        }
                    }
                    Some(j)
                };
                if jac.as_ref().is_none_or(|j| j.len() != m * NC) {
                    *jac = fd(&mut pb, &x, &r);
                    fresh = true;
                }
                let mut lambda = 1e-9;
                let mut rejected = 0;
                let mut rn = Vec::new();
                let tol_cost = (opt.tol_rms_mm / 1000.0).powi(2) * n_present as f64;
                let tracked_cost = |r: &[f64]| tracking_cost(r, n3.min(r.len()));
                while pb.evals < opt.max_evals_per_frame && cost > 0.0 && tracked_cost(&r) > tol_cost {
                    iters += 1;
                    let Some(j) = jac.as_ref() else { break };
                    // normal equations with Levenberg-Marquardt damping; fixed variables at active bounds
                    let mut free = [true; NC];
                    let mut step = vec![0.0; NC];
                    for _pass in 0..NC {
                        let idx: Vec<usize> = (0..NC).filter(|&c| free[c]).collect();
                        let nf = idx.len();
                        if nf == 0 {
                            break;
                        }
                        let mut h = vec![0.0; nf * nf];
                        let mut g = vec![0.0; nf];
                        for i in 0..m {
                            for (a, &ca) in idx.iter().enumerate() {
                                let ja = j[i * NC + ca];
                                g[a] -= ja * r[i];
                                for (b, &cb) in idx.iter().enumerate() {
                                    h[a * nf + b] += ja * j[i * NC + cb];
                                }
                            }
                        }
                        let scale = (0..nf).map(|a| h[a * nf + a]).fold(0.0, f64::max).max(1e-30);
                        for a in 0..nf {
                            h[a * nf + a] += lambda * h[a * nf + a] + 1e-12 * scale;
                        }
                        let Some(d) = solve_spd(&h, &g, nf) else { break };
                        step.iter_mut().for_each(|s| *s = 0.0);
                        let mut changed = false;
                        for (a, &c) in idx.iter().enumerate() {
                            step[c] = d[a];
                            if project && ((x[c] <= lo && d[a] < 0.0) || (x[c] >= hi && d[a] > 0.0)) {
                                free[c] = false;
                                changed = true;
                            }
                        }
                        if !changed {
                            break;
                        }
                        step.iter_mut().zip(&free).for_each(|(s, f)| if !f { *s = 0.0 });
                    }
                    let xn: Vec<f64> = (0..NC).map(|c| clamp(x[c] + step[c])).collect();
                    let dx: Vec<f64> = (0..NC).map(|c| xn[c] - x[c]).collect();
                    let dn = dx.iter().map(|v| v * v).sum::<f64>();
                    if dn < 1e-24 {
                        break;
                    }
                    let ok = pb.residuals(&xn, &mut rn) && rn.len() == m;
                    let cn = if ok { rn.iter().map(|v| v * v).sum::<f64>() } else { f64::INFINITY };
                    if ok && opt.broyden_on_reject || cn < cost {
                        // Broyden's rank-one update keeps J current for the next step and frame; a
                        // rejected step's residuals are information about J too (secant along dx)
                        if let Some(jm) = jac.as_mut() {
                            for i in 0..m {
                                let pred: f64 = (0..NC).map(|c| jm[i * NC + c] * dx[c]).sum();
                                let corr = (rn[i] - r[i] - pred) / dn;
                                for c in 0..NC {
                                    jm[i * NC + c] += corr * dx[c];
                                }
                            }
                        }
                    }
                    if cn < cost {
                        let rel = (cost - cn) / cost;
                        x = xn;
                        std::mem::swap(&mut r, &mut rn);
                        cost = cn;
                        best.copy_from(pb.trial);
                        lambda = (lambda / 3.0).max(1e-12);
                        if rel < 1e-3 {
                            break;
                        }
                    } else if !fresh && rejected + 1 >= opt.rejects_before_refresh {
                        // repeated rejections with a carried-over Jacobian: refresh it (7 evaluations)
                        *jac = fd(&mut pb, &x, &r);
                        fresh = true;
                    } else if !fresh {
                        rejected += 1;
                        lambda = (lambda * 100.0).max(1e-3);
                    } else {
                        lambda *= 10.0;
                        if lambda > 1e6 {
                            break;
                        }
                    }
                }
                u.copy_from_slice(&x);
            }
        }
        self.result.evals += pb.evals;
        let evals = pb.evals;
        let tracked = if r.len() >= n3 { tracking_cost(&r, n3) } else { f64::INFINITY };
        let rms_mm = if n_present > 0 { (tracked / n_present as f64).sqrt() * 1000.0 } else { 0.0 };
        let big = u.iter().map(|v| v.abs()).fold(0.0, f64::max);
        if !rms_mm.is_finite() || rms_mm > opt.divergence_rms_mm || big > opt.divergence_command || !u.iter().all(|v| v.is_finite()) {
            self.done = true;
            self.result.stopped = Some(format!(
                "the inversion diverged at frame {}: RMS {:.3e} mm, largest |command| {:.3e} (limits {} mm, {}); the {} frames before it are kept",
                k + 1,
                rms_mm,
                big,
                opt.divergence_rms_mm,
                opt.divergence_command,
                k
            ));
            return Ok(None);
        }
        self.cur.copy_from(&self.best);
        self.u = u;
        let rep = FrameReport { frame: k + 1, rms_mm, evals, iters, commands: u };
        self.result.commands.push(u);
        self.result.reports.push(rep.clone());
        Ok(Some(rep))
    }
}

/// Inverts every frame of `targets` from `start`. `progress` is called after each frame and may return
/// false to cancel (what is done is kept).
pub fn invert(model: &Model, start: &State, targets: &Targets, opt: &InversionOptions, progress: &mut dyn FnMut(&FrameReport) -> bool) -> Result<InversionResult> {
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
                    inv.result.stopped = Some(format!("cancelled after frame {}", k + 1));
                    break;
                }
            }
        }
    }
    Ok(inv.result)
}

/// Stops an objective after a number of evaluations (returns +∞ beyond the cap).
struct CappedObjective<'a> {
    f: &'a mut dyn FnMut(&[f64]) -> f64,
    left: usize,
}

impl super::Objective for CappedObjective<'_> {
    fn cost(&mut self, x: &[f64]) -> f64 {
        if self.left == 0 {
            return f64::INFINITY;
        }
        self.left -= 1;
        (self.f)(x)
    }
}

/// Replays commands from `start` keeping only the given nodes: per frame, their positions (m). Memory
/// is frames × nodes, not frames × vertices (a 10-minute recording replayed whole would be 400 MB).
pub fn replay_nodes(model: &Model, start: &State, commands: &[[f64; NC]], jaw: &[f64], nodes: &[u32]) -> Result<Vec<Vec<DVec3>>> {
    if jaw.len() < commands.len() {
        return Err(CoreError::arg("jaw", format!("{} jaw angles for {} frames", jaw.len(), commands.len())));
    }
    if let Some(n) = nodes.iter().find(|&&n| n as usize >= model.ns) {
        return Err(CoreError::arg("nodes", format!("node {n} is not an epidermal node")));
    }
    let mut ws = model.workspace();
    let mut s = start.clone();
    let mut out = Vec::with_capacity(commands.len());
    for (k, c) in commands.iter().enumerate() {
        model.step_frame(&mut ws, &mut s, c, jaw[k])?;
        out.push(nodes.iter().map(|&n| s.x[n as usize]).collect());
    }
    Ok(out)
}

/// Replays commands from `start` (the animation): epidermal positions after each frame.
pub fn replay(model: &Model, start: &State, commands: &[[f64; NC]], jaw: &[f64]) -> Result<Vec<Vec<DVec3>>> {
    let mut ws = model.workspace();
    let mut s = start.clone();
    let mut out = Vec::with_capacity(commands.len());
    for (k, c) in commands.iter().enumerate() {
        model.step_frame(&mut ws, &mut s, c, jaw[k])?;
        out.push(s.x[..model.ns].to_vec());
    }
    Ok(out)
}
