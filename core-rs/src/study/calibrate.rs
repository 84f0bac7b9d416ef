//! Calibration: the model fitted to the talker on the training part of one or more takes, by
//! alternating with the inversion (block-coordinate descent: the commands with the parameters fixed,
//! then the parameters with the commands fixed).
//!
//! 1. **The tissue's stiffness** ([`TISSUE_PATH`]): the muscle layer and the tissue's volume modulus
//!    softened together, step by step along a path, while the training RMS falls by 1 % a step — each
//!    step judged with the commands free of the effort term (`fit_tissue` says why). A softer layer
//!    under the skin lets a muscle's pull spread and the skin slide over the skull, so it changes the
//!    directions the muscles move the markers in, which the gains cannot (measured on the four
//!    AnimFace takes before it was a stage: the residual left by the muscles' pulling directions,
//!    `Study::muscle_reach`, fell 3–18 % on three takes at the path's first two steps and rose on
//!    EyebrowsMoCap's; each take's own training part chooses).
//! 2. **Strength gains.** A control whose commands sit at the top of their range cannot reach the data:
//!    its gain on its muscles' force rises until the 95th percentile of its training commands is
//!    [`TARGET_Q95`] (the product gain × command is what the data identify; this fixes the command's
//!    scale), within [`GAIN_BOUNDS`]; a round is kept only if the training RMS falls.
//! 3. **The corrective** ([`crate::calibrate::corrective`]): what the physics misses at the tracked
//!    markers, linear in the commands and the jaw, learned on the training residuals of the commands the
//!    physics found. It is added *after* the inversion, never inside it: inside, the commands learned to
//!    drive the corrective instead of the muscles (measured on the four AnimFace takes: JawMoCap's
//!    commands at their bound in every test frame and its test RMS 1.94 → 4.00 mm; EyebrowsMoCap's
//!    training RMS 0.78 mm against 1.94 on test), so the commands stay the physics' own.
//!
//! Only the tracked markers of the training part take part: held-out markers and the test part are
//! never read.

use super::Study;
use crate::calibrate::corrective::{features, Field};
use crate::calibrate::profile::{TissueScales, GAIN_BOUNDS};
use crate::calibrate::Profile;
use crate::error::{CoreError, Result};
use crate::evaluation::floor::{frame_rms, median};
use crate::inversion::track::InversionOptions;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The 95th percentile a control's training commands are brought to by its gain.
pub const TARGET_Q95: f64 = 0.8;

/// The tissue stage's steps (muscle layer, volume modulus scales), tried in order from the default
/// face's (1, 1): the volume softened faster than the layer (on its own it changed the muscles'
/// directions more). A third step, (0.07, 0.0125), diverged on the training part of three of the four
/// AnimFace takes. Every step keeps the skin's and the dermis' springs and the restoration to the
/// skull as they are, so the face still returns to rest.
pub const TISSUE_PATH: [(f64, f64); 2] = [(0.33, 0.2), (0.15, 0.05)];

/// What a calibration fits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrateOptions {
    /// Rounds of the strength gains (0: none). Default 2. Bounds 0 … 5.
    pub gain_rounds: usize,
    /// Learn the corrective. Default true.
    pub corrective: bool,
    /// Fit the tissue's stiffness (the muscle layer's and the volume's scales along [`TISSUE_PATH`]).
    /// Default true.
    pub tissue: bool,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions { gain_rounds: 2, corrective: true, tissue: true }
    }
}

impl CalibrateOptions {
    /// Reads options from JSON (`{}` = the defaults; an unknown field is refused), checked: the error
    /// names the field.
    pub fn from_json(text: &str) -> Result<Self> {
        let o: CalibrateOptions = crate::error::from_json_fields(text, "calibrate options")?;
        o.validate()?;
        Ok(o)
    }

    /// Checks the bounds; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if self.gain_rounds > 5 {
            return Err(CoreError::arg("gain_rounds", format!("{}: at most 5 rounds", self.gain_rounds)));
        }
        Ok(())
    }
}

