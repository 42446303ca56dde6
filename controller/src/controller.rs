//! [`Controller::step`]: one control cycle (../shared/DESIGN.md, "The controller cycle").
//!
//! 1. validate the sensor frame (any fault: the hold command, with the fault bits);
//! 2. forward kinematics of both arms; the phase machine's events and transitions;
//! 3. on decision cycles (every `decimation` cycles) build every agent's observation,
//!    normalise it, run its policy, decode the action;
//! 4. per arm, the proposal: policy phases spread the decided joint increment over the
//!    decision period, IK phases follow their straight Cartesian line, the rest stand still;
//! 5. the safety filter makes the proposal safe (or brakes);
//! 6. the command and the status.
//!
//! No heap, no panics, no clock (time comes in the frame), no global state; every loop has a
//! fixed bound.

use nalgebra::{Matrix3, Vector3};

use crate::base::{SHIPPED_WHEELS, twist_of, wheels_for};
use crate::bundle::{Bundle, BundleError, BundlePayload, PhaseParams};
use crate::frames::{CommandFrame, CycleStatus, FRAME_OBSTACLES, Faults, ObstacleBox, SensorFrame};
use crate::phase::{Phase, PhaseEvents, Side, gripper_closed, next_phase};
use crate::policy::{ActionDecoder, Mlp, MlpScratch, Normalizer, ParamError};
use crate::safety::filter::{FilterOutput, FilterReport};
use crate::safety::geometry::{Capsule, Cuboid, Shape};
use crate::safety::{
    FilterConfig, FilterInput, FilterOutcome, Obstacle, SHIPPED_COLLISION_MODEL, SafetyFilter,
};
use crate::task::observation::{LastActions, ObservationInputs, PoseObs, build_observation, quaternion_of};
use crate::task::predicates::{
    HANDOVER_GRASP_OFFSET_M, RECEIVE_GRASP_OFFSET_M, axis_of, bar_grasp_rotation, bolt_axis_point,
    bolt_half_point, distance, ready_for_ik, yaw_of,
};
use crate::task::{
    ARM_ACTION_DIM, AgentRole, BEAM_PLATE_TARGET_YAW_RAD, OBS_DIM, POLICY_WIDTH, TaskId, WHEEL_ACTION_DIM,
};
use marc_ik::pose::{Pose, pose};
use marc_ik::{ARM_DOF, ArmModel, Link, ModelError, ToolFrame};

/// Fastest an object may move between two frames before the frame is refused, m/s (a held
/// object moves with the gripper, well below this).
pub const MAX_OBJECT_SPEED_M_S: f32 = 3.0;
/// Slack on the object-jump test for perception noise, m.
pub const OBJECT_JUMP_SLACK_M: f32 = 0.02;
/// A measured joint angle this far outside its limits is a sensor fault, rad.
pub const JOINT_RANGE_SLACK_RAD: f32 = 0.05;
/// Most control periods between two frames before it counts as a jump.
pub const MAX_FRAME_GAP_PERIODS: u64 = 3;
/// Longest IK line, control cycles (bounds the line's duration whatever the geometry).
pub const MAX_LINE_CYCLES: u32 = 100_000;
/// Cycles an IK line waits at its goal for the fingertips to arrive (1 s at 100 Hz).
pub const LINE_SETTLE_CYCLES: u32 = 100;
/// Height above its target at which the place line lets an object go, m (it drops onto the
/// surface).
pub const PLACE_CLEARANCE_M: f32 = 0.003;
/// Objective weight multiplier of task 2's left arm while it lets go of the plate and backs off
/// it: the filter changes the other arm's motion first.
pub const PRIORITY_ARM_WEIGHT: f32 = 100.0;
/// How far task 2's left gripper backs straight up off the plate's handle after letting go,
/// m (out of the way of the bolt going into the plate: its handle is 7 cm from the hole).
pub const RETREAT_HEIGHT_M: f32 = 0.10;
/// Fastest measured joint speed at which an arm at the end of an IK line counts as at rest,
/// rad/s (a 1 m lever then moves its fingertips under 3 cm/s).
pub const SETTLED_JOINT_SPEED_RAD_S: f32 = 0.03;
/// Fastest turn of the bolt on task 2's right-arm place line, rad/s. Measured
/// for task 2 on 30 dynamic seeds with the bound on both arms' place lines: 23 episodes
/// complete, against 16 at 0.75 rad/s and 12 at 1.0; at 0.5 the last placements already end
/// near the evaluation's 10 s.
pub const IK_TURN_SPEED_RAD_S: f32 = 0.5;
/// Fastest turn of the bolt on task 3's right-arm place line, rad/s: the bolt handed over
/// turns by up to 2.5 rad to stand upright with the gripper pointing down. Measured, dynamic
/// mode, right placement, 100 seeds (1,000 seeds) with the shipped bundle and with one trained
/// on this code (`runs/ho-c`): 0.5 rad/s 97 %, 71 % (that policy's slower hand-over left the
/// turn unfinished at the evaluation's 10 s); 0.75 97 (98) %, 95 (93) %; 1.0 97 (99) %, 95 (93)
/// %; 1.5 97 %, 95 %.
pub const HANDOVER_PLACE_TURN_SPEED_RAD_S: f32 = 1.0;
/// Task 4: how far above its handle bar a gripper first goes, turned straight down across the
/// bar, before it descends onto the bar, m.
pub const BOX_PREGRASP_HEIGHT_M: f32 = 0.10;
/// Task 4: the joint-space move to the pre-grasp pose runs each joint at most at this fraction
/// of its speed limit.
pub const BOX_PREGRASP_SPEED_FRACTION: f32 = 0.5;
/// Task 4: the grasp pose's elbow (joint 4) must be bent at least this much, rad.
pub const BOX_ELBOW_MARGIN_RAD: f32 = 0.5;
/// Task 4: speed at which the controller drives the base towards the handles while both
/// fingertips are near them but the grasp is out of reach, m/s.
pub const BOX_CLOSING_SPEED_M_S: f32 = 0.15;
/// Task 4: longest the base closes in, s (0.75 m at [`BOX_CLOSING_SPEED_M_S`]); then it stops
/// and the arms keep holding. Measured, dynamic mode, seeds 1,000,000-1,000,999: the base
/// closed in in 826 episodes, for at most 3.03 s (the arms' rise included).
pub const BOX_CLOSING_MAX_S: f32 = 5.0;
/// Task 1's and task 3's bolt place lines: the turns of the bolt about the vertical tried, in
/// order, when the line as chosen cannot be followed without a wrist flip, rad (the bolt is
/// round: any turn about its axis places it as well).
pub const PLACE_YAW_CANDIDATES_RAD: [f32; 8] = [
    0.0,
    core::f32::consts::FRAC_PI_4,
    -core::f32::consts::FRAC_PI_4,
    core::f32::consts::FRAC_PI_2,
    -core::f32::consts::FRAC_PI_2,
    3.0 * core::f32::consts::FRAC_PI_4,
    -3.0 * core::f32::consts::FRAC_PI_4,
    core::f32::consts::PI,
];
/// Task 2's bolt: a place line that starts with the wrist this near its singularity (|q6|, rad)
/// first moves the bolt in joint space to above its hole (and every such move, in any task,
/// ends with the wrist at least this far from it). Measured, dynamic mode, seeds
/// 1,000,000-1,000,099: in 5 of the 8 right-placement failures the line started with q6
/// within 0.06-0.21 rad of 0 and joint 5 at its limit; the wrist swung at its speed limits,
/// and the bolt ended off its hole or pushed the plate off the beam.
pub const PLACE_WRIST_SINGULAR_RAD: f32 = 0.3;
/// Height above the place line's goal to which a bolt goes first in joint space (task 2's from
/// a singular wrist; tasks 1 and 3 when no checked line can be followed), m.
pub const PLACE_ABOVE_HOLE_M: f32 = 0.04;
/// That joint-space move runs each joint at most at this fraction of its speed limit.
pub const PLACE_ABOVE_HOLE_SPEED_FRACTION: f32 = 0.5;
/// Fingertips nearer than this to the bolt or plate they approach have the policy's joint
/// speeds scaled down to at most [`APPROACH_SLOW_SPEED_RAD_S`], m. Measured, task 2, dynamic
/// mode, seeds 1,000,000-1,000,099: 3 of the right arm's bolts were knocked over as the grasp
/// began, the policy having brought the fingers over the bolt with the wrist at its speed
/// limits (the arm coasted on into the bolt's top).
pub const APPROACH_SLOW_DISTANCE_M: f32 = 0.12;
/// Fastest joint speed of the policy's approach near its object, rad/s. Measured, task 2,
/// dynamic mode, 100 seeds, right pick-up / placement: unslowed 97 / 97 %; within 0.12 m at
/// 1.5 rad/s 99 / 97, 1.0 100 / 100, 0.7 100 / 100; within 0.08 m at 1.0 rad/s 96 / 94 %.
pub const APPROACH_SLOW_SPEED_RAD_S: f32 = 1.0;
/// Most place-line goals a bolt's place tries: [`PLACE_YAW_CANDIDATES_RAD`] either way up.
pub const PLACE_CANDIDATES: u8 = 2 * PLACE_YAW_CANDIDATES_RAD.len() as u8;
/// Most times a bolt's place line (tasks 1 and 3) starts again because the bolt was not
/// upright at its end.
pub const MAX_PLACE_RETRIES: u8 = 2;
/// A bolt counts as upright at the end of its place line within this of vertical, rad (the
/// evaluation counts a placement within 0.2 rad).
pub const PLACE_UPRIGHT_TOLERANCE_RAD: f32 = 0.1;
/// Points at which a candidate place line is solved (each with `solve_nearest` from the
/// previous point's solution, as the cycle follows the line) to check it. One candidate is
/// checked per cycle (6 IK solves), at most 16 in as many cycles while the arm holds.
pub const PLACE_CHECK_WAYPOINTS: usize = 6;
/// Largest joint step between two checked points of a followable place line, rad: a wrist
/// that flips or swings through its singularity (q6 near 0) jumps by more. Measured, task 1,
/// 1,000 dynamic seeds, right placement: 0.5 rad 90 %, 0.8 92 %, 1.2 94 %, 1.6 93 %.
pub const PLACE_CHECK_MAX_STEP_RAD: f32 = 1.2;

