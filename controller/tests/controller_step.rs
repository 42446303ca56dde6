//! `Controller::step`: input validation and its fault codes, decimation, the IK hand-over in
//! closed loop, the golden determinism hash over 10,000 cycles, and garbage frames.

use marc_controller::base::{SHIPPED_WHEELS, twist_of};
use marc_controller::frames::{FRAME_OBSTACLES, Faults, SensorFrame};
use marc_controller::phase::{Phase, Side};
use marc_controller::safety::FilterConfig;
use marc_controller::selftest;
use marc_controller::task::TaskId;
use marc_controller::{CommandFrame, Controller};
use marc_ik::{ArmModel, LEFT_ARM, ToolFrame};
use proptest::prelude::*;

mod support {
    pub mod bundle_fixture;
    #[path = "../../../tests/support/seeded_rng.rs"]
    pub mod seeded_rng;
}
use support::bundle_fixture::OwnedBundle;

/// The committed bundles the golden hashes (and the firmware example) use.
const GOLDEN_TWO_ARM: &[u8] = include_bytes!("data/golden-bolt-pick-place.bundle");
const GOLDEN_BOX: &[u8] = include_bytes!("data/golden-box-transport.bundle");
const GOLDEN_SEEDS: [(TaskId, u64); 2] =
    [(TaskId::BoltPickPlace, 0x601D_0001), (TaskId::BoxTransport, 0x601D_0004)];

fn left() -> ArmModel<f32> {
    ArmModel::new(&LEFT_ARM).expect("arm")
}

fn controller(bytes: &[u8]) -> Controller<'_> {
    Controller::from_bytes(bytes).expect("bundle")
}

#[test]
fn committed_golden_bundles_are_the_seeded_fixtures() {
    // The files are reproducible from their seeds (regenerate: MARC_WRITE_GOLDEN=1).
    for ((task, seed), committed) in GOLDEN_SEEDS.into_iter().zip([GOLDEN_TWO_ARM, GOLDEN_BOX]) {
        let bytes = OwnedBundle::seeded(task, seed).to_bytes();
        if std::env::var_os("MARC_WRITE_GOLDEN").is_some() {
            let path = format!("{}/tests/data/golden-{}.bundle", env!("CARGO_MANIFEST_DIR"), task.name());
            std::fs::write(&path, &bytes).expect("write");
        }
        assert!(bytes == committed, "{task}: the committed bundle differs from its seeded fixture");
    }
}

#[test]
fn clean_stream_has_no_faults_and_policies_run_every_decimation() {
    for bytes in [GOLDEN_TWO_ARM, GOLDEN_BOX] {
        let mut c = controller(bytes);
        let mut frame = selftest::first_frame(c.task(), &left());
        for k in 0..300u32 {
            let cmd = c.step(&frame);
            assert_eq!(cmd.status.faults, Faults::NONE, "cycle {k}: {:?}", cmd.status);
            assert_eq!(cmd.status.policy_step, k % 10 == 0, "cycle {k}");
            assert_eq!(cmd.sequence, frame.sequence);
            assert!(
                cmd.arm_q_target.iter().flatten().chain(cmd.arm_qdot.iter().flatten()).all(|x| x.is_finite())
            );
            let arm = left();
            for (q, (lo, hi)) in
                cmd.arm_q_target[0].iter().zip(arm.lower_limits().iter().zip(arm.upper_limits()))
            {
                assert!(q >= lo && q <= hi, "cycle {k}: joint target {q} outside [{lo}, {hi}]");
            }
            frame.arm_q = cmd.arm_q_target;
            frame.sequence += 1;
            frame.timestamp_us += 10_000;
        }
    }
}

/// One good frame, then `bad`: the answer is the hold command with exactly `fault`.
fn assert_hold(edit: impl Fn(&mut SensorFrame, &SensorFrame), fault: Faults) {
    let mut c = controller(GOLDEN_TWO_ARM);
    let first = selftest::first_frame(c.task(), &left());
    let good = c.step(&first);
    assert!(good.status.faults.is_empty());
    let mut next = first;
    next.arm_q = good.arm_q_target;
    next.sequence += 1;
    next.timestamp_us += 10_000;
    let mut bad = next;
    edit(&mut bad, &first);
    let cmd = c.step(&bad);
    assert_eq!(cmd.status.faults, fault, "{:?}", cmd.status);
    assert_eq!(cmd.arm_qdot, [[0.0; 7]; 2], "hold commands no motion");
    assert_eq!(cmd.status.filter_outcome, 4);
    assert!(cmd.arm_q_target.iter().flatten().all(|x| x.is_finite()), "never a NaN target");
    // The next good frame is accepted again (input faults do not latch, and a refused frame
    // does not move the gate's reference). The object test compares successive frames: after
    // an object glitch the good frame jumps back, and the one after it is accepted.
    let mut after = next;
    after.sequence += 1;
    after.timestamp_us += 10_000;
    if fault == Faults::OBJECT_JUMP {
        assert_eq!(c.step(&after).status.faults, Faults::OBJECT_JUMP);
        after.sequence += 1;
        after.timestamp_us += 10_000;
    }
    let cmd = c.step(&after);
    assert_eq!(cmd.status.faults, Faults::NONE, "after {fault:?}: {:?}", cmd.status);
}

