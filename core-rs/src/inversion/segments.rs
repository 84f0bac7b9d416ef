//! One long recording on several cores: the frames are cut into K segments, each segment is inverted
//! on its own from rest, starting `overlap` frames before its first kept frame (a warm-up whose
//! commands are dropped), and the kept parts are stitched in order. The stitched commands are what is
//! replayed; the frames' states (for the evaluation) are the segments' own.
//!
//! Why a warm-up of about a second is enough for the state: the face driven by the same commands from
//! two different states forgets the difference as the activation filter and the tissue's damping act
//! (measured on JawMoCap, from rest against the inversion's own state at frame 300: 0.59 mm RMS over
//! the skin, 0.14 mm after 12 frames, 0.03 mm after 30, 0.01 mm after 45–60). With the default overlap
//! the state a segment's first kept frame is solved from differs from the sequential run's by
//! ~0.02 mm RMS.
//!
//! What it cannot give: the sequential run's commands. The per-frame problem is redundant (e.g. DAO
//! and the platysma both lower the lip corners; the levators of the upper lip overlap) and each frame's
//! solve stops at a relative decrease of 1e-3, so where the solution lies along such a valley depends
//! on the seed and the carried Jacobian: the paths differ in those directions by as much as a full
//! command and the skin by up to ~1 mm in single frames, at the same fit (per-frame RMS to the markers
//! within ~0.02 mm on average). The sequential inversion differs from itself by as much when it is
//! only resumed at a frame with its Jacobian recomputed (README, "A long recording on every core").
//!
//! Deterministic: a segment's result depends on the targets, the options, K and the overlap, not on
//! the threads or their order.

use super::track::{FrameReport, Inversion, InversionOptions, InversionResult, Recovery, Stop};
use crate::error::{CoreError, Result};
use crate::physics::integrator::State;
use crate::physics::model::{JawPose, Model};
use glam::DVec3;

/// Default warm-up before each segment's first kept frame (frames; 1 s at 60 Hz). Bounds: 0 … frames.
pub const DEFAULT_OVERLAP: usize = 60;

/// One segment: frames `start..end` are kept; solving starts at `warm_from` (≤ `start`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// First frame solved (the warm-up's first).
    pub warm_from: usize,
    /// First frame kept.
    pub start: usize,
    /// One past the last frame kept.
    pub end: usize,
}

/// K segments of (nearly) equal length over `frames`, each warmed up over `overlap` frames (the first
/// starts at rest at frame 0). K is reduced so that every segment keeps at least `overlap` frames.
pub fn plan(frames: usize, k: usize, overlap: usize) -> Result<Vec<Segment>> {
    if frames == 0 {
        return Err(CoreError::arg("segments", "no frame to invert"));
    }
    if k == 0 {
        return Err(CoreError::arg("segments", "at least one segment"));
    }
    let k = k.min((frames / overlap.max(1)).max(1));
    Ok((0..k)
        .map(|i| {
            let (start, end) = (frames * i / k, frames * (i + 1) / k);
            Segment { warm_from: start.saturating_sub(overlap), start, end }
        })
        .collect())
}

/// A segment's kept part.
#[derive(Debug, Clone)]
pub struct Part {
    /// The segment.
    pub segment: Segment,
    /// Commands, reports (frames numbered globally) of the kept frames solved; `evals` counts the
    /// warm-up's too.
    pub result: InversionResult,
    /// Per kept frame, the positions of the nodes asked for (the segment's own states).
    pub trail: Vec<Vec<DVec3>>,
    /// The inversion at its last frame (the stitched run continues from the last segment's); `None`
    /// for a part sent from another worker.
    pub inversion: Option<Inversion>,
}

/// A segment being solved one frame per call (so that a browser worker can report progress and be
/// cancelled between frames).
#[derive(Debug, Clone)]
pub struct SegmentRun {
    seg: Segment,
    inv: Inversion,
    keep: Vec<u32>,
    trail: Vec<Vec<DVec3>>,
}

