//! The dynamic fidelity (`marc_sim::physics`): contacts, pushing, grasp joints, two-handed lifts,
//! the touching query, bad input, determinism and clone-reset. The `#[ignore]`d tests measure
//! (substep sweep, step cost) and print; run them with
//! `cargo test --release -p marc-sim --test physics -- --ignored --nocapture`.

use std::time::Instant;

use marc_ik::Pose;
use marc_sim::physics::{
    BodyId, BodyKind, Material, PhysicsConfig, PhysicsError, PhysicsWorld, TOUCH_DISTANCE_M,
};
use marc_sim::robot::Geometry;
use nalgebra::{Rotation3, Translation3, Vector3};

/// Table top height, m.
const TABLE_TOP: f64 = 0.75;
const BOLT_RADIUS: f64 = 0.008;
const BOLT_LENGTH: f64 = 0.10;
const BOLT_MASS: f64 = 0.1;
const FRICTION: f64 = 0.6;

fn at(x: f64, y: f64, z: f64) -> Pose<f64> {
    Pose::from_parts(Translation3::new(x, y, z), Rotation3::identity())
}

fn bolt_shape() -> Vec<(Geometry, Pose<f64>)> {
    vec![(Geometry::Cylinder { radius: BOLT_RADIUS, length: BOLT_LENGTH }, Pose::identity())]
}

fn cuboid(x: f64, y: f64, z: f64) -> Geometry {
    Geometry::Box { size: [x, y, z] }
}

fn world(config: PhysicsConfig) -> PhysicsWorld {
    PhysicsWorld::new(config).expect("valid config")
}

/// A 1.2 m × 0.8 m table, 5 cm thick, top at [`TABLE_TOP`].
fn add_table(w: &mut PhysicsWorld) -> BodyId {
    w.add_fixed(&[(cuboid(1.2, 0.8, 0.05), at(0.0, 0.0, TABLE_TOP - 0.025))], FRICTION).expect("table")
}

/// A bolt standing upright on the table at (x, y), its base `gap` above the top.
fn add_bolt(w: &mut PhysicsWorld, x: f64, y: f64, gap: f64) -> BodyId {
    w.add_dynamic(&bolt_shape(), BOLT_MASS, at(x, y, TABLE_TOP + gap + BOLT_LENGTH / 2.0), FRICTION)
        .expect("bolt")
}

fn pos(w: &PhysicsWorld, id: BodyId) -> Vector3<f64> {
    w.pose(id).expect("known body").translation.vector
}

/// Angle between a body's z axis and the world's, rad.
fn tilt(w: &PhysicsWorld, id: BodyId) -> f64 {
    let z = w.pose(id).expect("known body").rotation * Vector3::z();
    z.z.clamp(-1.0, 1.0).acos()
}

fn speed(w: &PhysicsWorld, id: BodyId) -> f64 {
    Vector3::from(w.linear_velocity(id).expect("known body")).norm()
}

fn steps_for(w: &PhysicsWorld, seconds: f64) -> usize {
    (seconds / w.config().substep_s).round() as usize
}

fn run(w: &mut PhysicsWorld, seconds: f64) {
    for _ in 0..steps_for(w, seconds) {
        w.step();
    }
}

/// Translation and rotation error of `actual` against `expected`: (m, rad).
fn pose_error(expected: &Pose<f64>, actual: &Pose<f64>) -> (f64, f64) {
    let d = expected.inverse() * actual;
    (d.translation.vector.norm(), d.rotation.angle())
}

#[test]
fn bolt_dropped_5cm_comes_to_rest_upright_on_the_table() {
    let mut w = world(PhysicsConfig::default());
    add_table(&mut w);
    // Released 5 cm above the top and a little tilted, so "upright" is something it has to do.
    let start = Pose::from_parts(
        Translation3::new(0.1, -0.05, TABLE_TOP + 0.05 + BOLT_LENGTH / 2.0),
        Rotation3::from_axis_angle(&Vector3::x_axis(), 0.03),
    );
    let bolt = w.add_dynamic(&bolt_shape(), BOLT_MASS, start, FRICTION).expect("bolt");
    let mut lowest = f64::INFINITY;
    for _ in 0..steps_for(&w, 1.0) {
        w.step();
        lowest = lowest.min(pos(&w, bolt).z);
    }
    let p = pos(&w, bolt);
    let rest = TABLE_TOP + BOLT_LENGTH / 2.0;
    assert!((p.z - rest).abs() < 2e-3, "centre at {} m, expected {rest} ± 2 mm", p.z);
    assert!(lowest > rest - 2e-3, "sank to {lowest} m on impact");
    assert!(tilt(&w, bolt) < 0.01, "tilted {} rad", tilt(&w, bolt));
    assert!(speed(&w, bolt) < 1e-3, "still moving at {} m/s", speed(&w, bolt));
    assert!((p.x - 0.1).abs() < 5e-3 && (p.y + 0.05).abs() < 5e-3, "slid to {p:?}");
}

