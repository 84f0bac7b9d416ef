//! One frame of the inversion: the per-frame problem (restore the saved state, simulate one data
//! frame with trial commands, the residuals against the markers) and its solve, with the recovery of a
//! frame whose simulation fails or whose fit passes the divergence limits.

use super::gauss_newton::{gauss_newton, GaussNewtonOptions};
use super::powell::{powell, PowellOptions};
use super::predict::Predictable;
use super::problem::{Problem, Residuals};
use super::track::{Constraint, FrameReport, Inversion, InversionOptions, Recovery, Solver, Stop};
use super::Termination;
use crate::error::{CoreError, Result};
use crate::physics::integrator::{State, Workspace};
use crate::physics::model::{JawPose, Model};
use glam::DVec3;

/// The jaw's angle as an unknown of a frame (`InversionOptions::solve_jaw`): a variable v ∈ [0, 1] beside
/// the commands maps to the angle `from + (2v − 1) · step`, clamped to the jaw's range — so that the box
/// that bounds the commands also keeps the jaw within its speed limit (`step`, just under one frame's
/// travel at the limit). v = ½ holds the jaw still.
#[derive(Debug, Clone, Copy)]
pub(super) struct JawUnknown {
    pub(super) from: f64,
    pub(super) step: f64,
    pub(super) range: [f64; 2],
}

impl JawUnknown {
    pub(super) fn angle(&self, v: f64) -> f64 {
        (self.from + (2.0 * v.clamp(0.0, 1.0) - 1.0) * self.step).clamp(self.range[0], self.range[1])
    }
}

/// Weight (m²) of (v − ½)² for a solved jaw: a jaw the markers do not pin stays still rather than drift
/// (full speed, v = 1, weighs 0.16 mm of residual; the lips' response to it is millimetres).
const JAW_STILL_WEIGHT: f64 = 1e-7;
/// The per-frame problem: restores `start` into `trial` and simulates one frame; `accept` keeps the
/// trial state as the frame's best. Counts simulations.
pub(super) struct FrameProblem<'a> {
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
        let (u, v) = self.split(x);
        let jaw = match (self.jaw_var, v) {
            (Some(j), Some(v)) => JawPose { angle: j.angle(v), ..self.jaw },
            _ => self.jaw,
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
        self.regularisation_rows(x, r);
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

    /// The commands in `x`, and the jaw's variable when it is an unknown too (the last one).
    fn split<'x>(&self, x: &'x [f64]) -> (&'x [f64], Option<f64>) {
        match self.jaw_var {
            Some(_) => (&x[..x.len() - 1], Some(x[x.len() - 1])),
            None => (x, None),
        }
    }
}

impl Predictable for FrameProblem<'_> {
    fn targets(&self) -> &[DVec3] {
        self.target
    }

    fn previous(&self) -> &[f64] {
        &self.prev
    }

    fn regularisation_rows(&self, x: &[f64], r: &mut Vec<f64>) {
        let (u, v) = self.split(x);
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
    }
}

fn tracking_cost(r: &[f64], n3: usize) -> f64 {
    r[..n3].iter().map(|v| v * v).sum()
}

impl Inversion {
    /// The jaw's unknown for the frame after the current state.
    pub(super) fn jaw_unknown(&self, model: &Model) -> JawUnknown {
        // a hair under one frame's travel at the speed limit (the integrator refuses more)
        let step = model.jaw.max_speed / model.config.integrator.frame_rate_hz * (1.0 - 1e-6);
        JawUnknown { from: self.cur.jaw, step, range: model.jaw.range }
    }

