//! The shipped URDF: it loads, its arms are the IK crate's arms, its parts are all there and
//! physical; malformed URDFs are refused with an error that names the joint or link at fault.

use core::f64::consts::FRAC_PI_2;
use std::str::FromStr;

use marc_ik::pose::{Pose, pose_from_spec, rotation_distance};
use marc_ik::{ARM_DOF, ArmModel, ArmSpec, FrameSpec, LEFT_ARM, Link, ModelError, RIGHT_ARM, ToolFrame};
use marc_sim::robot::{
    self, ArmSide, Geometry, GeometryKind, InertiaProblem, JointEnd, JointKind, LimitProblem,
    RobotDescription, RobotError, WheelCorner,
};
use nalgebra::Vector3;

const TOL: f64 = 1e-12;

fn shipped_text() -> String {
    std::fs::read_to_string(robot::shipped_urdf_path()).expect("shipped URDF is readable")
}

fn shipped() -> RobotDescription {
    robot::load_shipped().unwrap_or_else(|e| panic!("shipped URDF refused: {e}"))
}

fn assert_pose_close(a: &Pose<f64>, b: &Pose<f64>, what: &str) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let dr = rotation_distance(a.rotation.matrix(), b.rotation.matrix());
    assert!(dp < TOL && dr < TOL, "{what}: position differs by {dp:e} m, rotation by {dr:e} rad");
}

fn assert_frame_close(a: &FrameSpec, b: &FrameSpec, what: &str) {
    assert_pose_close(&pose_from_spec(a), &pose_from_spec(b), what);
}

/// Configurations within the limits, fixed (no RNG).
const CONFIGS: [[f64; ARM_DOF]; 6] = [
    [0.0; ARM_DOF],
    [0.3, -0.7, 1.1, 1.3, -0.4, 0.9, -2.0],
    [-2.5, 1.9, -0.2, -1.7, 2.8, -1.5, 0.6],
    [1.0, 0.5, -1.0, 0.5, 1.0, -0.5, 3.0],
    [2.9, -2.0, 2.9, -2.0, -2.9, 2.0, -3.0],
    [-0.01, 0.02, -0.03, 0.04, -0.05, 0.06, -0.07],
];

// ---------------------------------------------------------------------------------------------
// The shipped robot

#[test]
fn shipped_urdf_loads() {
    let r = shipped();
    assert_eq!(r.name(), "marc");
    assert_eq!(r.root_link(), "base_link");
    // Also through `FromStr` and `from_urdf`.
    let from_text = RobotDescription::from_str(&shipped_text()).expect("parses from a string");
    assert_eq!(from_text.joints().len(), r.joints().len());
    let parsed = urdf_rs::read_from_string(&shipped_text()).expect("urdf-rs parses it");
    let from_urdf = RobotDescription::from_urdf(parsed).expect("checks a parsed robot");
    assert_eq!(from_urdf.links().len(), r.links().len());
}

#[test]
fn each_arm_builds_an_arm_model_with_iiwa14_dimensions() {
    let r = shipped();
    for side in ArmSide::ALL {
        let arm = r.arm(side);
        assert_eq!(arm.side(), side);
        let rebuilt = ArmModel::<f64>::new(arm.spec()).expect("spec builds a model");
        assert_eq!(&rebuilt, arm.model());
        let d = arm.model().dimensions();
        // The shoulder centre S is d_bs = 0.360 m above the arm base (link 0's frame). (The IK
        // crate's `d_bs` is measured from joint 1's origin, 0.1575 m up: 0.2025 m.)
        let mount = arm.spec().mount.xyz;
        let s = arm.model().shoulder();
        let want_s = Vector3::new(mount[0], mount[1], mount[2] + 0.360);
        assert!((s - want_s).norm() < TOL, "{side} shoulder at {s:?}");
        for (got, want, name) in [(d.d_se, 0.420, "d_se"), (d.d_ew, 0.400, "d_ew"), (d.d_wf, 0.126, "d_wf")] {
            assert!((got - want).abs() < TOL, "{side} {name} = {got}, want {want}");
        }
        let names: Vec<String> = (1..=7).map(|k| format!("{side}_joint_{k}")).collect();
        assert_eq!(arm.joint_names().as_slice(), names.as_slice());
        assert_eq!(arm.link_names()[0], format!("{side}_link_0"));
        assert_eq!(arm.link_names()[7], format!("{side}_link_7"));
        // iiwa 14 torque limits.
        assert_eq!(arm.effort_limits(), &[320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0]);
    }
}

