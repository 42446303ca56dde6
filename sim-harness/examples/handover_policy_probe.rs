//! Task 3: where a checkpoint's deterministic policy takes the right gripper while the left
//! one holds the bolt (training environment, instant grants): per episode, the steps of the
//! pick, of the left arm's hand-over hold and of the receipt, and at the right fingertips'
//! closest approach to their half of the bolt how far they were, how far the point lay off the
//! gripper axis, and how the grippers faced each other (a debugging aid).
//!
//! `cargo run --release -p marc-sim --example handover_policy_probe -- CHECKPOINT [episodes] [nofilter]`
use marc_controller::task::TaskId;
use marc_controller::task::observation::quaternion_of;
use marc_controller::task::predicates::bolt_half_point;
use marc_sim::env::TaskEnv;
use marc_sim::train::checkpoint::Checkpoint;
use marc_sim::train::config::TrainConfig;
use marc_sim::train::trainer::Trainer;
use marc_sim::world::Fidelity;
use nalgebra::Vector3;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).expect("checkpoint");
    let ckpt: Checkpoint = serde_json::from_str(&text).expect("checkpoint json");
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let config = TrainConfig::from_file(&TrainConfig::shipped_path(&ckpt.task)).expect("config");
    let steps = config.episode_steps.unwrap_or(TaskId::BoltHandover.episode_steps());
    let trainer = Trainer::resume(config, &ckpt).expect("resume");
    let mut env = TaskEnv::shipped(TaskId::BoltHandover, Fidelity::Dynamic).expect("env");
    env.set_safety_filter(!args.iter().any(|a| a == "nofilter"));
    env.set_max_steps(steps);
    let mut counts = [0u32; 4];
    for seed in 0..n {
        let mut obs = env.reset(1_000_000 + seed);
        let (mut pick, mut hold, mut receipt) = (None, None, None);
        // (distance, off axis, facing cosine, step)
        let mut best = (f64::INFINITY, 0.0, 0.0, 0u32);
        loop {
            let actions: Vec<Vec<f32>> = (0..2).map(|k| trainer.deterministic_action(k, &obs[k])).collect();
            let out = env.step(&[&actions[0], &actions[1]]);
            let w = env.world();
            let t = out.info.steps;
            if out.info.picked[0] && pick.is_none() {
                pick = Some(t);
            }
            if env.hand_over_hold() && hold.is_none() {
                hold = Some(t);
            }
            if out.info.picked[1] && receipt.is_none() {
                receipt = Some(t);
            }
            if w.held_by(0).is_some() && !out.info.picked[1] {
                let b = w.objects()[0].pose;
                let c = b.translation.vector;
                let tips = w.tools().fingertips.map(|p| p.translation.vector);
                let palms = w.tools().palms.map(|p| p.translation.vector);
                let toward = 2.0 * c - tips[0];
                let r = quaternion_of(&b.rotation.matrix().cast::<f32>());
                let p = bolt_half_point(c.map(|v| v as f32).into(), r, toward.map(|v| v as f32).into());
                let p = Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
                let d = (tips[1] - p).norm();
                let u = (tips[1] - palms[1]).normalize();
                let v = p - palms[1];
                let off = (v - u * u.dot(&v)).norm();
                let facing = (tips[0] - palms[0]).normalize().dot(&(palms[1] - tips[1]).normalize());
                if d < best.0 {
                    best = (d, off, facing, t);
                }
            }
            obs = out.observations;
            if out.episode_done {
                let i = out.info;
                for (k, f) in [i.picked[0], i.placed[0], i.picked[1], i.placed[1]].iter().enumerate() {
                    counts[k] += u32::from(*f);
                }
                break;
            }
        }
        println!(
            "seed {seed}: pick {pick:?} hold {hold:?} receipt {receipt:?}; right closest {:.3} m off axis {:.3} facing {:.2} at step {}",
            best.0, best.1, best.2, best.3
        );
    }
    println!(
        "of {n}: L pick {} hand-over {}, R receipt {} place {}",
        counts[0], counts[1], counts[2], counts[3]
    );
}
