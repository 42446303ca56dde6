//! The fixed-size policy network: two tanh hidden layers and a linear output (the mean action).
//!
//! # Parameter layout (a contract with the bundle format and the trainer)
//!
//! One blob of `PARAM_COUNT` little-endian IEEE-754 `f32` values (`4 · PARAM_COUNT` bytes, no
//! header, no padding, no alignment needed), tensors back to back in this order, matrices
//! row-major with one row per output unit (`W[o][i]` multiplies input `i` for output `o`):
//!
//! | # | tensor | shape | values | offset (values) |
//! |---|--------|-------|--------|-----------------|
//! | 1 | `W1` | `[H][IN]` | `H·IN` | 0 |
//! | 2 | `b1` | `[H]` | `H` | `H·IN` |
//! | 3 | `W2` | `[H][H]` | `H·H` | `H·IN + H` |
//! | 4 | `b2` | `[H]` | `H` | `H·IN + H + H·H` |
//! | 5 | `W3` | `[OUT][H]` | `OUT·H` | `H·IN + 2H + H·H` |
//! | 6 | `b3` | `[OUT]` | `OUT` | `H·IN + 2H + H·H + OUT·H` |
//!
//! `PARAM_COUNT = H·IN + H + H·H + H + OUT·H + OUT` (64 → 64 → 64 → 7: 8 775 values, 35 100
//! bytes). [`Mlp::LAYOUT`] lists the same offsets for writers.
//!
//! # The computation (what the trainer must reproduce for bit-equal results)
//!
//! ```text
//!   h1[j]  = tanh(dot(W1[j], x)  + b1[j])      j < H
//!   h2[j]  = tanh(dot(W2[j], h1) + b2[j])      j < H
//!   out[k] =      dot(W3[k], h2) + b3[k]       k < OUT
//! ```
//!
//! with [`dot`](super::dot::dot) (eight partial sums in a fixed order) and
//! [`tanh`](super::activation::tanh()), every operation a separately rounded f32 operation.

use super::activation::tanh;
use super::dot::{Partial, combine, partial};
use super::params::{LeF32s, ParamError, Tensor};

/// Where one tensor sits in an MLP parameter blob, in `f32` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TensorSpan {
    /// The tensor.
    pub tensor: Tensor,
    /// First value's index in the blob.
    pub offset: usize,
    /// Number of values.
    pub len: usize,
}

/// A `IN → H → H → OUT` tanh MLP whose weights are read in place from the parameter bytes
/// (see the [module documentation](self) for the layout); it holds six validated views, no
/// copy of any weight.
///
/// Once [`Mlp::from_le_bytes`] returned `Ok`, [`Mlp::forward`] cannot panic and every weight is
/// finite. All three dimensions must be positive (checked at compile time).
#[derive(Clone, Copy, Debug)]
pub struct Mlp<'a, const IN: usize, const H: usize, const OUT: usize> {
    w1: LeF32s<'a>,
    b1: LeF32s<'a>,
    w2: LeF32s<'a>,
    b2: LeF32s<'a>,
    w3: LeF32s<'a>,
    b3: LeF32s<'a>,
}

/// The working memory of one forward pass, owned by the caller: the two hidden layers'
/// activations and the partial sums of one block of rows (`2·H + 72` floats). A policy object
/// stays read-only, and one scratch serves every policy of width `H` in turn.
#[derive(Clone, Debug, PartialEq)]
pub struct MlpScratch<const H: usize> {
    h1: [f32; H],
    h2: [f32; H],
    part: [Partial; BLOCK],
}

/// Rows per block in a layer (see `dense`): 8 rows of partial sums are 288 bytes of scratch.
const BLOCK: usize = 8;

impl<const H: usize> MlpScratch<H> {
    /// Zeroed activations.
    pub const fn new() -> Self {
        Self { h1: [0.0; H], h2: [0.0; H], part: [Partial::ZERO; BLOCK] }
    }

    /// First hidden layer's activations of the last forward pass.
    pub fn hidden1(&self) -> &[f32; H] {
        &self.h1
    }

    /// Second hidden layer's activations of the last forward pass.
    pub fn hidden2(&self) -> &[f32; H] {
        &self.h2
    }
}

impl<const H: usize> Default for MlpScratch<H> {
    fn default() -> Self {
        Self::new()
    }
}

impl<'a, const IN: usize, const H: usize, const OUT: usize> Mlp<'a, IN, H, OUT> {
    /// Number of `f32` parameters: `H·IN + H + H·H + H + OUT·H + OUT`.
    pub const PARAM_COUNT: usize = H * IN + H + H * H + H + OUT * H + OUT;

    /// Size of the parameter blob in bytes (`4 · PARAM_COUNT`).
    pub const PARAM_BYTES: usize = 4 * Self::PARAM_COUNT;

    /// The six tensors in blob order, with offsets and lengths in `f32` values.
    pub const LAYOUT: [TensorSpan; 6] = {
        let (w1, b1, w2, b2, w3) = (H * IN, H, H * H, H, OUT * H);
        [
            TensorSpan { tensor: Tensor::W1, offset: 0, len: w1 },
            TensorSpan { tensor: Tensor::B1, offset: w1, len: b1 },
            TensorSpan { tensor: Tensor::W2, offset: w1 + b1, len: w2 },
            TensorSpan { tensor: Tensor::B2, offset: w1 + b1 + w2, len: b2 },
            TensorSpan { tensor: Tensor::W3, offset: w1 + b1 + w2 + b2, len: w3 },
            TensorSpan { tensor: Tensor::B3, offset: w1 + b1 + w2 + b2 + w3, len: OUT },
        ]
    };