    /// The jaw angle that best fits `target` after one frame of commands `c` from the current state,
    /// the commands fixed: four Gauss-Newton steps on the jaw's variable alone (finite differences).
    pub(super) fn solve_jaw_alone(&mut self, model: &Model, c: &[f64], target: &[DVec3], pose: JawPose) -> f64 {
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

    /// [`Inversion::solve_frame`] with the jaw's pose (one copy of the solver, whatever the caller's type).
    /// A frame whose simulation fails from its seed, or whose fit passes the divergence limits, is
    /// tried again from the last good state with safer seeds ([`Seed::RECOVERY`]: the previous answer
    /// itself, then halfway to rest, then rest; the Jacobian and search directions rebuilt); the run
    /// goes back and solves the frames before it again under a lower command ceiling (`rewind.rs`), and
    /// stops only when none of that succeeds. Each recovery is reported in `result.recoveries`.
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
        self.remember_start(target, jaw);
        let first = match self.attempt(model, target, jaw, Seed::Usual) {
            Ok(solved) => return Ok(Some(self.keep(solved))),
            Err(stop) => stop,
        };
        for seed in Seed::RECOVERY {
            self.jac = None;
            self.direc = None;
            if let Ok(solved) = self.attempt(model, target, jaw, seed) {
                let frame = self.result.commands.len();
                self.result.recoveries.push(Recovery { frame, seed: seed.name().into(), cause: first.to_string() });
                return Ok(Some(self.keep(solved)));
            }
        }
        // the state the frame starts from may be what fails: the run rewound, the stretch solved again
        if let Some(rep) = self.rewind(model, &first.to_string())? {
            return Ok(Some(rep));
        }
        self.done = true;
        self.result.stopped = Some(first);
        Ok(None)
    }

    /// Keeps a solved frame: its end state becomes the next frame's start, its answer the next seed.
    fn keep(&mut self, (mut rep, u): (FrameReport, Vec<f64>)) -> FrameReport {
        self.cur.copy_from(&self.best);
        self.u.copy_from_slice(&u);
        // the stored report without its commands (the run keeps them once, in `commands`)
        let commands = std::mem::take(&mut rep.commands);
        self.result.reports.push(rep.clone());
        rep.commands = commands.clone();
        self.result.commands.push(commands);
        rep
    }