impl SegmentRun {
    /// Starts the segment: from `start` (rest) for the recording's `first` segment (as the sequential
    /// run starts), else from rest settled at the jaw angle of the warm-up's first frame (`jaw` holds
    /// every frame's).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: &Model,
        start: &State,
        nodes: &[u32],
        opt: &InversionOptions,
        seg: Segment,
        keep: &[u32],
        jaw: &[JawPose],
        first: bool,
    ) -> Result<Self> {
        if seg.warm_from > seg.start || seg.start >= seg.end || seg.end > jaw.len() {
            return Err(CoreError::arg("segment", format!("{seg:?} does not fit {} frames", jaw.len())));
        }
        if let Some(n) = keep.iter().find(|&&n| n as usize >= model.ns) {
            return Err(CoreError::arg("keep", format!("node {n} is not an epidermal node")));
        }
        let start = if first { start.clone() } else { settle(model, start, jaw[seg.warm_from])? };
        let inv = Inversion::new(model, &start, nodes, opt)?;
        Ok(SegmentRun { seg, inv, keep: keep.to_vec(), trail: Vec::with_capacity(seg.end - seg.start) })
    }

    /// The state after the last frame solved.
    pub fn state(&self) -> &State {
        self.inv.state()
    }

    /// The recording's frame solved next; `None` once the segment is done or stopped.
    pub fn next_frame(&self) -> Option<usize> {
        let f = self.seg.warm_from + self.inv.result.commands.len();
        (f < self.seg.end && !self.inv.stopped()).then_some(f)
    }

    /// Solves the next frame (`target`: its tracked markers, `jaw`: its angle); its report with the
    /// frame numbered in the recording, or `None` when the segment stopped.
    pub fn step(&mut self, model: &Model, target: &[DVec3], jaw: JawPose) -> Result<Option<FrameReport>> {
        let Some(f) = self.next_frame() else { return Ok(None) };
        let Some(rep) = self.inv.solve_frame(model, target, jaw)? else { return Ok(None) };
        // frames a rewind solved again (numbered in the segment's run): the trail from them on replaced
        let resolved = self.inv.take_resolved();
        let rewound_from = resolved.first().map(|r| self.seg.warm_from + r.0);
        if let Some(first) = rewound_from {
            self.trail.truncate(first.saturating_sub(self.seg.start));
        }
        for (local, x) in resolved {
            if self.seg.warm_from + local >= self.seg.start {
                self.trail.push(self.keep.iter().map(|&n| x[n as usize]).collect());
            }
        }
        if f >= self.seg.start {
            self.trail.push(self.keep.iter().map(|&n| self.inv.state().x[n as usize]).collect());
        }
        Ok(Some(FrameReport { frame: f, rewound_from, ..rep }))
    }

    /// Ends the segment as cancelled (what is solved is kept).
    pub fn cancel(&mut self) {
        self.inv.cancel();
    }

    /// The kept part.
    pub fn finish(self) -> Part {
        let seg = self.seg;
        let warm = seg.start - seg.warm_from;
        let r = &self.inv.result;
        let kept = r.commands.len().saturating_sub(warm);
        let reports: Vec<FrameReport> =
            r.reports.iter().skip(warm).map(|x| FrameReport { frame: x.frame + seg.warm_from, ..x.clone() }).collect();
        let stopped = r.stopped.as_ref().map(|s| s.offset(seg.warm_from, seg.start));
        // (a recovery in the warm-up is of a frame the part does not keep)
        let recoveries = r
            .recoveries
            .iter()
            .filter(|x| x.frame >= warm)
            .map(|x| Recovery { frame: x.frame + seg.warm_from, ..x.clone() })
            .collect();
        let result = InversionResult {
            commands: r.commands[r.commands.len() - kept..].to_vec(),
            reports,
            evals: r.evals,
            stopped,
            recoveries,
        };
        Part { segment: seg, result, trail: self.trail, inversion: Some(self.inv) }
    }
}