#[test]
fn kinematic_box_moving_sideways_pushes_a_resting_bolt() {
    let mut w = world(PhysicsConfig::default());
    add_table(&mut w);
    let bolt = add_bolt(&mut w, 0.0, 0.0, 0.0);
    run(&mut w, 0.3);
    let before = pos(&w, bolt);
    // A 4 cm pusher, its face 2 cm from the bolt, 2 cm above the table.
    let z = TABLE_TOP + 0.02 + 0.025;
    let x0 = -(BOLT_RADIUS + 0.02 + 0.02);
    let pusher =
        w.add_kinematic(&[(cuboid(0.04, 0.08, 0.05), Pose::identity())], at(x0, 0.0, z)).expect("pusher");
    let dt = w.config().substep_s;
    let n = steps_for(&w, 0.5);
    for k in 1..=n {
        w.set_kinematic_target(pusher, at(x0 + 0.2 * dt * k as f64, 0.0, z)).expect("target");
        w.step();
    }
    let after = pos(&w, bolt);
    let pusher_at = pos(&w, pusher);
    assert!(
        (pusher_at.x - (x0 + 0.1)).abs() < 1e-5,
        "pusher at {} m: kinematic bodies must not be pushed back",
        pusher_at.x
    );
    let v = w.linear_velocity(pusher).expect("pusher");
    assert!((v[0] - 0.2).abs() < 1e-3, "pusher velocity {v:?}");
    assert!(
        after.x - before.x > 0.05,
        "bolt moved {} m (pusher travelled 0.1 m, 0.02 m of it free)",
        after.x - before.x
    );
    assert!((after.y - before.y).abs() < 0.02, "bolt veered {} m sideways", after.y - before.y);
}

/// A gripper: a palm just above the bolt's top and two fingers either side of it (0.5 mm gaps).
struct Gripper {
    palm: BodyId,
    fingers: [BodyId; 2],
    offsets: [Pose<f64>; 3],
}

impl Gripper {
    fn around(w: &mut PhysicsWorld, bolt_top: Vector3<f64>) -> Self {
        let palm_at = at(bolt_top.x, bolt_top.y, bolt_top.z + 0.001 + 0.01);
        let palm = w.add_kinematic(&[(cuboid(0.06, 0.03, 0.02), Pose::identity())], palm_at).expect("palm");
        let finger_y = BOLT_RADIUS + 0.0005 + 0.005;
        let offsets = [Pose::identity(), at(0.0, -finger_y, -0.035), at(0.0, finger_y, -0.035)];
        let finger = |w: &mut PhysicsWorld, off: &Pose<f64>| {
            w.add_kinematic(&[(cuboid(0.02, 0.01, 0.05), Pose::identity())], palm_at * off).expect("finger")
        };
        let fingers = [finger(w, &offsets[1]), finger(w, &offsets[2])];
        Self { palm, fingers, offsets }
    }

    fn move_to(&self, w: &mut PhysicsWorld, palm: Pose<f64>) {
        w.set_kinematic_target(self.palm, palm).expect("palm");
        for (f, off) in self.fingers.iter().zip(&self.offsets[1..]) {
            w.set_kinematic_target(*f, palm * off).expect("finger");
        }
    }
}

#[test]
fn attached_bolt_follows_the_gripper_up_and_falls_after_detach() {
    let mut w = world(PhysicsConfig::default());
    add_table(&mut w);
    let bolt = add_bolt(&mut w, 0.05, 0.0, 0.0);
    run(&mut w, 0.3);
    let top = pos(&w, bolt) + Vector3::new(0.0, 0.0, BOLT_LENGTH / 2.0);
    let g = Gripper::around(&mut w, top);
    w.attach(bolt, g.palm, &g.fingers).expect("attach");
    assert_eq!(w.holders_of(bolt), vec![g.palm]);
    let palm0 = w.pose(g.palm).expect("palm");
    let grip = palm0.inverse() * w.pose(bolt).expect("bolt");

    let dt = w.config().substep_s;
    let n = steps_for(&w, 1.0);
    let (mut worst_t, mut worst_r) = (0.0_f64, 0.0_f64);
    for k in 1..=n {
        let palm = at(0.0, 0.0, 0.1 * dt * k as f64) * palm0;
        g.move_to(&mut w, palm);
        w.step();
        let (et, er) = pose_error(&(w.pose(g.palm).expect("palm") * grip), &w.pose(bolt).expect("bolt"));
        worst_t = worst_t.max(et);
        worst_r = worst_r.max(er);
    }
    assert!(worst_t < 1e-3 && worst_r < 0.01, "grip slipped by {worst_t} m / {worst_r} rad");
    let lifted = pos(&w, bolt);
    assert!(lifted.z - top.z + BOLT_LENGTH / 2.0 > 0.099, "lifted to {} m", lifted.z);

    assert_eq!(w.detach(bolt), 1);
    assert!(w.holders_of(bolt).is_empty());
    run(&mut w, 0.1);
    let fallen = pos(&w, bolt);
    // Free fall for 0.1 s is 4.9 cm; the untouched fingers must not hold it up.
    assert!(lifted.z - fallen.z > 0.03, "fell only {} m in 0.1 s", lifted.z - fallen.z);
    assert_eq!(w.detach(bolt), 0, "nothing left to detach");
}

