//! Reading a bundle: header checks, CRC, postcard decoding, then every field against what the
//! controller was compiled for. Nothing is copied: the result borrows the input bytes.

use super::crc32::crc32;
use super::error::{BundleError, Dim};
use super::format::{
    AgentRecord, BundlePayload, FORMAT_VERSION, HEADER_LEN, MAGIC, SCHEMA_HASH, SHIPPED_ROBOT_MODEL_HASH,
};
use crate::policy::{ActionDecoder, Mlp, Normalizer, ParamError};
use crate::task::{ARM_ACTION_DIM, AgentRole, OBS_DIM, POLICY_WIDTH, WHEEL_ACTION_DIM};
use marc_ik::ARM_DOF;

/// What a bundle is checked against: the robot it must be for and its joint speed limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadContext {
    /// The controller's robot-model hash.
    pub robot_model_hash: u32,
    /// Joint speed limits of the left and right arm, rad/s (an arm's action scale may not
    /// exceed limit × decision period).
    pub arm_speed_limits: [[f32; ARM_DOF]; 2],
}

/// Largest wheel steer-angle scale, rad, and wheel-speed scale, rad/s, a bundle may ask for.
pub const MAX_STEER_SCALE_RAD: f32 = core::f32::consts::PI;
/// Largest wheel-speed scale, rad/s.
pub const MAX_WHEEL_SPEED_SCALE_RAD_S: f32 = 50.0;

impl LoadContext {
    /// The shipped robot.
    pub fn shipped() -> Self {
        let limits = |spec: &marc_ik::ArmSpec| spec.joints.map(|j| j.velocity as f32);
        LoadContext {
            robot_model_hash: SHIPPED_ROBOT_MODEL_HASH,
            arm_speed_limits: [limits(&marc_ik::LEFT_ARM), limits(&marc_ik::RIGHT_ARM)],
        }
    }
}

/// A validated bundle.
#[derive(Clone, Debug, PartialEq)]
pub struct Bundle<'a> {
    /// Its contents.
    pub payload: BundlePayload<'a>,
}

/// Number of f32 network parameters of an `inputs → hidden → hidden → outputs` MLP (the
/// layout of [`Mlp`]).
pub const fn param_count(inputs: usize, hidden: usize, outputs: usize) -> usize {
    hidden * inputs + hidden + hidden * hidden + hidden + outputs * hidden + outputs
}

fn u16_at(bytes: &[u8], at: usize) -> u16 {
    match bytes.get(at..at + 2) {
        Some(&[a, b]) => u16::from_le_bytes([a, b]),
        _ => 0,
    }
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    match bytes.get(at..at + 4) {
        Some(&[a, b, c, d]) => u32::from_le_bytes([a, b, c, d]),
        _ => 0,
    }
}

fn postcard_reason(e: postcard::Error) -> &'static str {
    use postcard::Error as E;
    match e {
        E::DeserializeUnexpectedEnd => "unexpected end of payload",
        E::DeserializeBadVarint => "bad varint",
        E::DeserializeBadBool => "bad bool",
        E::DeserializeBadChar => "bad char",
        E::DeserializeBadUtf8 => "bad UTF-8",
        E::DeserializeBadOption => "bad option tag",
        E::DeserializeBadEnum => "unknown enum value",
        E::DeserializeBadEncoding => "bad encoding",
        E::DeserializeBadCrc => "bad CRC",
        // serde's own errors: an enum index out of range, a sequence longer than its capacity
        // (more agents than fit), a wrong length.
        E::SerdeDeCustom => "a value out of its type's range (enum index, sequence length)",
        _ => "invalid payload",
    }
}

impl<'a> Bundle<'a> {
    /// Checks and decodes `bytes` for the shipped robot.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, BundleError> {
        Self::parse_with(bytes, &LoadContext::shipped())
    }

    /// Checks and decodes `bytes` against `context`. The checks, in order: length of the
    /// header, magic, version, flags, schema hash, declared length, CRC-32, postcard decoding
    /// (no bytes left over), robot model, agents of the task, dimensions, tensor lengths and
    /// values, scalar parameters.
    pub fn parse_with(bytes: &'a [u8], context: &LoadContext) -> Result<Self, BundleError> {
        let header = bytes
            .get(..HEADER_LEN)
            .ok_or(BundleError::Truncated { needed: HEADER_LEN, available: bytes.len() })?;
        let mut magic = [0u8; 8];
        for (m, &b) in magic.iter_mut().zip(header.iter()) {
            *m = b;
        }
        if magic != MAGIC {
            return Err(BundleError::BadMagic { found: magic });
        }
        let version = u16_at(header, 8);
        if version != FORMAT_VERSION {
            return Err(BundleError::UnsupportedVersion { found: version, supported: FORMAT_VERSION });
        }
        let flags = u16_at(header, 10);
        if flags != 0 {
            return Err(BundleError::UnsupportedFlags { found: flags });
        }
        let schema = u32_at(header, 12);
        if schema != SCHEMA_HASH {
            return Err(BundleError::SchemaMismatch { found: schema, expected: SCHEMA_HASH });
        }
        let declared = HEADER_LEN.saturating_add(u32_at(header, 16) as usize);
        if bytes.len() < declared {
            return Err(BundleError::Truncated { needed: declared, available: bytes.len() });
        }
        if bytes.len() > declared {
            return Err(BundleError::TrailingBytes { declared, available: bytes.len() });
        }
        let payload_bytes = bytes.get(HEADER_LEN..).unwrap_or(&[]);
        let stored = u32_at(header, 20);
        let computed = crc32(payload_bytes);
        if stored != computed {
            return Err(BundleError::CrcMismatch { stored, computed });
        }
        let (payload, rest): (BundlePayload<'a>, &[u8]) = postcard::take_from_bytes(payload_bytes)
            .map_err(|e| BundleError::Malformed { reason: postcard_reason(e) })?;
        if !rest.is_empty() {
            return Err(BundleError::Malformed { reason: "bytes left over after the payload" });
        }
        validate(&payload, context)?;
        Ok(Bundle { payload })
    }
}

