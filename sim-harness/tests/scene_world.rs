//! Scenes load and are sane; the kinematic world starts clear of contacts, detects contacts
//! that are there and moves as commanded.

use std::sync::Arc;

use marc_controller::task::TaskId;
use marc_sim::robot::load_shipped as load_robot;
use marc_sim::scene::{SceneSpec, load_shipped, shipped_scene_dir};
use marc_sim::world::{Command, Fidelity, RobotGeometry, World};

fn world(task: TaskId) -> World {
    let robot = load_robot().expect("robot");
    let geometry = Arc::new(RobotGeometry::from_description(&robot).expect("geometry"));
    let scene = Arc::new(load_shipped(task).expect("scene"));
    World::new(scene, geometry, Fidelity::Kinematic)
}

#[test]
fn every_shipped_scene_loads() {
    for task in TaskId::ALL {
        let s = load_shipped(task).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.task, task);
        assert!(!s.objects.is_empty() && !s.targets.is_empty());
    }
}

#[test]
fn start_is_clear_of_contacts_for_every_seed() {
    for task in TaskId::ALL {
        let mut w = world(task);
        for seed in 0..50 {
            w.reset(seed);
            let c = w.contacts();
            assert_eq!(c.self_pairs, 0, "{task} seed {seed}: {c:?}");
            assert_eq!(c.arm_object, [false, false], "{task} seed {seed}: {c:?}");
            assert!(!c.base_object, "{task} seed {seed}: {c:?}");
        }
    }
}

#[test]
fn objects_start_inside_their_areas() {
    for task in TaskId::ALL {
        let mut w = world(task);
        let scene = w.scene().clone();
        for seed in 0..200 {
            w.reset(seed);
            for (o, spec) in w.objects().iter().zip(&scene.objects) {
                let p = o.pose.translation.vector;
                for k in 0..2 {
                    let off = (p[k] - spec.area_center[k]).abs();
                    assert!(off <= 0.5 * spec.area_size[k] + 1e-12, "{task} {}: {p:?}", spec.name);
                }
                assert_eq!(p.z, spec.area_center[2]);
                let yaw = o.pose.rotation.matrix()[(1, 0)].atan2(o.pose.rotation.matrix()[(0, 0)]);
                assert!(yaw >= spec.yaw_range[0] - 1e-9 && yaw <= spec.yaw_range[1] + 1e-9);
            }
        }
    }
}

