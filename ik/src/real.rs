//! The scalar type: `f32` or `f64`, with transcendental functions from `libm` only.
//!
//! nalgebra's own `sin`/`atan2`/... dispatch to `std` when any crate in the build enables
//! nalgebra's `std` feature (rapier does, in the harness), and to `libm` otherwise. The platform
//! maths library differs between x86_64 and the Cortex-M, so those calls would break the promise
//! "same inputs, same bits on every target". Everything in this crate calls the functions of this
//! module instead, which always go to `libm`. Only `+ - * /` and `sqrt` (correctly rounded
//! everywhere by IEEE 754) are used from nalgebra.

use nalgebra::RealField;

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// A real scalar the kinematics can be computed in: `f32` (firmware) or `f64` (reference).
///
/// Sealed: the determinism argument above only holds for the two IEEE types implemented here.
pub trait Real: RealField + Copy + sealed::Sealed {
    /// Converts an `f64` constant (rounding to nearest for `f32`).
    fn of(x: f64) -> Self;
    /// Widens to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Machine epsilon of this type.
    const EPSILON: Self;
    #[doc(hidden)]
    fn libm_sin(self) -> Self;
    #[doc(hidden)]
    fn libm_cos(self) -> Self;
    #[doc(hidden)]
    fn libm_atan2(self, x: Self) -> Self;
    #[doc(hidden)]
    fn libm_acos(self) -> Self;
    #[doc(hidden)]
    fn libm_asin(self) -> Self;
    #[doc(hidden)]
    fn libm_sqrt(self) -> Self;
    #[doc(hidden)]
    fn libm_hypot(self, y: Self) -> Self;
    #[doc(hidden)]
    fn libm_fabs(self) -> Self;
    #[doc(hidden)]
    fn libm_sincos(self) -> (Self, Self);
}

macro_rules! impl_real {
    ($t:ty, $eps:expr, $sin:path, $cos:path, $atan2:path, $acos:path, $asin:path, $sqrt:path, $hypot:path, $fabs:path, $sincos:path) => {
        impl Real for $t {
            #[inline]
            fn of(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            const EPSILON: Self = $eps;
            #[inline]
            fn libm_sin(self) -> Self {
                $sin(self)
            }
            #[inline]
            fn libm_cos(self) -> Self {
                $cos(self)
            }
            #[inline]
            fn libm_atan2(self, x: Self) -> Self {
                $atan2(self, x)
            }
            #[inline]
            fn libm_acos(self) -> Self {
                $acos(self)
            }
            #[inline]
            fn libm_asin(self) -> Self {
                $asin(self)
            }
            #[inline]
            fn libm_sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline]
            fn libm_hypot(self, y: Self) -> Self {
                $hypot(self, y)
            }
            #[inline]
            fn libm_fabs(self) -> Self {
                $fabs(self)
            }
            #[inline]
            fn libm_sincos(self) -> (Self, Self) {
                $sincos(self)
            }
        }
    };
}

impl_real!(
    f32,
    f32::EPSILON,
    libm::sinf,
    libm::cosf,
    libm::atan2f,
    libm::acosf,
    libm::asinf,
    sqrtf,
    libm::hypotf,
    libm::fabsf,
    libm::sincosf
);
impl_real!(
    f64,
    f64::EPSILON,
    libm::sin,
    libm::cos,
    libm::atan2,
    libm::acos,
    libm::asin,
    libm::sqrt,
    libm::hypot,
    libm::fabs,
    libm::sincos
);

/// `f32` square root: the FPU's `vsqrt.f32` on the Cortex-M4F, libm's elsewhere. Both are
/// correctly rounded (IEEE 754), so the bits are the same; libm's is integer code on thumbv7em
/// (its `arch` module has hardware versions for x86 and aarch64 only), tens of instructions
/// against one.
#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
#[inline]
#[allow(unsafe_code)]
fn sqrtf(x: f32) -> f32 {
    let mut bits = x.to_bits();
    // SAFETY: the block saves s0, moves the argument in from a core register, takes its square
    // root with `vsqrt.f32` (eabihf targets have the FPU), moves the result back and restores
    // s0: no memory the compiler knows of is touched (the save is below the stack pointer,
    // pushed and popped inside the block) and every register it writes is restored or is the
    // declared output. Through core registers because the `sreg` operand class needs the
    // `vfp2` feature, which single-precision thumbv7em-none-eabihf does not name.
    unsafe {
        core::arch::asm!(
            "vpush {{s0}}",
            "vmov s0, {bits}",
            "vsqrt.f32 s0, s0",
            "vmov {bits}, s0",
            "vpop {{s0}}",
            bits = inout(reg) bits,
            options(pure, nomem),
        );
    }
    f32::from_bits(bits)
}