/// Task 3: a receive line that has run out of time with the right fingertips farther than
/// this from the grasp point does not close the gripper: it starts again from where the arm
/// is (a gripper closed on nothing, the left arm lets go of the bolt), m.
pub const RECEIVE_CONFIRM_M: f32 = 0.02;
/// Task 3: receive lines checked before the line as chosen is taken: the fingers rolled the
/// short way and the other way round (`Controller::receive_line`).
pub const RECEIVE_CANDIDATES: u8 = 2;
/// Most times a receive line starts again that way; then the arm holds (the left arm keeps the
/// bolt).
pub const MAX_RECEIVE_RETRIES: u8 = 2;
/// Task 3: the right wrist's roll before the receive line (`Controller::receive_roll`) at this
/// fraction of each joint's speed limit.
pub const RECEIVE_ROLL_SPEED_FRACTION: f32 = 0.5;
/// Task 3: in Transport, joint 7 of the right arm turns the receive's wrist roll back
/// (`Controller::unroll_step`) at this fraction of its speed limit.
pub const UNROLL_SPEED_FRACTION: f32 = 0.5;
/// Task 3: the right arm turns its receive's roll back only once its fingertips are this far
/// from the left fingertips, m: the bolt's far end is 8 cm from the right fingertips (a 10 cm
/// bolt held 3 cm off its centre) and sweeps round the gripper axis as the wrist turns; 4 cm
/// more keep it off the left gripper's open fingers.
pub const UNROLL_CLEARANCE_M: f32 = 0.12;
/// Task 3: the roll before the receive line is a wrist roll only: joints 1-6 move no more
/// than this, rad, and joint 7 no more than a quarter turn (the roll the short way) and this.
/// A roll that needs more (joint 7 at its limit: the nearest solution flips the wrist) swung
/// the fingertips 30 cm in joint space (`Controller::receive_roll`); past its limit joint 7
/// would roll the long way round, the open fingers sweeping past the bolt.
pub const RECEIVE_ROLL_MAX_JOINT_STEP_RAD: f32 = 0.2;

type ArmPolicy<'a> = AgentPolicy<'a, ARM_ACTION_DIM>;
type WheelPolicy<'a> = AgentPolicy<'a, WHEEL_ACTION_DIM>;

/// One agent's network with its normaliser and decoder, borrowing the bundle.
#[derive(Clone, Copy, Debug)]
struct AgentPolicy<'a, const OUT: usize> {
    normalizer: Normalizer<'a, OBS_DIM>,
    network: Mlp<'a, OBS_DIM, POLICY_WIDTH, OUT>,
    decoder: ActionDecoder<'a, OUT>,
}

impl<'a, const OUT: usize> AgentPolicy<'a, OUT> {
    fn new(record: &crate::bundle::AgentRecord<'a>) -> Result<Self, ParamError> {
        Ok(Self {
            normalizer: Normalizer::new(record.obs_mean, record.obs_std)?,
            network: Mlp::from_le_bytes(record.params)?,
            decoder: ActionDecoder::new(record.action_scale)?,
        })
    }

    /// The decoded action, or `None` when anything on the way was not finite.
    fn act(&self, obs: &[f32; OBS_DIM], scratch: &mut MlpScratch<POLICY_WIDTH>) -> Option<[f32; OUT]> {
        let x = self.normalizer.apply(obs).ok()?;
        let decoded = self.decoder.decode(&self.network.forward(&x, scratch));
        decoded.is_clean().then_some(decoded.command)
    }
}

/// Why a controller could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerError {
    /// The bundle was refused.
    Bundle(BundleError),
    /// A policy tensor was refused (the bundle checks make this unreachable for a parsed bundle).
    Policy(ParamError),
    /// The arm model does not build.
    Model(ModelError),
    /// The safety filter's configuration was refused.
    Filter(crate::safety::ConfigError),
}

impl core::fmt::Display for ControllerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ControllerError::Bundle(e) => write!(f, "bundle: {e}"),
            ControllerError::Policy(e) => write!(f, "policy: {e}"),
            ControllerError::Model(e) => write!(f, "arm model: {e}"),
            ControllerError::Filter(e) => write!(f, "safety filter: {e}"),
        }
    }
}

impl core::error::Error for ControllerError {}

/// A straight Cartesian line of the fingertip frame, followed by IK one cycle at a time.
#[derive(Clone, Copy, Debug)]
struct IkLine {
    start: Pose<f32>,
    goal: Pose<f32>,
    /// Cycles the whole line takes.
    cycles: u32,
    /// Cycles done.
    done: u32,
    /// A joint-space move instead of a Cartesian line: the joints go from the first
    /// configuration to the second (whose fingertip pose is `goal`) in `cycles` equal steps.
    joints: Option<([f32; ARM_DOF], [f32; ARM_DOF])>,
    /// Which part of a move made of several this is. A stage that has arrived hands over to
    /// the next one; only a [`LineStage::Final`] line finishes.
    stage: LineStage,
}

/// The stages of the moves made of several lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LineStage {
    /// The last (or only) line of a move: the one whose end ends the phase.
    Final,
    /// Task 4's grasp: the gripper rises straight up to the pre-grasp height.
    BoxRise,
    /// Task 4's grasp: a joint-space move to the pre-grasp pose above the bar.
    BoxOver,
    /// A bolt: a joint-space move to above its hole or target, the bolt upright (the place
    /// line down follows). Task 2 from a singular wrist; tasks 1 and 3 when no checked line
    /// can be followed.
    AboveHole,
    /// Tasks 1 and 3: the arm holds while the place line's candidate `next` is checked (one per
    /// cycle; [`Controller::place_line`]); with `detour`, a joint-space move to above the
    /// target follows when none passes.
    PlaceCheck {
        /// The candidate checked next.
        next: u8,
        /// Whether the line may still make the detour.
        detour: bool,
    },
    /// Task 3's receive: the arm holds while the receive line's candidate `next` is checked
    /// (one per cycle; [`Controller::receive_line`]).
    ReceiveCheck {
        /// The candidate checked next.
        next: u8,
    },
    /// Task 3's receive: a joint-space move that rolls the right gripper about its axis where
    /// it is ([`Controller::receive_roll`]); the receive line follows.
    ReceiveRoll,
}

impl IkLine {
    /// A line at `speed_m_s` (m/s) that also turns the fingertip frame no faster than
    /// `turn_speed_rad_s` (rad/s) where that is given.
    fn new(
        start: Pose<f32>,
        goal: Pose<f32>,
        speed_m_s: f32,
        turn_speed_rad_s: Option<f32>,
        dt: f32,
    ) -> Self {
        let length = (goal.translation.vector - start.translation.vector).norm();
        let per_cycle = speed_m_s * dt;
        let by_length = if per_cycle > 0.0 { length / per_cycle } else { 1.0 };
        let by_turn = match turn_speed_rad_s {
            Some(speed) if speed * dt > 0.0 => marc_ik::path::turn_angle(&start, &goal) / (speed * dt),
            _ => 0.0,
        };
        let cycles = if by_length.is_finite() && by_turn.is_finite() {
            libm::ceilf(by_length.max(by_turn))
        } else {
            1.0
        };
        let cycles = if cycles >= 1.0 && cycles <= MAX_LINE_CYCLES as f32 { cycles as u32 } else { 1 };
        IkLine { start, goal, cycles, done: 0, joints: None, stage: LineStage::Final }
    }

    /// A joint-space move from `q0` to `q1` (fingertips from `start` to `goal`), each joint at
    /// most at `fraction` of its speed limit `vmax`.
    fn joint_move(
        start: Pose<f32>,
        goal: Pose<f32>,
        q0: [f32; ARM_DOF],
        q1: [f32; ARM_DOF],
        vmax: &[f32; ARM_DOF],
        fraction: f32,
        dt: f32,
    ) -> Self {
        let mut longest = 0.0f32;
        for ((&a, &b), &v) in q0.iter().zip(q1.iter()).zip(vmax.iter()) {
            let per_cycle = v * fraction * dt;
            if per_cycle > 0.0 {
                longest = longest.max(libm::fabsf(b - a) / per_cycle);
            }
        }
        let cycles = libm::ceilf(longest);
        let cycles = if cycles >= 1.0 && cycles <= MAX_LINE_CYCLES as f32 { cycles as u32 } else { 1 };
        IkLine { start, goal, cycles, done: 0, joints: Some((q0, q1)), stage: LineStage::Final }
    }

    /// The reference has reached the goal and the fingertips have followed it there (within
    /// half of `tolerance`, m) and come to rest (every measured joint speed in `arm_qdot` under
    /// [`SETTLED_JOINT_SPEED_RAD_S`]), or [`LINE_SETTLE_CYCLES`] more cycles have passed. A
    /// filter that slows the arm must not end the line (and open the gripper) short of its
    /// goal, and a gripper that opens on the move throws what it held.
    fn finished(&self, tip: &Vector3<f32>, arm_qdot: &[f32; ARM_DOF], tolerance: f32) -> bool {
        self.stage == LineStage::Final && self.arrived(tip, arm_qdot, tolerance)
    }

    /// [`Self::finished`] for any move, a pre-grasp move included.
    fn arrived(&self, tip: &Vector3<f32>, arm_qdot: &[f32; ARM_DOF], tolerance: f32) -> bool {
        let arrived = (tip - self.goal.translation.vector).norm() < 0.5 * tolerance;
        let settled = arm_qdot.iter().all(|v| v.abs() < SETTLED_JOINT_SPEED_RAD_S);
        self.done >= self.cycles
            && ((arrived && settled) || self.done >= self.cycles.saturating_add(LINE_SETTLE_CYCLES))
    }
}

/// The smallest turn that stands the axis (z column) of `r_obj` upright, either way up,
/// whichever is nearer (at most a quarter turn; none when it is already upright).
fn upright_turn(r_obj: &nalgebra::Rotation3<f32>) -> nalgebra::Rotation3<f32> {
    let axis = r_obj.matrix().column(2).into_owned();
    let vertical = if axis.z >= 0.0 { Vector3::z() } else { -Vector3::z() };
    let normal = axis.cross(&vertical);
    let sin = normal.norm();
    if sin > 1e-6 {
        let angle = libm::atan2f(sin, axis.dot(&vertical));
        nalgebra::Rotation3::from_matrix_unchecked(marc_ik::pose::rot_axis(&(normal / sin), angle))
    } else {
        nalgebra::Rotation3::identity()
    }
}

/// The place lines checked for wrist flips before they start and started again when the
/// bolt is not upright at their end: the bolts of task 1 and task 3's right arm.
fn replans_place_line(task: TaskId, side: Side) -> bool {
    matches!((task, side), (TaskId::BoltPickPlace, _) | (TaskId::BoltHandover, Side::Right))
}

/// The tasks whose arms' approach is slowed near the object on the table: task 2's (measured,
/// task 1, dynamic mode, 100 seeds: pick-up 99 / 100 → 95 / 100 %, placement 99 / 97 → 93 /
/// 95 % slowed; its policy comes in slower and aligns late).
fn slows_near_object(task: TaskId) -> bool {
    task == TaskId::BeamPlate
}

/// The index in the frame's objects of what `side` carries to its target.
fn carried_object(task: TaskId, side: Side) -> usize {
    match (task, side) {
        (TaskId::BoltPickPlace | TaskId::BeamPlate, Side::Right) => 1,
        _ => 0,
    }
}

/// One arm's phase-machine state.
#[derive(Clone, Copy, Debug)]
struct ArmState {
    phase: Phase,
    line: Option<IkLine>,
    /// Cycles since the gripper command last changed.
    gripper_cycles: u32,
    gripper_closed: bool,
    /// Joint increment decided by the policy for this decision step, rad.
    increment: [f32; ARM_DOF],
    /// Task 4: the pre-grasp configuration found when the grasp began.
    pregrasp_q: Option<[f32; ARM_DOF]>,
    /// Place lines started again from where the arm is, after one ended with the object not
    /// upright in the grip.
    place_retries: u8,
    /// Receive lines started again after one ran out of time short of the grasp point.
    receive_retries: u8,
    /// Task 3's right arm: joint 7 when the receive began, rad.
    receive_q7: Option<f32>,
    /// Task 3's right arm: how much of the receive's wrist roll joint 7 still turns back in
    /// Transport, rad (signed; [`Controller::unroll_step`]).
    unroll_left_rad: f32,
}

