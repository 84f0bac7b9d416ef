//! A run rewound past a frame that no start can get through: the frame's own recovery (safer seeds,
//! `frame.rs`) cannot help when the state it starts from is what fails — the muscles' filtered
//! activation still carries the co-contraction of the frames before (measured on CheeksMoCap's heaviest
//! variant: frame 1192 fails from every seed, rest included, and with the jaw eased in at the frame,
//! while a command ceiling of 0.25 over the whole take runs to its end). So the run goes back
//! [`REWIND_FRAMES`] frames and solves that stretch again, and the frames after it up to as many, under
//! a lower command ceiling ([`CEILINGS`], each tried in turn when the stretch fails again); the commands
//! keep their meaning and the jaw its series, so the replay of the commands is the run.
use super::options::{Constraint, Solver};
use super::track::{Before, Ceiling, FrameReport, Inversion, Recovery, Start};
use crate::error::Result;
use crate::physics::model::{JawPose, Model};
use glam::DVec3;

/// How far back a rewind goes, and how long after the failed frame its ceiling stays (frames).
pub(super) const REWIND_FRAMES: usize = 30;

/// The command ceilings a rewound stretch is solved again under, in turn (× the options' upper bound).
const CEILINGS: [f64; 3] = [0.5, 0.25, 0.0];

/// How a rewind's recovery begins (its `seed`): what tells it from a seed's.
const REWOUND: &str = "rewound";

impl Inversion {
    /// Remembers the start of the frame about to be solved, and lifts a ceiling whose stretch is over.
    pub(super) fn remember_start(&mut self, target: &[DVec3], jaw: JawPose) {
        let frame = self.result.commands.len();
        if self.rewinds.ceiling.as_ref().is_some_and(|c| frame > c.until) {
            self.rewinds.ceiling = None;
            self.rewinds.before = None;
        }
        // once the ring is full, the oldest start's buffers take the new one (no allocation per frame)
        let start = if self.rewinds.starts.len() > REWIND_FRAMES {
            let mut s = self.rewinds.starts.pop_front().expect("a full ring");
            s.frame = frame;
            s.state.copy_from(&self.cur);
            s.u.clone_from(&self.u);
            s.target.clone_from_slice(target);
            s.jaw = jaw;
            s
        } else {
            Start { frame, state: self.cur.clone(), u: self.u.clone(), target: target.to_vec(), jaw }
        };
        self.rewinds.starts.push_back(start);
    }

    /// Whether a ceiling bounds the commands: the box of `Bounds`, or Gauss-Newton's projection under
    /// `Positive`; and not with a solved jaw, whose variable the box bounds too.
    fn ceiling_applies(&self) -> bool {
        let boxed = match self.opt.constraint {
            Constraint::Bounds => true,
            Constraint::Positive => self.opt.solver == Solver::GaussNewton,
            _ => false,
        };
        boxed && self.opt.solve_jaw != Some(true)
    }

    /// The frame remembered last failed from every start: the run goes back to the oldest start kept
    /// and solves the stretch again, and the failed frame, under the next ceiling. The failed frame's
    /// report when that gets through; `Ok(None)` when no rewind can be tried or none gets through, the
    /// run then as before its first rewind (the caller stops as it would have).
    pub(super) fn rewind(&mut self, model: &Model, cause: &str) -> Result<Option<FrameReport>> {
        let level = self.rewinds.ceiling.as_ref().map_or(0, |c| c.level + 1);
        let Some(first) = self.rewinds.starts.front().map(|s| s.frame) else { return Ok(None) };
        let failed = self.result.commands.len();
        if !self.ceiling_applies() || level >= CEILINGS.len() || first >= failed {
            return Ok(None);
        }
        if self.rewinds.before.is_none() {
            self.rewinds.before = Some(Before {
                commands: self.result.commands.clone(),
                reports: self.result.reports.clone(),
                recoveries: self.result.recoveries.clone(),
                cur: self.cur.clone(),
            });
        }
        let ceiling = (CEILINGS[level] * self.opt.upper).max(self.opt.lower);
        self.rewinds.ceiling = Some(Ceiling { level, until: failed + REWIND_FRAMES, value: ceiling });
        let stretch: Vec<Start> = self.rewinds.starts.drain(..).collect();
        self.go_back_to(&stretch[0]);
        self.result.recoveries.push(Recovery {
            frame: failed,
            // no frame numbers: a segment's are its own until its result is stitched
            seed: format!(
                "{REWOUND} {} frames: they, this frame and the {REWIND_FRAMES} after it solved again with every \
                 command ≤ {ceiling}",
                failed - first
            ),
            cause: cause.into(),
        });
        // frame by frame up to the failed one (a frame that fails again rewinds from the same start,
        // under the next ceiling, and returns once it is solved: the loop goes on after it)
        let mut last = None;
        for s in &stretch {
            let Some(rep) = self.solve_frame_pose(model, &s.target, s.jaw)? else {
                self.give_up();
                return Ok(None);
            };
            if s.frame < failed {
                self.rewinds.resolved.push((s.frame, self.cur.x.clone()));
            }
            last = Some(rep);
        }
        Ok(last)
    }