/// Jaw travel per frame while a segment's start settles (rad; 0.5°, a slow opening at 60 Hz).
const SETTLE_RAD_PER_FRAME: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Jaw translation per frame while a segment's start settles (m; 0.1 mm, 6 mm/s at 60 Hz).
const SETTLE_M_PER_FRAME: f64 = 1e-4;

/// The state a segment's warm-up starts from: `start` (rest) with the jaw moved slowly to the
/// warm-up's first pose, the muscles off (a jump of the jaw to an open mouth in one frame would
/// throw the tissue), then held for 10 frames. The warm-up forgets it.
fn settle(model: &Model, start: &State, jaw: JawPose) -> Result<State> {
    let mut s = start.clone();
    let mut ws = model.workspace();
    let off = vec![0.0; model.nc()];
    let from = JawPose { angle: s.jaw, protrusion: s.jaw_shift[0], lateral: s.jaw_shift[1] };
    let n = ((jaw.angle - from.angle).abs() / SETTLE_RAD_PER_FRAME)
        .max((jaw.protrusion - from.protrusion).abs().max((jaw.lateral - from.lateral).abs()) / SETTLE_M_PER_FRAME)
        .ceil() as usize;
    for k in 1..=n {
        let a = k as f64 / n as f64;
        let pose = JawPose {
            angle: from.angle + (jaw.angle - from.angle) * a,
            protrusion: from.protrusion + (jaw.protrusion - from.protrusion) * a,
            lateral: from.lateral + (jaw.lateral - from.lateral) * a,
        };
        model.step_frame(&mut ws, &mut s, &off, pose)?;
    }
    if n > 0 {
        for _ in 0..10 {
            model.step_frame(&mut ws, &mut s, &off, jaw)?;
        }
    }
    Ok(s)
}

/// Stitches the parts (in order, contiguous): their kept frames up to the first part that stopped
/// early (its frames before the stop kept, the later parts dropped), the evaluations summed. Returns
/// the run (its state the last part's, or `base`'s when that part came without one) and the trail.
/// The parts are checked ([`check_stitch`]) before any is taken apart.
pub fn stitch(mut parts: Vec<Part>, base: Inversion) -> Result<(Inversion, Vec<Vec<DVec3>>)> {
    check_stitch(&parts)?;
    let mut commands = Vec::new();
    let mut reports = Vec::new();
    let mut trail = Vec::new();
    let mut evals = 0;
    let mut stopped = None;
    let mut recoveries = Vec::new();
    let mut last = None;
    for p in parts.drain(..) {
        evals += p.result.evals;
        commands.extend(p.result.commands);
        reports.extend(p.result.reports);
        recoveries.extend(p.result.recoveries);
        trail.extend(p.trail);
        let ended = commands.len() < p.segment.end || p.result.stopped.is_some();
        stopped = p.result.stopped;
        last = p.inversion;
        if ended {
            break;
        }
    }
    let mut inv = last.unwrap_or(base);
    inv.set_result(InversionResult { commands, reports, evals, stopped, recoveries });
    Ok((inv, trail))
}

/// Whether the parts stitch: the first starts at frame 0 and each at the frame after the one before
/// it, up to the first that stopped early.
pub fn check_stitch(parts: &[Part]) -> Result<()> {
    let Some(first) = parts.first() else { return Err(CoreError::arg("segments", "no part to stitch")) };
    if first.segment.start != 0 {
        return Err(CoreError::arg("segments", "the first part does not start at frame 0"));
    }
    let mut frames = 0;
    for (i, p) in parts.iter().enumerate() {
        if p.segment.start != frames {
            return Err(CoreError::arg(
                "segments",
                format!("part {i} starts at frame {}, not {frames}", p.segment.start),
            ));
        }
        frames += p.result.commands.len();
        if frames < p.segment.end || p.result.stopped.is_some() {
            break;
        }
    }
    Ok(())
}

