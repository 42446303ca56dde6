//! Training: a short seeded run learns clearly (its mean return rises well above the random
//! initial policy's, measured in the same run), a seed reproduces a run bit for bit whatever
//! the thread count, and a checkpoint survives JSON exactly.

use marc_sim::train::checkpoint::Checkpoint;
use marc_sim::train::config::TrainConfig;
use marc_sim::train::trainer::Trainer;

fn config(steps: u64, threads: usize) -> TrainConfig {
    let mut c =
        TrainConfig::from_file(&TrainConfig::shipped_path("bolt-pick-place")).expect("shipped config");
    c.total_steps = steps;
    c.threads = threads;
    c
}

#[test]
fn a_short_run_learns_clearly_above_the_random_policy() {
    let mut t = Trainer::new(config(60_000, 2)).expect("trainer");
    // The first rollout is the (near-)random initial policy: the measured baseline.
    let first = t.update();
    let baseline: f32 = first.mean_return.iter().sum::<f32>() / 2.0;
    let mut last = first.clone();
    while !t.finished() {
        last = t.update();
    }
    let learned: f32 = last.mean_return.iter().sum::<f32>() / 2.0;
    assert!(learned > baseline + 1.0, "mean return {baseline} -> {learned} after {} steps", t.env_steps());
}

#[test]
fn a_seed_reproduces_the_run_with_one_or_two_threads() {
    let run = |threads| {
        let mut t = Trainer::new(config(8_000, threads)).expect("trainer");
        while !t.finished() {
            t.update();
        }
        t.checkpoint()
    };
    let a = run(1);
    let b = run(2);
    assert_eq!(a.agents, b.agents);
    assert_eq!(a.rng_state, b.rng_state);
    assert_eq!(a.env_steps, 8_000);
}

#[test]
fn checkpoints_round_trip_through_json_exactly_and_resume() {
    let mut t = Trainer::new(config(4_000, 2)).expect("trainer");
    t.update();
    let ckpt = t.checkpoint();
    let json = serde_json::to_string(&ckpt).expect("serialise");
    let back: Checkpoint = serde_json::from_str(&json).expect("parse");
    assert_eq!(back.agents, ckpt.agents, "every f32 and f64 comes back exactly");
    let resumed = Trainer::resume(config(4_000, 2), &back).expect("resume");
    assert_eq!(resumed.updates(), 1);
    assert_eq!(resumed.total_updates(), 2);
    assert_eq!(resumed.env_steps(), 2_000);
    let mut wrong = back.clone();
    wrong.hidden = 128;
    assert!(Trainer::resume(config(4_000, 2), &wrong).unwrap_err().contains("width 128"));
}

#[test]
fn episode_steps_must_be_a_sane_count() {
    let mut c = config(8_000, 1);
    c.episode_steps = Some(0);
    let Err(e) = Trainer::new(c.clone()) else { panic!("episode_steps 0 accepted") };
    assert!(e.contains("episode_steps"), "{e}");
    c.episode_steps = Some(50);
    assert!(Trainer::new(c).is_ok());
}
