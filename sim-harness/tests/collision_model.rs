//! The controller's `const` collision model is the URDF's: every arm link's capsule, the arm base
//! links, deck, torso and plate match `marc_robot.urdf`, and the gripper capsule contains the
//! gripper body and both fingers at any opening.

use marc_controller::safety::collision_model::{
    GRIPPER_BODY, SHIPPED_COLLISION_MODEL, StaticBodySpec, StaticOwner, is_mount_neighbour,
    same_arm_pair_guarded,
};
use marc_controller::task::TaskId;
use marc_sim::robot::{ArmSide, Geometry, load_shipped, pose_of};
use marc_sim::world::{ContactModel, RobotGeometry, RobotPart, RobotState};
use nalgebra::Vector3;

const TOL: f64 = 1e-12;

#[test]
fn arm_link_capsules_match_the_urdf() {
    let robot = load_shipped().expect("shipped URDF");
    for side in ArmSide::ALL {
        for k in 1..=7 {
            let link = side.link_name(k);
            let shapes: Vec<_> = robot.collision_shapes_of(&link).collect();
            assert_eq!(shapes.len(), 1, "{link}: one collision shape");
            let s = shapes[0];
            let Geometry::Capsule { radius, length } = s.geometry else { panic!("{link}: not a capsule") };
            assert_eq!(s.origin.rpy, [0.0; 3], "{link}: capsule along the link's z");
            assert!(s.origin.xyz[0].abs() < TOL && s.origin.xyz[1].abs() < TOL);
            let c = SHIPPED_COLLISION_MODEL.arm_bodies[k - 1];
            let (z0, z1) = (s.origin.xyz[2] - length / 2.0, s.origin.xyz[2] + length / 2.0);
            assert!(
                (c.z0 - z0).abs() < TOL && (c.z1 - z1).abs() < TOL && (c.radius - radius).abs() < TOL,
                "{link}: {c:?} vs z {z0}..{z1} r {radius}"
            );
        }
    }
}

#[test]
fn static_bodies_match_the_urdf() {
    let robot = load_shipped().expect("shipped URDF");
    // Every static body of the model is one of the URDF's collision shapes of the base, torso or
    // an arm's link 0, at its zero pose.
    let mut urdf_bodies: Vec<StaticBodySpec> = Vec::new();
    for link in ["base_link", "torso", "left_link_0", "right_link_0"] {
        let frame = pose_of(&robot.zero_pose(link).expect("zero pose"));
        for s in robot.collision_shapes_of(link) {
            let p = frame * pose_of(&s.origin);
            let c = p.translation.vector;
            match s.geometry {
                Geometry::Box { size } => {
                    assert!(p.rotation.matrix().is_identity(1e-12), "static boxes are axis-aligned");
                    urdf_bodies.push(StaticBodySpec::Box {
                        center: [c.x, c.y, c.z],
                        half_extents: size.map(|x| x / 2.0),
                    });
                }
                Geometry::Capsule { radius, length } => {
                    let axis = p.rotation.matrix() * Vector3::z() * (length / 2.0);
                    let (a, b) = (c - axis, c + axis);
                    urdf_bodies.push(StaticBodySpec::Capsule {
                        a: [a.x, a.y, a.z],
                        b: [b.x, b.y, b.z],
                        radius,
                    });
                }
                _ => {}
            }
        }
    }
    let close = |x: &StaticBodySpec, y: &StaticBodySpec| match (x, y) {
        (
            StaticBodySpec::Box { center: c1, half_extents: h1 },
            StaticBodySpec::Box { center: c2, half_extents: h2 },
        ) => (0..3).all(|i| (c1[i] - c2[i]).abs() < TOL && (h1[i] - h2[i]).abs() < TOL),
        (
            StaticBodySpec::Capsule { a: a1, b: b1, radius: r1 },
            StaticBodySpec::Capsule { a: a2, b: b2, radius: r2 },
        ) => {
            (0..3).all(|i| (a1[i] - a2[i]).abs() < TOL && (b1[i] - b2[i]).abs() < TOL)
                && (r1 - r2).abs() < TOL
        }
        _ => false,
    };
    for (body, _) in SHIPPED_COLLISION_MODEL.static_bodies.iter() {
        assert!(urdf_bodies.iter().any(|u| close(u, body)), "{body:?} is not a URDF collision shape");
    }
}

