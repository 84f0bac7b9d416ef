//! The `Engine`'s part in a parallel inversion of a long recording (`worker/pool.ts`): the plan, what a
//! segment worker is sent, solving one segment here, and the parts crossing back to be stitched.

use super::{js, to_json, Engine};
use crate::error::CoreError;
use crate::inversion::track::InversionOptions;
use wasm_bindgen::prelude::*;

#[wasm_bindgen]
impl Engine {
    /// Segments for a parallel inversion of the loaded targets: `[[warm_from, start, end], …]` as
    /// JSON, `k` segments (fewer on a short recording), each warmed up over `overlap` frames.
    pub fn segmentPlanJson(&self, k: u32, overlap: u32) -> Result<String, JsError> {
        let plan = crate::inversion::segments::plan(self.study.frames(), k as usize, overlap as usize).map_err(js)?;
        to_json(&plan.iter().map(|s| [s.warm_from, s.start, s.end]).collect::<Vec<_>>())
    }

    /// Starts solving one segment here (a pool worker), with `startInversion`'s options; the study's
    /// own inversion is left alone. The frames are the loaded targets'; `offset` is the recording's
    /// frame the targets begin at (a worker loads only its segment's, see `segmentSourceJson`), and the
    /// part's frames are numbered in the recording.
    pub fn startSegment(
        &mut self,
        options_json: &str,
        warm_from: u32,
        start: u32,
        end: u32,
        offset: u32,
    ) -> Result<(), JsError> {
        let opt = InversionOptions::from_json(options_json).map_err(js)?;
        let seg = crate::inversion::segments::Segment {
            warm_from: warm_from as usize,
            start: start as usize,
            end: end as usize,
        };
        self.part = None;
        self.segment = Some(self.study.start_segment_at(&opt, seg, offset as usize).map_err(js)?);
        self.segment_offset = offset as usize;
        Ok(())
    }

    /// What a segment worker needs to solve a segment of this study without the recording: the model's
    /// config (the talker's face when adapted), the marker names, the correspondences and the frame
    /// rate, as JSON; the targets and jaw poses of its frames come from `targetsRange`, `jawSeries` and
    /// `jawShiftSeries`.
    pub fn segmentSourceJson(&self) -> Result<String, JsError> {
        to_json(&serde_json::json!({
            "config": &self.study.model().config,
            "names": self.study.names(),
            "correspondences": {"tracked": self.study.tracked(), "heldOut": self.study.held_out()},
            "rate_hz": self.study.rate_hz(),
            // the running inversion's options as the study resolved them (whether it solves the jaw):
            // a segment worker's study, loaded with targets only, could not tell
            "options": self.study.inversion().map(|i| i.options()),
        }))
    }

    /// The loaded targets of frames `from .. to` (model frame, metres), frames × markers × 3, NaN =
    /// missing.
    pub fn targetsRange(&self, from: u32, to: u32) -> Result<Vec<f64>, JsError> {
        let (from, to) = (from as usize, to as usize);
        if from >= to || to > self.study.frames() {
            return Err(js(CoreError::arg(
                "frames",
                format!("{from} … {to} is not a range of the {} frames loaded", self.study.frames()),
            )));
        }
        Ok(super::xyz(&self.study.targets()[from..to]))
    }

    /// Solves the segment's next frame; its report as JSON (the frame numbered in the recording), or
    /// "null" when the segment is done or stopped (then `finishSegment`).
    pub fn segmentStep(&mut self) -> Result<String, JsError> {
        let run = self.segment.as_mut().ok_or_else(|| js(CoreError::arg("segment", "start a segment first")))?;
        match self.study.step_segment(run).map_err(js)? {
            Some(rep) => to_json(&rep),
            None => Ok("null".into()),
        }
    }

    /// The running segment's state after its last solved frame, in `snapshot`'s format (playback can
    /// seek from it at once after a parallel run; it is the segment's own state, within hundredths of
    /// a mm of the stitched commands' replay from rest once the warm-up has passed).
    pub fn segmentSnapshot(&self) -> Result<Vec<u8>, JsError> {
        let run = self.segment.as_ref().ok_or_else(|| js(CoreError::arg("segment", "start a segment first")))?;
        Ok(crate::physics::snapshot::encode(run.state()))
    }

    /// Ends the segment (cancelled when `cancel`) and returns its part's JSON; its commands and trail
    /// are then `segmentPartCommands` and `segmentPartTrail`.
    pub fn finishSegment(&mut self, cancel: bool) -> Result<String, JsError> {
        let mut run = self.segment.take().ok_or_else(|| js(CoreError::arg("segment", "start a segment first")))?;
        if cancel {
            run.cancel();
        }
        let mut part = run.finish();
        // numbered in the recording (this engine's targets begin at `segment_offset`)
        part.shift(self.segment_offset);
        Ok(self.part.insert(part).wire_json())
    }

    /// The finished part's commands (kept frames × controls).
    pub fn segmentPartCommands(&self) -> Vec<f64> {
        self.part.as_ref().map_or(Vec::new(), |p| p.result.commands.concat())
    }

    /// The finished part's trail (kept frames × evaluated nodes × 3, m).
    pub fn segmentPartTrail(&self) -> Vec<f64> {
        self.part.as_ref().map_or(Vec::new(), |p| super::xyz(&p.trail))
    }

    /// Takes a block of frames of the part `addSegmentPart` completes next: its commands (frames ×
    /// controls) and trail (frames × evaluated nodes × 3, m), so that a long part crosses into the
    /// module a block at a time (each call's arguments are copied into its memory, which never
    /// shrinks). On error the blocks taken are dropped.
    pub fn addSegmentPartFrames(&mut self, commands: &[f64], trail: &[f64]) -> Result<(), JsError> {
        let (nc, keep) = (self.study.model().nc(), self.evaluated_count());
        let taken = self.part_frames.push(commands, trail, nc, keep);
        if taken.is_err() {
            self.part_frames = Default::default();
        }
        taken.map_err(js)
    }

    /// Adds a part solved by another worker (`finishSegment`'s JSON, and its commands and trail after
    /// the blocks `addSegmentPartFrames` took, if any), checked against this study's controls and
    /// nodes. The blocks are used up either way.
    pub fn addSegmentPart(&mut self, json: &str, commands: &[f64], trail: &[f64]) -> Result<(), JsError> {
        let (nc, keep) = (self.study.model().nc(), self.evaluated_count());
        let mut frames = std::mem::take(&mut self.part_frames);
        frames.push(commands, trail, nc, keep).map_err(js)?;
        self.parts.push(frames.into_part(json, nc, keep).map_err(js)?);
        Ok(())
    }

    /// Stitches the added parts after this engine's own inversion (which solved the first segment);
    /// the parts (and any blocks not made a part) are dropped either way. On error the own inversion
    /// is kept.
    pub fn stitchSegments(&mut self) -> Result<(), JsError> {
        self.part_frames = Default::default();
        let mut parts = std::mem::take(&mut self.parts);
        parts.sort_by_key(|p| p.segment.start);
        self.study.stitch_after_inversion(parts).map_err(js)
    }
}

impl Engine {
    /// The nodes a part's trail holds per frame: the tracked then held-out markers'.
    fn evaluated_count(&self) -> usize {
        self.study.tracked().len() + self.study.held_out().len()
    }
}
