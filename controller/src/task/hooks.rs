//! What a task adds to the cycle: [`TaskHooks`], called by [`crate::Controller::step`] at
//! fixed points of its pipeline, and the behaviour most arms share ([`common`]), which the
//! task modules call where their arms behave as usual.

use crate::bundle::PhaseParams;
use crate::cycle::CycleView;
use crate::frames::Faults;
use crate::motion::{IkLine, MotionLimits};
use crate::phase::{ArmState, Phase, Side};
use crate::task::WHEEL_ACTION_DIM;
use crate::task::spec::TaskSpec;
use marc_ik::ARM_DOF;

/// What a hook may read of this cycle.
#[derive(Clone, Copy, Debug)]
pub struct Context<'a, 'f> {
    /// The checked frame and what the cycle derived from it.
    pub view: &'a CycleView<'f>,
    /// The arm models and the motion parameters.
    pub motion: MotionLimits<'a>,
    /// The bundle's phase parameters.
    pub params: &'a PhaseParams,
    /// The task's facts.
    pub spec: &'static TaskSpec,
}

/// A task's part of the cycle. The controller calls these in this order each cycle; each task
/// module implements them over its own state.
pub trait TaskHooks {
    /// Before the phase machine: which arms may start their IK line now (the phase machine's
    /// `ready_for_ik`), and the task's scripted stages (a move of several lines handing over
    /// to its next line, a candidate checked, a line started again). A stage that cannot go
    /// on sets a fault and holds the arm.
    fn before_phases(
        &mut self,
        cx: &Context<'_, '_>,
        arms: &mut [ArmState; 2],
        faults: &mut Faults,
    ) -> [bool; 2];

    /// The line arm `side` starts as it goes from `from` to `next` (`None`: no line).
    fn enter_phase(
        &mut self,
        cx: &Context<'_, '_>,
        arms: &[ArmState; 2],
        side: Side,
        from: Phase,
        next: Phase,
    ) -> Option<IkLine>;

    /// After the decisions: the task may drive the base itself (`wheels`: steer angles, rad,
    /// and wheel speeds, rad/s), given that the bundle has a wheel policy.
    fn drive_base(
        &mut self,
        _cx: &Context<'_, '_>,
        _arms: &[ArmState; 2],
        _wheels: &mut [f32; WHEEL_ACTION_DIM],
    ) {
    }

    /// Whether arm `side` follows its line although its phase is a policy phase (task 4's
    /// arms holding above their handles while the base closes in).
    fn follows_line(&self, _side: Side, _arm: &ArmState) -> bool {
        false
    }

    /// The task's own motion on top of a policy phase's proposal `proposal` (rad/s) of arm
    /// `side`, called for each arm the policy moves this cycle.
    fn shape_proposal(
        &mut self,
        _cx: &Context<'_, '_>,
        _arms: &[ArmState; 2],
        _side: Side,
        _proposal: &mut [f32; ARM_DOF],
    ) {
    }

    /// Task 4: the arms hold above their handles while the base closes in.
    fn box_closing(&self) -> bool {
        false
    }
}

/// The behaviour most arms share.
pub mod common {
    use super::*;
    use crate::motion::grasp;
    use crate::motion::place::Placing;

    /// How far an arm backs straight up off its object after letting go in Retreat, m (task
    /// 2's plate: out of the way of the bolt going into the plate, its handle 7 cm from the
    /// hole).
    pub const RETREAT_HEIGHT_M: f32 = 0.10;

    /// An approaching arm may start its grasp line now: ready for IK (the paper's condition)
    /// and the line's goal within the joint limits, as training grants a grasp (measured:
    /// box-transport arms ready 10 cm short of handles out of their reach, every grasp line
    /// failing its IK at once).
    pub fn may_grasp(cx: &Context<'_, '_>, arms: &[ArmState; 2], side: Side) -> bool {
        if side.of(arms).phase != Phase::Approach {
            return false;
        }
        let p = cx.params;
        if !grasp::ready(cx.view, side, p.handover_distance_m, p.alignment_tolerance_m) {
            return false;
        }
        let goal = grasp_line(cx, side).goal;
        grasp::reachable(&cx.motion, cx.view, side, &goal)
    }

    /// Arm `side`'s grasp line to its grasp point, in its task's grasp style.
    pub fn grasp_line(cx: &Context<'_, '_>, side: Side) -> IkLine {
        let style = cx.spec.arm(side).grasp;
        grasp::grasp_line(&cx.motion, cx.view, style, side.of(&cx.view.tips), *side.of(&cx.view.objects))
    }

    /// The usual line on entering `next`: the grasp line, the place line (`placing` records
    /// its stage), the lift or the retreat straight up; else none.
    pub fn enter_phase(
        cx: &Context<'_, '_>,
        side: Side,
        next: Phase,
        placing: &mut Placing,
    ) -> Option<IkLine> {
        let tip = side.of(&cx.view.tips);
        let [x, y, z] = cx.view.tip(side);
        match next {
            Phase::Grasp => Some(grasp_line(cx, side)),
            Phase::Place => Some(placing.start(&cx.motion, cx.view, side, cx.spec.arm(side).place_job())),
            Phase::Lift => Some(IkLine::to_point(tip, [x, y, z + cx.params.lift_height_m], &cx.motion)),
            Phase::Retreat => Some(IkLine::to_point(tip, [x, y, z + RETREAT_HEIGHT_M], &cx.motion)),
            _ => None,
        }
    }

    /// The place motion's stages of arm `side` in Place: its next stage ([`Placing::advance`]),
    /// then, for a line that has finished with the object not upright, a new line
    /// ([`Placing::retry`], where the arm's place style searches).
    pub fn advance_place(cx: &Context<'_, '_>, arm: &mut ArmState, side: Side, placing: &mut Placing) {
        if arm.phase != Phase::Place {
            return;
        }
        let job = cx.spec.arm(side).place_job();
        let tolerance = cx.params.place_tolerance_m;
        if let Some(line) = arm.line
            && let Some(next) = placing.advance(&cx.motion, cx.view, side, job, &line, tolerance)
        {
            arm.line = Some(next);
        }
        if let Some(line) = arm.line
            && let Some(again) = placing.retry(&cx.motion, cx.view, side, job, &line, tolerance)
        {
            arm.line = Some(again);
        }
    }

    /// The policy's approach slowed near the object where the arm's spec asks for it.
    pub fn shape_approach(
        cx: &Context<'_, '_>,
        arms: &[ArmState; 2],
        side: Side,
        proposal: &mut [f32; ARM_DOF],
    ) {
        if cx.spec.arm(side).slows_approach && side.of(arms).phase == Phase::Approach {
            grasp::slow_near_object(cx.view, side, proposal);
        }
    }
}