#[test]
fn box_held_by_two_holders_is_lifted_and_one_hand_keeps_it() {
    let mut w = world(PhysicsConfig::default());
    add_table(&mut w);
    let (sx, sy, sz) = (0.30, 0.20, 0.20);
    let crate_box = w
        .add_dynamic(
            &[(cuboid(sx, sy, sz), Pose::identity())],
            5.0,
            at(0.0, 0.0, TABLE_TOP + sz / 2.0),
            FRICTION,
        )
        .expect("box");
    run(&mut w, 0.3);
    let z0 = pos(&w, crate_box).z;
    // A handle-holder at each end of the box, touching its faces.
    let hz = z0 + 0.05;
    let left = w
        .add_kinematic(&[(cuboid(0.04, 0.06, 0.04), Pose::identity())], at(-(sx / 2.0 + 0.02), 0.0, hz))
        .expect("left");
    let right = w
        .add_kinematic(&[(cuboid(0.04, 0.06, 0.04), Pose::identity())], at(sx / 2.0 + 0.02, 0.0, hz))
        .expect("right");
    w.attach(crate_box, left, &[]).expect("left grasp");
    w.attach(crate_box, right, &[]).expect("right grasp");
    assert_eq!(
        w.attach(crate_box, right, &[]),
        Err(PhysicsError::AlreadyAttached { object: crate_box, holder: right })
    );
    assert_eq!(w.holders_of(crate_box), vec![left, right]);

    let (l0, r0) = (w.pose(left).expect("left"), w.pose(right).expect("right"));
    let dt = w.config().substep_s;
    for k in 1..=steps_for(&w, 1.0) {
        let up = at(0.0, 0.0, 0.1 * dt * k as f64);
        w.set_kinematic_target(left, up * l0).expect("left");
        w.set_kinematic_target(right, up * r0).expect("right");
        w.step();
    }
    let lifted = pos(&w, crate_box);
    assert!((lifted.z - z0 - 0.1).abs() < 1e-3, "box at {} m, expected {} m", lifted.z, z0 + 0.1);
    assert!(tilt(&w, crate_box) < 0.01, "box tilted {} rad", tilt(&w, crate_box));
    assert!(!w.touching(crate_box, crate_box), "a body does not touch itself");

    // Hand-over: the right hand lets go, the left one still holds the box off the table.
    assert!(w.detach_from(crate_box, right));
    assert!(!w.detach_from(crate_box, right));
    assert_eq!(w.holders_of(crate_box), vec![left]);
    run(&mut w, 0.3);
    assert!(pos(&w, crate_box).z > z0 + 0.05, "dropped to {} m with one hand still on", pos(&w, crate_box).z);
}

#[test]
fn touching_is_true_for_a_resting_bolt_and_false_for_separated_bodies() {
    let mut w = world(PhysicsConfig::default());
    let table = add_table(&mut w);
    let bolt = add_bolt(&mut w, 0.0, 0.0, 0.0);
    let far = add_bolt(&mut w, 0.3, 0.0, 0.2);
    let shelf = w.add_fixed(&[(cuboid(0.2, 0.2, 0.02), at(2.0, 0.0, 1.0))], FRICTION).expect("shelf");
    let hand =
        w.add_kinematic(&[(cuboid(0.02, 0.02, 0.02), Pose::identity())], at(0.0, 0.1, 1.2)).expect("hand");
    run(&mut w, 0.5);
    assert!(w.touching(bolt, table) && w.touching(table, bolt), "resting bolt must touch the table");
    assert!(w.distance(bolt, table).expect("distance") <= TOUCH_DISTANCE_M);
    assert!(!w.touching(bolt, shelf), "bolt and a shelf 2 m away");
    assert!(!w.touching(bolt, far) && !w.touching(hand, table), "separated bodies");
    assert!(!w.touching(bolt, bolt));
    // The second bolt was dropped from 20 cm and has landed by now.
    assert!(w.touching(far, table), "the dropped bolt is on the table after 0.5 s");
    // Kinematic against fixed: no rapier contacts, but the geometric test still sees it.
    w.teleport(hand, at(0.0, 0.2, TABLE_TOP + 0.01)).expect("teleport");
    assert!(w.touching(hand, table), "a hand resting on the table touches it");
}

