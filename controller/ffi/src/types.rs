//! `#[repr(C)]` mirrors of [`marc_controller::frames`]: the same fields in the same order, as C
//! sees them. Every field of an input type takes any bit pattern (floats and integers only), so
//! whatever bytes C passes are a valid value; the controller's frame gate judges them. The
//! conversions are field by field: a field added to a Rust frame fails to compile here until the
//! mirror has it too.

use marc_controller::frames::{
    FRAME_OBJECTS, FRAME_OBSTACLES, FRAME_TARGETS, Faults, ObstacleBox, SensorFrame, WirePose,
};
use marc_controller::task::WHEEL_ACTION_DIM;
use marc_controller::{CommandFrame, CycleStatus};

/// Joints per arm.
pub const MARC_ARM_DOF: usize = 7;
/// Arms (0 left, +y side; 1 right).
pub const MARC_ARMS: usize = 2;
/// Wheel entries: steer angles 1-4 (rad), then wheel speeds 1-4 (rad/s).
pub const MARC_WHEELS: usize = 8;
/// Object poses in a sensor frame.
pub const MARC_FRAME_OBJECTS: usize = 2;
/// Target positions in a sensor frame.
pub const MARC_FRAME_TARGETS: usize = 2;
/// Obstacle boxes a sensor frame can carry.
pub const MARC_FRAME_OBSTACLES: usize = 4;

const _: () = {
    assert!(MARC_ARM_DOF == marc_ik::ARM_DOF);
    assert!(MARC_WHEELS == WHEEL_ACTION_DIM);
    assert!(MARC_FRAME_OBJECTS == FRAME_OBJECTS);
    assert!(MARC_FRAME_TARGETS == FRAME_TARGETS);
    assert!(MARC_FRAME_OBSTACLES == FRAME_OBSTACLES);
    // The header's word for the joint-speed bound.
    assert!(marc_controller::gate::MAX_JOINT_SPEED_FACTOR == 2.0);
};

/// Fault bit: a NaN or infinite number in the frame.
pub const MARC_FAULT_NON_FINITE_INPUT: u32 = 1 << 0;
/// Fault bit: a joint angle more than 0.05 rad outside its limits.
pub const MARC_FAULT_JOINT_OUT_OF_RANGE: u32 = 1 << 1;
/// Fault bit: the sequence number did not increase (compared as a serial number: it may wrap).
pub const MARC_FAULT_SEQUENCE_NOT_INCREASING: u32 = 1 << 2;
/// Fault bit: the timestamp did not advance (stale data).
pub const MARC_FAULT_STALE_TIMESTAMP: u32 = 1 << 3;
/// Fault bit: the timestamp advanced by more than three control periods.
pub const MARC_FAULT_TIMESTAMP_JUMP: u32 = 1 << 4;
/// Fault bit: an object moved implausibly fast since the last frame.
pub const MARC_FAULT_OBJECT_JUMP: u32 = 1 << 5;
/// Fault bit: an obstacle with a negative size, or `obstacle_count` above
/// [`MARC_FRAME_OBSTACLES`].
pub const MARC_FAULT_BAD_OBSTACLE: u32 = 1 << 6;
/// Fault bit: the safety filter did not solve; its fallback (braking) was commanded.
pub const MARC_FAULT_FILTER_FALLBACK: u32 = 1 << 7;
/// Fault bit: an IK phase found no in-limits solution (the arm holds until reset).
pub const MARC_FAULT_IK_FAILED: u32 = 1 << 8;
/// Fault bit: a policy produced a non-finite action (the arm holds until reset).
pub const MARC_FAULT_POLICY_NON_FINITE: u32 = 1 << 9;
/// Fault bit (a warning): more pairs were close than fit the filter's QP; the nearest were kept.
pub const MARC_FAULT_PAIRS_TRUNCATED: u32 = 1 << 10;
/// Fault bit: a joint speed above twice the joint's speed limit (a sensor fault).
pub const MARC_FAULT_JOINT_SPEED_IMPLAUSIBLE: u32 = 1 << 11;
/// Fault bit: the sequence number advanced by more frames than the time elapsed holds.
pub const MARC_FAULT_SEQUENCE_JUMP: u32 = 1 << 12;
/// Fault bits that make the cycle's command the hold command: every bit but
/// [`MARC_FAULT_FILTER_FALLBACK`] (which brakes already) and [`MARC_FAULT_PAIRS_TRUNCATED`].
pub const MARC_FAULTS_FORCING_HOLD: u32 = MARC_FAULT_NON_FINITE_INPUT
    | MARC_FAULT_JOINT_OUT_OF_RANGE
    | MARC_FAULT_SEQUENCE_NOT_INCREASING
    | MARC_FAULT_STALE_TIMESTAMP
    | MARC_FAULT_TIMESTAMP_JUMP
    | MARC_FAULT_OBJECT_JUMP
    | MARC_FAULT_BAD_OBSTACLE
    | MARC_FAULT_IK_FAILED
    | MARC_FAULT_POLICY_NON_FINITE
    | MARC_FAULT_JOINT_SPEED_IMPLAUSIBLE
    | MARC_FAULT_SEQUENCE_JUMP;
