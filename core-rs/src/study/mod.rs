//! One job from a recording to its report: recording → preparation → correspondences → model →
//! inversion → evaluation. The CLI (`facedyn invert`, `emg`), the wasm `Engine` and the tests all drive
//! this one type, one frame at a time ([`Study::step`]) or all at once ([`Study::run`]).
//!
//! Each step clears what follows it: a new recording or preparation drops the targets' inversion, new
//! correspondences or jaw angles drop the inversion. What a failed step would have replaced is kept.
//!
//! ```
//! use facedyn_core::study::Study;
//! use facedyn_core::inversion::track::{Constraint, InversionOptions, Solver};
//! use facedyn_core::{ModelConfig, MuscleSet};
//!
//! // the paper's Experiment 1 is defined on its muscles (the default is the whole face)
//! let mut study = Study::new(&ModelConfig::with_muscles(MuscleSet::Paper))?;
//! study.load_experiment1()?; // the paper's synthetic recording: 36 frames, 11 tracked markers
//! study.truncate(4)?;        // keep the doctest short
//! // synthetic data made by the model: the paper's unregularised cost (`default()` is for recordings)
//! study.start_inversion(&InversionOptions::new(Solver::GaussNewton, Constraint::Bounds))?;
//! while let Some(frame) = study.step()? {
//!     assert!(frame.rms_mm < 0.01, "frame {}: {} mm", frame.frame, frame.rms_mm);
//! }
//! let report = study.evaluate()?;
//! assert_eq!(report.frames, 4);
//! assert!(report.mean_rho_tracked.unwrap() > 0.9);
//! # Ok::<(), facedyn_core::CoreError>(())
//! ```

use crate::error::{CoreError, Result};
use crate::evaluation::{Split, SplitOptions};
use crate::physics::config::ModelConfig;

use crate::inversion::track::{FrameReport, Inversion, InversionOptions, Stop};
use crate::io::{csv::CsvOptions, Format, Trajectory};
use crate::physics::model::{JawPose, Model};
use crate::preprocess::{prepare, PrepareOptions, Prepared, Role};
use glam::DVec3;

mod calibrate;
mod diagnose;
mod evaluate;
mod export;
pub use export::NodeChoice;
mod profile;
mod report;
pub use calibrate::{calibrate, calibrate_leave_one_out, CalibrateOptions, Calibration, LeaveOneOut, TISSUE_PATH};
pub use report::{AdaptSummary, JawSpan, PreparationSummary, Report};
mod parallel;
mod reach;
pub use diagnose::Diagnosis;
pub use reach::MuscleReach;
mod snapshot;
pub use snapshot::StudySnapshot;

/// The targets an inversion fits: per frame, per marker, a position in the model's frame (m, NaN =
/// missing), with the jaw angle per frame and the roles of the markers.
#[derive(Debug, Clone)]
struct Targets {
    names: Vec<String>,
    rate_hz: f64,
    frames: Vec<Vec<DVec3>>,
    jaw: Vec<JawPose>,
    tracked: Vec<(usize, u32)>,
    held_out: Vec<(usize, u32)>,
    /// The scale the targets' displacements carry (model metres per talker metre, per model axis).
    scale: [f64; 3],
}

impl Default for Targets {
    fn default() -> Self {
        Targets {
            names: Vec::new(),
            rate_hz: 0.0,
            frames: Vec::new(),
            jaw: Vec::new(),
            tracked: Vec::new(),
            held_out: Vec::new(),
            scale: [1.0; 3],
        }
    }
}

