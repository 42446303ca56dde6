//! Whether a straight line can be followed as the cycle follows it, checked before it starts,
//! a few IK solves a cycle while the arm holds.

use crate::motion::MotionLimits;
use crate::phase::Side;
use marc_ik::path::{CheckLimits, CheckProgress, LineCheck};
use marc_ik::pose::Pose;
use marc_ik::{ARM_DOF, ToolFrame};

/// Points at which a candidate line is solved (each with `solve_nearest` from the previous
/// point's solution, as the cycle follows the line) to check it.
pub const CHECK_WAYPOINTS: u8 = 6;
/// Points of a check solved in one cycle: a candidate takes six cycles, the arm holding
/// meanwhile. All six in one cycle made the worst cycles of tasks 1 and 3 (350k-500k Thumb-2
/// instructions at opt-level "s"); two a cycle still 366k (controller/firmware/README.md,
/// "Cycle budget").
pub const CHECK_SOLVES_PER_CYCLE: u8 = 1;
/// Largest joint step between two checked points of a followable line, rad: a wrist that flips
/// or swings through its singularity (q6 near 0) jumps by more. Measured, task 1, 1,000
/// dynamic seeds, right placement: 0.5 rad 90 %, 0.8 92 %, 1.2 94 %, 1.6 93 % (docs/tasks.md).
pub const CHECK_MAX_STEP_RAD: f32 = 1.2;

/// The check of the straight line of arm `side`'s fingertips from `tip` to `goal`, the arm at
/// `q`: [`CHECK_WAYPOINTS`] points, each within the limits less the filter's joint margin
/// (which would stop a turn short: a bolt let go 0.3 rad tilted with joint 7 held at its
/// margin) or no deeper into the margin than the arm already is, and no joint stepping more
/// than [`CHECK_MAX_STEP_RAD`] between two points.
pub fn start(q: &[f32; ARM_DOF], tip: &Pose<f32>, goal: &Pose<f32>) -> LineCheck<f32> {
    LineCheck::new(q, tip, goal, CHECK_WAYPOINTS)
}

/// This cycle's [`CHECK_SOLVES_PER_CYCLE`] points of `check` for arm `side`.
pub fn advance(m: &MotionLimits<'_>, side: Side, check: &mut LineCheck<f32>) -> CheckProgress {
    let limits = CheckLimits {
        frame: ToolFrame::Fingertips,
        max_step: CHECK_MAX_STEP_RAD,
        joint_margin: m.joint_margin_rad,
    };
    check.advance(side.of(m.arms), &limits, CHECK_SOLVES_PER_CYCLE)
}
