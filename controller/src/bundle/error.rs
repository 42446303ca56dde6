//! Why a bundle was refused: each error says what is wrong and where.

use core::fmt;

use crate::policy::ParamError;
use crate::task::{AgentRole, TaskId};

/// A network dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    /// Observation (input) length.
    Observation,
    /// Hidden width.
    Hidden,
    /// Action (output) length.
    Action,
}

impl Dim {
    /// Its name in messages.
    pub const fn name(self) -> &'static str {
        match self {
            Dim::Observation => "observation length",
            Dim::Hidden => "hidden width",
            Dim::Action => "action length",
        }
    }
}

/// A bundle that cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub enum BundleError {
    /// Fewer bytes than the header or the declared payload needs.
    Truncated {
        /// Bytes needed.
        needed: usize,
        /// Bytes present.
        available: usize,
    },
    /// Not a MARC bundle.
    BadMagic {
        /// The first eight bytes found.
        found: [u8; 8],
    },
    /// A format version this reader does not know.
    UnsupportedVersion {
        /// Version in the file.
        found: u16,
        /// The version this reader reads.
        supported: u16,
    },
    /// Header flags this reader does not know (reserved, must be zero).
    UnsupportedFlags {
        /// Flags in the file.
        found: u16,
    },
    /// The payload was written with a different layout of the same version.
    SchemaMismatch {
        /// Schema hash in the file.
        found: u32,
        /// This reader's schema hash.
        expected: u32,
    },
    /// Bytes after the declared payload.
    TrailingBytes {
        /// Header plus declared payload, bytes.
        declared: usize,
        /// Bytes present.
        available: usize,
    },
    /// The payload's CRC-32 does not match the header's.
    CrcMismatch {
        /// CRC in the header.
        stored: u32,
        /// CRC of the payload as read.
        computed: u32,
    },
    /// The payload does not decode (postcard), or decodes with bytes left over.
    Malformed {
        /// What the decoder said.
        reason: &'static str,
    },
    /// Trained for another robot.
    RobotModelMismatch {
        /// Robot-model hash in the bundle.
        found: u32,
        /// This controller's robot-model hash.
        expected: u32,
    },
    /// The agents do not match the task's (`None`: missing or extra).
    WrongAgents {
        /// The bundle's task.
        task: TaskId,
        /// Position in the agent list.
        index: usize,
        /// What the task needs there.
        expected: Option<AgentRole>,
        /// What the bundle has there.
        found: Option<AgentRole>,
    },
    /// A network dimension differs from the compiled network's.
    DimsMismatch {
        /// The agent.
        agent: AgentRole,
        /// Which dimension.
        dim: Dim,
        /// The compiled size.
        expected: usize,
        /// The bundle's.
        found: usize,
    },
    /// A tensor was refused by the policy runtime's checks: wrong length, a NaN or infinite
    /// value, or a standard deviation or action scale not > 0 (with the tensor and index).
    Tensor {
        /// The agent.
        agent: AgentRole,
        /// What is wrong, and where in which tensor.
        error: ParamError,
    },
    /// An arm's action scale lets a joint move faster than its speed limit over one decision
    /// period.
    ActionScaleTooLarge {
        /// The agent.
        agent: AgentRole,
        /// Joint (action entry) index.
        index: usize,
        /// The scale, rad per decision step.
        value: f32,
        /// Speed limit × decision period, rad.
        max: f32,
    },
    /// A scalar parameter is outside its allowed range (or not finite).
    OutOfRange {
        /// The parameter.
        parameter: &'static str,
        /// Its value.
        value: f32,
        /// Smallest allowed.
        min: f32,
        /// Largest allowed.
        max: f32,
    },
}

impl fmt::Display for BundleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BundleError::Truncated { needed, available } => {
                write!(f, "bundle truncated: needs {needed} bytes, has {available}")
            }
            BundleError::BadMagic { found } => write!(f, "not a MARC bundle: magic {found:02x?}"),
            BundleError::UnsupportedVersion { found, supported } => {
                write!(f, "bundle format version {found} is not supported (this reader: {supported})")
            }
            BundleError::UnsupportedFlags { found } => write!(f, "unknown bundle header flags {found:#06x}"),
            BundleError::SchemaMismatch { found, expected } => write!(
                f,
                "bundle schema {found:#010x} differs from this reader's {expected:#010x} (written by another build)"
            ),
            BundleError::TrailingBytes { declared, available } => {
                write!(
                    f,
                    "{} bytes after the declared payload ({declared} declared, {available} present)",
                    available - declared
                )
            }
            BundleError::CrcMismatch { stored, computed } => {
                write!(f, "payload CRC-32 {computed:#010x} does not match the header's {stored:#010x}")
            }
            BundleError::Malformed { reason } => write!(f, "payload does not decode: {reason}"),
            BundleError::RobotModelMismatch { found, expected } => {
                write!(f, "bundle is for robot model {found:#010x}, this controller has {expected:#010x}")
            }
            BundleError::WrongAgents { task, index, expected, found } => {
                let name = |r: &Option<AgentRole>| r.map_or("nothing", |r| r.name());
                write!(
                    f,
                    "task {task}: agent {index} should be {}, the bundle has {}",
                    name(expected),
                    name(found)
                )
            }
            BundleError::DimsMismatch { agent, dim, expected, found } => {
                write!(f, "{agent}: {} is {found}, the compiled network has {expected}", dim.name())
            }
            BundleError::Tensor { agent, error } => write!(f, "{agent}: {error}"),
            BundleError::ActionScaleTooLarge { agent, index, value, max } => write!(
                f,
                "{agent}: action scale [{index}] = {value} rad per decision step exceeds the speed limit's {max}"
            ),
            BundleError::OutOfRange { parameter, value, min, max } => {
                write!(f, "{parameter} = {value} is outside [{min}, {max}]")
            }
        }
    }
}

impl core::error::Error for BundleError {}

/// Why a bundle could not be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteError {
    /// The output buffer is too small.
    BufferTooSmall,
    /// The payload does not serialise.
    Serialize,
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteError::BufferTooSmall => f.write_str("output buffer too small for the bundle"),
            WriteError::Serialize => f.write_str("bundle payload does not serialise"),
        }
    }
}

impl core::error::Error for WriteError {}
