//! What limits a fit (`facedyn diagnose`): the misfit of a finished, split inversion taken apart — the
//! preparation's own noise (the head set's non-rigidity, the jaw markers off a rigid mandible), the
//! model's reach (the widest training frames held still, the command bound raised: strength or
//! direction?), the model's gain per marker and axis (the slope of its motion on the data's), and how
//! much a corrective linear in the commands and the jaw would take off the test part (a direction the
//! muscles cannot produce), with what the muscles can add to the jaw at all ([`super::reach`]: the
//! jaw alone, and its residual fitted by the muscles' directions pulling and of either sign). All in
//! the talker's millimetres.

use super::Study;
use crate::calibrate::corrective::{features, Field};
use crate::error::{CoreError, Result};
use crate::evaluation::floor::{frame_rms, median};
use crate::inversion::track::{Inversion, InversionOptions};
use glam::DVec3;
use serde::Serialize;

/// The command bounds the static reach is measured at.
pub const REACH_BOUNDS: [f64; 3] = [1.0, 2.0, 4.0];

/// The widest training frames the static reach holds.
pub const REACH_FRAMES: usize = 6;

/// The static reach at one command bound.
#[derive(Debug, Clone, Serialize)]
pub struct Reach {
    /// The commands' upper bound.
    pub upper: f64,
    /// The RMS (mm) left after 1 s with the frame's targets held still, median over the widest frames
    /// whose simulation held.
    pub rms_mm: Option<f64>,
    /// The frames whose simulation failed at this bound (the forces blew the tissue up).
    pub failed: usize,
}

/// The diagnosis of a split inversion.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    /// The head markers' RMS from their rigid fit, median over frames (mm): noise in every target.
    pub head_residual_mm: f64,
    /// The jaw markers' RMS from the rigid mandible, median over frames (mm).
    pub jaw_residual_mm: f64,
    /// The dynamic inversion's RMS on the widest training frames, median (mm).
    pub widest_rms_mm: Option<f64>,
    /// The frames held for the static reach.
    pub widest_frames: Vec<usize>,
    /// The static reach at each bound of [`REACH_BOUNDS`].
    pub reach: Vec<Reach>,
    /// Per tracked marker, the slope of the model's displacement on the data's along each model axis
    /// (least squares through the rest position over all frames inverted; 1 = full amplitude).
    pub slope: Vec<(String, [Option<f64>; 3])>,
    /// The slope pooled over the markers along each model axis (each marker weighted by its motion).
    pub slope_pooled: [Option<f64>; 3],
    /// The test part's RMS median (mm) as inverted.
    pub test_rms_mm: Option<f64>,
    /// The test part's RMS median (mm) with a corrective linear in the commands and the jaw learned on
    /// the training part's residuals (the commands as inverted, not re-inverted).
    pub test_rms_corrected_mm: Option<f64>,
    /// The ridge weight the corrective chose inside the training part.
    pub corrective_ridge: Option<f64>,
    /// What the muscles can add to the jaw on the test part (no inversion: the jaw alone, and the
    /// muscles' directions fitted to what it leaves, pulling and of either sign).
    pub muscle_reach: super::MuscleReach,
}