    /// Compile-time guard: a zero dimension would make a row zero-sized.
    const DIMS_POSITIVE: () = assert!(IN > 0 && H > 0 && OUT > 0, "Mlp dimensions must be positive");

    /// Validates `params` (exactly [`Self::PARAM_BYTES`] bytes, every value finite) and borrows
    /// it. Errors: [`ParamError::WrongLength`] for [`Tensor::MlpParams`], or
    /// [`ParamError::NonFinite`] naming the tensor and the flat index inside it.
    pub fn from_le_bytes(params: &'a [u8]) -> Result<Self, ParamError> {
        let () = Self::DIMS_POSITIVE;
        if params.len() != Self::PARAM_BYTES {
            return Err(ParamError::WrongLength {
                tensor: Tensor::MlpParams,
                expected: Self::PARAM_BYTES,
                found: params.len(),
            });
        }
        let mut rest = params;
        let mut views = [None; 6];
        for (view, span) in views.iter_mut().zip(Self::LAYOUT) {
            let bytes = span.len.saturating_mul(4);
            // Cannot fail after the total length check; reported as that tensor's length if it did.
            let (head, tail) = rest.split_at_checked(bytes).ok_or(ParamError::WrongLength {
                tensor: span.tensor,
                expected: bytes,
                found: rest.len(),
            })?;
            *view = Some(LeF32s::new(span.tensor, head, span.len)?);
            rest = tail;
        }
        match views {
            [Some(w1), Some(b1), Some(w2), Some(b2), Some(w3), Some(b3)] => {
                Ok(Self { w1, b1, w2, b2, w3, b3 })
            }
            // Unreachable: the loop fills all six or returns.
            _ => Err(ParamError::WrongLength {
                tensor: Tensor::MlpParams,
                expected: Self::PARAM_BYTES,
                found: params.len(),
            }),
        }
    }

    /// One deterministic forward pass: the mean action for the (normalised) observation `x`.
    /// Hidden activations are left in `scratch`.
    ///
    /// Non-finite entries in `x` may give NaN or ±∞ in the output (never a panic); the controller
    /// feeds only
    /// [`Normalizer`](super::Normalizer) output, which is finite, and
    /// [`ActionDecoder`](super::ActionDecoder) reports any non-finite mean action.
    pub fn forward(&self, x: &[f32; IN], scratch: &mut MlpScratch<H>) -> [f32; OUT] {
        let MlpScratch { h1, h2, part } = scratch;
        dense(self.w1.words(), self.b1.words(), x, h1, part);
        activate(h1);
        dense(self.w2.words(), self.b2.words(), h1, h2, part);
        activate(h2);
        let mut out = [0.0f32; OUT];
        dense(self.w3.words(), self.b3.words(), h2, &mut out, part);
        out
    }

    /// The view of one of the six tensors (`None` for tensors that are not part of an MLP).
    pub fn tensor(&self, tensor: Tensor) -> Option<LeF32s<'a>> {
        match tensor {
            Tensor::W1 => Some(self.w1),
            Tensor::B1 => Some(self.b1),
            Tensor::W2 => Some(self.w2),
            Tensor::B2 => Some(self.b2),
            Tensor::W3 => Some(self.w3),
            Tensor::B3 => Some(self.b3),
            _ => None,
        }
    }
}

/// `y[o] = dot(w[o], x) + b[o]` for the `N_OUT` rows of `w` (`N_OUT · N_IN` words, `N_OUT` bias
/// words, as validated by [`Mlp::from_le_bytes`]; shorter views would leave trailing outputs
/// untouched rather than panic).
///
/// Rows go in blocks of [`BLOCK`]: first the partial sums of each row are stored to `part`,
/// then combined. Two code-generation aids, neither of which changes a bit of the result (the
/// summation order is [`partial`] then [`combine`], whatever the schedule):
/// - the stores of eight contiguous lane sums are what lets LLVM's SLP vectoriser see the eight
///   lanes as two 4-wide (or one 8-wide) vector chains; combined on the spot it pairs lanes
///   2-wide from the reduction tree;
/// - `black_box(row)` keeps the loop vectoriser from vectorising *across* rows instead (four
///   rows per register, every weight loaded by a scalar gather), which it does otherwise in
///   some inlining contexts and which is twice as slow. It is an empty `asm` block: no
///   instruction on either target.
///
/// Measured on the build host, 64 → 64 → 64 → 7: 2.0 µs as a plain loop nest, 1.2 µs with the
/// barrier alone, 1.1 µs with both (the criterion median of `cargo bench --bench policy`).
#[inline(always)]
fn dense<const N_IN: usize, const N_OUT: usize>(
    w: &[[u8; 4]],
    b: &[[u8; 4]],
    x: &[f32; N_IN],
    y: &mut [f32; N_OUT],
    part: &mut [Partial; BLOCK],
) {
    let (rows, _) = w.as_chunks::<N_IN>();
    for ((ys, rs), bs) in y.chunks_mut(BLOCK).zip(rows.chunks(BLOCK)).zip(b.chunks(BLOCK)) {
        for (p, row) in part.iter_mut().zip(rs) {
            *p = partial(core::hint::black_box(row), x);
        }
        for ((out, p), bias) in ys.iter_mut().zip(part.iter()).zip(bs) {
            *out = combine(p) + f32::from_le_bytes(*bias);
        }
    }
}

#[inline(always)]
fn activate<const N: usize>(h: &mut [f32; N]) {
    for v in h.iter_mut() {
        *v = tanh(*v);
    }
}