#[test]
fn bad_input_is_refused_and_leaves_the_world_unchanged() {
    let bad = |c: PhysicsConfig| PhysicsWorld::new(c).err();
    let d = PhysicsConfig::default();
    assert_eq!(
        bad(PhysicsConfig { substep_s: f64::NAN, ..d }),
        Some(PhysicsError::BadConfig { field: "substep_s" })
    );
    assert_eq!(
        bad(PhysicsConfig { substep_s: 0.0, ..d }),
        Some(PhysicsError::BadConfig { field: "substep_s" })
    );
    assert_eq!(
        bad(PhysicsConfig { gravity: [0.0, 0.0, f64::INFINITY], ..d }),
        Some(PhysicsError::BadConfig { field: "gravity" })
    );
    assert_eq!(
        bad(PhysicsConfig { solver_iterations: 0, ..d }),
        Some(PhysicsError::BadConfig { field: "solver_iterations" })
    );

    let mut w = world(d);
    let table = add_table(&mut w);
    let bolt = add_bolt(&mut w, 0.0, 0.0, 0.0);
    let hand = w.add_kinematic(&[], at(0.0, 0.0, 1.0)).expect("a kinematic anchor without shapes");
    let nan = at(f64::NAN, 0.0, 0.0);
    let scaled = Pose::from_parts(
        Translation3::identity(),
        Rotation3::from_matrix_unchecked(nalgebra::Matrix3::identity() * 2.0),
    );
    let ghost = {
        let mut other = world(d);
        for _ in 0..10 {
            add_bolt(&mut other, 0.0, 0.0, 0.0);
        }
        add_bolt(&mut other, 0.0, 0.0, 0.0)
    };

    assert_eq!(w.add_dynamic(&bolt_shape(), 0.0, at(0.0, 0.0, 1.0), FRICTION), Err(PhysicsError::BadMass));
    assert_eq!(
        w.add_dynamic(&bolt_shape(), f64::NAN, at(0.0, 0.0, 1.0), FRICTION),
        Err(PhysicsError::BadMass)
    );
    assert_eq!(w.add_dynamic(&[], 1.0, at(0.0, 0.0, 1.0), FRICTION), Err(PhysicsError::NoShapes));
    assert_eq!(w.add_dynamic(&bolt_shape(), 1.0, nan, FRICTION), Err(PhysicsError::NonFinitePose));
    assert_eq!(w.add_dynamic(&bolt_shape(), 1.0, scaled, FRICTION), Err(PhysicsError::NotARotation));
    assert_eq!(w.add_dynamic(&bolt_shape(), 1.0, at(0.0, 0.0, 1.0), -1.0), Err(PhysicsError::BadMaterial));
    let shapes =
        [(cuboid(0.1, 0.1, 0.1), Pose::identity()), (Geometry::Sphere { radius: -1.0 }, Pose::identity())];
    assert_eq!(w.add_fixed(&shapes, FRICTION), Err(PhysicsError::BadShape { index: 1 }));
    let shapes = [(Geometry::Capsule { radius: 0.01, length: f64::NAN }, Pose::identity())];
    assert_eq!(w.add_kinematic(&shapes, Pose::identity()), Err(PhysicsError::BadShape { index: 0 }));
    let shapes = [(cuboid(0.1, 0.1, 0.1), nan)];
    assert_eq!(w.add_fixed(&shapes, FRICTION), Err(PhysicsError::BadShape { index: 0 }));
    assert_eq!(w.body_count(), 3, "refused bodies are not added");

    assert_eq!(
        w.set_kinematic_target(bolt, at(0.0, 0.0, 1.0)),
        Err(PhysicsError::WrongKind { body: bolt, is: BodyKind::Dynamic })
    );
    assert_eq!(w.set_kinematic_target(hand, nan), Err(PhysicsError::NonFinitePose));
    assert_eq!(w.set_kinematic_target(ghost, Pose::identity()), Err(PhysicsError::UnknownBody(ghost)));
    assert_eq!(w.teleport(ghost, Pose::identity()), Err(PhysicsError::UnknownBody(ghost)));
    assert_eq!(w.teleport(bolt, nan), Err(PhysicsError::NonFinitePose));
    assert_eq!(w.attach(table, hand, &[]), Err(PhysicsError::WrongKind { body: table, is: BodyKind::Fixed }));
    assert_eq!(w.attach(bolt, bolt, &[]), Err(PhysicsError::SelfAttachment));
    assert_eq!(w.attach(bolt, hand, &[ghost]), Err(PhysicsError::UnknownBody(ghost)));
    assert_eq!(w.attach(ghost, hand, &[]), Err(PhysicsError::UnknownBody(ghost)));
    assert!(w.holders_of(bolt).is_empty(), "refused attachments leave nothing behind");
    assert_eq!(
        w.set_material(bolt, Material { friction: 0.5, restitution: 2.0 }),
        Err(PhysicsError::BadMaterial)
    );
    assert_eq!(w.set_material(ghost, Material::with_friction(0.5)), Err(PhysicsError::UnknownBody(ghost)));
    assert_eq!(w.detach(ghost), 0);
    assert!(w.pose(ghost).is_none() && w.linear_velocity(ghost).is_none() && w.kind(ghost).is_none());
    assert!(!w.touching(ghost, table) && w.distance(hand, table).is_none(), "no shapes: no distance");
    let errors =
        [PhysicsError::UnknownBody(ghost), PhysicsError::BadShape { index: 3 }, PhysicsError::NotARotation];
    for e in errors {
        assert!(!e.to_string().is_empty());
    }

    // The world still works and nothing was quarantined.
    let rest = pos(&w, bolt);
    run(&mut w, 0.2);
    assert!((pos(&w, bolt) - rest).norm() < 1e-3);
    assert!(w.quarantined().is_empty());
    assert_eq!(w.kind(hand), Some(BodyKind::Kinematic));
}