impl Study {
    /// The diagnosis of the finished inversion; needs a split ([`Study::set_split`] before preparing).
    pub fn diagnose(&self) -> Result<Diagnosis> {
        let split = self.split.ok_or_else(|| CoreError::arg("diagnose", "set a test split before preparing"))?;
        let inv = self.inversion.as_ref().ok_or_else(|| CoreError::arg("diagnose", "invert first"))?;
        let n = inv.result.commands.len();
        if n < split.test[1] || self.trail.len() < n {
            return Err(CoreError::arg(
                "diagnose",
                format!("{n} of {} frames inverted: invert every frame", self.frames()),
            ));
        }
        let p = self.prepared.as_ref().ok_or_else(|| CoreError::arg("diagnose", "prepare a recording first"))?;
        let scale = DVec3::from_array(self.targets.scale);
        let tm = |v: DVec3| v / scale * 1000.0;
        let t = self.targets.tracked.len();
        let data: Vec<Vec<DVec3>> =
            (0..n).map(|k| self.targets.tracked.iter().map(|&(mk, _)| self.targets.frames[k][mk]).collect()).collect();
        let fit: Vec<Vec<DVec3>> = (0..n).map(|k| self.trail[k][..t].to_vec()).collect();
        let frame_mm = |k: usize, corr: &dyn Fn(usize) -> DVec3| {
            let d: Vec<DVec3> = data[k].iter().map(|v| tm(*v)).collect();
            let f: Vec<DVec3> = (0..t).map(|j| tm(fit[k][j] + corr(j))).collect();
            frame_rms(&d, &f)
        };
        // the corrective: residuals (model frame) on the features of the commands as inverted
        let phi: Vec<Vec<f64>> = (0..n).map(|k| features(&inv.result.commands[k], self.targets.jaw[k])).collect();
        let residuals: Vec<Vec<DVec3>> = (0..n).map(|k| (0..t).map(|j| data[k][j] - fit[k][j]).collect()).collect();
        let nodes: Vec<u32> = self.targets.tracked.iter().map(|p| p.1).collect();
        let corrective = Field::learn(&nodes, &residuals, &phi, split.train());
        let test_rms = median(&mut split.test().filter_map(|k| frame_mm(k, &|_| DVec3::ZERO)).collect());
        let corrected = corrective
            .as_ref()
            .and_then(|c| median(&mut split.test().filter_map(|k| frame_mm(k, &|j| c.at(j, &phi[k]))).collect()));
        let widest = self.widest_frames(&data, split.train());
        let widest_rms = median(&mut widest.iter().filter_map(|&k| frame_mm(k, &|_| DVec3::ZERO)).collect());
        let reach = REACH_BOUNDS.iter().map(|&b| self.static_reach(&widest, b, scale)).collect::<Result<Vec<_>>>()?;
        let mut pooled = [[0.0f64; 2]; 3];
        let slope: Vec<(String, [Option<f64>; 3])> = (0..t)
            .map(|j| {
                let (mk, node) = self.targets.tracked[j];
                let rest_model = self.model().rest[node as usize];
                let rest_data = data.iter().map(|f| f[j]).find(|v| v.is_finite()).unwrap_or(DVec3::NAN);
                let mut axis = |a: usize| {
                    let (mut sxy, mut sxx) = (0.0, 0.0);
                    for k in 0..n {
                        let (x, y) = ((data[k][j] - rest_data)[a], (fit[k][j] - rest_model)[a]);
                        if x.is_finite() && y.is_finite() {
                            sxy += x * y;
                            sxx += x * x;
                        }
                    }
                    pooled[a][0] += sxy;
                    pooled[a][1] += sxx;
                    (sxx > 1e-10).then(|| sxy / sxx)
                };
                (self.targets.names[mk].clone(), [axis(0), axis(1), axis(2)])
            })
            .collect();
        let slope_pooled = pooled.map(|[xy, xx]| (xx > 1e-10).then(|| xy / xx));
        Ok(Diagnosis {
            head_residual_mm: p.head_residual.median,
            jaw_residual_mm: p.jaw_residual_mm.median,
            widest_rms_mm: widest_rms,
            widest_frames: widest,
            reach,
            slope,
            slope_pooled,
            test_rms_mm: test_rms,
            test_rms_corrected_mm: corrected,
            corrective_ridge: corrective.map(|c| c.ridge),
            muscle_reach: self.muscle_reach()?,
        })
    }

    /// The training frames whose tracked markers are farthest from the rest frame's (RMS), widest first.
    fn widest_frames(&self, data: &[Vec<DVec3>], train: std::ops::Range<usize>) -> Vec<usize> {
        let rest = &data[self.prepared.as_ref().map_or(0, |p| p.setup.rest_frame).min(data.len() - 1)];
        let mut w: Vec<(usize, f64)> = train.filter_map(|k| frame_rms(&data[k], rest).map(|r| (k, r))).collect();
        w.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        w.into_iter().take(REACH_FRAMES).map(|x| x.0).collect()
    }

    /// Each widest frame's targets reached from the rest frame's in 0.5 s (targets and jaw eased in
    /// linearly: a jump would ask the tissue for an impossible speed) and held for 1 s, with the commands
    /// in [0, `upper`] and no regularisation: the RMS left (talker mm), median over the frames.
    fn static_reach(&self, frames: &[usize], upper: f64, scale: DVec3) -> Result<Reach> {
        let nodes: Vec<u32> = self.targets.tracked.iter().map(|p| p.1).collect();
        let opt = InversionOptions {
            upper,
            w_size: 0.0,
            w_change: 0.0,
            w_accel: 0.0,
            solve_jaw: Some(false),
            ..InversionOptions::default()
        };
        let rate = self.model().config.integrator.frame_rate_hz;
        let (ease, hold) = ((0.5 * rate).round() as usize, rate.round() as usize);
        let rf = self.prepared.as_ref().map_or(0, |p| p.setup.rest_frame).min(self.frames() - 1);
        let rest = self.tracked_targets(rf);
        let (mut miss, mut failed) = (Vec::new(), 0);
        for &k in frames {
            let target = self.tracked_targets(k);
            let jaw = self.targets.jaw[k];
            let mut inv = Inversion::new(self.model(), &self.model().rest_state(), &nodes, &opt)?;
            let mut blew_up = false;
            for i in 1..=ease + hold {
                let a = (i as f64 / ease as f64).min(1.0);
                let eased: Vec<DVec3> = rest
                    .iter()
                    .zip(&target)
                    .map(|(r, t)| if r.is_finite() { *r + (*t - *r) * a } else { *t })
                    .collect();
                let pose = crate::physics::model::JawPose {
                    angle: jaw.angle * a,
                    protrusion: jaw.protrusion * a,
                    lateral: jaw.lateral * a,
                };
                if !matches!(inv.solve_frame(self.model(), &eased, pose), Ok(Some(_))) {
                    blew_up = true;
                    break;
                }
            }
            if blew_up {
                failed += 1;
                continue;
            }
            let d: Vec<DVec3> = target.iter().map(|v| *v / scale * 1000.0).collect();
            let f: Vec<DVec3> = nodes.iter().map(|&v| inv.state().x[v as usize] / scale * 1000.0).collect();
            miss.extend(frame_rms(&d, &f));
        }
        Ok(Reach { upper, rms_mm: median(&mut miss), failed })
    }
}