impl ArmState {
    const START: ArmState = ArmState {
        phase: Phase::Approach,
        line: None,
        gripper_cycles: 0,
        gripper_closed: false,
        increment: [0.0; ARM_DOF],
        pregrasp_q: None,
        place_retries: 0,
        receive_retries: 0,
        receive_q7: None,
        unroll_left_rad: 0.0,
    };
}

/// The last accepted frame's facts, for the sequence, timestamp and jump checks.
#[derive(Clone, Copy, Debug)]
struct Previous {
    sequence: u32,
    timestamp_us: u64,
    objects: [[f32; 3]; 2],
}

/// The runtime: a validated bundle's policies, the arm models, the safety filter and the
/// state of the phase machines.
#[derive(Clone, Debug)]
pub struct Controller<'a> {
    task: TaskId,
    dt: f32,
    decimation: u16,
    phase_params: PhaseParams,
    filter: SafetyFilter<f32>,
    arm_policies: [ArmPolicy<'a>; 2],
    wheel_policy: Option<WheelPolicy<'a>>,
    scratch: MlpScratch<POLICY_WIDTH>,
    state: [ArmState; 2],
    wheels: [f32; WHEEL_ACTION_DIM],
    actions: LastActions,
    previous: Option<Previous>,
    last_command: CommandFrame,
    /// Last cycle's filtered base twist `(vx, vy, ω)` (box task).
    last_base: [f32; 3],
    /// Task 4: both fingertips have come near their handles while the grasp was out of reach;
    /// the arms have risen above the handles and the controller drives the base towards them
    /// until both grasps are reachable.
    box_closing: bool,
    /// Task 4: cycles the base has closed in for.
    box_closing_cycles: u32,
    /// Each arm's held object as a capsule in its link-7 frame (constant: the fingertip frame
    /// is fixed in link 7), used while the arm holds it.
    held: [Option<Capsule<f32>>; 2],
    /// The safety filter runs (the default); off only for the evaluation's ablation.
    filter_enabled: bool,
    cycle: u64,
}

/// The held object's capsule in link 7's frame, per task and arm: a bolt (0.10 m long, r 8 mm)
/// along the gripper axis, centred on the fingertip centre (task 3: [`HANDOVER_GRASP_OFFSET_M`]
/// ahead of it); the plate is approximated by a
/// capsule across the gripper; the box (held by both arms) is left to the scene.
pub fn held_capsule(task: TaskId, side: Side, tip_in_l7: &Pose<f32>) -> Option<Capsule<f32>> {
    let c = tip_in_l7.translation.vector;
    let axis = tip_in_l7.rotation.matrix().column(2).into_owned();
    let across = tip_in_l7.rotation.matrix().column(0).into_owned();
    match (task, side) {
        (TaskId::BoxTransport, _) => None,
        (TaskId::BeamPlate, Side::Left) => {
            Some(Capsule { a: c - across * 0.10, b: c + across * 0.10, radius: 0.02 })
        }
        // Task 3's grippers hold the bolt by one half: its centre is ahead of the fingertips.
        (TaskId::BoltHandover, _) => {
            let centre = c + axis * HANDOVER_GRASP_OFFSET_M;
            Some(Capsule { a: centre - axis * 0.05, b: centre + axis * 0.05, radius: 0.008 })
        }
        _ => Some(Capsule { a: c - axis * 0.05, b: c + axis * 0.05, radius: 0.008 }),
    }
}

impl<'a> Controller<'a> {
    /// Parses and checks `bundle` for the shipped robot, then builds the controller.
    pub fn from_bytes(bundle: &'a [u8]) -> Result<Self, ControllerError> {
        let bundle = Bundle::parse(bundle).map_err(ControllerError::Bundle)?;
        Self::new(bundle.payload)
    }

    /// A controller for an already validated payload.
    pub fn new(payload: BundlePayload<'a>) -> Result<Self, ControllerError> {
        let left = ArmModel::new(&marc_ik::LEFT_ARM).map_err(ControllerError::Model)?;
        let right = ArmModel::new(&marc_ik::RIGHT_ARM).map_err(ControllerError::Model)?;
        let f = payload.filter;
        let mut config = FilterConfig::<f32>::default_100hz();
        config.dt = payload.control_period_s;
        config.safety_distance = f.safety_distance_m;
        config.activation_distance = f.activation_distance_m;
        config.gamma = f.barrier_gamma;
        config.joint_margin = f.joint_margin_rad;
        config.joint_acceleration = [f.joint_acceleration_rad_s2.unwrap_or(f32::INFINITY); ARM_DOF];
        config.max_iterations = f.max_iterations as u32;
        config.validate().map_err(ControllerError::Filter)?;
        let held = [(Side::Left, &left), (Side::Right, &right)].map(|(side, arm)| {
            let f = arm.frames(&[0.0; ARM_DOF]);
            held_capsule(payload.task, side, &(f.link(Link::L7).inverse() * f.tool(ToolFrame::Fingertips)))
        });
        let record = |role: AgentRole| payload.agents.iter().find(|a| a.role == role);
        let missing = ControllerError::Bundle(BundleError::WrongAgents {
            task: payload.task,
            index: 0,
            expected: Some(AgentRole::LeftArm),
            found: None,
        });
        let arm_policy = |role| match record(role) {
            Some(r) => ArmPolicy::new(r).map_err(ControllerError::Policy),
            None => Err(missing.clone()),
        };
        let arm_policies = [arm_policy(AgentRole::LeftArm)?, arm_policy(AgentRole::RightArm)?];
        let wheel_policy = match record(AgentRole::Wheels) {
            Some(r) => Some(WheelPolicy::new(r).map_err(ControllerError::Policy)?),
            None => None,
        };
        Ok(Controller {
            task: payload.task,
            dt: payload.control_period_s,
            decimation: payload.decimation,
            phase_params: payload.phase,
            // The 19 KB filter is built here, in place (see `with_valid_config`); it also
            // owns the arm models the cycle uses.
            filter: SafetyFilter::with_valid_config(left, right, &SHIPPED_COLLISION_MODEL, config),
            arm_policies,
            wheel_policy,
            scratch: MlpScratch::new(),
            state: [ArmState::START; 2],
            wheels: [0.0; WHEEL_ACTION_DIM],
            actions: LastActions::default(),
            previous: None,
            last_command: CommandFrame::default(),
            last_base: [0.0; 3],
            box_closing: false,
            box_closing_cycles: 0,
            held,
            filter_enabled: true,
            cycle: 0,
        })
    }

    /// The task.
    pub fn task(&self) -> TaskId {
        self.task
    }

    /// Turns the safety filter off (`false`) or on: the evaluation's ablation, which shows what
    /// the filter prevents. Off, the proposals go out as they are. Never switch it off on a
    /// robot.
    pub fn set_filter_enabled(&mut self, enabled: bool) {
        self.filter_enabled = enabled;
    }

    /// Task 4: the arms hold above their handles while the base closes in (see
    /// [`BOX_CLOSING_SPEED_M_S`]).
    pub fn box_closing(&self) -> bool {
        self.box_closing
    }

    /// Current phase of an arm.
    pub fn phase(&self, side: Side) -> Phase {
        self.state.get(side.index()).map_or(Phase::Hold, |s| s.phase)
    }

    /// Back to the start of the task: phases, actions, timing checks and the filter's warm
    /// start are forgotten (the bundle stays).
    pub fn reset(&mut self) {
        self.state = [ArmState::START; 2];
        self.wheels = [0.0; WHEEL_ACTION_DIM];
        self.actions = LastActions::default();
        self.previous = None;
        self.last_command = CommandFrame::default();
        self.last_base = [0.0; 3];
        self.box_closing = false;
        self.box_closing_cycles = 0;
        self.cycle = 0;
        self.filter.reset();
    }

