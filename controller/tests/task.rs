//! The task definitions shared with the harness: the hand-over predicates, the observation
//! layout and the rotation encoding.

use marc_controller::task::observation::{
    LastActions, ObservationInputs, PoseObs, build_observation, canonical, index, quaternion_of,
};
use marc_controller::task::predicates::{
    HANDOVER_GRASP_OFFSET_M, aligned, bar_grasp_rotation, bolt_half_point, distance, ready_for_ik,
    within_reach, yaw_of,
};
use marc_controller::task::{AgentRole, OBS_DIM, TaskId};
use nalgebra::{Matrix3, Rotation3, Vector3};

mod support {
    #[path = "../../../tests/support/seeded_rng.rs"]
    pub mod seeded_rng;
}
use support::seeded_rng::Rng;

const PALM: [f32; 3] = [0.0, 0.0, 1.0];
const TIP: [f32; 3] = [0.0, 0.0, 0.9]; // gripper pointing down, fingertips 10 cm below the palm

#[test]
fn reach_is_the_fingertip_distance_below_the_threshold() {
    assert!(within_reach(&TIP, &[0.0, 0.0, 0.81], 0.10));
    assert!(!within_reach(&TIP, &[0.0, 0.0, 0.79], 0.10), "0.11 m is not within 0.10 m");
    assert!(!within_reach(&TIP, &[0.2, 0.0, 0.9], 0.10));
    assert!((distance(&[1.0, 2.0, 2.0], &[0.0, 0.0, 0.0]) - 3.0).abs() < 1e-6);
}

#[test]
fn alignment_is_collinearity_ahead_of_the_palm() {
    // On the axis, ahead: aligned; off the axis by less / more than the tolerance.
    assert!(aligned(&PALM, &TIP, &[0.0, 0.0, 0.85], 0.02));
    assert!(aligned(&PALM, &TIP, &[0.019, 0.0, 0.85], 0.02));
    assert!(!aligned(&PALM, &TIP, &[0.021, 0.0, 0.85], 0.02));
    // Between palm and fingertips still counts (the object is inside the open gripper).
    assert!(aligned(&PALM, &TIP, &[0.0, 0.0, 0.95], 0.02));
    // Behind the palm: collinear but the gripper points away.
    assert!(!aligned(&PALM, &TIP, &[0.0, 0.0, 1.05], 0.02));
    // A degenerate gripper is never aligned; NaN is never aligned.
    assert!(!aligned(&TIP, &TIP, &[0.0, 0.0, 0.85], 0.02));
    assert!(!aligned(&PALM, &TIP, &[f32::NAN, 0.0, 0.85], 0.02));
    assert!(!within_reach(&TIP, &[f32::NAN, 0.0, 0.85], 0.10));
}

#[test]
fn ready_for_ik_needs_both() {
    assert!(ready_for_ik(&PALM, &TIP, &[0.0, 0.0, 0.85], 0.10, 0.02));
    assert!(!ready_for_ik(&PALM, &TIP, &[0.0, 0.0, 0.75], 0.10, 0.02), "aligned but too far");
    assert!(!ready_for_ik(&PALM, &TIP, &[0.05, 0.0, 0.88], 0.10, 0.02), "near but off the axis");
}

#[test]
fn quaternions_round_trip_with_a_positive_w() {
    let mut rng = Rng::new(77);
    for _ in 0..10_000 {
        let axis = Vector3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        if axis.norm() < 1e-3 {
            continue;
        }
        let angle = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
        let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
        let m: Matrix3<f32> = r.matrix().map(|x| x as f32);
        let [w, x, y, z] = quaternion_of(&m);
        assert!(w >= 0.0);
        assert!(((w * w + x * x + y * y + z * z) - 1.0).abs() < 1e-5);
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let back = q.to_rotation_matrix();
        assert!((back.matrix() - m).abs().max() < 1e-5, "{m} vs {}", back.matrix());
    }
    assert_eq!(canonical([-0.5, 0.5, -0.5, 0.5]), [0.5, -0.5, 0.5, -0.5]);
}

