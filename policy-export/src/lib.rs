//! # marc-export: training checkpoint → controller bundle
//!
//! The bridge between the trainer (`marc_sim::train`) and the firmware (`marc_controller`):
//!
//! ```text
//!   checkpoint JSON ──read_checkpoint──▶ Checkpoint ──export──▶ bundle bytes ──inspect──▶ report
//!                                          │ checked here: task, agents, widths,
//!                                          │ tensor lengths, finite values, std / scale > 0
//!                                          ▼
//!                        marc_controller::bundle::write_bundle, then Bundle::parse and
//!                        Controller::from_bytes on the written bytes: the controller's own
//!                        checks are the last word (timing, action-scale limits, ranges)
//! ```
//!
//! - [`read_checkpoint`]: a checkpoint file (`marc_sim::train::checkpoint`, JSON) with file and
//!   JSON errors located (path, line, column) and the checkpoint format checked first;
//! - [`export()`]: validates a [`Checkpoint`] and writes the bundle of `controller/BUNDLE.md`;
//!   every refusal is an [`ExportError`] naming what and where (agent, tensor, index);
//! - [`inspect()`]: reads any byte string as a bundle and reports its header, its contents and
//!   the controller's verdict ([`Inspection`], or an [`InspectError`] that still carries what
//!   could be read);
//! - [`fixture`]: seeded random (untrained) checkpoints for tests and demos.
//!
//! What is exported per agent: the actor (`OBS_DIM → POLICY_WIDTH → POLICY_WIDTH →
//! action_dim`, the controller's parameter layout), `obs_mean`, `obs_std` and `action_scale`,
//! bit for bit as the checkpoint holds them (f32). The critic, the log-std, the optimiser
//! state and the running observation statistics stay in the checkpoint and are not checked
//! here. The safety filter and phase machine parameters are the controller's defaults
//! (`FilterParams::DEFAULT`, `PhaseParams::DEFAULT`).
#![deny(unsafe_code)]
#![warn(missing_docs)]

mod error;
mod export;
pub mod fixture;
mod inspect;

pub use error::ExportError;
pub use export::{export, read_checkpoint};
pub use inspect::{AgentSummary, Contents, Header, InspectError, Inspection, Refusal, inspect};

/// The checkpoint types this crate reads (defined by the trainer).
pub use marc_sim::train::checkpoint::{AgentCheckpoint, CHECKPOINT_FORMAT, Checkpoint};
