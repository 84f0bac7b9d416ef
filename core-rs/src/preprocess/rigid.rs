//! Rigid fits: Horn's quaternion Kabsch and head-motion removal.

use super::{bad, present, pt, set};
use crate::error::Result;
use crate::io::Trajectory;
use glam::{DMat3, DQuat, DVec3};

/// Weighted best rotation R and translation t with `R a + t ≈ b` (Horn's quaternion method; the
/// eigenvector by Jacobi rotations — hand-written: 40 lines against a linear-algebra dependency).
pub fn kabsch(a: &[DVec3], b: &[DVec3], w: &[f64]) -> Option<(DMat3, DVec3)> {
    let ws: f64 = w.iter().sum();
    if a.len() < 3 || !(ws > 0.0) {
        return None;
    }
    let ca = a.iter().zip(w).map(|(p, &k)| *p * k).sum::<DVec3>() / ws;
    let cb = b.iter().zip(w).map(|(p, &k)| *p * k).sum::<DVec3>() / ws;
    let mut s = [[0.0f64; 3]; 3];
    for ((p, q), &k) in a.iter().zip(b).zip(w) {
        let (p, q) = (*p - ca, *q - cb);
        let (pa, qa) = (p.to_array(), q.to_array());
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += k * pa[i] * qa[j];
            }
        }
    }
    let (sxx, sxy, sxz, syx, syy, syz, szx, szy, szz) =
        (s[0][0], s[0][1], s[0][2], s[1][0], s[1][1], s[1][2], s[2][0], s[2][1], s[2][2]);
    let mut n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let v = top_eigenvector4(&mut n);
    let q = DQuat::from_xyzw(v[1], v[2], v[3], v[0]).normalize();
    if !q.is_finite() {
        return None;
    }
    let r = DMat3::from_quat(q);
    Some((r, cb - r * ca))
}

fn top_eigenvector4(a: &mut [[f64; 4]; 4]) -> [f64; 4] {
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let best = (0..4).max_by(|&i, &j| a[i][i].total_cmp(&a[j][j])).unwrap_or(0);
    [v[0][best], v[1][best], v[2][best], v[3][best]]
}

/// Removes head motion in place: each frame's head markers (indices, ≥ 3 present) are rigidly fitted
/// (Kabsch) to frame `rf`'s and the fit is applied to every marker. Returns the per-frame residual of the
/// head fit (RMS over the head markers, in the trajectory's units × 1000 — mm for data in metres; NaN
/// where fewer than 3 head markers are present, in which case the frame is marked missing) and the
/// number of such frames.
pub fn remove_head_motion(t: &mut Trajectory, head: &[usize], rf: usize) -> Result<(Vec<f64>, usize)> {
    remove_head_motion_with_poses(t, head, rf).map(|(res, lost, _)| (res, lost))
}

/// [`remove_head_motion`], also returning each frame's fit `(R, t)` (frame f's points p → R p + t in
/// the reference frame's head pose), `None` where it failed: the head's own motion, to re-apply.
pub fn remove_head_motion_with_poses(
    t: &mut Trajectory,
    head: &[usize],
    rf: usize,
) -> Result<(Vec<f64>, usize, Vec<Option<(DMat3, DVec3)>>)> {
    let (m, n) = (t.markers(), t.frames());
    if head.len() < 3 {
        return Err(bad("head", format!("{} head markers; at least 3 are needed for a rigid fit", head.len())));
    }
    if rf >= n {
        return Err(bad("reference_frame", format!("{rf} is past the last frame ({})", n.saturating_sub(1))));
    }
    let reference: Vec<DVec3> = head.iter().map(|&k| pt(&t.data, m, rf, k)).collect();
    if reference.iter().any(|p| !present(*p)) {
        return Err(bad("head", format!("a head marker is missing in the reference frame {rf}")));
    }
    let mut out = Vec::with_capacity(n);
    let mut poses = Vec::with_capacity(n);
    let mut lost = 0;
    for f in 0..n {
        let (a, b): (Vec<DVec3>, Vec<DVec3>) =
            head.iter().zip(&reference).map(|(&k, r)| (pt(&t.data, m, f, k), *r)).filter(|(p, _)| present(*p)).unzip();
        let fit = if a.len() >= 3 { kabsch(&a, &b, &vec![1.0; a.len()]) } else { None };
        poses.push(fit);
        match fit {
            Some((r, tr)) => {
                let res = (a.iter().zip(&b).map(|(p, q)| (r * *p + tr - *q).length_squared()).sum::<f64>()
                    / a.len() as f64)
                    .sqrt();
                out.push(res * 1e3);
                for k in 0..m {
                    let p = pt(&t.data, m, f, k);
                    if present(p) {
                        set(&mut t.data, m, f, k, r * p + tr);
                    }
                }
            }
            None => {
                lost += 1;
                out.push(f64::NAN);
                for k in 0..m {
                    set(&mut t.data, m, f, k, DVec3::NAN);
                }
            }
        }
    }
    Ok((out, lost, poses))
}

