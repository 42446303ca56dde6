//! Environment steps per second of the simulation harness, per task, kinematic and dynamic,
//! on one thread and two (a bench binary: `cargo bench --bench env_step`).
//!
//! Each measurement steps a batch of 16 environments with random actions (seeded; finished
//! episodes restart) for about a second of wall time after a warm-up, and reports decision steps
//! (0.1 s of simulated time each) per second of wall time. The paper's simulator, pybullet, does
//! about 260 env steps/s here for a two-iiwa scene (DESIGN.md).

use std::time::Instant;

use marc_controller::task::{MAX_AGENTS, TaskId};
use marc_sim::env::TaskEnv;
use marc_sim::rng::Rng;
use marc_sim::vec_env::{ACTION_SLOTS, VecEnv};
use marc_sim::world::Fidelity;

const ENVS: usize = 64;

fn steps_per_second(task: TaskId, fidelity: Fidelity, threads: usize, seconds: f64) -> f64 {
    let env = TaskEnv::shipped(task, fidelity).expect("shipped task");
    let mut batch = VecEnv::new(&env, ENVS, threads, 1);
    batch.reset();
    let mut rng = Rng::new(2);
    let mut actions = vec![0.0f32; ENVS * MAX_AGENTS * ACTION_SLOTS];
    let mut fill = |actions: &mut Vec<f32>| {
        for a in actions.iter_mut() {
            *a = (0.1 * rng.normal()) as f32;
        }
    };
    for _ in 0..5 {
        fill(&mut actions);
        batch.step(&actions);
    }
    let started = Instant::now();
    let mut steps = 0usize;
    while started.elapsed().as_secs_f64() < seconds {
        fill(&mut actions);
        steps += batch.step(&actions).len();
    }
    steps as f64 / started.elapsed().as_secs_f64()
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let seconds = if quick { 0.3 } else { 1.5 };
    println!("env steps/s (batch of {ENVS}, random actions; one step = 0.1 s simulated)");
    println!(
        "| task | kinematic, 1 thread | kinematic, 2 threads | dynamic, 1 thread | dynamic, 2 threads |"
    );
    println!("|---|---|---|---|---|");
    for task in TaskId::ALL {
        let cells: Vec<String> = [
            (Fidelity::Kinematic, 1),
            (Fidelity::Kinematic, 2),
            (Fidelity::Dynamic, 1),
            (Fidelity::Dynamic, 2),
        ]
        .iter()
        .map(|&(f, t)| format!("{:.0}", steps_per_second(task, f, t, seconds)))
        .collect();
        println!("| {task} | {} |", cells.join(" | "));
    }
}
