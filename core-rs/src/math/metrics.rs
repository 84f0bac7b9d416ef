//! The paper's statistics (PM eqs. 5–7, Tables I–III): 3-D centroid, 3-D SD, 3-D correlation, per-frame
//! RMS, the Table III distribution summary and Pearson correlations.

use glam::DVec3;
use serde::Serialize;

/// Eq. (5): the centroid of a 3-D trajectory.
pub fn centroid(v: &[DVec3]) -> DVec3 {
    v.iter().copied().sum::<DVec3>() / v.len() as f64
}

/// Eq. (6): σ_v = √(Σ|v_i − μ_v|² / (n − 1)).
pub fn sd3(v: &[DVec3]) -> f64 {
    let mu = centroid(v);
    (v.iter().map(|p| (*p - mu).length_squared()).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
}

/// Eq. (7) with one normalisation throughout: ρ = ((1/(n−1)) Σ (v_i − μ_v)·(w_i − μ_w)) / (σ_v σ_w),
/// σ from eq. (6). ρ(v, v) = 1 and ρ(v, point reflection of v) = −1, as the paper says of eq. (7).
/// Printed literally (numerator (1/n) Σ v_i·w_i − μ_v·μ_w with σ over n − 1) the same quantity comes out
/// (n−1)/n times smaller, so a perfect match would read 0.972 for the paper's 36 samples:
/// [`corr3_as_printed`] keeps that form for comparison. The tables use this one.
pub fn corr3(v: &[DVec3], w: &[DVec3]) -> f64 {
    corr3_as_printed(v, w) * v.len() as f64 / (v.len() as f64 - 1.0)
}

/// Eq. (7) exactly as printed (see [`corr3`]).
pub fn corr3_as_printed(v: &[DVec3], w: &[DVec3]) -> f64 {
    let n = v.len() as f64;
    let dot = v.iter().zip(w).map(|(a, b)| a.dot(*b)).sum::<f64>() / n;
    (dot - centroid(v).dot(centroid(w))) / (sd3(v) * sd3(w))
}

/// Eq. (7) for measured trajectories: computed on centred points (no cancellation however far the
/// points sit from the origin), `None` when either trajectory has (numerically) no variance — a marker
/// that does not move has no correlation, not a huge one — or when fewer than 3 points, and clamped to
/// [−1, 1] against rounding.
pub fn corr3_checked(v: &[DVec3], w: &[DVec3]) -> Option<f64> {
    let n = v.len();
    if n < 3 || w.len() != n {
        return None;
    }
    let (mv, mw) = (centroid(v), centroid(w));
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (a, b) in v.iter().zip(w) {
        let (a, b) = (*a - mv, *b - mw);
        sab += a.dot(b);
        saa += a.length_squared();
        sbb += b.length_squared();
    }
    // a spread below 1e-9 of the points' magnitude is rounding, not motion
    let scale = |m: DVec3| 1e-9 * (1.0 + m.abs().max_element());
    let (sv, sw) = ((saa / (n as f64 - 1.0)).sqrt(), (sbb / (n as f64 - 1.0)).sqrt());
    if !(sv > scale(mv) && sw > scale(mw)) {
        return None;
    }
    let r = sab / (saa * sbb).sqrt();
    r.is_finite().then(|| r.clamp(-1.0, 1.0))
}

/// Pearson r of two scalar series.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

/// RMS distance between `a[i]` and `b[i]` over the pairs where `a[i]` is present (finite), in the
/// points' units; `None` when none is. The one per-frame / per-marker RMS of the crate.
pub fn rms_between(a: &[DVec3], b: &[DVec3]) -> Option<f64> {
    let (mut sq, mut n) = (0.0, 0usize);
    for (p, q) in a.iter().zip(b) {
        if p.is_finite() {
            sq += p.distance_squared(*q);
            n += 1;
        }
    }
    if n == 0 {
        None
    } else {
        Some((sq / n as f64).sqrt())
    }
}

/// Table III: distribution of the per-frame RMS error (mm) and the movement amplitude (mm).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RmsSummary {
    /// Smallest per-frame RMS.
    pub min: f64,
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// Largest.
    pub max: f64,
    /// Movement amplitude: 2 × RMS over tracked nodes of their 3-D SD (eq. 6).
    pub movement: f64,
}

/// Quantile by linear interpolation between order statistics (type 7, as R and numpy default).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (h - lo as f64)
}