/// A part as it crosses from one worker to another: this JSON, with the commands (kept frames ×
/// controls) and the trail (kept frames × nodes × 3, m) as flat arrays beside it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartWire {
    /// The segment: warm-up's first frame, first and one-past-last kept frame.
    pub warm_from: usize,
    /// First frame kept.
    pub start: usize,
    /// One past the last frame kept.
    pub end: usize,
    /// Simulations spent (warm-up included).
    pub evals: usize,
    /// Per kept frame solved: RMS (mm), simulations, iterations, termination.
    pub frames: Vec<(f64, usize, usize, super::Termination)>,
    /// Why the segment stopped early, if it did.
    pub stopped: Option<StopWire>,
    /// Per kept frame, the jaw angle solved with the commands (rad), when the inversion solves the jaw.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub jaw: Vec<f64>,
    /// Frames recovered from a safer seed (in the recording's frames).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recoveries: Vec<Recovery>,
}

/// [`Stop`] with its fields, for [`PartWire`] (the fields as in [`Stop`]).
#[allow(missing_docs)]
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum StopWire {
    /// See [`Stop::DivergedAtSeed`].
    DivergedAtSeed { frame: usize, largest_command: f64 },
    /// See [`Stop::Diverged`].
    Diverged { frame: usize, rms_mm: f64, largest_command: f64, limits: (f64, f64) },
    /// See [`Stop::Cancelled`].
    Cancelled { frames: usize },
}

impl From<&Stop> for StopWire {
    fn from(s: &Stop) -> Self {
        match *s {
            Stop::DivergedAtSeed { frame, largest_command } => StopWire::DivergedAtSeed { frame, largest_command },
            Stop::Diverged { frame, rms_mm, largest_command, limits } => {
                StopWire::Diverged { frame, rms_mm, largest_command, limits }
            }
            Stop::Cancelled { frames } => StopWire::Cancelled { frames },
        }
    }
}

impl From<StopWire> for Stop {
    fn from(s: StopWire) -> Self {
        match s {
            StopWire::DivergedAtSeed { frame, largest_command } => Stop::DivergedAtSeed { frame, largest_command },
            StopWire::Diverged { frame, rms_mm, largest_command, limits } => {
                Stop::Diverged { frame, rms_mm, largest_command, limits }
            }
            StopWire::Cancelled { frames } => Stop::Cancelled { frames },
        }
    }
}

impl Part {
    /// Renumbers the part's frames by `by` (a part solved on targets that began at frame `by`).
    pub fn shift(&mut self, by: usize) {
        let s = &mut self.segment;
        (s.warm_from, s.start, s.end) = (s.warm_from + by, s.start + by, s.end + by);
        self.result.reports.iter_mut().for_each(|r| r.frame += by);
        self.result.stopped = self.result.stopped.take().map(|x| x.offset(by, 0));
        self.result.recoveries.iter_mut().for_each(|r| r.frame += by);
    }

    /// The part's JSON (see [`PartWire`]; its commands and trail cross beside it as flat arrays).
    pub fn wire_json(&self) -> String {
        let r = &self.result;
        let w = PartWire {
            warm_from: self.segment.warm_from,
            start: self.segment.start,
            end: self.segment.end,
            evals: r.evals,
            frames: r.reports.iter().map(|x| (x.rms_mm, x.evals, x.iters, x.termination)).collect(),
            stopped: r.stopped.as_ref().map(StopWire::from),
            jaw: r.reports.iter().filter_map(|x| x.jaw_rad).collect(),
            recoveries: r.recoveries.clone(),
        };
        serde_json::to_string(&w).unwrap_or_default()
    }