fn range(parameter: &'static str, value: f32, min: f32, max: f32) -> Result<(), BundleError> {
    // Written so that NaN fails.
    if value >= min && value <= max {
        Ok(())
    } else {
        Err(BundleError::OutOfRange { parameter, value, min, max })
    }
}

fn validate(p: &BundlePayload<'_>, context: &LoadContext) -> Result<(), BundleError> {
    if p.robot_model_hash != context.robot_model_hash {
        return Err(BundleError::RobotModelMismatch {
            found: p.robot_model_hash,
            expected: context.robot_model_hash,
        });
    }
    // Timing first: the action-scale bounds depend on the decision period.
    range("control_period_s", p.control_period_s, 0.000_5, 0.1)?;
    range("decimation", p.decimation as f32, 1.0, 1000.0)?;
    let decision_period = p.control_period_s * p.decimation as f32;
    range("decision period (control_period_s × decimation), s", decision_period, 0.000_5, 1.0)?;
    let expected = p.task.agents();
    for index in 0..expected.len().max(p.agents.len()) {
        let want = expected.get(index).copied();
        let have = p.agents.get(index).map(|a| a.role);
        if want != have {
            return Err(BundleError::WrongAgents { task: p.task, index, expected: want, found: have });
        }
    }
    for agent in &p.agents {
        validate_agent(agent, decision_period, context)?;
    }
    let f = &p.filter;
    range("filter.safety_distance_m", f.safety_distance_m, 0.0, 0.2)?;
    range("filter.activation_distance_m", f.activation_distance_m, f.safety_distance_m, 1.0)?;
    range("filter.barrier_gamma", f.barrier_gamma, f32::MIN_POSITIVE, 1.0)?;
    range("filter.joint_margin_rad", f.joint_margin_rad, 0.0, 0.2)?;
    if let Some(a) = f.joint_acceleration_rad_s2 {
        range("filter.joint_acceleration_rad_s2", a, 0.1, 1000.0)?;
    }
    range("filter.max_iterations", f.max_iterations as f32, 1.0, 1000.0)?;
    let ph = &p.phase;
    range("phase.handover_distance_m", ph.handover_distance_m, 0.005, 0.5)?;
    range("phase.alignment_tolerance_m", ph.alignment_tolerance_m, 0.000_1, 0.1)?;
    range("phase.ik_speed_m_s", ph.ik_speed_m_s, 0.001, 1.0)?;
    range("phase.grasp_cycles", ph.grasp_cycles as f32, 1.0, 10_000.0)?;
    range("phase.place_tolerance_m", ph.place_tolerance_m, 0.000_1, 0.1)?;
    range("phase.lift_height_m", ph.lift_height_m, 0.0, 0.5)?;
    Ok(())
}

fn validate_agent(
    a: &AgentRecord<'_>,
    decision_period: f32,
    context: &LoadContext,
) -> Result<(), BundleError> {
    let agent = a.role;
    let dims = [
        (Dim::Observation, OBS_DIM, a.obs_dim as usize),
        (Dim::Hidden, POLICY_WIDTH, a.hidden_width as usize),
        (Dim::Action, agent.action_dim(), a.action_dim as usize),
    ];
    for (dim, expected, found) in dims {
        if expected != found {
            return Err(BundleError::DimsMismatch { agent, dim, expected, found });
        }
    }
    // The tensors: the policy runtime's own checks (the controller builds the same views).
    let tensor = |error: ParamError| BundleError::Tensor { agent, error };
    Normalizer::<OBS_DIM>::new(a.obs_mean, a.obs_std).map_err(tensor)?;
    let scales = match agent {
        AgentRole::LeftArm | AgentRole::RightArm => {
            Mlp::<OBS_DIM, POLICY_WIDTH, ARM_ACTION_DIM>::from_le_bytes(a.params).map_err(tensor)?;
            ActionDecoder::<ARM_ACTION_DIM>::new(a.action_scale).map_err(tensor)?.scale()
        }
        AgentRole::Wheels => {
            Mlp::<OBS_DIM, POLICY_WIDTH, WHEEL_ACTION_DIM>::from_le_bytes(a.params).map_err(tensor)?;
            ActionDecoder::<WHEEL_ACTION_DIM>::new(a.action_scale).map_err(tensor)?.scale()
        }
    };
    for (index, value) in scales.iter().enumerate() {
        let max = scale_limit(agent, index, decision_period, context);
        if !(value <= max) {
            return Err(BundleError::ActionScaleTooLarge { agent, index, value, max });
        }
    }
    Ok(())
}

/// The largest action scale of output `index`: an arm joint may move at most its speed limit
/// over one decision period (plus 1e-6 relative for the f32 rounding of the product).
fn scale_limit(agent: AgentRole, index: usize, decision_period: f32, context: &LoadContext) -> f32 {
    let arm = |side: usize| {
        context
            .arm_speed_limits
            .get(side)
            .and_then(|l| l.get(index))
            .map_or(0.0, |&v| v * decision_period * (1.0 + 1e-6))
    };
    match agent {
        AgentRole::LeftArm => arm(0),
        AgentRole::RightArm => arm(1),
        AgentRole::Wheels => {
            if index < 4 {
                MAX_STEER_SCALE_RAD
            } else {
                MAX_WHEEL_SPEED_SCALE_RAD_S
            }
        }
    }
}
