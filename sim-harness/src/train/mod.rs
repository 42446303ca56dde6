//! Offline multi-agent PPO (the paper's Table 1): per agent an actor and a critic, agents share
//! actions through the observation, GAE, the clipped surrogate, a value loss and an entropy
//! bonus, Adam with a linearly decaying learning rate, gradient-norm clipping, advantages
//! normalised per mini-batch, orthogonal initialisation, a state-independent log-std and
//! observation normalisation that is frozen into the exported bundle.
//!
//! - [`net`]: the MLP, forward and backward over a batch with a fixed loop order; its forward
//!   pass is the controller's (same `dot`, same `tanh`), so an exported policy gives the
//!   trainer's deterministic actions bit for bit.
//! - [`adam`]: the optimiser.
//! - [`ppo`]: GAE and the loss pieces.
//! - [`config`]: the per-task TOML configuration.
//! - [`trainer`]: rollouts from the vectorised environments and updates.
//! - [`checkpoint`]: what is saved and exported.
//! - [`curves`]: learning curves from a training log, as a PNG.

pub mod adam;
pub mod checkpoint;
pub mod config;
pub mod curves;
pub mod net;
pub mod ppo;
pub mod trainer;