    /// A part from its JSON ([`Part::wire_json`]), commands (kept frames × `nc` controls) and trail
    /// (kept frames × `keep` nodes × 3), checked against both.
    pub fn from_wire(json: &str, commands: &[f64], trail: &[f64], nc: usize, keep: usize) -> Result<Part> {
        let mut frames = PartFrames::default();
        frames.push(commands, trail, nc, keep)?;
        frames.into_part(json, nc, keep)
    }
}

fn bad_part(why: String) -> CoreError {
    CoreError::Decode { what: "segment part".into(), reason: why }
}

/// The commands and trail of a part sent from another worker, taken a block of frames at a time: in a
/// browser each call's arguments are copied into the module's memory, which never shrinks, so the
/// second half of a 10-minute run (13 MB) in one call raised it by that much for good.
#[derive(Debug, Default)]
pub struct PartFrames {
    commands: Vec<Vec<f64>>,
    trail: Vec<Vec<DVec3>>,
    command_values: usize,
    trail_values: usize,
}

impl PartFrames {
    /// Appends a block: commands (frames × `nc`) and trail (the same frames × `keep` nodes × 3), every
    /// value finite.
    pub fn push(&mut self, commands: &[f64], trail: &[f64], nc: usize, keep: usize) -> Result<()> {
        let n = commands.len() / nc.max(1);
        if commands.len() != n * nc || trail.len() != n * keep * 3 {
            return Err(bad_part(format!(
                "a block of {} command values ({nc} controls) and {} trail values ({keep} nodes) is not whole frames",
                commands.len(),
                trail.len()
            )));
        }
        let seen = self.command_values + self.trail_values;
        if let Some(i) = commands.iter().chain(trail).position(|v| !v.is_finite()) {
            return Err(bad_part(format!("value {} is not finite", seen + i)));
        }
        self.command_values += commands.len();
        self.trail_values += trail.len();
        self.commands.extend(commands.chunks(nc.max(1)).map(<[f64]>::to_vec));
        let points = |f: &[f64]| f.chunks(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect();
        self.trail.extend(trail.chunks(3 * keep.max(1)).map(points));
        Ok(())
    }

    /// The part: its JSON ([`Part::wire_json`]) with the blocks taken, checked against both.
    pub fn into_part(self, json: &str, nc: usize, keep: usize) -> Result<Part> {
        let w: PartWire = serde_json::from_str(json).map_err(|e| bad_part(e.to_string()))?;
        let n = w.frames.len();
        if w.warm_from > w.start || w.start > w.end || w.start + n > w.end {
            return Err(bad_part(format!("segment {} … {} (from {}) with {n} frames", w.start, w.end, w.warm_from)));
        }
        if self.command_values != n * nc || self.trail_values != n * keep * 3 || self.commands.len() != n {
            return Err(bad_part(format!(
                "{n} frames but {} command values ({nc} controls) and {} trail values ({keep} nodes)",
                self.command_values, self.trail_values
            )));
        }
        if !(w.jaw.is_empty() || w.jaw.len() == n)
            || w.jaw.iter().any(|v| !v.is_finite() || v.abs() > std::f64::consts::PI)
        {
            return Err(bad_part(format!("{n} frames but {} solved jaw angles (or one not an angle)", w.jaw.len())));
        }
        let reports = w
            .frames
            .iter()
            .enumerate()
            .map(|(k, &(rms_mm, evals, iters, termination))| FrameReport {
                frame: w.start + k,
                rms_mm,
                evals,
                iters,
                termination,
                commands: Vec::new(),
                jaw_rad: w.jaw.get(k).copied(),
                rms_talker_mm: None,
                rewound_from: None,
            })
            .collect();
        let result = InversionResult {
            commands: self.commands,
            reports,
            evals: w.evals,
            stopped: w.stopped.map(Stop::from),
            recoveries: w.recoveries,
        };
        Ok(Part {
            segment: Segment { warm_from: w.warm_from, start: w.start, end: w.end },
            result,
            trail: self.trail,
            inversion: None,
        })
    }
}