/// One round's figure.
#[derive(Debug, Clone, Serialize)]
pub struct Round {
    /// `default face`; `tissue: the default, commands free` and `tissue: softer, commands free` (the
    /// tissue stage's judging runs, without the effort term), then `tissue` (the tissue kept, with the
    /// inversion's own cost); `gains`; `corrective`.
    pub stage: &'static str,
    /// The training part's RMS median (mm, talker's) after the round's inversion, pooled over the takes.
    pub train_rms_mm: Option<f64>,
    /// Whether the round's parameters were kept.
    pub kept: bool,
}

/// A calibration's result.
#[derive(Debug, Clone, Serialize)]
pub struct Calibration {
    /// The profile fitted.
    pub profile: Profile,
    /// Each round, in order.
    pub rounds: Vec<Round>,
    /// Training frames used, over all takes.
    pub frames: usize,
}

/// What a training inversion leaves for the parameters' fit.
#[derive(Clone)]
struct TrainingFit {
    nodes: Vec<u32>,
    residuals: Vec<Vec<DVec3>>,
    phi: Vec<Vec<f64>>,
    commands: Vec<Vec<f64>>,
    rms_mm: Vec<f64>,
}

impl Study {
    /// The frames a calibration may fit: the training part of the split, else every frame.
    pub fn training_frames(&self) -> std::ops::Range<usize> {
        self.split.map_or(0..self.frames(), |s| s.train())
    }

    /// Inverts the training part from rest with the study's profile; what the parameters are fitted to.
    fn invert_training(&mut self, opt: &InversionOptions) -> Result<TrainingFit> {
        let train = self.training_frames();
        self.start_inversion(opt)?;
        while self.commands().len() < train.end {
            if self.step()?.is_none() {
                break;
            }
        }
        let n = self.commands().len().min(train.end);
        let t = self.targets.tracked.len();
        let cmds = self.commands()[..n].to_vec();
        let mut fit = TrainingFit {
            nodes: self.targets.tracked.iter().map(|p| p.1).collect(),
            residuals: Vec::new(),
            phi: Vec::new(),
            commands: Vec::new(),
            rms_mm: Vec::new(),
        };
        for k in train.start..n {
            let data = self.tracked_targets(k);
            fit.residuals.push((0..t).map(|j| data[j] - self.trail[k][j]).collect());
            fit.phi.push(features(&cmds[k], self.targets.jaw[k]));
            fit.commands.push(cmds[k].clone());
        }
        fit.rms_mm = self.training_rms_mm(&fit);
        Ok(fit)
    }

    /// Each frame of `fit` with a tracked marker present, its RMS in the talker's mm with the study's
    /// corrective (if it has one) at the frame's commands and jaw taken off the physics' residuals:
    /// the figure the rounds compare. The inversion never sees the corrective, so a fit made before
    /// the profile had one is judged with it here without inverting the training part again.
    fn training_rms_mm(&self, fit: &TrainingFit) -> Vec<f64> {
        let scale = DVec3::from_array(self.targets.scale);
        let field = self.field.as_ref();
        let frame = |(res, x): (&Vec<DVec3>, &Vec<f64>)| {
            let shown: Vec<DVec3> = match field {
                Some(f) => {
                    res.iter().zip(&fit.nodes).map(|(r, &v)| (*r - f.at(v as usize, x)) / scale * 1000.0).collect()
                }
                None => res.iter().map(|r| *r / scale * 1000.0).collect(),
            };
            frame_rms(&shown, &vec![DVec3::ZERO; shown.len()])
        };
        fit.residuals.iter().zip(&fit.phi).filter_map(frame).collect()
    }

    /// The shape of a calibration's inputs: the same model (controls) in every study, each prepared.
    fn check_calibration(studies: &[Study]) -> Result<()> {
        let first = studies.first().ok_or_else(|| CoreError::arg("calibrate", "no take"))?;
        for (i, s) in studies.iter().enumerate() {
            if s.targets.tracked.is_empty() {
                return Err(CoreError::arg("calibrate", format!("take {i}: no tracked marker (prepare it first)")));
            }
            if s.base.controls != first.base.controls {
                return Err(CoreError::arg("calibrate", format!("take {i}: another muscle set than take 0's")));
            }
            if s.training_frames().len() < 60 {
                return Err(CoreError::arg("calibrate", format!("take {i}: fewer than 60 training frames")));
            }
        }
        Ok(())
    }
}