    /// One control cycle.
    pub fn step(&mut self, frame: &SensorFrame) -> CommandFrame {
        let faults = self.validate(frame);
        // A frame that is in order and finite becomes the reference for the next one even when
        // it is refused for a jump (its time or an object moved too far): the hold lasts one
        // cycle and the stream re-anchors, instead of every later frame jumping from a stale
        // reference forever.
        let in_order =
            Faults::NON_FINITE_INPUT.union(Faults::SEQUENCE_NOT_INCREASING).union(Faults::STALE_TIMESTAMP);
        if !faults.contains(in_order) {
            self.previous = Some(Previous {
                sequence: frame.sequence,
                timestamp_us: frame.timestamp_us,
                objects: frame.objects.map(|o| o.position),
            });
        }
        if faults.forces_hold() {
            return self.hold(frame, faults);
        }
        let mut faults = faults;
        let dt = self.dt;
        // Forward kinematics, once per arm: fingertip, palm and link-7 poses.
        let frames = Side::ALL.map(|s| s.of(self.filter.arms()).frames(s.of(&frame.arm_q)));
        let tips = frames.each_ref().map(|f| f.tool(ToolFrame::Fingertips));
        let palms = frames.each_ref().map(|f| f.tool(ToolFrame::Palm));
        // Which approaching arms may start their IK line now: ready for IK (the paper's
        // condition) and the line's goal within the joint limits, as training grants a grasp
        // (measured: box-transport arms ready 10 cm short of handles out of their reach, every
        // grasp line failing its IK at once).
        let mut may_start = [false; 2];
        let mut box_near = [false; 2];
        for side in Side::ALL {
            if side.of(&self.state).phase != Phase::Approach {
                continue;
            }
            let (object, _) = self.object_and_target(side, frame, &tips[0].translation.vector);
            let tip_pose = side.of(&tips);
            let (tip, palm) = (tip_pose.translation.vector, side.of(&palms).translation.vector);
            let p = &self.phase_params;
            let ready = ready_for_ik(
                &[palm.x, palm.y, palm.z],
                &[tip.x, tip.y, tip.z],
                &object,
                p.handover_distance_m,
                p.alignment_tolerance_m,
            );
            if self.task == TaskId::BoxTransport {
                // Task 4 as training grants it: the fingertips within the hand-over distance
                // of the handle, and the pre-grasp and grasp poses within the limits (no
                // alignment: training grants the lift without it, and measured, policies
                // waiting for it hovered at the handles and knocked the box away).
                // While the base closes in, the arms have risen off their handles on purpose.
                let near = distance(&[tip.x, tip.y, tip.z], &object) < p.handover_distance_m;
                let near = near || self.box_closing;
                *side.of_mut(&mut box_near) = near;
                *side.of_mut(&mut may_start) =
                    near && self.box_pregrasp(tip_pose, side, frame, object, side.of(&frame.arm_q)).is_some();
                continue;
            }
            if ready {
                let goal = if self.task == TaskId::BoltHandover && side == Side::Right {
                    receive_goal(tip_pose, frame, object, false)
                } else {
                    self.grasp_line(tip_pose, side, frame, object).goal
                };
                let reachable = side
                    .of(self.filter.arms())
                    .solve_nearest(&goal, ToolFrame::Fingertips, side.of(&frame.arm_q))
                    .is_ok_and(|sol| sol.within_limits);
                *side.of_mut(&mut may_start) = reachable;
            }
        }
        // Task 4: both arms start their grasps together (training grants the lift when both
        // fingertips are near their handles at once; the base stops as soon as one arm
        // leaves Approach).
        if self.task == TaskId::BoxTransport {
            let both = may_start.iter().all(|&m| m) && box_near.iter().all(|&n| n);
            may_start = [both; 2];
            // Both fingertips near their handles, a grasp out of reach: the arms rise straight
            // up to the pre-grasp height and hold there, and the base closes in (measured,
            // dynamic mode, 100 seeds: 13 of 15 failures never began a grasp; on seeds
            // 1,000,009, 1,000,016 and 1,000,025, `box_reach_probe`, both tips were 5-10 cm from
            // their handles with the elbows nearly straight, and a grasp from above needed the
            // base 5-27 cm nearer; the policies stretched the arms into the box, pushed it away
            // and never came back). 15 cm/s is a first choice, not tuned.
            let approaching = self.state.iter().all(|s| s.phase == Phase::Approach);
            if !both && !self.box_closing && approaching && box_near.iter().all(|&n| n) {
                let rise = Side::ALL.map(|side| {
                    let (object, _) = self.object_and_target(side, frame, &tips[0].translation.vector);
                    self.box_rise(side.of(&tips), side, object, side.of(&frame.arm_q))
                });
                if let [Some(left), Some(right)] = rise {
                    self.box_closing = true;
                    for (st, line) in self.state.iter_mut().zip([left, right]) {
                        st.line = Some(line);
                    }
                }
            }
        }
        // Task 4: a grasp stage that has arrived hands over to the next one, aimed at where
        // the bar is now.
        for side in Side::ALL {
            let tol = self.phase_params.place_tolerance_m;
            let tip_pose = side.of(&tips);
            let st = side.of(&self.state);
            let Some(line) = st.line else { continue };
            if st.phase != Phase::Grasp
                || !matches!(line.stage, LineStage::BoxRise | LineStage::BoxOver)
                || !line.arrived(&tip_pose.translation.vector, side.of(&frame.arm_qdot), tol)
            {
                continue;
            }
            let (object, _) = self.object_and_target(side, frame, &tips[0].translation.vector);
            let q = side.of(&frame.arm_q);
            let next = if line.stage == LineStage::BoxRise {
                // Aimed at the bar where it is now; else the pre-grasp configuration found
                // when the grasp began, from where the arm is now.
                self.box_pregrasp(tip_pose, side, frame, object, q).map(|(_, over)| over).or_else(|| {
                    let arm = side.of(self.filter.arms());
                    st.pregrasp_q.map(|q_pre| {
                        let goal = arm.frames(&q_pre).tool(ToolFrame::Fingertips);
                        let mut over = IkLine::joint_move(
                            *tip_pose,
                            goal,
                            *q,
                            q_pre,
                            arm.speed_limits(),
                            BOX_PREGRASP_SPEED_FRACTION,
                            self.dt,
                        );
                        over.stage = LineStage::BoxOver;
                        over
                    })
                })
            } else {
                Some(self.grasp_line(tip_pose, side, frame, object))
            };
            let st = side.of_mut(&mut self.state);
            match next {
                Some(next) => st.line = Some(next),
                None => {
                    faults = faults.union(Faults::IK_FAILED);
                    st.phase = Phase::Hold;
                }
            }
        }
        // Place lines in stages: task 2's bolt above its hole after the joint-space move takes
        // the place line down; a bolt's line whose candidate did not pass has the next one
        // checked. From where the arm is, aimed by the object and target as measured now.
        for side in Side::ALL {
            let st = side.of(&self.state);
            let Some(line) = st.line else { continue };
            let tip_pose = side.of(&tips);
            let tol = self.phase_params.place_tolerance_m;
            let (candidate, detour) = match line.stage {
                LineStage::AboveHole
                    if line.arrived(&tip_pose.translation.vector, side.of(&frame.arm_qdot), tol) =>
                {
                    (0, false)
                }
                LineStage::PlaceCheck { next, detour } => (next, detour),
                _ => continue,
            };
            if st.phase != Phase::Place {
                continue;
            }
            let (_, target) = self.object_and_target(side, frame, &tips[0].translation.vector);
            let next = self.place_line(tip_pose, side, frame, target, detour, candidate);
            side.of_mut(&mut self.state).line = Some(next);
        }
        // Task 3's receive in stages: the next candidate line checked; a line out of time
        // short of the grasp point starts again (see [`RECEIVE_CONFIRM_M`]).
        if self.task == TaskId::BoltHandover {
            let side = Side::Right;
            let st = side.of(&self.state);
            let tip_pose = side.of(&tips);
            let tip = tip_pose.translation.vector;
            let qdot = side.of(&frame.arm_qdot);
            let tol = self.phase_params.place_tolerance_m;
            let (object, _) = self.object_and_target(side, frame, &tips[0].translation.vector);
            if let Some(line) = st.line
                && st.phase == Phase::Receive
                && !st.gripper_closed
            {
                if let LineStage::ReceiveCheck { next } = line.stage {
                    let checked = self.receive_line(tip_pose, frame, object, next);
                    side.of_mut(&mut self.state).line = Some(checked);
                } else if line.stage == LineStage::ReceiveRoll && line.arrived(&tip, qdot, tol) {
                    let receive = self.receive_line(tip_pose, frame, object, 0);
                    side.of_mut(&mut self.state).line = Some(receive);
                } else if line.stage == LineStage::Final
                    && line.finished(&tip, qdot, tol)
                    && distance(&[tip.x, tip.y, tip.z], &object) > RECEIVE_CONFIRM_M
                {
                    // Started again; out of retries, the arm holds.
                    let again = (st.receive_retries < MAX_RECEIVE_RETRIES)
                        .then(|| self.receive_line(tip_pose, frame, object, 0));
                    let st = side.of_mut(&mut self.state);
                    match again {
                        Some(again) => {
                            st.line = Some(again);
                            st.receive_retries += 1;
                        }
                        None => {
                            faults = faults.union(Faults::IK_FAILED);
                            st.phase = Phase::Hold;
                        }
                    }
                }
            }
        }
        // A bolt's place line (tasks 1 and 3) that has ended with the bolt not upright (it
        // turns in the fingers; task 3's right gripper holds it by one end) starts again from
        // where the arm is, aimed by the bolt as it is measured now (measured, task 3, dynamic
        // mode: bolts let go 0.3 rad off upright fell over).
        for side in Side::ALL {
            let st = side.of(&self.state);
            let Some(line) = st.line else { continue };
            let tip_pose = side.of(&tips);
            let tol = self.phase_params.place_tolerance_m;
            if !replans_place_line(self.task, side)
                || st.phase != Phase::Place
                || st.place_retries >= MAX_PLACE_RETRIES
                || !line.finished(&tip_pose.translation.vector, side.of(&frame.arm_qdot), tol)
            {
                continue;
            }
            let upright = frame.objects.get(carried_object(self.task, side)).is_some_and(|o| {
                let [_, _, axis_z] = axis_of(o.rotation);
                libm::fabsf(axis_z) >= libm::cosf(PLACE_UPRIGHT_TOLERANCE_RAD)
            });
            if upright {
                continue;
            }
            let (_, target) = self.object_and_target(side, frame, &tips[0].translation.vector);
            let again = self.place_line(tip_pose, side, frame, target, false, 0);
            let st = side.of_mut(&mut self.state);
            st.line = Some(again);
            st.place_retries += 1;
        }
        // Phase machine: events from this frame, transitions from the phases as they were.
        let before = self.state.map(|s| s.phase);
        for side in Side::ALL {
            let (object, target) = self.object_and_target(side, frame, &tips[0].translation.vector);
            let tip_pose = side.of(&tips);
            let tip = tip_pose.translation.vector;
            let tip_arr = [tip.x, tip.y, tip.z];
            let p = &self.phase_params;
            let st = side.of(&self.state);
            let events = PhaseEvents {
                ready_for_ik: *side.of(&may_start),
                near_target: distance(&tip_arr, &target) < p.handover_distance_m,
                line_done: st
                    .line
                    .is_some_and(|l| l.finished(&tip, side.of(&frame.arm_qdot), p.place_tolerance_m)),
                // The gripper has been where the phase wants it (closed on the object in Grasp
                // and Receive, open in Release) for the grasp time: an open gripper that the
                // phase has not closed yet is not done, however long it has been open.
                gripper_done: st.gripper_cycles >= p.grasp_cycles as u32
                    && st.gripper_closed == gripper_closed(st.phase, true),
                partner: *side.other().of(&before),
                fault: false,
            };
            let next = next_phase(self.task, side, st.phase, &events);
            if next != st.phase {
                let box_grasp = match next {
                    Phase::Grasp if self.task == TaskId::BoxTransport => {
                        self.box_pregrasp(tip_pose, side, frame, object, side.of(&frame.arm_q))
                    }
                    _ => None,
                };
                let pregrasp_q = box_grasp.and_then(|(_, over)| over.joints.map(|(_, q_pre)| q_pre));
                let line = match next {
                    Phase::Grasp if self.task == TaskId::BoxTransport => Some(
                        box_grasp
                            .map_or_else(|| self.grasp_line(tip_pose, side, frame, object), |(up, _)| up),
                    ),
                    Phase::Grasp => Some(self.grasp_line(tip_pose, side, frame, object)),
                    Phase::Receive => Some(
                        self.receive_roll(tip_pose, frame, object)
                            .unwrap_or_else(|| self.receive_line(tip_pose, frame, object, 0)),
                    ),
                    Phase::Place => Some(self.place_line(tip_pose, side, frame, target, true, 0)),
                    Phase::Lift => {
                        Some(self.line_to(tip_pose, [tip.x, tip.y, tip.z + self.phase_params.lift_height_m]))
                    }
                    Phase::Retreat => Some(self.line_to(tip_pose, [tip.x, tip.y, tip.z + RETREAT_HEIGHT_M])),
                    _ => None,
                };
                let q7 = side.of(&frame.arm_q)[ARM_DOF - 1];
                let st = side.of_mut(&mut self.state);
                if next == Phase::Receive {
                    st.receive_q7 = Some(q7);
                }
                if st.phase == Phase::Receive && next == Phase::Transport {
                    // Joint 7 goes back where the policy had it (the roll is at most half a
                    // turn, the receive's roll a quarter turn and 0.2 rad; else none).
                    let back = st.receive_q7.map_or(0.0, |q0| q0 - q7);
                    st.unroll_left_rad = if libm::fabsf(back) <= core::f32::consts::PI { back } else { 0.0 };
                }
                st.pregrasp_q = pregrasp_q;
                st.phase = next;
                st.line = line;
            }
        }
        // Decisions.
        let policy_step = self.cycle.is_multiple_of(self.decimation.max(1) as u64);
        if policy_step {
            let inputs = ObservationInputs {
                arm_q: frame.arm_q,
                wheels: frame.wheels,
                grippers: tips.map(|t| {
                    let v = t.translation.vector;
                    PoseObs { position: [v.x, v.y, v.z], rotation: quaternion_of(t.rotation.matrix()) }
                }),
                objects: frame.objects.map(|o| o.obs()),
                targets: frame.targets,
                actions: self.actions,
                holding: self.state.map(|s| s.phase.holds()),
            };
            for side in Side::ALL {
                let role = match side {
                    Side::Left => AgentRole::LeftArm,
                    Side::Right => AgentRole::RightArm,
                };
                let obs = build_observation(role, &inputs);
                let action = side.of(&self.arm_policies).act(&obs, &mut self.scratch);
                let st = side.of_mut(&mut self.state);
                match action {
                    Some(inc) => st.increment = inc,
                    None => {
                        faults = faults.union(Faults::POLICY_NON_FINITE);
                        st.phase = Phase::Hold;
                        st.increment = [0.0; ARM_DOF];
                    }
                }
            }
            let [left, right] = &self.state;
            self.actions.left = left.increment;
            self.actions.right = right.increment;
            if let Some(wheels) = &self.wheel_policy {
                let obs = build_observation(AgentRole::Wheels, &inputs);
                // The base drives while both arms approach: a grasp line is straight in the
                // base frame, and a base still moving would carry its goal off the handle.
                let driving = self.state.iter().all(|s| s.phase == Phase::Approach);
                match wheels.act(&obs, &mut self.scratch) {
                    Some(w) if driving => self.wheels = w,
                    Some(_) => self.wheels = [0.0; WHEEL_ACTION_DIM],
                    None => {
                        faults = faults.union(Faults::POLICY_NON_FINITE);
                        self.wheels = [0.0; WHEEL_ACTION_DIM];
                    }
                }
                self.actions.wheels = self.wheels;
            }
        }
        // Task 4 closing in: the base drives straight towards the middle of the two handles
        // (base frame, horizontally) every cycle until a grasp begins, then stops at once.
        if self.box_closing && self.wheel_policy.is_some() {
            let driving = self.state.iter().all(|s| s.phase == Phase::Approach);
            // Only once both arms are up: a base driving on with the fingertips still at the
            // handles' height pushed the box (measured, dynamic mode, seed 1000006: the box
            // pushed 8 cm and tipped over).
            let risen = self.state.iter().all(|s| s.line.is_some_and(|l| l.done >= l.cycles));
            let in_time = (self.box_closing_cycles as f32) * self.dt < BOX_CLOSING_MAX_S;
            let t = |k: usize| frame.targets.get(k).copied().unwrap_or([0.0; 3]);
            let ([lx, ly, _], [rx, ry, _]) = (t(0), t(1));
            let (mx, my) = (0.5 * (lx + rx), 0.5 * (ly + ry));
            let norm = libm::sqrtf(mx * mx + my * my);
            self.wheels = if driving && risen && in_time && norm > 1e-3 {
                self.box_closing_cycles = self.box_closing_cycles.saturating_add(1);
                let v = BOX_CLOSING_SPEED_M_S / norm;
                let [s0, s1, s2, s3, ..] = frame.wheels;
                wheels_for(&SHIPPED_WHEELS, &[mx * v, my * v, 0.0], &[s0, s1, s2, s3])
            } else {
                [0.0; WHEEL_ACTION_DIM]
            };
            if !driving {
                self.box_closing = false;
            }
        }
        // Proposals.
        let decision_period = dt * self.decimation.max(1) as f32;
        let box_closing = self.box_closing;
        let mut qdot_ref = [[0.0f32; ARM_DOF]; 2];
        // How far each approaching arm's fingertips are from their object, m, where the task
        // slows the approach (else never near).
        let approach_distance = Side::ALL.map(|side| {
            if !slows_near_object(self.task) || side.of(&self.state).phase != Phase::Approach {
                return f32::INFINITY;
            }
            let (object, _) = self.object_and_target(side, frame, &tips[0].translation.vector);
            let v = side.of(&tips).translation.vector;
            distance(&[v.x, v.y, v.z], &object)
        });
        // Task 3: the bolt is out of the left gripper, open, and clear of its fingers.
        let unroll_clear = self.task == TaskId::BoltHandover
            && self.state[0].phase == Phase::Done
            && (tips[0].translation.vector - tips[1].translation.vector).norm() > UNROLL_CLEARANCE_M;
        let unroll_most =
            UNROLL_SPEED_FRACTION * Side::Right.of(self.filter.arms()).speed_limits()[ARM_DOF - 1] * dt;
        for side in Side::ALL {
            let proposal = side.of_mut(&mut qdot_ref);
            let q_now = side.of(&frame.arm_q);
            let st = side.of_mut(&mut self.state);
            let phase = st.phase;
            // Task 4 closing in: the arms follow their rise and hold above the handles.
            let closing = box_closing && phase == Phase::Approach && st.line.is_some();
            if phase.uses_policy() && !closing {
                for (v, &inc) in proposal.iter_mut().zip(st.increment.iter()) {
                    *v = inc / decision_period;
                }
                if side == Side::Right && phase == Phase::Transport && unroll_clear {
                    let turn = Self::unroll_step(&mut st.unroll_left_rad, unroll_most);
                    if let Some(v) = proposal.last_mut() {
                        *v += turn / dt;
                    }
                }
                // Near a bolt or plate on the table the policy's approach is slowed, its
                // direction kept (see [`APPROACH_SLOW_DISTANCE_M`]).
                if *side.of(&approach_distance) < APPROACH_SLOW_DISTANCE_M {
                    let fastest = proposal.iter().fold(0.0f32, |m, v| m.max(libm::fabsf(*v)));
                    if fastest > APPROACH_SLOW_SPEED_RAD_S {
                        let scale = APPROACH_SLOW_SPEED_RAD_S / fastest;
                        for v in proposal.iter_mut() {
                            *v *= scale;
                        }
                    }
                }
            } else if let Some(line) = st.line.as_mut()
                && (phase.uses_ik() || closing)
            {
                if line.done < line.cycles.saturating_add(LINE_SETTLE_CYCLES) {
                    line.done += 1;
                }
                let s = line.done.min(line.cycles) as f32 / line.cycles as f32;
                if let Some((q0, q1)) = line.joints {
                    for (((v, &a), &b), &q) in
                        proposal.iter_mut().zip(q0.iter()).zip(q1.iter()).zip(q_now.iter())
                    {
                        *v = (a + (b - a) * s - q) / dt;
                    }
                    continue;
                }
                let goal = marc_ik::path::interpolate_pose(&line.start, &line.goal, s);
                match side.of(self.filter.arms()).solve_nearest(&goal, ToolFrame::Fingertips, q_now) {
                    Ok(sol) if sol.within_limits => {
                        for ((v, &qd), &q) in proposal.iter_mut().zip(sol.q.iter()).zip(q_now.iter()) {
                            *v = (qd - q) / dt;
                        }
                    }
                    _ => {
                        faults = faults.union(Faults::IK_FAILED);
                        st.phase = Phase::Hold;
                    }
                }
            }
        }
        // Grippers.
        let tolerance = self.phase_params.place_tolerance_m;
        for ((st, tip), qdot) in self.state.iter_mut().zip(tips.iter()).zip(frame.arm_qdot.iter()) {
            let line_done = st.line.is_some_and(|l| l.finished(&tip.translation.vector, qdot, tolerance));
            let closed =
                if st.phase == Phase::Hold { st.gripper_closed } else { gripper_closed(st.phase, line_done) };
            if closed != st.gripper_closed {
                st.gripper_closed = closed;
                st.gripper_cycles = 0;
            } else {
                st.gripper_cycles = st.gripper_cycles.saturating_add(1);
            }
        }
        // Safety filter.
        let mut obstacles = [Obstacle {
            shape: Shape::Capsule(Capsule { a: Vector3::zeros(), b: Vector3::zeros(), radius: 0.0 }),
            collides_with_held: true,
        }; FRAME_OBSTACLES];
        let count = (frame.obstacle_count as usize).min(FRAME_OBSTACLES);
        for (slot, b) in obstacles.iter_mut().zip(frame.obstacles.iter()).take(count) {
            *slot = Obstacle { shape: obstacle_shape(b), collides_with_held: true };
        }
        let held = Side::ALL.map(|side| {
            let st = side.of(&self.state);
            // Near a surface on purpose (placing, releasing) the object may touch it.
            if st.phase.holds() && st.phase != Phase::Place { *side.of(&self.held) } else { None }
        });
        let input = FilterInput {
            q: frame.arm_q,
            qdot_ref,
            qdot_prev: self.last_command.arm_qdot,
            // The wheels move the whole robot relative to the obstacles: the filter constrains
            // their twist too (box task), and the command is rebuilt from the safe twist.
            base_ref: self.wheel_policy.is_some().then(|| twist_of(&SHIPPED_WHEELS, &self.wheels)),
            base_prev: self.last_base,
            obstacles: obstacles.get(..count).unwrap_or(&[]),
            held,
            // The gripper's capsule bounds the whole gripper and reaches 10 cm past the
            // fingertip centre: it would keep the fingers from any object on a table. The IK
            // phases bring the gripper onto an object or set one down; while it holds one, the
            // object's own capsule (which the fingers close around) keeps the margin instead.
            gripper_touches_obstacles: self.state.map(|s| {
                matches!(
                    s.phase,
                    Phase::Grasp | Phase::Place | Phase::Release | Phase::Receive | Phase::Retreat
                ) || s.phase.holds()
            }),
            // Task 3 from the left arm's pick to its letting go: the right gripper comes for
            // the bolt in the left one.
            hand_over: self.task == TaskId::BoltHandover
                && matches!(self.state[0].phase, Phase::Transport | Phase::HandOver | Phase::Release)
                && matches!(self.state[1].phase, Phase::Approach | Phase::Receive | Phase::Transport),
            // Task 2's left arm keeps its motion while it lets go of the plate and backs off;
            // the filter moves the other arm first (measured, dynamic mode: the open gripper,
            // pushed aside by the filter as the bolt came, dragged the plate 2-19 cm off the
            // beam). Not once Done (the bolt could then never pass it: 97 / 0 % placement),
            // and not in task 1 (its right placement fell from 95 to 91 %).
            arm_weight: self.state.map(|s| {
                if self.task == TaskId::BeamPlate && matches!(s.phase, Phase::Release | Phase::Retreat) {
                    PRIORITY_ARM_WEIGHT
                } else {
                    1.0
                }
            }),
        };
        let out = if self.filter_enabled {
            self.filter.filter(&input)
        } else {
            FilterOutput {
                qdot: input.qdot_ref,
                base: input.base_ref.unwrap_or([0.0; 3]),
                report: FilterReport::untouched(),
            }
        };
        let wheels = match input.base_ref {
            // Unchanged by the filter: the policy's own command, bit for bit.
            Some(proposed) if proposed == out.base => self.wheels,
            Some(_) => {
                let [s0, s1, s2, s3, ..] = frame.wheels;
                wheels_for(&SHIPPED_WHEELS, &out.base, &[s0, s1, s2, s3])
            }
            None => self.wheels,
        };
        self.last_base = out.base;
        let r = out.report;
        if r.outcome != FilterOutcome::Solved {
            faults = faults.union(Faults::FILTER_FALLBACK);
        }
        if r.pairs_truncated {
            faults = faults.union(Faults::PAIRS_TRUNCATED);
        }
        let mut command = CommandFrame {
            sequence: frame.sequence,
            arm_q_target: frame.arm_q,
            arm_qdot: out.qdot,
            wheels,
            gripper_closed: self.state.map(|s| s.gripper_closed),
            status: CycleStatus {
                phases: self.state.map(|s| s.phase.code()),
                policy_step,
                filter_outcome: outcome_code(r.outcome),
                active_constraints: r.active_constraints,
                pairs_in_qp: r.pairs_in_qp,
                iterations: r.iterations.min(u16::MAX as u32) as u16,
                smallest_distance_m: r.smallest_distance,
                intervened: r.intervened,
                faults,
            },
        };
        for (targets, qdots) in command.arm_q_target.iter_mut().zip(out.qdot.iter()) {
            for (q, &v) in targets.iter_mut().zip(qdots.iter()) {
                *q += v * dt;
            }
        }
        self.cycle = self.cycle.wrapping_add(1);
        self.last_command = command;
        command
    }

