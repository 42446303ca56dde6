//! The straight-line approach of the last 10 cm: waypoints on one branch, continuous, on the line.

mod common;

use common::{Rng, left, pose_error};
use marc_ik::{
    ARM_DOF, Branch, PathError, ToolFrame, cartesian_line,
    path::{
        CheckLimits, CheckProgress, LineCheck, interpolate_pose, nearest_line_followable, turn_angle,
        within_margin,
    },
    pose,
};
use nalgebra::Vector3;

#[test]
fn ten_centimetre_approach_stays_on_the_line_and_branch() {
    let arm = left::<f64>();
    let mut rng = Rng::new(0x9A7B_0001);
    let mut completed = 0;
    for _ in 0..500 {
        let q0: [f64; ARM_DOF] = rng.config(&arm);
        if [q0[1], q0[3], q0[5]].iter().any(|x| x.sin().abs() < 0.2) {
            continue;
        }
        let start = arm.forward(&q0, ToolFrame::Fingertips);
        // 10 cm straight along the gripper's approach axis (its z), a small rotation on the way.
        let dir = start.rotation.matrix() * Vector3::z();
        let target =
            pose::pose(start.rotation.matrix() * pose::rot_z(0.2), start.translation.vector + dir * 0.10);
        let mut wp = [[0.0; ARM_DOF]; 20];
        match cartesian_line(&arm, &q0, &target, ToolFrame::Fingertips, 0.25, &mut wp) {
            Ok(n) => {
                assert_eq!(n, 20);
                completed += 1;
                let mut prev = q0;
                for (k, q) in wp.iter().enumerate() {
                    assert!(arm.within_limits(q));
                    assert_eq!(Branch::of(q), Branch::of(&q0));
                    assert!(q.iter().zip(prev.iter()).all(|(a, b)| (a - b).abs() <= 0.25));
                    let expected = interpolate_pose(&start, &target, (k + 1) as f64 / 20.0);
                    let (dp, dr) = pose_error(&arm.forward(q, ToolFrame::Fingertips), &expected);
                    assert!(dp < 1e-9 && dr < 1e-9, "waypoint {k}: {dp} {dr}");
                    // On the straight line from start to target.
                    let p =
                        arm.forward(q, ToolFrame::Fingertips).translation.vector - start.translation.vector;
                    assert!((p - dir * p.dot(&dir)).norm() < 1e-9);
                    prev = *q;
                }
                let (dp, dr) = pose_error(&arm.forward(&wp[19], ToolFrame::Fingertips), &target);
                assert!(dp < 1e-12 && dr < 1e-12);
            }
            Err(PathError::Waypoint { .. } | PathError::Discontinuous { .. }) => {}
            Err(e) => panic!("unexpected {e}"),
        }
    }
    println!("{completed} approaches completed");
    assert!(completed > 200);
}

#[test]
fn path_errors_are_reported() {
    let arm = left::<f64>();
    let q0 = [0.1, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0];
    let start = arm.forward(&q0, ToolFrame::Flange);
    let mut empty: [[f64; ARM_DOF]; 0] = [];
    assert_eq!(
        cartesian_line(&arm, &q0, &start, ToolFrame::Flange, 0.1, &mut empty),
        Err(PathError::EmptyBuffer)
    );
    let far = pose::pose(*start.rotation.matrix(), start.translation.vector + Vector3::new(5.0, 0.0, 0.0));
    let mut wp = [[0.0; ARM_DOF]; 10];
    assert!(matches!(
        cartesian_line(&arm, &q0, &far, ToolFrame::Flange, 0.1, &mut wp),
        Err(PathError::Waypoint { cause: marc_ik::IkError::Unreachable, .. })
    ));
    let mut nan_q = q0;
    nan_q[2] = f64::NAN;
    assert_eq!(
        cartesian_line(&arm, &nan_q, &start, ToolFrame::Flange, 0.1, &mut wp),
        Err(PathError::NonFiniteInput)
    );
    // A half turn of the wrist in one waypoint is a jump.
    let turned = pose::pose(start.rotation.matrix() * pose::rot_z(3.0), start.translation.vector);
    let mut one = [[0.0; ARM_DOF]; 1];
    assert!(matches!(
        cartesian_line(&arm, &q0, &turned, ToolFrame::Flange, 0.1, &mut one),
        Err(PathError::Discontinuous { index: 0 } | PathError::Waypoint { index: 0, .. })
    ));
}