#[test]
fn bad_frames_give_the_hold_command_and_their_fault() {
    assert_hold(|f, _| f.arm_q[0][2] = f32::NAN, Faults::NON_FINITE_INPUT);
    assert_hold(|f, _| f.objects[1].rotation[0] = f32::INFINITY, Faults::NON_FINITE_INPUT);
    assert_hold(|f, _| f.targets[0][0] = f32::NAN, Faults::NON_FINITE_INPUT);
    assert_hold(|f, _| f.arm_q[1][1] = 2.2, Faults::JOINT_OUT_OF_RANGE);
    assert_hold(|f, p| f.sequence = p.sequence, Faults::SEQUENCE_NOT_INCREASING);
    assert_hold(|f, p| f.timestamp_us = p.timestamp_us, Faults::STALE_TIMESTAMP);
    assert_hold(|f, p| f.timestamp_us = p.timestamp_us + 40_000, Faults::TIMESTAMP_JUMP);
    assert_hold(|f, p| f.sequence = p.sequence + 3, Faults::SEQUENCE_JUMP);
    assert_hold(|f, _| f.arm_qdot[1][4] = 1e30, Faults::JOINT_SPEED_IMPLAUSIBLE);
    assert_hold(|f, _| f.objects[0].position[0] += 0.5, Faults::OBJECT_JUMP);
    assert_hold(|f, _| f.obstacle_count = FRAME_OBSTACLES as u8 + 1, Faults::BAD_OBSTACLE);
    assert_hold(|f, _| f.obstacles[0].half_extents[1] = -0.1, Faults::BAD_OBSTACLE);
    // Several at once are all reported.
    assert_hold(
        |f, p| {
            f.sequence = p.sequence;
            f.arm_q[0][0] = f32::NAN;
        },
        Faults::SEQUENCE_NOT_INCREASING.union(Faults::NON_FINITE_INPUT),
    );
}

#[test]
fn after_a_jump_the_stream_re_anchors() {
    let mut c = controller(GOLDEN_TWO_ARM);
    let mut f = selftest::first_frame(c.task(), &left());
    assert!(c.step(&f).status.faults.is_empty());
    // 200 ms of lost frames: one held cycle (the gate re-anchors on the second frame of the
    // resumed stream), then the stream goes on from the new time.
    f.sequence += 20;
    f.timestamp_us += 200_000;
    assert_eq!(c.step(&f).status.faults, Faults::TIMESTAMP_JUMP);
    f.sequence += 1;
    f.timestamp_us += 10_000;
    assert_eq!(c.step(&f).status.faults, Faults::NONE);
    // An object that really moved (put down elsewhere): held once, then accepted.
    f.sequence += 1;
    f.timestamp_us += 10_000;
    f.objects[1].position[1] += 0.3;
    assert_eq!(c.step(&f).status.faults, Faults::OBJECT_JUMP);
    f.sequence += 1;
    f.timestamp_us += 10_000;
    assert_eq!(c.step(&f).status.faults, Faults::NONE);
    // A stale or out-of-order frame does not move the reference.
    let good = f;
    f.timestamp_us -= 5_000;
    f.sequence += 1;
    assert_eq!(c.step(&f).status.faults, Faults::STALE_TIMESTAMP);
    let mut next = good;
    next.sequence += 2;
    next.timestamp_us += 10_000;
    assert_eq!(c.step(&next).status.faults, Faults::NONE);
}

#[test]
fn the_ik_phase_brings_the_fingertips_to_the_object_then_closes() {
    let arm = left();
    let mut c = controller(GOLDEN_TWO_ARM);
    let mut frame = selftest::first_frame(c.task(), &arm);
    let bolt = frame.objects[0].position;
    let mut cmd: CommandFrame = c.step(&frame);
    assert_eq!(c.phase(Side::Left), Phase::Grasp, "5 cm ahead on the axis: IK takes over");
    let mut closed_at = None;
    for k in 1..400u32 {
        frame.arm_q = cmd.arm_q_target;
        frame.sequence += 1;
        frame.timestamp_us += 10_000;
        cmd = c.step(&frame);
        assert!(cmd.status.faults.is_empty(), "cycle {k}: {:?}", cmd.status);
        if cmd.gripper_closed[0] && closed_at.is_none() {
            closed_at = Some(k);
            let tip = arm.forward(&cmd.arm_q_target[0], ToolFrame::Fingertips).translation.vector;
            let d =
                ((tip.x - bolt[0]).powi(2) + (tip.y - bolt[1]).powi(2) + (tip.z - bolt[2]).powi(2)).sqrt();
            assert!(d < 0.002, "fingertips {d} m from the bolt when the gripper closes");
        }
        if c.phase(Side::Left) == Phase::Transport {
            let closed = closed_at.expect("closed before transport");
            // 5 cm at 0.10 m/s = 50 cycles, then 20 cycles of closing.
            assert!((45..=60).contains(&closed), "closed at cycle {closed}");
            assert!(k >= closed + 20, "transport after {k} cycles, closing began at {closed}");
            return;
        }
    }
    panic!("never reached transport: {:?}", c.phase(Side::Left));
}

/// The committed hashes of 10,000 cycles: if the controller's arithmetic changes, these change
/// (and must be re-committed deliberately). The firmware example computes the same on the
/// Cortex-M4F.
const GOLDEN_HASHES: [u64; 2] = [0xce5c_3389_3a3b_e301, 0x91d2_3e03_8f27_77c2];