fn assert_spec_matches(got: &ArmSpec, want: &ArmSpec, side: &str) {
    assert_frame_close(&got.mount, &want.mount, &format!("{side} mount"));
    for (i, (g, w)) in got.joints.iter().zip(want.joints.iter()).enumerate() {
        let what = format!("{side} joint {}", i + 1);
        assert_frame_close(&g.origin, &w.origin, &what);
        let ga = Vector3::from(g.axis).normalize();
        let wa = Vector3::from(w.axis).normalize();
        assert!((ga - wa).norm() < TOL, "{what}: axis {:?} vs {:?}", g.axis, w.axis);
        assert!((g.lower - w.lower).abs() < TOL, "{what}: lower {} vs {}", g.lower, w.lower);
        assert!((g.upper - w.upper).abs() < TOL, "{what}: upper {} vs {}", g.upper, w.upper);
        assert!((g.velocity - w.velocity).abs() < TOL, "{what}: velocity {} vs {}", g.velocity, w.velocity);
    }
    assert_frame_close(&got.flange, &want.flange, &format!("{side} flange"));
    assert_frame_close(&got.palm, &want.palm, &format!("{side} palm"));
    assert_frame_close(&got.fingertips, &want.fingertips, &format!("{side} fingertips"));
}

#[test]
fn urdf_arms_agree_with_the_ik_constants() {
    let r = shipped();
    assert_spec_matches(r.arm(ArmSide::Left).spec(), &LEFT_ARM, "left");
    assert_spec_matches(r.arm(ArmSide::Right).spec(), &RIGHT_ARM, "right");
}

#[test]
fn urdf_arm_forward_kinematics_agrees_with_the_ik_constants() {
    let r = shipped();
    for (side, constant) in [(ArmSide::Left, &LEFT_ARM), (ArmSide::Right, &RIGHT_ARM)] {
        let from_urdf = r.arm(side).model();
        let reference = ArmModel::<f64>::new(constant).expect("constant builds");
        for q in &CONFIGS {
            assert!(from_urdf.within_limits(q), "{q:?} is within the limits");
            for frame in [ToolFrame::Flange, ToolFrame::Palm, ToolFrame::Fingertips] {
                assert_pose_close(
                    &from_urdf.forward(q, frame),
                    &reference.forward(q, frame),
                    &format!("{side} {frame:?} at {q:?}"),
                );
            }
            let (a, b) = (from_urdf.frames(q), reference.frames(q));
            for link in Link::ALL {
                assert_pose_close(a.link(link), b.link(link), &format!("{side} {link:?} at {q:?}"));
            }
        }
    }
}

#[test]
fn arm_mounts_are_exact_translations() {
    let r = shipped();
    // Composed from two fixed joints (base → torso → link 0); identity rotation, exact sums.
    assert_eq!(r.arm(ArmSide::Left).spec().mount, FrameSpec::translation(0.25, 0.22, 0.70));
    assert_eq!(r.arm(ArmSide::Right).spec().mount, FrameSpec::translation(0.25, -0.22, 0.70));
    assert_eq!(r.arm(ArmSide::Left).spec().mount.rpy.map(f64::to_bits), [0u64; 3]);
    assert_eq!(r.zero_pose("left_link_0").expect("link exists"), LEFT_ARM.mount);
}

