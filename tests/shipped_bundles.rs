//! The shipped bundles with the controller in the loop: regression thresholds just below what
//! was measured on the same seeds (1,000,000.., as `marc eval` uses them).

use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{ControllerStats, run_episode};
use marc_sim::world::Fidelity;

fn bundle(task: TaskId) -> Option<Vec<u8>> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("policy-export/bundles")
        .join(format!("{}.bundle", task.name()));
    std::fs::read(path).ok()
}

/// Counts over `episodes` seeded episodes of the shipped bundle of `task`, filter on.
#[derive(Debug, Default)]
struct Tally {
    picked: [u32; 2],
    placed: [u32; 2],
    /// Task 4: the box lifted (per arm; both arms succeed together).
    success: [u32; 2],
    self_collisions: u32,
    fallbacks: u64,
    /// Every command of every episode, bit for bit (`ControllerStats::command_hash`, merged in
    /// seed order).
    command_hash: u64,
}

fn evaluate(task: TaskId, fidelity: Fidelity, episodes: u64) -> Tally {
    let bytes = bundle(task).unwrap_or_else(|| panic!("the shipped {task} bundle"));
    let mut controller = Controller::from_bytes(&bytes).expect("accepted");
    let mut env = TaskEnv::shipped(task, fidelity).expect("env");
    let mut t = Tally::default();
    let mut stream = ControllerStats::default();
    for k in 0..episodes {
        env.reset(1_000_000 + k);
        let (o, s) = run_episode(env.world_mut(), &mut controller, 10.0);
        for a in 0..2 {
            t.picked[a] += u32::from(o.picked[a]);
            t.placed[a] += u32::from(o.placed[a]);
            t.success[a] += u32::from(o.success[a]);
        }
        t.self_collisions += o.self_collisions;
        t.fallbacks += s.filter_fallbacks;
        stream.merge(&s);
    }
    t.command_hash = stream.command_hash;
    t
}

// `marc eval --episodes 30 --mode dynamic` and `--episodes 20 --mode kinematic` (the same seeds
// and time limit) print these as `command_hash` in their JSON rows.
const GOLDEN_BOLT_PICK_PLACE_DYNAMIC: u64 = 0xf4f0_e259_dbce_9962;
const GOLDEN_BOLT_PICK_PLACE_KINEMATIC: u64 = 0x9ef4_9f50_f11f_c02f;
const GOLDEN_BEAM_PLATE_DYNAMIC: u64 = 0x416e_dfda_9b38_413d;
const GOLDEN_BEAM_PLATE_KINEMATIC: u64 = 0x0636_0549_87ae_9937;
const GOLDEN_BOX_TRANSPORT_DYNAMIC: u64 = 0x36e2_8a76_89c7_5d36;
const GOLDEN_BOX_TRANSPORT_KINEMATIC: u64 = 0xe663_7e5e_4d6e_27e9;
const GOLDEN_BOLT_HANDOVER_DYNAMIC: u64 = 0x16ec_d6e2_58f0_6764;
const GOLDEN_BOLT_HANDOVER_KINEMATIC: u64 = 0xae82_7f7d_e73f_6faf;
/// The command stream of these seeds, bit for bit: pinned before the controller was split by
/// task (issue 19), so a refactor that changes any command bit fails here. A change of
/// behaviour that is meant updates the constant and says why: tasks 1-3 changed when the filter
/// began to keep each arm's upper arm from its own wrist and hand (same Table 3 figures);
/// tasks 1 and 2 when the above-target search began to solve one candidate a cycle, the arm
/// holding meanwhile (issue 24: the worst cycle bounded; same Table 3 figures and thresholds).
fn assert_stream(t: &Tally, golden: u64) {
    assert_eq!(t.command_hash, golden, "command stream hash {:#018x}, pinned {golden:#018x}", t.command_hash);
}

#[test]
fn bolt_pick_place_bundle_dynamic_with_the_filter() {
    let t = evaluate(TaskId::BoltPickPlace, Fidelity::Dynamic, 30);
    assert_stream(&t, GOLDEN_BOLT_PICK_PLACE_DYNAMIC);
    // Measured on these 30 seeds: pick-up 97 / 100 %, placement 97 / 100 % (29/30, 30/30,
    // 29/30, 30/30; the right 29/30 before a bolt with no followable place line went to
    // above its target in joint space), no self-collision, no fallback.
    assert!(t.picked[0] >= 28 && t.picked[1] >= 29, "{t:?}");
    assert!(t.placed[0] >= 28 && t.placed[1] >= 29, "{t:?}");
    assert_eq!(t.self_collisions, 0, "{t:?}");
    assert_eq!(t.fallbacks, 0, "{t:?}");
}

#[test]
fn bolt_pick_place_bundle_kinematic_with_the_filter() {
    let t = evaluate(TaskId::BoltPickPlace, Fidelity::Kinematic, 20);
    assert_stream(&t, GOLDEN_BOLT_PICK_PLACE_KINEMATIC);
    // Measured on these 20 seeds: pick-up 100 / 100 %, placement 60 / 75 % (the kinematic
    // mode's instant speed changes suit this policy worse than the servo; see the README).
    assert!(t.picked[0] >= 19 && t.picked[1] >= 19, "{t:?}");
    assert!(t.placed[0] >= 10 && t.placed[1] >= 13, "{t:?}");
    assert_eq!(t.self_collisions, 0, "{t:?}");
    assert_eq!(t.fallbacks, 0, "{t:?}");
}

