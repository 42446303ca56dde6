//! What goes into and comes out of one control cycle: plain fixed-size structs (arrays,
//! integers, floats; no heap), with compile-time bounds on their postcard size so a wire
//! buffer can be sized statically ([`SensorFrame::MAX_WIRE_SIZE`]).

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use crate::phase::Phase;
use crate::task::WHEEL_ACTION_DIM;
use crate::task::observation::PoseObs;
use marc_ik::ARM_DOF;

/// Objects a frame reports (their meaning per task: see [`crate::task::observation`]).
pub const FRAME_OBJECTS: usize = 2;
/// Targets a frame reports.
pub const FRAME_TARGETS: usize = 2;
/// Scene obstacles (boxes) a frame can carry for the safety filter.
pub const FRAME_OBSTACLES: usize = 4;

/// An object pose on the wire: position (m) and quaternion `(w, x, y, z)`, base frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct WirePose {
    /// Position, m.
    pub position: [f32; 3],
    /// Unit quaternion `(w, x, y, z)`.
    pub rotation: [f32; 4],
}

impl WirePose {
    /// As the observation builder takes it.
    pub fn obs(&self) -> PoseObs {
        PoseObs { position: self.position, rotation: self.rotation }
    }
}

/// A box-shaped scene obstacle (table, platform, beam) in the robot base frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct ObstacleBox {
    /// Centre, m.
    pub center: [f32; 3],
    /// Half extents along the box's own axes, m.
    pub half_extents: [f32; 3],
    /// Rotation about the base z axis, rad.
    pub yaw: f32,
}

/// One cycle's sensor data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct SensorFrame {
    /// Frame number, one more per frame; wraps past `u32::MAX` (compared as a serial number).
    pub sequence: u32,
    /// When the data was sampled, µs on a monotonic clock.
    pub timestamp_us: u64,
    /// Joint angles of the left and right arm, rad.
    pub arm_q: [[f32; ARM_DOF]; 2],
    /// Joint velocities, rad/s.
    pub arm_qdot: [[f32; ARM_DOF]; 2],
    /// Wheel state: steer angles 1-4 (rad), wheel speeds 1-4 (rad/s).
    pub wheels: [f32; WHEEL_ACTION_DIM],
    /// The task's objects, base frame.
    pub objects: [WirePose; FRAME_OBJECTS],
    /// The task's targets (positions), base frame, m.
    pub targets: [[f32; 3]; FRAME_TARGETS],
    /// Scene obstacles for the safety filter; the first `obstacle_count` are used.
    pub obstacles: [ObstacleBox; FRAME_OBSTACLES],
    /// How many of `obstacles` are present.
    pub obstacle_count: u8,
}

/// Faults: one bit each; [`Faults::NONE`] when the cycle was clean. The frame gate's faults
/// ([`crate::gate::GATE_FAULTS`]) give the hold command for that cycle only (the gate's rules
/// and bounds: [`crate::gate`]); `IK_FAILED` and `POLICY_NON_FINITE` also latch the arm's
/// phase in [`Phase::Hold`] until [`crate::Controller::reset`]. Bits are never renumbered: new
/// ones take the next free bit (the C ABI mirrors them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, MaxSize)]
pub struct Faults(pub u32);