#[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
#[inline]
fn sqrtf(x: f32) -> f32 {
    libm::sqrtf(x)
}

/// Sine (libm).
#[inline]
pub fn sin<T: Real>(x: T) -> T {
    x.libm_sin()
}
/// Sine and cosine at once (libm `sincos`: one argument reduction for both). The same bits
/// as [`sin`] and [`cos`] (the same kernels after the same reduction; tested below).
#[inline]
pub fn sin_cos<T: Real>(x: T) -> (T, T) {
    x.libm_sincos()
}
/// Cosine (libm).
#[inline]
pub fn cos<T: Real>(x: T) -> T {
    x.libm_cos()
}
/// Four-quadrant arctangent of `y / x` (libm), in (-π, π].
#[inline]
pub fn atan2<T: Real>(y: T, x: T) -> T {
    y.libm_atan2(x)
}
/// Arc cosine (libm). The argument is clamped to [-1, 1] first: callers pass cosines computed
/// from rounded data, and a NaN from `acos(1 + 1e-16)` must never escape.
#[inline]
pub fn acos_clamped<T: Real>(x: T) -> T {
    clamp(x, -T::one(), T::one()).libm_acos()
}
/// Arc sine (libm), argument clamped to [-1, 1] like [`acos_clamped`].
#[inline]
pub fn asin_clamped<T: Real>(x: T) -> T {
    clamp(x, -T::one(), T::one()).libm_asin()
}
/// Square root (correctly rounded: libm's, or the FPU's on the Cortex-M4F for `f32`, the
/// same bits).
#[inline]
pub fn sqrt<T: Real>(x: T) -> T {
    x.libm_sqrt()
}
/// `sqrt(x² + y²)` without overflow (libm).
#[inline]
pub fn hypot<T: Real>(x: T, y: T) -> T {
    x.libm_hypot(y)
}
/// Absolute value.
#[inline]
pub fn abs<T: Real>(x: T) -> T {
    if x < T::zero() { -x } else { x }
}
/// Absolute value by clearing the sign bit (libm `fabs`): `+0` for `-0`, NaN stays NaN, and
/// no branch, so loops over it vectorise (the comparison in [`abs`] can compile to a
/// data-dependent jump, mispredicted about half the time on signed data).
#[inline]
pub fn fabs<T: Real>(x: T) -> T {
    x.libm_fabs()
}
/// `x` limited to `[lo, hi]`; NaN stays NaN.
#[inline]
pub fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}
/// Wraps an angle into (-π, π]. Exact for inputs within a few turns (one or two subtractions).
#[inline]
pub fn wrap_angle<T: Real>(a: T) -> T {
    let pi = T::pi();
    let two_pi = T::two_pi();
    let mut x = a;
    // Bounded: every caller passes sums of at most a few angles in (-π, π].
    let mut guard = 0;
    while x > pi && guard < 8 {
        x -= two_pi;
        guard += 1;
    }
    while x <= -pi && guard < 16 {
        x += two_pi;
        guard += 1;
    }
    x
}
/// True when `x` is neither NaN nor infinite.
#[inline]
pub fn is_finite<T: Real>(x: T) -> bool {
    x.to_f64().is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sin_cos` gives exactly `(sin, cos)`, in f64 and f32, over joint angles, large
    /// arguments (several reduction branches) and the special values.
    #[test]
    fn sin_cos_has_the_bits_of_sin_and_cos() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let specials = [0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1e-310, 1e300];
        for k in 0..200_000 {
            let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
            let x = match k % 4 {
                0 => (u - 0.5) * 7.0,
                1 => (u - 0.5) * 2e3,
                2 => (u - 0.5) * 1e9,
                _ => specials[k % specials.len()],
            };
            let (s, c) = sin_cos(x);
            assert_eq!((s.to_bits(), c.to_bits()), (sin(x).to_bits(), cos(x).to_bits()), "f64 at {x:e}");
            let xf = x as f32;
            let (s, c) = sin_cos(xf);
            assert_eq!((s.to_bits(), c.to_bits()), (sin(xf).to_bits(), cos(xf).to_bits()), "f32 at {xf:e}");
        }
    }
}