#[test]
fn golden_10k_cycle_hash() {
    let arm = left();
    let mut hashes = [0u64; 2];
    for (h, bytes) in hashes.iter_mut().zip([GOLDEN_TWO_ARM, GOLDEN_BOX]) {
        let mut c = controller(bytes);
        // What the run exercised (so the hash covers the paths that matter).
        let (mut faulted, mut phases, mut interventions, mut decisions) = (Vec::new(), [0u32; 11], 0, 0);
        let mut fastest_base = [0.0f32; 3];
        *h = selftest::run_observed(&mut c, &arm, 10_000, 10_000, |k, cmd| {
            if cmd.status.faults.forces_hold() {
                faulted.push(k);
            }
            phases[cmd.status.phases[0] as usize] += 1;
            interventions += cmd.status.intervened as u32;
            decisions += cmd.status.policy_step as u32;
            let twist = twist_of(&SHIPPED_WHEELS, &cmd.wheels);
            for (f, v) in fastest_base.iter_mut().zip(twist) {
                *f = f.max(v.abs());
            }
        });
        // The wheels go through the safety filter: the base twist never exceeds its speed box
        // (0.5 m/s, 0.5 m/s, 1 rad/s), though the policy asks for up to 1.5 m/s.
        let bound = FilterConfig::<f32>::default_100hz().base_speed;
        for (f, b) in fastest_base.iter().zip(bound) {
            assert!(*f <= b * 1.001, "base twist {fastest_base:?} beyond {bound:?}");
        }
        if c.task() == TaskId::BoxTransport {
            assert!(fastest_base[0] > 0.1, "the base moved: {fastest_base:?}");
        }
        assert_eq!(
            faulted,
            vec![selftest::NAN_CYCLE, selftest::REPEAT_CYCLE],
            "the two bad frames, no other"
        );
        println!(
            "left-arm cycles per phase {phases:?}, {interventions} filter interventions, {decisions} decisions"
        );
        let after_grasp = if c.task() == TaskId::BoxTransport { Phase::AwaitLift } else { Phase::Transport };
        assert!(phases[Phase::Grasp.code() as usize] > 0 && phases[after_grasp.code() as usize] > 0);
        assert!(interventions > 0 && decisions >= 999);
        // Reset gives the same run again.
        c.reset();
        assert_eq!(selftest::run(&mut c, &arm, 10_000, 10_000), *h, "reset is a full reset");
    }
    println!("golden hashes: {:#018x} {:#018x}", hashes[0], hashes[1]);
    assert_eq!(hashes, GOLDEN_HASHES, "golden hashes changed: {:#018x} {:#018x}", hashes[0], hashes[1]);
}

fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -3.0f32..3.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(-1e30f32),
        1 => any::<f32>(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]

    /// Garbage frames after a good start: never a panic, never a non-finite command; a fault
    /// whenever the frame had a non-finite number.
    #[test]
    fn garbage_frames_never_panic(values in proptest::collection::vec(any_f32(), 80), seq in any::<u32>(), t in any::<u64>(), count in any::<u8>()) {
        let mut c = controller(GOLDEN_BOX);
        let first = selftest::first_frame(c.task(), &left());
        let _ = c.step(&first);
        let mut f = first;
        let mut it = values.iter().copied().cycle();
        for q in f.arm_q.iter_mut().flatten().chain(f.arm_qdot.iter_mut().flatten()).chain(f.wheels.iter_mut()) {
            *q = it.next().unwrap_or(0.0);
        }
        for o in f.objects.iter_mut() {
            for x in o.position.iter_mut().chain(o.rotation.iter_mut()) {
                *x = it.next().unwrap_or(0.0);
            }
        }
        for x in f.obstacles.iter_mut().flat_map(|o| o.center.iter_mut().chain(o.half_extents.iter_mut())) {
            *x = it.next().unwrap_or(0.0);
        }
        f.sequence = seq;
        f.timestamp_us = t;
        f.obstacle_count = count;
        let non_finite = f.arm_q.iter().flatten().chain(f.arm_qdot.iter().flatten()).any(|x| !x.is_finite());
        for _ in 0..3 {
            let cmd = c.step(&f);
            prop_assert!(cmd.arm_q_target.iter().flatten().chain(cmd.arm_qdot.iter().flatten()).chain(cmd.wheels.iter()).all(|x| x.is_finite()));
            if non_finite {
                prop_assert!(cmd.status.faults.contains(Faults::NON_FINITE_INPUT));
                prop_assert_eq!(cmd.arm_qdot, [[0.0; 7]; 2]);
            }
            f.sequence = f.sequence.wrapping_add(1);
            f.timestamp_us = f.timestamp_us.wrapping_add(10_000);
        }
    }
}

#[test]
fn wire_sizes_are_known_at_compile_time() {
    const { assert!(SensorFrame::MAX_WIRE_SIZE > 0 && CommandFrame::MAX_WIRE_SIZE > 0) };
    let mut buf = [0u8; SensorFrame::MAX_WIRE_SIZE];
    let f = selftest::first_frame(TaskId::BoltPickPlace, &left());
    let used = postcard::to_slice(&f, &mut buf).expect("fits").len();
    assert!(used <= SensorFrame::MAX_WIRE_SIZE);
    let back: SensorFrame = postcard::from_bytes(&buf[..used]).expect("decode");
    assert_eq!(back, f);
    println!(
        "sensor frame ≤ {} bytes, command frame ≤ {} bytes",
        SensorFrame::MAX_WIRE_SIZE,
        CommandFrame::MAX_WIRE_SIZE
    );
}

