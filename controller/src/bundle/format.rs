//! The bundle's layout: a fixed little-endian header, then a postcard payload. The full
//! specification, with offsets and the validation rules, is `controller/BUNDLE.md`.

use heapless::Vec;
use serde::{Deserialize, Serialize};

use crate::safety::CollisionModelSpec;
use crate::task::{AgentRole, MAX_AGENTS, TaskId};
use marc_ik::spec::{ArmSpec, FrameSpec};

/// The first eight bytes of every bundle.
pub const MAGIC: [u8; 8] = *b"MARCBNDL";
/// The format version this code reads and writes.
pub const FORMAT_VERSION: u16 = 1;
/// Header length, bytes: magic (8), version (u16), flags (u16), schema hash (u32), payload
/// length (u32), payload CRC-32 (u32).
pub const HEADER_LEN: usize = 24;

/// The payload's layout in words: postcard is positional, so a change of any field's type or
/// order must change this text, and with it [`SCHEMA_HASH`] (old readers then refuse new
/// files by name instead of misreading them). A test pins the hash, so a change is a decision.
pub const SCHEMA: &str = "marc-bundle-v1: task:enum{BoltPickPlace,BeamPlate,BoltHandover,BoxTransport} \
robot_model_hash:u32 control_period_s:f32 decimation:u16 \
agents:vec<=3{role:enum{LeftArm,RightArm,Wheels} obs_dim:u16 hidden_width:u16 action_dim:u16 \
params:bytes(f32le W1[H][I] b1[H] W2[H][H] b2[H] W3[O][H] b3[O]) obs_mean:bytes(f32le[I]) \
obs_std:bytes(f32le[I]) action_scale:bytes(f32le[O])} \
filter{safety_distance_m:f32 activation_distance_m:f32 barrier_gamma:f32 joint_margin_rad:f32 \
joint_acceleration_rad_s2:option<f32> max_iterations:u16} \
phase{handover_distance_m:f32 alignment_tolerance_m:f32 ik_speed_m_s:f32 grasp_cycles:u16 \
place_tolerance_m:f32 lift_height_m:f32}";

/// FNV-1a (32 bit) of [`SCHEMA`].
pub const SCHEMA_HASH: u32 = fnv1a32(SCHEMA.as_bytes());

/// FNV-1a, 32 bit: a small, well-known hash for identifying layouts and models (not for
/// integrity: that is the CRC's job).
// `const fn` cannot use iterators: every index is below its array's `len()` by the loop
// condition, and the shipped hashes are evaluated at compile time (an error there, not a panic).
#[allow(clippy::indexing_slicing)]
pub const fn fnv1a32(bytes: &[u8]) -> u32 {
    let mut h = 0x811C_9DC5u32;
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u32;
        h = h.wrapping_mul(0x0100_0193);
        i += 1;
    }
    h
}

// `const fn` cannot use iterators: every index is below its array's `len()` by the loop
// condition, and the shipped hashes are evaluated at compile time (an error there, not a panic).
#[allow(clippy::indexing_slicing)]
const fn fnv1a32_f64s(mut h: u32, values: &[f64]) -> u32 {
    let mut i = 0;
    while i < values.len() {
        let bytes = values[i].to_bits().to_le_bytes();
        let mut k = 0;
        while k < 8 {
            h ^= bytes[k] as u32;
            h = h.wrapping_mul(0x0100_0193);
            k += 1;
        }
        i += 1;
    }
    h
}

const fn hash_frame(h: u32, f: &FrameSpec) -> u32 {
    let h = fnv1a32_f64s(h, &f.xyz);
    fnv1a32_f64s(h, &f.rpy)
}

// `const fn` cannot use iterators: every index is below its array's `len()` by the loop
// condition, and the shipped hashes are evaluated at compile time (an error there, not a panic).
#[allow(clippy::indexing_slicing)]
const fn hash_arm(mut h: u32, arm: &ArmSpec) -> u32 {
    h = hash_frame(h, &arm.mount);
    let mut j = 0;
    while j < arm.joints.len() {
        let joint = &arm.joints[j];
        h = hash_frame(h, &joint.origin);
        h = fnv1a32_f64s(h, &joint.axis);
        h = fnv1a32_f64s(h, &[joint.lower, joint.upper, joint.velocity]);
        j += 1;
    }
    h = hash_frame(h, &arm.flange);
    h = hash_frame(h, &arm.palm);
    hash_frame(h, &arm.fingertips)
}

// `const fn` cannot use iterators: every index is below its array's `len()` by the loop
// condition, and the shipped hashes are evaluated at compile time (an error there, not a panic).
#[allow(clippy::indexing_slicing)]
const fn hash_collision(mut h: u32, c: &CollisionModelSpec) -> u32 {
    let mut b = 0;
    while b < c.arm_bodies.len() {
        let cap = &c.arm_bodies[b];
        h = fnv1a32_f64s(h, &[cap.z0, cap.z1, cap.radius]);
        b += 1;
    }
    let mut s = 0;
    while s < c.static_bodies.len() {
        h = match c.static_bodies[s].0 {
            crate::safety::collision_model::StaticBodySpec::Box { center, half_extents } => {
                fnv1a32_f64s(fnv1a32_f64s(h ^ 1, &center), &half_extents)
            }
            crate::safety::collision_model::StaticBodySpec::Capsule { a, b, radius } => {
                fnv1a32_f64s(fnv1a32_f64s(fnv1a32_f64s(h ^ 2, &a), &b), &[radius])
            }
        };
        s += 1;
    }
    h
}

