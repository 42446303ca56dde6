//! The observation every agent sees: one fixed layout of [`OBS_DIM`] entries for all four
//! tasks, built by [`build_observation`] (the harness trains with this very function, the
//! controller runs it every decision step).
//!
//! Following the paper, each agent observes the actions of all agents, both grippers'
//! positions and rotations, the objects' positions (and the rotation of the object that has
//! one), the targets, and its own joint state. Everything is in the robot base frame (m, rad);
//! rotations are unit quaternions `(w, x, y, z)` with `w ≥ 0`.
//!
//! | index | meaning | unit, frame |
//! |---|---|---|
//! | 0-7 | own state: arm joint angles q1..q7 and 0; wheels: steer angles 1-4, wheel speeds 1-4 | rad; rad/s |
//! | 8-14 | last action of the left arm (joint increments) | rad per decision step |
//! | 15-21 | last action of the right arm | rad per decision step |
//! | 22-29 | last action of the wheels (steer angles, wheel speeds; zero in tasks 1-3) | rad, rad/s |
//! | 30-32 | left fingertip centre position | m, base frame |
//! | 33-36 | left gripper rotation (w, x, y, z) | base frame |
//! | 37-39 | right fingertip centre position | m, base frame |
//! | 40-43 | right gripper rotation (w, x, y, z) | base frame |
//! | 44-46 | object 0 position | m, base frame |
//! | 47-50 | object 0 rotation (w, x, y, z) | base frame |
//! | 51-53 | object 1 position | m, base frame |
//! | 54-56 | target 0 position | m, base frame |
//! | 57-59 | target 1 position | m, base frame |
//! | 60 | left arm holds its object (0 or 1) | |
//! | 61 | right arm holds its object (0 or 1) | |
//! | 62-63 | zero (reserved) | |
//!
//! What the object and target slots hold per task:
//!
//! | task | object 0 (pose) | object 1 (position) | target 0 | target 1 |
//! |---|---|---|---|---|
//! | bolt-pick-place | left bolt | right bolt | left bolt's hole | right bolt's hole |
//! | beam-plate | steel plate | bolt | plate's place on the beam | bolt hole |
//! | bolt-handover | bolt | zero | hand-over point | beam hole |
//! | box-transport | box | zero | left handle | right handle |

use nalgebra::Matrix3;

use super::{AgentRole, OBS_DIM};
use crate::task::{ARM_ACTION_DIM, WHEEL_ACTION_DIM};
use marc_ik::ARM_DOF;

/// First index of each slot.
pub mod index {
    /// Own state (8 entries).
    pub const OWN_STATE: usize = 0;
    /// Left arm's last action (7).
    pub const LEFT_ACTION: usize = 8;
    /// Right arm's last action (7).
    pub const RIGHT_ACTION: usize = 15;
    /// Wheels' last action (8).
    pub const WHEEL_ACTION: usize = 22;
    /// Left fingertip position (3).
    pub const LEFT_TIP: usize = 30;
    /// Left gripper rotation (4).
    pub const LEFT_ROTATION: usize = 33;
    /// Right fingertip position (3).
    pub const RIGHT_TIP: usize = 37;
    /// Right gripper rotation (4).
    pub const RIGHT_ROTATION: usize = 40;
    /// Object 0 position (3).
    pub const OBJECT0: usize = 44;
    /// Object 0 rotation (4).
    pub const OBJECT0_ROTATION: usize = 47;
    /// Object 1 position (3).
    pub const OBJECT1: usize = 51;
    /// Target 0 position (3).
    pub const TARGET0: usize = 54;
    /// Target 1 position (3).
    pub const TARGET1: usize = 57;
    /// Left holds (1).
    pub const LEFT_HOLDS: usize = 60;
    /// Right holds (1).
    pub const RIGHT_HOLDS: usize = 61;
    /// First reserved entry.
    pub const RESERVED: usize = 62;
}

/// A pose as sensors and observations carry it: position (m) and unit quaternion
/// `(w, x, y, z)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseObs {
    /// Position, m.
    pub position: [f32; 3],
    /// Rotation `(w, x, y, z)`.
    pub rotation: [f32; 4],
}

/// Last decoded actions of all agents.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LastActions {
    /// Left arm, rad per decision step.
    pub left: [f32; ARM_ACTION_DIM],
    /// Right arm, rad per decision step.
    pub right: [f32; ARM_ACTION_DIM],
    /// Wheels: steer angles (rad), wheel speeds (rad/s).
    pub wheels: [f32; WHEEL_ACTION_DIM],
}

