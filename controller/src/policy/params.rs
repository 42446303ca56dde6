//! Zero-copy views over little-endian `f32` parameter bytes, and the errors that say which
//! tensor and which entry of a bundle is wrong.
//!
//! Weights stay where the bundle put them (in flash on the microcontroller: two 64 → 64 → 64 → 7
//! policies are 69 KiB of parameters, more than the whole 64 KiB RAM budget of a two-arm
//! controller). A [`LeF32s`] is a checked `&[u8]`: once [`LeF32s::new`] returned `Ok`, every value
//! is finite and no accessor can panic. Values are decoded with `f32::from_le_bytes` on each read,
//! which is a plain (unaligned) load on little-endian targets, so the bytes need no alignment.

use core::fmt;

/// Which tensor of a policy's parameters an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Tensor {
    /// The whole MLP parameter blob (only its total length is checked under this name).
    MlpParams,
    /// First layer weights, `[H][IN]`.
    W1,
    /// First layer bias, `[H]`.
    B1,
    /// Second layer weights, `[H][H]`.
    W2,
    /// Second layer bias, `[H]`.
    B2,
    /// Output layer weights, `[OUT][H]`.
    W3,
    /// Output layer bias, `[OUT]`.
    B3,
    /// Observation mean, `[IN]`, frozen at export.
    ObsMean,
    /// Observation standard deviation, `[IN]`, frozen at export (must be > 0).
    ObsStd,
    /// Action scale, `[OUT]` (must be > 0).
    ActionScale,
}

impl Tensor {
    /// The tensor's name as the bundle format and the trainer spell it.
    pub const fn name(self) -> &'static str {
        match self {
            Self::MlpParams => "mlp_params",
            Self::W1 => "w1",
            Self::B1 => "b1",
            Self::W2 => "w2",
            Self::B2 => "b2",
            Self::W3 => "w3",
            Self::B3 => "b3",
            Self::ObsMean => "obs_mean",
            Self::ObsStd => "obs_std",
            Self::ActionScale => "action_scale",
        }
    }
}

impl fmt::Display for Tensor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why parameter bytes were refused. Indices are flat, row-major indices into the tensor
/// (`W[r][c]` is index `r * cols + c`), counted in `f32` values, not bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ParamError {
    /// The byte length is not `4 ×` the tensor's value count.
    WrongLength {
        /// The tensor.
        tensor: Tensor,
        /// Expected length in bytes (`usize::MAX` if `4 ×` the count overflows).
        expected: usize,
        /// Length found, in bytes.
        found: usize,
    },
    /// A value is NaN or infinite.
    NonFinite {
        /// The tensor.
        tensor: Tensor,
        /// Flat index of the first bad value.
        index: usize,
    },
    /// A value that must be strictly positive (a standard deviation, an action scale) is not.
    NotPositive {
        /// The tensor.
        tensor: Tensor,
        /// Flat index of the first bad value.
        index: usize,
    },
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::WrongLength { tensor, expected, found } => {
                write!(f, "tensor {tensor}: expected {expected} bytes, found {found}")
            }
            Self::NonFinite { tensor, index } => write!(f, "tensor {tensor}: value {index} is not finite"),
            Self::NotPositive { tensor, index } => {
                write!(f, "tensor {tensor}: value {index} must be > 0")
            }
        }
    }
}

impl core::error::Error for ParamError {}

/// A validated, read-only view of `len()` little-endian `f32` values, borrowed from the bundle
/// bytes (no copy). Every value is finite.
#[derive(Clone, Copy)]
pub struct LeF32s<'a> {
    words: &'a [[u8; 4]],
    tensor: Tensor,
}