#[test]
fn four_steer_and_four_drive_joints() {
    let r = shipped();
    let steer = r.joints().iter().filter(|j| j.name.ends_with("_steer_joint")).count();
    let drive = r.joints().iter().filter(|j| j.name.ends_with("_drive_joint")).count();
    assert_eq!((steer, drive), (4, 4));
    for corner in WheelCorner::ALL {
        let w = r.wheel(corner);
        assert_eq!(w.corner, corner);
        assert_eq!(w.steer.name, corner.steer_joint_name());
        assert_eq!(w.drive.name, corner.drive_joint_name());
        assert_eq!(w.steer.kind, JointKind::Revolute);
        assert_eq!(w.drive.kind, JointKind::Continuous);
        assert_eq!(w.steer.axis, [0.0, 0.0, 1.0]);
        assert_eq!(w.drive.axis, [0.0, 1.0, 0.0]);
        assert!((w.steer.limits.lower + FRAC_PI_2).abs() < TOL);
        assert!((w.steer.limits.upper - FRAC_PI_2).abs() < TOL);
        assert!((w.radius - 0.15).abs() < TOL);
        let [x, y, z] = w.steer_frame.xyz;
        let (sx, sy) = match corner {
            WheelCorner::FrontLeft => (1.0, 1.0),
            WheelCorner::FrontRight => (1.0, -1.0),
            WheelCorner::RearLeft => (-1.0, 1.0),
            WheelCorner::RearRight => (-1.0, -1.0),
        };
        assert!((x - sx * 0.32).abs() < TOL && (y - sy * 0.30).abs() < TOL, "{corner}: {x} {y}");
        // The wheel touches the floor (the base frame's z = 0).
        assert!((z - w.radius).abs() < TOL, "{corner}: axle at {z}");
    }
    assert_eq!(r.wheels().len(), 4);
}

#[test]
fn every_inertia_is_physical() {
    let r = shipped();
    let mut total = 0.0;
    for l in r.links() {
        let has_shapes = r.collision_shapes_of(&l.name).next().is_some();
        let Some(m) = l.inertial else {
            assert!(l.is_frame && !has_shapes, "{} has shapes but no mass", l.name);
            continue;
        };
        total += m.mass;
        assert!(m.mass > 0.0, "{}", l.name);
        assert!(m.tensor().cholesky().is_some(), "{}: inertia not positive definite", l.name);
        let [a, b, c] = m.principal_moments();
        assert!(a > 0.0 && a <= b && b <= c, "{}: {a} {b} {c}", l.name);
        assert!(a + b >= c, "{}: triangle inequality {a} + {b} < {c}", l.name);
        // Diagonal entries satisfy it too.
        let [ixx, _, _, iyy, _, izz] = m.inertia;
        assert!(ixx + iyy >= izz && iyy + izz >= ixx && izz + ixx >= iyy, "{}", l.name);
    }
    // Base 150, torso 30, wheel modules 4 x 6, arms 2 x 21.5 (links 0-7), grippers 2 x 1.1.
    assert!((total - (150.0 + 30.0 + 24.0 + 2.0 * 21.5 + 2.0 * 1.1)).abs() < 1e-9, "{total}");
    for frame in ["left_flange", "left_palm_center", "right_fingertip_center"] {
        assert!(r.link(frame).expect("exists").is_frame, "{frame}");
    }
}

#[test]
fn every_arm_link_has_a_capsule() {
    let r = shipped();
    for arm in r.arms() {
        for (k, link) in arm.link_names().iter().enumerate() {
            let capsules: Vec<_> = r
                .collision_shapes_of(link)
                .filter_map(|s| match s.geometry {
                    Geometry::Capsule { radius, length } => Some((radius, length, s.origin)),
                    _ => None,
                })
                .collect();
            assert_eq!(capsules.len(), 1, "{link}");
            let (radius, _, origin) = capsules[0];
            let range = match k {
                0..=4 => 0.08..=0.10,
                5 | 6 => 0.07..=0.08,
                _ => 0.05..=0.06,
            };
            assert!(range.contains(&radius), "{link}: radius {radius}");
            assert_eq!(origin.rpy, [0.0; 3], "{link}: capsule along the link's z axis");
        }
    }
    // Primitives only, everywhere.
    assert!(r.collision_shapes().iter().all(|s| s.geometry.is_valid()));
    assert_eq!(r.collision_shapes().len(), 3 + 4 + 2 + 2 * (8 + 1 + 2));
}