    /// The hold command: stay where the arms are (or where the last command put them when the
    /// measurement is unusable), no speed, wheels stopped, grippers as they were.
    fn hold(&mut self, frame: &SensorFrame, faults: Faults) -> CommandFrame {
        let measured_ok = frame.arm_q.iter().flatten().all(|x| x.is_finite());
        let mut command = self.last_command;
        command.sequence = frame.sequence;
        if measured_ok {
            command.arm_q_target = frame.arm_q;
        }
        command.arm_qdot = [[0.0; ARM_DOF]; 2];
        self.last_base = [0.0; 3];
        for (k, w) in command.wheels.iter_mut().enumerate() {
            // Keep the steer angles, stop the wheels.
            if k >= 4 {
                *w = 0.0;
            }
        }
        command.status = CycleStatus {
            phases: self.state.map(|s| s.phase.code()),
            policy_step: false,
            filter_outcome: 4,
            active_constraints: 0,
            pairs_in_qp: 0,
            iterations: 0,
            smallest_distance_m: f32::INFINITY,
            intervened: true,
            faults,
        };
        self.last_command = command;
        command
    }

    /// Input validation: every bad thing about the frame, as fault bits.
    fn validate(&self, frame: &SensorFrame) -> Faults {
        let mut f = Faults::NONE;
        let finite =
            frame
                .arm_q
                .iter()
                .flatten()
                .chain(frame.arm_qdot.iter().flatten())
                .chain(frame.wheels.iter())
                .chain(frame.objects.iter().flat_map(|o| o.position.iter().chain(o.rotation.iter())))
                .chain(frame.targets.iter().flatten())
                .chain(frame.obstacles.iter().flat_map(|o| {
                    o.center.iter().chain(o.half_extents.iter()).chain(core::iter::once(&o.yaw))
                }))
                .all(|x| x.is_finite());
        if !finite {
            f = f.union(Faults::NON_FINITE_INPUT);
        }
        for (arm, q) in self.filter.arms().iter().zip(frame.arm_q.iter()) {
            let out = q
                .iter()
                .zip(arm.lower_limits().iter().zip(arm.upper_limits().iter()))
                .any(|(&x, (&lo, &hi))| x < lo - JOINT_RANGE_SLACK_RAD || x > hi + JOINT_RANGE_SLACK_RAD);
            if out {
                f = f.union(Faults::JOINT_OUT_OF_RANGE);
            }
        }
        let count = frame.obstacle_count as usize;
        if count > FRAME_OBSTACLES
            || frame.obstacles.iter().take(count).any(|o| o.half_extents.iter().any(|&h| !(h >= 0.0)))
        {
            f = f.union(Faults::BAD_OBSTACLE);
        }
        if let Some(prev) = &self.previous {
            if frame.sequence <= prev.sequence {
                f = f.union(Faults::SEQUENCE_NOT_INCREASING);
            }
            if frame.timestamp_us <= prev.timestamp_us {
                f = f.union(Faults::STALE_TIMESTAMP);
            } else {
                let gap_us = frame.timestamp_us - prev.timestamp_us;
                let period_us = (self.dt * 1e6) as u64;
                if gap_us > MAX_FRAME_GAP_PERIODS.saturating_mul(period_us.max(1)) {
                    f = f.union(Faults::TIMESTAMP_JUMP);
                } else {
                    let allowed = MAX_OBJECT_SPEED_M_S * gap_us as f32 * 1e-6 + OBJECT_JUMP_SLACK_M;
                    let jumped = frame
                        .objects
                        .iter()
                        .zip(prev.objects.iter())
                        .any(|(o, p)| !(distance(&o.position, p) <= allowed));
                    if jumped && finite {
                        f = f.union(Faults::OBJECT_JUMP);
                    }
                }
            }
        }
        f
    }

