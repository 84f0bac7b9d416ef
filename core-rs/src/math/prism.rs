//! The volume of a tissue prism with bilinear side faces, and its gradient: the geometry behind the
//! prisms' volume preservation (the force law is in `physics::forces`).

use crate::math::lanes::{Vector3, V2};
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
    volume_and_gradient(p)
}

/// [`prism_volume_and_gradient`] of two prisms at once, each the same bits as on its own: the pair's
/// lanes go through the same operations in the same order (no reassociation), which LLVM maps to the
/// two-lane f64 instructions of SSE2 natively and of simd128 in the wasm module — half the
/// instructions for the force pass's second-largest phase (`physics::profile`).
#[inline(always)]
pub fn prism_volume_and_gradient_pair(a: &[DVec3; 6], b: &[DVec3; 6]) -> ([f64; 2], [[DVec3; 6]; 2]) {
    let p: [V2; 6] = std::array::from_fn(|k| V2::pack(a[k], b[k]));
    let (v, g) = volume_and_gradient(&p);
    (v.0, [g.map(|x| x.lane(0)), g.map(|x| x.lane(1))])
}

/// The formula, once, over glam's vector (one prism) or a pair of lanes (two).
#[inline(always)]
fn volume_and_gradient<V: Vector3>(p: &[V; 6]) -> (V::Scalar, [V; 6]) {
    // work relative to the centroid (the value is translation invariant; this keeps digits)
    let o = (p[0] + p[1] + p[2] + p[3] + p[4] + p[5]).div(6.0);
    let q = p.map(|x| x - o);
    let mut g = [V::ZERO; 6];
    let mut v6 = V::Scalar::default(); // 6 V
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
        let c = (q[p0] + q[p1] + q[p2] + q[p3]).scale(0.25);
        v6 += gq.dot(c);
        let e2 = d2.cross(c);
        let e1 = c.cross(d1);
        let quarter = gq.scale(0.25);
        g[p0] += quarter - e2;
        g[p2] += quarter + e2;
        g[p1] += quarter - e1;
        g[p3] += quarter + e1;
    }
    let sixth = 1.0 / 6.0;
    (v6 * sixth, g.map(|x| x.scale(sixth)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_is_two_prisms_to_the_bit() {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let base = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::new(1.0, 0.0, -1.0),
            DVec3::new(0.0, 1.0, -1.0),
        ];
        for k in 0..20_000 {
            let scale = 10f64.powi(k % 6 - 4);
            let mut prism = || base.map(|c| (c + DVec3::new(next(), next(), next()) * 0.3) * scale);
            let (a, b) = (prism(), prism());
            let (v, g) = prism_volume_and_gradient_pair(&a, &b);
            for (lane, p) in [a, b].iter().enumerate() {
                let (v1, g1) = prism_volume_and_gradient(p);
                assert_eq!(v[lane].to_bits(), v1.to_bits());
                for c in 0..6 {
                    assert_eq!(g[lane][c].to_array().map(f64::to_bits), g1[c].to_array().map(f64::to_bits));
                }
            }
        }
    }
}
