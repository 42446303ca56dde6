//! The shipped bundles with the controller in the loop: regression thresholds just below what
//! the README reports (seeds 1,000,000.., as `marc eval` uses them).

use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::run_episode;
use marc_sim::world::Fidelity;

fn bundle(task: TaskId) -> Option<Vec<u8>> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("policy-export/bundles")
        .join(format!("{}.bundle", task.name()));
    std::fs::read(path).ok()
}

#[test]
fn bolt_pick_place_bundle_kinematic_with_the_filter() {
    let bytes = bundle(TaskId::BoltPickPlace).expect("the shipped task-1 bundle");
    let mut controller = Controller::from_bytes(&bytes).expect("accepted");
    let mut env = TaskEnv::shipped(TaskId::BoltPickPlace, Fidelity::Kinematic).expect("env");
    let (mut picked, mut placed, mut self_collisions, mut fallbacks) = ([0u32; 2], [0u32; 2], 0u32, 0u64);
    for k in 0..20 {
        env.reset(1_000_000 + k);
        let (o, s) = run_episode(env.world_mut(), &mut controller, 10.0);
        for a in 0..2 {
            picked[a] += u32::from(o.picked[a]);
            placed[a] += u32::from(o.placed[a]);
        }
        self_collisions += o.self_collisions;
        fallbacks += s.filter_fallbacks;
    }
    // Measured on these 20 seeds: pick-up 100 / 100 %, placement 100 / 90 %, no self-collision.
    assert!(picked[0] >= 19 && picked[1] >= 19, "pick-ups {picked:?} of 20");
    assert!(placed[0] >= 19 && placed[1] >= 17, "placements {placed:?} of 20");
    assert_eq!(self_collisions, 0);
    assert_eq!(fallbacks, 0);
}

#[test]
fn bolt_pick_place_bundle_dynamic_runs_clean() {
    let bytes = bundle(TaskId::BoltPickPlace).expect("the shipped task-1 bundle");
    let mut controller = Controller::from_bytes(&bytes).expect("accepted");
    let mut env = TaskEnv::shipped(TaskId::BoltPickPlace, Fidelity::Dynamic).expect("env");
    for k in 0..3 {
        env.reset(1_000_000 + k);
        let (o, s) = run_episode(env.world_mut(), &mut controller, 10.0);
        assert_eq!(o.self_collisions, 0, "seed {k}");
        assert_eq!(s.filter_fallbacks, 0, "seed {k}");
        assert!(s.cycles > 0);
    }
}