    /// The object this arm grasps and the target it takes it to (see the table in
    /// [`crate::task::observation`]).
    fn object_and_target(
        &self,
        side: Side,
        frame: &SensorFrame,
        left_tip: &Vector3<f32>,
    ) -> ([f32; 3], [f32; 3]) {
        let o = |k: usize| frame.objects.get(k).map_or([0.0; 3], |p| p.position);
        let t = |k: usize| frame.targets.get(k).copied().unwrap_or([0.0; 3]);
        let bolt = frame.objects.first().map_or((o(0), [1.0, 0.0, 0.0, 0.0]), |p| (p.position, p.rotation));
        match (self.task, side) {
            (TaskId::BoltPickPlace | TaskId::BeamPlate, Side::Left) => (o(0), t(0)),
            (TaskId::BoltPickPlace | TaskId::BeamPlate, Side::Right) => (o(1), t(1)),
            // Task 3: the left gripper takes the standing bolt by its upper half, the right
            // takes the half away from the left fingertips, a little nearer its end
            // ([`RECEIVE_GRASP_OFFSET_M`]).
            (TaskId::BoltHandover, Side::Left) => {
                let [x, y, z] = bolt.0;
                (bolt_half_point(bolt.0, bolt.1, [x, y, z + 1.0]), t(0))
            }
            (TaskId::BoltHandover, Side::Right) => {
                let [cx, cy, cz] = bolt.0;
                let away = [2.0 * cx - left_tip.x, 2.0 * cy - left_tip.y, 2.0 * cz - left_tip.z];
                (bolt_axis_point(bolt.0, bolt.1, away, RECEIVE_GRASP_OFFSET_M), t(1))
            }
            // The handles are the grasp points; the lift goes straight up.
            (TaskId::BoxTransport, Side::Left) => (t(0), t(0)),
            (TaskId::BoxTransport, Side::Right) => (t(1), t(1)),
        }
    }

    /// The IK line that takes the fingertips to `point`: for a bolt straight along the gripper
    /// axis; for the plate's handle and the box's handle bars turning the gripper to point
    /// straight down with the fingers across the bar (which runs along the object's x axis; of
    /// the two such yaws the one nearer the current is taken).
    fn grasp_line(&self, tip: &Pose<f32>, side: Side, frame: &SensorFrame, point: [f32; 3]) -> IkLine {
        let x_axis = tip.rotation.matrix().column(0).into_owned();
        let current_yaw = libm::atan2f(x_axis.y, x_axis.x);
        let across_bar = match (self.task, side) {
            (TaskId::BeamPlate, Side::Left) | (TaskId::BoxTransport, _) => frame.objects.first(),
            _ => None,
        };
        let down = match across_bar {
            Some(object) => bar_grasp_rotation(yaw_of(object.rotation), current_yaw),
            // A bolt: straight along the gripper axis, which the hand-over condition has
            // aligned with it. Turning the gripper on the way would sweep the fingers through
            // the bolt (measured: bolts knocked over in the dynamic mode).
            None => return self.line_to(tip, point),
        };
        let goal = Pose::from_parts(nalgebra::Translation3::from(Vector3::from(point)), down);
        IkLine::new(*tip, goal, self.phase_params.ik_speed_m_s, None, self.dt)
    }

