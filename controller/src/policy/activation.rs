//! The policy activation: a `tanh` built from f32 additions, multiplications and divisions only,
//! so that it returns the same bits on every IEEE-754 target (x86_64 host, Cortex-M4F) and the
//! trainer, which calls this same function, trains the network deployment runs.
//!
//! # How it is computed
//!
//! For `a = |x|` (the result takes the sign of `x`, so `tanh(-x) == -tanh(x)` bit for bit):
//!
//! 1. `a < 2⁻¹²`: return `x`. There `tanh(x) = x·(1 − x²/3 + …)` and `x²/3 < 2⁻²⁵`, less than half
//!    an ulp, so `x` *is* the correctly rounded result, subnormals and `±0` included.
//! 2. clamp `a` to `[0, 9]`: beyond 8.672 the result is already exactly 1.0 (it is within 6e-8 of
//!    1 from about 8.66 on), and the clamp keeps every intermediate finite.
//! 3. `t = a/4`, `m₀ = expm1(t)` by its Taylor polynomial to degree 7 (all coefficients
//!    positive, Horner), then three doublings `m ← m·(m + 2)`, which is
//!    `expm1(2u) = expm1(u)·(expm1(u) + 2)`: `m = expm1(2a) = e^{2a} − 1`. The polynomial's
//!    truncation error grows with `t` (relative 2e-3 at t = 2.25, amplified about 8× by the
//!    doublings) but moves the result by only about `(2/m)·` that relative error: below 1e-7
//!    everywhere, because tanh is flat where `m` is large.
//! 4. `tanh(a) = 1 / (1 + 2/m)`, which is `m/(m + 2)`, written so every step is monotone.
//!
//! **Monotone by construction**: for `a ≥ 0` every operation is a correctly rounded `+`, `×` or
//! `/` of non-negative operands with one operand increasing in `a` (or, for `2/m` and `1/(…)`,
//! decreasing twice), and IEEE rounding is monotone, so the result is non-decreasing in `a`; the
//! branch at 2⁻¹² was checked to join without a step back. (The shorter `m/(m + 2)` is *not*
//! monotone in f32: numerator and denominator round independently; it steps back about a
//! million times over [0, 10].)
//!
//! # Accuracy, measured
//!
//! Against `libm::tanh` in f64 over **every** f32 in `[0, 10]` (above 10 the result is 1.0 and
//! `1 − tanh(10) < 5e-9`): max absolute error **1.59e-7** (at x = 0.847 348 4, about 2.7 ulp of
//! the result), relative error ≤ 5e-7 for `|x| < 1`, `|tanh(x)| ≤ 1`, non-decreasing everywhere
//! ([`TANH_MAX_ABS_ERROR`] is the bound the tests hold it to; the exhaustive sweep is the
//! ignored test `tanh_exhaustive` in `controller/tests/policy.rs`).
//!
//! # Cost
//!
//! 21 multiplications and additions, two divisions, a few selects, no table: a loop over a
//! layer's activations vectorises. Measured on the x86_64 build host, in a 64-wide loop: about
//! 1.4 ns a value, against 7.7 ns for `libm::tanhf` and 9 ns for the platform's `f32::tanh`
//! (`cargo bench --bench policy` has the criterion figures). On the Cortex-M4F it is scalar:
//! two `VDIV.F32` (14 cycles each) and about 25 other FPU instructions.

/// Largest absolute difference between [`tanh`] and the exact `tanh` (f64) over every f32
/// input: 1.59e-7 measured exhaustively, stated with a little headroom.
pub const TANH_MAX_ABS_ERROR: f32 = 1.6e-7;

/// Below this magnitude (2⁻¹²) [`tanh`] returns its argument (exactly the rounded tanh there).
const TINY: f32 = 1.0 / 4096.0;

/// Inputs are clamped to this magnitude; [`tanh`] reaches exactly 1.0 at 8.6716 already.
const SATURATE: f32 = 9.0;

/// Taylor coefficients 1/k! of `expm1(t) = t·(1 + t/2 + t²/6 + …)`, k = 1..=7 (correctly
/// rounded to f32 by const evaluation).
const EXPM1: [f32; 7] = [1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0, 1.0 / 5040.0];

const SIGN: u32 = 0x8000_0000;

/// Hyperbolic tangent of `x`, the same bits on every target (pure f32 `+ × /`, no fused
/// multiply-add, no libm).
///
/// - max absolute error [`TANH_MAX_ABS_ERROR`] (1.59e-7 measured over every f32);
/// - odd: `tanh(-x) == -tanh(x)` bit for bit (so `tanh(-0.0)` is `-0.0`);
/// - non-decreasing over all f32, `|tanh(x)| ≤ 1`, `tanh(±∞) = ±1`, `tanh(x) == x` for
///   `|x| < 2⁻¹²`, exactly `±1.0` for `|x| ≥ 8.6716`;
/// - NaN (any payload) gives the canonical quiet NaN `f32::NAN` (bits `0x7fc0_0000`), so hashes
///   of outputs do not depend on how a target propagates NaN payloads.
///
/// See the [module documentation](self) for the construction and why it is monotone.
#[inline]
pub fn tanh(x: f32) -> f32 {
    let bits = x.to_bits();
    let a = f32::from_bits(bits & !SIGN);
    // Written `a > SATURATE` so that NaN passes through unclamped (and is replaced below).
    let ac = if a > SATURATE { SATURATE } else { a };
    let t = ac * 0.25; // exact: a power of two
    let [c1, c2, c3, c4, c5, c6, c7] = EXPM1;
    let p = c1 + t * (c2 + t * (c3 + t * (c4 + t * (c5 + t * (c6 + t * c7)))));
    let mut m = t * p; // expm1(a/4)
    m = m * (m + 2.0); // expm1(a/2)
    m = m * (m + 2.0); // expm1(a)
    m = m * (m + 2.0); // expm1(2a)
    let r = 1.0 / (1.0 + 2.0 / m);
    let r = if a < TINY { a } else { r };
    let signed = f32::from_bits(r.to_bits() | (bits & SIGN));
    if x.is_nan() { f32::NAN } else { signed }
}

#[cfg(test)]
mod tests {
    use super::tanh;

    #[test]
    fn special_values() {
        assert_eq!(tanh(0.0).to_bits(), 0);
        assert_eq!(tanh(-0.0).to_bits(), 0x8000_0000);
        assert_eq!(tanh(f32::INFINITY), 1.0);
        assert_eq!(tanh(f32::NEG_INFINITY), -1.0);
        assert_eq!(tanh(f32::NAN).to_bits(), f32::NAN.to_bits());
        assert_eq!(tanh(-f32::NAN).to_bits(), f32::NAN.to_bits());
        assert_eq!(tanh(8.6716), 1.0);
        assert_eq!(tanh(f32::MIN_POSITIVE), f32::MIN_POSITIVE);
    }
}