    /// One try at the next frame from `seed`: the frame's report and the solver's variables, or why it
    /// failed (nothing of the run is changed but the evaluations spent and the solver's memory).
    fn attempt(
        &mut self,
        model: &Model,
        target: &[DVec3],
        jaw: JawPose,
        seed: Seed,
    ) -> std::result::Result<(FrameReport, Vec<f64>), Stop> {
        let k = self.result.commands.len();
        let nc = model.nc();
        // the options as asked, with a rewind's command ceiling while it holds (`rewind.rs`)
        let lowered = self.rewinds.ceiling.as_ref().map(|c| InversionOptions { upper: c.value, ..self.opt.clone() });
        let opt = lowered.as_ref().unwrap_or(&self.opt);
        let mut u = self.u.clone();
        seed.apply(&mut u[..nc]);
        // the frame before the previous one (the previous one again at the start: no acceleration); a
        // seed that leaves the previous answer restarts the smoothing there too (its change and
        // acceleration are reckoned from the seed, not from the commands that failed)
        let prev2 = if k >= 2 && seed.keeps_previous() { self.result.commands[k - 2].clone() } else { u.clone() };
        let jaw_var = self.solves_jaw().then(|| self.jaw_unknown(model));
        // the Gauss-Newton seed: the previous answer extrapolated linearly from the two before (a smooth
        // command series is then seeded closer than by the previous answer alone)
        let before = (k >= 2 && seed == Seed::Usual)
            .then(|| (self.result.commands[k - 1].as_slice(), self.result.commands[k - 2].as_slice()));
        // the first step's residual predicted instead of simulated, when asked for (`predict.rs`)
        let predicted = (seed == Seed::Usual && opt.predict_first_step).then(|| self.extrapolated_nodes(k)).flatten();
        let fp = FrameProblem {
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
        let solved = match self.opt.solver {
            Solver::Powell => Ok(solve_powell(fp, &mut u, &mut self.direc)),
            Solver::GaussNewton => solve_gauss_newton(fp, &mut u, before, predicted, &mut self.jac),
        };
        let (iters, termination, r, evals) = match solved {
            Ok(s) => s,
            Err(sims) => {
                self.result.evals += sims;
                return Err(Stop::DivergedAtSeed {
                    frame: k,
                    largest_command: u.iter().map(|v| v.abs()).fold(0.0, f64::max),
                });
            }
        };
        self.result.evals += evals;
        let rms_mm = self.check_divergence(k, &r, n_present, &u[..nc], &u)?;
        let jaw_rad = self.solves_jaw().then_some(self.best.jaw);
        let commands = u[..nc].to_vec();
        Ok((
            FrameReport {
                frame: k,
                rms_mm,
                evals,
                iters,
                termination,
                commands,
                jaw_rad,
                rms_talker_mm: None,
                rewound_from: None,
            },
            u,
        ))
    }

    /// The frame's RMS over its present markers (mm), or why the fit is taken as diverged: an RMS or a
    /// command past the options' limits, or a value that is not finite.
    fn check_divergence(
        &self,
        k: usize,
        r: &[f64],
        n_present: usize,
        commands: &[f64],
        u: &[f64],
    ) -> std::result::Result<f64, Stop> {
        let opt = &self.opt;
        let n3 = 3 * n_present;
        let tracked = if r.len() >= n3 { tracking_cost(r, n3) } else { f64::INFINITY };
        let rms_mm = if n_present > 0 { (tracked / n_present as f64).sqrt() * 1000.0 } else { 0.0 };
        let big = commands.iter().map(|v| v.abs()).fold(0.0, f64::max);
        if !rms_mm.is_finite()
            || rms_mm > opt.divergence_rms_mm
            || big > opt.divergence_command
            || !u.iter().all(|v| v.is_finite())
        {
            return Err(Stop::Diverged {
                frame: k,
                rms_mm,
                largest_command: big,
                limits: (opt.divergence_rms_mm, opt.divergence_command),
            });
        }
        Ok(rms_mm)
    }
}

/// What a frame's solver gives: its iterations, why it stopped, the residuals at its answer, the
/// simulations it ran.
type Solved = (usize, Termination, Vec<f64>, usize);

/// The frame solved by Powell's method (the paper's) from `u`, which becomes its answer; its search
/// directions kept in `direc` for the next frame.
fn solve_powell(mut fp: FrameProblem, u: &mut [f64], direc: &mut Option<Vec<Vec<f64>>>) -> Solved {
    let opt = fp.opt;
    let positive = opt.constraint == Constraint::Positive;
    let po = PowellOptions {
        ftol: opt.powell_ftol,
        line_tol: opt.powell_line_tol,
        max_iter: 200,
        bounds: if opt.constraint == Constraint::Bounds {
            Some((vec![opt.lower; u.len()], vec![opt.upper; u.len()]))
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
        powell(&mut pb, u, direc.take(), &po)
    };
    *direc = Some(res.direc);
    u.copy_from_slice(&res.x);
    let mut r = Vec::new();
    if !fp.residuals(u, &mut r) {
        r.clear();
    }
    fp.accept();
    (res.iters, res.termination, r, fp.sims)
}

/// The frame solved by Gauss-Newton from `u` (or, given the two answers before, their linear
/// extrapolation), clamped to the bounds; `u` becomes its answer, the Jacobian is kept in `jac` for the
/// next frame. Err(simulations spent) when the simulation fails at the seed.
fn solve_gauss_newton(
    fp: FrameProblem,
    u: &mut [f64],
    before: Option<(&[f64], &[f64])>,
    predicted: Option<Vec<DVec3>>,
    jac: &mut Option<Vec<f64>>,
) -> std::result::Result<Solved, usize> {
    let opt = fp.opt;
    let bounds = if matches!(opt.constraint, Constraint::Bounds | Constraint::Positive) {
        Some((opt.lower, opt.upper))
    } else {
        None
    };
    let clamp = |v: f64| if let Some((lo, hi)) = bounds { v.clamp(lo, hi) } else { v };
    let x: Vec<f64> = match before {
        // (a solved jaw's variable, its velocity, is seeded with the last one)
        Some((a, b)) => (0..a.len()).map(|c| clamp(2.0 * a[c] - b[c])).chain(u[a.len()..].iter().copied()).collect(),
        None => u.iter().map(|v| clamp(*v)).collect(),
    };
    let n_present = fp.present();
    let present: Vec<bool> = fp.target.iter().map(|m| m.is_finite()).collect();
    let mut reg = Vec::new();
    fp.regularisation_rows(&x, &mut reg);
    let rows = CarriedRows { present: &present, extra: reg.len(), n: x.len() };
    let mut sub = jac.as_ref().and_then(|full| rows.of(full));
    let mut pb = Problem::new(fp, opt.max_evals());
    // the first step from a predicted residual (`predict.rs`), else from the seed's simulated one
    let first = match (&predicted, &sub) {
        (Some(at), Some(j)) => super::predict::simulate_predicted_step(&mut pb, &x, at, j, bounds),
        _ => None,
    };
    let from_prediction = first.is_some();
    let (x, r) = match first {
        Some(xr) => xr,
        None => {
            let mut r = Vec::new();
            if !pb.residuals(&x, &mut r) {
                return Err(pb.inner.sims);
            }
            pb.accept();
            (x, r)
        }
    };
    let go = GaussNewtonOptions {
        bounds,
        tol_cost: (opt.tol_rms_mm / 1000.0).powi(2) * n_present as f64,
        tol_rows: 3 * n_present,
        broyden_on_reject: opt.broyden_on_reject,
        rejects_before_refresh: opt.rejects_before_refresh,
        fd_step: 1e-3,
        min_predicted_decrease: if from_prediction {
            opt.min_predicted_decrease.max(super::predict::STOP_AFTER_PREDICTED_STEP)
        } else {
            opt.min_predicted_decrease
        },
        stop_from_first: from_prediction,
    };
    let res = gauss_newton(&mut pb, x, r, &mut sub, &go);
    *jac = sub.map(|sub| rows.scatter(jac.take(), &sub));
    u.copy_from_slice(&res.x);
    Ok((res.iters, res.termination, res.r, pb.inner.sims))
}

/// The Jacobian carried from frame to frame has a row for every tracked marker (3 each, then the
/// regularisation's `extra` rows), whether present or not; a frame's solver sees the rows of the
/// markers it has. A gap in the recording (a marker lost, then back) then keeps the Jacobian instead
/// of recomputing it by finite differences at each change of the present set (n simulations each
/// time: on JawMoCap with three gaps of 2–15 frames per marker, the calibration ran 2× longer);
/// a lost marker's rows wait as they were, NaN until first known. With every marker present the
/// rows are the solver's own, so a recording without gaps gives the same bits as before.
struct CarriedRows<'a> {
    present: &'a [bool],
    extra: usize,
    n: usize,
}

impl CarriedRows<'_> {
    fn full_len(&self) -> usize {
        (3 * self.present.len() + self.extra) * self.n
    }