/// A study: the model, the recording, its preparation, the targets and their inversion.
pub struct Study {
    /// The default face (recordings are prepared against it).
    generic: Model,
    /// The face adapted to the talker, when the preparation asked for it.
    adapted: Option<Model>,
    recording: Option<(Format, Trajectory)>,
    prepared: Option<Prepared>,
    targets: Targets,
    inversion: Option<Inversion>,
    /// The true commands of a synthetic recording (Experiment 1), for Table I.
    reference: Option<Vec<Vec<f64>>>,
    /// Per solved frame, the tracked then held-out nodes' positions, kept as the inversion goes (its
    /// states are the replay's), so that the evaluation needs no second pass.
    trail: Vec<Vec<DVec3>>,
    /// How the preparation splits a take into training and test parts (None: no split).
    split_options: Option<SplitOptions>,
    /// The split of the targets' frames the last preparation made.
    split: Option<Split>,
    /// The default face's config before any profile.
    base: ModelConfig,
    /// The talker's profile applied to both faces, if any.
    profile: Option<crate::calibrate::Profile>,
    /// The profile's corrective spread over every epidermal node (indexed by node), if it has one.
    field: Option<crate::calibrate::corrective::Field>,
    /// With a profile: the default face without it, which recordings are prepared against (the
    /// preparation's choices do not depend on the talker's strengths).
    plain: Option<Model>,
}

impl Study {
    /// A study on the model built from `config`.
    pub fn new(config: &ModelConfig) -> Result<Self> {
        Ok(Study::with_model(Model::new(config)?))
    }

    /// A study on a model already built.
    pub fn with_model(model: Model) -> Self {
        Study {
            base: model.config.clone(),
            profile: None,
            field: None,
            plain: None,
            generic: model,
            adapted: None,
            recording: None,
            prepared: None,
            targets: Targets::default(),
            inversion: None,
            reference: None,
            trail: Vec::new(),
            split_options: None,
            split: None,
        }
    }

    /// A copy of the study with no inversion (the same recording, preparation, targets, split and
    /// profile): what a calibration inverts beside the study itself, each on a core of its own (natively:
    /// the wasm module has one).
    #[cfg(not(target_arch = "wasm32"))]
    pub(crate) fn fork(&self) -> Study {
        Study {
            base: self.base.clone(),
            profile: self.profile.clone(),
            field: self.field.clone(),
            plain: self.plain.clone(),
            generic: self.generic.clone(),
            adapted: self.adapted.clone(),
            recording: self.recording.clone(),
            prepared: self.prepared.clone(),
            targets: self.targets.clone(),
            inversion: None,
            reference: self.reference.clone(),
            trail: Vec::new(),
            split_options: self.split_options,
            split: self.split,
        }
    }

    /// A study on the default face built from `config` and the face adapted to a talker by `adapt` (what
    /// a stimulus link made on a talker's face carries), before any recording: [`Study::model`] is the
    /// talker's, [`Study::generic_model`] the default. The warp is checked like a preparation's.
    pub fn with_adaptation(config: &ModelConfig, adapt: crate::physics::config::AdaptConfig) -> Result<Self> {
        let mut cfg = config.clone();
        cfg.adapt = Some(adapt);
        let adapted = Model::new(&cfg)?;
        let mut s = Study::new(config)?;
        s.adapted = Some(adapted);
        Ok(s)
    }

    /// The model the targets are fitted with: the face adapted to the talker when the preparation
    /// adapted it, else the default face.
    pub fn model(&self) -> &Model {
        self.adapted.as_ref().unwrap_or(&self.generic)
    }

    /// True when the study's face is a talker's (adapted by the preparation, or built with one), so that
    /// the default face differs from it.
    pub fn is_adapted(&self) -> bool {
        self.adapted.is_some()
    }

    /// The default face, whatever the preparation did.
    pub fn generic_model(&self) -> &Model {
        &self.generic
    }

    /// Imports a marker file's bytes (`format` None = sniffed). The recording replaces the last one; the
    /// loaded targets stay until [`Study::prepare`] succeeds. On error nothing changes.
    pub fn import(&mut self, bytes: &[u8], format: Option<Format>, csv: &CsvOptions) -> Result<(Format, &Trajectory)> {
        let (f, t) = crate::io::read_bytes(bytes, format, csv)?;
        let r = self.recording.insert((f, t));
        Ok((r.0, &r.1))
    }

    /// Sets the recording (already read).
    pub fn set_recording(&mut self, format: Format, t: Trajectory) {
        self.recording = Some((format, t));
    }

