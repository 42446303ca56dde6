//! Task 4, `box-transport`: the wheels bring the robot to the box while both arms approach its
//! handles; both grasps start together (each rises to above its bar, turns over it in joint
//! space and descends onto it), then both arms lift. Where both fingertips are near their
//! handles but a grasp is out of reach, the arms rise and hold and the controller drives the
//! base closer.

use nalgebra::Vector3;

use crate::base::{SHIPPED_WHEELS, wheels_for};
use crate::frames::Faults;
use crate::motion::{IkLine, MotionLimits};
use crate::phase::{ArmState, Phase, Side};
use crate::task::hooks::{Context, TaskHooks, common};
use crate::task::predicates::distance;
use crate::task::spec::{ArmSpec, GraspPoint, GraspStyle, HeldShape, PhaseRules, TaskSpec};
use crate::task::{AgentRole, WHEEL_ACTION_DIM};
use marc_ik::pose::{Pose, pose};
use marc_ik::{ARM_DOF, ToolFrame};

/// How far above its handle bar a gripper first goes, turned straight down across the bar,
/// before it descends onto the bar, m.
pub const PREGRASP_HEIGHT_M: f32 = 0.10;
/// The joint-space moves to the pre-grasp pose run each joint at most at this fraction of its
/// speed limit.
pub const PREGRASP_SPEED_FRACTION: f32 = 0.5;
/// The grasp pose's elbow (joint 4) must be bent at least this much, rad.
pub const ELBOW_MARGIN_RAD: f32 = 0.5;
/// Speed at which the controller drives the base towards the handles while both fingertips
/// are near them but a grasp is out of reach, m/s (a first choice, not tuned).
pub const CLOSING_SPEED_M_S: f32 = 0.15;
/// Longest the base closes in, s (0.75 m at [`CLOSING_SPEED_M_S`]); then it stops and the arms
/// keep holding. Measured, 1,000 dynamic seeds: the base closed in in 826 episodes, for at
/// most 3.03 s (the arms' rise included).
pub const CLOSING_MAX_S: f32 = 5.0;

/// The task's facts.
pub const SPEC: TaskSpec = TaskSpec {
    name: "box-transport",
    agents: &[AgentRole::Wheels, AgentRole::LeftArm, AgentRole::RightArm],
    episode_steps: 50,
    arms: [arm(0), arm(1)],
    exchange: None,
    // The box's body (its first part, without the handles), seen where it stands: with only
    // the fixed bodies as obstacles the arms and the driving base knocked the box 5-20 cm away
    // before the grasp lines started (measured: 17 % success in 30 dynamic episodes).
    object_as_obstacle: Some(0),
};

/// Each arm: its handle (target `slot`) is its grasp point, and the lift goes straight up.
const fn arm(slot: usize) -> ArmSpec {
    ArmSpec {
        // Both arms lift the one box.
        object_slot: 0,
        grasp_point: GraspPoint::Target(slot),
        target_slot: slot,
        grasp: GraspStyle::AcrossBar,
        held: HeldShape::Nothing,
        place: None,
        rules: PhaseRules { lifts_with_partner: true, ..PhaseRules::PICK_AND_PLACE },
        slows_approach: false,
        release_priority: false,
    }
}

/// Where an arm's grasp is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GraspStage {
    /// On the descent onto the bar (or not grasping).
    Line,
    /// Rising straight up to the pre-grasp height.
    Rise,
    /// The joint-space move to the pre-grasp pose above the bar.
    Over,
}

/// The task's state.
#[derive(Clone, Copy, Debug)]
pub struct State {
    grasp: [GraspStage; 2],
    /// The pre-grasp configuration found when the grasp began.
    pregrasp_q: [Option<[f32; ARM_DOF]>; 2],
    /// Both fingertips came near their handles while a grasp was out of reach: the arms have
    /// risen above the handles and the base drives towards them until both grasps are
    /// reachable.
    closing: bool,
    /// Cycles the base has closed in for.
    closing_cycles: u32,
    /// Each arm's [`pregrasp`] search while both arms are in Approach near their handles: one
    /// IK solve a cycle, the left arm's three first (all six in one cycle were the task's worst
    /// cycles, controller/firmware/README.md, "Cycle budget"), an arm holding
    /// ([`TaskHooks::shape_proposal`]) from its pre-grasp's last solve until both are found. The
    /// arms entering Grasp start from them. Both start again when an arm is no longer near or
    /// a pre-grasp is not found.
    pregrasp_search: [PregraspSearch; 2],
}

impl State {
    /// At the start of an episode.
    pub const START: State = State {
        grasp: [GraspStage::Line; 2],
        pregrasp_q: [None; 2],
        closing: false,
        closing_cycles: 0,
        pregrasp_search: [PregraspSearch::Idle; 2],
    };
}