    /// Back to the start of `s`: its state and variables, the frames from it on dropped (and their
    /// recoveries, but the rewinds'), the solver's memory rebuilt.
    fn go_back_to(&mut self, s: &Start) {
        self.cur.copy_from(&s.state);
        self.best.copy_from(&s.state);
        self.u.clone_from(&s.u);
        self.result.commands.truncate(s.frame);
        self.result.reports.truncate(s.frame);
        self.result.recoveries.retain(|r| r.frame < s.frame || r.seed.starts_with(REWOUND));
        self.rewinds.resolved.retain(|(f, _)| *f < s.frame);
        self.jac = None;
        self.direc = None;
    }

    /// The rewinds failed too: the run as it was before the first, stopped (by the caller) where it
    /// stopped then.
    fn give_up(&mut self) {
        if let Some(b) = self.rewinds.before.take() {
            self.result.commands = b.commands;
            self.result.reports = b.reports;
            self.result.recoveries = b.recoveries;
            self.cur.copy_from(&b.cur);
            self.best.copy_from(&b.cur);
        }
        self.rewinds.ceiling = None;
        self.rewinds.resolved.clear();
        self.rewinds.starts.clear();
    }

    /// The frames a rewind solved again since the last call, each with every node's position after it
    /// (for a caller that keeps its own record of each frame: a trail, snapshots, progress).
    pub fn take_resolved(&mut self) -> Vec<(usize, Vec<DVec3>)> {
        std::mem::take(&mut self.rewinds.resolved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inversion::options::InversionOptions;
    use crate::physics::face::Face;

    /// Five frames solved towards the rest positions of `nodes` pulled 1 mm up; then the state the
    /// sixth starts from made one no start can simulate (every node flung at 1 km/s).
    fn five_frames_then_a_state_that_fails(face: &Face, nodes: &[u32]) -> (Inversion, Vec<DVec3>) {
        let model = &face.model;
        let mut inv = Inversion::new(model, &face.state, nodes, &InversionOptions::default()).unwrap();
        let target: Vec<DVec3> = nodes.iter().map(|&n| face.state.x[n as usize] + DVec3::new(0.0, 1e-3, 0.0)).collect();
        for _ in 0..5 {
            inv.solve_frame(model, &target, 0.0).unwrap().expect("a frame near rest is solved");
        }
        inv.cur.v.iter_mut().for_each(|v| *v = DVec3::new(1e3, 0.0, 0.0));
        (inv, target)
    }

    #[test]
    fn a_frame_whose_start_fails_is_reached_again_from_an_earlier_frame_under_a_ceiling() {
        let face = Face::default_face().unwrap();
        let (model, nodes) = (&face.model, [0u32, 17, 61, 291]);
        let (mut inv, target) = five_frames_then_a_state_that_fails(&face, &nodes);
        let rep = inv.solve_frame(model, &target, 0.0).unwrap().expect("the run goes on");
        assert_eq!(rep.frame, 5);
        assert!(inv.result.stopped.is_none());
        assert_eq!(inv.result.commands.len(), 6);
        let r = inv.result.recoveries.iter().find(|r| r.seed.starts_with("rewound")).expect("a rewind reported");
        assert_eq!(r.frame, 5, "{r:?}");
        assert!(r.seed.starts_with("rewound 5 frames") && r.seed.contains("≤ 0.5"), "{}", r.seed);
        assert!(inv.result.commands.iter().flatten().all(|&c| c <= 0.5), "the stretch under its ceiling");
        let resolved: Vec<usize> = inv.take_resolved().iter().map(|r| r.0).collect();
        assert_eq!(resolved, vec![0, 1, 2, 3, 4]);
        assert!(inv.take_resolved().is_empty(), "taken once");
        // the ceiling holds for the REWIND_FRAMES frames after the one that failed, then is lifted
        for _ in 0..REWIND_FRAMES {
            inv.solve_frame(model, &target, 0.0).unwrap().expect("the next frames are solved");
        }
        assert_eq!(inv.rewinds.ceiling.as_ref().map(|c| c.value), Some(0.5));
        assert_eq!(inv.options().upper, 1.0, "the options as asked, whatever the ceiling");
        inv.solve_frame(model, &target, 0.0).unwrap().unwrap();
        assert!(inv.rewinds.ceiling.is_none());
    }

    #[test]
    fn rewinds_that_fail_too_leave_the_run_as_it_stopped() {
        let face = Face::default_face().unwrap();
        let (model, nodes) = (&face.model, [0u32, 17, 61, 291]);
        let (mut inv, target) = five_frames_then_a_state_that_fails(&face, &nodes);
        let before = inv.result.commands.clone();
        // every start kept fails as well: no stretch can be solved again
        for s in inv.rewinds.starts.iter_mut() {
            s.state.v.iter_mut().for_each(|v| *v = DVec3::new(1e3, 0.0, 0.0));
        }
        assert!(inv.solve_frame(model, &target, 0.0).unwrap().is_none());
        assert_eq!(inv.result.commands, before);
        assert!(inv.result.stopped.as_ref().is_some_and(|s| s.to_string().contains("frame 5")));
        assert!(inv.result.recoveries.iter().all(|r| !r.seed.starts_with("rewound")));
        assert!(inv.rewinds.ceiling.is_none());
        assert!(inv.take_resolved().is_empty());
    }
}
