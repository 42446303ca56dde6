//! Task 1, `bolt-pick-place`: each arm picks its own bolt from the table and places it into
//! its hole in the platform on the UGV. Both arms grasp along the gripper axis and place with
//! the searched place line (checked before it starts, a detour to above the hole where no
//! candidate can be followed, started again when the bolt is not upright at its end).

use crate::frames::Faults;
use crate::motion::IkLine;
use crate::motion::place::{PlaceStyle, PlaceYaw, Placing, Upright};
use crate::phase::{ArmState, Phase, Side};
use crate::task::AgentRole;
use crate::task::hooks::{Context, TaskHooks, common};
use crate::task::spec::{ArmSpec, GraspPoint, GraspStyle, HeldShape, PhaseRules, TaskSpec};

/// The task's facts.
pub const SPEC: TaskSpec = TaskSpec {
    name: "bolt-pick-place",
    agents: &[AgentRole::LeftArm, AgentRole::RightArm],
    episode_steps: 20,
    arms: [arm(0), arm(1)],
    exchange: None,
    object_as_obstacle: None,
};

/// Each arm: its own bolt (object `slot`) to its own hole (target `slot`).
const fn arm(slot: usize) -> ArmSpec {
    ArmSpec {
        object_slot: slot,
        grasp_point: GraspPoint::ObjectCentre(slot),
        target_slot: slot,
        grasp: GraspStyle::AlongGripperAxis,
        held: HeldShape::BOLT,
        // The bolt's yaw kept, either way up (measured, dynamic mode: the smallest turn 83 /
        // 79 %, yaw kept 95 / 95 % placement).
        place: Some(PlaceStyle {
            yaw: PlaceYaw::Kept,
            upright: Upright::NearerWayUp,
            search: true,
            detour_from_singular_wrist: false,
            turn_speed_rad_s: None,
        }),
        rules: PhaseRules::PICK_AND_PLACE,
        // Measured, dynamic mode, 100 seeds: slowed, pick-up 99 / 100 → 95 / 100 % and
        // placement 99 / 97 → 93 / 95 % (this policy comes in slower and aligns late).
        slows_approach: false,
        // Measured: right placement 95 → 91 % with the priority.
        release_priority: false,
    }
}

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
}