    /// The present markers' rows and the extra rows of the carried Jacobian `full`; None when it has
    /// another size or one of those rows is not known yet.
    fn of(&self, full: &[f64]) -> Option<Vec<f64>> {
        if full.len() != self.full_len() {
            return None;
        }
        let rn = 3 * self.n;
        let mut sub = Vec::with_capacity(self.full_len());
        for (k, _) in self.present.iter().enumerate().filter(|(_, p)| **p) {
            sub.extend_from_slice(&full[k * rn..(k + 1) * rn]);
        }
        sub.extend_from_slice(&full[self.present.len() * rn..]);
        sub.iter().all(|v| !v.is_nan()).then_some(sub)
    }

    /// `sub` (the solver's rows) written into the carried Jacobian `old` (a new one, every row
    /// unknown, when there is none of this size).
    fn scatter(&self, old: Option<Vec<f64>>, sub: &[f64]) -> Vec<f64> {
        let mut full = old.filter(|f| f.len() == self.full_len()).unwrap_or_else(|| vec![f64::NAN; self.full_len()]);
        let rn = 3 * self.n;
        let mut at = 0;
        for (k, _) in self.present.iter().enumerate().filter(|(_, p)| **p) {
            full[k * rn..(k + 1) * rn].copy_from_slice(&sub[at..at + rn]);
            at += rn;
        }
        full[self.present.len() * rn..].copy_from_slice(&sub[at..]);
        full
    }
}

