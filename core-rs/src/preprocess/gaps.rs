//! Gaps: runs of missing frames per marker, reported and optionally filled by cubic Hermite
//! interpolation.

use super::{present, pt, set};
use crate::io::Trajectory;
use serde::Serialize;

/// One gap: a marker missing for `length` frames from `first`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gap {
    /// Marker name.
    pub marker: String,
    /// First missing frame (0-based, file frames).
    pub first: usize,
    /// Number of frames missing.
    pub length: usize,
    /// Whether it was filled.
    pub filled: bool,
}

/// Gaps of every marker: runs of missing frames.
pub fn find_gaps(t: &Trajectory) -> Vec<Gap> {
    let (m, n) = (t.markers(), t.frames());
    let mut out = Vec::new();
    for k in 0..m {
        let mut f = 0;
        while f < n {
            if !present(pt(&t.data, m, f, k)) {
                let s = f;
                while f < n && !present(pt(&t.data, m, f, k)) {
                    f += 1;
                }
                out.push(Gap { marker: t.names[k].clone(), first: s, length: f - s, filled: false });
            } else {
                f += 1;
            }
        }
    }
    out
}

/// Fills interior gaps of up to `max_len` frames by cubic Hermite interpolation from the two frames on
/// each side (linear when only one is present). Returns how many gaps were filled; marks them in `gaps`.
pub fn fill_gaps(t: &mut Trajectory, gaps: &mut [Gap], max_len: usize) -> usize {
    let (m, n) = (t.markers(), t.frames());
    let mut filled = 0;
    for g in gaps.iter_mut() {
        if g.length > max_len || g.first == 0 || g.first + g.length >= n {
            continue;
        }
        let Some(k) = t.names.iter().position(|x| *x == g.marker) else { continue };
        let (a, b) = (g.first - 1, g.first + g.length);
        let pa = pt(&t.data, m, a, k);
        let pb = pt(&t.data, m, b, k);
        let span = (b - a) as f64;
        let va =
            if a >= 1 && present(pt(&t.data, m, a - 1, k)) { pa - pt(&t.data, m, a - 1, k) } else { (pb - pa) / span };
        let vb = if b + 1 < n && present(pt(&t.data, m, b + 1, k)) {
            pt(&t.data, m, b + 1, k) - pb
        } else {
            (pb - pa) / span
        };
        for f in g.first..b {
            let s = (f - a) as f64 / span;
            // s³ as products (powi may be expanded differently per target)
            let s3 = s * s * s;
            let (h00, h10, h01, h11) =
                (2.0 * s3 - 3.0 * s * s + 1.0, s3 - 2.0 * s * s + s, -2.0 * s3 + 3.0 * s * s, s3 - s * s);
            let p = pa * h00 + va * span * h10 + pb * h01 + vb * span * h11;
            set(&mut t.data, m, f, k, p);
        }
        g.filled = true;
        filled += 1;
    }
    filled
}

/// A tracking glitch: marker `marker` at frame `frame` jumped away and back.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Glitch {
    /// Marker name.
    pub marker: String,
    /// Frame (0-based, of the trajectory given).
    pub frame: usize,
    /// How far it jumped (mm).
    pub jump_mm: f64,
}

/// Masks single-frame jumps as missing: a sample more than `threshold` (the trajectory's units) from
/// both neighbours, while the neighbours are within `threshold` of each other (a face cannot move there
/// and back in two frames; a marker swap or a reflection can). The first and last frames count when the
/// jump is from the one neighbour they have and that neighbour agrees with the next. Returns what was
/// masked; `to_mm` converts the trajectory's units to mm for the report.
pub fn mask_glitches(t: &mut Trajectory, threshold: f64, to_mm: f64) -> Vec<Glitch> {
    let (m, n) = (t.markers(), t.frames());
    let mut out = Vec::new();
    if n < 3 {
        return out;
    }
    for k in 0..m {
        for f in 0..n {
            let p = pt(&t.data, m, f, k);
            if !present(p) {
                continue;
            }
            // the two samples that should agree with each other and not with p
            let (a, b) = match f {
                0 => (pt(&t.data, m, 1, k), pt(&t.data, m, 2, k)),
                _ if f == n - 1 => (pt(&t.data, m, n - 2, k), pt(&t.data, m, n - 3, k)),
                _ => (pt(&t.data, m, f - 1, k), pt(&t.data, m, f + 1, k)),
            };
            if !(present(a) && present(b)) {
                continue;
            }
            let jump = p.distance(a).min(if f == 0 || f == n - 1 { f64::INFINITY } else { p.distance(b) });
            if jump > threshold && a.distance(b) < threshold {
                out.push(Glitch { marker: t.names[k].clone(), frame: f, jump_mm: jump * to_mm });
                set(&mut t.data, m, f, k, glam::DVec3::NAN);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Units;

    fn line(frames: usize, at: &[(usize, f64)]) -> Trajectory {
        // one marker moving 1 mm a frame along x, with jumps added in y
        let mut data: Vec<f64> = (0..frames).flat_map(|f| [f as f64, 0.0, 0.0]).collect();
        for &(f, dy) in at {
            data[3 * f + 1] += dy;
        }
        Trajectory {
            names: vec!["M".into()],
            rate_hz: 100.0,
            units: Units::Mm,
            data,
            warnings: vec![],
            not_markers: vec![],
        }
    }

    #[test]
    fn one_frame_jumps_are_masked_and_real_motion_is_not() {
        let mut t = line(10, &[(4, 30.0), (0, -25.0)]);
        let g = mask_glitches(&mut t, 20.0, 1.0);
        assert_eq!(g.iter().map(|g| g.frame).collect::<Vec<_>>(), vec![0, 4], "{g:?}");
        assert!(t.data[12].is_nan() && t.data[0].is_nan());
        assert!(g.iter().all(|g| g.jump_mm > 20.0));
        // a step that stays (the marker moved for good) and fast but steady motion are kept
        let mut step = line(10, &[]);
        for f in 5..10 {
            step.data[3 * f + 1] += 30.0;
        }
        assert!(mask_glitches(&mut step, 20.0, 1.0).is_empty());
        let mut fast =
            Trajectory { data: (0..10).flat_map(|f| [25.0 * f as f64, 0.0, 0.0]).collect(), ..line(10, &[]) };
        assert!(mask_glitches(&mut fast, 20.0, 1.0).is_empty(), "25 mm a frame, steadily, is motion");
    }

    #[test]
    fn gaps_are_found_and_interior_ones_filled() {
        let mut t = line(12, &[]);
        for f in [3, 4, 10, 11] {
            t.data[3 * f..3 * f + 3].fill(f64::NAN);
        }
        let mut g = find_gaps(&t);
        assert_eq!(g.iter().map(|g| (g.first, g.length)).collect::<Vec<_>>(), vec![(3, 2), (10, 2)]);
        assert_eq!(fill_gaps(&mut t, &mut g, 5), 1, "a gap at the end cannot be filled");
        assert!((t.data[9] - 3.0).abs() < 1e-9 && (t.data[12] - 4.0).abs() < 1e-9, "a straight line is filled exactly");
        assert!(t.data[30].is_nan());
    }
}