/// Task 4: both fingertips 8 cm from handles that lie beyond a grasp from above (the arms
/// stretched, elbows nearly straight, as the shipped policies bring them; joint values from
/// the dynamic evaluation's seed 1,000,009 at 1.24 s): no grasp begins; the arms rise and hold,
/// the base drives towards the handles, and once they are within reach (the stream moves them
/// back by the base's motion) both grasps begin and the base stops.
#[test]
fn box_base_closes_in_on_handles_out_of_reach() {
    use marc_controller::base::{SHIPPED_WHEELS, twist_of};
    let mut c = controller(GOLDEN_BOX);
    let arms = [left(), ArmModel::new(&marc_ik::RIGHT_ARM).expect("arm")];
    let mut frame = selftest::first_frame(TaskId::BoxTransport, &arms[0]);
    frame.obstacle_count = 0;
    frame.arm_q =
        [[0.03, 2.07, -0.07, 0.11, 2.58, -0.74, -1.84], [0.04, 2.06, 0.85, 0.04, -1.69, 0.81, 2.62]];
    for (t, (arm, q)) in frame.targets.iter_mut().zip(arms.iter().zip(frame.arm_q.iter())) {
        let p = arm.forward(q, ToolFrame::Fingertips).translation.vector;
        *t = [p.x + 0.07, p.y, p.z - 0.03];
    }
    let handle_z = frame.targets.map(|t| t[2]);
    let (mut drove, mut grasp_at) = (0.0f32, None);
    for k in 0..1000u32 {
        let cmd = c.step(&frame);
        assert!(cmd.status.faults.is_empty(), "cycle {k}: {:?}", cmd.status);
        let twist = twist_of(&SHIPPED_WHEELS, &cmd.wheels);
        if grasp_at.is_none() && cmd.status.phases == [Phase::Approach.code(); 2] {
            // The pre-grasp search solves one IK problem a cycle, three an arm: it has found
            // a grasp out of reach within six cycles, and the base waits until then.
            assert!(c.box_closing() || k < 6, "cycle {k}: closing in within six cycles");
            // Towards the middle of the handles, without turning (before, the wheel policy
            // drives the base).
            let [l, r] = frame.targets;
            let (mx, my) = (0.5 * (l[0] + r[0]), 0.5 * (l[1] + r[1]));
            assert!(
                !c.box_closing() || (twist[0] * my - twist[1] * mx).abs() < 1e-3 && twist[2].abs() < 1e-3,
                "cycle {k}: {twist:?}"
            );
            if c.box_closing() && twist[0] > 0.0 {
                // The base moves only with both fingertips raised above their handles.
                for ((arm, q), z) in arms.iter().zip(frame.arm_q.iter()).zip(handle_z) {
                    let tip = arm.forward(q, ToolFrame::Fingertips).translation.vector;
                    assert!(tip.z > z + 0.09, "cycle {k}: tip {tip:?} over a handle at {z}");
                }
            }
        } else {
            let first = *grasp_at.get_or_insert(k);
            if k == first {
                assert_eq!(cmd.status.phases, [Phase::Grasp.code(); 2], "cycle {k}: both grasp together");
            }
            assert!(!cmd.status.phases.contains(&Phase::Hold.code()), "cycle {k}: {:?}", cmd.status);
            assert_eq!(twist, [0.0; 3], "cycle {k}: the base stops");
        }
        // The base's motion brings the handles closer in the base frame.
        let (dx, dy) = (twist[0] * 0.01, twist[1] * 0.01);
        drove += libm::sqrtf(dx * dx + dy * dy);
        for t in frame.targets.iter_mut() {
            t[0] -= dx;
            t[1] -= dy;
        }
        frame.arm_q = cmd.arm_q_target;
        frame.arm_qdot = cmd.arm_qdot;
        frame.sequence += 1;
        frame.timestamp_us += 10_000;
    }
    assert!(grasp_at.is_some(), "a grasp began");
    assert!(drove > 0.02 && drove < 0.75, "drove {drove} m");
    println!("grasp at cycle {grasp_at:?} after {drove:.3} m");
}

/// How the right arm's place went in [`place_in_closed_loop`].
struct PlaceRun {
    /// The bolt when the gripper began to open, or `None` when it never did.
    released: Option<marc_controller::frames::WirePose>,
    /// The bolt's target.
    target: [f32; 3],
    /// Joint 5's travel in Place, rad.
    q5_travel: f32,
    /// The most any joint travelled in Place, rad.
    most_travel: f32,
    /// The cycle Place began.
    place_from: Option<u32>,
}

/// A seeded bundle for `task` whose policies barely move the arms (action scale 1e-9): the
/// phase machine's lines do the moving.
fn still_policies(task: TaskId, seed: u64) -> Vec<u8> {
    let mut fixture = OwnedBundle::seeded(task, seed);
    for agent in fixture.agents.iter_mut() {
        let n = agent.action_scale.len() / 4;
        agent.action_scale = support::bundle_fixture::le_bytes(&vec![1e-9; n]);
    }
    fixture.to_bytes()
}

