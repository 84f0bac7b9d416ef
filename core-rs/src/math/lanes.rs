//! Two f64 lanes operated on as two lone f64 would be: the same operations in the same order for
//! each lane (no reassociation, no fused multiply-add), so a pair's results are each element's on its
//! own to the bit. LLVM maps the lanes to SSE2's two-lane f64 instructions natively (x86-64's
//! baseline) and to simd128's in the wasm module (built with it: `scripts/build-wasm.sh`). Written by
//! hand: `std::simd` is not stable, and the pairs need only +, −, ×, ÷ and √ lane by lane — a few lines
//! of safe Rust the optimiser vectorises, where a SIMD crate would be a dependency whose every
//! operation we would have to check for fused multiply-adds (bit identity across targets).

use glam::DVec3;
use std::ops::{Add, AddAssign, Mul, Sub};

/// What the prism's formula needs of a vector: glam's `DVec3` operations, operation for operation
/// (glam 0.34's `cross` and `dot`, `*` and `/` by a scalar component by component).
pub(crate) trait Vector3: Copy + Add<Output = Self> + Sub<Output = Self> + AddAssign {
    type Scalar: Copy + Default + AddAssign + Mul<f64, Output = Self::Scalar>;
    const ZERO: Self;
    fn cross(self, o: Self) -> Self;
    fn dot(self, o: Self) -> Self::Scalar;
    /// Each component times `s`.
    fn scale(self, s: f64) -> Self;
    /// Each component divided by `s`.
    fn div(self, s: f64) -> Self;
}

impl Vector3 for DVec3 {
    type Scalar = f64;
    const ZERO: Self = DVec3::ZERO;
    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        DVec3::cross(self, o)
    }
    #[inline(always)]
    fn dot(self, o: Self) -> f64 {
        DVec3::dot(self, o)
    }
    #[inline(always)]
    fn scale(self, s: f64) -> Self {
        self * s
    }
    #[inline(always)]
    fn div(self, s: f64) -> Self {
        self / s
    }
}

/// Two f64 lanes, each operated on as a lone f64 would be.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct F2(pub(crate) [f64; 2]);

impl Add for F2 {
    type Output = F2;
    #[inline(always)]
    fn add(self, o: F2) -> F2 {
        F2([self.0[0] + o.0[0], self.0[1] + o.0[1]])
    }
}
impl Sub for F2 {
    type Output = F2;
    #[inline(always)]
    fn sub(self, o: F2) -> F2 {
        F2([self.0[0] - o.0[0], self.0[1] - o.0[1]])
    }
}
impl Mul for F2 {
    type Output = F2;
    #[inline(always)]
    fn mul(self, o: F2) -> F2 {
        F2([self.0[0] * o.0[0], self.0[1] * o.0[1]])
    }
}
impl Mul<f64> for F2 {
    type Output = F2;
    #[inline(always)]
    fn mul(self, s: f64) -> F2 {
        F2([self.0[0] * s, self.0[1] * s])
    }
}
impl F2 {
    /// Each lane's correctly rounded square root (IEEE 754: the same bits as `f64::sqrt`).
    #[inline(always)]
    pub(crate) fn sqrt(self) -> F2 {
        F2([self.0[0].sqrt(), self.0[1].sqrt()])
    }
    /// Each lane divided by `o`'s.
    #[inline(always)]
    pub(crate) fn div(self, o: F2) -> F2 {
        F2([self.0[0] / o.0[0], self.0[1] / o.0[1]])
    }
}

impl AddAssign for F2 {
    #[inline(always)]
    fn add_assign(&mut self, o: F2) {
        *self = *self + o;
    }
}

/// Two vectors, lane by lane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct V2 {
    pub(crate) x: F2,
    pub(crate) y: F2,
    pub(crate) z: F2,
}

impl V2 {
    #[inline(always)]
    pub(crate) fn pack(a: DVec3, b: DVec3) -> V2 {
        V2 { x: F2([a.x, b.x]), y: F2([a.y, b.y]), z: F2([a.z, b.z]) }
    }
    #[inline(always)]
    pub(crate) fn lane(self, k: usize) -> DVec3 {
        DVec3::new(self.x.0[k], self.y.0[k], self.z.0[k])
    }
    /// Each component times its lane's `s` (glam's vector × scalar, lane by lane).
    #[inline(always)]
    pub(crate) fn mul(self, s: F2) -> V2 {
        V2 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
}

impl Add for V2 {
    type Output = V2;
    #[inline(always)]
    fn add(self, o: V2) -> V2 {
        V2 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}
impl Sub for V2 {
    type Output = V2;
    #[inline(always)]
    fn sub(self, o: V2) -> V2 {
        V2 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
}
impl AddAssign for V2 {
    #[inline(always)]
    fn add_assign(&mut self, o: V2) {
        *self = *self + o;
    }
}

impl Vector3 for V2 {
    type Scalar = F2;
    const ZERO: Self = V2 { x: F2([0.0; 2]), y: F2([0.0; 2]), z: F2([0.0; 2]) };
    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        V2 { x: self.y * o.z - o.y * self.z, y: self.z * o.x - o.z * self.x, z: self.x * o.y - o.x * self.y }
    }
    #[inline(always)]
    fn dot(self, o: Self) -> F2 {
        (self.x * o.x) + (self.y * o.y) + (self.z * o.z)
    }
    #[inline(always)]
    fn scale(self, s: f64) -> Self {
        V2 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    #[inline(always)]
    fn div(self, s: f64) -> Self {
        V2 {
            x: F2([self.x.0[0] / s, self.x.0[1] / s]),
            y: F2([self.y.0[0] / s, self.y.0[1] / s]),
            z: F2([self.z.0[0] / s, self.z.0[1] / s]),
        }
    }
}
