//! A command-driven corrective: a small linear map from a frame's commands and jaw pose to the
//! displacement the physics misses, learned by ridge regression on the training part's residuals at the
//! tracked markers' nodes and spread smoothly over the skin (a thin-plate spline on the rest surface), so
//! that held-out markers are predicted by it without being seen. It is a function of the commands (no
//! free per-frame residual): the animation stays a function of the commands, and scaling or retiming
//! them scales or retimes it. It is added to the physics after the inversion (the commands are the
//! physics' own best fit; see `study::calibrate` for why not inside it). Off unless a calibration fits
//! one; its share of the motion and the fit without it are always reported. The ridge weight is
//! chosen inside the training part: on one take, its last fifth held back; on several, each take left
//! out in turn, each with an offset of its own that the field does not keep (`Field::learn_across`).

use crate::error::Result;
use crate::math::linalg::dense_cholesky_solve;
use crate::math::warp::Tps;
use crate::physics::model::{JawPose, Model};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The features of a frame: its commands, then the jaw's angle in 0.1 rad and its translations in
/// 5 mm (units in which a speech take's range is about 1, like the commands'), then 1 (the rest frame's
/// own commands are not all zero: the offset they leave).
pub fn features(u: &[f64], jaw: JawPose) -> Vec<f64> {
    let mut f = u.to_vec();
    f.extend([jaw.angle / 0.1, jaw.protrusion / 0.005, jaw.lateral / 0.005, 1.0]);
    f
}

/// The number of [`features`] for `controls` commands.
pub fn feature_count(controls: usize) -> usize {
    controls + 4
}

/// The ridge weights tried (per frame, on features of unit range).
pub const RIDGES: [f64; 8] = [1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1000.0];

/// Frames left out between the part a ridge weight is fitted on and the part that judges it (1 s at 60 Hz;
/// a tenth of the training part when that is shorter).
pub const GUARD: usize = 60;

/// The spline's smoothing when the field is spread over the skin (m, as the warp's).
pub const SPREAD_SMOOTHING_M: f64 = 0.0005;

/// A corrective field on epidermal nodes: per node, 3 rows × `features` (m per feature unit, model
/// frame), row-major in `b`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Field {
    /// The features per frame ([`features`]: the commands and the jaw's 3).
    pub features: usize,
    /// The ridge weight chosen when it was learned.
    pub ridge: f64,
    /// The nodes it is defined at.
    pub nodes: Vec<u32>,
    /// (3 × nodes) × features.
    pub b: Vec<f64>,
}

/// Ridge regression of the present residuals on the features over `frames`, each marker on its own.
fn ridge_fit(residuals: &[Vec<DVec3>], phi: &[Vec<f64>], frames: &[usize], ridge: f64) -> Option<Vec<f64>> {
    let (t, f) = (residuals.first()?.len(), phi.first()?.len());
    let mut b = vec![0.0; 3 * t * f];
    for j in 0..t {
        let rows: Vec<usize> = frames.iter().copied().filter(|&k| residuals[k][j].is_finite()).collect();
        if rows.is_empty() {
            continue;
        }
        let mut ata = vec![0.0; f * f];
        let mut atb = vec![[0.0; 3]; f];
        for &k in &rows {
            let (x, r) = (&phi[k], residuals[k][j].to_array());
            for a in 0..f {
                for c in 0..=a {
                    ata[a * f + c] += x[a] * x[c];
                }
                for d in 0..3 {
                    atb[a][d] += x[a] * r[d];
                }
            }
        }
        for a in 0..f {
            ata[a * f + a] += ridge * rows.len() as f64;
        }
        for d in 0..3 {
            let mut rhs: Vec<f64> = atb.iter().map(|v| v[d]).collect();
            if !dense_cholesky_solve(&mut ata.clone(), f, &mut rhs) {
                return None;
            }
            b[(3 * j + d) * f..(3 * j + d + 1) * f].copy_from_slice(&rhs);
        }
    }
    Some(b)
}

/// The ridge weight of [`RIDGES`] whose fits on each fold's first frames best predict its second (the
/// squared error summed over the folds; a take's own offset, fitted on no frame of a fold, is 0 there),
/// and the fit with it on `frames`.
fn learn_judged(
    nodes: &[u32],
    residuals: &[Vec<DVec3>],
    phi: &[Vec<f64>],
    frames: &[usize],
    folds: &[(Vec<usize>, Vec<usize>)],
) -> Option<(f64, Vec<f64>)> {
    if residuals.first()?.len() != nodes.len() {
        return None;
    }
    let f = phi.first()?.len();
    let mut best = (f64::INFINITY, RIDGES[0]);
    for &ridge in &RIDGES {
        let mut e = 0.0;
        for (fit, val) in folds {
            let Some(b) = ridge_fit(residuals, phi, fit, ridge) else {
                e = f64::INFINITY;
                break;
            };
            let c = Field { features: f, ridge, nodes: nodes.to_vec(), b };
            e += val
                .iter()
                .flat_map(|&k| (0..nodes.len()).map(move |j| (k, j)))
                .filter(|&(k, j)| residuals[k][j].is_finite())
                .map(|(k, j)| (residuals[k][j] - c.at(j, &phi[k])).length_squared())
                .sum::<f64>();
        }
        if e < best.0 {
            best = (e, ridge);
        }
    }
    Some((best.1, ridge_fit(residuals, phi, frames, best.1)?))
}