/// The takes a calibration pools: each one's place among the takes given (what a leave-one-out
/// calibration's subsets share), and the training fits already made, when they are kept.
struct Pool<'m> {
    ids: Vec<usize>,
    memo: Option<&'m mut Memo>,
}

/// Training fits already made, by take, profile and options: the subsets of a leave-one-out
/// calibration share the stages that do not depend on which takes are pooled (the default face, the
/// tissue's trials), and each such inversion runs once. An inversion from rest is a function of the
/// take, the profile and the options alone, so a fit reused is the bits a new one would be.
#[derive(Default)]
struct Memo {
    fits: Vec<(usize, Profile, InversionOptions, TrainingFit)>,
    /// Take inversions run and reused.
    run: usize,
    reused: usize,
}

impl Memo {
    /// Where take `id`'s fit with `profile` and `opt` is, if it was made.
    fn find(&self, id: usize, profile: &Profile, opt: &InversionOptions) -> Option<usize> {
        self.fits.iter().position(|(i, p, o, _)| *i == id && p == profile && o == opt)
    }
}

/// Whether rayon's pool, called from, has more threads than `takes` (never in the wasm module: it has
/// one thread, and `prefetch` is a no-op there).
#[cfg(not(target_arch = "wasm32"))]
fn spare_threads(takes: usize) -> bool {
    rayon::current_thread_index().is_some() && rayon::current_num_threads() > takes
}
#[cfg(target_arch = "wasm32")]
fn spare_threads(_takes: usize) -> bool {
    false
}

/// The fits the next stages may need (`jobs`: each a profile and options, for every take), made now
/// at once on rayon's pool — each take's study forked per job — when the pool has more threads than
/// there are takes (one take calibrated on a machine of several cores) and the pool keeps fits: the
/// default face's inversions and the tissue's trials do not depend on one another, only the choice
/// between them does. A trial the choice never reaches costs a core's time, not the calibration's.
/// The fits are the bits the stages would make (an inversion from rest depends on the take, the profile
/// and the options alone); one that fails is left for its stage to make and report.
#[cfg(not(target_arch = "wasm32"))]
fn prefetch(studies: &[Study], pool: &mut Pool, jobs: &[(Profile, InversionOptions)]) {
    use rayon::prelude::*;
    let Some(memo) = pool.memo.as_deref_mut() else { return };
    if !spare_threads(studies.len()) {
        return;
    }
    let todo: Vec<(usize, usize)> = (0..studies.len())
        .flat_map(|i| (0..jobs.len()).map(move |j| (i, j)))
        .filter(|&(i, j)| memo.find(pool.ids[i], &jobs[j].0, &jobs[j].1).is_none())
        .collect();
    if todo.len() < 2 {
        return;
    }
    let fits: Vec<Result<TrainingFit>> = todo
        .par_iter()
        .map(|&(i, j)| {
            let mut s = studies[i].fork();
            s.set_profile(Some(jobs[j].0.clone()))?;
            s.invert_training(&jobs[j].1)
        })
        .collect();
    for (&(i, j), f) in todo.iter().zip(fits) {
        if let Ok(f) = f {
            memo.fits.push((pool.ids[i], jobs[j].0.clone(), jobs[j].1.clone(), f));
            memo.run += 1;
        }
    }
}
#[cfg(target_arch = "wasm32")]
fn prefetch(_: &[Study], _: &mut Pool, _: &[(Profile, InversionOptions)]) {}

/// Each take's training part inverted with `profile` (or reused from the pool's memo).
fn invert_all(
    studies: &mut [Study],
    pool: &mut Pool,
    profile: &Profile,
    opt: &InversionOptions,
) -> Result<Vec<TrainingFit>> {
    let Some(memo) = pool.memo.as_deref_mut() else {
        return invert_each(studies.iter_mut().collect(), profile, opt);
    };
    let find = |memo: &Memo, id: usize| memo.find(id, profile, opt);
    let missing: Vec<bool> = pool.ids.iter().map(|&id| find(memo, id).is_none()).collect();
    let to_run: Vec<&mut Study> = studies.iter_mut().zip(&missing).filter(|(_, &m)| m).map(|(s, _)| s).collect();
    let n_run = to_run.len();
    let fresh = invert_each(to_run, profile, opt)?;
    let ids_run = pool.ids.iter().zip(&missing).filter(|(_, &m)| m).map(|(&id, _)| id);
    for (id, f) in ids_run.zip(fresh) {
        memo.fits.push((id, profile.clone(), opt.clone(), f));
    }
    memo.run += n_run;
    memo.reused += pool.ids.len() - n_run;
    Ok(pool.ids.iter().map(|&id| memo.fits[find(memo, id).expect("just made")].3.clone()).collect())
}