/// Task 1 with the paper's randomisation (a scene variant, not the shipped scene).
fn shared_bolt_area() -> SceneSpec {
    SceneSpec::from_file(shipped_scene_dir().join("variants").join("bolt-pick-place-shared-area.toml"))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn geometry() -> Arc<RobotGeometry> {
    Arc::new(RobotGeometry::from_description(&load_robot().expect("robot")).expect("geometry"))
}

/// The paper's randomisation: task 4's box at any yaw (folded to the half turn that names its
/// handles by side), task 1's two bolts anywhere in the one shared area (the variant scene),
/// named by side, never overlapping, and often close together.
#[test]
fn the_shared_bolt_area_and_the_box_at_any_yaw_are_drawn_as_the_scenes_say() {
    use std::f64::consts::FRAC_PI_2;
    let yaw_of = |w: &World, i: usize| {
        let m = w.objects()[i].pose.rotation.matrix();
        m[(1, 0)].atan2(m[(0, 0)])
    };
    let mut w = world(TaskId::BoxTransport);
    let (mut lowest, mut highest) = (f64::MAX, f64::MIN);
    for seed in 0..2000 {
        w.reset(seed);
        let yaw = yaw_of(&w, 0);
        assert!((-FRAC_PI_2 - 1e-12..FRAC_PI_2).contains(&yaw), "seed {seed}: {yaw}");
        lowest = lowest.min(yaw);
        highest = highest.max(yaw);
        // The left handle's tag (slot 0, +y in the box's frame) is on the robot's left of the
        // right one's.
        let [left, right] = [0, 1].map(|slot| w.target_position(slot).expect("tag"));
        assert!(left.y >= right.y, "seed {seed}: {left:?} {right:?}");
    }
    assert!(lowest < -1.5 && highest > 1.5, "{lowest} {highest}");

    let mut w = World::new(Arc::new(shared_bolt_area()), geometry(), Fidelity::Kinematic);
    let pair = w.scene().identical_pair.expect("task 1's bolts are an identical pair");
    let (mut left_on_right_half, mut close, mut right_on_left_half) = (0, 0, 0);
    for seed in 0..2000 {
        w.reset(seed);
        let [a, b] = pair.objects.map(|i| w.objects()[i].pose.translation.vector);
        assert!(a.y >= b.y, "seed {seed}: the left arm's bolt is the one further left");
        assert!((a - b).xy().norm() >= pair.min_separation_m, "seed {seed}: {a:?} {b:?}");
        left_on_right_half += usize::from(a.y < 0.0);
        right_on_left_half += usize::from(b.y > 0.0);
        close += usize::from(a.y - b.y < 0.05);
    }
    // Both bolts on one half happens about a quarter of the time for each half; side by side
    // within 5 cm of y about a quarter of the time.
    assert!(left_on_right_half > 300 && right_on_left_half > 300, "{left_on_right_half} {right_on_left_half}");
    assert!(close > 300, "{close}");
}

#[test]
fn arm_driven_into_the_other_arm_is_a_self_collision() {
    let mut w = world(TaskId::BoltPickPlace);
    w.reset(0);
    // Swing the left shoulder towards the right arm (joint 1 towards -y, arm stretched out
    // sideways) until the arms meet.
    let mut q = w.robot().arm_q;
    q[0] = [-1.2, 1.2, 0.0, -0.3, 0.0, 0.0, 0.0];
    q[1] = [1.2, 1.2, 0.0, -0.3, 0.0, 0.0, 0.0];
    w.set_command(Command {
        arm_q_target: q,
        arm_qdot_feedforward: [[0.0; 7]; 2],
        gripper_closed: [false; 2],
        wheels: [0.0; 8],
    });
    w.advance(3.0);
    assert_eq!(w.robot().arm_q, q);
    let c = w.contacts();
    assert!(c.self_collision(), "{c:?}");
}

#[test]
fn gripper_pushed_into_the_table_is_an_object_collision() {
    let mut w = world(TaskId::BoltPickPlace);
    w.reset(0);
    let mut q = w.robot().arm_q;
    // The left fingertips 2 cm below the table top (z 0.35), gripper pointing down.
    let down = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI);
    let goal = marc_ik::Pose::from_parts(nalgebra::Translation3::new(0.70, 0.12, 0.33), down);
    let sol = w.geometry().arms()[0].solve_nearest(&goal, marc_ik::ToolFrame::Fingertips, &q[0]).expect("ik");
    q[0] = sol.q;
    w.set_command(Command {
        arm_q_target: q,
        arm_qdot_feedforward: [[0.0; 7]; 2],
        gripper_closed: [false; 2],
        wheels: [0.0; 8],
    });
    w.advance(3.0);
    let tip = w.tools().fingertips[0].translation.vector;
    assert!(tip.z < 0.35, "tip {tip:?}");
    let c = w.contacts();
    assert!(c.arm_object[0], "{c:?}");
    assert!(!c.arm_object[1], "{c:?}");
}

#[test]
fn joints_move_at_most_at_their_speed_limits() {
    let mut w = world(TaskId::BoltPickPlace);
    w.reset(0);
    let start = w.robot().arm_q;
    let mut q = start;
    for qj in q[0].iter_mut() {
        *qj += 1.0;
    }
    w.set_command(Command {
        arm_q_target: q,
        arm_qdot_feedforward: [[0.0; 7]; 2],
        gripper_closed: [false; 2],
        wheels: [0.0; 8],
    });
    w.advance(0.1);
    let limits = *w.geometry().arms()[0].speed_limits();
    for j in 0..7 {
        let moved = w.robot().arm_q[0][j] - start[0][j];
        assert!((moved - (limits[j] * 0.1).min(1.0)).abs() < 1e-9, "joint {j}: {moved}");
    }
}