/// Closest distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision
/// Detection, 5.1.9).
fn segment_distance(p1: Vector3<f64>, q1: Vector3<f64>, p2: Vector3<f64>, q2: Vector3<f64>) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let (c, b) = (d1.dot(&r), d1.dot(&d2));
    let denom = a * e - b * b;
    let mut s = if denom > 1e-15 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    ((p1 + d1 * s) - (p2 + d2 * t)).norm()
}

/// The capsules of one arm at `q`, in the robot base frame: (segment start, end, radius).
fn arm_capsules(
    r: &RobotDescription,
    side: ArmSide,
    q: &[f64; ARM_DOF],
) -> Vec<(Vector3<f64>, Vector3<f64>, f64)> {
    let arm = r.arm(side);
    let frames = arm.model().frames(q);
    Link::ALL
        .iter()
        .zip(arm.link_names())
        .map(|(&link, name)| {
            let shape = r.collision_shapes_of(name).next().expect("has a capsule");
            let Geometry::Capsule { radius, length } = shape.geometry else { panic!("{name}") };
            let pose = frames.link(link) * pose_from_spec(&shape.origin);
            let half = Vector3::new(0.0, 0.0, length / 2.0);
            (pose * nalgebra::Point3::from(-half), pose * nalgebra::Point3::from(half), radius)
        })
        .map(|(a, b, r)| (a.coords, b.coords, r))
        .collect()
}

#[test]
fn arm_capsules_of_links_two_apart_do_not_touch_in_common_poses() {
    // Links joined by one joint may overlap (rapier3d-urdf disables contacts between them);
    // any other pair must be apart, or the simulator reports self-collision from the start.
    let r = shipped();
    let poses = [
        [0.0; ARM_DOF],
        [0.0, 0.0, 0.0, 0.0, 0.0, FRAC_PI_2, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, -FRAC_PI_2, 0.0],
        [0.0, 0.0, 0.0, FRAC_PI_2, 0.0, 0.0, 0.0],
        [0.0, FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.8, 0.0, -1.2, 0.0, 0.9, 0.0],
    ];
    for q in &poses {
        for side in ArmSide::ALL {
            let caps = arm_capsules(&r, side, q);
            for i in 0..caps.len() {
                for j in i + 2..caps.len() {
                    let (a, b) = (caps[i], caps[j]);
                    let gap = segment_distance(a.0, a.1, b.0, b.1) - a.2 - b.2;
                    assert!(gap > 0.0, "{side} links {i} and {j} overlap by {:.4} m at {q:?}", -gap);
                }
            }
        }
        let (left, right) = (arm_capsules(&r, ArmSide::Left, q), arm_capsules(&r, ArmSide::Right, q));
        for a in &left {
            for b in &right {
                assert!(segment_distance(a.0, a.1, b.0, b.1) > a.2 + b.2, "arms overlap at {q:?}");
            }
        }
    }
    // At zero the capsules cover each arm from the mount to the flange without a gap.
    let caps = arm_capsules(&r, ArmSide::Left, &[0.0; ARM_DOF]);
    for w in caps.windows(2) {
        assert!(w[0].1.z + w[0].2 >= w[1].0.z - w[1].2, "gap between {:?} and {:?}", w[0], w[1]);
    }
}