/// How many fault bits there are (bit 0 to bit `MARC_FAULT_BITS - 1`).
pub const MARC_FAULT_BITS: u32 = 13;

/// The mirrored bits, in bit order, against the controller's own.
pub(crate) const FAULT_BITS: [(u32, Faults); 13] = [
    (MARC_FAULT_NON_FINITE_INPUT, Faults::NON_FINITE_INPUT),
    (MARC_FAULT_JOINT_OUT_OF_RANGE, Faults::JOINT_OUT_OF_RANGE),
    (MARC_FAULT_SEQUENCE_NOT_INCREASING, Faults::SEQUENCE_NOT_INCREASING),
    (MARC_FAULT_STALE_TIMESTAMP, Faults::STALE_TIMESTAMP),
    (MARC_FAULT_TIMESTAMP_JUMP, Faults::TIMESTAMP_JUMP),
    (MARC_FAULT_OBJECT_JUMP, Faults::OBJECT_JUMP),
    (MARC_FAULT_BAD_OBSTACLE, Faults::BAD_OBSTACLE),
    (MARC_FAULT_FILTER_FALLBACK, Faults::FILTER_FALLBACK),
    (MARC_FAULT_IK_FAILED, Faults::IK_FAILED),
    (MARC_FAULT_POLICY_NON_FINITE, Faults::POLICY_NON_FINITE),
    (MARC_FAULT_PAIRS_TRUNCATED, Faults::PAIRS_TRUNCATED),
    (MARC_FAULT_JOINT_SPEED_IMPLAUSIBLE, Faults::JOINT_SPEED_IMPLAUSIBLE),
    (MARC_FAULT_SEQUENCE_JUMP, Faults::SEQUENCE_JUMP),
];

// Compile time only: an index out of bounds here is a build error, not a run-time panic.
#[allow(clippy::indexing_slicing)]
const _: () = {
    assert!(FAULT_BITS.len() == MARC_FAULT_BITS as usize);
    assert!(Faults::NAMES.len() == FAULT_BITS.len());
    let mut i = 0;
    let mut hold = 0;
    while i < FAULT_BITS.len() {
        assert!(FAULT_BITS[i].0 == FAULT_BITS[i].1.0 && FAULT_BITS[i].0 == 1 << i);
        if FAULT_BITS[i].1.forces_hold() {
            hold |= FAULT_BITS[i].0;
        }
        i += 1;
    }
    assert!(hold == MARC_FAULTS_FORCING_HOLD);
};

/// Phase code of an arm (`MarcCycleStatus::phases`): the policy brings the gripper to its object.
pub const MARC_PHASE_APPROACH: u8 = 0;
/// Phase code: IK line to the object, then close the gripper.
pub const MARC_PHASE_GRASP: u8 = 1;
/// Phase code: the policy carries the object towards its target.
pub const MARC_PHASE_TRANSPORT: u8 = 2;
/// Phase code: IK line to the target.
pub const MARC_PHASE_PLACE: u8 = 3;
/// Phase code: open the gripper.
pub const MARC_PHASE_RELEASE: u8 = 4;
/// Phase code: task 3, left arm holds the bolt at the hand-over point.
pub const MARC_PHASE_HAND_OVER: u8 = 5;
/// Phase code: task 3, right arm takes the bolt from the left gripper.
pub const MARC_PHASE_RECEIVE: u8 = 6;
/// Phase code: task 4, holding a handle, waiting for the other arm.
pub const MARC_PHASE_AWAIT_LIFT: u8 = 7;
/// Phase code: task 4, both arms lift the box.
pub const MARC_PHASE_LIFT: u8 = 8;
/// Phase code: finished.
pub const MARC_PHASE_DONE: u8 = 9;
/// Phase code: stopped after a fault; the arm holds until reset.
pub const MARC_PHASE_HOLD: u8 = 10;
/// Phase code: task 2, left arm moves up off the plate's handle.
pub const MARC_PHASE_RETREAT: u8 = 11;