#[test]
fn gripper_capsule_contains_the_gripper_and_fingers() {
    let robot = load_shipped().expect("shipped URDF");
    let g = SHIPPED_COLLISION_MODEL.arm_bodies[7];
    for side in ArmSide::ALL {
        let link7 = side.link_name(7);
        let mut corners_checked = 0;
        let gripper_links =
            [format!("{side}_gripper"), format!("{side}_finger_left"), format!("{side}_finger_right")];
        for (li, link) in gripper_links.iter().enumerate() {
            for opening in [0.0, 0.02, 0.04] {
                // Link frame in link 7's frame: fixed chain, then the finger's opening along its axis.
                let base = pose_of(
                    &robot
                        .fixed_transform(&link7, &robot.parent_joint(link).expect("joint").parent)
                        .expect("fixed"),
                );
                let joint = robot.parent_joint(link).expect("joint");
                let mut t = base * pose_of(&joint.origin);
                if li > 0 {
                    let axis = Vector3::from(joint.axis) * opening;
                    t *= nalgebra::Translation3::from(axis);
                }
                for s in robot.collision_shapes_of(link) {
                    let Geometry::Box { size } = s.geometry else { continue };
                    let box_pose = t * pose_of(&s.origin);
                    for corner in 0..8 {
                        let sign = |bit: usize| if corner & bit == 0 { -0.5 } else { 0.5 };
                        let local = Vector3::new(sign(1) * size[0], sign(2) * size[1], sign(4) * size[2]);
                        let p = box_pose * nalgebra::Point3::from(local);
                        // Distance to the capsule's core segment on link 7's z axis.
                        let z = p.z.clamp(g.z0, g.z1);
                        let d = ((p.x * p.x) + (p.y * p.y) + (p.z - z) * (p.z - z)).sqrt();
                        assert!(
                            d <= g.radius + 1e-12,
                            "{link} corner {local:?} at opening {opening}: {d} > {}",
                            g.radius
                        );
                        corners_checked += 1;
                    }
                }
            }
        }
        assert!(corners_checked >= 72, "{corners_checked}");
    }
}

/// The controller's `const` wheel layout (for the base twist it filters) is the URDF's.
#[test]
fn wheel_specs_match_the_urdf() {
    use marc_controller::base::SHIPPED_WHEELS;
    use marc_sim::robot::WheelCorner;
    let robot = load_shipped().expect("shipped URDF");
    for (corner, spec) in WheelCorner::ALL.into_iter().zip(SHIPPED_WHEELS.iter()) {
        let w = robot.wheel(corner);
        let [x, y, _] = w.steer_frame.xyz;
        assert!(
            (spec.position[0] - x).abs() < TOL && (spec.position[1] - y).abs() < TOL,
            "{corner:?}: {spec:?} vs ({x}, {y})"
        );
        assert!((spec.radius - w.radius).abs() < TOL, "{corner:?} radius");
        assert!((spec.steer_limit - w.steer.limits.upper).abs() < TOL, "{corner:?} steer limit");
        assert!((-spec.steer_limit - w.steer.limits.lower).abs() < TOL, "{corner:?} steer limit");
        assert!((spec.speed_limit - w.drive.limits.velocity).abs() < TOL, "{corner:?} speed limit");
    }
}

/// Which filter body a robot part is, as the filter's pair rules see it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum FilterBody {
    /// Arm `arm`'s moving body `body` (links 1-7, then the gripper with its fingers).
    Moving { arm: usize, body: usize },
    /// Arm `arm`'s base link, a static body of its mount.
    Mount { arm: usize },
    /// The torso (column and plate).
    Torso,
    /// The base: the filter models its deck (the top box), not the two boxes under it.
    PartlyModelled,
    /// Not in the filter's model.
    Unmodelled,
}

fn filter_body(part: RobotPart) -> FilterBody {
    match part {
        RobotPart::ArmLink(arm, 0) => FilterBody::Mount { arm },
        RobotPart::ArmLink(arm, k) => FilterBody::Moving { arm, body: k - 1 },
        RobotPart::Gripper(arm) | RobotPart::Finger(arm, _) => FilterBody::Moving { arm, body: GRIPPER_BODY },
        RobotPart::Torso => FilterBody::Torso,
        RobotPart::Base => FilterBody::PartlyModelled,
        RobotPart::Wheel(_) => FilterBody::Unmodelled,
    }
}

