//! Observation normalisation with the statistics frozen into the bundle at export.

use core::fmt;

use super::params::{LeF32s, ParamError, Tensor};

/// Normalised observations are clamped to `[-OBS_CLIP, OBS_CLIP]` (in standard deviations): an
/// observation ten sigma away from anything seen in training says nothing the network learned,
/// and the clamp keeps a wild sensor value from saturating every hidden unit.
pub const OBS_CLIP: f32 = 10.0;

/// A raw observation entry was NaN or infinite (the controller validates sensor frames first, so
/// this means an observation builder produced it; the cycle faults).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct NonFiniteInput {
    /// Index of the first non-finite entry.
    pub index: usize,
}

impl fmt::Display for NonFiniteInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "observation entry {} is not finite", self.index)
    }
}

impl core::error::Error for NonFiniteInput {}

/// `clamp((x − mean) / std, −OBS_CLIP, OBS_CLIP)` per entry, over two borrowed little-endian
/// `f32` blobs `mean` `[IN]` and `std` `[IN]`.
#[derive(Clone, Copy, Debug)]
pub struct Normalizer<'a, const IN: usize> {
    mean: LeF32s<'a>,
    std: LeF32s<'a>,
}

impl<'a, const IN: usize> Normalizer<'a, IN> {
    /// Validates both blobs: `IN` values each, all finite ([`Tensor::ObsMean`],
    /// [`Tensor::ObsStd`]), every `std > 0` ([`ParamError::NotPositive`]).
    pub fn new(mean: &'a [u8], std: &'a [u8]) -> Result<Self, ParamError> {
        Ok(Self {
            mean: LeF32s::new(Tensor::ObsMean, mean, IN)?,
            std: LeF32s::positive(Tensor::ObsStd, std, IN)?,
        })
    }

    /// The normalised observation. Exactly `(x − mean) / std` in f32 (a division, not a
    /// multiplication by a stored reciprocal: the trainer computes the same), then clamped.
    ///
    /// Every finite input gives a finite output (an overflow to ±∞ is clamped to ±`OBS_CLIP`);
    /// a non-finite input is refused with its index.
    pub fn apply(&self, raw: &[f32; IN]) -> Result<[f32; IN], NonFiniteInput> {
        if let Some(index) = raw.iter().position(|x| !x.is_finite()) {
            return Err(NonFiniteInput { index });
        }
        let mut out = [0.0f32; IN];
        for (((o, &x), m), s) in out.iter_mut().zip(raw).zip(self.mean.iter()).zip(self.std.iter()) {
            let z = (x - m) / s;
            // `clamp`'s own check (min ≤ max, neither NaN) holds for these constants; `z` is
            // never NaN (finite operands, std > 0) and ±∞ clamps to ±OBS_CLIP.
            *o = z.clamp(-OBS_CLIP, OBS_CLIP);
        }
        Ok(out)
    }

    /// The frozen means.
    pub fn mean(&self) -> LeF32s<'a> {
        self.mean
    }

    /// The frozen standard deviations.
    pub fn std(&self) -> LeF32s<'a> {
        self.std
    }
}