const _: () = {
    use marc_controller::phase::Phase;
    assert!(Phase::Approach.code() == MARC_PHASE_APPROACH);
    assert!(Phase::Grasp.code() == MARC_PHASE_GRASP);
    assert!(Phase::Transport.code() == MARC_PHASE_TRANSPORT);
    assert!(Phase::Place.code() == MARC_PHASE_PLACE);
    assert!(Phase::Release.code() == MARC_PHASE_RELEASE);
    assert!(Phase::HandOver.code() == MARC_PHASE_HAND_OVER);
    assert!(Phase::Receive.code() == MARC_PHASE_RECEIVE);
    assert!(Phase::AwaitLift.code() == MARC_PHASE_AWAIT_LIFT);
    assert!(Phase::Lift.code() == MARC_PHASE_LIFT);
    assert!(Phase::Done.code() == MARC_PHASE_DONE);
    assert!(Phase::Hold.code() == MARC_PHASE_HOLD);
    assert!(Phase::Retreat.code() == MARC_PHASE_RETREAT);
};

/// `MarcCycleStatus::filter_outcome`: the safety filter's QP solved.
pub const MARC_FILTER_SOLVED: u8 = 0;
/// `filter_outcome`: the QP hit its iteration cap (fallback: brake).
pub const MARC_FILTER_MAX_ITERATIONS: u8 = 1;
/// `filter_outcome`: the QP is infeasible (fallback: brake).
pub const MARC_FILTER_INFEASIBLE: u8 = 2;
/// `filter_outcome`: the QP's input was not finite (fallback: brake).
pub const MARC_FILTER_NON_FINITE: u8 = 3;
/// `filter_outcome`: the filter did not run (an input fault gave the hold command).
pub const MARC_FILTER_NOT_RUN: u8 = 4;

/// Task code (`marc_controller_task`): 1 bolt pick-and-place.
pub const MARC_TASK_BOLT_PICK_PLACE: u8 = 1;
/// Task code: 2 beam installation a (steel plate and bolt).
pub const MARC_TASK_BEAM_PLATE: u8 = 2;
/// Task code: 3 beam installation b (bolt hand-over).
pub const MARC_TASK_BOLT_HANDOVER: u8 = 3;
/// Task code: 4 box transport (wheels and both arms).
pub const MARC_TASK_BOX_TRANSPORT: u8 = 4;

/// An object pose: position (m) and unit quaternion `(w, x, y, z)`, robot base frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MarcWirePose {
    /// Position, m.
    pub position: [f32; 3],
    /// Unit quaternion `(w, x, y, z)`.
    pub rotation: [f32; 4],
}

/// A box-shaped scene obstacle (table, platform, beam), robot base frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MarcObstacleBox {
    /// Centre, m.
    pub center: [f32; 3],
    /// Half extents along the box's own axes, m.
    pub half_extents: [f32; 3],
    /// Rotation about the base z axis, rad.
    pub yaw: f32,
}

/// One cycle's sensor data (`marc_controller::SensorFrame`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MarcSensorFrame {
    /// Strictly increasing frame number.
    pub sequence: u32,
    /// When the data was sampled, µs on a monotonic clock.
    pub timestamp_us: u64,
    /// Joint angles of the left and right arm, rad.
    pub arm_q: [[f32; MARC_ARM_DOF]; MARC_ARMS],
    /// Joint velocities, rad/s.
    pub arm_qdot: [[f32; MARC_ARM_DOF]; MARC_ARMS],
    /// Wheel state: steer angles 1-4 (rad), wheel speeds 1-4 (rad/s).
    pub wheels: [f32; MARC_WHEELS],
    /// The task's objects, base frame.
    pub objects: [MarcWirePose; MARC_FRAME_OBJECTS],
    /// The task's targets (positions), base frame, m.
    pub targets: [[f32; 3]; MARC_FRAME_TARGETS],
    /// Scene obstacles for the safety filter; the first `obstacle_count` are used.
    pub obstacles: [MarcObstacleBox; MARC_FRAME_OBSTACLES],
    /// How many of `obstacles` are present (more than [`MARC_FRAME_OBSTACLES`] is a fault).
    pub obstacle_count: u8,
}

/// What the cycle did (`marc_controller::CycleStatus`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MarcCycleStatus {
    /// Phase of the left and right arm (`MARC_PHASE_*`).
    pub phases: [u8; MARC_ARMS],
    /// The policies ran this cycle (a decision step).
    pub policy_step: bool,
    /// Safety filter outcome (`MARC_FILTER_*`).
    pub filter_outcome: u8,
    /// Active QP constraints.
    pub active_constraints: u8,
    /// Barrier rows in the QP.
    pub pairs_in_qp: u8,
    /// QP iterations.
    pub iterations: u16,
    /// Smallest distance between checked bodies, m (+∞ when none was near).
    pub smallest_distance_m: f32,
    /// The filter changed the proposal.
    pub intervened: bool,
    /// Faults of this cycle (`MARC_FAULT_*` bits; 0 when clean).
    pub faults: u32,
}