/// Each of `studies`' training part inverted with `profile`, the takes at once on rayon's pool when
/// called from it natively (the CLI's `calibrate` of several takes: each take's inversion is its own,
/// so the result is the same bits in any order), one after the other elsewhere (the wasm module has no
/// threads).
fn invert_each(studies: Vec<&mut Study>, profile: &Profile, opt: &InversionOptions) -> Result<Vec<TrainingFit>> {
    let one = |s: &mut Study| {
        s.set_profile(Some(profile.clone()))?;
        s.invert_training(opt)
    };
    #[cfg(not(target_arch = "wasm32"))]
    if studies.len() > 1 && rayon::current_thread_index().is_some() {
        use rayon::prelude::*;
        return studies.into_par_iter().map(one).collect();
    }
    studies.into_iter().map(one).collect()
}

/// The tissue stage: the first `steps` of [`TISSUE_PATH`] judged against the default tissue with the
/// commands free of the effort term (`w_size` 0; the change term stays). With it, a softer face
/// needs smaller commands for the same motion and so pays less effort: the stage would soften the
/// face for the prior's sake (measured: a synthetic talker made by the default face itself fitted at
/// 0.92 mm by the default face and 0.80 by the path's first step; commands free, 0.22 against
/// 0.64). Returns the scales kept, if any; `tick` after each step.
fn fit_tissue(
    studies: &mut [Study],
    pool: &mut Pool,
    profile: &Profile,
    opt: &InversionOptions,
    steps: usize,
    rounds: &mut Vec<Round>,
    tick: &mut dyn FnMut() -> Result<()>,
) -> Result<Option<TissueScales>> {
    if steps == 0 {
        return Ok(None);
    }
    let judge = commands_free(opt);
    let trials: Vec<(Profile, InversionOptions)> = TISSUE_PATH[..steps]
        .iter()
        .map(|&(muscle_layer, volume)| {
            let tissue = Some(TissueScales { muscle_layer, volume });
            (Profile { tissue, ..profile.clone() }, judge.clone())
        })
        .collect();
    prefetch(studies, pool, &trials);
    let mut best = invert_all(studies, pool, profile, &judge)?;
    let mut best_rms = pooled_rms(&best);
    rounds.push(Round { stage: "tissue: the default, commands free", train_rms_mm: best_rms, kept: true });
    let mut kept = None;
    for (trial, _) in &trials {
        // a tissue the training part does not get through (a diverging run) is a step not taken
        let trial_fits = invert_all(studies, pool, trial, &judge).ok().filter(|f| same_frames(f, &best));
        let after = trial_fits.as_ref().and_then(|f| pooled_rms(f));
        let better = matches!((best_rms, after), (Some(b), Some(a)) if a < 0.99 * b);
        rounds.push(Round { stage: "tissue: softer, commands free", train_rms_mm: after, kept: better });
        tick()?;
        match trial_fits {
            Some(f) if better => (best, best_rms, kept) = (f, after, trial.tissue),
            _ => break,
        }
    }
    Ok(kept)
}

/// The tissue stage's judge: `opt` with the commands free of the effort term (`fit_tissue` says why).
fn commands_free(opt: &InversionOptions) -> InversionOptions {
    InversionOptions { w_size: 0.0, ..opt.clone() }
}

/// Whether two sets of training fits reached the same frames (a run that stopped early did not).
fn same_frames(a: &[TrainingFit], b: &[TrainingFit]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.phi.len() == y.phi.len())
}

fn pooled_rms(fits: &[TrainingFit]) -> Option<f64> {
    median(&mut fits.iter().flat_map(|f| f.rms_mm.iter().copied()).collect())
}