/// A busy scene with every feature: bolts dropped and pushed, a bolt picked up and released, a
/// box lifted with two hands. Returns the world and the bodies whose poses are compared.
fn busy_scene(config: PhysicsConfig) -> (PhysicsWorld, Vec<BodyId>, Gripper, [BodyId; 2], [BodyId; 2]) {
    let mut w = world(config);
    add_table(&mut w);
    let mut bodies = Vec::new();
    for k in 0..4 {
        bodies.push(add_bolt(&mut w, -0.4 + 0.05 * k as f64, 0.2, 0.02 * k as f64));
    }
    let crate_box = w
        .add_dynamic(
            &[(cuboid(0.3, 0.2, 0.2), Pose::identity())],
            5.0,
            at(0.3, -0.2, TABLE_TOP + 0.1),
            FRICTION,
        )
        .expect("box");
    bodies.push(crate_box);
    let pusher = w
        .add_kinematic(
            &[(Geometry::Capsule { radius: 0.02, length: 0.1 }, Pose::identity())],
            at(-0.5, 0.2, 0.8),
        )
        .expect("pusher");
    bodies.push(pusher);
    let picked = add_bolt(&mut w, 0.0, 0.0, 0.0);
    bodies.push(picked);
    let g = Gripper::around(&mut w, Vector3::new(0.0, 0.0, TABLE_TOP + BOLT_LENGTH));
    let hands = [
        w.add_kinematic(
            &[(cuboid(0.04, 0.06, 0.04), Pose::identity())],
            at(0.3 - 0.17, -0.2, TABLE_TOP + 0.15),
        )
        .expect("left"),
        w.add_kinematic(
            &[(cuboid(0.04, 0.06, 0.04), Pose::identity())],
            at(0.3 + 0.17, -0.2, TABLE_TOP + 0.15),
        )
        .expect("right"),
    ];
    (w, bodies, g, hands, [picked, crate_box])
}

/// Drives the busy scene from substep `from` to `to` (exclusive), the same way every time.
fn drive(
    w: &mut PhysicsWorld,
    bodies: &[BodyId],
    g: &Gripper,
    hands: &[BodyId; 2],
    objects: &[BodyId; 2],
    from: usize,
    to: usize,
) {
    let [picked, crate_box] = *objects;
    let pusher = bodies[5];
    let dt = w.config().substep_s;
    for k in from..to {
        let t = k as f64 * dt;
        w.set_kinematic_target(pusher, at(-0.5 + 0.3 * t, 0.2, 0.8)).expect("pusher");
        if k == 100 {
            w.attach(picked, g.palm, &g.fingers).expect("pick");
            w.attach(crate_box, hands[0], &[]).expect("left");
            w.attach(crate_box, hands[1], &[]).expect("right");
        }
        if (100..300).contains(&k) {
            let up = 0.1 * (k - 100) as f64 * dt;
            g.move_to(w, at(0.0, 0.0, TABLE_TOP + BOLT_LENGTH + 0.011 + up));
            for (h, x) in hands.iter().zip([0.3 - 0.17, 0.3 + 0.17]) {
                w.set_kinematic_target(*h, at(x, -0.2, TABLE_TOP + 0.15 + up)).expect("hand");
            }
        }
        if k == 300 {
            w.detach(picked);
            w.detach_from(crate_box, hands[1]);
        }
        w.step();
    }
}

