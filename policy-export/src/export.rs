//! Checkpoint → bundle: the checks that need the checkpoint's own names and indices, then the
//! controller's writer, then the controller's reader and constructor on the written bytes.

use std::path::Path;

use marc_controller::Controller;
use marc_controller::ControllerError;
use marc_controller::bundle::{
    AgentRecord, Bundle, BundleError, BundlePayload, FilterParams, PhaseParams, SHIPPED_ROBOT_MODEL_HASH,
    bundle_len, param_count, write_bundle,
};
use marc_controller::policy::{Mlp, Tensor, TensorSpan};
use marc_controller::task::{
    ARM_ACTION_DIM, AgentRole, MAX_AGENTS, OBS_DIM, POLICY_WIDTH, TaskId, WHEEL_ACTION_DIM,
};

use crate::error::ExportError;
use crate::{AgentCheckpoint, CHECKPOINT_FORMAT, Checkpoint};

// The record's dimensions are u16 on the wire (checked at compile time).
const fn wire_dim(n: usize) -> u16 {
    assert!(n <= u16::MAX as usize, "a network dimension does not fit the bundle's u16");
    n as u16
}
const OBS_DIM_WIRE: u16 = wire_dim(OBS_DIM);
const POLICY_WIDTH_WIRE: u16 = wire_dim(POLICY_WIDTH);
const ARM_ACTION_DIM_WIRE: u16 = wire_dim(ARM_ACTION_DIM);
const WHEEL_ACTION_DIM_WIRE: u16 = wire_dim(WHEEL_ACTION_DIM);

/// Reads a checkpoint JSON file (`marc_sim::train::checkpoint`).
///
/// Errors: [`ExportError::Io`] (the file), [`ExportError::Json`] (with line and column),
/// [`ExportError::UnsupportedFormat`] (a `format` other than [`CHECKPOINT_FORMAT`], reported
/// as such even when the rest of the file has another layout).
pub fn read_checkpoint(path: impl AsRef<Path>) -> Result<Checkpoint, ExportError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)
        .map_err(|e| ExportError::Io { path: path.to_path_buf(), message: e.to_string() })?;
    let json_error = |e: serde_json::Error| {
        // serde_json's message ends in " at line L column C": the error carries those itself.
        let text = e.to_string();
        let suffix = format!(" at line {} column {}", e.line(), e.column());
        let message = text.strip_suffix(&suffix).unwrap_or(&text).to_string();
        ExportError::Json { path: path.to_path_buf(), line: e.line(), column: e.column(), message }
    };
    match serde_json::from_str::<Checkpoint>(&text) {
        Ok(checkpoint) => {
            check_format(u64::from(checkpoint.format))?;
            Ok(checkpoint)
        }
        Err(error) => {
            // A file of another format version may not even have this layout: say so rather
            // than name the first field that differs.
            if let Ok(value) = serde_json::from_str::<serde_json::Value>(&text)
                && let Some(format) = value.get("format").and_then(serde_json::Value::as_u64)
            {
                check_format(format)?;
            }
            Err(json_error(error))
        }
    }
}

fn check_format(found: u64) -> Result<(), ExportError> {
    if found == u64::from(CHECKPOINT_FORMAT) {
        Ok(())
    } else {
        Err(ExportError::UnsupportedFormat { found, supported: CHECKPOINT_FORMAT })
    }
}

/// One agent's tensors as little-endian bytes, in the checkpoint's order.
struct Encoded {
    role: AgentRole,
    params: Vec<u8>,
    obs_mean: Vec<u8>,
    obs_std: Vec<u8>,
    action_scale: Vec<u8>,
}

fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Validates `checkpoint` and writes its controller bundle (`controller/BUNDLE.md`).
///
/// Checked here, in this order, each with its own [`ExportError`]: the checkpoint format, the
/// task name, the agents (the task's, in [`TaskId::agents`] order), the hidden width and the
/// observation length against the compiled `POLICY_WIDTH` and `OBS_DIM`, then per agent the
/// tensor lengths (actor: `param_count(OBS_DIM, POLICY_WIDTH, action_dim)` values), finite
/// values everywhere, `obs_std > 0` and `action_scale > 0`.
///
/// Then the bundle is written (robot model: the shipped robot's; filter and phase parameters:
/// the controller's defaults) and handed to the controller: [`Bundle::parse`] and
/// [`Controller::from_bytes`] must accept it, so nothing is returned that the controller would
/// refuse. Their refusals (timing ranges, action scales beyond the speed limits) come back as
/// [`ExportError::ActionScaleTooLarge`] or wrapped ([`ExportError::Bundle`],
/// [`ExportError::Controller`]).
pub fn export(checkpoint: &Checkpoint) -> Result<Vec<u8>, ExportError> {
    check_format(u64::from(checkpoint.format))?;
    let task = TaskId::from_name(&checkpoint.task)
        .ok_or_else(|| ExportError::UnknownTask { name: checkpoint.task.clone() })?;
    let roles = task.agents();
    for index in 0..roles.len().max(checkpoint.agents.len()) {
        let expected = roles.get(index).copied();
        let found = checkpoint.agents.get(index).map(|a| a.role.as_str());
        if expected.map(AgentRole::name) != found {
            return Err(ExportError::WrongAgents { task, index, expected, found: found.map(str::to_string) });
        }
    }
    if checkpoint.hidden != POLICY_WIDTH {
        return Err(ExportError::HiddenWidth { found: checkpoint.hidden, compiled: POLICY_WIDTH });
    }
    if checkpoint.obs_dim != OBS_DIM {
        return Err(ExportError::ObsDim { found: checkpoint.obs_dim, compiled: OBS_DIM });
    }
    let mut encoded = Vec::with_capacity(roles.len());
    for (&role, agent) in roles.iter().zip(&checkpoint.agents) {
        check_agent(role, agent)?;
        encoded.push(Encoded {
            role,
            params: le_bytes(&agent.actor),
            obs_mean: le_bytes(&agent.obs_mean),
            obs_std: le_bytes(&agent.obs_std),
            action_scale: le_bytes(&agent.action_scale),
        });
    }

    let mut agents = heapless::Vec::<AgentRecord<'_>, MAX_AGENTS>::new();
    for (index, e) in encoded.iter().enumerate() {
        let record = AgentRecord {
            role: e.role,
            obs_dim: OBS_DIM_WIRE,
            hidden_width: POLICY_WIDTH_WIRE,
            action_dim: match e.role {
                AgentRole::LeftArm | AgentRole::RightArm => ARM_ACTION_DIM_WIRE,
                AgentRole::Wheels => WHEEL_ACTION_DIM_WIRE,
            },
            params: &e.params,
            obs_mean: &e.obs_mean,
            obs_std: &e.obs_std,
            action_scale: &e.action_scale,
        };
        // Unreachable: a task has at most MAX_AGENTS agents and the list was checked above.
        agents.push(record).map_err(|r| ExportError::WrongAgents {
            task,
            index,
            expected: None,
            found: Some(r.role.name().to_string()),
        })?;
    }
    let payload = BundlePayload {
        task,
        robot_model_hash: SHIPPED_ROBOT_MODEL_HASH,
        control_period_s: checkpoint.control_period_s,
        decimation: checkpoint.decimation,
        agents,
        filter: FilterParams::DEFAULT,
        phase: PhaseParams::DEFAULT,
    };
    let mut bytes = vec![0u8; bundle_len(&payload).map_err(ExportError::Write)?];
    let written = write_bundle(&payload, &mut bytes).map_err(ExportError::Write)?;
    bytes.truncate(written);

    // The controller is the judge: what it refuses is not exported.
    Bundle::parse(&bytes).map_err(from_bundle_error)?;
    match Controller::from_bytes(&bytes) {
        Ok(_) => Ok(bytes),
        Err(ControllerError::Bundle(e)) => Err(from_bundle_error(e)),
        Err(e) => Err(ExportError::Controller(e)),
    }
}

/// The controller's refusal, re-expressed where the exporter has a more specific error.
fn from_bundle_error(e: BundleError) -> ExportError {
    match e {
        BundleError::ActionScaleTooLarge { agent, index, value, max } => {
            ExportError::ActionScaleTooLarge { agent, index, value, max }
        }
        other => ExportError::Bundle(other),
    }
}

/// The actor's six tensors for `role` (the controller's own layout table).
fn actor_layout(role: AgentRole) -> [TensorSpan; 6] {
    match role {
        AgentRole::LeftArm | AgentRole::RightArm => Mlp::<OBS_DIM, POLICY_WIDTH, ARM_ACTION_DIM>::LAYOUT,
        AgentRole::Wheels => Mlp::<OBS_DIM, POLICY_WIDTH, WHEEL_ACTION_DIM>::LAYOUT,
    }
}

fn check_len(agent: AgentRole, tensor: Tensor, values: &[f32], expected: usize) -> Result<(), ExportError> {
    if values.len() == expected {
        Ok(())
    } else {
        Err(ExportError::TensorLength { agent, tensor, expected, found: values.len() })
    }
}

fn check_finite(agent: AgentRole, tensor: Tensor, values: &[f32]) -> Result<(), ExportError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ExportError::NonFinite {
            agent,
            tensor,
            index,
            actor_index: None,
            value: values.get(index).copied().unwrap_or(f32::NAN),
        }),
        None => Ok(()),
    }
}

fn check_positive(agent: AgentRole, tensor: Tensor, values: &[f32]) -> Result<(), ExportError> {
    check_finite(agent, tensor, values)?;
    // `!(v > 0.0)`: NaN is refused above already, but the habit costs nothing.
    match values.iter().position(|&v| !(v > 0.0)) {
        Some(index) => Err(ExportError::NotPositive {
            agent,
            tensor,
            index,
            value: values.get(index).copied().unwrap_or(f32::NAN),
        }),
        None => Ok(()),
    }
}

fn check_agent(agent: AgentRole, a: &AgentCheckpoint) -> Result<(), ExportError> {
    let action_dim = agent.action_dim();
    check_len(agent, Tensor::MlpParams, &a.actor, param_count(OBS_DIM, POLICY_WIDTH, action_dim))?;
    check_len(agent, Tensor::ObsMean, &a.obs_mean, OBS_DIM)?;
    check_len(agent, Tensor::ObsStd, &a.obs_std, OBS_DIM)?;
    check_len(agent, Tensor::ActionScale, &a.action_scale, action_dim)?;
    if let Some(flat) = a.actor.iter().position(|v| !v.is_finite()) {
        let value = a.actor.get(flat).copied().unwrap_or(f32::NAN);
        let span = actor_layout(agent).into_iter().find(|s| flat >= s.offset && flat < s.offset + s.len);
        let (tensor, index) = span.map_or((Tensor::MlpParams, flat), |s| (s.tensor, flat - s.offset));
        return Err(ExportError::NonFinite { agent, tensor, index, actor_index: Some(flat), value });
    }
    check_finite(agent, Tensor::ObsMean, &a.obs_mean)?;
    check_positive(agent, Tensor::ObsStd, &a.obs_std)?;
    check_positive(agent, Tensor::ActionScale, &a.action_scale)?;
    Ok(())
}