#[test]
fn grippers_have_fingers_around_the_fingertip_centre() {
    let r = shipped();
    for arm in r.arms() {
        let side = arm.side();
        let g = arm.gripper();
        for (finger, dir) in [(&g.left, 1.0), (&g.right, -1.0)] {
            assert_eq!(finger.joint.kind, JointKind::Prismatic);
            assert_eq!(finger.joint.axis, [0.0, dir, 0.0], "{}", finger.joint.name);
            assert_eq!((finger.joint.limits.lower, finger.joint.limits.upper), (0.0, 0.04));
            // The finger box spans the fingertip centre's height (flange frame).
            let shape = r.collision_shapes_of(&finger.joint.child).next().expect("finger box");
            let Geometry::Box { size } = shape.geometry else { panic!("finger is a box") };
            let z_mid = finger.in_flange.xyz[2] + shape.origin.xyz[2];
            let (z0, z1) = (z_mid - size[2] / 2.0, z_mid + size[2] / 2.0);
            let tip = arm.spec().fingertips.xyz[2];
            assert!(z0 < tip && tip < z1 && z1 - tip < 0.03, "{side}: finger {z0}..{z1}, tip {tip}");
            // Closed, the fingers' inner faces are 1 mm off the tool axis.
            let inner = finger.in_flange.xyz[1] + shape.origin.xyz[1] - dir * size[1] / 2.0;
            assert!((inner - dir * 0.001).abs() < TOL, "{side}: inner face at {inner}");
        }
        assert_eq!(g.left.joint.name, format!("{side}_finger_left_joint"));
        assert_eq!(g.right.joint.name, format!("{side}_finger_right_joint"));
        // The palm centre is the gripper body's face.
        let body = r.collision_shapes_of(&format!("{side}_gripper")).next().expect("body");
        let Geometry::Box { size } = body.geometry else { panic!("gripper body is a box") };
        assert!((body.origin.xyz[2] + size[2] / 2.0 - arm.spec().palm.xyz[2]).abs() < TOL);
    }
    assert_eq!(
        r.collision_shapes().iter().filter(|s| s.geometry.kind() == GeometryKind::Cylinder).count(),
        4
    );
}

// ---------------------------------------------------------------------------------------------
// Malformed URDFs

/// The byte range of `<joint name="NAME" ...> ... </joint>` in the shipped text.
fn joint_block(xml: &str, name: &str) -> std::ops::Range<usize> {
    let start = xml.find(&format!("<joint name=\"{name}\"")).unwrap_or_else(|| panic!("{name}"));
    let end = start + xml[start..].find("</joint>").expect("closed") + "</joint>".len();
    start..end
}

/// The shipped text with `name`'s joint block rewritten by `f`.
fn edit_joint(name: &str, f: impl FnOnce(&str) -> String) -> String {
    let mut xml = shipped_text();
    let range = joint_block(&xml, name);
    let new = f(&xml[range.clone()]);
    xml.replace_range(range, &new);
    xml
}

fn replace_once(s: &str, from: &str, to: &str) -> String {
    assert!(s.contains(from), "`{from}` not in `{s}`");
    s.replacen(from, to, 1)
}

fn refused(xml: &str) -> RobotError {
    match RobotDescription::from_str(xml) {
        Ok(_) => panic!("malformed URDF accepted"),
        Err(e) => e,
    }
}

fn assert_names(e: &RobotError, name: &str) {
    let text = e.to_string();
    assert!(text.contains(name), "`{text}` does not name `{name}`");
}

#[test]
fn missing_arm_joint_is_named() {
    let e = refused(&edit_joint("left_joint_4", |_| String::new()));
    assert!(matches!(&e, RobotError::MissingJoint { name } if name == "left_joint_4"), "{e:?}");
    assert_names(&e, "left_joint_4");
}

#[test]
fn arm_joint_of_the_wrong_type_is_named() {
    let e = refused(&edit_joint("left_joint_4", |b| replace_once(b, "type=\"revolute\"", "type=\"fixed\"")));
    assert!(
        matches!(&e, RobotError::WrongJointType { joint, expected: JointKind::Revolute, found: JointKind::Fixed } if joint == "left_joint_4"),
        "{e:?}"
    );
    assert_names(&e, "left_joint_4");
}

#[test]
fn inverted_limits_are_named() {
    let e = refused(&edit_joint("left_joint_2", |b| {
        replace_once(b, "lower=\"-2.0943951023931953\"", "lower=\"2.5\"")
    }));
    assert!(
        matches!(&e, RobotError::BadLimits { joint, problem: LimitProblem::LowerNotBelowUpper, .. } if joint == "left_joint_2"),
        "{e:?}"
    );
    assert_names(&e, "left_joint_2");
}

