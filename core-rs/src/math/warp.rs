//! A regularised 3-D thin-plate spline: the smooth map that takes landmark points `src` to `dst`,
//! f(p) = A p + b + Σ wᵢ U(|p − srcᵢ|) with the 3-D biharmonic kernel U(r) = −r (the sign that makes
//! the kernel matrix conditionally positive definite, so that adding λ I regularises it), fitted by
//!
//! ```text
//! [ K + λ I   P ] [ w ]   [ dst ]
//! [ Pᵀ        0 ] [ a ] = [  0  ]      K_ij = −|src_i − src_j|,  P_i = [1, src_i]
//! ```
//!
//! λ (metres) trades exactness for smoothness: 0 interpolates the landmarks exactly; larger values let a
//! noisy landmark off. It adapts the default face to a talker (`ModelConfig::adapt`): every node of the
//! three layers, hence every muscle origin and insertion, and the jaw hinge move with it.
//! Hand-written: a dense (N + 4)² solve with partial pivoting for a few dozen landmarks, against a
//! linear-algebra dependency.
//!
//! ```
//! use facedyn_core::math::warp::Tps;
//! use glam::DVec3;
//! let src = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, DVec3::ONE];
//! let dst: Vec<DVec3> = src.iter().map(|p| *p * 1.1 + DVec3::new(0.0, 0.01, 0.0)).collect();
//! let f = Tps::fit(&src, &dst, 0.0).unwrap();
//! assert!((f.apply(DVec3::splat(0.5)) - DVec3::new(0.55, 0.56, 0.55)).length() < 1e-9); // affine: exact
//! ```

use crate::error::{CoreError, Result};
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// A fitted thin-plate spline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tps {
    /// The landmarks it was fitted on (m).
    pub centres: Vec<DVec3>,
    /// Kernel weights, one per landmark.
    pub weights: Vec<DVec3>,
    /// Affine part: f(p) = linear · p + offset + Σ …
    pub linear: DMat3,
    /// Affine offset (m).
    pub offset: DVec3,
}

impl Tps {
    /// Fits the spline taking `src[i]` to `dst[i]` with smoothing `lambda` (m, ≥ 0). Needs at least 4
    /// landmarks not all in one plane.
    pub fn fit(src: &[DVec3], dst: &[DVec3], lambda: f64) -> Result<Tps> {
        let n = src.len();
        if n != dst.len() {
            return Err(CoreError::arg("warp", format!("{n} source points for {} targets", dst.len())));
        }
        if n < 4 {
            return Err(CoreError::arg("warp", format!("{n} landmarks: at least 4 are needed")));
        }
        if !(lambda.is_finite() && lambda >= 0.0) {
            return Err(CoreError::arg("warp.smoothing_m", format!("{lambda}: must be ≥ 0")));
        }
        if let Some(i) = src.iter().chain(dst).position(|p| !p.is_finite()) {
            return Err(CoreError::arg("warp", format!("landmark {} is not finite", i % n)));
        }
        let m = n + 4;
        let mut a = vec![0.0; m * m];
        let mut b = vec![[0.0; 3]; m];
        for i in 0..n {
            for j in 0..n {
                a[i * m + j] = -src[i].distance(src[j]) + if i == j { lambda } else { 0.0 };
            }
            let row = [1.0, src[i].x, src[i].y, src[i].z];
            for (c, v) in row.iter().enumerate() {
                a[i * m + n + c] = *v;
                a[(n + c) * m + i] = *v;
            }
            b[i] = dst[i].to_array();
        }
        let x = solve(&mut a, &mut b, m).ok_or_else(|| {
            CoreError::arg("warp", "the landmarks are degenerate (all in one plane, or two at one place)")
        })?;
        let v = |k: usize| DVec3::from_array(x[k]);
        let (b0, bx, by, bz) = (v(n), v(n + 1), v(n + 2), v(n + 3));
        Ok(Tps {
            centres: src.to_vec(),
            weights: (0..n).map(v).collect(),
            linear: DMat3::from_cols(bx, by, bz),
            offset: b0,
        })
    }

    /// f(p).
    pub fn apply(&self, p: DVec3) -> DVec3 {
        let mut out = self.linear * p + self.offset;
        for (c, w) in self.centres.iter().zip(&self.weights) {
            out -= *w * p.distance(*c);
        }
        out
    }