impl TaskHooks for State {
    fn before_phases(
        &mut self,
        cx: &Context<'_, '_>,
        arms: &mut [ArmState; 2],
        faults: &mut Faults,
    ) -> [bool; 2] {
        let view = cx.view;
        let q = &view.frame.get().arm_q;
        // As training grants it: the fingertips within the hand-over distance of the handle,
        // and the pre-grasp and grasp poses within the limits (no alignment: training grants
        // the lift without it, and policies waiting for it hovered at the handles and knocked
        // the box away). While the base closes in, the arms have risen off their handles on
        // purpose.
        let mut near = [false; 2];
        for side in Side::ALL {
            if side.of(arms).phase != Phase::Approach {
                continue;
            }
            let object = *side.of(&view.objects);
            *side.of_mut(&mut near) =
                distance(&view.tip(side), &object) < cx.params.handover_distance_m || self.closing;
        }
        // Only both arms' starts together count (`both` below): one arm's pre-grasp a cycle,
        // the left's first, while every arm is near (the answer cannot change `both`
        // otherwise); one not found starts the search again.
        let all_near = near.iter().all(|&n| n);
        let mut not_found = false;
        if !all_near {
            self.pregrasp_search = [PregraspSearch::Idle; 2];
        } else if let Some(side) =
            Side::ALL.into_iter().find(|s| s.of(&self.pregrasp_search).found().is_none())
        {
            let search = *side.of(&self.pregrasp_search);
            match search.step(cx, side, side.of(&view.tips), *side.of(&view.objects), side.of(q)) {
                Some(next) => *side.of_mut(&mut self.pregrasp_search) = next,
                None => {
                    not_found = true;
                    self.pregrasp_search = [PregraspSearch::Idle; 2];
                }
            }
        }
        // Both arms start their grasps together (training grants the lift when both fingertips
        // are near their handles at once; the base stops as soon as one arm leaves Approach).
        let both = all_near && self.pregrasp_search.iter().all(|s| s.found().is_some());
        // Both near, a grasp out of reach: the arms rise straight up to the pre-grasp height
        // and hold there, and the base closes in (measured, 100 dynamic seeds: 13 of 15
        // failures never began a grasp, both tips 5-10 cm from their handles with the elbows
        // nearly straight; the policies stretched the arms into the box and pushed it away).
        let approaching = arms.iter().all(|a| a.phase == Phase::Approach);
        if not_found && !self.closing && approaching {
            let rise = Side::ALL
                .map(|side| rise(&cx.motion, side, side.of(&view.tips), *side.of(&view.objects), side.of(q)));
            if let [Some(left), Some(right)] = rise {
                self.closing = true;
                self.grasp = [GraspStage::Rise; 2];
                arms[0].line = Some(left);
                arms[1].line = Some(right);
            }
        }
        // A grasp stage that has arrived hands over to the next one, aimed at where the bar is
        // now.
        for side in Side::ALL {
            let tip_pose = side.of(&view.tips);
            let arm = side.of_mut(arms);
            let stage = *side.of(&self.grasp);
            let Some(line) = arm.line else { continue };
            let qdot = side.of(&view.frame.get().arm_qdot);
            if arm.phase != Phase::Grasp
                || stage == GraspStage::Line
                || !line.arrived(&tip_pose.translation.vector, qdot, cx.params.place_tolerance_m)
            {
                continue;
            }
            let object = *side.of(&view.objects);
            let q_now = side.of(q);
            let next = if stage == GraspStage::Rise {
                // Aimed at the bar where it is now; else the pre-grasp configuration found when
                // the grasp began, from where the arm is now.
                pregrasp(cx, side, tip_pose, object, q_now).map(|(_, over)| over).or_else(|| {
                    let model = side.of(cx.motion.arms);
                    side.of(&self.pregrasp_q).map(|q_pre| {
                        let goal = model.frames(&q_pre).tool(ToolFrame::Fingertips);
                        let vmax = model.speed_limits();
                        IkLine::joint_move(
                            *tip_pose,
                            goal,
                            *q_now,
                            q_pre,
                            vmax,
                            PREGRASP_SPEED_FRACTION,
                            cx.motion.dt,
                        )
                        .as_stage()
                    })
                })
            } else {
                Some(common::grasp_line(cx, side))
            };
            match next {
                Some(next) => {
                    arm.line = Some(next);
                    *side.of_mut(&mut self.grasp) =
                        if stage == GraspStage::Rise { GraspStage::Over } else { GraspStage::Line };
                }
                None => {
                    *faults = faults.union(Faults::IK_FAILED);
                    arm.phase = Phase::Hold;
                }
            }
        }
        [both; 2]
    }

