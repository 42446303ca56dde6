//! Action decoding: the network's mean action squashed by [`tanh`] and scaled to a command.
//!
//! `command[j] = tanh(mean[j]) · scale[j]`, so `|command[j]| ≤ scale[j]` always. For an arm the
//! command is a joint increment over one decision step, in rad, and `scale[j]` is joint `j`'s
//! speed limit (rad/s) times the decision period (0.1 s); for the wheel agent it is a steer angle
//! (rad) or a wheel speed (rad/s) and the scale its limit.

use super::activation::tanh;
use super::params::{LeF32s, ParamError, Tensor};

/// Scales `tanh(mean)` to commands, over a borrowed little-endian `f32` blob `scale` `[OUT]`.
#[derive(Clone, Copy, Debug)]
pub struct ActionDecoder<'a, const OUT: usize> {
    scale: LeF32s<'a>,
}

/// A decoded command and what was wrong with the mean action it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecodedAction<const OUT: usize> {
    /// `tanh(mean[j]) · scale[j]`; `0.0` (no motion) where `mean[j]` was not finite.
    pub command: [f32; OUT],
    /// Index of the first non-finite mean-action entry (the controller then faults).
    pub first_non_finite: Option<usize>,
    /// Number of non-finite mean-action entries.
    pub non_finite_count: usize,
}

impl<const OUT: usize> DecodedAction<OUT> {
    /// `true` if every mean-action entry was finite.
    pub fn is_clean(&self) -> bool {
        self.non_finite_count == 0
    }
}

impl<'a, const OUT: usize> ActionDecoder<'a, OUT> {
    /// Validates `scale`: `OUT` values, finite, `> 0` ([`Tensor::ActionScale`]).
    pub fn new(scale: &'a [u8]) -> Result<Self, ParamError> {
        Ok(Self { scale: LeF32s::positive(Tensor::ActionScale, scale, OUT)? })
    }

    /// The command for one mean action; never NaN, `|command[j]| ≤ scale[j]`.
    pub fn decode(&self, mean: &[f32; OUT]) -> DecodedAction<OUT> {
        let mut command = [0.0f32; OUT];
        let mut first_non_finite = None;
        let mut non_finite_count = 0usize;
        for (j, ((c, &m), s)) in command.iter_mut().zip(mean).zip(self.scale.iter()).enumerate() {
            if m.is_finite() {
                // |tanh| ≤ 1 and rounding is monotone, so the product never exceeds `s`.
                *c = tanh(m) * s;
            } else {
                first_non_finite = first_non_finite.or(Some(j));
                non_finite_count = non_finite_count.saturating_add(1);
            }
        }
        DecodedAction { command, first_non_finite, non_finite_count }
    }

    /// The action scales.
    pub fn scale(&self) -> LeF32s<'a> {
        self.scale
    }
}
