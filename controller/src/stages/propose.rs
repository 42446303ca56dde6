//! Proposals: each arm's joint velocities before the safety filter. A policy phase spreads the
//! decided increment over the decision period, and the task may add its own motion on top; an
//! IK phase (or a task stage that moves the arm) takes one step along its line; the rest stand
//! still. An IK step with no in-limit solution holds the arm, with the fault.

use crate::frames::Faults;
use crate::phase::{ArmState, Phase, Side};
use crate::task::hooks::{Context, TaskHooks};
use marc_ik::ARM_DOF;

/// Both arms' proposals, rad/s, for decisions every `decimation` cycles.
pub fn propose(
    cx: &Context<'_, '_>,
    task: &mut dyn TaskHooks,
    arms: &mut [ArmState; 2],
    decimation: u16,
    faults: &mut Faults,
) -> [[f32; ARM_DOF]; 2] {
    let dt = cx.motion.dt;
    let decision_period = dt * decimation.max(1) as f32;
    let frame = cx.view.frame.get();
    let mut qdot_ref = [[0.0f32; ARM_DOF]; 2];
    let mut by_policy = [false; 2];
    for side in Side::ALL {
        let follows_line = task.follows_line(side, side.of(arms));
        let arm = side.of_mut(arms);
        let proposal = side.of_mut(&mut qdot_ref);
        if arm.phase.uses_policy() && !follows_line {
            for (v, &inc) in proposal.iter_mut().zip(arm.increment.iter()) {
                *v = inc / decision_period;
            }
            *side.of_mut(&mut by_policy) = true;
        } else if let Some(line) = arm.line.as_mut()
            && (arm.phase.uses_ik() || follows_line)
        {
            match line.advance(side.of(cx.motion.arms), side.of(&frame.arm_q), dt) {
                Some(step) => *proposal = step,
                None => {
                    *faults = faults.union(Faults::IK_FAILED);
                    arm.phase = Phase::Hold;
                }
            }
        }
    }
    for side in Side::ALL {
        if *side.of(&by_policy) {
            task.shape_proposal(cx, arms, side, side.of_mut(&mut qdot_ref));
        }
    }
    qdot_ref
}
