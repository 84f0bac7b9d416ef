//! Calibration: the model fitted to the talker on the training part of one or more takes, by
//! alternating with the inversion (block-coordinate descent: the commands with the parameters fixed,
//! then the parameters with the commands fixed).
//!
//! 1. **Strength gains.** A control whose commands sit at the top of their range cannot reach the data:
//!    its gain on its muscles' force rises until the 95th percentile of its training commands is
//!    [`TARGET_Q95`] (the product gain × command is what the data identify; this fixes the command's
//!    scale), within [`GAIN_BOUNDS`]; a round is kept only if the training RMS falls.
//! 2. **The corrective** ([`crate::calibrate::corrective`]): what the physics misses at the tracked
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
use crate::calibrate::profile::GAIN_BOUNDS;
use crate::calibrate::Profile;
use crate::error::{CoreError, Result};
use crate::evaluation::floor::{frame_rms, median};
use crate::inversion::track::InversionOptions;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The 95th percentile a control's training commands are brought to by its gain.
pub const TARGET_Q95: f64 = 0.8;

/// What a calibration fits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrateOptions {
    /// Rounds of the strength gains (0: none). Default 2. Bounds 0 … 5.
    pub gain_rounds: usize,
    /// Learn the corrective. Default true.
    pub corrective: bool,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions { gain_rounds: 2, corrective: true }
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
    /// `gains` or `corrective`.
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
        let scale = DVec3::from_array(self.targets.scale);
        let cmds = self.commands()[..n].to_vec();
        let mut fit = TrainingFit {
            nodes: self.targets.tracked.iter().map(|p| p.1).collect(),
            residuals: Vec::new(),
            phi: Vec::new(),
            commands: Vec::new(),
            rms_mm: Vec::new(),
        };
        let corrections = self.corrections(&cmds);
        for k in train.start..n {
            let data = self.tracked_targets(k);
            let res: Vec<DVec3> = (0..t).map(|j| data[j] - self.trail[k][j]).collect();
            let shown: Vec<DVec3> = match &corrections {
                Some(c) => (0..t).map(|j| (res[j] - c[k][j]) / scale * 1000.0).collect(),
                None => res.iter().map(|v| *v / scale * 1000.0).collect(),
            };
            fit.rms_mm.extend(frame_rms(&shown, &vec![DVec3::ZERO; t]));
            fit.phi.push(features(&cmds[k], self.targets.jaw[k]));
            fit.commands.push(cmds[k].clone());
            fit.residuals.push(res);
        }
        Ok(fit)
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

fn invert_all(studies: &mut [Study], profile: &Profile, opt: &InversionOptions) -> Result<Vec<TrainingFit>> {
    studies
        .iter_mut()
        .map(|s| {
            s.set_profile(Some(profile.clone()))?;
            s.invert_training(opt)
        })
        .collect()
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
/// tracked nodes (a take without a node leaves its rows missing).
fn learn_field(fits: &[TrainingFit]) -> Option<Field> {
    let mut nodes: Vec<u32> = fits.iter().flat_map(|f| f.nodes.iter().copied()).collect();
    nodes.sort_unstable();
    nodes.dedup();
    let (mut residuals, mut phi) = (Vec::new(), Vec::new());
    for f in fits {
        let at: Vec<Option<usize>> = nodes.iter().map(|v| f.nodes.iter().position(|n| n == v)).collect();
        for (r, x) in f.residuals.iter().zip(&f.phi) {
            residuals.push(at.iter().map(|j| j.map_or(DVec3::NAN, |j| r[j])).collect());
            phi.push(x.clone());
        }
    }
    let n = residuals.len();
    Field::learn(&nodes, &residuals, &phi, 0..n)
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
    let before: Vec<Option<Profile>> = studies.iter().map(|s| s.profile().cloned()).collect();
    let fitted = fit(studies, opt, o, progress);
    if fitted.is_err() {
        for (s, p) in studies.iter_mut().zip(before) {
            // the profile was applied to this study before: it applies again
            let _ = s.set_profile(p);
        }
    }
    fitted
}

fn fit(
    studies: &mut [Study],
    opt: &InversionOptions,
    o: &CalibrateOptions,
    progress: &mut dyn FnMut(&str, f64) -> bool,
) -> Result<Calibration> {
    o.validate()?;
    Study::check_calibration(studies)?;
    let controls = studies[0].base.controls.clone();
    let mut profile = Profile::neutral(&controls);
    let total = (1 + o.gain_rounds + o.corrective as usize) as f64;
    let mut step = 0.0;
    let mut tick = |stage: &str, step: &mut f64| -> Result<()> {
        *step += 1.0;
        if progress(stage, *step / total) {
            Ok(())
        } else {
            Err(CoreError::arg("calibrate", "cancelled"))
        }
    };
    let mut fits = invert_all(studies, &profile, opt)?;
    let mut rounds = vec![Round { stage: "default face", train_rms_mm: pooled_rms(&fits), kept: true }];
    tick("default face", &mut step)?;
    for _ in 0..o.gain_rounds {
        let gains = next_gains(&profile, &controls, &fits);
        if gains == profile.gains {
            break;
        }
        let trial = Profile { gains, ..profile.clone() };
        let trial_fits = invert_all(studies, &trial, opt)?;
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
            fits = invert_all(studies, &profile, opt)?;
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