/// The right arm of `task` at `q_right` holding its bolt `bolt` (position, quaternion) for
/// `target`, in a kinematic closed loop with the policies' actions scaled to nothing (the arms
/// hold still under them); task 2's left arm first sets its plate down 3 cm ahead of its
/// fingertips and backs off (the bolt waits for it), task 1's left arm has its bolt out of
/// reach. Held objects follow their fingertips from the grasp on; no obstacles.
fn place_in_closed_loop(
    task: TaskId,
    q_right: [f32; 7],
    bolt: ([f32; 3], [f32; 4]),
    target: [f32; 3],
) -> PlaceRun {
    use marc_controller::task::observation::quaternion_of;
    let bytes = still_policies(task, 0x601D_0002);
    let mut c = controller(&bytes);
    let arms = [left(), ArmModel::new(&marc_ik::RIGHT_ARM).expect("arm")];
    let mut frame = selftest::first_frame(task, &arms[0]);
    frame.obstacle_count = 0;
    frame.arm_q[1] = q_right;
    let tip = arms[0].forward(&frame.arm_q[0], ToolFrame::Fingertips).translation.vector;
    let (plate, plate_target) = if task == TaskId::BeamPlate {
        ([tip.x, tip.y, tip.z], [tip.x + 0.03, tip.y, tip.z - 0.02])
    } else {
        ([tip.x, tip.y + 1.0, tip.z], [tip.x, tip.y + 1.0, tip.z])
    };
    frame.objects[0].position = plate;
    frame.objects[0].rotation = [1.0, 0.0, 0.0, 0.0];
    (frame.objects[1].position, frame.objects[1].rotation) = bolt;
    frame.targets = [plate_target, target];
    let mut held: [Option<marc_ik::Pose<f32>>; 2] = [None, None];
    let mut run = PlaceRun { released: None, target, q5_travel: 0.0, most_travel: 0.0, place_from: None };
    let mut travel = [0.0f32; 7];
    for k in 0..1500u32 {
        let cmd = c.step(&frame);
        assert!(cmd.status.faults.is_empty(), "cycle {k}: {:?}", cmd.status);
        let phases = cmd.status.phases;
        if phases[1] == Phase::Place.code() {
            run.place_from.get_or_insert(k);
            for (t, (a, b)) in travel.iter_mut().zip(cmd.arm_q_target[1].iter().zip(frame.arm_q[1].iter())) {
                *t += (a - b).abs();
            }
        }
        if phases[1] == Phase::Release.code() {
            run.released = Some(frame.objects[1]);
            break;
        }
        frame.arm_q = cmd.arm_q_target;
        frame.arm_qdot = cmd.arm_qdot;
        frame.sequence += 1;
        frame.timestamp_us += 10_000;
        for a in 0..2 {
            let holds = [Phase::Transport, Phase::Place].iter().any(|p| p.code() == phases[a]);
            let tip = arms[a].forward(&frame.arm_q[a], ToolFrame::Fingertips);
            let o = &mut frame.objects[a];
            if !holds {
                held[a] = None;
                continue;
            }
            let [w, x, y, z] = o.rotation;
            let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            let object =
                marc_ik::pose::pose(*r.to_rotation_matrix().matrix(), nalgebra::Vector3::from(o.position));
            let relative = *held[a].get_or_insert(tip.inverse() * object);
            let now = tip * relative;
            let p = now.translation.vector;
            o.position = [p.x, p.y, p.z];
            o.rotation = quaternion_of(now.rotation.matrix());
        }
    }
    run.q5_travel = travel[4];
    run.most_travel = travel.iter().fold(0.0f32, |m, &t| m.max(t));
    run
}

impl PlaceRun {
    /// The bolt was let go upright within 1 cm of its target.
    fn assert_placed(&self) {
        use marc_controller::task::predicates::axis_of;
        let from = self.place_from.expect("the right arm reached Place");
        let bolt = self.released.unwrap_or_else(|| panic!("no release (Place from cycle {from})"));
        let [ax, ay, az] = axis_of(bolt.rotation);
        let [tx, ty, tz] = self.target;
        let [x, y, z] = bolt.position;
        assert!(az.abs() > libm::cosf(0.1), "let go tilted: axis [{ax}, {ay}, {az}]");
        assert!(
            libm::hypotf(x - tx, y - ty) < 0.01 && (z - tz).abs() < 0.01,
            "let go at {:?}",
            bolt.position
        );
    }
}

/// Task 2: the right arm carries its bolt tilted 1.2 rad with the wrist at its singularity
/// (q6 near 0) and joint 5 at its limit, as the shipped policy brings it (the right arm's
/// joints, the bolt and its hole from the sensor frame of the dynamic evaluation's seed
/// 1,000,025 at 4.75 s, `marc trace --task beam-plate --seed 1000025`, its
/// first row with `phase_r == place`; there the place line swung the wrist
/// and the bolt pushed the plate off the beam). The left arm sets its plate down and backs
/// off, then the bolt goes to above its hole in joint space, and down: it is let go upright
/// over the hole, joint 5 having turned the short way.
#[test]
fn task_2_bolt_at_the_wrist_singularity_goes_above_its_hole_first() {
    let bolt = ([0.9251391, -0.08941061, 0.6364507], [0.30824187, -0.096205406, -0.5581005, 0.7643659]);
    let tilt = libm::acosf(marc_controller::task::predicates::axis_of(bolt.1)[2].abs());
    assert!((tilt - 1.2).abs() < 0.1, "bolt tilt {tilt}");
    let q = [-0.8141683, 1.7419127, 1.0161455, -1.5120118, -2.9669871, -0.0893246, -1.891274];
    let run = place_in_closed_loop(TaskId::BeamPlate, q, bolt, [0.93, -0.01, 0.61]);
    run.assert_placed();
    // Without the detour the place line turns joint 5 the long way round (measured: 4.84 rad,
    // with it 1.62).
    assert!(run.q5_travel < 3.0, "joint 5 travelled {} rad", run.q5_travel);
    println!("Place from cycle {:?}, joint 5 travelled {:.2} rad", run.place_from, run.q5_travel);
}

/// Task 1: the right arm carries its bolt upside down (2.3 rad off upright) with joints 2 and
/// 7 at their margins, 9 cm from its target (the sensor frame of the dynamic evaluation's seed
/// 1,000,028 at 4.34 s, `marc trace --task bolt-pick-place --seed 1000028`,
/// its first row with `phase_r == place`; there no checked place line could
/// be followed, the line as chosen swung the bolt into the table and the IK failed). The
/// bolt goes to above its target in joint space, and down: it is let go upright on it.
#[test]
fn task_1_bolt_with_no_followable_line_goes_above_its_target_first() {
    let bolt = ([0.8840539, -0.03835857, 0.60777664], [0.14370675, 0.63200366, 0.6679151, -0.36579928]);
    let q = [-0.8536769, 2.042659, 0.92461634, -1.5356218, 1.6575264, 0.52225626, 3.026906];
    let run = place_in_closed_loop(TaskId::BoltPickPlace, q, bolt, [0.93, -0.12, 0.6]);
    run.assert_placed();
    println!("Place from cycle {:?}, most joint travel {:.2} rad", run.place_from, run.most_travel);
}