    fn enter_phase(
        &mut self,
        cx: &Context<'_, '_>,
        _arms: &[ArmState; 2],
        side: Side,
        _from: Phase,
        next: Phase,
    ) -> Option<IkLine> {
        let view = cx.view;
        let grasp = match next {
            // Found by this cycle's `before_phases` (the arm was in Approach, near), or solved.
            Phase::Grasp => core::mem::replace(side.of_mut(&mut self.pregrasp_search), PregraspSearch::Idle)
                .found()
                .or_else(|| {
                    let q = side.of(&view.frame.get().arm_q);
                    pregrasp(cx, side, side.of(&view.tips), *side.of(&view.objects), q)
                }),
            _ => None,
        };
        *side.of_mut(&mut self.pregrasp_q) = grasp.and_then(|(_, over)| over.joints.map(|(_, q_pre)| q_pre));
        match (next, grasp) {
            (Phase::Grasp, Some((up, _))) => {
                *side.of_mut(&mut self.grasp) = GraspStage::Rise;
                Some(up)
            }
            (Phase::Grasp, None) => {
                *side.of_mut(&mut self.grasp) = GraspStage::Line;
                Some(common::grasp_line(cx, side))
            }
            _ => {
                // The arms never place: they lift.
                let mut unused = crate::motion::place::Placing::START;
                common::enter_phase(cx, side, next, &mut unused)
            }
        }
    }

    fn drive_base(
        &mut self,
        cx: &Context<'_, '_>,
        arms: &[ArmState; 2],
        wheels: &mut [f32; WHEEL_ACTION_DIM],
    ) {
        if !self.closing {
            return;
        }
        let frame = cx.view.frame.get();
        // The base drives straight towards the middle of the two handles (base frame,
        // horizontally) every cycle until a grasp begins, then stops at once.
        let driving = arms.iter().all(|a| a.phase == Phase::Approach);
        // Only once both arms are up: a base driving on with the fingertips still at the
        // handles' height pushed the box (measured, dynamic mode: the box pushed 8 cm and
        // tipped over).
        let risen = arms.iter().all(|a| a.line.is_some_and(|l| l.done >= l.cycles));
        let in_time = (self.closing_cycles as f32) * cx.motion.dt < CLOSING_MAX_S;
        let t = |k: usize| frame.targets.get(k).copied().unwrap_or([0.0; 3]);
        let ([lx, ly, _], [rx, ry, _]) = (t(0), t(1));
        let (mx, my) = (0.5 * (lx + rx), 0.5 * (ly + ry));
        let norm = marc_ik::real::sqrt(mx * mx + my * my);
        *wheels = if driving && risen && in_time && norm > 1e-3 {
            self.closing_cycles = self.closing_cycles.saturating_add(1);
            let v = CLOSING_SPEED_M_S / norm;
            let [s0, s1, s2, s3, ..] = frame.wheels;
            wheels_for(&SHIPPED_WHEELS, &[mx * v, my * v, 0.0], &[s0, s1, s2, s3])
        } else {
            [0.0; WHEEL_ACTION_DIM]
        };
        if !driving {
            self.closing = false;
        }
    }

    /// An arm whose pre-grasp is found holds until the other's is: its lines start where it
    /// was then. (Held from its search's first solve on, the arms stood still through every
    /// search that failed, and two of the first 30 validation seeds ran out of time.)
    fn shape_proposal(
        &mut self,
        _cx: &Context<'_, '_>,
        _arms: &[ArmState; 2],
        side: Side,
        proposal: &mut [f32; ARM_DOF],
    ) {
        if side.of(&self.pregrasp_search).found().is_some() {
            *proposal = [0.0; ARM_DOF];
        }
    }

    fn follows_line(&self, _side: Side, arm: &ArmState) -> bool {
        self.closing && arm.phase == Phase::Approach && arm.line.is_some()
    }

    fn box_closing(&self) -> bool {
        self.closing
    }
}

/// The first two stages of arm `side`'s grasp (at `q`, its fingertips at `tip`) of the handle
/// bar at `point`, `(up, over)`: straight up (rotation kept) to [`PREGRASP_HEIGHT_M`] above the
/// bar (no move when already that high), then a joint-space move to the pre-grasp pose there,
/// turned as the grasp line turns it; the descent onto the bar follows. `None` when the
/// pre-grasp or the grasp pose is outside the joint limits. Joint space, not a Cartesian line:
/// a policy's gripper arrives near the bar tilted and turned, and the line turning it straight
/// down on the way passes wrist configurations out of reach (measured: grasp lines failing
/// their IK on the first cycle, or following a flipped wrist 15 cm away from the bar); rising
/// first keeps the turning fingers off the box.
fn pregrasp(
    cx: &Context<'_, '_>,
    side: Side,
    tip: &Pose<f32>,
    point: [f32; 3],
    q: &[f32; ARM_DOF],
) -> Option<(IkLine, IkLine)> {
    let mut search = PregraspSearch::Idle;
    // Bounded: each step solves one of the three IK problems and moves on, or fails.
    for _ in 0..PregraspSearch::SOLVES {
        search = search.step(cx, side, tip, point, q)?;
    }
    search.found()
}