    /// The IK line that sets the held object down at `target`: the gripper turns so the
    /// object stands upright again (its yaw kept; task 2's plate turned to its place's yaw on
    /// the beam, task 2's bolt by the smallest turn, slowly), and the object's centre, not the
    /// fingertip centre, ends on the target.
    ///
    /// With `detour`, task 2's bolt may first go to above its hole in joint space
    /// ([`Self::above_hole_move`]); the place line down follows from there. Tasks 1 and 3 check
    /// their bolt's line from `candidate` on (0 when the line starts), one per cycle: a line
    /// that cannot be followed is a hold until the next cycle checks the next candidate
    /// ([`LineStage::PlaceCheck`]).
    fn place_line(
        &self,
        tip: &Pose<f32>,
        side: Side,
        frame: &SensorFrame,
        target: [f32; 3],
        detour: bool,
        candidate: u8,
    ) -> IkLine {
        let Some(object) = frame.objects.get(carried_object(self.task, side)) else {
            return self.line_to(tip, target);
        };
        let [w, x, y, z] = object.rotation;
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let r_obj = q.to_rotation_matrix();
        // Task 2's plate is turned to its place's yaw on the beam (training granted the
        // placement only within 0.15 rad of it; measured: plates set down 0.16-0.25 rad off
        // with their own yaw kept). Task 2's bolt, which its policy carries tilted by 1.0-1.3
        // rad, takes the smallest turn that stands its axis upright, at most
        // `IK_TURN_SPEED_RAD_S`: with its yaw kept as well and the turn spread over the short
        // line, the wrist ran into its speed limits and the bolt ended off its hole or on the
        // table (measured, dynamic mode, 100 seeds: right placement 30 % → 92 %). Tasks 1 and 3
        // keep the bolt's yaw (task 1 measured: smallest turn 83 / 79 %, yaw kept 95 / 95 %,
        // with the turn bounded 94 / 91 % placement).
        let bolt_on_plate = (self.task, side) == (TaskId::BeamPlate, Side::Right);
        let handed_over = (self.task, side) == (TaskId::BoltHandover, Side::Right);
        let yaw = match (self.task, side) {
            (TaskId::BeamPlate, Side::Left) => BEAM_PLATE_TARGET_YAW_RAD,
            _ => yaw_of(object.rotation),
        };
        // Upright either way up, whichever is nearer (a bolt is symmetric). Task 3's right
        // gripper holds the bolt by one end, taken from the side: of the two ways up the one
        // that leaves the gripper pointing down (measured, dynamic mode: the nearer way up
        // turned the gripper to point up from below the bolt, and the place line's IK failed
        // halfway in 21 of 30 episodes).
        let plain = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
        let flipped = plain * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), core::f32::consts::PI);
        // The turn that stands the object up as chosen, and the other way up.
        let (correction, other_way_up) = if bolt_on_plate {
            (upright_turn(&r_obj), None)
        } else {
            let flipped_first = if handed_over {
                let axis = tip.rotation.matrix().column(2).into_owned();
                let down = |u: &nalgebra::Rotation3<f32>| (u * r_obj.inverse() * axis).z;
                down(&plain) > down(&flipped)
            } else {
                r_obj[(2, 2)] < 0.0
            };
            let (first, second) = if flipped_first { (flipped, plain) } else { (plain, flipped) };
            (first * r_obj.inverse(), Some(second * r_obj.inverse()))
        };
        let p_obj = Vector3::from(object.position);
        // The object is let go just above its target: pressed onto the surface by the arm, it
        // pivots in the grip and tips over once released (measured, dynamic mode).
        let above = Vector3::from(target) + Vector3::z() * PLACE_CLEARANCE_M;
        // The gripper turned by `c` about the object's centre, which ends at `above`.
        let goal_for = |c: &nalgebra::Rotation3<f32>| {
            let offset = c * (p_obj - tip.translation.vector);
            Pose::from_parts(nalgebra::Translation3::from(above - offset), c * tip.rotation)
        };
        let mut goal = goal_for(&correction);
        // Task 2's bolt with the wrist at its singularity: the Cartesian line would swing the
        // wrist through it (see [`PLACE_WRIST_SINGULAR_RAD`]); a joint-space move to above the
        // hole first.
        let [.., q6, _] = *side.of(&frame.arm_q);
        if bolt_on_plate && detour && libm::fabsf(q6) < PLACE_WRIST_SINGULAR_RAD {
            let goal_at = |c: u8| {
                let &yaw = PLACE_YAW_CANDIDATES_RAD.get(usize::from(c))?;
                Some(goal_for(&(nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw) * correction)))
            };
            if let Some(over) = self.above_hole_move(tip, side, frame, &goal_at) {
                return over;
            }
        }
        // A bolt stands the same way turned about the vertical, or the other way up: where the
        // line as chosen cannot be followed without a jump of the joints, the first of those
        // that can is taken (measured, task 3, dynamic mode: the wrist reached joint 5's limit
        // near the line's end, the IK flipped the wrist, and the swing threw the bolt; task 1:
        // the wrist swung through q6 = 0 with a bolt carried upside down). One candidate is
        // checked per cycle, the arm holding meanwhile: all of them at once took up to 96 IK
        // solves in one cycle.
        if replans_place_line(self.task, side) {
            // Candidate 0 is the line as chosen, then the turns about the vertical, then the
            // other way up with each turn.
            let ups = [Some(correction), other_way_up];
            let goal_of = |c: u8| {
                let n = PLACE_YAW_CANDIDATES_RAD.len();
                let c = usize::from(c);
                if c == 0 {
                    return Some(goal);
                }
                let up = ups.get(c / n).copied().flatten()?;
                let &yaw = PLACE_YAW_CANDIDATES_RAD.get(c % n)?;
                let turn = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
                Some(goal_for(&(turn * up)))
            };
            match goal_of(candidate) {
                Some(g) if self.followable(tip, side, frame, &g) => goal = g,
                // Checked next cycle; the arm holds where it is meanwhile.
                Some(_) => {
                    let mut hold = IkLine::new(*tip, *tip, self.phase_params.ik_speed_m_s, None, self.dt);
                    hold.stage = LineStage::PlaceCheck { next: candidate.saturating_add(1), detour };
                    return hold;
                }
                // None can be followed: a joint-space move to above the target, the bolt
                // upright, then the line down (measured, task 1, dynamic mode: with the line as
                // chosen, a bolt carried upside down with joints 2 and 7 at their margins swung
                // into the table and the IK failed).
                None if detour => {
                    if let Some(over) = self.above_hole_move(tip, side, frame, &goal_of) {
                        return over;
                    }
                }
                // Nor that: the line as chosen.
                None => {}
            }
        }
        // Task 3's right gripper also turns the bolt upright from lying in its fingers
        // (measured, dynamic mode: timed by its 0.1 m length alone, the wrist lagged the turn,
        // the line ended short of its goal and the bolt was let go tilted 1-1.5 rad, 0.1-0.15 m
        // from the hole).
        let turn_speed = if handed_over {
            Some(HANDOVER_PLACE_TURN_SPEED_RAD_S)
        } else {
            bolt_on_plate.then_some(IK_TURN_SPEED_RAD_S)
        };
        IkLine::new(*tip, goal, self.phase_params.ik_speed_m_s, turn_speed, self.dt)
    }

    /// Task 3: the joint-space move that rolls the right gripper about its axis, the
    /// fingertips at `tip` where they are, so that its fingers close across the bolt
    /// ([`receive_rotation`]), at [`RECEIVE_ROLL_SPEED_FRACTION`] of the speed limits; the
    /// straight receive line to `point` follows, its roll already done
    /// ([`Self::receive_line`], checked as ever). A wrist roll only: `None` when joints 1-6
    /// would move more than [`RECEIVE_ROLL_MAX_JOINT_STEP_RAD`] or joint 7 more than a quarter
    /// turn and that, when it is out of the limits or when there is nothing to roll; then the
    /// receive line rolls on the way.
    ///
    /// Measured, dynamic mode, filter on, the shipped bundle (`marc eval --task bolt-handover
    /// --mode dynamic`): receipt / right placement 97 / 97 → 100 / 100 % on 100 seeds, 98.6 /
    /// 98.6 → 99.6 / 99.5 % on 1,000; the policy of `runs/ho-c` 99 / 93 % (rounded) → 99.9 /
    /// 93.9 % on 1,000. Without the wrist-only rule, where joint 7 was at its limit, the nearest
    /// solution flipped the wrist and the move swung the fingertips 30 cm (traced, seed
    /// 1,000,000, a policy trained with this roll in its receipt grant, not kept).
    fn receive_roll(&self, tip: &Pose<f32>, frame: &SensorFrame, point: [f32; 3]) -> Option<IkLine> {
        let mut goal = receive_goal(tip, frame, point, false);
        goal.translation = tip.translation;
        if marc_ik::path::turn_angle(tip, &goal) < 1e-3 {
            return None;
        }
        let arm = Side::Right.of(self.filter.arms());
        let q = Side::Right.of(&frame.arm_q);
        let wrist_roll = |to: &[f32; ARM_DOF]| {
            to.iter().zip(q.iter()).enumerate().all(|(j, (a, b))| {
                let most = if j + 1 == ARM_DOF {
                    core::f32::consts::FRAC_PI_2 + RECEIVE_ROLL_MAX_JOINT_STEP_RAD
                } else {
                    RECEIVE_ROLL_MAX_JOINT_STEP_RAD
                };
                libm::fabsf(a - b) <= most
            })
        };
        let sol = arm
            .solve_nearest(&goal, ToolFrame::Fingertips, q)
            .ok()
            .filter(|s| s.within_limits && wrist_roll(&s.q))?;
        let mut roll = IkLine::joint_move(
            *tip,
            goal,
            *q,
            sol.q,
            arm.speed_limits(),
            RECEIVE_ROLL_SPEED_FRACTION,
            self.dt,
        );
        roll.stage = LineStage::ReceiveRoll;
        Some(roll)
    }

    /// Task 3, the right arm in Transport with the bolt clear of the left gripper: this
    /// cycle's turn of joint 7, rad, on top of the policy's increment, taken from `left` (what
    /// is still to turn back of the receive's wrist roll), at most `most`. The receive rolls
    /// the gripper so that its fingers close across the bolt ([`Self::receive_roll`]);
    /// training's receipt grant leaves the wrist as the policy brought it, so a policy
    /// transporting with the wrist rolled sees an arm it never trained with. Turned back, joint
    /// 7 is where the policy had it when the receive began (plus its own increments since).
    /// Open loop: a turn that the safety filter cuts short is not made up later.
    ///
    /// Measured, dynamic mode, 1,000 seeds from 1,000,000, filter on (`marc eval --task
    /// bolt-handover --episodes 1000 --mode dynamic`): the policy of `runs/ho-c` (what the
    /// training command gives since commit 56766c4, shipped since this change) receipt / right
    /// placement 99.9 / 93.9 → 99.9 / 99.9 %; the bundle shipped before it (trained at
    /// 682b16a) 99.6 / 99.5 → 99.6 / 99.6 %. The same figures and filter-intervention
    /// counts without the clearance (`UNROLL_CLEARANCE_M` 0): in those runs it never held a
    /// turn back (it is there for a policy that lingers by the open left gripper; tested).
    fn unroll_step(left: &mut f32, most: f32) -> f32 {
        // Not `clamp`: it panics where `most` is not a number.
        let turn = left.max(-most).min(most);
        *left -= turn;
        turn
    }

    /// Task 3: the IK line that takes the right fingertips to `point` on the bolt held by the
    /// left gripper, straight, the gripper axis kept (the hand-over condition has aligned it
    /// with `point`) and the gripper only rolled about it so that the fingers close across the
    /// bolt ([`receive_rotation`]). Turning the gripper axis onto the bolt's axis on the way ran
    /// the right wrist into its joint margin and the filter's pair margins, which pushed the
    /// fingertips back out (measured, dynamic mode, filter on: receipt 30 % of 30 episodes
    /// turning, 90 % keeping the axis); fingers left opening along the bolt touched the left
    /// gripper's fingers (self-collisions in 11 of those 30 episodes).
    ///
    /// The line is checked before it starts, one candidate per cycle from `candidate` on (0
    /// when the receive begins; the arm holds meanwhile, [`LineStage::ReceiveCheck`]): the
    /// fingers rolled the short way, then the other way round; when neither can be followed,
    /// the line as chosen. Measured, dynamic mode, 100 seeds, with a policy trained on this
    /// code (`runs/ho-c`): receipt 57 % without the check, 99 % with it. Traced without it
    /// (seed 1,000,003, `release_probe`): the line began with the right wrist's joints 6 and 7
    /// at their margins, the nearest IK solution along it jumped, and the arm swung 0.5 m away
    /// from the bolt at its speed limits. A joint-space move to 6 cm before the grasp point where neither passed (8
    /// approach directions about the bolt, either way round) did no better for that policy
    /// and worse for the shipped one (receipt 97 → 88 %, 0.05 self-collisions per episode).
    fn receive_line(&self, tip: &Pose<f32>, frame: &SensorFrame, point: [f32; 3], candidate: u8) -> IkLine {
        let line = |goal| IkLine::new(*tip, goal, self.phase_params.ik_speed_m_s, None, self.dt);
        if candidate >= RECEIVE_CANDIDATES {
            return line(receive_goal(tip, frame, point, false));
        }
        let goal = receive_goal(tip, frame, point, candidate == 1);
        if self.followable(tip, Side::Right, frame, &goal) {
            return line(goal);
        }
        let mut hold = line(*tip);
        hold.stage = LineStage::ReceiveCheck { next: candidate.saturating_add(1) };
        hold
    }

    /// Task 4, arm `side` at `q` with its fingertips at `tip`: the first two stages of the
    /// grasp of the handle bar at `point`, `(up, over)`: straight up (rotation kept) to
    /// [`BOX_PREGRASP_HEIGHT_M`] above the bar (no move when already that high), then a
    /// joint-space move to the pre-grasp pose there, turned as [`Self::grasp_line`] turns it;
    /// the descent onto the bar follows. `None` when the pre-grasp or the grasp pose is outside
    /// the joint limits. Joint space, not a Cartesian line: a policy's gripper arrives near the
    /// bar tilted and turned, and the line turning it straight down on the way passes wrist
    /// configurations out of reach (measured: grasp lines failing their IK on the first cycle,
    /// or following a flipped wrist 15 cm away from the bar); rising first keeps the turning
    /// fingers off the box.
    fn box_pregrasp(
        &self,
        tip: &Pose<f32>,
        side: Side,
        frame: &SensorFrame,
        point: [f32; 3],
        q: &[f32; ARM_DOF],
    ) -> Option<(IkLine, IkLine)> {
        let arm = side.of(self.filter.arms());
        let goal = self.grasp_line(tip, side, frame, point).goal;
        let height = goal.translation.vector.z + BOX_PREGRASP_HEIGHT_M;
        let mut pre = goal;
        pre.translation.vector.z = height;
        let up = self.box_rise(tip, side, point, q)?;
        let q_pre = arm.solve_nearest(&pre, ToolFrame::Fingertips, q).ok().filter(|s| s.within_limits)?.q;
        let q_goal =
            arm.solve_nearest(&goal, ToolFrame::Fingertips, &q_pre).ok().filter(|s| s.within_limits)?.q;
        if libm::fabsf(q_goal[3]) < BOX_ELBOW_MARGIN_RAD {
            return None;
        }
        let mut over = IkLine::joint_move(
            *tip,
            pre,
            *q,
            q_pre,
            arm.speed_limits(),
            BOX_PREGRASP_SPEED_FRACTION,
            self.dt,
        );
        over.stage = LineStage::BoxOver;
        Some((up, over))
    }

    /// Task 4: the first stage of the grasp of the bar at `point` by arm `side` at `q` with its
    /// fingertips at `tip`: a joint-space move straight up (rotation kept) to
    /// [`BOX_PREGRASP_HEIGHT_M`] above the bar (no move when already that high). `None` when
    /// that pose is outside the joint limits.
    fn box_rise(&self, tip: &Pose<f32>, side: Side, point: [f32; 3], q: &[f32; ARM_DOF]) -> Option<IkLine> {
        let arm = side.of(self.filter.arms());
        let [_, _, z] = point;
        let height = z + BOX_PREGRASP_HEIGHT_M;
        let v = tip.translation.vector;
        let top = pose(*tip.rotation.matrix(), Vector3::new(v.x, v.y, v.z.max(height)));
        let q_top = arm.solve_nearest(&top, ToolFrame::Fingertips, q).ok().filter(|s| s.within_limits)?.q;
        let vmax = arm.speed_limits();
        let mut up = IkLine::joint_move(*tip, top, *q, q_top, vmax, BOX_PREGRASP_SPEED_FRACTION, self.dt);
        up.stage = LineStage::BoxRise;
        Some(up)
    }

    /// A bolt carried by arm `side` with its fingertips at `tip`: the joint-space move to
    /// [`PLACE_ABOVE_HOLE_M`] above the place line's goal, the bolt upright, of the candidate
    /// goals `goal_at(0)`, `goal_at(1)`, … (turned about the vertical, or the other way up; at
    /// most [`PLACE_CANDIDATES`], up to the first `None`) the one the joints reach soonest with
    /// the wrist away from its singularity there and every joint inside the filter's joint
    /// margin (or no deeper than now). `None` when no candidate qualifies. One IK solve per
    /// candidate, in the cycle the move is chosen.
    fn above_hole_move(
        &self,
        tip: &Pose<f32>,
        side: Side,
        frame: &SensorFrame,
        goal_at: &dyn Fn(u8) -> Option<Pose<f32>>,
    ) -> Option<IkLine> {
        let arm = side.of(self.filter.arms());
        let q = side.of(&frame.arm_q);
        let vmax = arm.speed_limits();
        let mut best: Option<(f32, Pose<f32>, [f32; ARM_DOF])> = None;
        for mut above in (0..PLACE_CANDIDATES).map_while(goal_at) {
            above.translation.vector.z += PLACE_ABOVE_HOLE_M;
            let Ok(sol) = arm.solve_nearest(&above, ToolFrame::Fingertips, q) else { continue };
            let [.., q6, _] = sol.q;
            if !sol.within_limits
                || !marc_ik::path::within_margin(arm, q, &sol.q, self.filter.config().joint_margin)
                || libm::fabsf(q6) < PLACE_WRIST_SINGULAR_RAD
            {
                continue;
            }
            // Seconds the slowest joint needs at its speed limit.
            let time =
                sol.q.iter().zip(q.iter()).zip(vmax.iter()).fold(0.0f32, |m, ((&a, &b), &v)| {
                    if v > 0.0 { m.max(libm::fabsf(a - b) / v) } else { m }
                });
            if best.is_none_or(|(t, _, _)| time < t) {
                best = Some((time, above, sol.q));
            }
        }
        let (_, above, q_above) = best?;
        let mut over =
            IkLine::joint_move(*tip, above, *q, q_above, vmax, PLACE_ABOVE_HOLE_SPEED_FRACTION, self.dt);
        over.stage = LineStage::AboveHole;
        Some(over)
    }

    /// Whether arm `side` can follow the straight line from its fingertips at `tip` to `goal`
    /// as the cycle follows it: solved with `solve_nearest` point to point at
    /// [`PLACE_CHECK_WAYPOINTS`] points, each within the limits less the filter's joint margin
    /// (which would stop the turn short of upright: measured, the bolt let go 0.3 rad tilted
    /// with joint 7 held at its margin) or no deeper into the margin than the arm already is,
    /// and no joint stepping more than [`PLACE_CHECK_MAX_STEP_RAD`] between two points.
    fn followable(&self, tip: &Pose<f32>, side: Side, frame: &SensorFrame, goal: &Pose<f32>) -> bool {
        marc_ik::path::nearest_line_followable(
            side.of(self.filter.arms()),
            side.of(&frame.arm_q),
            tip,
            goal,
            ToolFrame::Fingertips,
            PLACE_CHECK_WAYPOINTS,
            PLACE_CHECK_MAX_STEP_RAD,
            self.filter.config().joint_margin,
        )
    }

    fn line_to(&self, from: &Pose<f32>, to: [f32; 3]) -> IkLine {
        let [x, y, z] = to;
        let goal = pose(*from.rotation.matrix(), Vector3::new(x, y, z));
        IkLine::new(*from, goal, self.phase_params.ik_speed_m_s, None, self.dt)
    }
}