#[test]
fn limits_beyond_half_a_turn_and_zero_speed_are_refused() {
    let e = refused(&edit_joint("right_joint_7", |b| {
        replace_once(b, "upper=\"3.0543261909900763\"", "upper=\"3.2\"")
    }));
    assert!(matches!(&e, RobotError::BadLimits { problem: LimitProblem::BeyondHalfTurn, .. }), "{e:?}");
    assert_names(&e, "right_joint_7");
    let e = refused(&edit_joint("left_joint_5", |b| {
        replace_once(b, "velocity=\"2.2689280275926285\"", "velocity=\"0\"")
    }));
    assert!(matches!(&e, RobotError::BadLimits { problem: LimitProblem::NonPositiveVelocity, .. }), "{e:?}");
    assert_names(&e, "left_joint_5");
}

#[test]
fn wrist_off_by_a_millimetre_is_not_srs() {
    let e = refused(&edit_joint("left_joint_6", |b| {
        replace_once(b, "<origin xyz=\"0 0 0.2155\"", "<origin xyz=\"0.001 0 0.2155\"")
    }));
    assert!(
        matches!(
            &e,
            RobotError::NotSrs { side: ArmSide::Left, joint: None, cause: ModelError::WristNotSpherical }
        ),
        "{e:?}"
    );
    assert_names(&e, "left_joint_6");
    assert_names(&e, "wrist");
    assert!(std::error::Error::source(&e).is_some());
}

#[test]
fn elbow_axis_along_the_arm_is_not_srs() {
    let e = refused(&edit_joint("right_joint_4", |b| {
        replace_once(b, "<axis xyz=\"0 -1 0\"/>", "<axis xyz=\"0 0 1\"/>")
    }));
    assert!(
        matches!(&e, RobotError::NotSrs { side: ArmSide::Right, joint: Some(j), cause: ModelError::AxisNotSrs { joint: 4 } } if j == "right_joint_4"),
        "{e:?}"
    );
    assert_names(&e, "right_joint_4");
}

#[test]
fn broken_xml_is_a_parse_error() {
    let xml = replace_once(&shipped_text(), "<link name=\"left_link_3\">", "<link name=\"left_link_3\"");
    let e = refused(&xml);
    assert!(matches!(&e, RobotError::Parse { path: None, .. }), "{e:?}");
    let e = RobotDescription::from_file("/nonexistent/robot.urdf").expect_err("no such file");
    assert!(matches!(&e, RobotError::Read { .. }), "{e:?}");
    assert_names(&e, "/nonexistent/robot.urdf");
}

#[test]
fn joint_to_a_missing_link_is_named() {
    let e = refused(&edit_joint("left_joint_3", |b| {
        replace_once(b, "<parent link=\"left_link_2\"/>", "<parent link=\"left_link_two\"/>")
    }));
    assert!(
        matches!(&e, RobotError::MissingLink { name, referenced_by: Some(j) } if name == "left_link_two" && j == "left_joint_3"),
        "{e:?}"
    );
    assert_names(&e, "left_link_two");
    assert_names(&e, "left_joint_3");
}

#[test]
fn joint_out_of_order_is_not_a_chain() {
    // Joint 3 hangs from link 1: link 2 becomes a leaf and the chain skips joint 2.
    let e = refused(&edit_joint("left_joint_3", |b| {
        replace_once(b, "<parent link=\"left_link_2\"/>", "<parent link=\"left_link_1\"/>")
    }));
    assert!(
        matches!(&e, RobotError::NotAChain { joint, end: JointEnd::Parent, found, expected }
            if joint == "left_joint_3" && found == "left_link_1" && expected == "left_link_2"),
        "{e:?}"
    );
    assert_names(&e, "left_joint_3");
}

#[test]
fn palm_frame_on_the_wrong_link_is_not_a_chain() {
    let e = refused(&edit_joint("left_palm_center_joint", |b| {
        replace_once(b, "<parent link=\"left_flange\"/>", "<parent link=\"left_link_6\"/>")
    }));
    assert!(
        matches!(&e, RobotError::NotAChain { joint, expected, .. } if joint == "left_palm_center_joint" && expected == "left_flange"),
        "{e:?}"
    );
}