/// The hash that ties a bundle to a robot: FNV-1a over the bits of both arm specs (mounts,
/// joints, limits, tool frames) and the collision model. A bundle trained for other geometry
/// is refused.
pub const fn robot_model_hash(left: &ArmSpec, right: &ArmSpec, collision: &CollisionModelSpec) -> u32 {
    hash_collision(hash_arm(hash_arm(0x811C_9DC5, left), right), collision)
}

/// The shipped robot's model hash.
pub const SHIPPED_ROBOT_MODEL_HASH: u32 =
    robot_model_hash(&marc_ik::LEFT_ARM, &marc_ik::RIGHT_ARM, &crate::safety::SHIPPED_COLLISION_MODEL);

/// One agent's policy: network dimensions and little-endian f32 tensors, borrowed from the
/// bundle bytes (in flash on a microcontroller: nothing is copied).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentRecord<'a> {
    /// Which agent.
    pub role: AgentRole,
    /// Observation length (must be the compiled [`crate::task::OBS_DIM`]).
    pub obs_dim: u16,
    /// Hidden width (must be the compiled [`crate::task::POLICY_WIDTH`]).
    pub hidden_width: u16,
    /// Action length (7 for an arm, 8 for the wheels).
    pub action_dim: u16,
    /// `W1[H][I]`, `b1[H]`, `W2[H][H]`, `b2[H]`, `W3[O][H]`, `b3[O]`, f32 little-endian.
    #[serde(borrow)]
    pub params: &'a [u8],
    /// Observation means `[I]`, f32 little-endian.
    #[serde(borrow)]
    pub obs_mean: &'a [u8],
    /// Observation standard deviations `[I]` (> 0), f32 little-endian.
    #[serde(borrow)]
    pub obs_std: &'a [u8],
    /// Action scales `[O]` (> 0): the command is `tanh(mean) · scale`, f32 little-endian.
    #[serde(borrow)]
    pub action_scale: &'a [u8],
}

/// The safety filter's parameters (see [`crate::safety::FilterConfig`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterParams {
    /// d_safe, m.
    pub safety_distance_m: f32,
    /// Activation distance (a minimum; see the filter), m.
    pub activation_distance_m: f32,
    /// Barrier rate γ, in (0, 1].
    pub barrier_gamma: f32,
    /// Joint-limit margin, rad.
    pub joint_margin_rad: f32,
    /// Joint acceleration limit, rad/s², or none.
    pub joint_acceleration_rad_s2: Option<f32>,
    /// QP iteration cap.
    pub max_iterations: u16,
}

/// The phase machine's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseParams {
    /// Gripper-object distance below which IK takes over (the paper's 0.10 m), m.
    pub handover_distance_m: f32,
    /// Alignment: largest distance of the object centre from the palm-fingertip line, m.
    pub alignment_tolerance_m: f32,
    /// Speed of the IK phases along their straight Cartesian lines, m/s.
    pub ik_speed_m_s: f32,
    /// Control cycles the gripper takes to close or open.
    pub grasp_cycles: u16,
    /// Distance to the target at which a place/insert counts as reached, m.
    pub place_tolerance_m: f32,
    /// Height of the two-arm lift (box task), m.
    pub lift_height_m: f32,
}

/// The decoded payload, borrowing the bundle bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BundlePayload<'a> {
    /// The task the policies were trained for.
    pub task: TaskId,
    /// [`robot_model_hash`] of the robot they were trained on.
    pub robot_model_hash: u32,
    /// Control cycle period, s.
    pub control_period_s: f32,
    /// Control cycles per policy decision (the decision period is `control_period_s ·
    /// decimation`).
    pub decimation: u16,
    /// One record per agent, in the task's order ([`TaskId::agents`]).
    #[serde(borrow)]
    pub agents: Vec<AgentRecord<'a>, MAX_AGENTS>,
    /// Safety filter parameters.
    pub filter: FilterParams,
    /// Phase machine parameters.
    pub phase: PhaseParams,
}

impl FilterParams {
    /// The defaults of a 100 Hz cycle (d_safe 2 cm, activation 15 cm, γ 0.2, margin 2°).
    pub const DEFAULT: FilterParams = FilterParams {
        safety_distance_m: 0.02,
        activation_distance_m: 0.15,
        barrier_gamma: 0.2,
        joint_margin_rad: 0.034_906_585,
        joint_acceleration_rad_s2: None,
        max_iterations: 100,
    };
}

impl PhaseParams {
    /// The paper's hand-over distance (0.10 m) and our defaults for the rest.
    pub const DEFAULT: PhaseParams = PhaseParams {
        handover_distance_m: 0.10,
        alignment_tolerance_m: 0.02,
        ik_speed_m_s: 0.10,
        grasp_cycles: 20,
        place_tolerance_m: 0.005,
        lift_height_m: 0.10,
    };
}