/// Task 2: an arm approaching its bolt on the table has the policy's joint speeds capped at
/// `APPROACH_SLOW_SPEED_RAD_S` within `APPROACH_SLOW_DISTANCE_M` of it; farther away it moves
/// as fast as its policy asks.
#[test]
fn task_2_approach_slows_near_the_bolt() {
    use marc_controller::motion::grasp::{APPROACH_SLOW_DISTANCE_M, APPROACH_SLOW_SPEED_RAD_S};
    let mut fixture = OwnedBundle::seeded(TaskId::BeamPlate, 0x601D_0003);
    // Actions up to each joint's speed limit over the decision period, the output layer's
    // biases (its last parameters) large: the policy asks for nearly full speed everywhere.
    let decision = fixture.control_period_s * fixture.decimation as f32;
    for (agent, spec) in fixture.agents.iter_mut().zip([&marc_ik::LEFT_ARM, &marc_ik::RIGHT_ARM]) {
        let scale: Vec<f32> = spec.joints.iter().map(|j| j.velocity as f32 * decision).collect();
        agent.action_scale = support::bundle_fixture::le_bytes(&scale);
        let n = agent.params.len();
        agent.params.truncate(n - 4 * scale.len());
        agent.params.extend(support::bundle_fixture::le_bytes(&vec![3.0; scale.len()]));
    }
    let bytes = fixture.to_bytes();
    let right = ArmModel::new(&marc_ik::RIGHT_ARM).expect("arm");
    let fastest = |bolt_behind_m: f32| {
        let mut c = controller(&bytes);
        let mut frame = selftest::first_frame(TaskId::BeamPlate, &left());
        frame.obstacle_count = 0;
        // The bolt behind the right gripper (not aligned with it: no grasp begins).
        let tip = right.forward(&frame.arm_q[1], ToolFrame::Fingertips);
        let p = tip.translation.vector - tip.rotation.matrix().column(2) * bolt_behind_m;
        frame.objects[1].position = [p.x, p.y, p.z];
        let cmd = c.step(&frame);
        assert!(cmd.status.faults.is_empty(), "{:?}", cmd.status);
        assert_eq!(cmd.status.phases[1], Phase::Approach.code());
        cmd.arm_qdot[1].iter().fold(0.0f32, |m, v| m.max(v.abs()))
    };
    let near = fastest(0.8 * APPROACH_SLOW_DISTANCE_M);
    let far = fastest(4.0 * APPROACH_SLOW_DISTANCE_M);
    assert!(near <= APPROACH_SLOW_SPEED_RAD_S + 1e-5, "near: {near} rad/s");
    assert!(far > APPROACH_SLOW_SPEED_RAD_S, "far: {far} rad/s");
    println!("fastest joint near {near:.3}, far {far:.3} rad/s");
}

/// What [`receive_in_closed_loop`] saw of the right arm's receive.
struct ReceiveRun {
    /// Cycle the right arm entered Receive.
    receive_from: Option<u32>,
    /// Right fingertips to the grasp point when Receive began, and the most during it, m.
    start_distance: f32,
    most_distance: f32,
    /// Right fingertips to the grasp point in each cycle the right gripper was commanded
    /// closed during Receive, m.
    closed_at: Vec<f32>,
    /// Cycle the right arm left Receive for Transport.
    received_at: Option<u32>,
    /// Whether the left gripper was ever commanded open.
    left_let_go: bool,
    /// The right fingertip frame in each cycle of Receive.
    right_tips: Vec<marc_ik::Pose<f32>>,
    /// The right arm's joint 7 when Receive began, rad.
    receive_q7: f32,
    /// After the receipt (see [`AfterReceipt`]), each cycle: the left arm's phase code, the
    /// right fingertips to the left ones (m) and the right arm's joint 7 (rad).
    after: Vec<(u8, f32, f32)>,
}

/// What [`receive_in_closed_loop`] does after the receipt: `cycles` more cycles, and once the
/// left arm is Done its joint 1 turns by `left_swing_rad` over 100 cycles (the left gripper
/// moves away from the bolt, as a policy's transport takes the bolt away from it; the test's
/// policies keep the right arm still).
#[derive(Clone, Copy)]
struct AfterReceipt {
    cycles: u32,
    left_swing_rad: f32,
}

