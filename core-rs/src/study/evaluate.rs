//! The study's evaluation and report: the inversion compared with the recording in the talker's
//! millimetres (with a profile's corrective added after the inversion, and the fit without it), Table I
//! for a synthetic recording (the report that carries them is `report.rs`).

use super::Study;
use crate::error::{CoreError, Result};
use crate::evaluation::{evaluate, Compare, Evaluation};
use glam::DVec3;

impl Study {
    /// The inversion's evaluation: the solved commands replayed and compared with every tracked and
    /// held-out marker.
    pub fn evaluate(&self) -> Result<Evaluation> {
        let inv = self.inversion.as_ref().ok_or_else(|| CoreError::arg("inversion", "start an inversion first"))?;
        let rms: Vec<f64> = inv.result.reports.iter().map(|r| r.rms_mm).collect();
        let cmds = &inv.result.commands;
        if self.trail.len() != cmds.len() {
            return self.evaluate_commands(cmds, &rms);
        }
        let c = self.compare();
        let Some(corrections) = self.corrections(cmds) else {
            return Ok(crate::evaluation::evaluate_states(&c, &self.trail, cmds, &rms));
        };
        let corrected: Vec<Vec<DVec3>> =
            self.trail.iter().zip(&corrections).map(|(s, d)| s.iter().zip(d).map(|(a, b)| *a + *b).collect()).collect();
        let mut ev = crate::evaluation::evaluate_states(&c, &corrected, cmds, &rms);
        let without = crate::evaluation::evaluate_states(&c, &self.trail, cmds, &[]);
        let part = self.split.filter(|s| s.test[1] <= cmds.len()).map_or(0..cmds.len(), |s| s.test());
        ev.corrective = Some(crate::evaluation::CorrectiveShare::new(&without, &c, &corrections, part));
        Ok(ev)
    }

    /// Any commands (e.g. EMG-driven) replayed and compared with the markers; `rms_mm` per frame for
    /// the Table III summary (empty: none).
    pub fn evaluate_commands(&self, commands: &[Vec<f64>], rms_mm: &[f64]) -> Result<Evaluation> {
        if commands.len() > self.frames() {
            return Err(CoreError::arg(
                "commands",
                format!("{} frames of commands for {} frames of targets", commands.len(), self.frames()),
            ));
        }
        evaluate(self.model(), &self.compare(), &self.targets.jaw, commands, rms_mm)
    }

    /// Frame `k`'s RMS over the tracked markers present in the talker's mm, from the tracked nodes'
    /// positions `at` (model metres, tracked order) after commands `u`, with the profile's corrective
    /// added: the same arithmetic as the evaluation's (`Evaluation::frame_rms_mm`), so a frame's figure
    /// in the page's progress is the one its results give.
    pub(crate) fn talker_rms_mm(&self, k: usize, at: &[DVec3], u: &[f64]) -> Option<f64> {
        let scale = DVec3::from_array(self.targets.scale);
        let tm = |p: DVec3| p / scale * 1000.0;
        let tracked: Vec<u32> = self.targets.tracked.iter().map(|p| p.1).collect();
        let fit: Vec<DVec3> = match self.correction(k, u, &tracked) {
            Some(c) => at.iter().zip(&c).map(|(p, d)| tm(*p + *d)).collect(),
            None => at.iter().map(|p| tm(*p)).collect(),
        };
        let data: Vec<DVec3> = self.targets.tracked.iter().map(|&(mk, _)| tm(self.targets.frames[k][mk])).collect();
        crate::evaluation::floor::frame_rms(&data, &fit)
    }

    /// The profile's corrective at the evaluated nodes (tracked then held-out) for each frame's commands
    /// and jaw, when it has one.
    pub(crate) fn corrections(&self, commands: &[Vec<f64>]) -> Option<Vec<Vec<DVec3>>> {
        self.field.as_ref()?;
        let nodes = self.evaluated_nodes();
        commands.iter().take(self.targets.jaw.len()).enumerate().map(|(k, u)| self.correction(k, u, &nodes)).collect()
    }

    /// The profile's corrective at `nodes` for frame `k`'s commands `u` and jaw, when it has one.
    fn correction(&self, k: usize, u: &[f64], nodes: &[u32]) -> Option<Vec<DVec3>> {
        let field = self.field.as_ref()?;
        let x = crate::calibrate::corrective::features(u, self.targets.jaw[k]);
        Some(nodes.iter().map(|&v| field.at(v as usize, &x)).collect())
    }

    /// What the evaluation compares: the targets, their scale, the pairs, the split and the fit's free
    /// numbers per frame (the commands and the jaw's degrees of freedom, from its markers or solved).
    pub(crate) fn compare(&self) -> Compare<'_> {
        let t = &self.targets;
        let solved = self.inversion.as_ref().is_some_and(|i| i.solves_jaw());
        let jaw = match &self.prepared {
            _ if solved => 1,
            Some(p) if !p.setup.jaw.is_empty() => p.jaw_dof as usize,
            _ => 0,
        };
        Compare {
            targets: &t.frames,
            names: &t.names,
            scale: DVec3::from_array(t.scale),
            tracked: &t.tracked,
            held_out: &t.held_out,
            split: self.split,
            free: self.model().nc() + jaw,
        }
    }

    /// With a synthetic recording's true commands: per control, Pearson r between them and the
    /// inverted ones (the paper's Table I; `null` where undefined), else `null`.
    pub fn table1(&self) -> Option<Vec<(String, Option<f64>)>> {
        let (truth, cmds) = (self.reference.as_ref()?, self.commands());
        let n = cmds.len().min(truth.len());
        let rows = (0..self.model().nc())
            .map(|c| {
                let a: Vec<f64> = truth[..n].iter().map(|u| u[c]).collect();
                let b: Vec<f64> = cmds[..n].iter().map(|u| u[c]).collect();
                let r = crate::math::metrics::pearson(&a, &b);
                (self.model().control_names()[c].clone(), r.is_finite().then_some(r))
            })
            .collect();
        Some(rows)
    }
}
