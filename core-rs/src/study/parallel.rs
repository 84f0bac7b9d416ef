//! A study inverted in segments: one segment at a time (a pool worker's), all at once on threads, and
//! the parts stitched into the study's inversion ([`crate::inversion::segments`]).

use super::Study;
use crate::error::{CoreError, Result};
use crate::inversion::segments::{self, Part, Segment, SegmentRun};
use crate::inversion::track::{FrameReport, Inversion, InversionOptions};
use glam::DVec3;

impl Study {
    /// Starts one segment of the whole recording ([`crate::inversion::segments`]) on the current
    /// targets and correspondences, without touching the study's inversion; solve it with
    /// [`Study::step_segment`].
    pub fn start_segment(&self, opt: &InversionOptions, seg: Segment) -> Result<SegmentRun> {
        self.start_segment_at(opt, seg, 0)
    }

    /// [`Study::start_segment`] on targets that are the recording's frames from `offset` on (a segment
    /// worker loads only its segment's): `seg` is in these targets' frames; the recording's first
    /// segment (offset and warm-up at 0) starts as the sequential run does.
    pub fn start_segment_at(&self, opt: &InversionOptions, seg: Segment, offset: usize) -> Result<SegmentRun> {
        if seg.end > self.frames() {
            return Err(CoreError::arg("segment", format!("{seg:?} does not fit {} frames", self.frames())));
        }
        let nodes = self.tracked_nodes()?;
        SegmentRun::new(
            self.model(),
            &self.model().rest_state(),
            &nodes,
            &self.resolved_options(opt),
            seg,
            &self.evaluated_nodes(),
            &self.targets.jaw,
            offset == 0 && seg.warm_from == 0,
        )
    }

    /// Solves a segment's next frame; `None` when it is done or stopped.
    pub fn step_segment(&self, run: &mut SegmentRun) -> Result<Option<FrameReport>> {
        let Some(f) = run.next_frame() else { return Ok(None) };
        if f >= self.frames() {
            return Err(CoreError::arg("segment", format!("frame {f} beyond the {} frames loaded", self.frames())));
        }
        let mut rep = run.step(self.model(), &self.tracked_targets(f), self.targets.jaw[f])?;
        if let Some(r) = &mut rep {
            let at: Vec<DVec3> = self.targets.tracked.iter().map(|&(_, v)| run.state().x[v as usize]).collect();
            r.rms_talker_mm = self.talker_rms_mm(f, &at, &r.commands);
        }
        Ok(rep)
    }

    /// Solves a whole segment: the pieces of a parallel run. `progress(frames)` after each frame may
    /// return false to cancel.
    pub fn solve_segment(
        &self,
        opt: &InversionOptions,
        seg: Segment,
        progress: &mut dyn FnMut(usize) -> bool,
    ) -> Result<Part> {
        let mut run = self.start_segment(opt, seg)?;
        while self.step_segment(&mut run)?.is_some() {
            if !progress(1) {
                run.cancel();
                break;
            }
        }
        Ok(run.finish())
    }

    /// Stitches parts solved elsewhere after the study's own inversion, which was started from rest
    /// and solved the first segment (frames 0 … the first part's start).
    pub fn stitch_after_inversion(&mut self, parts: Vec<Part>) -> Result<()> {
        let inv = self.inversion.as_ref().ok_or_else(|| CoreError::arg("inversion", "start an inversion first"))?;
        let n = inv.result.commands.len();
        if self.trail.len() != n {
            return Err(CoreError::arg("segments", "the inversion was resumed: its frames have no states to stitch"));
        }
        let opt = inv.options().clone();
        let end = n.max(parts.first().map_or(n, |p| p.segment.start));
        // the study's run becomes the first part (moved, not copied: a 10-minute run's first half is
        // ~30 MB, which a copy added to the module's memory for good)
        let mut inv = self.inversion.take().expect("checked above");
        let own = Part {
            segment: Segment { warm_from: 0, start: 0, end },
            result: std::mem::take(&mut inv.result),
            trail: std::mem::take(&mut self.trail),
            inversion: Some(inv),
        };
        let mut all = vec![own];
        all.extend(parts);
        // on error (parts of other targets, a gap) the study's own inversion is kept
        let base = match self.stitch_base(&opt, &all) {
            Ok(base) => base,
            Err(e) => {
                let own = all.swap_remove(0);
                let mut inv = own.inversion.expect("the study's own");
                inv.result = own.result;
                self.inversion = Some(inv);
                self.trail = own.trail;
                return Err(e);
            }
        };
        self.keep_stitched(all, base)
    }

    /// Makes the stitched parts the study's inversion (the evaluation uses their states).
    pub fn set_stitched(&mut self, opt: &InversionOptions, parts: Vec<Part>) -> Result<()> {
        let base = self.stitch_base(opt, &parts)?;
        self.keep_stitched(parts, base)
    }

    /// The inversion a stitch of `parts` ends in when its last part came without one, once the parts
    /// are known to stitch on these targets (an error says which does not).
    fn stitch_base(&self, opt: &InversionOptions, parts: &[Part]) -> Result<Inversion> {
        let nodes = self.tracked_nodes()?;
        let keep = self.evaluated_nodes().len();
        if let Some(p) = parts.iter().find(|p| p.trail.iter().any(|t| t.len() != keep) || p.segment.end > self.frames())
        {
            return Err(CoreError::arg(
                "segments",
                format!("the part {:?} was not solved on these targets", p.segment),
            ));
        }
        segments::check_stitch(parts)?;
        Inversion::new(self.model(), &self.model().rest_state(), &nodes, &self.resolved_options(opt))
    }

    /// The checked parts stitched into the study's inversion.
    fn keep_stitched(&mut self, parts: Vec<Part>, base: Inversion) -> Result<()> {
        let (inv, trail) = segments::stitch(parts, base)?;
        self.keep_solved_jaw(&inv.result.reports);
        self.inversion = Some(inv);
        self.trail = trail;
        Ok(())
    }

    /// Inverts every frame in `k` segments at once, one thread each, each warmed up over `overlap`
    /// frames, and stitches them (see [`crate::inversion::segments`] for what matches the sequential
    /// run and what does not). `progress(frames)` is called from the threads after each solved frame
    /// and may return false to cancel. Returns why the run stopped early, if it did.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn run_segments(
        &mut self,
        opt: &InversionOptions,
        k: usize,
        overlap: usize,
        progress: &(dyn Fn(usize) -> bool + Sync),
    ) -> Result<Option<crate::inversion::track::Stop>> {
        let plan = segments::plan(self.frames(), k, overlap)?;
        // K long jobs of equal size fanned out once: scoped threads are that and nothing more (no pool)
        let me: &Study = self;
        let parts: Vec<Result<Part>> = std::thread::scope(|sc| {
            let handles: Vec<_> =
                plan.iter().map(|&seg| sc.spawn(move || me.solve_segment(opt, seg, &mut |n| progress(n)))).collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|_| Err(CoreError::arg("segments", "a segment's thread panicked"))))
                .collect()
        });
        let parts = parts.into_iter().collect::<Result<Vec<_>>>()?;
        self.set_stitched(opt, parts)?;
        Ok(self.inversion.as_ref().and_then(|i| i.result.stopped.clone()))
    }
}
