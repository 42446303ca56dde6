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
}

macro_rules! impl_real {
    ($t:ty, $eps:expr, $sin:path, $cos:path, $atan2:path, $acos:path, $asin:path, $sqrt:path, $hypot:path) => {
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
    libm::sqrtf,
    libm::hypotf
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
    libm::hypot
);

/// Sine (libm).
#[inline]
pub fn sin<T: Real>(x: T) -> T {
    x.libm_sin()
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
/// Square root (libm; correctly rounded, so identical to the hardware instruction).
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
