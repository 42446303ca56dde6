//! Training throughput (a bench binary, not criterion: one PPO update is 2,000-4,000 env steps
//! and hundreds of milliseconds): per task, with the task's shipped config (its envs, threads
//! and safety-filter setting), environment steps per second over whole updates, and the time
//! of the rollout and of the PPO update per 1,000 samples.
//!
//! `cargo bench --bench train_step` (`-- --quick` for one update per task).

use marc_controller::task::TaskId;
use marc_sim::train::config::TrainConfig;
use marc_sim::train::trainer::Trainer;

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let updates = if quick { 1 } else { 5 };
    println!("training throughput: {updates} PPO updates per task after one warm-up, shipped configs");
    println!(
        "| task | steps per update | filter in the loop | env steps/s (whole updates) | rollout ms per 1,000 steps | PPO update ms per 1,000 samples |"
    );
    println!("|---|---|---|---|---|---|");
    for task in TaskId::ALL {
        let mut config =
            TrainConfig::from_file(&TrainConfig::shipped_path(task.name())).expect("shipped config");
        config.total_steps = u64::MAX / 2;
        let per_update = config.rollout_len() * config.envs;
        let mut trainer = Trainer::new(config.clone()).expect("trainer");
        trainer.update();
        let (mut rollout, mut learn) = (0.0f64, 0.0f64);
        for _ in 0..updates {
            let s = trainer.update();
            rollout += s.rollout_s;
            learn += s.learn_s;
        }
        let steps = (updates * per_update) as f64;
        println!(
            "| {task} | {per_update} | {} | {:.0} | {:.1} | {:.1} |",
            if config.safety_filter { "yes" } else { "no" },
            steps / (rollout + learn),
            1000.0 * rollout / (steps / 1000.0),
            1000.0 * learn / (steps / 1000.0),
        );
    }
}
