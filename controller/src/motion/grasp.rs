//! The grasp line and the check that it may start: the paper's hand-over from the policy to
//! the analytic IK for the last 10 cm.

use nalgebra::Vector3;

use crate::cycle::CycleView;
use crate::motion::{IkLine, MotionLimits};
use crate::phase::Side;
use crate::task::predicates::{bar_grasp_rotation, ready_for_ik, yaw_of};
use crate::task::spec::GraspStyle;
use marc_ik::ToolFrame;
use marc_ik::pose::Pose;

/// Fingertips nearer than this to the object they approach have the policy's joint speeds
/// scaled down to at most [`APPROACH_SLOW_SPEED_RAD_S`], m (where the task slows its approach:
/// task 2, whose arm coasted on into the bolt's top as the grasp began, 3 bolts knocked over
/// in 100 dynamic seeds).
pub const APPROACH_SLOW_DISTANCE_M: f32 = 0.12;
/// Fastest joint speed of the policy's approach near its object, rad/s (task 2, 100 dynamic
/// seeds, right pick-up / placement: unslowed 97 / 97 %, 1.0 rad/s 100 / 100 %).
pub const APPROACH_SLOW_SPEED_RAD_S: f32 = 1.0;
/// Objective weight multiplier of an arm that lets go of its object and backs off it while the
/// other arm works beside it ([`crate::task::spec::ArmSpec::release_priority`]): the filter
/// changes the other arm's motion first.
pub const PRIORITY_ARM_WEIGHT: f32 = 100.0;

/// The IK line that takes the fingertips at `tip` to `point` (base frame, m) in `style`: for a
/// bolt straight along the gripper axis; for a handle bar (along object 0's x axis) turning
/// the gripper to point straight down with the fingers across the bar, of the two such yaws
/// the one nearer the gripper's own.
pub fn grasp_line(
    m: &MotionLimits<'_>,
    view: &CycleView<'_>,
    style: GraspStyle,
    tip: &Pose<f32>,
    point: [f32; 3],
) -> IkLine {
    let x_axis = tip.rotation.matrix().column(0).into_owned();
    let current_yaw = libm::atan2f(x_axis.y, x_axis.x);
    let bar = match style {
        GraspStyle::AcrossBar => view.frame.get().objects.first(),
        GraspStyle::AlongGripperAxis => None,
    };
    let Some(object) = bar else { return IkLine::to_point(tip, point, m) };
    let down = bar_grasp_rotation(yaw_of(object.rotation), current_yaw);
    let goal = Pose::from_parts(nalgebra::Translation3::from(Vector3::from(point)), down);
    IkLine::new(*tip, goal, m.ik_speed_m_s, None, m.dt)
}

/// The paper's condition for arm `side` (fingertips, palm and its grasp point in `view`): the
/// gripper within `handover_distance_m` of its grasp point and aligned within
/// `alignment_tolerance_m` (m).
pub fn ready(view: &CycleView<'_>, side: Side, handover_distance_m: f32, alignment_tolerance_m: f32) -> bool {
    let tip = side.of(&view.tips).translation.vector;
    let palm = side.of(&view.palms).translation.vector;
    ready_for_ik(
        &[palm.x, palm.y, palm.z],
        &[tip.x, tip.y, tip.z],
        side.of(&view.objects),
        handover_distance_m,
        alignment_tolerance_m,
    )
}

/// Whether arm `side` reaches `goal` within its joint limits from where it is: a line may start
/// only towards a goal the IK can reach, as training grants a grasp only then.
pub fn reachable(m: &MotionLimits<'_>, view: &CycleView<'_>, side: Side, goal: &Pose<f32>) -> bool {
    side.of(m.arms)
        .solve_nearest(goal, ToolFrame::Fingertips, side.of(&view.frame.get().arm_q))
        .is_ok_and(|sol| sol.within_limits)
}

/// Arm `side`'s policy proposal `proposal` (rad/s) slowed near its object: where its fingertips
/// are nearer than [`APPROACH_SLOW_DISTANCE_M`] to its grasp point, every joint at most
/// [`APPROACH_SLOW_SPEED_RAD_S`], the direction kept.
pub fn slow_near_object(view: &CycleView<'_>, side: Side, proposal: &mut [f32]) {
    let v = side.of(&view.tips).translation.vector;
    let near = crate::task::predicates::distance(&[v.x, v.y, v.z], side.of(&view.objects));
    if near < APPROACH_SLOW_DISTANCE_M {
        let fastest = proposal.iter().fold(0.0f32, |m, v| m.max(libm::fabsf(*v)));
        if fastest > APPROACH_SLOW_SPEED_RAD_S {
            let scale = APPROACH_SLOW_SPEED_RAD_S / fastest;
            for v in proposal.iter_mut() {
                *v *= scale;
            }
        }
    }
}