    /// The recording imported, if any.
    pub fn recording(&self) -> Option<&Trajectory> {
        self.recording.as_ref().map(|r| &r.1)
    }

    /// Prepares the recording and loads the result as the targets, with the suggested tracked and
    /// held-out markers and the jaw angles. The recording must be at the model's rate after preparation.
    /// On error the targets loaded before stay.
    pub fn prepare(&mut self, o: &PrepareOptions) -> Result<&Prepared> {
        let raw = self.recording().ok_or_else(|| CoreError::arg("prepare", "import a recording first"))?;
        let (split, o) = self.split_for(raw, o)?;
        let mut p = prepare(raw, self.plain.as_ref().unwrap_or(&self.generic), &o)?;
        let model_rate = self.generic.config.integrator.frame_rate_hz;
        if (p.rate_hz - model_rate).abs() > 1e-9 {
            return Err(CoreError::arg("rate_hz", format!("{} Hz; the model runs at {model_rate} Hz", p.rate_hz)));
        }
        // the talker's face, built before anything is replaced (a warp that folds the tissue is an error)
        let adapted = match &p.adapt {
            Some(a) => {
                let mut cfg = self.generic.config.clone();
                cfg.adapt = Some(a.config.clone());
                Some(Model::new(&cfg)?)
            }
            None => None,
        };
        // the points now live in the targets: the report keeps no second copy (35 MB for 10 minutes)
        let frames = p.take_frames();
        self.targets = Targets {
            names: p.names.clone(),
            rate_hz: p.rate_hz,
            frames,
            jaw: p.jaw.clone(),
            tracked: p.pairs(Role::Tracked),
            held_out: p.pairs(Role::HeldOut),
            scale: p.target_scale,
        };
        self.inversion = None;
        self.reference = None;
        self.adapted = adapted;
        self.split = split;
        self.field = self.spread_field(self.profile.as_ref(), self.model())?;
        Ok(self.prepared.insert(p))
    }

    /// The last preparation's report (its points are in the targets).
    pub fn prepared(&self) -> Option<&Prepared> {
        self.prepared.as_ref()
    }

    /// Loads targets already in the model's frame (frames × markers, m, NaN = missing) at the model's
    /// rate, with the jaw at rest and no correspondences yet. Clears the preparation and the inversion.
    pub fn load_targets(&mut self, names: Vec<String>, rate_hz: f64, frames: Vec<Vec<DVec3>>) -> Result<usize> {
        let m = names.len();
        if m == 0 {
            return Err(CoreError::arg("names", "no marker"));
        }
        if frames.is_empty() {
            return Err(CoreError::arg("data", "no frame"));
        }
        if let Some(f) = frames.iter().position(|f| f.len() != m) {
            return Err(CoreError::arg("data", format!("frame {f} has {} markers, not {m}", frames[f].len())));
        }
        let model_rate = self.generic.config.integrator.frame_rate_hz;
        if !(rate_hz.is_finite() && (rate_hz - model_rate).abs() < 1e-9) {
            return Err(CoreError::arg(
                "rate_hz",
                format!("{rate_hz} Hz; the model runs at {model_rate} Hz (resample first)"),
            ));
        }
        for (f, fr) in frames.iter().enumerate() {
            if let Some(k) = fr
                .iter()
                .position(|p| p.to_array().iter().any(|v| v.is_infinite() || v.abs() > crate::io::MAX_COORDINATE_M))
            {
                return Err(CoreError::arg(
                    "data",
                    format!(
                        "frame {f}, marker {k} (`{}`): coordinate {} m is beyond ±{} m",
                        names[k],
                        fr[k],
                        crate::io::MAX_COORDINATE_M
                    ),
                ));
            }
        }
        let n = frames.len();
        self.targets = Targets {
            names,
            rate_hz,
            frames,
            jaw: vec![JawPose::default(); n],
            tracked: Vec::new(),
            held_out: Vec::new(),
            scale: [1.0; 3],
        };
        self.adapted = None;
        self.prepared = None;
        self.split = None;
        self.inversion = None;
        self.reference = None;
        Ok(n)
    }

