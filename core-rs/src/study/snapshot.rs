//! A study's targets, correspondences and inversion as JSON, and back (the page's persistence).

use super::Study;
use crate::error::{CoreError, Result};
use crate::inversion::track::InversionOptions;
use crate::physics::model::JawPose;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Everything needed to rebuild a study's targets and inversion (not the model: it comes from the
/// config), as JSON. Positions in metres, frames × markers × 3, NaN written as `null`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySnapshot {
    /// Marker names.
    pub names: Vec<String>,
    /// Frame rate (Hz).
    pub rate_hz: f64,
    /// Targets (m), frames × markers × 3; `None` = missing.
    pub targets: Vec<Option<f64>>,
    /// Jaw angle per frame (rad).
    pub jaw: Vec<f64>,
    /// Jaw translation per frame, `[protrusion, lateral]` (m); empty = none (a 1-DOF jaw).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub jaw_shift: Vec<[f64; 2]>,
    /// (marker, node) pairs tracked.
    pub tracked: Vec<(usize, u32)>,
    /// (marker, node) pairs held out.
    pub held_out: Vec<(usize, u32)>,
    /// The inversion's options and solved commands, if one was started.
    pub inversion: Option<(InversionOptions, Vec<Vec<f64>>)>,
    /// The scale of the targets' displacements (model metres per talker metre, per model axis), so that
    /// a restored study reports in the talker's millimetres; absent: 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_scale: Option<[f64; 3]>,
}

impl Study {
    /// The targets and inversion as a snapshot.
    pub fn snapshot(&self) -> StudySnapshot {
        let t = &self.targets;
        StudySnapshot {
            names: t.names.clone(),
            rate_hz: t.rate_hz,
            targets: t.frames.iter().flatten().flat_map(|p| p.to_array()).map(|v| v.is_finite().then_some(v)).collect(),
            jaw: t.jaw.iter().map(|p| p.angle).collect(),
            jaw_shift: if self.jaw_translates() { t.jaw.iter().map(|p| p.shift()).collect() } else { Vec::new() },
            tracked: t.tracked.clone(),
            held_out: t.held_out.clone(),
            inversion: self.inversion.as_ref().map(|i| (i.options().clone(), i.result.commands.clone())),
            target_scale: (t.scale != [1.0; 3]).then_some(t.scale),
        }
    }

    /// Restores a snapshot's targets, correspondences and (replayed) inversion, checking each part.
    pub fn restore(&mut self, s: &StudySnapshot) -> Result<()> {
        let m = s.names.len();
        if m == 0 || s.targets.len() % (3 * m) != 0 {
            return Err(CoreError::Decode {
                what: "study snapshot".into(),
                reason: format!("{} values is not frames × {m} markers × 3", s.targets.len()),
            });
        }
        let v = |x: Option<f64>| x.unwrap_or(f64::NAN);
        let frames = s
            .targets
            .chunks(3 * m)
            .map(|f| f.chunks(3).map(|p| DVec3::new(v(p[0]), v(p[1]), v(p[2]))).collect())
            .collect();
        self.load_targets(s.names.clone(), s.rate_hz, frames)?;
        if !s.jaw_shift.is_empty() && s.jaw_shift.len() != s.jaw.len() {
            return Err(CoreError::Decode {
                what: "study snapshot".into(),
                reason: format!("{} jaw shifts for {} jaw angles", s.jaw_shift.len(), s.jaw.len()),
            });
        }
        let shift = |k: usize| s.jaw_shift.get(k).copied().unwrap_or([0.0; 2]);
        self.set_jaw(
            s.jaw
                .iter()
                .enumerate()
                .map(|(k, &angle)| JawPose { angle, protrusion: shift(k)[0], lateral: shift(k)[1] })
                .collect(),
        )?;
        if let Some(sc) = s.target_scale {
            if !sc.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(CoreError::Decode {
                    what: "study snapshot".into(),
                    reason: format!("target_scale {sc:?} must be three positive numbers"),
                });
            }
            self.targets.scale = sc;
        }
        if !s.tracked.is_empty() {
            self.set_correspondences(s.tracked.clone(), s.held_out.clone())?;
        }
        if let Some((opt, done)) = &s.inversion {
            self.resume_inversion(opt, done)?;
        }
        Ok(())
    }
}
