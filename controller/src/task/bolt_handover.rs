//! Task 3, `bolt-handover`: the left arm picks the standing bolt by its upper half, carries it
//! to the hand-over point and holds it there; the right arm receives it by the other half (a
//! wrist roll where it is, then a straight line checked before it starts), the left lets go,
//! and the right arm, turning the receive's roll back once clear, installs it on the beam.

use nalgebra::{Matrix3, Vector3};

use crate::cycle::CycleView;
use crate::frames::{Faults, SensorFrame};
use crate::motion::check;
use crate::motion::place::{PlaceStyle, PlaceYaw, Placing, Upright};
use crate::motion::{IkLine, MotionLimits};
use crate::phase::{ArmState, Phase, Side};
use crate::task::AgentRole;
use crate::task::hooks::{Context, TaskHooks, common};
use crate::task::predicates::{HANDOVER_GRASP_OFFSET_M, RECEIVE_GRASP_OFFSET_M, distance};
use crate::task::spec::{
    ArmSpec, BoltHalf, Exchange, GraspPoint, GraspStyle, HeldShape, PhaseRules, TaskSpec,
};
use marc_ik::path::{CheckProgress, LineCheck};
use marc_ik::pose::{Pose, pose};
use marc_ik::{ARM_DOF, ToolFrame};

/// Fastest turn of the bolt on the right arm's place line, rad/s: the bolt handed over turns
/// by up to 2.5 rad to stand upright with the gripper pointing down. Measured, dynamic mode,
/// right placement: 0.5 rad/s left the turn of a slow hand-over unfinished at the
/// evaluation's 10 s; 0.75-1.5 rad/s placed the same (docs/tasks.md).
pub const PLACE_TURN_SPEED_RAD_S: f32 = 1.0;
/// A receive line that has run out of time with the right fingertips farther than this from
/// the grasp point does not close the gripper: it starts again from where the arm is (a
/// gripper closed on nothing, the left arm lets go of the bolt), m.
pub const RECEIVE_CONFIRM_M: f32 = 0.02;
/// Receive lines checked before the line as chosen is taken: the fingers rolled the short way
/// and the other way round.
pub const RECEIVE_CANDIDATES: u8 = 2;
/// Most times a receive line starts again; then the arm holds (the left arm keeps the bolt).
pub const MAX_RECEIVE_RETRIES: u8 = 2;
/// The right wrist's roll before the receive line runs at this fraction of each joint's speed
/// limit.
pub const RECEIVE_ROLL_SPEED_FRACTION: f32 = 0.5;
/// The roll before the receive line is a wrist roll only: joints 1-6 move no more than this,
/// rad, and joint 7 no more than a quarter turn and this. A roll that needs more (joint 7 at
/// its limit: the nearest solution flips the wrist) swung the fingertips 30 cm in joint space;
/// past its limit joint 7 would roll the long way round, the open fingers sweeping past the
/// bolt.
pub const RECEIVE_ROLL_MAX_JOINT_STEP_RAD: f32 = 0.2;
/// In Transport, joint 7 of the right arm turns the receive's wrist roll back at this fraction
/// of its speed limit.
pub const UNROLL_SPEED_FRACTION: f32 = 0.5;
/// The right arm turns its receive's roll back only once its fingertips are this far from the
/// left fingertips, m: the bolt's far end is 8 cm from the right fingertips (a 10 cm bolt held
/// 3 cm off its centre) and sweeps round the gripper axis as the wrist turns; 4 cm more keep it
/// off the left gripper's open fingers.
pub const UNROLL_CLEARANCE_M: f32 = 0.12;

