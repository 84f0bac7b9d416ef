//! The volume of a tissue prism with bilinear side faces, and its gradient: the geometry behind the
//! prisms' volume preservation (the force law is in `physics::forces`).

use glam::DVec3;

/// Volume of a prism [a b c | a' b' c'] (top triangle counter-clockwise seen from outside, bottom
/// offset inward) whose three side faces are bilinear patches; positive for a well-formed prism.
///
/// By the divergence theorem V = ⅓ Σ_faces ∫ x·n dA, and for a bilinear patch that flux is exactly
/// S·c̄ (its vector area ½ d₁×d₂ of the diagonals times the mean of its corners), which equals the mean
/// of its two triangulations. Unlike a split into tetrahedra this does not depend on where the
/// triangle's vertex list starts or on its winding, so mirror-image prisms get mirror-image forces.
pub fn prism_volume(p: &[DVec3; 6]) -> f64 {
    prism_volume_and_gradient(p).0
}

/// [`prism_volume`] and its gradient with respect to the six corners.
#[inline(always)]
pub fn prism_volume_and_gradient(p: &[DVec3; 6]) -> (f64, [DVec3; 6]) {
    // work relative to the centroid (the value is translation invariant; this keeps digits)
    let o = (p[0] + p[1] + p[2] + p[3] + p[4] + p[5]) / 6.0;
    let q = p.map(|x| x - o);
    let mut g = [DVec3::ZERO; 6];
    let mut v6 = 0.0; // 6 V
                      // caps: top (0,1,2), bottom (3,5,4) — outward
    for [i, j, k] in [[0usize, 1, 2], [3, 5, 4]] {
        let jk = q[j].cross(q[k]);
        v6 += q[i].dot(jk);
        g[i] += jk;
        g[j] += q[k].cross(q[i]);
        g[k] += q[i].cross(q[j]);
    }
    // side quads, outward order (a, a', b', b) for top edge a→b
    for [a, b] in [[0usize, 1], [1, 2], [2, 0]] {
        let (p0, p1, p2, p3) = (a, a + 3, b + 3, b);
        let d1 = q[p2] - q[p0];
        let d2 = q[p3] - q[p1];
        let gq = d1.cross(d2);
        let c = (q[p0] + q[p1] + q[p2] + q[p3]) * 0.25;
        v6 += gq.dot(c);
        let e2 = d2.cross(c);
        let e1 = c.cross(d1);
        let quarter = gq * 0.25;
        g[p0] += quarter - e2;
        g[p2] += quarter + e2;
        g[p1] += quarter - e1;
        g[p3] += quarter + e1;
    }
    let sixth = 1.0 / 6.0;
    (v6 * sixth, g.map(|x| x * sixth))
}