impl Field {
    /// The correction at the `i`-th node of [`Field::nodes`] for features `x` (m, model frame).
    pub fn at(&self, i: usize, x: &[f64]) -> DVec3 {
        let f = self.features;
        let row =
            |d: usize| self.b[(3 * i + d) * f..(3 * i + d + 1) * f].iter().zip(x).map(|(b, x)| b * x).sum::<f64>();
        DVec3::new(row(0), row(1), row(2))
    }

    /// Learns the field at `nodes` from the `train` frames of `residuals` (frames × nodes, target −
    /// model, m) and the features `phi`: the ridge weight that best predicts the training part's last
    /// fifth from its first four (a [`GUARD`] between them), then refitted on all of it. None when the part
    /// is too short.
    pub fn learn(
        nodes: &[u32],
        residuals: &[Vec<DVec3>],
        phi: &[Vec<f64>],
        train: std::ops::Range<usize>,
    ) -> Option<Field> {
        let frames: Vec<usize> = train.collect();
        if frames.len() < 30 {
            return None;
        }
        // the last fifth judges the first four fifths, a guard of GUARD frames between them (frames next
        // to each other are nearly the same frame: without the guard the smallest ridge always wins)
        let cut = frames.len() * 4 / 5;
        let guard = GUARD.min(frames.len() / 10);
        let folds = [(frames[..cut - guard].to_vec(), frames[cut..].to_vec())];
        let (ridge, b) = learn_judged(nodes, residuals, phi, &frames, &folds)?;
        Some(Field { features: phi[0].len(), ridge, nodes: nodes.to_vec(), b })
    }

    /// [`Field::learn`] on the training frames of several takes (`takes`: each take's frames, ranges
    /// into `residuals`), for the talker's other takes. Each take has an offset of its own (its
    /// preparation's: the markers' registration, the head set), so the constant feature is replaced by
    /// one per take while fitting and the field keeps none (0); the ridge weight is the one that best
    /// predicts each take from the others with no offset (leave one take out: what a take the profile
    /// was not fitted on gets). Measured on the AnimFace takes (a profile from three, the fourth's test
    /// part): one shared offset and the ridge judged on the last fifth made EyebrowsMoCap worse than
    /// the default face (1.74 → 2.03 mm; ridge left out 1.95; no offset 1.71). One take: [`Field::learn`].
    pub fn learn_across(
        nodes: &[u32],
        residuals: &[Vec<DVec3>],
        phi: &[Vec<f64>],
        takes: &[std::ops::Range<usize>],
    ) -> Option<Field> {
        if takes.len() < 2 {
            return Self::learn(nodes, residuals, phi, takes.first()?.clone());
        }
        let frames: Vec<usize> = takes.iter().flat_map(|t| t.clone()).collect();
        let f = phi.first()?.len();
        if frames.len() < 30 || f < 1 {
            return None;
        }
        // the features with the constant (the last) replaced by the take's indicator
        let mut wide = vec![Vec::new(); phi.len()];
        for (t, range) in takes.iter().enumerate() {
            for k in range.clone() {
                let x = &phi[k];
                wide[k] = x[..f - 1]
                    .iter()
                    .copied()
                    .chain((0..takes.len()).map(|c| if c == t { 1.0 } else { 0.0 }))
                    .collect();
            }
        }
        let folds: Vec<(Vec<usize>, Vec<usize>)> = (0..takes.len())
            .map(|out| {
                let fit = takes.iter().enumerate().filter(|(t, _)| *t != out).flat_map(|(_, r)| r.clone()).collect();
                (fit, takes[out].clone().collect())
            })
            .collect();
        let (ridge, b) = learn_judged(nodes, residuals, &wide, &frames, &folds)?;
        // per row: the slopes, then a constant of 0 in place of the takes' offsets
        let fw = f - 1 + takes.len();
        let b = b.chunks(fw).flat_map(|row| row[..f - 1].iter().copied().chain([0.0])).collect();
        Some(Field { features: f, ridge, nodes: nodes.to_vec(), b })
    }