impl<'a> LeF32s<'a> {
    /// Checks that `bytes` holds exactly `expected_count` little-endian `f32` values, all finite.
    /// Errors name `tensor` and the first bad index.
    pub fn new(tensor: Tensor, bytes: &'a [u8], expected_count: usize) -> Result<Self, ParamError> {
        let expected = expected_count.saturating_mul(4);
        let (words, rest) = bytes.as_chunks::<4>();
        if bytes.len() != expected || !rest.is_empty() {
            return Err(ParamError::WrongLength { tensor, expected, found: bytes.len() });
        }
        if let Some(index) = words.iter().position(|w| !f32::from_le_bytes(*w).is_finite()) {
            return Err(ParamError::NonFinite { tensor, index });
        }
        Ok(Self { words, tensor })
    }

    /// As [`LeF32s::new`], and every value must be `> 0` ([`ParamError::NotPositive`]).
    pub fn positive(tensor: Tensor, bytes: &'a [u8], expected_count: usize) -> Result<Self, ParamError> {
        let view = Self::new(tensor, bytes, expected_count)?;
        // `!(v > 0.0)` rather than `v <= 0.0`: NaN is already refused, but the habit costs nothing.
        match view.iter().position(|v| !(v > 0.0)) {
            Some(index) => Err(ParamError::NotPositive { tensor, index }),
            None => Ok(view),
        }
    }

    /// The tensor this view was checked as.
    pub fn tensor(&self) -> Tensor {
        self.tensor
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.words.len()
    }

    /// `true` if the view holds no values.
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    /// Value `index`, or `None` past the end.
    pub fn get(&self, index: usize) -> Option<f32> {
        self.words.get(index).map(|w| f32::from_le_bytes(*w))
    }

    /// The values in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = f32> + DoubleEndedIterator + 'a {
        self.words.iter().map(|w| f32::from_le_bytes(*w))
    }

    /// The raw 4-byte words (for the forward pass, which reads them in its own order).
    pub fn words(&self) -> &'a [[u8; 4]] {
        self.words
    }

    /// The underlying bytes, exactly as borrowed.
    pub fn as_bytes(&self) -> &'a [u8] {
        self.words.as_flattened()
    }
}

impl fmt::Debug for LeF32s<'_> {
    /// Tensor and length only: a weight tensor is thousands of values.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LeF32s").field("tensor", &self.tensor).field("len", &self.len()).finish()
    }
}

/// The output buffer given to [`write_le_f32s`] is too short.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct BufferTooSmall {
    /// Bytes needed (`4 ×` the number of values).
    pub needed: usize,
    /// Bytes available.
    pub available: usize,
}

impl fmt::Display for BufferTooSmall {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "buffer too small: {} bytes needed, {} available", self.needed, self.available)
    }
}

impl core::error::Error for BufferTooSmall {}

/// Writes `values` as little-endian `f32` bytes to the start of `out` (the inverse of
/// [`LeF32s`], for tests and bundle writers); returns the number of bytes written, `4 ×
/// values.len()`. Nothing is written if `out` is too short. Values are written as they are
/// (non-finite ones too, so that tests can build bad blobs).
pub fn write_le_f32s(values: &[f32], out: &mut [u8]) -> Result<usize, BufferTooSmall> {
    let needed = values.len().saturating_mul(4);
    if out.len() < needed {
        return Err(BufferTooSmall { needed, available: out.len() });
    }
    let (words, _) = out.as_chunks_mut::<4>();
    for (w, v) in words.iter_mut().zip(values) {
        *w = v.to_le_bytes();
    }
    Ok(needed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_short_buffer() {
        let mut buf = [0u8; 12];
        assert_eq!(write_le_f32s(&[1.0, -2.5, 3.0e-3], &mut buf), Ok(12));
        let v = LeF32s::new(Tensor::B1, &buf, 3).unwrap();
        assert_eq!((v.get(0), v.get(1), v.get(2), v.get(3)), (Some(1.0), Some(-2.5), Some(3.0e-3), None));
        assert_eq!(v.as_bytes(), &buf[..]);
        assert_eq!(write_le_f32s(&[1.0; 4], &mut buf), Err(BufferTooSmall { needed: 16, available: 12 }));
    }
}