/// One cycle's command (`marc_controller::CommandFrame`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MarcCommandFrame {
    /// The sensor frame's sequence number this answers.
    pub sequence: u32,
    /// Joint position targets for the end of this cycle, rad.
    pub arm_q_target: [[f32; MARC_ARM_DOF]; MARC_ARMS],
    /// Joint velocities, rad/s.
    pub arm_qdot: [[f32; MARC_ARM_DOF]; MARC_ARMS],
    /// Wheels: steer angle targets 1-4 (rad), wheel speeds 1-4 (rad/s).
    pub wheels: [f32; MARC_WHEELS],
    /// Close (true) or open each gripper.
    pub gripper_closed: [bool; MARC_ARMS],
    /// What happened.
    pub status: MarcCycleStatus,
}

impl From<&MarcWirePose> for WirePose {
    fn from(p: &MarcWirePose) -> Self {
        WirePose { position: p.position, rotation: p.rotation }
    }
}

impl From<&WirePose> for MarcWirePose {
    fn from(p: &WirePose) -> Self {
        MarcWirePose { position: p.position, rotation: p.rotation }
    }
}

impl From<&MarcObstacleBox> for ObstacleBox {
    fn from(b: &MarcObstacleBox) -> Self {
        ObstacleBox { center: b.center, half_extents: b.half_extents, yaw: b.yaw }
    }
}

impl From<&ObstacleBox> for MarcObstacleBox {
    fn from(b: &ObstacleBox) -> Self {
        MarcObstacleBox { center: b.center, half_extents: b.half_extents, yaw: b.yaw }
    }
}

impl From<&MarcSensorFrame> for SensorFrame {
    fn from(f: &MarcSensorFrame) -> Self {
        SensorFrame {
            sequence: f.sequence,
            timestamp_us: f.timestamp_us,
            arm_q: f.arm_q,
            arm_qdot: f.arm_qdot,
            wheels: f.wheels,
            objects: f.objects.each_ref().map(WirePose::from),
            targets: f.targets,
            obstacles: f.obstacles.each_ref().map(ObstacleBox::from),
            obstacle_count: f.obstacle_count,
        }
    }
}

impl From<&SensorFrame> for MarcSensorFrame {
    fn from(f: &SensorFrame) -> Self {
        MarcSensorFrame {
            sequence: f.sequence,
            timestamp_us: f.timestamp_us,
            arm_q: f.arm_q,
            arm_qdot: f.arm_qdot,
            wheels: f.wheels,
            objects: f.objects.each_ref().map(MarcWirePose::from),
            targets: f.targets,
            obstacles: f.obstacles.each_ref().map(MarcObstacleBox::from),
            obstacle_count: f.obstacle_count,
        }
    }
}

impl From<&CycleStatus> for MarcCycleStatus {
    fn from(s: &CycleStatus) -> Self {
        MarcCycleStatus {
            phases: s.phases,
            policy_step: s.policy_step,
            filter_outcome: s.filter_outcome,
            active_constraints: s.active_constraints,
            pairs_in_qp: s.pairs_in_qp,
            iterations: s.iterations,
            smallest_distance_m: s.smallest_distance_m,
            intervened: s.intervened,
            faults: s.faults.0,
        }
    }
}

impl From<&CommandFrame> for MarcCommandFrame {
    fn from(c: &CommandFrame) -> Self {
        MarcCommandFrame {
            sequence: c.sequence,
            arm_q_target: c.arm_q_target,
            arm_qdot: c.arm_qdot,
            wheels: c.wheels,
            gripper_closed: c.gripper_closed,
            status: MarcCycleStatus::from(&c.status),
        }
    }
}

/// The fault names of [`Faults::NAMES`], NUL-terminated, in bit order.
const FAULT_NAMES: [&core::ffi::CStr; 13] = [
    c"non-finite input",
    c"joint out of range",
    c"sequence not increasing",
    c"stale timestamp",
    c"timestamp jump",
    c"object jump",
    c"bad obstacle",
    c"filter fallback",
    c"IK failed",
    c"policy non-finite",
    c"pairs truncated",
    c"joint speed implausible",
    c"sequence jump",
];

/// The name of fault bit `bit` (bit 0 is [`MARC_FAULT_NON_FINITE_INPUT`]).
pub fn fault_name(bit: u32) -> Option<&'static core::ffi::CStr> {
    FAULT_NAMES.get(bit as usize).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_names_are_the_controllers() {
        for (bit, name) in Faults::NAMES.iter().enumerate() {
            assert_eq!(fault_name(bit as u32).map(|n| n.to_bytes()), Some(name.as_bytes()));
        }
        assert_eq!(fault_name(MARC_FAULT_BITS), None);
    }
}
