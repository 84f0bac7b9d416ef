//! The jaw's pose per frame from jaw markers, in the model's frame (the markers registered into it).
//!
//! With three or more jaw markers spread over ≥ 10 mm (a rigid body is then determined) the pose has
//! three degrees of freedom: the rotation about the model's condylar axis and the mandible's
//! translation in the plane of the axis and the protrusion direction, fitted by least squares to the
//! markers' positions (the translation's third component, up–down, is not a degree of freedom of the
//! model: what of it the rotation cannot explain is left as residual). With fewer, or in a frame where
//! fewer than three are seen, the angle is the mean signed rotation of each marker about the axis and
//! the translation is held (zero, the paper's hinge, when it was never determined). Each component is
//! then clamped to its range and slew-limited to its speed (with warnings).

use super::register::Similarity;
use super::{present, pt};
use crate::physics::model::{Jaw, JawPose};
use glam::DVec3;

/// Least spread (m) of the jaw markers' rest positions for a translation to be fitted.
const MIN_SPREAD_M: f64 = 0.010;

/// The jaw's pose per frame of `data` (`frames` × `m`, m) from the markers `ids` about `hinge` (the
/// model's, or the talker's when the face is adapted); `rest` are the rest positions, `rate_hz` the frame
/// rate; `translate` false keeps the translation at zero (the paper's hinge). A frame without any jaw
/// marker keeps the previous pose. Also returns whether the translation was fitted (`translate` and
/// three or more markers spread over ≥ 10 mm) and the fit's RMS residual per frame (m).
#[allow(clippy::too_many_arguments)]
pub fn poses(
    hinge: &Jaw,
    data: &[f64],
    frames: usize,
    m: usize,
    ids: &[usize],
    rest: &[DVec3],
    sim: &Similarity,
    rate_hz: f64,
    translate: bool,
    warnings: &mut Vec<String>,
) -> (Vec<JawPose>, bool, Vec<f64>) {
    let rest_pts: Vec<DVec3> = ids.iter().filter(|&&k| present(rest[k])).map(|&k| sim.apply(rest[k])).collect();
    let spread = rest_pts.iter().flat_map(|a| rest_pts.iter().map(move |b| a.distance(*b))).fold(0.0, f64::max);
    let three_dof = translate && rest_pts.len() >= 3 && spread >= MIN_SPREAD_M;
    let mut out = vec![JawPose::default(); frames];
    let mut residual = vec![0.0; frames];
    let mut last = JawPose::default();
    let mut pairs: Vec<(DVec3, DVec3)> = Vec::with_capacity(ids.len());
    for f in 0..frames {
        pairs.clear();
        for &k in ids {
            let p = pt(data, m, f, k);
            if present(p) && present(rest[k]) {
                pairs.push((sim.apply(rest[k]) - hinge.point, sim.apply(p) - hinge.point));
            }
        }
        let pose = match angle_about_axis(hinge.axis, &pairs) {
            None => last,
            Some(theta) if three_dof && pairs.len() >= 3 => fit_pose(hinge, &pairs, theta),
            // rotation only: a translation cannot be told from a rotation with fewer markers
            Some(theta) => JawPose { angle: theta, ..last },
        };
        residual[f] = rms(hinge, &pairs, pose);
        out[f] = pose;
        last = pose;
    }
    limit(hinge, &mut out, rate_hz, warnings);
    (out, three_dof, residual)
}

/// The mean signed rotation about `axis` of each rest → current pair (vectors from the hinge point);
/// none when no pair is far enough from the axis.
fn angle_about_axis(axis: DVec3, pairs: &[(DVec3, DVec3)]) -> Option<f64> {
    let mut sum = 0.0;
    let mut cnt = 0;
    for (a0, a1) in pairs {
        let (u, v) = (*a0 - axis * a0.dot(axis), *a1 - axis * a1.dot(axis));
        if u.length() < 1e-4 || v.length() < 1e-4 {
            continue;
        }
        // signed angle about the axis: positive as `Jaw::rotation` turns
        sum += libm::atan2(u.cross(v).dot(axis), u.dot(v));
        cnt += 1;
    }
    (cnt > 0).then(|| sum / cnt as f64)
}

/// The translation (protrusion, lateral) that best places the rotated rest points on the current ones.
fn best_shift(hinge: &Jaw, pairs: &[(DVec3, DVec3)], theta: f64) -> [f64; 2] {
    let r = hinge.rotation(theta);
    let mean = pairs.iter().fold(DVec3::ZERO, |s, (a, b)| s + (*b - r * *a)) / pairs.len() as f64;
    [mean.dot(hinge.forward), mean.dot(hinge.axis)]
}

/// Gauss-Newton on the angle, the translation eliminated (it is linear given the angle), from `theta`.
fn fit_pose(hinge: &Jaw, pairs: &[(DVec3, DVec3)], mut theta: f64) -> JawPose {
    let n = pairs.len() as f64;
    // the in-plane projector of the translation: P v = fwd (fwd·v) + axis (axis·v)
    let proj = |v: DVec3| hinge.forward * v.dot(hinge.forward) + hinge.axis * v.dot(hinge.axis);
    for _ in 0..8 {
        let r = hinge.rotation(theta);
        let c: Vec<DVec3> = pairs.iter().map(|(a, _)| r * *a).collect();
        let dc: Vec<DVec3> = c.iter().map(|ci| hinge.axis.cross(*ci)).collect();
        let mean_res = pairs.iter().zip(&c).fold(DVec3::ZERO, |s, ((_, b), ci)| s + (*b - *ci)) / n;
        let mean_dc = dc.iter().fold(DVec3::ZERO, |s, d| s + *d) / n;
        let s = proj(mean_res);
        let ds = proj(mean_dc);
        let (mut num, mut den) = (0.0, 0.0);
        for (((_, b), ci), dci) in pairs.iter().zip(&c).zip(&dc) {
            let res = *b - *ci - s;
            // d res / d theta = −dc_i + P mean(dc)
            let j = ds - *dci;
            num += res.dot(j);
            den += j.dot(j);
        }
        if den < 1e-18 {
            break;
        }
        let step = -num / den;
        theta += step;
        if step.abs() < 1e-9 {
            break;
        }
    }
    let [protrusion, lateral] = best_shift(hinge, pairs, theta);
    JawPose { angle: theta, protrusion, lateral }
}

