//! The data-only floor a fit is judged against: a linear model of the same size learned from the
//! talker's own motion. PCA of the tracked markers' positions (talker mm) on the training part gives `k`
//! basis motions; each frame's `k` coefficients are fitted by least squares to its tracked markers —
//! the best any per-frame fit with `k` free numbers can do if the motion is linear in them. The held-out
//! markers are predicted from the same coefficients by a linear map learned on the training part.

use crate::math::linalg::{dense_cholesky_solve, symmetric_eigen};
use glam::DVec3;
use serde::Serialize;
use std::ops::Range;

/// The floor's figures on one part of a take (mm, talker's; per-frame RMS over markers, median
/// over frames as in Table III).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FloorPart {
    /// RMS median of the tracked markers' fit.
    pub rms_median_mm: f64,
    /// RMS median of the held-out markers' prediction (None without held-out markers).
    pub held_out_rms_mm: Option<f64>,
}

/// A PCA model of `k` components learned on a training part.
#[derive(Debug, Clone)]
pub struct PcaFloor {
    /// Components kept (≤ the requested k: no more than the data's rank allows).
    pub k: usize,
    dims: usize,
    mean: Vec<f64>,
    /// `dims` × `k`, row-major.
    basis: Vec<f64>,
    held_mean: Vec<f64>,
    /// held dims × `k`, row-major: the held-out markers' displacement per coefficient.
    held_map: Vec<f64>,
}

fn flat(points: &[DVec3]) -> Vec<f64> {
    points.iter().flat_map(|p| p.to_array()).collect()
}

fn complete(points: &[DVec3]) -> bool {
    points.iter().all(|p| p.is_finite())
}

/// Least squares `min |A x - b|²` through the normal equations (`a` rows × `k`, row-major) with a
/// relative ridge of 1e-10 so that a rank-deficient system still has its minimum-norm-like answer.
fn least_squares(a: &[f64], rows: usize, k: usize, b: &[f64]) -> Option<Vec<f64>> {
    let mut ata = vec![0.0; k * k];
    let mut atb = vec![0.0; k];
    for r in 0..rows {
        let row = &a[r * k..(r + 1) * k];
        for i in 0..k {
            atb[i] += row[i] * b[r];
            for j in 0..=i {
                ata[i * k + j] += row[i] * row[j];
            }
        }
    }
    let trace: f64 = (0..k).map(|i| ata[i * k + i]).sum();
    for i in 0..k {
        ata[i * k + i] += 1e-10 * trace / k as f64 + 1e-300;
    }
    dense_cholesky_solve(&mut ata, k, &mut atb).then_some(atb)
}

impl PcaFloor {
    /// Learns `k` components from the training frames of `tracked` (frames × markers, mm; frames with a
    /// missing tracked marker are skipped) and the map to `held` (frames × held-out markers). None when
    /// fewer than 3 complete training frames remain.
    pub fn learn(tracked: &[Vec<DVec3>], held: &[Vec<DVec3>], train: Range<usize>, k: usize) -> Option<PcaFloor> {
        let rows: Vec<Vec<f64>> = train.clone().filter(|&f| complete(&tracked[f])).map(|f| flat(&tracked[f])).collect();
        let dims = rows.first()?.len();
        if rows.len() < 3 || dims == 0 {
            return None;
        }
        let n = rows.len() as f64;
        let mean: Vec<f64> = (0..dims).map(|d| rows.iter().map(|r| r[d]).sum::<f64>() / n).collect();
        let mut cov = vec![0.0; dims * dims];
        for r in &rows {
            for i in 0..dims {
                let di = r[i] - mean[i];
                for j in 0..=i {
                    cov[i * dims + j] += di * (r[j] - mean[j]);
                }
            }
        }
        for i in 0..dims {
            for j in 0..i {
                cov[j * dims + i] = cov[i * dims + j];
            }
        }
        let (values, vectors) = symmetric_eigen(&mut cov, dims);
        let top = values.first().copied().unwrap_or(0.0);
        let k = values.iter().take(k.min(rows.len() - 1)).filter(|&&v| v > 1e-12 * top && v > 0.0).count();
        let vectors = &vectors;
        let basis: Vec<f64> = (0..dims).flat_map(|d| (0..k).map(move |c| vectors[d * dims + c])).collect();
        let mut floor = PcaFloor { k, dims, mean, basis, held_mean: Vec::new(), held_map: Vec::new() };
        floor.learn_held_map(tracked, held, train);
        Some(floor)
    }

    /// The held-out markers' mean and their linear map from the coefficients, on the training frames
    /// where every tracked and held-out marker is present.
    fn learn_held_map(&mut self, tracked: &[Vec<DVec3>], held: &[Vec<DVec3>], train: Range<usize>) {
        let frames: Vec<usize> = train
            .filter(|&f| held.get(f).is_some_and(|h| !h.is_empty() && complete(h)) && complete(&tracked[f]))
            .collect();
        if frames.len() < self.k + 2 {
            return;
        }
        let hd = held[frames[0]].len() * 3;
        let coef: Vec<Vec<f64>> = frames.iter().map(|&f| self.project(&flat(&tracked[f]))).collect();
        let h: Vec<Vec<f64>> = frames.iter().map(|&f| flat(&held[f])).collect();
        let n = frames.len() as f64;
        let hm: Vec<f64> = (0..hd).map(|d| h.iter().map(|r| r[d]).sum::<f64>() / n).collect();
        let a: Vec<f64> = coef.iter().flatten().copied().collect();
        let mut map = vec![0.0; hd * self.k];
        for d in 0..hd {
            let b: Vec<f64> = h.iter().map(|r| r[d] - hm[d]).collect();
            if let Some(x) = least_squares(&a, frames.len(), self.k, &b) {
                map[d * self.k..(d + 1) * self.k].copy_from_slice(&x);
            }
        }
        self.held_mean = hm;
        self.held_map = map;
    }

