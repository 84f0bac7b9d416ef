//! A talker's profile's corrective drawn with the physics: what the page shows of a calibrated face is
//! what its figures measure (the physics' nodes plus the corrective at the frame's commands and jaw, as
//! `study::evaluate` adds it), unless the user turns it off to see the physics alone.

use super::Engine;
use crate::calibrate::corrective::features;
use crate::JawPose;
use glam::DVec3;
use std::borrow::Cow;
use wasm_bindgen::prelude::*;

impl Engine {
    /// The shown face's epidermal nodes, with the corrective when there is one to draw.
    pub(super) fn shown_positions(&self) -> Cow<'_, [DVec3]> {
        self.with_correction(&self.state.x[..self.shown().ns], self.shown_features.as_deref())
    }

    /// The running inversion's face after its last solved frame, with that frame's corrective.
    pub(super) fn inversion_positions<'a>(&'a self, x: &'a [DVec3]) -> Cow<'a, [DVec3]> {
        let (u, jaw) = (self.study.commands(), self.study.jaw());
        let last = u.len().checked_sub(1).filter(|&k| k < jaw.len());
        let f = last.and_then(|k| self.study.corrective().map(|_| features(&u[k], jaw[k])));
        self.with_correction(x, f.as_deref())
    }

    /// `x` plus the corrective at features `f`, when there is one to draw.
    fn with_correction<'a>(&self, x: &'a [DVec3], f: Option<&[f64]>) -> Cow<'a, [DVec3]> {
        match (self.correction_shown, self.study.corrective(), f) {
            (true, Some(field), Some(f)) => {
                Cow::Owned(x.iter().enumerate().map(|(v, p)| *p + field.at(v, f)).collect())
            }
            _ => Cow::Borrowed(x),
        }
    }

    /// The frame shown was driven by `commands` and `pose`: its corrective follows them.
    pub(super) fn correct_for(&mut self, commands: &[f64], pose: JawPose) {
        self.shown_features = self.study.corrective().map(|_| features(commands, pose));
    }
}

#[wasm_bindgen]
impl Engine {
    /// True when the profile applied has a corrective (the page then offers to hide it).
    pub fn hasCorrection(&self) -> bool {
        self.study.corrective().is_some()
    }

    /// Draws the profile's corrective with the physics (`true`, the default) or the physics alone.
    pub fn setCorrectionShown(&mut self, on: bool) {
        self.correction_shown = on;
    }

    /// The frame shown (restored from a snapshot, not stepped) was driven by these commands and jaw
    /// pose: its corrective follows them.
    pub fn correctFor(&mut self, commands: &[f64], jaw_angle_rad: f64, protrusion_m: f64, lateral_m: f64) {
        self.correct_for(commands, JawPose { angle: jaw_angle_rad, protrusion: protrusion_m, lateral: lateral_m });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::corrective::Field;
    use crate::calibrate::Profile;

    #[test]
    fn the_face_shown_is_the_physics_plus_the_corrective_the_evaluation_adds() {
        let mut e = Engine::new(&Engine::configJsonFor("face").unwrap()).unwrap();
        let controls = crate::physics::config::MuscleSet::Face.controls();
        let nc = controls.len();
        let f = crate::calibrate::corrective::feature_count(nc);
        // a corrective at five lip, chin and eye nodes: 1 mm forward per unit of the first command, 0.5 mm down
        // per 0.1 rad of jaw
        let nodes = vec![13u32, 61, 291, 152, 33];
        let mut b = vec![0.0; 3 * nodes.len() * f];
        for i in 0..nodes.len() {
            b[(3 * i + 2) * f] = 0.001;
            b[(3 * i + 1) * f + nc] = -0.0005;
        }
        let corrective = Some(Field { features: f, ridge: 1.0, nodes, b });
        let profile = Profile { corrective, ..Profile::neutral(&controls) };
        e.setProfileJson(&profile.to_json()).unwrap();
        assert!(e.hasCorrection());
        let (u, angle) = (vec![0.3; nc], 0.05);
        e.stepFramePose(&u, angle, 0.0, 0.0).unwrap();
        let ns = e.vertexCount() as usize;
        let (mut with, mut without) = (vec![0.0; 3 * ns], vec![0.0; 3 * ns]);
        e.writePositionsF64(&mut with).unwrap();
        e.setCorrectionShown(false);
        e.writePositionsF64(&mut without).unwrap();
        let field = e.study.corrective().unwrap();
        let x = features(&u, JawPose::from(angle));
        for v in 0..ns {
            let p = DVec3::from_slice(&without[3 * v..]);
            assert_eq!(DVec3::from_slice(&with[3 * v..]), p + field.at(v, &x), "node {v}");
        }
        // at a node it was learned at the correction is what was put there (the spline smooths a little)
        let d13 = DVec3::from_slice(&with[39..]) - DVec3::from_slice(&without[39..]);
        assert!((d13 - DVec3::new(0.0, -0.00025, 0.0003)).length() < 1e-4, "{d13}");
        // restored from a snapshot, the frame's corrective follows the commands it is told
        e.setCorrectionShown(true);
        let snap = e.snapshot();
        e.restore(&snap).unwrap();
        let mut restored = vec![0.0; 3 * ns];
        e.writePositionsF64(&mut restored).unwrap();
        assert_eq!(restored, without);
        e.correctFor(&u, angle, 0.0, 0.0);
        e.writePositionsF64(&mut restored).unwrap();
        assert_eq!(restored, with);
    }

    #[test]
    fn a_running_inversion_is_drawn_with_its_last_frames_corrective() {
        let mut e = Engine::new(&Engine::configJsonFor("paper").unwrap()).unwrap();
        e.loadExperiment1().unwrap();
        let controls = crate::physics::config::MuscleSet::Paper.controls();
        let f = crate::calibrate::corrective::feature_count(controls.len());
        let nodes = vec![13u32, 61, 291, 152, 33];
        let b = (0..3 * nodes.len() * f).map(|i| 1e-4 * ((i % 7) as f64 - 3.0)).collect();
        let corrective = Some(Field { features: f, ridge: 1.0, nodes, b });
        e.setProfileJson(&Profile { corrective, ..Profile::neutral(&controls) }.to_json()).unwrap();
        e.startInversion("{}").unwrap();
        for _ in 0..3 {
            e.invertNextFrame().unwrap();
        }
        let ns = e.vertexCount() as usize;
        let mut out = vec![0f32; 3 * ns];
        e.writeInversionPositions(&mut out).unwrap();
        let (u, jaw) = (e.study.commands().last().unwrap().clone(), e.study.jaw()[2]);
        let x = features(&u, jaw);
        let (state, field) = (e.study.inversion().unwrap().state(), e.study.corrective().unwrap());
        for v in 0..ns {
            let want = state.x[v] + field.at(v, &x);
            assert_eq!(&out[3 * v..3 * v + 3], &[want.x as f32, want.y as f32, want.z as f32], "node {v}");
        }
        assert!(field.at(13, &x).length() > 0.0);
    }
}