/// Task 3: the goal of the receive line from the right fingertips at `tip` to `point` on the
/// bolt: the gripper axis kept, rolled by [`receive_rotation`], and with `other_way` half a
/// turn further (the fingers are symmetric).
fn receive_goal(tip: &Pose<f32>, frame: &SensorFrame, point: [f32; 3], other_way: bool) -> Pose<f32> {
    let mut rotation = match frame.objects.first() {
        Some(bolt) => receive_rotation(tip.rotation.matrix(), bolt.rotation),
        None => *tip.rotation.matrix(),
    };
    if other_way {
        for c in 0..2 {
            let col = -rotation.column(c).into_owned();
            rotation.set_column(c, &col);
        }
    }
    pose(rotation, Vector3::from(point))
}

/// Task 3: the right gripper's rotation `r` rolled about its own axis (its z column) the short
/// way so that its fingers, which open along its y axis, close across the bolt of unit
/// quaternion `bolt` `(w, x, y, z)` (the bolt's axis its z axis): the gripper's x axis along
/// the bolt's axis projected onto the plane normal to the gripper axis, of the two signs the
/// nearer. A bolt nearly along the gripper axis (projection under 0.1) needs no roll.
pub fn receive_rotation(r: &Matrix3<f32>, bolt: [f32; 4]) -> Matrix3<f32> {
    let [w, x, y, z] = bolt;
    let b = Vector3::new(2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y));
    let (gx, gy, gz) = (r.column(0).into_owned(), r.column(1).into_owned(), r.column(2).into_owned());
    let p = b - gz * b.dot(&gz);
    let n = p.norm();
    if !(n > 0.1) {
        return *r;
    }
    let p = p / n;
    // Angle of p in the gripper's x-y plane; p or −p, whichever is nearer the x axis.
    let mut angle = libm::atan2f(p.dot(&gy), p.dot(&gx));
    if angle > core::f32::consts::FRAC_PI_2 {
        angle -= core::f32::consts::PI;
    } else if angle < -core::f32::consts::FRAC_PI_2 {
        angle += core::f32::consts::PI;
    }
    let (s, c) = (libm::sinf(angle), libm::cosf(angle));
    let x_new = gx * c + gy * s;
    let y_new = gz.cross(&x_new);
    Matrix3::from_columns(&[x_new, y_new, gz])
}

/// The safety filter's shape of a frame's obstacle box (base frame).
pub fn obstacle_shape(b: &ObstacleBox) -> Shape<f32> {
    let ([cx, cy, cz], [hx, hy, hz]) = (b.center, b.half_extents);
    Shape::Cuboid(Cuboid {
        pose: pose(marc_ik::pose::rot_z(b.yaw), Vector3::new(cx, cy, cz)),
        half_extents: Vector3::new(hx, hy, hz),
    })
}

fn outcome_code(o: FilterOutcome) -> u8 {
    match o {
        FilterOutcome::Solved => 0,
        FilterOutcome::MaxIterations => 1,
        FilterOutcome::Infeasible => 2,
        FilterOutcome::NonFiniteInput => 3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotation(axis: [f32; 3], angle: f32) -> nalgebra::Rotation3<f32> {
        let k = Vector3::from(axis).normalize();
        nalgebra::Rotation3::from_matrix_unchecked(marc_ik::pose::rot_axis(&k, angle))
    }

    #[test]
    fn upright_turn_stands_the_axis_up_by_the_smallest_turn() {
        let mut cases = 0;
        for i in 0..24 {
            for j in 0..16 {
                let heading = i as f32 * 0.27;
                let axis = [libm::cosf(heading), libm::sinf(heading), 0.3 * (j as f32 - 8.0)];
                let tilted = rotation(axis, 0.2 * j as f32 + 0.05);
                let turn = upright_turn(&tilted);
                let z = (turn * tilted).matrix().column(2).into_owned();
                assert!(z.x.abs() < 1e-5 && z.y.abs() < 1e-5, "{z:?}");
                // The smallest turn to either way up: the tilt, or half a turn less it.
                let tilt = libm::acosf(tilted.matrix().m33.clamp(-1.0, 1.0));
                let smallest = tilt.min(core::f32::consts::PI - tilt);
                let identity = Pose::identity();
                let turned = Pose::from_parts(nalgebra::Translation3::identity(), turn);
                assert!((marc_ik::path::turn_angle(&identity, &turned) - smallest).abs() < 1e-4, "{i} {j}");
                cases += 1;
            }
        }
        assert_eq!(cases, 384);
        assert_eq!(upright_turn(&nalgebra::Rotation3::identity()), nalgebra::Rotation3::identity());
    }

    #[test]
    fn a_bounded_turn_slows_a_short_line() {
        let dt = 0.01;
        let start = Pose::identity();
        let goal =
            Pose::from_parts(nalgebra::Translation3::new(0.01, 0.0, 0.0), rotation([1.0, 0.0, 0.0], 1.0));
        // 1 cm at 0.1 m/s: 10 cycles; turning 1 rad at 0.5 rad/s takes 2 s, 200 cycles.
        assert_eq!(IkLine::new(start, goal, 0.1, None, dt).cycles, 10);
        let bounded = IkLine::new(start, goal, 0.1, Some(0.5), dt).cycles;
        assert!((200..=201).contains(&bounded), "{bounded}");
        // A long line is bound by its length, not its turn.
        let far = Pose::from_parts(nalgebra::Translation3::new(0.5, 0.0, 0.0), goal.rotation);
        assert_eq!(IkLine::new(start, far, 0.1, Some(0.5), dt).cycles, 500);
    }
}
