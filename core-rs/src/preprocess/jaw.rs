//! The jaw angle per frame from jaw markers: the signed rotation of each marker about the model's
//! condylar axis from its rest position (registered into the model's frame), averaged over the markers,
//! then clamped to the hinge's range and slew-limited to its speed (with warnings).

use super::register::Similarity;
use super::{present, pt};
use crate::model::Jaw;
use glam::DVec3;

/// Jaw angle (rad) per frame of `data` (`frames` × `m`, m) from the markers `ids` about `hinge` (the
/// model's, or the talker's when the face is adapted); `rest` are the rest positions, `rate_hz` the frame
/// rate. A frame without any jaw marker keeps the previous angle.
#[allow(clippy::too_many_arguments)]
pub fn angles(hinge: &Jaw, data: &[f64], frames: usize, m: usize, ids: &[usize], rest: &[DVec3], sim: &Similarity, rate_hz: f64, warnings: &mut Vec<String>) -> Vec<f64> {
    let ax = hinge.axis;
    let mut jaw = vec![0.0; frames];
    let mut lastgood = 0.0;
    for (f, jf) in jaw.iter_mut().enumerate() {
        let mut sum = 0.0;
        let mut cnt = 0;
        for &k in ids {
            let p = pt(data, m, f, k);
            if !(present(p) && present(rest[k])) {
                continue;
            }
            let (a0, a1) = (sim.apply(rest[k]) - hinge.point, sim.apply(p) - hinge.point);
            let (u, v) = (a0 - ax * a0.dot(ax), a1 - ax * a1.dot(ax));
            if u.length() < 1e-4 || v.length() < 1e-4 {
                continue;
            }
            // Signed angle about the axis: positive as `Jaw::rotation` turns.
            sum += u.cross(v).dot(ax).atan2(u.dot(v));
            cnt += 1;
        }
        *jf = if cnt > 0 { sum / cnt as f64 } else { lastgood };
        lastgood = *jf;
    }
    let (lo, hi) = (hinge.range[0], hinge.range[1]);
    let clipped = jaw.iter().filter(|v| **v < lo || **v > hi).count();
    if clipped > 0 {
        warnings.push(format!("jaw angle outside the model's range [{:.1}°, {:.1}°] in {clipped} frames: clipped", lo.to_degrees(), hi.to_degrees()));
        for v in jaw.iter_mut() {
            *v = v.clamp(lo, hi);
        }
    }
    let max_step = hinge.max_speed / rate_hz;
    let mut fast = 0;
    // from the model's rest (jaw at 0) on: a take that starts with the mouth open reaches its opening
    // over its first frames at the speed limit rather than in one frame (which the model refuses)
    for f in 0..frames {
        let prev = if f == 0 { 0.0 } else { jaw[f - 1] };
        let dlt = jaw[f] - prev;
        if dlt.abs() > max_step {
            fast += 1;
            jaw[f] = prev + dlt.signum() * max_step;
        }
    }
    if fast > 0 {
        warnings.push(format!("jaw faster than {:.0}°/s in {fast} frames (from rest at the first frame): slew-limited", hinge.max_speed.to_degrees()));
    }
    jaw
}