/// Re-expresses every marker in an anatomical frame from three markers of frame `rf`: origin `ids[0]`,
/// protrusion point `ids[1]` (+Z) and lateral point `ids[2]` (+X), Y = Z × X.
pub fn anatomical_frame(t: &mut Trajectory, ids: [usize; 3], rf: usize) -> Result<()> {
    let (m, n) = (t.markers(), t.frames());
    let [po, pp, pl] = ids.map(|k| pt(&t.data, m, rf, k));
    if ![po, pp, pl].iter().all(|p| present(*p)) {
        return Err(bad("anatomical", format!("an anatomical marker is missing in frame {rf}")));
    }
    let z = (pp - po).normalize_or_zero();
    let x = (pl - po - z * (pl - po).dot(z)).normalize_or_zero();
    if z == DVec3::ZERO || x == DVec3::ZERO {
        return Err(bad("anatomical", "the three anatomical markers are collinear"));
    }
    let y = z.cross(x);
    let r = DMat3::from_cols(x, y, z).transpose();
    for f in 0..n {
        for k in 0..m {
            let p = pt(&t.data, m, f, k);
            if present(p) {
                set(&mut t.data, m, f, k, r * (p - po));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traj(frames: &[Vec<DVec3>]) -> Trajectory {
        let m = frames[0].len();
        Trajectory {
            names: (0..m).map(|k| format!("M{k}")).collect(),
            rate_hz: 100.0,
            units: crate::io::Units::M,
            data: frames.iter().flatten().flat_map(|p| p.to_array()).collect(),
            warnings: vec![],
            not_markers: vec![],
        }
    }

    #[test]
    fn kabsch_recovers_a_known_rotation_and_translation() {
        let a = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.05, 0.0, 0.0),
            DVec3::new(0.0, 0.04, 0.0),
            DVec3::new(0.01, 0.02, 0.03),
        ];
        let r = DMat3::from_quat(DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7));
        let t = DVec3::new(0.1, -0.2, 0.3);
        let b: Vec<DVec3> = a.iter().map(|p| r * *p + t).collect();
        let (rf, tf) = kabsch(&a, &b, &[1.0; 4]).unwrap();
        assert!((rf - r).to_cols_array().iter().all(|v| v.abs() < 1e-12), "{rf:?} vs {r:?}");
        assert!((tf - t).length() < 1e-12);
        assert!(kabsch(&a[..2], &b[..2], &[1.0; 2]).is_none(), "two points do not fix a rotation");
    }

    #[test]
    fn head_motion_is_removed_and_the_residual_reported() {
        // three head markers and a face marker that moves 5 mm down relative to the head, while the
        // whole head turns and shifts
        let head = [DVec3::new(0.0, 0.1, 0.0), DVec3::new(0.05, 0.09, 0.0), DVec3::new(-0.05, 0.09, 0.01)];
        let face = DVec3::new(0.0, 0.0, 0.05);
        let frames: Vec<Vec<DVec3>> = (0..5)
            .map(|f| {
                let q = DQuat::from_rotation_y(0.1 * f as f64) * DQuat::from_rotation_x(0.05 * f as f64);
                let t = DVec3::new(0.01 * f as f64, 0.0, -0.02 * f as f64);
                let local = face - DVec3::Y * 0.001 * f as f64;
                head.iter().chain([local].iter()).map(|p| q * *p + t).collect()
            })
            .collect();
        let mut t = traj(&frames);
        let (res, lost) = remove_head_motion(&mut t, &[0, 1, 2], 0).unwrap();
        assert_eq!(lost, 0);
        assert!(res.iter().all(|r| *r < 1e-9), "{res:?}");
        for f in 0..5 {
            let p = pt(&t.data, 4, f, 3);
            assert!((p - (face - DVec3::Y * 0.001 * f as f64)).length() < 1e-12, "frame {f}: {p}");
        }
        assert!(remove_head_motion(&mut t, &[0, 1], 0).is_err(), "two head markers are refused");
    }

    #[test]
    fn the_anatomical_frame_puts_the_protrusion_on_z() {
        let frames = vec![vec![DVec3::new(1.0, 1.0, 1.0), DVec3::new(1.0, 1.0, 1.1), DVec3::new(1.2, 1.0, 1.0)]];
        let mut t = traj(&frames);
        anatomical_frame(&mut t, [0, 1, 2], 0).unwrap();
        assert!((pt(&t.data, 3, 0, 1) - DVec3::new(0.0, 0.0, 0.1)).length() < 1e-12);
        assert!((pt(&t.data, 3, 0, 2) - DVec3::new(0.2, 0.0, 0.0)).length() < 1e-12);
        let mut c = traj(&[vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0]]);
        assert!(anatomical_frame(&mut c, [0, 1, 2], 0).is_err(), "collinear markers are refused");
    }
}