    /// The coefficients of a complete frame (orthogonal projection onto the basis).
    fn project(&self, x: &[f64]) -> Vec<f64> {
        (0..self.k).map(|c| (0..self.dims).map(|d| self.basis[d * self.k + c] * (x[d] - self.mean[d])).sum()).collect()
    }

    /// The coefficients fitted to the present markers of a frame (None when too few are present).
    fn fit(&self, points: &[DVec3]) -> Option<Vec<f64>> {
        let x = flat(points);
        let present: Vec<usize> = (0..self.dims).filter(|&d| x[d].is_finite()).collect();
        if present.len() < self.k.max(1) {
            return None;
        }
        let a: Vec<f64> = present
            .iter()
            .flat_map(|&d| (0..self.k).map(move |c| (d, c)))
            .map(|(d, c)| self.basis[d * self.k + c])
            .collect();
        let b: Vec<f64> = present.iter().map(|&d| x[d] - self.mean[d]).collect();
        if self.k == 0 {
            return Some(Vec::new());
        }
        least_squares(&a, present.len(), self.k, &b)
    }

    /// The fitted frame's points (mm).
    fn reconstruct(&self, c: &[f64]) -> Vec<DVec3> {
        let x: Vec<f64> = (0..self.dims)
            .map(|d| self.mean[d] + (0..self.k).map(|j| self.basis[d * self.k + j] * c[j]).sum::<f64>())
            .collect();
        x.chunks(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect()
    }

    /// The held-out markers predicted from coefficients (mm).
    fn predict_held(&self, c: &[f64]) -> Vec<DVec3> {
        let hd = self.held_mean.len();
        let x: Vec<f64> = (0..hd)
            .map(|d| self.held_mean[d] + (0..self.k).map(|j| self.held_map[d * self.k + j] * c[j]).sum::<f64>())
            .collect();
        x.chunks(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect()
    }

    /// The floor's figures on `part`: each frame's coefficients fitted to its tracked markers, the
    /// per-frame RMS of the tracked fit and of the held-out prediction, medians over frames.
    pub fn judge(&self, tracked: &[Vec<DVec3>], held: &[Vec<DVec3>], part: Range<usize>) -> Option<FloorPart> {
        let (mut fit_rms, mut held_rms) = (Vec::new(), Vec::new());
        for f in part {
            let Some(c) = self.fit(&tracked[f]) else { continue };
            fit_rms.extend(frame_rms(&tracked[f], &self.reconstruct(&c)));
            if !self.held_mean.is_empty() {
                held_rms.extend(frame_rms(&held[f], &self.predict_held(&c)));
            }
        }
        Some(FloorPart { rms_median_mm: median(&mut fit_rms)?, held_out_rms_mm: median(&mut held_rms) })
    }
}

/// RMS over the present points of one frame (None when none is present).
pub fn frame_rms(data: &[DVec3], fit: &[DVec3]) -> Option<f64> {
    let d: Vec<f64> =
        data.iter().zip(fit).filter(|(p, _)| p.is_finite()).map(|(p, q)| p.distance_squared(*q)).collect();
    (!d.is_empty()).then(|| (d.iter().sum::<f64>() / d.len() as f64).sqrt())
}

/// The median of the finite values (None when there is none).
pub fn median(v: &mut Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(crate::math::metrics::quantile(v, 0.5))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Markers driven by two hidden sources plus a third that only the test part has: with k = 2 the
    /// floor fits the training part exactly and misses the test part by the third source's share.
    #[test]
    fn a_two_source_motion_is_fitted_exactly_with_two_components() {
        let frames = 200;
        let src = |f: usize| ((f as f64 * 0.11).sin(), (f as f64 * 0.037).cos());
        let make = |f: usize, extra: f64| -> Vec<DVec3> {
            let (a, b) = src(f);
            (0..6)
                .map(|m| {
                    let m = m as f64;
                    DVec3::new(10.0 * m + a * (1.0 + m), 5.0 + b * (2.0 - 0.3 * m), a * b * 0.0 + extra * m)
                })
                .collect()
        };
        let tracked: Vec<Vec<DVec3>> =
            (0..frames).map(|f| make(f, if f >= 150 { 0.5 * (f as f64 * 0.3).sin() } else { 0.0 })).collect();
        let held: Vec<Vec<DVec3>> = (0..frames).map(|f| vec![DVec3::new(src(f).0 * 3.0, src(f).1, 1.0)]).collect();
        let floor = PcaFloor::learn(&tracked, &held, 0..120, 2).unwrap();
        assert_eq!(floor.k, 2);
        let train = floor.judge(&tracked, &held, 0..120).unwrap();
        assert!(train.rms_median_mm < 1e-9, "{train:?}");
        assert!(train.held_out_rms_mm.unwrap() < 1e-9, "{train:?}");
        let test = floor.judge(&tracked, &held, 150..200).unwrap();
        assert!(test.rms_median_mm > 0.05, "the unseen source is not in the basis: {test:?}");
        // a missing marker in a test frame: the coefficients come from the others
        let mut gappy = tracked.clone();
        gappy[130][2] = DVec3::NAN;
        let g = floor.judge(&gappy, &held, 130..131).unwrap();
        assert!(g.rms_median_mm < 1e-9, "{g:?}");
    }
}
