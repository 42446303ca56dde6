//! Why a checkpoint was not exported: each error says what is wrong and where.

use std::fmt;
use std::path::PathBuf;

use marc_controller::ControllerError;
use marc_controller::bundle::{BundleError, WriteError};
use marc_controller::policy::Tensor;
use marc_controller::task::{AgentRole, TaskId};

/// A checkpoint that cannot be read or exported, or a bundle the controller refused.
///
/// Tensor indices are flat, row-major indices into the named tensor, counted in `f32` values
/// (`W[r][c]` is `r · cols + c`); for the actor's six tensors `actor_index` is the same value's
/// index in the checkpoint's whole `actor` vector.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ExportError {
    /// The checkpoint file could not be read.
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        message: String,
    },
    /// The checkpoint file is not valid checkpoint JSON.
    Json {
        /// The file.
        path: PathBuf,
        /// Line of the error (1-based; 0 if unknown).
        line: usize,
        /// Column of the error (1-based; 0 if unknown).
        column: usize,
        /// What the JSON reader said.
        message: String,
    },
    /// A checkpoint layout this exporter does not read.
    UnsupportedFormat {
        /// The checkpoint's `format`.
        found: u64,
        /// The format this exporter reads ([`crate::CHECKPOINT_FORMAT`]).
        supported: u32,
    },
    /// The checkpoint's task name is none of the four tasks.
    UnknownTask {
        /// The name found.
        name: String,
    },
    /// The checkpoint's agents are not the task's agents in bundle order ([`TaskId::agents`]).
    WrongAgents {
        /// The task.
        task: TaskId,
        /// Position in the agent list.
        index: usize,
        /// What the task needs there (`None`: nothing, the checkpoint has an extra agent).
        expected: Option<AgentRole>,
        /// The checkpoint's role string there (`None`: the checkpoint has too few agents).
        found: Option<String>,
    },
    /// The networks' hidden width is not the controller's compiled `POLICY_WIDTH`.
    HiddenWidth {
        /// The checkpoint's width.
        found: usize,
        /// The compiled width.
        compiled: usize,
    },
    /// The observation length is not the controller's compiled `OBS_DIM`.
    ObsDim {
        /// The checkpoint's observation length.
        found: usize,
        /// The compiled length.
        compiled: usize,
    },
    /// A tensor has the wrong number of values ([`Tensor::MlpParams`] is the whole actor).
    TensorLength {
        /// The agent.
        agent: AgentRole,
        /// The tensor.
        tensor: Tensor,
        /// Values needed.
        expected: usize,
        /// Values found.
        found: usize,
    },
    /// A value is NaN or infinite.
    NonFinite {
        /// The agent.
        agent: AgentRole,
        /// The tensor (`W1` … `B3` for the actor, `ObsMean`, `ObsStd`, `ActionScale`).
        tensor: Tensor,
        /// Flat index inside `tensor`.
        index: usize,
        /// For the actor's tensors: the index in the checkpoint's `actor` vector.
        actor_index: Option<usize>,
        /// The value.
        value: f32,
    },
    /// A standard deviation or an action scale is not > 0.
    NotPositive {
        /// The agent.
        agent: AgentRole,
        /// `ObsStd` or `ActionScale`.
        tensor: Tensor,
        /// Index inside the tensor.
        index: usize,
        /// The value.
        value: f32,
    },
    /// An action scale is larger than the controller allows: an arm joint's speed limit ×
    /// the decision period, a wheel steer angle π, a wheel speed 50 rad/s (the controller's
    /// own check, re-expressed).
    ActionScaleTooLarge {
        /// The agent.
        agent: AgentRole,
        /// Action entry (joint) index.
        index: usize,
        /// The scale.
        value: f32,
        /// The largest scale the controller accepts there.
        max: f32,
    },
    /// The controller refused the written bundle (`Bundle::parse`).
    Bundle(BundleError),
    /// The controller could not be built from the written bundle (`Controller::from_bytes`).
    Controller(ControllerError),
    /// The bundle could not be written (`write_bundle`).
    Write(WriteError),
}

/// A tensor's name in messages: the actor's tensors as `actor.w1` …, the whole actor `actor`.
pub(crate) fn tensor_name(tensor: Tensor) -> &'static str {
    match tensor {
        Tensor::MlpParams => "actor",
        Tensor::W1 => "actor.w1",
        Tensor::B1 => "actor.b1",
        Tensor::W2 => "actor.w2",
        Tensor::B2 => "actor.b2",
        Tensor::W3 => "actor.w3",
        Tensor::B3 => "actor.b3",
        other => other.name(),
    }
}

impl fmt::Display for ExportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExportError::Io { path, message } => write!(f, "{}: {message}", path.display()),
            ExportError::Json { path, line, column, message } => {
                write!(f, "{}:{line}:{column}: not a valid checkpoint: {message}", path.display())
            }
            ExportError::UnsupportedFormat { found, supported } => write!(
                f,
                "checkpoint format {found} is not supported (this exporter reads format {supported})"
            ),
            ExportError::UnknownTask { name } => {
                let names: Vec<&str> = TaskId::ALL.iter().map(|t| t.name()).collect();
                write!(f, "unknown task {name:?} (tasks: {})", names.join(", "))
            }
            ExportError::WrongAgents { task, index, expected, found } => {
                let expected = expected.map_or_else(
                    || format!("nothing (the task has {} agents)", task.agents().len()),
                    |r| r.name().to_string(),
                );
                let found = found.as_ref().map_or_else(|| "nothing".to_string(), |r| format!("{r:?}"));
                write!(f, "task {task}: agent {index} should be {expected}, the checkpoint has {found}")
            }
            ExportError::HiddenWidth { found, compiled } => write!(
                f,
                "trained with width {found}, the controller is compiled for {compiled} (POLICY_WIDTH)"
            ),
            ExportError::ObsDim { found, compiled } => write!(
                f,
                "trained with observation length {found}, the controller is compiled for {compiled} (OBS_DIM)"
            ),
            ExportError::TensorLength { agent, tensor, expected, found } => {
                write!(f, "{agent}: {} has {found} values, expected {expected}", tensor_name(*tensor))
            }
            ExportError::NonFinite { agent, tensor, index, actor_index, value } => {
                write!(f, "{agent}: {}[{index}]", tensor_name(*tensor))?;
                if let Some(a) = actor_index {
                    write!(f, " (actor[{a}])")?;
                }
                write!(f, " is {value}, not finite")
            }
            ExportError::NotPositive { agent, tensor, index, value } => {
                write!(f, "{agent}: {}[{index}] = {value} must be > 0", tensor_name(*tensor))
            }
            ExportError::ActionScaleTooLarge { agent, index, value, max } => {
                let what = match agent {
                    AgentRole::LeftArm | AgentRole::RightArm => {
                        "the joint's speed limit × the decision period, rad"
                    }
                    AgentRole::Wheels if *index < 4 => "the steer-angle limit, rad",
                    AgentRole::Wheels => "the wheel-speed limit, rad/s",
                };
                write!(f, "{agent}: action_scale[{index}] = {value} exceeds {what}: {max}")
            }
            ExportError::Bundle(e) => write!(f, "the controller refuses the bundle: {e}"),
            ExportError::Controller(e) => write!(f, "the controller refuses the bundle: {e}"),
            ExportError::Write(e) => write!(f, "writing the bundle: {e}"),
        }
    }
}

impl std::error::Error for ExportError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ExportError::Bundle(e) => Some(e),
            ExportError::Controller(e) => Some(e),
            ExportError::Write(e) => Some(e),
            _ => None,
        }
    }
}