    /// Loads the paper's Experiment 1 recording (the demo): 36 frames of the triangle wave on every
    /// muscle, markers `n<id>` on 11 tracked and 8 held-out nodes, jaw at rest. Returns the synthetic
    /// commands (for Table I).
    pub fn load_experiment1(&mut self) -> Result<Vec<Vec<f64>>> {
        use crate::experiment::{synthetic_recording, HELD_OUT, TRACKED};
        if self.generic.config.muscle_set() != Some(crate::physics::config::MuscleSet::Paper) {
            return Err(CoreError::arg("experiment 1", "the paper's Experiment 1 drives the paper's 16 muscles on 7 controls: use a study on the paper's muscle set (--muscles paper)"));
        }
        let (synth, markers) = synthetic_recording(&self.generic)?;
        let names = TRACKED.iter().chain(HELD_OUT.iter()).map(|n| format!("n{n}")).collect();
        self.load_targets(names, self.generic.config.integrator.frame_rate_hz, markers)?;
        let tracked = TRACKED.iter().enumerate().map(|(k, &n)| (k, n)).collect();
        let held = HELD_OUT.iter().enumerate().map(|(k, &n)| (TRACKED.len() + k, n)).collect();
        self.set_correspondences(tracked, held)?;
        self.reference = Some(synth.clone());
        Ok(synth)
    }

    /// Keeps the first `frames` frames of the targets (and of the jaw); drops the inversion.
    pub fn truncate(&mut self, frames: usize) -> Result<()> {
        if frames == 0 || frames > self.frames() {
            return Err(CoreError::arg("frames", format!("{frames}: keep 1 … {} frames", self.frames())));
        }
        self.targets.frames.truncate(frames);
        self.targets.jaw.truncate(frames);
        self.inversion = None;
        Ok(())
    }

    /// Frames of the targets.
    pub fn frames(&self) -> usize {
        self.targets.frames.len()
    }
    /// Marker names of the targets.
    pub fn names(&self) -> &[String] {
        &self.targets.names
    }
    /// Frame rate of the targets (Hz; 0 before any).
    pub fn rate_hz(&self) -> f64 {
        self.targets.rate_hz
    }
    /// The targets, frames × markers (m, NaN = missing).
    pub fn targets(&self) -> &[Vec<DVec3>] {
        &self.targets.frames
    }
    /// The jaw pose per frame.
    pub fn jaw(&self) -> &[JawPose] {
        &self.targets.jaw
    }
    /// The jaw angle per frame (rad).
    pub fn jaw_angles(&self) -> Vec<f64> {
        self.targets.jaw.iter().map(|p| p.angle).collect()
    }
    /// Whether the jaw translates in some frame (a 3-DOF jaw).
    pub fn jaw_translates(&self) -> bool {
        self.targets.jaw.iter().any(|p| p.shift() != [0.0; 2])
    }
    /// (marker, node) pairs tracked.
    pub fn tracked(&self) -> &[(usize, u32)] {
        &self.targets.tracked
    }
    /// (marker, node) pairs held out.
    pub fn held_out(&self) -> &[(usize, u32)] {
        &self.targets.held_out
    }

    /// Sets the jaw angle per frame (rad, one per frame, finite), without translation. Drops the inversion.
    pub fn set_jaw_angles(&mut self, jaw: Vec<f64>) -> Result<()> {
        self.set_jaw(jaw.into_iter().map(JawPose::from).collect())
    }