#[test]
fn observation_slots_hold_what_the_table_says() {
    let inputs = ObservationInputs {
        arm_q: [[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0, -7.0]],
        wheels: [10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0],
        grippers: [
            PoseObs { position: [0.1, 0.2, 0.3], rotation: [-1.0, 0.0, 0.0, 0.0] },
            PoseObs { position: [0.4, 0.5, 0.6], rotation: [0.0, 1.0, 0.0, 0.0] },
        ],
        objects: [
            PoseObs { position: [0.7, 0.8, 0.9], rotation: [0.5, 0.5, 0.5, 0.5] },
            PoseObs { position: [1.1, 1.2, 1.3], rotation: [1.0, 0.0, 0.0, 0.0] },
        ],
        targets: [[2.1, 2.2, 2.3], [3.1, 3.2, 3.3]],
        actions: LastActions { left: [0.01; 7], right: [0.02; 7], wheels: [0.03; 8] },
        holding: [true, false],
    };
    let left = build_observation(AgentRole::LeftArm, &inputs);
    let right = build_observation(AgentRole::RightArm, &inputs);
    let wheels = build_observation(AgentRole::Wheels, &inputs);
    assert_eq!(&left[index::OWN_STATE..index::OWN_STATE + 8], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 0.0]);
    assert_eq!(&right[index::OWN_STATE..index::OWN_STATE + 7], &inputs.arm_q[1]);
    assert_eq!(&wheels[index::OWN_STATE..index::OWN_STATE + 8], &inputs.wheels);
    // Everything but the own state is the same for every agent.
    for k in 8..OBS_DIM {
        assert_eq!(left[k].to_bits(), right[k].to_bits(), "entry {k}");
        assert_eq!(left[k].to_bits(), wheels[k].to_bits(), "entry {k}");
    }
    assert_eq!(&left[index::LEFT_ACTION..index::LEFT_ACTION + 7], &[0.01; 7]);
    assert_eq!(&left[index::RIGHT_ACTION..index::RIGHT_ACTION + 7], &[0.02; 7]);
    assert_eq!(&left[index::WHEEL_ACTION..index::WHEEL_ACTION + 8], &[0.03; 8]);
    assert_eq!(&left[index::LEFT_TIP..index::LEFT_TIP + 3], &[0.1, 0.2, 0.3]);
    // The quaternion with w < 0 is flipped to the same rotation with w > 0.
    assert_eq!(&left[index::LEFT_ROTATION..index::LEFT_ROTATION + 4], &[1.0, -0.0, -0.0, -0.0]);
    assert_eq!(&left[index::RIGHT_TIP..index::RIGHT_TIP + 3], &[0.4, 0.5, 0.6]);
    assert_eq!(&left[index::RIGHT_ROTATION..index::RIGHT_ROTATION + 4], &[0.0, 1.0, 0.0, 0.0]);
    assert_eq!(&left[index::OBJECT0..index::OBJECT0 + 3], &[0.7, 0.8, 0.9]);
    assert_eq!(&left[index::OBJECT0_ROTATION..index::OBJECT0_ROTATION + 4], &[0.5; 4]);
    assert_eq!(&left[index::OBJECT1..index::OBJECT1 + 3], &[1.1, 1.2, 1.3]);
    assert_eq!(&left[index::TARGET0..index::TARGET0 + 3], &[2.1, 2.2, 2.3]);
    assert_eq!(&left[index::TARGET1..index::TARGET1 + 3], &[3.1, 3.2, 3.3]);
    assert_eq!((left[index::LEFT_HOLDS], left[index::RIGHT_HOLDS]), (1.0, 0.0));
    assert_eq!(&left[index::RESERVED..], &[0.0, 0.0]);
    // The slots tile the vector without overlap.
    let slots = [
        (index::OWN_STATE, 8),
        (index::LEFT_ACTION, 7),
        (index::RIGHT_ACTION, 7),
        (index::WHEEL_ACTION, 8),
        (index::LEFT_TIP, 3),
        (index::LEFT_ROTATION, 4),
        (index::RIGHT_TIP, 3),
        (index::RIGHT_ROTATION, 4),
        (index::OBJECT0, 3),
        (index::OBJECT0_ROTATION, 4),
        (index::OBJECT1, 3),
        (index::TARGET0, 3),
        (index::TARGET1, 3),
        (index::LEFT_HOLDS, 1),
        (index::RIGHT_HOLDS, 1),
        (index::RESERVED, 2),
    ];
    let mut next = 0;
    for (start, len) in slots {
        assert_eq!(start, next, "slot at {start}");
        next = start + len;
    }
    assert_eq!(next, OBS_DIM);
}

#[test]
fn task_definitions() {
    for task in TaskId::ALL {
        assert_eq!(TaskId::from_name(task.name()), Some(task));
        let agents = task.agents();
        assert!(agents.contains(&AgentRole::LeftArm) && agents.contains(&AgentRole::RightArm));
    }
    assert_eq!(TaskId::BoxTransport.agents(), &[AgentRole::Wheels, AgentRole::LeftArm, AgentRole::RightArm]);
    assert_eq!(TaskId::ALL.map(|t| t.episode_steps()), [20, 30, 25, 50], "paper section 4 episode lengths");
    assert_eq!(TaskId::from_name("nope"), None);
}