    /// The field spread to other epidermal nodes of `model`: each feature's displacement, known at this
    /// field's nodes, carried over the rest surface by a thin-plate spline.
    pub fn spread(&self, model: &Model, to: &[u32]) -> Result<Field> {
        let f = self.features;
        let src: Vec<DVec3> = self.nodes.iter().map(|&v| model.rest[v as usize]).collect();
        let mut b = vec![0.0; 3 * to.len() * f];
        for c in 0..f {
            let dst: Vec<DVec3> = (0..self.nodes.len())
                .map(|i| {
                    let mut x = vec![0.0; f];
                    x[c] = 1.0;
                    src[i] + self.at(i, &x)
                })
                .collect();
            let tps = Tps::fit(&src, &dst, SPREAD_SMOOTHING_M)?;
            for (i, &v) in to.iter().enumerate() {
                let p = model.rest[v as usize];
                let d = tps.apply(p) - p;
                for (k, dv) in d.to_array().into_iter().enumerate() {
                    b[(3 * i + k) * f + c] = dv;
                }
            }
        }
        Ok(Field { features: f, ridge: self.ridge, nodes: to.to_vec(), b })
    }

    /// The field at `nodes` (zero where it has none): what an inversion of those nodes adds.
    pub fn restrict(&self, nodes: &[u32]) -> Field {
        let f = self.features;
        let mut b = vec![0.0; 3 * nodes.len() * f];
        for (i, v) in nodes.iter().enumerate() {
            if let Some(j) = self.nodes.iter().position(|n| n == v) {
                b[3 * i * f..3 * (i + 1) * f].copy_from_slice(&self.b[3 * j * f..3 * (j + 1) * f]);
            }
        }
        Field { features: f, ridge: self.ridge, nodes: nodes.to_vec(), b }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_residual_linear_in_the_commands_is_learned_and_predicted_on_unseen_frames() {
        let frames = 500;
        let phi: Vec<Vec<f64>> = (0..frames)
            .map(|k| {
                features(
                    &[(k as f64 * 0.05).sin().abs(), (k as f64 * 0.021).cos().abs()],
                    JawPose::from(0.01 * (k % 7) as f64),
                )
            })
            .collect();
        let truth = |x: &[f64]| {
            vec![DVec3::new(0.002 * x[0], -0.001 * x[1], 0.0005 * x[2]), DVec3::new(0.0, 0.001 * x[0] * 0.5, 0.0)]
        };
        let residuals: Vec<Vec<DVec3>> = phi.iter().map(|x| truth(x)).collect();
        let c = Field::learn(&[3, 9], &residuals, &phi, 0..400).unwrap();
        for k in 400..frames {
            for j in 0..2 {
                assert!((c.at(j, &phi[k]) - residuals[k][j]).length() < 1e-5, "frame {k} marker {j}");
            }
        }
        let r = c.restrict(&[9, 4]);
        assert_eq!(r.at(0, &phi[5]), c.at(1, &phi[5]));
        assert_eq!(r.at(1, &phi[5]), DVec3::ZERO);
    }

    #[test]
    fn across_takes_each_take_keeps_its_own_offset_and_the_field_keeps_the_response() {
        // two takes of one talker: the same response, 3 mm along x per unit of the command, each with an
        // offset of its own along y (+2 / −2 mm: its preparation's) and its own range of the command
        let (n, slope) = (200, 0.003);
        let mut phi = Vec::new();
        let mut residuals = Vec::new();
        for (lo, offset) in [(0.0, 0.002), (0.5, -0.002)] {
            for k in 0..n {
                let u = lo + 0.25 * ((k as f64 * 0.07).sin() + 1.0);
                phi.push(vec![u, 1.0]);
                residuals.push(vec![DVec3::new(slope * u, offset, 0.0)]);
            }
        }
        let c = Field::learn_across(&[7], &residuals, &phi, &[0..n, n..2 * n]).unwrap();
        let response = |c: &Field| c.at(0, &[1.0, 1.0]) - c.at(0, &[0.0, 1.0]);
        // the response, and no offset: a take the profile was not fitted on gets the response alone
        let r = response(&c);
        assert!((r.x - slope).abs() < 0.02 * slope && r.y.abs() < 0.01 * slope, "response {r}");
        assert_eq!(c.at(0, &[0.0, 1.0]), DVec3::ZERO);
        // one offset shared by both takes (their frames pooled as one) turns the offsets' difference
        // into a response along y of −8 mm per unit
        let pooled = response(&Field::learn(&[7], &residuals, &phi, 0..2 * n).unwrap());
        assert!(pooled.y < -0.5 * slope, "pooled response {pooled}");
        // one take: as `learn`
        assert_eq!(Field::learn_across(&[7], &residuals, &phi, &[0..n]), Field::learn(&[7], &residuals, &phi, 0..n));
    }
}
