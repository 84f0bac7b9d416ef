//! Lengths and directions of vectors with the hardware square root. glam's `length()` and
//! `normalize_or_zero()` take their square root from the `libm` crate (glam's `libm` feature, which keeps
//! its transcendental functions the same natively and in wasm); libm's `sqrt` is the processor's
//! instruction on x86-64 but a software routine in wasm (about a quarter of a forward frame there, with
//! the 128-bit multiplies it needs). IEEE 754 requires the square root to be correctly rounded, so the
//! instruction (`f64::sqrt`: `sqrtsd`, `f64.sqrt`) gives the same bits as libm's routine on every target:
//! these functions are glam's formulas, operation for operation, with it.

use glam::DVec3;

/// |v|, as glam's `v.length()` computes it (the same dot product), bit for bit.
#[inline]
pub fn length(v: DVec3) -> f64 {
    v.dot(v).sqrt()
}

/// v / |v|, or zero when |v| is zero or not finite — glam's `v.normalize_or_zero()`, bit for bit.
#[inline]
pub fn normalize_or_zero(v: DVec3) -> DVec3 {
    let rcp = 1.0 / length(v);
    if rcp.is_finite() && rcp > 0.0 {
        v * rcp
    } else {
        DVec3::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_bits_as_glam() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for k in 0..100_000 {
            let scale = 10f64.powi(k % 12 - 8);
            let v = DVec3::new(next(), next(), next()) * scale;
            assert_eq!(length(v).to_bits(), v.length().to_bits(), "{v:?}");
            assert_eq!(
                normalize_or_zero(v).to_array().map(f64::to_bits),
                v.normalize_or_zero().to_array().map(f64::to_bits)
            );
        }
        assert_eq!(normalize_or_zero(DVec3::ZERO), DVec3::ZERO);
        assert_eq!(normalize_or_zero(DVec3::splat(f64::NAN)), DVec3::ZERO);
    }
}