#[test]
fn bolt_half_points_lie_on_the_axis_towards_the_given_side() {
    let centre = [0.5, -0.1, 0.4];
    // Upright bolt: the upper half for a point above, the lower for one below.
    let up = bolt_half_point(centre, [1.0, 0.0, 0.0, 0.0], [0.5, -0.1, 2.0]);
    assert_eq!(up, [0.5, -0.1, 0.4 + HANDOVER_GRASP_OFFSET_M]);
    let down = bolt_half_point(centre, [1.0, 0.0, 0.0, 0.0], [0.9, 0.3, 0.0]);
    assert_eq!(down, [0.5, -0.1, 0.4 - HANDOVER_GRASP_OFFSET_M]);
    // A bolt lying along +y (turned 90° about x): its axis is -y... or +y; the point follows
    // `toward`, whatever the sign of the axis.
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let lying = [h, h, 0.0, 0.0];
    for (toward_y, sign) in [(1.0f32, 1.0f32), (-1.0, -1.0)] {
        let p = bolt_half_point(centre, lying, [0.5, toward_y, 0.4]);
        assert!((p[0] - 0.5).abs() < 1e-6 && (p[2] - 0.4).abs() < 1e-6, "{p:?}");
        assert!((p[1] - (-0.1 + sign * HANDOVER_GRASP_OFFSET_M)).abs() < 1e-6, "{p:?}");
    }
}

#[test]
fn bar_grasps_point_down_across_the_bar_and_turn_the_short_way() {
    for bar in [-2.5f32, -0.3, 0.0, 0.8, 3.0] {
        for current in [-3.0f32, -1.0, 0.0, 1.5, 3.1] {
            let r = bar_grasp_rotation(bar, current);
            // Gripper axis (z) straight down.
            assert!((r.matrix()[(2, 2)] + 1.0).abs() < 1e-5);
            // Its x axis along the bar, either way; the one within 90° of the current yaw.
            let yaw = r.matrix()[(1, 0)].atan2(r.matrix()[(0, 0)]);
            let off_bar = (yaw - bar).sin().abs();
            assert!(off_bar < 1e-4, "bar {bar} yaw {yaw}");
            assert!((yaw - current).cos() >= -1e-4, "bar {bar} current {current} yaw {yaw}");
        }
    }
    let q = marc_controller::task::observation::quaternion_of(
        &Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7).into_inner(),
    );
    assert!((yaw_of(q) - 0.7).abs() < 1e-6);
}

/// A random rotation from `rng` (axis-angle, f32).
fn random_rotation(rng: &mut Rng) -> Rotation3<f32> {
    let axis = Vector3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
    let angle = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
    let axis = nalgebra::Unit::new_normalize(axis.map(|v| v as f32));
    Rotation3::from_axis_angle(&axis, angle as f32)
}

#[test]
fn receive_rotation_rolls_the_fingers_across_the_bolt_about_the_gripper_axis() {
    use marc_controller::task::bolt_handover::receive_rotation;
    let mut rng = Rng::new(31);
    let mut rolled = 0;
    for _ in 0..500 {
        let gripper = random_rotation(&mut rng);
        let bolt = random_rotation(&mut rng);
        let r = receive_rotation(gripper.matrix(), quaternion_of(bolt.matrix()));
        // A rotation, with the gripper axis kept.
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-4, "{r}");
        assert!((r.determinant() - 1.0).abs() < 1e-4);
        let z = gripper.matrix().column(2).into_owned();
        assert!((r.column(2) - z).norm() < 1e-5);
        let b = bolt.matrix().column(2).into_owned();
        let across = (b - z * b.dot(&z)).norm();
        if across > 0.1 {
            // The fingers open along y: across the bolt, and the roll the short way (≤ 90°).
            assert!(r.column(1).dot(&b).abs() < 1e-4, "{r} {b}");
            let cos = r.column(0).dot(&gripper.matrix().column(0));
            assert!(cos >= -1e-5, "rolled more than 90°: cos {cos}");
            rolled += 1;
        } else {
            assert!((r - gripper.matrix()).norm() < 1e-6, "a bolt along the axis needs no roll");
        }
    }
    assert!(rolled > 400, "{rolled}");
}