/// Table III summary from per-frame RMS values (mm) and the tracked nodes' trajectories (mm).
pub fn rms_summary(rms_mm: &[f64], tracked_mm: &[Vec<DVec3>]) -> RmsSummary {
    rms_summary_of_sds(rms_mm, tracked_mm.iter().map(|t| sd3(t)))
}

/// [`rms_summary`] from each tracked marker's [`sd3`], for a caller that builds one marker's series at a
/// time (a long recording's every series at once is ~0.4 KB a frame).
pub fn rms_summary_of_sds(rms_mm: &[f64], sds: impl Iterator<Item = f64>) -> RmsSummary {
    let mut s = rms_mm.to_vec();
    s.sort_by(f64::total_cmp);
    let sds: Vec<f64> = sds.collect();
    let movement = 2.0 * (sds.iter().map(|x| x * x).sum::<f64>() / sds.len() as f64).sqrt();
    RmsSummary {
        min: s[0],
        q1: quantile(&s, 0.25),
        median: quantile(&s, 0.5),
        q3: quantile(&s, 0.75),
        max: s[s.len() - 1],
        movement,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checked_correlation_is_none_without_motion_and_stays_in_range() {
        let still = vec![DVec3::new(100.0, -50.0, 20.0); 40];
        let moving: Vec<DVec3> = (0..40).map(|k| DVec3::new(k as f64, (k as f64 * 0.3).sin(), 0.0)).collect();
        assert_eq!(corr3_checked(&still, &moving), None, "a marker that does not move has no ρ");
        assert_eq!(corr3_checked(&moving[..2], &moving[..2]), None);
        // far from the origin, a 1 µm motion: the printed form cancels, the checked one does not
        let far: Vec<DVec3> = moving.iter().map(|p| *p * 1e-3 + DVec3::splat(1e6)).collect();
        let r = corr3_checked(&far, &moving).unwrap();
        assert!((r - 1.0).abs() < 1e-6, "{r}");
        let flipped: Vec<DVec3> = moving.iter().map(|p| -*p).collect();
        assert_eq!(corr3_checked(&moving, &flipped), Some(-1.0));
        for s in 0..50u64 {
            let a: Vec<DVec3> =
                (0..20).map(|k| DVec3::new(((k * 7 + s) % 13) as f64, ((k * 3 + s) % 5) as f64, 1e3)).collect();
            let b: Vec<DVec3> =
                (0..20).map(|k| DVec3::new(((k * 11 + s) % 17) as f64, 0.5, ((k + s) % 3) as f64)).collect();
            let r = corr3_checked(&a, &b).unwrap();
            assert!((-1.0..=1.0).contains(&r), "{r}");
            assert!((r - corr3(&a, &b)).abs() < 1e-9, "the checked ρ is eq. (7)");
        }
    }

    fn traj() -> Vec<DVec3> {
        (0..20).map(|k| DVec3::new((k as f64 * 0.3).sin(), (k as f64 * 0.17).cos() * 2.0, k as f64 * 0.05)).collect()
    }

    #[test]
    fn correlation_with_itself_and_its_point_reflection() {
        let v = traj();
        let mu = centroid(&v);
        let refl: Vec<DVec3> = v.iter().map(|p| mu * 2.0 - *p).collect();
        assert!((corr3(&v, &v) - 1.0).abs() < 1e-12);
        assert!((corr3(&v, &refl) + 1.0).abs() < 1e-12);
        // as printed, eq. (7) gives (n-1)/n for identical trajectories
        assert!((corr3_as_printed(&v, &v) - 19.0 / 20.0).abs() < 1e-12);
    }

    #[test]
    fn table3_summary_on_a_known_set() {
        let rms = [0.1, 0.4, 0.2, 0.3, 0.5];
        let t = vec![vec![DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0)], vec![DVec3::ZERO, DVec3::new(0.0, 4.0, 0.0)]];
        let s = rms_summary(&rms, &t);
        assert_eq!((s.min, s.q1, s.median, s.q3, s.max), (0.1, 0.2, 0.3, 0.4, 0.5));
        // sd3 of the two trajectories: √2 and √8; movement = 2 √((2 + 8)/2) = 2√5
        assert!((s.movement - 2.0 * 5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn pearson_of_linear_series() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert!((pearson(&a, &[2.0, 4.0, 6.0, 8.0]) - 1.0).abs() < 1e-12);
        assert!((pearson(&a, &[-1.0, -2.0, -3.0, -4.0]) + 1.0).abs() < 1e-12);
    }
}