/// Each control's new gain from the 95th percentile of its training commands over every take.
fn next_gains(profile: &Profile, controls: &[String], fits: &[TrainingFit]) -> Vec<(String, f64)> {
    controls
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let mut v: Vec<f64> = fits.iter().flat_map(|f| f.commands.iter().map(move |u| u[c])).collect();
            v.sort_by(f64::total_cmp);
            let q95 = if v.is_empty() { 0.0 } else { crate::math::metrics::quantile(&v, 0.95) };
            let g = profile.gain(name);
            let g = if q95 > TARGET_Q95 { (g * q95 / TARGET_Q95).clamp(GAIN_BOUNDS[0], GAIN_BOUNDS[1]) } else { g };
            (name.clone(), g)
        })
        .collect()
}

/// The corrective learned on every take's training residuals: one field over the union of their
/// tracked nodes (a take without a node leaves its rows missing), its ridge judged by leave one take
/// out when there are several ([`Field::learn_across`]).
fn learn_field(fits: &[TrainingFit]) -> Option<Field> {
    let mut nodes: Vec<u32> = fits.iter().flat_map(|f| f.nodes.iter().copied()).collect();
    nodes.sort_unstable();
    nodes.dedup();
    let (mut residuals, mut phi, mut takes) = (Vec::new(), Vec::new(), Vec::new());
    for f in fits {
        let at: Vec<Option<usize>> = nodes.iter().map(|v| f.nodes.iter().position(|n| n == v)).collect();
        let start = residuals.len();
        for (r, x) in f.residuals.iter().zip(&f.phi) {
            residuals.push(at.iter().map(|j| j.map_or(DVec3::NAN, |j| r[j])).collect());
            phi.push(x.clone());
        }
        takes.push(start..residuals.len());
    }
    Field::learn_across(&nodes, &residuals, &phi, &takes)
}

/// Fits a profile to the training parts of `studies` (each prepared, with or without a split), starting
/// from the default face; `progress(stage, fraction)` may return false to cancel. The studies are left
/// with the profile applied and their inversions dropped; on an error (a cancel included) each keeps the
/// profile it had (its inversion is dropped).
pub fn calibrate(
    studies: &mut [Study],
    opt: &InversionOptions,
    o: &CalibrateOptions,
    progress: &mut dyn FnMut(&str, f64) -> bool,
) -> Result<Calibration> {
    let before = profiles(studies);
    // with threads to spare the fits are kept, so that the stages' independent inversions can run at
    // once (`prefetch`)
    let mut memo = Memo::default();
    let memo = spare_threads(studies.len()).then_some(&mut memo);
    let mut pool = Pool { ids: (0..studies.len()).collect(), memo };
    let fitted = fit(studies, &mut pool, opt, o, progress);
    if fitted.is_err() {
        restore(studies, before);
    }
    fitted
}

/// Each study's profile, for [`restore`].
fn profiles(studies: &[Study]) -> Vec<Option<Profile>> {
    studies.iter().map(|s| s.profile().cloned()).collect()
}

/// Puts each study's profile back as it was.
fn restore(studies: &mut [Study], before: Vec<Option<Profile>>) {
    for (s, p) in studies.iter_mut().zip(before) {
        // the profile was applied to this study before: it applies again
        let _ = s.set_profile(p);
    }
}

/// Each take's profile fitted to the training parts of the others (leave one take out): what a take
/// of the talker that the profile was not fitted on gets.
#[derive(Debug, Clone, Serialize)]
pub struct LeaveOneOut {
    /// Per take, in order, the calibration on the other takes.
    pub calibrations: Vec<Calibration>,
    /// Take inversions of the training parts run.
    pub inversions_run: usize,
    /// ... and reused from another calibration of the set.
    pub inversions_reused: usize,
}

