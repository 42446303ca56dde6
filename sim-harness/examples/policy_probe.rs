//! Where a checkpoint's deterministic policy takes the grippers in the training environment
//! (instant grants), per arm: the closest approach to its grasp point, how far off the gripper
//! axis the object was there, and whether the grant came (a debugging aid).
//!
//! `cargo run --release -p marc-sim --example policy_probe -- CHECKPOINT [episodes] [filter]`
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::train::checkpoint::Checkpoint;
use marc_sim::train::config::TrainConfig;
use marc_sim::train::trainer::Trainer;
use marc_sim::world::Fidelity;
use nalgebra::Vector3;

/// Distance of `object` from the palm→tip line, and whether it lies ahead of the palm.
fn off_axis(palm: Vector3<f64>, tip: Vector3<f64>, object: Vector3<f64>) -> (f64, bool) {
    let u = (tip - palm).normalize();
    let v = object - palm;
    let along = u.dot(&v);
    ((v - u * along).norm(), along > 0.0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).expect("checkpoint");
    let ckpt: Checkpoint = serde_json::from_str(&text).expect("checkpoint json");
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let filter = args.iter().any(|a| a == "filter");
    let verbose = args.iter().any(|a| a == "verbose");
    let task = TaskId::from_name(&ckpt.task).expect("task");
    let config = TrainConfig::from_file(&TrainConfig::shipped_path(&ckpt.task)).expect("config");
    let trainer = Trainer::resume(config, &ckpt).expect("resume");
    let mut env = TaskEnv::shipped(task, Fidelity::Dynamic).expect("env");
    env.set_safety_filter(filter);
    let agents = env.agents();
    let mut picks = [0u32; 2];
    let mut places = [0u32; 2];
    for seed in 0..n {
        let mut obs = env.reset(1_000_000 + seed);
        // Per arm: (closest d_O, off-axis there, ahead there, step).
        let mut best = [(f64::INFINITY, 0.0, false, 0u32); 2];
        // Per arm while holding: (closest object-target distance, its rotation from the
        // target's orientation there (rad), step).
        let mut carry = [(f64::INFINITY, 0.0, 0u32); 2];
        let mut last;
        loop {
            let actions: Vec<Vec<f32>> =
                (0..agents).map(|k| trainer.deterministic_action(k, &obs[k])).collect();
            let refs: Vec<&[f32]> = actions.iter().map(|a| a.as_slice()).collect();
            let out = env.step(&refs);
            let w = env.world();
            for arm in 0..2 {
                let i = w.scene().objects.iter().position(|o| o.slot == arm).unwrap();
                if out.info.picked[arm] {
                    if w.held_by(arm) == Some(i) {
                        let pose = w.objects()[i].pose;
                        let t = w.target_position(arm).unwrap();
                        let d = (pose.translation.vector - t.coords).norm();
                        let yaw = w.scene().target_in_slot(arm).map_or(0.0, |t| t.yaw);
                        let r = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).inverse()
                            * pose.rotation;
                        if verbose && arm == 0 {
                            let tip = w.tools().fingertips[0];
                            let axis = tip.rotation.matrix().column(2).into_owned();
                            let p = pose.translation.vector;
                            println!(
                                "    step {} plate at [{:.3} {:.3} {:.3}] d {:.3} rot {:.2} gripper axis [{:.2} {:.2} {:.2}] obj/held hit {:?} self {} reward {:.3}",
                                out.info.steps,
                                p.x,
                                p.y,
                                p.z,
                                d,
                                r.angle(),
                                axis.x,
                                axis.y,
                                axis.z,
                                out.info.object_collisions,
                                out.info.self_collisions,
                                out.rewards[0]
                            );
                        }
                        if d < carry[arm].0 {
                            carry[arm] = (d, r.angle(), out.info.steps);
                        }
                    }
                    continue;
                }
                let obj = w.objects()[i].pose.translation.vector;
                let tip = w.tools().fingertips[arm].translation.vector;
                let palm = w.tools().palms[arm].translation.vector;
                let d = (tip - obj).norm();
                if d < best[arm].0 {
                    let (off, ahead) = off_axis(palm, tip, obj);
                    best[arm] = (d, off, ahead, out.info.steps);
                }
            }
            obs = out.observations;
            last = out.info;
            if out.episode_done {
                break;
            }
        }
        for arm in 0..2 {
            picks[arm] += u32::from(last.picked[arm]);
            places[arm] += u32::from(last.placed[arm]);
        }
        println!(
            "seed {}: picked {:?} placed {:?} closest L {:.3} m (off axis {:.3}, ahead {}, step {}) R {:.3} m (off axis {:.3}, ahead {}, step {})",
            1_000_000 + seed,
            last.picked,
            last.placed,
            best[0].0,
            best[0].1,
            best[0].2,
            best[0].3,
            best[1].0,
            best[1].1,
            best[1].2,
            best[1].3
        );
        println!(
            "    carrying: closest to target L {:.3} m (rotation {:.2} rad, step {}) R {:.3} m (rotation {:.2} rad, step {})",
            carry[0].0, carry[0].1, carry[0].2, carry[1].0, carry[1].1, carry[1].2
        );
    }
    println!("{n} episodes: pick L {} R {}, place L {} R {}", picks[0], picks[1], places[0], places[1]);
}