/// The task's facts.
pub const SPEC: TaskSpec = TaskSpec {
    name: "bolt-handover",
    agents: &[AgentRole::LeftArm, AgentRole::RightArm],
    episode_steps: 25,
    arms: [
        ArmSpec {
            object_slot: 0,
            grasp_point: GraspPoint::BoltAxis { toward: BoltHalf::Upper, offset_m: HANDOVER_GRASP_OFFSET_M },
            target_slot: 0,
            grasp: GraspStyle::AlongGripperAxis,
            held: HeldShape::BOLT_BY_ONE_HALF,
            place: None,
            rules: PhaseRules { offers_to_partner: true, ..PhaseRules::PICK_AND_PLACE },
            slows_approach: false,
            release_priority: false,
        },
        ArmSpec {
            object_slot: 0,
            // A little nearer the end than the left's offset, away from the left fingers.
            grasp_point: GraspPoint::BoltAxis {
                toward: BoltHalf::AwayFromPartner,
                offset_m: RECEIVE_GRASP_OFFSET_M,
            },
            target_slot: 1,
            grasp: GraspStyle::AlongGripperAxis,
            held: HeldShape::BOLT_BY_ONE_HALF,
            // Held by one end, taken from the side: of the two ways up the one that leaves the
            // gripper pointing down (measured, dynamic mode: the nearer way up turned the
            // gripper to point up from below the bolt, and the place line's IK failed halfway
            // in 21 of 30 episodes); the turn bounded (timed by its length alone the wrist
            // lagged and the bolt was let go tilted 1-1.5 rad).
            place: Some(PlaceStyle {
                yaw: PlaceYaw::Kept,
                upright: Upright::GripperDown,
                search: true,
                detour_from_singular_wrist: false,
                turn_speed_rad_s: Some(PLACE_TURN_SPEED_RAD_S),
            }),
            rules: PhaseRules { receives_from_partner: true, ..PhaseRules::PICK_AND_PLACE },
            slows_approach: false,
            release_priority: false,
        },
    ],
    exchange: Some(Exchange { giver: Side::Left }),
    object_as_obstacle: None,
};

/// Where the right arm's receive is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum ReceiveStage {
    /// On the receive line (or not receiving).
    Line,
    /// Holding while candidate `next` is checked, a few IK solves a cycle
    /// ([`check::CHECK_SOLVES_PER_CYCLE`]).
    Check {
        /// The candidate checked next.
        next: u8,
        /// Its check under way (`None`: it starts next cycle).
        under_way: Option<LineCheck<f32>>,
    },
    /// Rolling the wrist where it is; the receive line follows.
    Roll,
}

/// The task's state: the right arm's receive, place and roll back.
#[derive(Clone, Copy, Debug)]
pub struct State {
    placing: Placing,
    receive: ReceiveStage,
    /// Receive lines started again after one ran out of time short of the grasp point.
    receive_retries: u8,
    /// Joint 7 of the right arm when the receive began, rad.
    receive_q7: Option<f32>,
    /// How much of the receive's wrist roll joint 7 still turns back in Transport, rad
    /// (signed; [`unroll_step`]).
    unroll_left_rad: f32,
}

impl State {
    /// At the start of an episode.
    pub const START: State = State {
        placing: Placing::START,
        receive: ReceiveStage::Line,
        receive_retries: 0,
        receive_q7: None,
        unroll_left_rad: 0.0,
    };

    /// The receive's stages, in Receive before the gripper closes: the next candidate checked;
    /// the roll that has arrived hands over to the line; a line out of time short of the
    /// grasp point starts again (see [`RECEIVE_CONFIRM_M`]), or the arm holds.
    fn advance_receive(&mut self, cx: &Context<'_, '_>, arm: &mut ArmState, faults: &mut Faults) {
        let side = Side::Right;
        let view = cx.view;
        let tip_pose = side.of(&view.tips);
        let tip = tip_pose.translation.vector;
        let qdot = side.of(&view.frame.get().arm_qdot);
        let tol = cx.params.place_tolerance_m;
        let object = *side.of(&view.objects);
        let Some(line) = arm.line else { return };
        if arm.phase != Phase::Receive || arm.gripper_closed {
            return;
        }
        if let ReceiveStage::Check { next, under_way } = self.receive {
            arm.line = Some(self.receive_line(&cx.motion, view, object, next, under_way));
        } else if self.receive == ReceiveStage::Roll && line.arrived(&tip, qdot, tol) {
            arm.line = Some(self.receive_line(&cx.motion, view, object, 0, None));
        } else if self.receive == ReceiveStage::Line
            && line.finished(&tip, qdot, tol)
            && distance(&[tip.x, tip.y, tip.z], &object) > RECEIVE_CONFIRM_M
        {
            if self.receive_retries < MAX_RECEIVE_RETRIES {
                arm.line = Some(self.receive_line(&cx.motion, view, object, 0, None));
                self.receive_retries += 1;
            } else {
                *faults = faults.union(Faults::IK_FAILED);
                arm.phase = Phase::Hold;
            }
        }
    }