fn pose_bits(w: &PhysicsWorld, bodies: &[BodyId]) -> Vec<u64> {
    let mut bits = Vec::new();
    for &b in bodies {
        let p = w.pose(b).expect("known body");
        bits.extend(p.translation.vector.iter().map(|v| v.to_bits()));
        bits.extend(p.rotation.matrix().iter().map(|v| v.to_bits()));
        bits.extend(w.linear_velocity(b).expect("known body").iter().map(|v| v.to_bits()));
    }
    bits
}

#[test]
fn two_worlds_built_and_stepped_identically_are_bit_identical_after_500_substeps() {
    let (mut a, bodies, ga, ha, oa) = busy_scene(PhysicsConfig::default());
    let (mut b, _, gb, hb, ob) = busy_scene(PhysicsConfig::default());
    let start = pose_bits(&a, &bodies);
    drive(&mut a, &bodies, &ga, &ha, &oa, 0, 500);
    drive(&mut b, &bodies, &gb, &hb, &ob, 0, 500);
    assert_eq!(a.steps(), 500);
    let (bits_a, bits_b) = (pose_bits(&a, &bodies), pose_bits(&b, &bodies));
    assert_ne!(bits_a, start, "the scene moved");
    assert_eq!(bits_a, bits_b, "same calls, different bits");
    // The scene did what it says: the picked bolt was lifted and dropped, the box is held high.
    assert!(pos(&a, oa[1]).z > TABLE_TOP + 0.1 + 0.05, "box held by one hand");
}

#[test]
fn a_clone_steps_bit_identically_to_its_original() {
    let (mut original, bodies, g, hands, objects) = busy_scene(PhysicsConfig::default());
    let at_start = original.clone();
    // Clone mid-flight too: contacts, warm-start impulses, sleeping bolts and two grasp joints live.
    drive(&mut original, &bodies, &g, &hands, &objects, 0, 200);
    let mut copy = original.clone();
    drive(&mut original, &bodies, &g, &hands, &objects, 200, 500);
    drive(&mut copy, &bodies, &g, &hands, &objects, 200, 500);
    assert_eq!(pose_bits(&original, &bodies), pose_bits(&copy, &bodies), "clone at step 200 diverged");
    assert_eq!(copy.holders_of(objects[1]), vec![hands[0]]);

    // Reset by cloning the prepared world: the whole episode replays exactly.
    let mut replay = at_start.clone();
    drive(&mut replay, &bodies, &g, &hands, &objects, 0, 500);
    assert_eq!(pose_bits(&original, &bodies), pose_bits(&replay, &bodies), "clone at step 0 diverged");
    assert_eq!(at_start.steps(), 0, "the prepared world is untouched");
}

// ---------------------------------------------------------------------------------------------
// Measurements (ignored: they print; no timed assertions).
// ---------------------------------------------------------------------------------------------

/// Placing a bolt: carried down in a grip at 0.1 m/s until its base is `end_gap` above the table
/// (negative: the controller overshoots and presses it into the table), released, fingers opened
/// and lifted away; then 1 s of rest. Returns (height error m, tilt rad, speed m/s, worst grip
/// error m during the carry).
fn place_bolt(config: PhysicsConfig, end_gap: f64) -> (f64, f64, f64, f64) {
    let mut w = world(config);
    add_table(&mut w);
    let start_gap = 0.03;
    let bolt = add_bolt(&mut w, 0.0, 0.0, start_gap);
    let top = pos(&w, bolt) + Vector3::new(0.0, 0.0, BOLT_LENGTH / 2.0);
    let g = Gripper::around(&mut w, top);
    w.attach(bolt, g.palm, &g.fingers).expect("attach");
    let palm0 = w.pose(g.palm).expect("palm");
    let grip = palm0.inverse() * w.pose(bolt).expect("bolt");
    let dt = w.config().substep_s;
    let down = start_gap - end_gap;
    let n = (down / 0.1 / dt).round() as usize;
    let mut worst = 0.0_f64;
    for k in 1..=n {
        g.move_to(&mut w, at(0.0, 0.0, -down * k as f64 / n as f64) * palm0);
        w.step();
        worst =
            worst.max(pose_error(&(w.pose(g.palm).expect("palm") * grip), &w.pose(bolt).expect("bolt")).0);
    }
    w.detach(bolt);
    let palm1 = w.pose(g.palm).expect("palm");
    // Open the fingers 1 cm and lift everything 5 cm over 0.2 s.
    let m = (0.2 / dt).round() as usize;
    for k in 1..=m {
        let s = k as f64 / m as f64;
        let palm = at(0.0, 0.0, 0.05 * s) * palm1;
        w.set_kinematic_target(g.palm, palm).expect("palm");
        for (f, (off, side)) in g.fingers.iter().zip(g.offsets[1..].iter().zip([-1.0, 1.0])) {
            w.set_kinematic_target(*f, palm * at(0.0, side * 0.01 * s, 0.0) * off).expect("finger");
        }
        w.step();
    }
    run(&mut w, 1.0);
    let p = pos(&w, bolt);
    ((p.z - TABLE_TOP - BOLT_LENGTH / 2.0).abs(), tilt(&w, bolt), speed(&w, bolt), worst)
}