impl Faults {
    /// No fault.
    pub const NONE: Faults = Faults(0);
    /// A NaN or infinite number in the frame.
    pub const NON_FINITE_INPUT: Faults = Faults(1 << 0);
    /// A joint angle more than 0.05 rad outside its limits (a sensor fault: the arm cannot be
    /// there).
    pub const JOINT_OUT_OF_RANGE: Faults = Faults(1 << 1);
    /// The sequence number did not increase (serial-number arithmetic: it may wrap past
    /// `u32::MAX`).
    pub const SEQUENCE_NOT_INCREASING: Faults = Faults(1 << 2);
    /// The timestamp did not advance (stale data).
    pub const STALE_TIMESTAMP: Faults = Faults(1 << 3);
    /// The timestamp advanced by more than three control periods (missed frames, or a clock
    /// glitch).
    pub const TIMESTAMP_JUMP: Faults = Faults(1 << 4);
    /// An object moved faster than [`crate::gate::MAX_OBJECT_SPEED_M_S`] since the last
    /// frame (a perception glitch).
    pub const OBJECT_JUMP: Faults = Faults(1 << 5);
    /// An obstacle with a negative size, or `obstacle_count` above [`FRAME_OBSTACLES`].
    pub const BAD_OBSTACLE: Faults = Faults(1 << 6);
    /// The safety filter did not solve (its fallback, braking, was commanded).
    pub const FILTER_FALLBACK: Faults = Faults(1 << 7);
    /// An IK phase found no in-limits solution for its next pose (the arm holds).
    pub const IK_FAILED: Faults = Faults(1 << 8);
    /// A policy produced a non-finite action (the arm holds).
    pub const POLICY_NON_FINITE: Faults = Faults(1 << 9);
    /// More pairs were close than fit the filter's QP (a warning: the nearest were kept).
    pub const PAIRS_TRUNCATED: Faults = Faults(1 << 10);
    /// A joint speed above [`crate::gate::MAX_JOINT_SPEED_FACTOR`] times the joint's speed
    /// limit (a sensor fault: the drives cannot move that fast).
    pub const JOINT_SPEED_IMPLAUSIBLE: Faults = Faults(1 << 11);
    /// The sequence number advanced by more frames than the time since the reference holds
    /// (a counter glitch).
    pub const SEQUENCE_JUMP: Faults = Faults(1 << 12);

    /// Names of the bits, in bit order, for messages.
    pub const NAMES: [&'static str; 13] = [
        "non-finite input",
        "joint out of range",
        "sequence not increasing",
        "stale timestamp",
        "timestamp jump",
        "object jump",
        "bad obstacle",
        "filter fallback",
        "IK failed",
        "policy non-finite",
        "pairs truncated",
        "joint speed implausible",
        "sequence jump",
    ];

    /// Whether any bit of `other` is set.
    pub const fn contains(self, other: Faults) -> bool {
        self.0 & other.0 != 0
    }

    /// Both sets.
    pub const fn union(self, other: Faults) -> Faults {
        Faults(self.0 | other.0)
    }

    /// No bit set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Faults that make this cycle's command the hold command (everything but the filter's
    /// own fallback, which already brakes, and the truncation warning).
    pub const fn forces_hold(self) -> bool {
        self.0 & !(Faults::FILTER_FALLBACK.0 | Faults::PAIRS_TRUNCATED.0) != 0
    }
}

/// What the cycle did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct CycleStatus {
    /// Phase of the left and right arm ([`Phase::code`]).
    pub phases: [u8; 2],
    /// The policies ran this cycle (a decision step).
    pub policy_step: bool,
    /// Safety filter outcome: 0 solved, 1 max iterations, 2 infeasible, 3 non-finite input,
    /// 4 not run (input fault).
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
    /// Faults of this cycle.
    pub faults: Faults,
}

impl CycleStatus {
    /// The arm's phase.
    pub fn phase(&self, side: usize) -> Option<Phase> {
        self.phases.get(side).and_then(|&c| Phase::from_code(c))
    }
}

/// One cycle's command.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct CommandFrame {
    /// The sensor frame's sequence number this answers.
    pub sequence: u32,
    /// Joint position targets for the end of this cycle, rad.
    pub arm_q_target: [[f32; ARM_DOF]; 2],
    /// Joint velocities, rad/s.
    pub arm_qdot: [[f32; ARM_DOF]; 2],
    /// Wheels: steer angle targets 1-4 (rad), wheel speeds 1-4 (rad/s).
    pub wheels: [f32; WHEEL_ACTION_DIM],
    /// Close (true) or open each gripper.
    pub gripper_closed: [bool; 2],
    /// What happened.
    pub status: CycleStatus,
}

impl SensorFrame {
    /// Largest postcard encoding of a sensor frame, bytes.
    pub const MAX_WIRE_SIZE: usize = <SensorFrame as MaxSize>::POSTCARD_MAX_SIZE;
}

impl CommandFrame {
    /// Largest postcard encoding of a command frame, bytes.
    pub const MAX_WIRE_SIZE: usize = <CommandFrame as MaxSize>::POSTCARD_MAX_SIZE;
}