/// [`calibrate`] once per take on the other takes (in their order), each the same bits as a
/// calibration of those takes alone, with the inversions the calibrations share (the default face's,
/// the tissue's trials, a same gains round) run once. At least two takes. The studies keep the
/// profiles they had; `progress` as [`calibrate`]'s, over the whole.
pub fn calibrate_leave_one_out(
    studies: &mut [Study],
    opt: &InversionOptions,
    o: &CalibrateOptions,
    progress: &mut dyn FnMut(&str, f64) -> bool,
) -> Result<LeaveOneOut> {
    let n = studies.len();
    if n < 2 {
        return Err(CoreError::arg("calibrate", format!("leave one take out needs two takes or more, not {n}")));
    }
    let before = profiles(studies);
    let mut memo = Memo::default();
    let mut calibrations = Vec::new();
    for k in 0..n {
        // take k last, the others in their order: the subset is the first n − 1
        studies[k..].rotate_left(1);
        let mut pool = Pool { ids: (0..n).filter(|&i| i != k).collect(), memo: Some(&mut memo) };
        let mut part = |stage: &str, f: f64| progress(stage, (k as f64 + f) / n as f64);
        let fitted = fit(&mut studies[..n - 1], &mut pool, opt, o, &mut part);
        studies[k..].rotate_right(1);
        match fitted {
            Ok(c) => calibrations.push(c),
            Err(e) => {
                restore(studies, before);
                return Err(e);
            }
        }
    }
    restore(studies, before);
    Ok(LeaveOneOut { calibrations, inversions_run: memo.run, inversions_reused: memo.reused })
}

fn fit(
    studies: &mut [Study],
    pool: &mut Pool,
    opt: &InversionOptions,
    o: &CalibrateOptions,
    progress: &mut dyn FnMut(&str, f64) -> bool,
) -> Result<Calibration> {
    o.validate()?;
    Study::check_calibration(studies)?;
    let controls = studies[0].base.controls.clone();
    let mut profile = Profile::neutral(&controls);
    let tissue_steps = if o.tissue { TISSUE_PATH.len() } else { 0 };
    let total = (1 + tissue_steps + o.gain_rounds + o.corrective as usize) as f64;
    let mut step = 0.0;
    let mut tick = |stage: &str, step: &mut f64| -> Result<()> {
        *step += 1.0;
        if progress(stage, *step / total) {
            Ok(())
        } else {
            Err(CoreError::arg("calibrate", "cancelled"))
        }
    };
    if o.tissue {
        prefetch(studies, pool, &[(profile.clone(), opt.clone()), (profile.clone(), commands_free(opt))]);
    }
    let mut fits = invert_all(studies, pool, &profile, opt)?;
    let mut rounds = vec![Round { stage: "default face", train_rms_mm: pooled_rms(&fits), kept: true }];
    tick("default face", &mut step)?;
    if let Some(t) =
        fit_tissue(studies, pool, &profile, opt, tissue_steps, &mut rounds, &mut || tick("tissue", &mut step))?
    {
        profile.tissue = Some(t);
        fits = invert_all(studies, pool, &profile, opt)?;
        rounds.push(Round { stage: "tissue", train_rms_mm: pooled_rms(&fits), kept: true });
    }
    for _ in 0..o.gain_rounds {
        let gains = next_gains(&profile, &controls, &fits);
        if gains == profile.gains {
            break;
        }
        let trial = Profile { gains, ..profile.clone() };
        let trial_fits = invert_all(studies, pool, &trial, opt)?;
        let (before, after) = (pooled_rms(&fits), pooled_rms(&trial_fits));
        let kept = matches!((before, after), (Some(b), Some(a)) if a < 0.99 * b);
        rounds.push(Round { stage: "gains", train_rms_mm: after, kept });
        tick("gains", &mut step)?;
        if !kept {
            break;
        }
        (profile, fits) = (trial, trial_fits);
    }
    if o.corrective {
        if let Some(field) = learn_field(&fits) {
            // the same commands (the inversion does not see the corrective): only the figure changes
            profile.corrective = Some(field);
            for (s, f) in studies.iter_mut().zip(&mut fits) {
                s.set_profile(Some(profile.clone()))?;
                f.rms_mm = s.training_rms_mm(f);
            }
            rounds.push(Round { stage: "corrective", train_rms_mm: pooled_rms(&fits), kept: true });
        }
        tick("corrective", &mut step)?;
    }
    let frames = fits.iter().map(|f| f.phi.len()).sum();
    for s in studies.iter_mut() {
        s.set_profile(Some(profile.clone()))?;
    }
    Ok(Calibration { profile, rounds, frames })
}
