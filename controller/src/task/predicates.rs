//! When reinforcement learning hands over to the analytic IK (paper section 3): the gripper is
//! close to the object and aligned with it. Shared by the harness (which grants the grasp at
//! once during training) and the controller (which then runs the IK phase).

/// Distance between two points, m.
pub fn distance(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    marc_ik::real::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
}

/// The gripper's fingertip centre is within `handover_distance` (m; the paper's 0.10) of the
/// object centre.
pub fn within_reach(fingertips: &[f32; 3], object: &[f32; 3], handover_distance: f32) -> bool {
    distance(fingertips, object) < handover_distance
}

/// Object centre, fingertip centre and palm centre are collinear within `tolerance` (m): the
/// object's distance from the palm→fingertip line is below it, and the object lies ahead of
/// the palm (a gripper that points away from the object is not aligned, however collinear).
/// A degenerate gripper (palm and fingertips less than 1 mm apart) is never aligned.
pub fn aligned(palm: &[f32; 3], fingertips: &[f32; 3], object: &[f32; 3], tolerance: f32) -> bool {
    let axis = [fingertips[0] - palm[0], fingertips[1] - palm[1], fingertips[2] - palm[2]];
    let length = marc_ik::real::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    if !(length > 1e-3) {
        return false;
    }
    let u = [axis[0] / length, axis[1] / length, axis[2] / length];
    let v = [object[0] - palm[0], object[1] - palm[1], object[2] - palm[2]];
    let along = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    if !(along > 0.0) {
        return false;
    }
    let off = [v[0] - along * u[0], v[1] - along * u[1], v[2] - along * u[2]];
    let off_distance = marc_ik::real::sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2]);
    off_distance < tolerance
}

/// The paper's hand-over condition: within reach and aligned.
pub fn ready_for_ik(
    palm: &[f32; 3],
    fingertips: &[f32; 3],
    object: &[f32; 3],
    handover_distance: f32,
    tolerance: f32,
) -> bool {
    within_reach(fingertips, object, handover_distance) && aligned(palm, fingertips, object, tolerance)
}

/// The gripper rotation (base frame) that grasps a bar running along `bar_yaw` (rad, about the
/// base's z axis; a handle bar of the plate or the box): pointing straight down with the
/// fingers across the bar. Of the two such yaws (`bar_yaw` and `bar_yaw + π`) the one nearer
/// `current_yaw` (the gripper's own, rad) is taken, so the wrist turns the short way.
pub fn bar_grasp_rotation(bar_yaw: f32, current_yaw: f32) -> nalgebra::Rotation3<f32> {
    let flipped = bar_yaw + core::f32::consts::PI;
    let off = |a: f32| libm::fabsf(libm::remainderf(a - current_yaw, core::f32::consts::TAU));
    let yaw = if off(bar_yaw) <= off(flipped) { bar_yaw } else { flipped };
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), yaw)
        * nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), core::f32::consts::PI)
}

/// The yaw (rotation of the x axis about z, rad) of the unit quaternion `(w, x, y, z)`.
pub fn yaw_of([w, x, y, z]: [f32; 4]) -> f32 {
    libm::atan2f(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
}

/// Task 3: how far from the bolt's centre each gripper holds it, along the bolt's axis, m. The
/// left gripper holds one half and the right the other, so the two grippers' fingers (4 cm
/// long) do not meet at the hand-over.
pub const HANDOVER_GRASP_OFFSET_M: f32 = 0.025;

/// The point on the bolt's axis [`HANDOVER_GRASP_OFFSET_M`] from its `centre` towards `toward`
/// (same frame, m); `rotation` is the bolt's unit quaternion `(w, x, y, z)`, its axis the z
/// axis. A `toward` on the bolt's mid-plane gives the end along +z.
pub fn bolt_half_point(centre: [f32; 3], rotation: [f32; 4], toward: [f32; 3]) -> [f32; 3] {
    bolt_axis_point(centre, rotation, toward, HANDOVER_GRASP_OFFSET_M)
}

/// Task 3: how far from the bolt's centre the right gripper takes it in the controller, m: 5 mm
/// nearer the end than [`HANDOVER_GRASP_OFFSET_M`], away from the left fingers, which opened
/// against the right ones as the hand-over ended. Measured with the filter's torso rule, 1,000
/// dynamic seeds: self-collisions 0.01 per episode at 25 mm, 0.00 at 30 mm (placement 99 / 98 %
/// at both; on the first 100 seeds 100 / 100 % at 25 mm, 97 / 97 % at 30 mm); at 35 mm
/// receipts fell from 98 to 92 % (without that rule).
pub const RECEIVE_GRASP_OFFSET_M: f32 = 0.030;

/// The z axis of the unit quaternion `(w, x, y, z)`: the third column of its rotation matrix
/// (a bolt's axis).
pub fn axis_of([w, x, y, z]: [f32; 4]) -> [f32; 3] {
    [2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)]
}

/// The point on the bolt's axis `offset` (m) from its `centre` towards `toward` (same frame);
/// `rotation` is the bolt's unit quaternion `(w, x, y, z)`, its axis the z axis. A `toward` on
/// the bolt's mid-plane gives the point along +z.
pub fn bolt_axis_point(centre: [f32; 3], rotation: [f32; 4], toward: [f32; 3], offset: f32) -> [f32; 3] {
    let [ax, ay, az] = axis_of(rotation);
    let ([cx, cy, cz], [tx, ty, tz]) = (centre, toward);
    let along = ax * (tx - cx) + ay * (ty - cy) + az * (tz - cz);
    let s = if along < 0.0 { -offset } else { offset };
    [cx + s * ax, cy + s * ay, cz + s * az]
}