/// Task 3 in closed loop (the joints where the command puts them), from the recorded right
/// arm `q_right` and the bolt as the left gripper holds it (`bolt`: position, quaternion),
/// the left arm `q_left` holding it: the left arm grasps (its fingertips at the bolt already)
/// and offers it, the right arm receives it. With `shift`, the bolt is moved by that much
/// (m) 10 cycles into the receive (the line's goal is stale from then on).
fn receive_in_closed_loop(
    q_left: [f32; 7],
    q_right: [f32; 7],
    bolt: ([f32; 3], [f32; 4]),
    shift: Option<[f32; 3]>,
    after: Option<AfterReceipt>,
) -> ReceiveRun {
    use marc_controller::task::predicates::{RECEIVE_GRASP_OFFSET_M, bolt_axis_point};
    const SHIFT_AFTER_CYCLES: u32 = 10;
    let task = TaskId::BoltHandover;
    let bytes = still_policies(task, 0x601D_0005);
    let mut c = controller(&bytes);
    let arms = [left(), ArmModel::new(&marc_ik::RIGHT_ARM).expect("arm")];
    let mut frame = selftest::first_frame(task, &arms[0]);
    frame.obstacle_count = 0;
    frame.arm_q = [q_left, q_right];
    (frame.objects[0].position, frame.objects[0].rotation) = bolt;
    frame.targets = [[0.7, 0.0, 0.8], [0.82, -0.34, 0.6]];
    let grasp_distance = |frame: &SensorFrame| {
        let left_tip = arms[0].forward(&frame.arm_q[0], ToolFrame::Fingertips).translation.vector;
        let right_tip = arms[1].forward(&frame.arm_q[1], ToolFrame::Fingertips).translation.vector;
        let [cx, cy, cz] = frame.objects[0].position;
        let away = [2.0 * cx - left_tip.x, 2.0 * cy - left_tip.y, 2.0 * cz - left_tip.z];
        let p = bolt_axis_point(
            frame.objects[0].position,
            frame.objects[0].rotation,
            away,
            RECEIVE_GRASP_OFFSET_M,
        );
        (right_tip - nalgebra::Vector3::from(p)).norm()
    };
    let mut run = ReceiveRun {
        receive_from: None,
        start_distance: 0.0,
        most_distance: 0.0,
        closed_at: Vec::new(),
        received_at: None,
        left_let_go: false,
        right_tips: Vec::new(),
        receive_q7: 0.0,
        after: Vec::new(),
    };
    let mut swung = 0u32;
    for k in 0..1500u32 {
        // The left arm's joint 1 this cycle, on top of its command, rad.
        let mut swing = 0.0;
        let cmd = c.step(&frame);
        assert!(cmd.status.faults.is_empty(), "cycle {k}: {:?}", cmd.status);
        let right = cmd.status.phases[1];
        run.left_let_go |= !cmd.gripper_closed[0] && run.receive_from.is_some();
        if right == Phase::Receive.code() {
            if run.receive_from.is_none() {
                run.receive_from = Some(k);
                run.start_distance = grasp_distance(&frame);
                run.receive_q7 = frame.arm_q[1][6];
            }
            // The line has begun (after its check, a cycle or two) and heads for the bolt.
            if let Some([dx, dy, dz]) = shift
                && run.receive_from == Some(k.saturating_sub(SHIFT_AFTER_CYCLES))
            {
                let [x, y, z] = frame.objects[0].position;
                frame.objects[0].position = [x + dx, y + dy, z + dz];
            }
            run.right_tips.push(arms[1].forward(&frame.arm_q[1], ToolFrame::Fingertips));
            let d = grasp_distance(&frame);
            run.most_distance = run.most_distance.max(d);
            if cmd.gripper_closed[1] {
                run.closed_at.push(d);
            }
        } else if let Some(at) = run.received_at {
            let Some(a) = after.filter(|a| k < at + a.cycles) else { break };
            let tips =
                [0, 1].map(|i| arms[i].forward(&frame.arm_q[i], ToolFrame::Fingertips).translation.vector);
            run.after.push((cmd.status.phases[0], (tips[0] - tips[1]).norm(), frame.arm_q[1][6]));
            if cmd.status.phases[0] == Phase::Done.code() && swung < 100 {
                swung += 1;
                swing = 0.01 * a.left_swing_rad;
            }
        } else if run.receive_from.is_some() {
            assert_eq!(right, Phase::Transport.code(), "cycle {k}: {:?}", cmd.status);
            run.received_at = Some(k);
            if after.is_none() {
                break;
            }
        }
        frame.arm_q = cmd.arm_q_target;
        frame.arm_q[0][0] += swing;
        frame.arm_qdot = cmd.arm_qdot;
        frame.sequence += 1;
        frame.timestamp_us += 10_000;
    }
    run
}

/// The sensor frame of the dynamic evaluation's seed 1,000,003 at 4.02 s with a policy trained
/// on this code (`runs/ho-c`; `marc trace --task bolt-handover --seed 1000003 --bundle B`, its
/// first row with `phase_r == receive`): the left gripper holds the
/// bolt tilted 0.55 rad, the right fingertips are near it with joint 7 at its limit.
const HANDOVER_Q_LEFT: [f32; 7] =
    [-0.281006, 1.7074282, -2.334036, 0.29950055, 1.6364384, 2.073881, 0.5938289];
const HANDOVER_Q_RIGHT: [f32; 7] =
    [-0.34311134, 1.9916823, 0.33345115, -1.7440629, 2.246259, 2.0850515, -3.0542836];
const HANDOVER_BOLT: ([f32; 3], [f32; 4]) =
    ([0.8176416, -0.065183006, 0.70889926], [0.950241, -0.26462707, 0.16344933, -0.017285243]);

/// Task 3: from there the receive line with the fingers rolled the short way cannot be
/// followed (the nearest IK solutions along it jump, and the arm swung away from the bolt at
/// its speed limits); the line rolled the other way round can. The right fingertips go
/// straight to the grasp point and close there.
#[test]
fn task_3_receive_takes_the_line_it_can_follow() {
    let run = receive_in_closed_loop(HANDOVER_Q_LEFT, HANDOVER_Q_RIGHT, HANDOVER_BOLT, None, None);
    let from = run.receive_from.expect("the right arm began its receive");
    let at = run.received_at.unwrap_or_else(|| panic!("no receipt (Receive from cycle {from})"));
    assert!(
        run.most_distance < run.start_distance + 0.01,
        "fingertips went {:.3} m from the grasp point (from {:.3})",
        run.most_distance,
        run.start_distance
    );
    let closed = run.closed_at.iter().fold(0.0f32, |m, &d| m.max(d));
    assert!(!run.closed_at.is_empty() && closed < 0.01, "closed {closed:.3} m from the grasp point");
    println!(
        "Receive cycles {from}..{at}, from {:.3} m, at most {:.3} m, closed within {closed:.4} m",
        run.start_distance, run.most_distance
    );
}