#[test]
fn malformed_scene_files_are_refused_with_the_place() {
    let good = std::fs::read_to_string(marc_sim::scene::shipped_scene_path(TaskId::BoltPickPlace)).unwrap();
    let cases = [
        (good.replace("radius = 0.008", "radius = -0.008"), "objects[0] \"left bolt\": parts[0].radius"),
        (good.replace("role = \"table\"", "role = \"chair\""), "fixed[1] \"bolt table\": role"),
        (good.replace("task = \"bolt-pick-place\"", "task = \"juggling\""), "unknown task"),
        (good.replace("slot = 1\nmass", "slot = 0\nmass"), "slot 0 is already used"),
        (good.replace("mass = 0.1", "mass = 0.1\ncolour = \"red\""), "unknown field"),
        (
            good.replace("size = [0.32, 0.60, 0.35]", "size = [0.32, 0.0, 0.35]"),
            "fixed[1] \"bolt table\": size",
        ),
        (good.replace("[robot]", "[robot"), "line"),
        (good.replace("{ shape = \"cylinder\"", "{ shape = \"cone\""), "unknown shape \"cone\""),
    ];
    for (text, expected) in cases {
        let err = SceneSpec::from_toml(&text, "broken.toml").expect_err(expected).to_string();
        assert!(err.contains(expected), "{err:?} should mention {expected:?}");
        assert!(err.contains("broken.toml"), "{err}");
    }
    let box_scene =
        std::fs::read_to_string(marc_sim::scene::shipped_scene_path(TaskId::BoxTransport)).unwrap();
    let err =
        SceneSpec::from_toml(&box_scene.replace("on_object = \"box\"", "on_object = \"crate\""), "b.toml")
            .expect_err("unknown object");
    assert!(err.to_string().contains("no object is called \"crate\""), "{err}");
    // A box whose handles are not half a turn apart cannot be half-turn symmetric.
    let lopsided = box_scene.replacen("at = [0.0, 0.236, 0.22] }", "at = [0.0, 0.25, 0.22] }", 1);
    assert_ne!(lopsided, box_scene);
    let err = SceneSpec::from_toml(&lopsided, "b.toml").expect_err("lopsided box").to_string();
    assert!(err.contains("objects[0] \"box\": half_turn_symmetric") && err.contains("parts[1]"), "{err}");
    // Targets on it that half a turn does not swap.
    let tags = box_scene.replacen("position = [0.0, -0.236, 0.22]", "position = [0.05, -0.236, 0.22]", 1);
    assert_ne!(tags, box_scene);
    let err = SceneSpec::from_toml(&tags, "b.toml").expect_err("tags not swapped").to_string();
    assert!(err.contains("half_turn_symmetric") && err.contains("targets"), "{err}");
    // An identical pair that is not identical, or does not share its area, or asks for more
    // separation than the area allows.
    let good = std::fs::read_to_string(shipped_scene_dir().join("variants/bolt-pick-place-shared-area.toml")).unwrap();
    assert!(SceneSpec::from_toml(&good, "p.toml").is_ok());
    let heavier = good.replacen("mass = 0.1", "mass = 0.2", 1);
    let err = SceneSpec::from_toml(&heavier, "p.toml").expect_err("different masses").to_string();
    assert!(err.contains("identical_pair: objects") && err.contains("differ in parts or mass"), "{err}");
    let elsewhere = good.replacen("area_center = [0.66, 0.0, 0.40]", "area_center = [0.66, 0.1, 0.40]", 1);
    assert_ne!(elsewhere, good);
    let err = SceneSpec::from_toml(&elsewhere, "p.toml").expect_err("two areas").to_string();
    assert!(err.contains("must share one area"), "{err}");
    let apart = good.replace("min_separation = 0.03", "min_separation = 0.5");
    let err = SceneSpec::from_toml(&apart, "p.toml").expect_err("too far apart").to_string();
    assert!(err.contains("identical_pair: min_separation"), "{err}");
    let unknown = good.replace("objects = [\"left bolt\", \"right bolt\"]", "objects = [\"left bolt\", \"nut\"]");
    let err = SceneSpec::from_toml(&unknown, "p.toml").expect_err("unknown object").to_string();
    assert!(err.contains("no object is called \"nut\""), "{err}");
}

#[test]
fn a_granted_grasp_holds_the_object_ahead_of_the_fingertips_as_asked() {
    for fidelity in [Fidelity::Kinematic, Fidelity::Dynamic] {
        let robot = load_robot().expect("robot");
        let geometry = Arc::new(RobotGeometry::from_description(&robot).expect("geometry"));
        let scene = Arc::new(load_shipped(TaskId::BoltHandover).expect("scene"));
        let mut w = World::new(scene, geometry, fidelity);
        w.reset(3);
        let ahead = 0.025;
        w.grant_grasp(0, 0, ahead);
        let tip = w.tools().fingertips[0];
        let expected = tip.translation.vector + tip.rotation.matrix().column(2) * ahead;
        let got = w.objects()[0].pose.translation.vector;
        assert!((got - expected).norm() < 1e-9, "{fidelity:?}: {got:?} vs {expected:?}");
        assert_eq!(w.held_by(0), Some(0));
        // Held where it was put: the object moves with the gripper, the offset kept.
        let mut q = w.robot().arm_q;
        q[0][0] += 0.05;
        let mut c = *w.command();
        c.arm_q_target = q;
        w.set_command(c);
        w.advance(0.2);
        let tip = w.tools().fingertips[0];
        let expected = tip.translation.vector + tip.rotation.matrix().column(2) * ahead;
        let got = w.objects()[0].pose.translation.vector;
        assert!((got - expected).norm() < 2e-3, "{fidelity:?} after a move: {got:?} vs {expected:?}");
    }
}