/// A [`pregrasp`] solved one IK problem a cycle: the same solves in the same order as in one
/// cycle, each from the joints of its own cycle (the arm moves on meanwhile, a few mrad a
/// cycle near its handle, so the lines start a few cycles behind it).
#[derive(Clone, Copy, Debug)]
enum PregraspSearch {
    /// Not begun.
    Idle,
    /// The rise solved ([`rise`]); the poses above the bar and on it.
    Risen { up: IkLine, pre: Pose<f32>, goal: Pose<f32> },
    /// The pre-grasp joints solved too.
    Above { up: IkLine, pre: Pose<f32>, goal: Pose<f32>, q_pre: [f32; ARM_DOF] },
    /// Found: the rise and the joint move to the pre-grasp.
    Found(IkLine, IkLine),
}

impl PregraspSearch {
    /// IK solves from `Idle` to `Found`.
    const SOLVES: usize = 3;

    /// The lines, once found.
    fn found(self) -> Option<(IkLine, IkLine)> {
        match self {
            PregraspSearch::Found(up, over) => Some((up, over)),
            _ => None,
        }
    }

    /// The next IK solve of arm `side`'s search (fingertips at `tip`, joints `q`, the bar at
    /// `point`); `None` when a pose is outside the joint limits or the elbow too straight.
    fn step(
        self,
        cx: &Context<'_, '_>,
        side: Side,
        tip: &Pose<f32>,
        point: [f32; 3],
        q: &[f32; ARM_DOF],
    ) -> Option<PregraspSearch> {
        let m = &cx.motion;
        let arm = side.of(m.arms);
        Some(match self {
            PregraspSearch::Idle => {
                let goal =
                    crate::motion::grasp::grasp_line(m, cx.view, GraspStyle::AcrossBar, tip, point).goal;
                let mut pre = goal;
                pre.translation.vector.z = goal.translation.vector.z + PREGRASP_HEIGHT_M;
                PregraspSearch::Risen { up: rise(m, side, tip, point, q)?, pre, goal }
            }
            PregraspSearch::Risen { up, pre, goal } => {
                let q_pre =
                    arm.solve_nearest(&pre, ToolFrame::Fingertips, q).ok().filter(|s| s.within_limits)?.q;
                PregraspSearch::Above { up, pre, goal, q_pre }
            }
            PregraspSearch::Above { up, pre, goal, q_pre } => {
                let q_goal = arm
                    .solve_nearest(&goal, ToolFrame::Fingertips, &q_pre)
                    .ok()
                    .filter(|s| s.within_limits)?
                    .q;
                if libm::fabsf(q_goal[3]) < ELBOW_MARGIN_RAD {
                    return None;
                }
                let over = IkLine::joint_move(
                    *tip,
                    pre,
                    *q,
                    q_pre,
                    arm.speed_limits(),
                    PREGRASP_SPEED_FRACTION,
                    m.dt,
                );
                PregraspSearch::Found(up, over.as_stage())
            }
            found @ PregraspSearch::Found(..) => found,
        })
    }
}

/// The first stage of the grasp of the bar at `point` by arm `side` at `q` with its fingertips
/// at `tip`: a joint-space move straight up (rotation kept) to [`PREGRASP_HEIGHT_M`] above the
/// bar (no move when already that high). `None` when that pose is outside the joint limits.
fn rise(
    m: &MotionLimits<'_>,
    side: Side,
    tip: &Pose<f32>,
    point: [f32; 3],
    q: &[f32; ARM_DOF],
) -> Option<IkLine> {
    let arm = side.of(m.arms);
    let [_, _, z] = point;
    let height = z + PREGRASP_HEIGHT_M;
    let v = tip.translation.vector;
    let top = pose(*tip.rotation.matrix(), Vector3::new(v.x, v.y, v.z.max(height)));
    let q_top = arm.solve_nearest(&top, ToolFrame::Fingertips, q).ok().filter(|s| s.within_limits)?.q;
    let vmax = arm.speed_limits();
    Some(IkLine::joint_move(*tip, top, *q, q_top, vmax, PREGRASP_SPEED_FRACTION, m.dt).as_stage())
}
