//! Task 2, `beam-plate`: the left arm takes the steel plate by its handle and lays it on the
//! beam, then backs straight up off it; the right arm takes the bolt and, once the plate's
//! arm is done, inserts it into the plate's hole. Both approaches are slowed near the object;
//! an arm letting go has the safety filter's priority.

use crate::frames::Faults;
use crate::motion::IkLine;
use crate::motion::place::{PlaceStyle, PlaceYaw, Placing, Upright};
use crate::phase::{ArmState, Phase, Side};
use crate::task::hooks::{Context, TaskHooks, common};
use crate::task::spec::{ArmSpec, GraspPoint, GraspStyle, HeldShape, PhaseRules, TaskSpec};
use crate::task::{AgentRole, BEAM_PLATE_TARGET_YAW_RAD};

/// Fastest turn of the bolt on the right arm's place line, rad/s. Measured on 30 dynamic seeds
/// with the bound on both arms' place lines: 23 episodes complete, against 16 at 0.75 rad/s
/// and 12 at 1.0; at 0.5 the last placements already end near the evaluation's 10 s.
pub const BOLT_TURN_SPEED_RAD_S: f32 = 0.5;

/// The task's facts.
pub const SPEC: TaskSpec = TaskSpec {
    name: "beam-plate",
    agents: &[AgentRole::LeftArm, AgentRole::RightArm],
    episode_steps: 30,
    arms: [
        ArmSpec {
            object_slot: 0,
            grasp_point: GraspPoint::ObjectCentre(0),
            target_slot: 0,
            grasp: GraspStyle::AcrossBar,
            held: HeldShape::Plate,
            // Turned to its place's yaw on the beam (training grants the placement within 0.15
            // rad of it; measured: plates set down 0.16-0.25 rad off with their own yaw kept).
            place: Some(PlaceStyle {
                yaw: PlaceYaw::Fixed(BEAM_PLATE_TARGET_YAW_RAD),
                upright: Upright::NearerWayUp,
                search: false,
                detour_from_singular_wrist: false,
                turn_speed_rad_s: None,
            }),
            rules: PhaseRules { retreats_after_release: true, ..PhaseRules::PICK_AND_PLACE },
            slows_approach: true,
            // The open gripper, pushed aside by the filter as the bolt came, dragged the plate
            // 2-19 cm off the beam (measured, dynamic mode).
            release_priority: true,
        },
        ArmSpec {
            object_slot: 1,
            grasp_point: GraspPoint::ObjectCentre(1),
            target_slot: 1,
            grasp: GraspStyle::AlongGripperAxis,
            held: HeldShape::BOLT,
            // Carried tilted by 1.0-1.3 rad by its policy: the smallest turn that stands it
            // upright, slowly (measured, dynamic mode, 100 seeds: right placement 30 → 92 %
            // against its yaw kept and the turn spread over the short line), from a singular
            // wrist first to above the hole in joint space.
            place: Some(PlaceStyle {
                yaw: PlaceYaw::Kept,
                upright: Upright::SmallestTurn,
                search: false,
                detour_from_singular_wrist: true,
                turn_speed_rad_s: Some(BOLT_TURN_SPEED_RAD_S),
            }),
            rules: PhaseRules { places_after_partner: true, ..PhaseRules::PICK_AND_PLACE },
            slows_approach: true,
            release_priority: true,
        },
    ],
    exchange: None,
    object_as_obstacle: None,
};

/// The task's state: each arm's place motion.
#[derive(Clone, Copy, Debug)]
pub struct State {
    placing: [Placing; 2],
}

impl State {
    /// At the start of an episode.
    pub const START: State = State { placing: [Placing::START; 2] };
}

impl TaskHooks for State {
    fn before_phases(
        &mut self,
        cx: &Context<'_, '_>,
        arms: &mut [ArmState; 2],
        _faults: &mut Faults,
    ) -> [bool; 2] {
        let may_start = Side::ALL.map(|side| common::may_grasp(cx, arms, side));
        for side in Side::ALL {
            common::advance_place(cx, side.of_mut(arms), side, side.of_mut(&mut self.placing));
        }
        may_start
    }

    fn enter_phase(
        &mut self,
        cx: &Context<'_, '_>,
        _arms: &[ArmState; 2],
        side: Side,
        _from: Phase,
        next: Phase,
    ) -> Option<IkLine> {
        common::enter_phase(cx, side, next, side.of_mut(&mut self.placing))
    }

    fn shape_proposal(
        &mut self,
        cx: &Context<'_, '_>,
        arms: &[ArmState; 2],
        side: Side,
        proposal: &mut [f32; marc_ik::ARM_DOF],
    ) {
        common::shape_approach(cx, arms, side, proposal);
    }
}