    /// The receive line to `point` on the bolt held by the left gripper, straight, the gripper
    /// axis kept (the hand-over condition aligned it with `point`) and the gripper only rolled
    /// about it so the fingers close across the bolt ([`receive_rotation`]). Turning the
    /// gripper axis onto the bolt's on the way ran the wrist into its margins (receipt 30 %
    /// against 90 % keeping the axis, measured, dynamic mode).
    ///
    /// Checked before it starts, one candidate per cycle from `candidate` on (0 when the
    /// receive begins; the arm holds meanwhile): the fingers rolled the short way, then the
    /// other way round; when neither can be followed, the line as chosen. Without the check
    /// the line began with joints 6 and 7 at their margins, the nearest IK solution jumped and
    /// the arm swung 0.5 m away from the bolt (receipt 57 % against 99 %, docs/tasks.md).
    fn receive_line(
        &mut self,
        m: &MotionLimits<'_>,
        view: &CycleView<'_>,
        point: [f32; 3],
        candidate: u8,
        under_way: Option<LineCheck<f32>>,
    ) -> IkLine {
        let tip = &view.tips[1];
        let frame = view.frame.get();
        let line = |goal| IkLine::new(*tip, goal, m.ik_speed_m_s, None, m.dt);
        self.receive = ReceiveStage::Line;
        if candidate >= RECEIVE_CANDIDATES {
            return line(receive_goal(tip, frame, point, false));
        }
        // A check under way goes on with the goal it began with (the arm has held since).
        let mut check = under_way.unwrap_or_else(|| {
            check::start(&frame.arm_q[1], tip, &receive_goal(tip, frame, point, candidate == 1))
        });
        self.receive = match check::advance(m, Side::Right, &mut check) {
            CheckProgress::Followable => return line(*check.goal()),
            CheckProgress::NotFollowable => {
                ReceiveStage::Check { next: candidate.saturating_add(1), under_way: None }
            }
            CheckProgress::Pending => ReceiveStage::Check { next: candidate, under_way: Some(check) },
        };
        IkLine::hold_stage(tip, m)
    }

    /// The joint-space move that rolls the right gripper about its axis where it is, so its
    /// fingers close across the bolt ([`receive_rotation`]), at [`RECEIVE_ROLL_SPEED_FRACTION`]
    /// of the speed limits; the receive line follows, its roll done. A wrist roll only
    /// ([`RECEIVE_ROLL_MAX_JOINT_STEP_RAD`]): `None` when it would be more, when it is out of
    /// the limits, or when there is nothing to roll (then the receive line rolls on the way).
    /// Measured, dynamic mode, the shipped bundle: receipt / right placement 97 / 97 → 100 /
    /// 100 % on 100 seeds.
    fn receive_roll(
        &mut self,
        m: &MotionLimits<'_>,
        view: &CycleView<'_>,
        point: [f32; 3],
    ) -> Option<IkLine> {
        let tip = &view.tips[1];
        let frame = view.frame.get();
        let mut goal = receive_goal(tip, frame, point, false);
        goal.translation = tip.translation;
        if marc_ik::path::turn_angle(tip, &goal) < 1e-3 {
            return None;
        }
        let arm = Side::Right.of(m.arms);
        let q = &frame.arm_q[1];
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
        let roll =
            IkLine::joint_move(*tip, goal, *q, sol.q, arm.speed_limits(), RECEIVE_ROLL_SPEED_FRACTION, m.dt);
        self.receive = ReceiveStage::Roll;
        Some(roll.as_stage())
    }
}

impl TaskHooks for State {
    fn before_phases(
        &mut self,
        cx: &Context<'_, '_>,
        arms: &mut [ArmState; 2],
        faults: &mut Faults,
    ) -> [bool; 2] {
        let view = cx.view;
        let p = cx.params;
        let receive_ready = arms[1].phase == Phase::Approach
            && crate::motion::grasp::ready(view, Side::Right, p.handover_distance_m, p.alignment_tolerance_m);
        let may_start = [
            common::may_grasp(cx, arms, Side::Left),
            receive_ready && {
                let goal = receive_goal(&view.tips[1], view.frame.get(), view.objects[1], false);
                crate::motion::grasp::reachable(&cx.motion, view, Side::Right, &goal)
            },
        ];
        let [_, right] = arms;
        // Place and Receive are different phases: the order of the two does not matter.
        common::advance_place(cx, right, Side::Right, &mut self.placing);
        self.advance_receive(cx, right, faults);
        may_start
    }