#[test]
fn turn_angle_is_accurate_near_no_turn_and_half_a_turn() {
    let identity = pose::Pose::<f32>::identity();
    let k = Vector3::new(0.3f32, -0.5, 0.8).normalize();
    // (Below about 1e-4 rad in f32, 1,000 ulps of the skew part, a turn reads as none.)
    for angle in [1e-3f32, 0.01, 1.0, 3.0, core::f32::consts::PI - 1e-3] {
        let b = pose::pose(pose::rot_axis(&k, angle), Vector3::zeros());
        assert!((turn_angle(&identity, &b) - angle).abs() < 1e-5 * angle.max(1.0), "{angle}");
        // Either way round (the same angle to rounding, not to the bit).
        assert!((turn_angle(&b, &identity) - angle).abs() < 1e-5 * angle.max(1.0), "{angle}");
    }
}

#[test]
fn nearest_line_followable_refuses_jumps_and_going_deeper_into_the_margin() {
    let arm = left::<f64>();
    let tip = ToolFrame::Fingertips;
    let mut rng = Rng::new(0x9A7B_0002);
    let (mut lines, mut followed) = (0, 0);
    for _ in 0..300 {
        let q0: [f64; ARM_DOF] = rng.config(&arm);
        if [q0[1], q0[3], q0[5]].iter().any(|x| x.sin().abs() < 0.2) {
            continue;
        }
        let start = arm.forward(&q0, tip);
        // Standing still is always followable (the solutions are `q0` but for rounding).
        assert!(nearest_line_followable(&arm, &q0, &start, &start, tip, 6, 1e-9, 0.0));
        // 5 cm along the approach axis, turning 0.2 rad on the way.
        let dir = start.rotation.matrix() * Vector3::z();
        let target =
            pose::pose(start.rotation.matrix() * pose::rot_z(0.2), start.translation.vector + dir * 0.05);
        lines += 1;
        if nearest_line_followable(&arm, &q0, &start, &target, tip, 6, 1.2, 0.0) {
            followed += 1;
            // Some joint moves between two points: a bound of zero refuses the line.
            assert!(!nearest_line_followable(&arm, &q0, &start, &target, tip, 6, 0.0, 0.0));
        }
    }
    println!("{followed} of {lines} lines followable");
    assert!(followed > lines / 2, "{followed} of {lines}");

    // Joint 1 0.05 rad inside its upper limit, a margin of 0.1 rad: turning it further
    // out is refused, turning it back in is not; without a margin both are followable.
    let mut q0 = [0.0, 0.8, 0.3, -1.2, 0.2, 0.9, 0.1];
    q0[0] = arm.upper_limits()[0] - 0.05;
    assert!(within_margin(&arm, &q0, &q0, 0.1), "no deeper than where it is");
    let start = arm.forward(&q0, tip);
    for (delta, allowed) in [(0.03, false), (-0.03, true)] {
        let mut q1 = q0;
        q1[0] += delta;
        let goal = arm.forward(&q1, tip);
        assert_eq!(nearest_line_followable(&arm, &q0, &start, &goal, tip, 6, 1.2, 0.1), allowed, "{delta}");
        assert!(nearest_line_followable(&arm, &q0, &start, &goal, tip, 6, 1.2, 0.0), "{delta}");
        assert_eq!(within_margin(&arm, &q0, &q1, 0.1), allowed, "{delta}");
    }
}

#[test]
fn a_line_check_split_over_cycles_gives_the_one_shot_answer() {
    let arm = left::<f32>();
    let tip = ToolFrame::Fingertips;
    let limits = CheckLimits { frame: tip, max_step: 1.2f32, joint_margin: 0.05 };
    let mut rng = Rng::new(0x9A7B_0003);
    let (mut passed, mut refused) = (0, 0);
    for _ in 0..200 {
        let q0: [f32; ARM_DOF] = rng.config(&arm);
        let start = arm.forward(&q0, tip);
        let dir = start.rotation.matrix() * Vector3::z();
        let target =
            pose::pose(start.rotation.matrix() * pose::rot_z(0.4), start.translation.vector + dir * 0.08);
        let one_shot = nearest_line_followable(&arm, &q0, &start, &target, tip, 6, 1.2, 0.05);
        for per_cycle in [1u8, 2, 3, 6] {
            let mut check = LineCheck::new(&q0, &start, &target, 6);
            let mut cycles = 0;
            let progress = loop {
                cycles += 1;
                let p = check.advance(&arm, &limits, per_cycle);
                if p != CheckProgress::Pending || cycles > 10 {
                    break p;
                }
            };
            assert_eq!(progress == CheckProgress::Followable, one_shot, "{per_cycle} a cycle");
            if one_shot {
                // Six points, `per_cycle` a cycle.
                assert_eq!(cycles, 6usize.div_ceil(usize::from(per_cycle)), "{per_cycle} a cycle");
            }
            // A check that is over stays over, and solves nothing more.
            assert_eq!(check.advance(&arm, &limits, per_cycle), progress);
            assert_eq!(check.goal(), &target);
        }
        if one_shot { passed += 1 } else { refused += 1 }
    }
    // Both answers occur, so the comparison means something.
    assert!(passed > 20 && refused > 20, "{passed} followable, {refused} not");
}
