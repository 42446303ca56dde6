//! Fixed-size policy networks (step 4 of the control cycle): observation normalisation, the MLP
//! forward pass and action decoding, all over bundle bytes borrowed in place.
//!
//! ```text
//!   raw observation [IN]
//!     │  Normalizer::apply       clamp((x − mean) / std, ±10)   frozen statistics; Err if not finite
//!     ▼
//!   normalised observation [IN]
//!     │  Mlp::forward            tanh → tanh → linear           weights read in place (flash)
//!     ▼
//!   mean action [OUT]
//!     │  ActionDecoder::decode   tanh(mean) · scale             0 and reported if not finite
//!     ▼
//!   command [OUT]
//! ```
//!
//! - [`params`]: [`LeF32s`], a validated zero-copy view of little-endian `f32` bytes (weights stay
//!   in flash), [`ParamError`] saying which [`Tensor`] and which index is wrong, and
//!   [`write_le_f32s`] for writers and tests.
//! - [`mlp`]: [`Mlp`], `IN → H → H → OUT`, and the parameter layout (a contract with the bundle
//!   format and the trainer, tabulated there).
//! - [`dot`](mod@dot): dot products with eight partial sums in a fixed order (same bits everywhere,
//!   vectorisable).
//! - [`activation`]: [`tanh`], the same function on every target, which the trainer calls too.
//! - [`normalize`]: [`Normalizer`]; [`action`]: [`ActionDecoder`].
//!
//! Nothing here allocates, panics or reads global state; every loop runs over a const-generic
//! length. Same inputs give the same output bits on x86_64 and the Cortex-M4F, at every
//! optimisation level (golden hash in `controller/tests/policy.rs`).
//!
//! # Example
//!
//! ```
//! use marc_controller::policy::{ActionDecoder, Mlp, MlpScratch, Normalizer, write_le_f32s};
//!
//! // A 2 → 3 → 3 → 1 network, parameters in the bundle order W1 b1 W2 b2 W3 b3.
//! type Tiny<'a> = Mlp<'a, 2, 3, 1>;
//! let params = [0.5f32; Tiny::PARAM_COUNT];
//! let mut bytes = [0u8; Tiny::PARAM_BYTES];
//! write_le_f32s(&params, &mut bytes).unwrap();
//! let net = Tiny::from_le_bytes(&bytes).unwrap();
//!
//! let (mut mean, mut std, mut scale) = ([0u8; 8], [0u8; 8], [0u8; 4]);
//! write_le_f32s(&[1.0, 0.0], &mut mean).unwrap();
//! write_le_f32s(&[2.0, 4.0], &mut std).unwrap();
//! write_le_f32s(&[0.15], &mut scale).unwrap(); // rad per decision step
//! let norm = Normalizer::<2>::new(&mean, &std).unwrap();
//! let decoder = ActionDecoder::<1>::new(&scale).unwrap();
//!
//! let obs = norm.apply(&[3.0, -2.0]).unwrap(); // [1.0, -0.5]
//! let action = decoder.decode(&net.forward(&obs, &mut MlpScratch::new()));
//! assert!(action.is_clean() && action.command[0].abs() <= 0.15);
//! ```

pub mod action;
pub mod activation;
pub mod dot;
pub mod mlp;
pub mod normalize;
pub mod params;

pub use action::{ActionDecoder, DecodedAction};
pub use activation::{TANH_MAX_ABS_ERROR, tanh};
pub use dot::{LANES, dot};
pub use mlp::{Mlp, MlpScratch, TensorSpan};
pub use normalize::{NonFiniteInput, Normalizer, OBS_CLIP};
pub use params::{BufferTooSmall, LeF32s, ParamError, Tensor, write_le_f32s};
