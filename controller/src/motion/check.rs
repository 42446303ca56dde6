//! Whether a straight line can be followed as the cycle follows it, checked before it starts.

use crate::motion::MotionLimits;
use crate::phase::Side;
use marc_ik::pose::Pose;
use marc_ik::{ARM_DOF, ToolFrame};

/// Points at which a candidate line is solved (each with `solve_nearest` from the previous
/// point's solution, as the cycle follows the line) to check it. One candidate is checked per
/// cycle (6 IK solves) while the arm holds.
pub const CHECK_WAYPOINTS: usize = 6;
/// Largest joint step between two checked points of a followable line, rad: a wrist that flips
/// or swings through its singularity (q6 near 0) jumps by more. Measured, task 1, 1,000
/// dynamic seeds, right placement: 0.5 rad 90 %, 0.8 92 %, 1.2 94 %, 1.6 93 % (docs/tasks.md).
pub const CHECK_MAX_STEP_RAD: f32 = 1.2;

/// Whether arm `side` at `q` can follow the straight line from its fingertips at `tip` to
/// `goal`: solved with `solve_nearest` point to point at [`CHECK_WAYPOINTS`] points, each
/// within the limits less the filter's joint margin (which would stop a turn short: a bolt let
/// go 0.3 rad tilted with joint 7 held at its margin) or no deeper into the margin than the arm
/// already is, and no joint stepping more than [`CHECK_MAX_STEP_RAD`] between two points.
pub fn followable(
    m: &MotionLimits<'_>,
    side: Side,
    q: &[f32; ARM_DOF],
    tip: &Pose<f32>,
    goal: &Pose<f32>,
) -> bool {
    marc_ik::path::nearest_line_followable(
        side.of(m.arms),
        q,
        tip,
        goal,
        ToolFrame::Fingertips,
        CHECK_WAYPOINTS,
        CHECK_MAX_STEP_RAD,
        m.joint_margin_rad,
    )
}