/// Whether the filter keeps the pair apart (before a task's contact exemptions).
fn guarded(a: FilterBody, b: FilterBody) -> bool {
    use FilterBody::*;
    match (a, b) {
        (Moving { arm: x, body: i }, Moving { arm: y, body: j }) => x != y || same_arm_pair_guarded(i, j),
        (Moving { arm, body }, Mount { arm: owner }) | (Mount { arm: owner }, Moving { arm, body }) => {
            let mount = if owner == 0 { StaticOwner::LeftMount } else { StaticOwner::RightMount };
            !is_mount_neighbour(arm, body, mount)
        }
        // The torso column is checked against every arm body (the plate, under both mounts,
        // against links 3 on).
        (Moving { .. }, Torso) | (Torso, Moving { .. }) => true,
        // Both fixed to the torso, 0.44 m apart: they never move.
        (Mount { .. }, Mount { .. }) => true,
        _ => false,
    }
}

/// One definition of what may not touch: every pair the judge counts as a self-collision is
/// kept apart by the safety filter, or cannot touch within the joint limits (sampled here), or
/// is a listed gap. The gap: the wheels, and the base below its deck, are not in the filter's
/// collision model yet (adding them changes the robot model hash every bundle carries).
#[test]
fn the_judges_self_collision_pairs_are_guarded_by_the_filter() {
    let robot = load_shipped().expect("shipped URDF");
    let geometry = RobotGeometry::from_description(&robot).expect("geometry");
    let scene = marc_sim::scene::load_shipped(TaskId::BoltPickPlace).expect("scene");
    let model = ContactModel::new(&geometry, &scene);
    let parts: Vec<RobotPart> = geometry.bodies().iter().map(|b| b.part).collect();
    let mut unguarded_same_arm = Vec::new();
    let mut gaps = Vec::new();
    for &(i, j) in model.self_pairs() {
        let (a, b) = (filter_body(parts[i]), filter_body(parts[j]));
        if guarded(a, b) {
            continue;
        }
        match (parts[i].arm(), parts[j].arm()) {
            (Some(x), Some(y)) if x == y => unguarded_same_arm.push((i, j)),
            _ => gaps.push((parts[i], parts[j])),
        }
    }
    let platform = |p: &RobotPart| matches!(p, RobotPart::Wheel(_) | RobotPart::Base);
    assert!(gaps.iter().all(|(a, b)| platform(a) || platform(b)), "{gaps:?}");
    // (4 wheels + the base) × (7 links + gripper + 2 fingers) × 2 arms.
    assert_eq!(gaps.len(), 100, "{gaps:?}");
    assert!(!unguarded_same_arm.is_empty());
    // The unguarded pairs of one arm never touch at 20,000 seeded random configurations within
    // the joint limits, fingers open (the most they reach).
    let (lo, hi) = (*geometry.arms()[0].lower_limits(), *geometry.arms()[0].upper_limits());
    let mut rng = marc_sim::rng::Rng::new(20261221);
    let mut poses = Vec::new();
    let mut guarded_same_arm_touches = 0u32;
    for _ in 0..20_000 {
        let mut state = RobotState {
            base: [0.0; 3],
            arm_q: [[0.0; 7]; 2],
            finger_opening: [geometry.finger_limit(); 2],
            steer: [0.0; 4],
            wheel_speed: [0.0; 4],
        };
        for q in state.arm_q.iter_mut() {
            for (j, v) in q.iter_mut().enumerate() {
                *v = rng.uniform(lo[j], hi[j]);
            }
        }
        geometry.poses(&state, &mut poses);
        for pair in model.touching_self_pairs(&poses) {
            let same_arm = parts[pair.0].arm().is_some() && parts[pair.0].arm() == parts[pair.1].arm();
            guarded_same_arm_touches += u32::from(same_arm && !unguarded_same_arm.contains(&pair));
            assert!(
                !unguarded_same_arm.contains(&pair),
                "{:?} touch at {:?}",
                (parts[pair.0], parts[pair.1]),
                state.arm_q
            );
        }
    }
    // The sampling does reach a wrist folded back against its own shoulder (guarded pairs touch).
    assert!(guarded_same_arm_touches > 0);
}