    /// Sets the jaw pose per frame (one per frame, finite). Drops the inversion.
    pub fn set_jaw(&mut self, jaw: Vec<JawPose>) -> Result<()> {
        if jaw.len() != self.frames() {
            return Err(CoreError::arg("jaw", format!("{} angles for {} frames", jaw.len(), self.frames())));
        }
        if let Some(i) = jaw.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::arg("jaw", format!("pose {i} is not finite")));
        }
        self.targets.jaw = jaw;
        self.inversion = None;
        Ok(())
    }

    /// Sets the tracked and held-out (marker, epidermal node) pairs. Drops the inversion.
    pub fn set_correspondences(&mut self, tracked: Vec<(usize, u32)>, held_out: Vec<(usize, u32)>) -> Result<()> {
        let m = self.targets.names.len();
        let ns = self.model().ns as u32;
        for (list, what) in [(&tracked, "tracked"), (&held_out, "held_out")] {
            for &(mk, node) in list.iter() {
                if mk >= m {
                    return Err(CoreError::arg(what, format!("marker {mk} does not exist ({m} markers loaded)")));
                }
                if node >= ns {
                    return Err(CoreError::arg(what, format!("node {node} is not an epidermal node (0..{ns})")));
                }
            }
        }
        if tracked.is_empty() {
            return Err(CoreError::arg("tracked", "at least one tracked marker is needed"));
        }
        self.targets.tracked = tracked;
        self.targets.held_out = held_out;
        self.inversion = None;
        Ok(())
    }

    fn tracked_nodes(&self) -> Result<Vec<u32>> {
        if self.targets.tracked.is_empty() {
            return Err(CoreError::arg("correspondences", "no tracked marker: load a recording and give correspondences (in the app: pick a marker, then click the face; in the CLI: --track MARKER:NODE)"));
        }
        Ok(self.targets.tracked.iter().map(|t| t.1).collect())
    }

    /// The tracked markers' targets per frame, in the tracked order.
    fn tracked_targets(&self, k: usize) -> Vec<DVec3> {
        self.targets.tracked.iter().map(|&(mk, _)| self.targets.frames[k][mk]).collect()
    }

    /// The nodes the evaluation compares: tracked then held-out.
    fn evaluated_nodes(&self) -> Vec<u32> {
        self.targets.tracked.iter().chain(&self.targets.held_out).map(|p| p.1).collect()
    }

    /// The options as this study runs them: `solve_jaw` absent (null) becomes whether the preparation
    /// found no jaw markers in the recording (jaw markers chosen as none keep the jaw at rest; a
    /// recording loaded as targets, or Experiment 1, keeps its jaw).
    pub fn resolved_options(&self, opt: &InversionOptions) -> InversionOptions {
        let solve = opt.solve_jaw.unwrap_or_else(|| {
            self.prepared.as_ref().is_some_and(|p| p.setup.jaw.is_empty() && p.setup.jaw_from == "none")
        });
        InversionOptions { solve_jaw: Some(solve), ..opt.clone() }
    }

    /// Writes the jaw angles an inversion solved into the jaw series (what replays and links use).
    fn keep_solved_jaw(&mut self, reports: &[FrameReport]) {
        for r in reports {
            if let (Some(a), Some(p)) = (r.jaw_rad, self.targets.jaw.get_mut(r.frame)) {
                p.angle = a;
            }
        }
    }

    /// Before a run that does not solve the jaw: the preparation's jaw series back in place of angles
    /// the inversion before it solved (a new recording, preparation, jaw or targets drops the inversion).
    fn unsolve_jaw(&mut self, opt: &InversionOptions) {
        if opt.solve_jaw != Some(true) && self.inversion.as_ref().is_some_and(|i| i.solves_jaw()) {
            let n = self.frames();
            self.targets.jaw = self
                .prepared
                .as_ref()
                .map_or_else(|| vec![JawPose::default(); n], |p| p.jaw.iter().copied().take(n).collect());
            self.targets.jaw.resize(n, JawPose::default());
        }
    }

    /// Starts an inversion from rest.
    pub fn start_inversion(&mut self, opt: &InversionOptions) -> Result<()> {
        let nodes = self.tracked_nodes()?;
        let opt = self.resolved_options(opt);
        self.unsolve_jaw(&opt);
        self.inversion = Some(Inversion::new(self.model(), &self.model().rest_state(), &nodes, &opt)?);
        self.trail.clear();
        Ok(())
    }

    /// Starts an inversion that continues one interrupted after `done.len()` frames (their commands
    /// are replayed; the next [`Study::step`] solves the frame after them).
    pub fn resume_inversion(&mut self, opt: &InversionOptions, done: &[Vec<f64>]) -> Result<()> {
        let nodes = self.tracked_nodes()?;
        let targets: Vec<Vec<DVec3>> = (0..done.len().min(self.frames())).map(|k| self.tracked_targets(k)).collect();
        let opt = self.resolved_options(opt);
        self.unsolve_jaw(&opt);
        let inv = Inversion::resume(
            self.model(),
            &self.model().rest_state(),
            &nodes,
            &opt,
            done,
            &targets,
            &self.targets.jaw,
        )?;
        self.keep_solved_jaw(&inv.result.reports);
        self.inversion = Some(inv);
        // the frames given are not solved here: the evaluation replays them once, the rest is kept
        let n = done.len().min(self.frames());
        self.trail = crate::inversion::track::replay_nodes(
            self.model(),
            &self.model().rest_state(),
            &done[..n],
            &self.targets.jaw[..n],
            &self.evaluated_nodes(),
        )?;
        Ok(())
    }

    /// The running (or finished) inversion.
    pub fn inversion(&self) -> Option<&Inversion> {
        self.inversion.as_ref()
    }

    /// Solves the next frame; `None` when every frame is done or the run stopped.
    pub fn step(&mut self) -> Result<Option<FrameReport>> {
        let k = self
            .inversion
            .as_ref()
            .ok_or_else(|| CoreError::arg("inversion", "start an inversion first"))?
            .result
            .commands
            .len();
        if k >= self.frames() {
            return Ok(None);
        }
        let target = self.tracked_targets(k);
        let jaw = self.targets.jaw[k];
        let nodes = self.evaluated_nodes();
        let model = self.adapted.as_ref().unwrap_or(&self.generic);
        let inv = self.inversion.as_mut().ok_or_else(|| CoreError::arg("inversion", "start an inversion first"))?;
        let mut rep = inv.solve_frame(model, &target, jaw)?;
        let resolved = inv.take_resolved();
        if let Some(r) = &mut rep {
            r.rewound_from = self.keep_resolved(&nodes, resolved);
            let inv = self.inversion.as_ref().expect("the inversion just stepped");
            let at: Vec<DVec3> = nodes.iter().map(|&v| inv.state().x[v as usize]).collect();
            r.rms_talker_mm = self.talker_rms_mm(r.frame, &at, &r.commands);
            self.trail.push(at);
            self.keep_solved_jaw(std::slice::from_ref(r));
        }
        Ok(rep)
    }

    /// The frames a rewind solved again before the frame just solved (`Inversion::take_resolved`):
    /// the trail from the first of them on replaced by their states, their reports' talker RMS
    /// computed again; the first such frame, if any.
    fn keep_resolved(&mut self, nodes: &[u32], resolved: Vec<(usize, Vec<DVec3>)>) -> Option<usize> {
        let first = resolved.first()?.0;
        self.trail.truncate(first);
        for (f, x) in resolved {
            let at: Vec<DVec3> = nodes.iter().map(|&v| x[v as usize]).collect();
            let commands = self.inversion.as_ref().map(|i| i.result.commands[f].clone()).unwrap_or_default();
            let rms = self.talker_rms_mm(f, &at, &commands);
            if let Some(r) = self.inversion.as_mut().and_then(|i| i.result.reports.get_mut(f)) {
                r.rms_talker_mm = rms;
            }
            self.trail.push(at);
        }
        Some(first)
    }

    /// Solves every remaining frame; `progress` after each may return false to cancel (what is done
    /// is kept). Returns why the run stopped early, if it did.
    pub fn run(&mut self, progress: &mut dyn FnMut(&FrameReport) -> bool) -> Result<Option<Stop>> {
        while let Some(rep) = self.step()? {
            if !progress(&rep) {
                if let Some(inv) = self.inversion.as_mut() {
                    inv.cancel();
                }
                break;
            }
        }
        Ok(self.inversion.as_ref().and_then(|i| i.result.stopped.clone()))
    }

    /// The solved commands so far.
    pub fn commands(&self) -> &[Vec<f64>] {
        self.inversion.as_ref().map_or(&[], |i| &i.result.commands)
    }
}