    /// The Jacobian of f at p (columns ∂f/∂x, ∂f/∂y, ∂f/∂z).
    pub fn jacobian(&self, p: DVec3) -> DMat3 {
        let mut j = self.linear;
        for (c, w) in self.centres.iter().zip(&self.weights) {
            let d = p - *c;
            let r = d.length();
            if r > 1e-12 {
                let g = d / r;
                j -= DMat3::from_cols(*w * g.x, *w * g.y, *w * g.z);
            }
        }
        j
    }
}

/// Solves A x = b (m × m, three right-hand sides) in place by Gaussian elimination with partial
/// pivoting; `None` when singular.
fn solve(a: &mut [f64], b: &mut [[f64; 3]], m: usize) -> Option<Vec<[f64; 3]>> {
    let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs())).max(1e-300);
    for col in 0..m {
        let piv = (col..m).max_by(|&i, &j| a[i * m + col].abs().total_cmp(&a[j * m + col].abs()))?;
        if a[piv * m + col].abs() < 1e-13 * scale {
            return None;
        }
        if piv != col {
            for k in 0..m {
                a.swap(piv * m + k, col * m + k);
            }
            b.swap(piv, col);
        }
        let d = a[col * m + col];
        for i in col + 1..m {
            let f = a[i * m + col] / d;
            if f == 0.0 {
                continue;
            }
            for k in col..m {
                a[i * m + k] -= f * a[col * m + k];
            }
            for c in 0..3 {
                b[i][c] -= f * b[col][c];
            }
        }
    }
    let mut x = vec![[0.0; 3]; m];
    for i in (0..m).rev() {
        for c in 0..3 {
            let mut s = b[i][c];
            for k in i + 1..m {
                s -= a[i * m + k] * x[k][c];
            }
            x[i][c] = s / a[i * m + i];
        }
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> Vec<DVec3> {
        (0..20)
            .map(|k| {
                DVec3::new(((k * 7) % 11) as f64 * 0.01, ((k * 5) % 13) as f64 * 0.01, ((k * 3) % 7) as f64 * 0.005)
            })
            .collect()
    }

    #[test]
    fn it_interpolates_the_landmarks_and_smooths_with_lambda() {
        let src = cloud();
        let bend = |p: DVec3| DVec3::new(p.x * 1.2, p.y + 0.3 * p.x * p.x, p.z + 0.01 * (p.y * 40.0).sin());
        let dst: Vec<DVec3> = src.iter().map(|p| bend(*p)).collect();
        let f = Tps::fit(&src, &dst, 0.0).unwrap();
        for (s, d) in src.iter().zip(&dst) {
            assert!(f.apply(*s).distance(*d) < 1e-10, "a landmark is not interpolated");
        }
        // between the landmarks, close to the smooth map that made them
        let mid = DVec3::new(0.05, 0.06, 0.015);
        assert!(f.apply(mid).distance(bend(mid)) < 2e-3, "{}", f.apply(mid).distance(bend(mid)));
        // with smoothing the landmarks are approximated, not interpolated
        let g = Tps::fit(&src, &dst, 0.01).unwrap();
        let worst = src.iter().zip(&dst).map(|(s, d)| g.apply(*s).distance(*d)).fold(0.0, f64::max);
        assert!(worst > 1e-6 && worst < 5e-3, "{worst}");
    }

    #[test]
    fn the_jacobian_is_the_derivative() {
        let src = cloud();
        let dst: Vec<DVec3> = src.iter().map(|p| *p + DVec3::new(p.y * p.y, 0.02 * p.x, -p.z * p.x * 3.0)).collect();
        let f = Tps::fit(&src, &dst, 1e-3).unwrap();
        let p = DVec3::new(0.031, 0.047, 0.012);
        let j = f.jacobian(p);
        let h = 1e-7;
        for (a, e) in [DVec3::X, DVec3::Y, DVec3::Z].iter().enumerate() {
            let num = (f.apply(p + *e * h) - f.apply(p - *e * h)) / (2.0 * h);
            assert!((num - j.col(a)).length() < 1e-6, "axis {a}: {num} vs {}", j.col(a));
        }
    }

    #[test]
    fn bad_landmarks_are_refused() {
        let flat: Vec<DVec3> = (0..6).map(|k| DVec3::new(k as f64, (k * k) as f64, 0.0)).collect();
        assert!(Tps::fit(&flat, &flat, 0.0).unwrap_err().to_string().contains("degenerate"));
        assert!(Tps::fit(&flat[..3], &flat[..3], 0.0).is_err());
        let mut bad = cloud();
        bad[3].x = f64::NAN;
        assert!(Tps::fit(&bad, &cloud(), 0.0).unwrap_err().to_string().contains("landmark 3"));
        assert!(Tps::fit(&cloud(), &cloud(), -1.0).is_err());
    }
}
