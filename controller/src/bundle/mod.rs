//! The policy bundle: the file the controller loads (policy-export writes it).
//!
//! A fixed 24-byte little-endian header (magic, format version, flags, schema hash, payload
//! length, payload CRC-32) and a postcard payload: task, robot-model hash, timing, one record
//! per agent (dimensions and f32 tensors, borrowed: nothing is copied out of flash), the safety
//! filter's and the phase machine's parameters. `controller/BUNDLE.md` is the specification.
//!
//! - [`format`]: the layout, the schema hash, the robot-model hash, the payload types;
//! - [`load`]: [`Bundle::parse`], every check with a precise [`BundleError`];
//! - [`write`](mod@write): [`write_bundle`] for the exporter and tests;
//! - [`crc32`]: the IEEE CRC-32.

pub mod crc32;
pub mod error;
pub mod format;
pub mod load;
pub mod write;

pub use error::{BundleError, Dim, WriteError};
pub use format::{
    AgentRecord, BundlePayload, FORMAT_VERSION, FilterParams, HEADER_LEN, MAGIC, PhaseParams, SCHEMA_HASH,
    SHIPPED_ROBOT_MODEL_HASH, robot_model_hash,
};
pub use load::{Bundle, LoadContext, param_count};
pub use write::{bundle_len, write_bundle};