/// Task 3: a bolt that moves 4 cm once the receive line has begun leaves the line's goal
/// behind; the line that ends there does not close the gripper on nothing (the left gripper
/// would let go): it starts again, and the gripper closes on the bolt where it is.
#[test]
fn task_3_receive_does_not_close_short_of_the_bolt() {
    use marc_controller::task::bolt_handover::RECEIVE_CONFIRM_M;
    let run = receive_in_closed_loop(
        HANDOVER_Q_LEFT,
        HANDOVER_Q_RIGHT,
        HANDOVER_BOLT,
        Some([0.0, 0.0, 0.04]),
        None,
    );
    let from = run.receive_from.expect("the right arm began its receive");
    run.received_at.unwrap_or_else(|| panic!("no receipt (Receive from cycle {from})"));
    let closed = run.closed_at.iter().fold(0.0f32, |m, &d| m.max(d));
    assert!(
        !run.closed_at.is_empty() && closed < RECEIVE_CONFIRM_M,
        "closed {closed:.3} m from the grasp point"
    );
    assert!(!run.left_let_go, "the left gripper opened before the receipt");
    println!("closed within {closed:.4} m");
}

/// Task 3: with the right wrist clear of its limits the gripper first rolls where it is (a
/// wrist roll, `Controller::receive_roll`), then goes straight to the grasp point with
/// that rotation: by the time the fingertips have moved 5 mm the gripper has turned to within
/// 0.05 rad of its rotation at the close (a line that rolls on the way has turned a tenth).
#[test]
fn task_3_receive_rolls_the_wrist_before_the_line() {
    let mut q_right = HANDOVER_Q_RIGHT;
    q_right[6] = -2.2;
    let run = receive_in_closed_loop(HANDOVER_Q_LEFT, q_right, HANDOVER_BOLT, None, None);
    let from = run.receive_from.expect("the right arm began its receive");
    run.received_at.unwrap_or_else(|| panic!("no receipt (Receive from cycle {from})"));
    let closed = run.closed_at.iter().fold(0.0f32, |m, &d| m.max(d));
    assert!(!run.closed_at.is_empty() && closed < 0.01, "closed {closed:.3} m from the grasp point");
    let (first, last) = (run.right_tips[0], *run.right_tips.last().expect("cycles"));
    let turn = marc_ik::path::turn_angle(&first, &last);
    assert!(turn > 0.3, "the receive turned the gripper only {turn:.3} rad");
    let moved = run
        .right_tips
        .iter()
        .find(|t| (t.translation.vector - first.translation.vector).norm() > 0.005)
        .expect("the fingertips moved");
    let left = marc_ik::path::turn_angle(moved, &last);
    assert!(left < 0.05, "{left:.3} rad of the {turn:.3} rad turn left when the fingertips moved 5 mm");
    println!("turned {turn:.3} rad, {left:.4} rad left at 5 mm, closed within {closed:.4} m");
}

/// Task 3: after the receipt the right wrist turns the receive's roll back (joint 7 where it
/// was when the receive began, as training's receipt grant leaves it), but only once the left
/// gripper is open and its fingertips are clear of the bolt (`UNROLL_CLEARANCE_M`): while the
/// left gripper stays beside the bolt, joint 7 keeps the roll; once it has swung away, joint 7
/// turns back.
#[test]
fn task_3_transport_turns_the_receive_roll_back_once_the_bolt_is_clear() {
    use marc_controller::task::bolt_handover::UNROLL_CLEARANCE_M;
    let mut q_right = HANDOVER_Q_RIGHT;
    q_right[6] = -2.2;
    let after = AfterReceipt { cycles: 600, left_swing_rad: 0.8 };
    let run = receive_in_closed_loop(HANDOVER_Q_LEFT, q_right, HANDOVER_BOLT, None, Some(after));
    let from = run.receive_from.expect("the right arm began its receive");
    run.received_at.unwrap_or_else(|| panic!("no receipt (Receive from cycle {from})"));
    let (_, _, q7_received) = *run.after.first().expect("cycles after the receipt");
    assert!(
        (q7_received - run.receive_q7).abs() > 0.3,
        "the receive rolled joint 7 only from {:.3} to {q7_received:.3} rad",
        run.receive_q7
    );
    let done = Phase::Done.code();
    let near: Vec<_> =
        run.after.iter().filter(|(left, d, _)| *left != done || *d <= UNROLL_CLEARANCE_M).collect();
    assert!(near.len() > 10, "the left gripper was near the bolt for {} cycles only", near.len());
    for (left, d, q7) in &near {
        assert!(
            (q7 - q7_received).abs() < 1e-3,
            "joint 7 turned to {q7:.4} rad from {q7_received:.4} with the left arm in phase {left}, {d:.3} m away"
        );
    }
    let (left, d, q7_end) = *run.after.last().expect("cycles");
    assert!(left == done && d > UNROLL_CLEARANCE_M, "the left arm in phase {left}, {d:.3} m away at the end");
    assert!(
        (q7_end - run.receive_q7).abs() < 1e-3,
        "joint 7 ended at {q7_end:.4} rad, not back at {:.4}",
        run.receive_q7
    );
    println!(
        "joint 7 {:.3} -> {q7_received:.3} (receipt) -> {q7_end:.4} rad; {} cycles held near the left gripper",
        run.receive_q7,
        near.len()
    );
}
