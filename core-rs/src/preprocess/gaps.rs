//! Gaps: runs of missing frames per marker, reported and optionally filled by cubic Hermite
//! interpolation.

use super::{present, pt, set};
use crate::io::Trajectory;
use glam::DVec3;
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

/// The half-width (frames) of the running median [`mask_spikes`] compares each sample with: about
/// 30 ms, at least 2 frames (a spike of up to 2 frames at 60 Hz, 3 at 100 Hz, is outvoted in it).
fn spike_half_width(rate_hz: f64) -> usize {
    ((0.03 * rate_hz).round() as usize).max(2)
}

/// The per-coordinate median of marker `k`'s present samples in frames `range` (NaN with fewer than
/// `need`).
fn running_median(t: &Trajectory, k: usize, range: std::ops::Range<usize>, need: usize, buf: &mut Vec<f64>) -> DVec3 {
    let m = t.markers();
    let mut c = [0.0; 3];
    for (axis, v) in c.iter_mut().enumerate() {
        buf.clear();
        buf.extend(range.clone().map(|f| t.data[(f * m + k) * 3 + axis]).filter(|x| x.is_finite()));
        if buf.len() < need {
            return DVec3::NAN;
        }
        let mid = buf.len() / 2;
        buf.select_nth_unstable_by(mid, f64::total_cmp);
        *v = buf[mid];
    }
    DVec3::from_array(c)
}

/// Masks short tracking spikes as missing: a sample farther than `floor` (the trajectory's units)
/// plus 10 × the marker's median deviation from the per-coordinate running median of its ±30 ms
/// ([`spike_half_width`]) — a marker that leaves its path for a frame or two and comes back (a
/// reflection, a swap with a neighbour); the first and last `h` frames are left to [`mask_glitches`]. A step that stays, steady fast motion and a turn are kept
/// (the median follows them: the four AnimFace takes' largest deviation is 2.5 mm, an eyelid's blink).
/// Returns what was masked, `to_mm` converting the units for the report.
pub fn mask_spikes(t: &mut Trajectory, floor: f64, to_mm: f64) -> Vec<Glitch> {
    let (m, n) = (t.markers(), t.frames());
    let h = spike_half_width(t.rate_hz);
    let mut out = Vec::new();
    let mut buf = Vec::with_capacity(2 * h + 1);
    for k in 0..m {
        // frames with their whole window (at an end, a one-sided median would lag steady motion)
        let dev: Vec<f64> = (0..n)
            .map(|f| {
                let p = pt(&t.data, m, f, k);
                if f < h || f + h >= n {
                    return f64::NAN;
                }
                let med = running_median(t, k, f - h..f + h + 1, h + 1, &mut buf);
                if present(p) && present(med) {
                    p.distance(med)
                } else {
                    f64::NAN
                }
            })
            .collect();
        let mut finite: Vec<f64> = dev.iter().copied().filter(|d| d.is_finite()).collect();
        if finite.is_empty() {
            continue;
        }
        let mid = finite.len() / 2;
        finite.select_nth_unstable_by(mid, f64::total_cmp);
        let threshold = floor + 10.0 * finite[mid];
        for (f, d) in dev.iter().enumerate() {
            if *d > threshold {
                out.push(Glitch { marker: t.names[k].clone(), frame: f, jump_mm: d * to_mm });
                set(&mut t.data, m, f, k, DVec3::NAN);
            }
        }
    }
    out.sort_by_key(|g| g.frame);
    out
}

/// The warning for samples masked as missing (`what` they were): how many, and the first eight with
/// their file frames (`first` is the first frame kept).
pub(crate) fn warn_masked(warnings: &mut Vec<String>, masked: &[Glitch], first: usize, what: &str) {
    if masked.is_empty() {
        return;
    }
    let list: Vec<String> = masked
        .iter()
        .take(8)
        .map(|g| format!("{} at frame {} ({:.0} mm)", g.marker, g.frame + first, g.jump_mm))
        .collect();
    let more = if masked.len() > 8 { ", …" } else { "" };
    warnings.push(format!("{} {what} masked as missing: {}{more}", masked.len(), list.join(", ")));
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
    fn short_spikes_are_masked_and_steps_turns_and_fast_motion_are_not() {
        // 1 mm a frame along x; two-frame spikes of 8 mm at frames 20–21 and of 12 mm at 40–41 (100 Hz)
        let mut t = line(60, &[(20, 8.0), (21, 8.0), (40, -12.0), (41, -12.0)]);
        let g = mask_spikes(&mut t, 6.0, 1.0);
        assert_eq!(g.iter().map(|g| g.frame).collect::<Vec<_>>(), vec![20, 21, 40, 41], "{g:?}");
        assert!(t.data[3 * 20].is_nan() && t.data[3 * 41].is_nan() && t.data[3 * 39].is_finite());
        // a 4-mm spike is under the floor; a step of 30 mm that stays, a V-turn at 2 mm a frame (200 mm/s
        // at 100 Hz, a fast jaw's reversal) and 25 mm a frame of steady motion are motion
        let mut small = line(60, &[(30, 4.0)]);
        assert!(mask_spikes(&mut small, 6.0, 1.0).is_empty());
        let mut step = line(60, &[]);
        (30..60).for_each(|f| step.data[3 * f + 1] += 30.0);
        assert!(mask_spikes(&mut step, 6.0, 1.0).is_empty());
        let v: Vec<f64> = (0..60).flat_map(|f: i32| [0.0, 2.0 * (30 - (f - 30).abs()) as f64, 0.0]).collect();
        assert!(mask_spikes(&mut Trajectory { data: v, ..line(60, &[]) }, 6.0, 1.0).is_empty());
        let fast: Vec<f64> = (0..60).flat_map(|f| [25.0 * f as f64, 0.0, 0.0]).collect();
        assert!(mask_spikes(&mut Trajectory { data: fast, ..line(60, &[]) }, 6.0, 1.0).is_empty());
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
