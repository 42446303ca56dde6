//! The command: joint targets one control period along the safe velocities, the wheels, the
//! grippers and the cycle's status; or, for a frame the gate refused, the hold command.

use crate::frames::{CommandFrame, CycleStatus, Faults, SensorFrame};
use crate::gate::CONTENT_FAULTS;
use crate::phase::ArmState;
use crate::safety::FilterOutcome;
use crate::stages::protect::Protected;
use marc_ik::ARM_DOF;

/// The filter outcome's status code for the frame with the hold command.
const HELD_OUTCOME: u8 = 4;

/// The command for `frame` after the filter's verdict `safe`, at control period `dt` (s).
pub fn command(
    frame: &SensorFrame,
    arms: &[ArmState; 2],
    safe: &Protected,
    policy_step: bool,
    faults: Faults,
    dt: f32,
) -> CommandFrame {
    let r = safe.out.report;
    let mut faults = faults;
    if r.outcome != FilterOutcome::Solved {
        faults = faults.union(Faults::FILTER_FALLBACK);
    }
    if r.pairs_truncated {
        faults = faults.union(Faults::PAIRS_TRUNCATED);
    }
    let mut command = CommandFrame {
        sequence: frame.sequence,
        arm_q_target: frame.arm_q,
        arm_qdot: safe.out.qdot,
        wheels: safe.wheels,
        gripper_closed: arms.map(|s| s.gripper_closed),
        status: CycleStatus {
            phases: arms.map(|s| s.phase.code()),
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
    for (targets, qdots) in command.arm_q_target.iter_mut().zip(safe.out.qdot.iter()) {
        for (q, &v) in targets.iter_mut().zip(qdots.iter()) {
            *q += v * dt;
        }
    }
    command
}

/// The hold command for a refused `frame`: no speed, wheels stopped (steer angles kept),
/// grippers as they were, and as joint targets the frame's measured angles when they are
/// plausible, else those of `last`, the last command. Measured angles are plausible in a frame
/// refused only for its order (a glitched frame refused for its content can carry any angles),
/// or, before any frame was accepted since the reset (`accepted_before` false), when they are
/// finite and in range.
pub fn hold(
    frame: &SensorFrame,
    last: &CommandFrame,
    accepted_before: bool,
    arms: &[ArmState; 2],
    faults: Faults,
) -> CommandFrame {
    let angles_usable =
        !faults.contains(Faults::JOINT_OUT_OF_RANGE) && frame.arm_q.iter().flatten().all(|x| x.is_finite());
    let measured_ok = angles_usable && (!accepted_before || !faults.contains(CONTENT_FAULTS));
    let mut command = *last;
    command.sequence = frame.sequence;
    if measured_ok {
        command.arm_q_target = frame.arm_q;
    }
    command.arm_qdot = [[0.0; ARM_DOF]; 2];
    for (k, w) in command.wheels.iter_mut().enumerate() {
        if k >= 4 {
            *w = 0.0;
        }
    }
    command.status = CycleStatus {
        phases: arms.map(|s| s.phase.code()),
        policy_step: false,
        filter_outcome: HELD_OUTCOME,
        active_constraints: 0,
        pairs_in_qp: 0,
        iterations: 0,
        smallest_distance_m: f32::INFINITY,
        intervened: true,
        faults,
    };
    command
}

fn outcome_code(o: FilterOutcome) -> u8 {
    match o {
        FilterOutcome::Solved => 0,
        FilterOutcome::MaxIterations => 1,
        FilterOutcome::Infeasible => 2,
        FilterOutcome::NonFiniteInput => 3,
    }
}
