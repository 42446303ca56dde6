//! The controller's `const` collision model is the URDF's: every arm link's capsule, the arm base
//! links, deck, torso and plate match `marc_robot.urdf`, and the gripper capsule contains the
//! gripper body and both fingers at any opening.

use marc_controller::safety::collision_model::{SHIPPED_COLLISION_MODEL, StaticBodySpec};
use marc_sim::robot::{ArmSide, Geometry, load_shipped, pose_of};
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