    fn enter_phase(
        &mut self,
        cx: &Context<'_, '_>,
        _arms: &[ArmState; 2],
        side: Side,
        from: Phase,
        next: Phase,
    ) -> Option<IkLine> {
        if side == Side::Left {
            // The left arm never places: it hands the bolt over.
            let mut unused = Placing::START;
            return common::enter_phase(cx, side, next, &mut unused);
        }
        let q7 = cx.view.frame.get().arm_q[1][ARM_DOF - 1];
        if from == Phase::Receive && next == Phase::Transport {
            // Joint 7 goes back where the policy had it (the roll is at most half a turn, the
            // receive's roll a quarter turn and 0.2 rad; else none).
            let back = self.receive_q7.map_or(0.0, |q0| q0 - q7);
            self.unroll_left_rad = if libm::fabsf(back) <= core::f32::consts::PI { back } else { 0.0 };
        }
        if next == Phase::Receive {
            self.receive_q7 = Some(q7);
            let object = cx.view.objects[1];
            return Some(match self.receive_roll(&cx.motion, cx.view, object) {
                Some(roll) => roll,
                None => self.receive_line(&cx.motion, cx.view, object, 0, None),
            });
        }
        common::enter_phase(cx, side, next, &mut self.placing)
    }

    fn shape_proposal(
        &mut self,
        cx: &Context<'_, '_>,
        arms: &[ArmState; 2],
        side: Side,
        proposal: &mut [f32; ARM_DOF],
    ) {
        // The bolt is out of the left gripper, open, and clear of its fingers.
        let clear = arms[0].phase == Phase::Done
            && (cx.view.tips[0].translation.vector - cx.view.tips[1].translation.vector).norm()
                > UNROLL_CLEARANCE_M;
        if side == Side::Right && arms[1].phase == Phase::Transport && clear {
            let dt = cx.motion.dt;
            let most =
                UNROLL_SPEED_FRACTION * Side::Right.of(cx.motion.arms).speed_limits()[ARM_DOF - 1] * dt;
            let turn = unroll_step(&mut self.unroll_left_rad, most);
            if let Some(v) = proposal.last_mut() {
                *v += turn / dt;
            }
        }
    }
}

/// The right arm in Transport with the bolt clear of the left gripper: this cycle's turn of
/// joint 7, rad, on top of the policy's increment, taken from `left` (what is still to turn
/// back of the receive's wrist roll), at most `most`. Training's receipt grant leaves the
/// wrist as the policy brought it, so a policy transporting with the wrist rolled sees an arm
/// it never trained with; turned back, joint 7 is where the policy had it when the receive
/// began (plus its own increments since). Open loop: a turn the safety filter cuts short is
/// not made up later. Measured, 1,000 dynamic seeds: right placement 93.9 → 99.9 % for the
/// shipped policy (docs/tasks.md).
fn unroll_step(left: &mut f32, most: f32) -> f32 {
    // Not `clamp`: it panics where `most` is not a number.
    let turn = left.max(-most).min(most);
    *left -= turn;
    turn
}

/// The goal of the receive line from the right fingertips at `tip` to `point` on the bolt:
/// the gripper axis kept, rolled by [`receive_rotation`], and with `other_way` half a turn
/// further (the fingers are symmetric).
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

/// The right gripper's rotation `r` rolled about its own axis (its z column) the short way so
/// that its fingers, which open along its y axis, close across the bolt of unit quaternion
/// `bolt` `(w, x, y, z)` (the bolt's axis its z axis): the gripper's x axis along the bolt's
/// axis projected onto the plane normal to the gripper axis, of the two signs the nearer. A
/// bolt nearly along the gripper axis (projection under 0.1) needs no roll. Training's receipt
/// grant checks its reach with this rotation too.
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