/// RMS distance (m) of the markers from where the pose puts them (0 without markers).
fn rms(hinge: &Jaw, pairs: &[(DVec3, DVec3)], pose: JawPose) -> f64 {
    if pairs.is_empty() {
        return 0.0;
    }
    let (r, t) = (hinge.rotation(pose.angle), hinge.translation(pose.shift()));
    (pairs.iter().map(|(a, b)| (r * *a + t - *b).length_squared()).sum::<f64>() / pairs.len() as f64).sqrt()
}

/// Clamps each component to its range and slew-limits it to its speed, from the model's rest (every
/// component 0) before the first frame: a take that starts with the mouth open reaches its opening over
/// its first frames at the speed limit rather than in one frame (which the model refuses).
fn limit(hinge: &Jaw, poses: &mut [JawPose], rate_hz: f64, warnings: &mut Vec<String>) {
    fn comp(p: &mut JawPose, q: usize) -> &mut f64 {
        match q {
            0 => &mut p.angle,
            1 => &mut p.protrusion,
            _ => &mut p.lateral,
        }
    }
    for q in 0..3 {
        let (name, [lo, hi], speed) = match q {
            0 => ("jaw angle", hinge.range, hinge.max_speed),
            1 => ("jaw protrusion", hinge.protrusion_range, hinge.max_shift_speed),
            _ => ("jaw lateral shift", hinge.lateral_range, hinge.max_shift_speed),
        };
        // degrees for the angle, millimetres for the translation
        let (unit, k) = if q == 0 { ("°", 180.0 / std::f64::consts::PI) } else { (" mm", 1e3) };
        let mut clipped = 0;
        for p in poses.iter_mut() {
            let v = comp(p, q);
            if *v < lo || *v > hi {
                clipped += 1;
                *v = v.clamp(lo, hi);
            }
        }
        if clipped > 0 {
            warnings.push(format!(
                "{name} outside the model's range [{:.1}{unit}, {:.1}{unit}] in {clipped} frames: clipped",
                lo * k,
                hi * k
            ));
        }
        let max_step = speed / rate_hz;
        let mut fast = 0;
        let mut prev = 0.0;
        for p in poses.iter_mut() {
            let v = comp(p, q);
            let dlt = *v - prev;
            if dlt.abs() > max_step {
                fast += 1;
                *v = prev + dlt.signum() * max_step;
            }
            prev = *v;
        }
        if fast > 0 {
            warnings.push(format!(
                "{name} faster than {:.0}{}/s in {fast} frames (from rest at the first frame): slew-limited",
                speed * k,
                unit.trim()
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Model, ModelConfig};

    #[test]
    fn a_known_pose_is_recovered_from_three_markers_and_a_rotation_from_one() {
        let model = Model::new(&ModelConfig::default()).unwrap();
        let h = &model.jaw;
        // three mandible points (chin, the two jaw angles' fronts) at rest, model frame
        let rest = [DVec3::new(0.0, -0.075, 0.045), DVec3::new(0.025, -0.06, 0.03), DVec3::new(-0.025, -0.06, 0.03)];
        let truth = JawPose { angle: 0.2, protrusion: 0.003, lateral: -0.0015 };
        let (frames, m) = (3, 3);
        let mut data = vec![0.0; frames * m * 3];
        for f in 0..frames {
            for (k, p) in rest.iter().enumerate() {
                let q = if f == 0 {
                    *p
                } else {
                    h.place(
                        *p,
                        1.0,
                        truth.angle * f as f64 / 2.0,
                        [truth.protrusion * f as f64 / 2.0, truth.lateral * f as f64 / 2.0],
                    )
                };
                data[(f * m + k) * 3..(f * m + k) * 3 + 3].copy_from_slice(&q.to_array());
            }
        }
        let sim = Similarity { r: glam::DMat3::IDENTITY, d: DVec3::ONE, t: DVec3::ZERO };
        let mut w = Vec::new();
        let (p, three, res) = poses(h, &data, frames, m, &[0, 1, 2], &rest, &sim, 10.0, true, &mut w);
        assert!(three && w.is_empty(), "{w:?}");
        assert!(
            (p[2].angle - truth.angle).abs() < 1e-9
                && (p[2].protrusion - truth.protrusion).abs() < 1e-9
                && (p[2].lateral - truth.lateral).abs() < 1e-9,
            "{:?}",
            p[2]
        );
        assert!(res[2] < 1e-9);
        // one marker: rotation only, the translation held at zero
        let (p1, three1, _) = poses(h, &data, frames, m, &[0], &rest, &sim, 10.0, true, &mut w);
        assert!(!three1 && p1[2].shift() == [0.0, 0.0] && p1[2].angle > 0.1);
        // the ranges: a protrusion beyond 8 mm is clipped with a warning
        let far = JawPose { angle: 0.1, protrusion: 0.02, lateral: 0.0 };
        let mut q = vec![JawPose::default(), far];
        limit(h, &mut q, 1.0, &mut w);
        assert!((q[1].protrusion - 0.008).abs() < 1e-12 && w.iter().any(|s| s.contains("protrusion")), "{w:?}");
    }
}