/// Where a frame's search starts.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Seed {
    /// The previous answer (extrapolated from the two before, with Gauss-Newton).
    Usual,
    /// The previous answer itself.
    Previous,
    /// The previous commands halved (towards rest).
    Halfway,
    /// Every command at rest (0).
    Rest,
}

impl Seed {
    /// The seeds a failed frame is tried again from, in order.
    const RECOVERY: [Seed; 3] = [Seed::Previous, Seed::Halfway, Seed::Rest];

    fn name(self) -> &'static str {
        match self {
            Seed::Usual => "usual",
            Seed::Previous => "previous answer",
            Seed::Halfway => "halfway to rest",
            Seed::Rest => "rest",
        }
    }

    /// Whether the seed starts from the previous answer (the smoothing then goes on from it).
    fn keeps_previous(self) -> bool {
        matches!(self, Seed::Usual | Seed::Previous)
    }

    /// The seed's commands from the previous answer `u` (in place).
    fn apply(self, u: &mut [f64]) {
        match self {
            Seed::Usual | Seed::Previous => {}
            Seed::Halfway => u.iter_mut().for_each(|v| *v *= 0.5),
            Seed::Rest => u.iter_mut().for_each(|v| *v = 0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::face::Face;

    /// The rest positions of `nodes` pulled 1 mm up: a target the muscles can follow.
    fn targets(face: &Face, nodes: &[u32]) -> Vec<DVec3> {
        nodes.iter().map(|&n| face.state.x[n as usize] + DVec3::new(0.0, 1e-3, 0.0)).collect()
    }

    #[test]
    fn a_frame_whose_seed_blows_up_is_solved_from_rest_and_reported() {
        let face = Face::default_face().unwrap();
        let (model, nodes) = (&face.model, [0u32, 17, 61, 291]);
        let opt = InversionOptions { constraint: Constraint::None, ..InversionOptions::default() };
        let mut inv = Inversion::new(model, &face.state, &nodes, &opt).unwrap();
        let target = targets(&face, &nodes);
        for _ in 0..2 {
            inv.solve_frame(model, &target, 0.0).unwrap().expect("a frame near rest is solved");
        }
        // the previous answers as a diverged solver would leave them: absurd commands
        let nc = model.nc();
        inv.u[..nc].iter_mut().for_each(|v| *v = 1e9);
        inv.result.commands.iter_mut().for_each(|c| c.iter_mut().for_each(|v| *v = 1e9));
        let rep = inv.solve_frame(model, &target, 0.0).unwrap().expect("the frame is recovered, not the end");
        assert!(rep.rms_mm.is_finite() && rep.commands.iter().all(|v| v.abs() < 1e3), "{rep:?}");
        assert_eq!(inv.result.recoveries.len(), 1, "{:?}", inv.result.recoveries);
        let r = &inv.result.recoveries[0];
        assert_eq!((r.frame, r.seed.as_str()), (2, "rest"), "{r:?}");
        assert!(r.cause.contains("frame 2"), "{}", r.cause);
        assert!(inv.result.stopped.is_none());
        // and the run goes on from there
        inv.solve_frame(model, &target, 0.0).unwrap().expect("the next frame is solved");
        assert_eq!(inv.result.commands.len(), 4);
    }
}