/// Everything an observation is built from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObservationInputs {
    /// Joint angles of the left and right arm, rad.
    pub arm_q: [[f32; ARM_DOF]; 2],
    /// Measured wheel state: steer angles 1-4 (rad), wheel speeds 1-4 (rad/s).
    pub wheels: [f32; WHEEL_ACTION_DIM],
    /// Fingertip-centre poses of the left and right gripper, base frame.
    pub grippers: [PoseObs; 2],
    /// Object 0 (pose) and object 1 (position only is observed).
    pub objects: [PoseObs; 2],
    /// Target positions, m, base frame.
    pub targets: [[f32; 3]; 2],
    /// Last actions of all agents.
    pub actions: LastActions,
    /// Whether the left / right arm holds its object.
    pub holding: [bool; 2],
}

fn put(obs: &mut [f32; OBS_DIM], at: usize, values: &[f32]) {
    if let Some(slot) = obs.get_mut(at..at + values.len()) {
        slot.copy_from_slice(values);
    }
}

/// The observation of `agent`.
pub fn build_observation(agent: AgentRole, inputs: &ObservationInputs) -> [f32; OBS_DIM] {
    let mut obs = [0.0f32; OBS_DIM];
    match agent {
        AgentRole::LeftArm => put(&mut obs, index::OWN_STATE, &inputs.arm_q[0]),
        AgentRole::RightArm => put(&mut obs, index::OWN_STATE, &inputs.arm_q[1]),
        AgentRole::Wheels => put(&mut obs, index::OWN_STATE, &inputs.wheels),
    }
    put(&mut obs, index::LEFT_ACTION, &inputs.actions.left);
    put(&mut obs, index::RIGHT_ACTION, &inputs.actions.right);
    put(&mut obs, index::WHEEL_ACTION, &inputs.actions.wheels);
    put(&mut obs, index::LEFT_TIP, &inputs.grippers[0].position);
    put(&mut obs, index::LEFT_ROTATION, &canonical(inputs.grippers[0].rotation));
    put(&mut obs, index::RIGHT_TIP, &inputs.grippers[1].position);
    put(&mut obs, index::RIGHT_ROTATION, &canonical(inputs.grippers[1].rotation));
    put(&mut obs, index::OBJECT0, &inputs.objects[0].position);
    put(&mut obs, index::OBJECT0_ROTATION, &canonical(inputs.objects[0].rotation));
    put(&mut obs, index::OBJECT1, &inputs.objects[1].position);
    put(&mut obs, index::TARGET0, &inputs.targets[0]);
    put(&mut obs, index::TARGET1, &inputs.targets[1]);
    put(&mut obs, index::LEFT_HOLDS, &[if inputs.holding[0] { 1.0 } else { 0.0 }]);
    put(&mut obs, index::RIGHT_HOLDS, &[if inputs.holding[1] { 1.0 } else { 0.0 }]);
    obs
}

/// `q` or `-q`, whichever has `w ≥ 0` (both are the same rotation; one sign keeps the
/// observation continuous and the same on both sides).
pub fn canonical(q: [f32; 4]) -> [f32; 4] {
    if q[0] < 0.0 { [-q[0], -q[1], -q[2], -q[3]] } else { q }
}

/// The unit quaternion `(w, x, y, z)` of a rotation matrix, `w ≥ 0` (Shepperd's method: the
/// largest of the four squared components is taken from the diagonal, the rest from the
/// off-diagonal sums, so no division by a small number).
pub fn quaternion_of(r: &Matrix3<f32>) -> [f32; 4] {
    let (m00, m11, m22) = (r[(0, 0)], r[(1, 1)], r[(2, 2)]);
    let trace = m00 + m11 + m22;
    let q = if trace >= m00 && trace >= m11 && trace >= m22 {
        let s = marc_ik::real::sqrt(1.0 + trace) * 2.0;
        [0.25 * s, (r[(2, 1)] - r[(1, 2)]) / s, (r[(0, 2)] - r[(2, 0)]) / s, (r[(1, 0)] - r[(0, 1)]) / s]
    } else if m00 >= m11 && m00 >= m22 {
        let s = marc_ik::real::sqrt(1.0 + m00 - m11 - m22) * 2.0;
        [(r[(2, 1)] - r[(1, 2)]) / s, 0.25 * s, (r[(0, 1)] + r[(1, 0)]) / s, (r[(0, 2)] + r[(2, 0)]) / s]
    } else if m11 >= m22 {
        let s = marc_ik::real::sqrt(1.0 + m11 - m00 - m22) * 2.0;
        [(r[(0, 2)] - r[(2, 0)]) / s, (r[(0, 1)] + r[(1, 0)]) / s, 0.25 * s, (r[(1, 2)] + r[(2, 1)]) / s]
    } else {
        let s = marc_ik::real::sqrt(1.0 + m22 - m00 - m11) * 2.0;
        [(r[(1, 0)] - r[(0, 1)]) / s, (r[(0, 2)] + r[(2, 0)]) / s, (r[(1, 2)] + r[(2, 1)]) / s, 0.25 * s]
    };
    canonical(q)
}