/// Dropped 5 cm: (height error m, tilt rad, speed m/s) after 1 s.
fn drop_bolt(config: PhysicsConfig) -> (f64, f64, f64) {
    let mut w = world(config);
    add_table(&mut w);
    let start = Pose::from_parts(
        Translation3::new(0.0, 0.0, TABLE_TOP + 0.05 + BOLT_LENGTH / 2.0),
        Rotation3::from_axis_angle(&Vector3::x_axis(), 0.03),
    );
    let bolt = w.add_dynamic(&bolt_shape(), BOLT_MASS, start, FRICTION).expect("bolt");
    run(&mut w, 1.0);
    let p = pos(&w, bolt);
    ((p.z - TABLE_TOP - BOLT_LENGTH / 2.0).abs(), tilt(&w, bolt), speed(&w, bolt))
}

#[test]
#[ignore = "measurement: prints bolt placement quality per substep and solver iterations"]
fn substep_sweep() {
    println!("All after 1 s at rest; place: carried down at 0.1 m/s, released 1 mm above the table");
    println!("(press: carried 1 mm into it); grip: worst bolt-to-palm error while carried (press: the");
    println!("table stops the bolt, so about the 1 mm overshoot).");
    println!(
        "substep iters | drop 5 cm: dz mm tilt mrad v mm/s | place: dz mm tilt mrad grip mm | press: dz mm tilt mrad grip mm"
    );
    for hz in [60.0, 120.0, 240.0, 480.0] {
        for iters in [1, 2, 4, 8] {
            let c =
                PhysicsConfig { substep_s: 1.0 / hz, solver_iterations: iters, ..PhysicsConfig::default() };
            let d = drop_bolt(c);
            let p = place_bolt(c, 0.001);
            let q = place_bolt(c, -0.001);
            println!(
                "1/{hz:<5} {iters:>5} | {:>13.3} {:>10.3} {:>6.2} | {:>11.3} {:>10.3} {:>7.3} | {:>11.3} {:>10.3} {:>7.3}",
                d.0 * 1e3,
                d.1 * 1e3,
                d.2 * 1e3,
                p.0 * 1e3,
                p.1 * 1e3,
                p.3 * 1e3,
                q.0 * 1e3,
                q.1 * 1e3,
                q.3 * 1e3
            );
        }
    }
}

/// A kinematic body and its base pose (the timing scene wobbles it about that pose).
type Driven = (BodyId, Pose<f64>);

