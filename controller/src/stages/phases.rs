//! Phase advance: each arm's phase machine ([`crate::phase::next_phase`]) on this cycle's
//! events, transitions from the phases as they were at the start of the stage; an arm that
//! enters a phase starts the line its task gives it.

use crate::phase::{ArmState, Side, next_phase};
use crate::task::hooks::{Context, TaskHooks};
use crate::task::predicates::distance;

/// Advances both arms; `may_start` is the task's verdict on starting an IK line now.
pub fn advance(
    cx: &Context<'_, '_>,
    task: &mut dyn TaskHooks,
    arms: &mut [ArmState; 2],
    may_start: [bool; 2],
) {
    let before = arms.map(|a| a.phase);
    let frame = cx.view.frame.get();
    for side in Side::ALL {
        let arm = side.of(arms);
        let near_target =
            distance(&cx.view.tip(side), side.of(&cx.view.targets)) < cx.params.handover_distance_m;
        let events = arm.events(
            *side.of(&may_start),
            near_target,
            side.of(&frame.arm_qdot),
            &side.of(&cx.view.tips).translation.vector,
            cx.params,
            *side.other().of(&before),
        );
        let (from, next) = (arm.phase, next_phase(&cx.spec.arm(side).rules, arm.phase, &events));
        if next != from {
            let line = task.enter_phase(cx, arms, side, from, next);
            let arm = side.of_mut(arms);
            arm.phase = next;
            arm.line = line;
        }
    }
}