#[test]
fn beam_plate_bundle_dynamic_with_the_filter() {
    let t = evaluate(TaskId::BeamPlate, Fidelity::Dynamic, 30);
    assert_stream(&t, GOLDEN_BEAM_PLATE_DYNAMIC);
    // Measured on these 30 seeds: pick-up 100 / 100 %, placement 100 / 100 % (29 / 27 placed
    // before the bolt went to above its hole first from a singular wrist, 30 / 29 before the
    // approach slowed near the bolt), no self-collision, no fallback.
    assert!(t.picked[0] >= 29 && t.picked[1] >= 29, "{t:?}");
    assert!(t.placed[0] >= 29 && t.placed[1] >= 29, "{t:?}");
    assert_eq!(t.self_collisions, 0, "{t:?}");
    assert_eq!(t.fallbacks, 0, "{t:?}");
}

#[test]
fn beam_plate_bundle_kinematic_with_the_filter() {
    let t = evaluate(TaskId::BeamPlate, Fidelity::Kinematic, 20);
    assert_stream(&t, GOLDEN_BEAM_PLATE_KINEMATIC);
    // Measured on these 20 seeds: pick-up 100 / 100 %, placement 100 / 100 %.
    assert!(t.picked[0] >= 19 && t.picked[1] >= 19, "{t:?}");
    assert!(t.placed[0] >= 19 && t.placed[1] >= 19, "{t:?}");
    assert_eq!(t.self_collisions, 0, "{t:?}");
    assert_eq!(t.fallbacks, 0, "{t:?}");
}

#[test]
fn box_transport_bundle_dynamic_with_the_filter() {
    let t = evaluate(TaskId::BoxTransport, Fidelity::Dynamic, 30);
    assert_stream(&t, GOLDEN_BOX_TRANSPORT_DYNAMIC);
    // Measured on these 30 seeds, the box at any yaw (the paper's randomisation): success 27
    // / 27 of 30 (seeds 1,000,004 and 1,000,020, the box turned about 90° from the robot, the
    // base still turning at 10 s; 1,000,029, the base stopped 60° off and the right grasp
    // missed), no self-collision, no fallback.
    assert!(t.success[0] >= 26 && t.success[1] >= 26, "{t:?}");
    assert_eq!(t.self_collisions, 0, "{t:?}");
    assert_eq!(t.fallbacks, 0, "{t:?}");
}

#[test]
fn box_transport_bundle_kinematic_with_the_filter() {
    let t = evaluate(TaskId::BoxTransport, Fidelity::Kinematic, 20);
    assert_stream(&t, GOLDEN_BOX_TRANSPORT_KINEMATIC);
    // Measured on these 20 seeds, the box at any yaw: success 18 / 18 of 20.
    assert!(t.success[0] >= 17 && t.success[1] >= 17, "{t:?}");
    assert_eq!(t.self_collisions, 0, "{t:?}");
    assert_eq!(t.fallbacks, 0, "{t:?}");
}

#[test]
fn bolt_handover_bundle_dynamic_with_the_filter() {
    let t = evaluate(TaskId::BoltHandover, Fidelity::Dynamic, 30);
    assert_stream(&t, GOLDEN_BOLT_HANDOVER_DYNAMIC);
    // Measured on these 30 seeds: pick-up 100 / 100 % (the left's pick, the right's receipt),
    // placement 100 / 100 % (the hand-over, the bolt installed), no self-collision, no
    // fallback (the policy of `runs/ho-c`, shipped since the eleventh session; before the
    // controller turned the receive's wrist roll back in Transport it installed 96 % of 100).
    // The bundle shipped before it: 100 / 100 % too (97 / 97 % before the right wrist rolled
    // ahead of the receive line).
    assert!(t.picked[0] >= 29 && t.picked[1] >= 29, "{t:?}");
    assert!(t.placed[0] >= 29 && t.placed[1] >= 29, "{t:?}");
    assert_eq!(t.self_collisions, 0, "{t:?}");
    assert_eq!(t.fallbacks, 0, "{t:?}");
}

#[test]
fn bolt_handover_bundle_kinematic_with_the_filter() {
    let t = evaluate(TaskId::BoltHandover, Fidelity::Kinematic, 20);
    assert_stream(&t, GOLDEN_BOLT_HANDOVER_KINEMATIC);
    // Measured on these 20 seeds: pick-up 100 / 95 %, placement 95 / 95 % (the README: 90.1 %
    // receipt over 1,000 kinematic seeds; the failures are receipts that never start, the
    // right arm rocking 11-13 cm from the bolt's centre). The bundle shipped before it:
    // 100 / 100 %.
    assert!(t.picked[0] >= 19 && t.picked[1] >= 18, "{t:?}");
    assert!(t.placed[0] >= 18 && t.placed[1] >= 18, "{t:?}");
    assert_eq!(t.self_collisions, 0, "{t:?}");
    assert_eq!(t.fallbacks, 0, "{t:?}");
}