/// The robot-sized scene: two 7-link arms (link 0 to 7 as capsules, 8 bodies each), two grippers
/// (palm box and two finger boxes each), 18 base, torso and wheel-module boxes and cylinders: 40
/// kinematic bodies; two bolts on a table; three fixed boxes (two tables and the floor).
///
/// `active`: the left gripper holds one bolt (attached, fingers out of contact) and the right one
/// is lowered to the table with its fingers either side of the other bolt, so its wobble pushes
/// it about; otherwise the bolts stand alone (and fall asleep).
fn robot_scene(config: PhysicsConfig, active: bool) -> (PhysicsWorld, Vec<Driven>, [BodyId; 2]) {
    let mut w = world(config);
    w.add_fixed(&[(cuboid(10.0, 10.0, 0.1), at(0.0, 0.0, -0.05))], FRICTION).expect("floor");
    add_table(&mut w);
    w.add_fixed(&[(cuboid(0.6, 0.6, 0.05), at(1.2, 0.0, 0.6))], FRICTION).expect("second table");
    let bolts = if active {
        [add_bolt(&mut w, 0.45, 0.25, 0.0), add_bolt(&mut w, 0.45, -0.25, 0.25)]
    } else {
        [add_bolt(&mut w, 0.55, 0.1, 0.0), add_bolt(&mut w, 0.55, -0.1, 0.0)]
    };
    let mut kinematic = Vec::new();
    let mut add = |w: &mut PhysicsWorld, g: Geometry, p: Pose<f64>| {
        let id = w.add_kinematic(&[(g, Pose::identity())], p).expect("link");
        kinematic.push((id, p));
        id
    };
    for side in [-1.0, 1.0] {
        for k in 0..8 {
            let p = at(0.2 + 0.03 * k as f64, side * 0.25, 1.0 + 0.08 * k as f64);
            add(&mut w, Geometry::Capsule { radius: 0.05, length: 0.1 }, p);
        }
        // The right palm goes down to the table in the active scene: its bottom 1 cm above the
        // standing bolt's top.
        let z = if active && side > 0.0 { TABLE_TOP + BOLT_LENGTH + 0.01 + 0.02 } else { 1.1 };
        let palm_at = at(0.45, side * 0.25, z);
        let palm = add(&mut w, cuboid(0.06, 0.1, 0.04), palm_at);
        let fingers = [
            add(&mut w, cuboid(0.02, 0.01, 0.05), palm_at * at(0.0, -0.03, -0.04)),
            add(&mut w, cuboid(0.02, 0.01, 0.05), palm_at * at(0.0, 0.03, -0.04)),
        ];
        if active && side < 0.0 {
            // The left bolt, between the left fingers, 1 mm below the palm.
            let held = at(0.45, -0.25, z - 0.02 - 0.001 - BOLT_LENGTH / 2.0);
            w.teleport(bolts[1], held).expect("teleport");
            w.attach(bolts[1], palm, &fingers).expect("attach");
        }
    }
    for k in 0..18 {
        let (x, y) = ((k % 6) as f64 * 0.1 - 0.6, (k / 6) as f64 * 0.2 - 0.2);
        let g = if k % 3 == 0 {
            Geometry::Cylinder { radius: 0.08, length: 0.06 }
        } else {
            cuboid(0.09, 0.15, 0.2)
        };
        add(&mut w, g, at(x, y, 0.3));
    }
    assert_eq!(kinematic.len(), 40);
    (w, kinematic, bolts)
}

#[test]
#[ignore = "measurement: prints the cost of a substep and of a 0.1 s decision step"]
fn step_cost_of_the_robot_scene() {
    println!("40 kinematic bodies all moving every substep, 2 bolts, 3 fixed boxes; one core");
    println!("scene    substep  iters | us/substep | substeps/decision | us/decision (0.1 s)");
    for active in [false, true] {
        for hz in [60.0, 120.0, 240.0, 480.0] {
            for iters in [1, 2, 4, 8] {
                let c = PhysicsConfig {
                    substep_s: 1.0 / hz,
                    solver_iterations: iters,
                    ..PhysicsConfig::default()
                };
                let (mut w, kinematic, bolts) = robot_scene(c, active);
                let dt = c.substep_s;
                let per_decision = (0.1 / dt).round() as usize;
                let step = |w: &mut PhysicsWorld, k: usize| {
                    let t = k as f64 * dt;
                    for (i, (id, p0)) in kinematic.iter().enumerate() {
                        let phase = i as f64 * 0.3;
                        let wobble = at(0.01 * (3.0 * t + phase).sin(), 0.01 * (2.0 * t + phase).cos(), 0.0)
                            * Pose::from_parts(
                                Translation3::identity(),
                                Rotation3::from_axis_angle(&Vector3::z_axis(), 0.2 * (t + phase).sin()),
                            );
                        w.set_kinematic_target(*id, wobble * p0).expect("target");
                    }
                    w.step();
                };
                // Warm up (bolts settle, buffers grow), then time 20 decision steps.
                for k in 0..per_decision * 5 {
                    step(&mut w, k);
                }
                // Best of 5 runs of 10 decision steps each (the machine is shared).
                let n = per_decision * 10;
                let mut us = f64::INFINITY;
                for run in 0..5 {
                    let t0 = Instant::now();
                    for k in 0..n {
                        step(&mut w, per_decision * (5 + 10 * run) + k);
                    }
                    us = us.min(t0.elapsed().as_secs_f64() * 1e6 / n as f64);
                }
                let scene = if active { "active" } else { "resting" };
                println!(
                    "{scene:8} 1/{hz:<5}  {iters:>5} | {us:>10.1} | {per_decision:>17} | {:>10.1}   bolt tilts {:.3} {:.3} rad",
                    us * per_decision as f64,
                    tilt(&w, bolts[0]),
                    tilt(&w, bolts[1])
                );
            }
        }
    }
    // Cloning the prepared scene: the cost of an exact episode reset.
    let (w, _, _) = robot_scene(PhysicsConfig::default(), true);
    let t0 = Instant::now();
    let mut total = 0;
    for _ in 0..100 {
        total += std::hint::black_box(w.clone()).body_count();
    }
    println!(
        "clone of the scene: {:.1} us ({total} bodies cloned)",
        t0.elapsed().as_secs_f64() * 1e6 / 100.0
    );
}