#[test]
fn moving_joint_below_the_mount_is_refused() {
    let e = refused(&edit_joint("torso_joint", |b| {
        replace_once(
            b,
            "type=\"fixed\">",
            "type=\"revolute\">\n    <axis xyz=\"0 0 1\"/>\n    <limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>",
        )
    }));
    assert!(
        matches!(&e, RobotError::WrongJointType { joint, expected: JointKind::Fixed, .. } if joint == "torso_joint"),
        "{e:?}"
    );
}

#[test]
fn tree_errors_are_named() {
    // A duplicate link name.
    let xml = replace_once(
        &shipped_text(),
        "<link name=\"left_flange\"/>",
        "<link name=\"left_flange\"/><link name=\"left_flange\"/>",
    );
    let e = refused(&xml);
    assert!(matches!(&e, RobotError::DuplicateName { name, .. } if name == "left_flange"), "{e:?}");
    // A second root.
    let xml = replace_once(
        &shipped_text(),
        "<link name=\"left_flange\"/>",
        "<link name=\"left_flange\"/><link name=\"stray\"/>",
    );
    let e = refused(&xml);
    assert!(matches!(&e, RobotError::MultipleRoots { links } if links == &["base_link", "stray"]), "{e:?}");
    assert_names(&e, "stray");
    // A cycle: the torso hangs from the left arm's base, which hangs from the torso.
    let xml = edit_joint("torso_joint", |b| {
        replace_once(b, "<parent link=\"base_link\"/>", "<parent link=\"left_link_0\"/>")
    });
    let e = refused(&xml);
    assert!(matches!(&e, RobotError::Cycle { .. }), "{e:?}");
    // A link with two parents.
    let xml = edit_joint("right_flange_joint", |b| {
        replace_once(b, "<child link=\"right_flange\"/>", "<child link=\"left_flange\"/>")
    });
    let e = refused(&xml);
    assert!(matches!(&e, RobotError::MultipleParents { link, .. } if link == "left_flange"), "{e:?}");
    assert_names(&e, "right_flange_joint");
}

#[test]
fn wheel_and_shape_errors_are_named() {
    let e = refused(&edit_joint("rear_right_drive_joint", |b| {
        replace_once(b, "type=\"continuous\"", "type=\"revolute\"")
    }));
    assert!(
        matches!(&e, RobotError::WrongJointType { joint, expected: JointKind::Continuous, .. } if joint == "rear_right_drive_joint"),
        "{e:?}"
    );
    // A mesh as collision shape.
    let xml = replace_once(
        &shipped_text(),
        "<collision>\n      <origin xyz=\"0 0 0.10775\" rpy=\"0 0 0\"/>\n      <geometry><capsule radius=\"0.08\" length=\"0.2155\"/></geometry>",
        "<collision>\n      <origin xyz=\"0 0 0.10775\" rpy=\"0 0 0\"/>\n      <geometry><mesh filename=\"link3.stl\"/></geometry>",
    );
    let e = refused(&xml);
    assert!(matches!(&e, RobotError::UnsupportedGeometry { link } if link == "left_link_3"), "{e:?}");
    // A non-physical inertia.
    let xml = replace_once(&shipped_text(), "<inertia ixx=\"5.28125\"", "<inertia ixx=\"-5.28125\"");
    let e = refused(&xml);
    assert!(
        matches!(&e, RobotError::BadInertia { link, problem: InertiaProblem::NotPositiveDefinite } if link == "base_link"),
        "{e:?}"
    );
    let xml = replace_once(&shipped_text(), "iyy=\"10.90625\"", "iyy=\"30\"");
    let e = refused(&xml);
    assert!(
        matches!(&e, RobotError::BadInertia { problem: InertiaProblem::TriangleInequality, .. }),
        "{e:?}"
    );
    assert_names(&e, "base_link");
    // A NaN in a joint origin.
    let e = refused(&edit_joint("front_left_steer_joint", |b| {
        replace_once(b, "xyz=\"0.32 0.3 0.15\"", "xyz=\"0.32 NaN 0.15\"")
    }));
    assert!(matches!(&e, RobotError::BadJointFrame { joint } if joint == "front_left_steer_joint"), "{e:?}");
}
