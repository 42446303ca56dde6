//! Task 2 under the training environment's own grant rules: a scripted agent that commands
//! joint increments through `TaskEnv::step` (like a policy), going for the plate's handle from
//! above and then for the target, prints per seed when the grants happened (a debugging aid).
//!
//! `cargo run --release -p marc-sim --example beam_plate_probe -- [episodes] [max m per step]`
use marc_controller::task::TaskId;
use marc_ik::path::interpolate_pose;
use marc_ik::{ARM_DOF, Pose, ToolFrame};
use marc_sim::env::TaskEnv;
use marc_sim::expert::down;
use marc_sim::scene::pose_xyz_yaw;
use marc_sim::world::Fidelity;
use nalgebra::{Translation3, Vector3};

fn yaw(p: &Pose<f64>) -> f64 {
    let m = p.rotation.matrix();
    m[(1, 0)].atan2(m[(0, 0)])
}

/// `a` wrapped into [-π, π).
fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

fn main() {
    let n: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let step_m: f64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(0.06);
    // Height of the approach point above the grasp point: 0.06 gets the grant; 0.12 hovers
    // aligned just out of it (what the paper's reward pays for without a pick).
    let above: f64 = std::env::args().nth(3).and_then(|s| s.parse().ok()).unwrap_or(0.06);
    let episode: u32 = std::env::args().nth(4).and_then(|s| s.parse().ok()).unwrap_or(30);
    let mut mean_return = [0.0f64; 2];
    let mut collisions = [0u32; 2];
    let mut self_collisions = 0u32;
    let mut env = TaskEnv::shipped(TaskId::BeamPlate, Fidelity::Dynamic).expect("env");
    env.set_max_steps(episode);
    let mut totals = [[0u32; 2]; 2];
    for seed in 0..n {
        env.reset(seed);
        let mut when = [[None::<u32>; 2]; 2];
        let mut ret = [0.0f64; 2];
        for t in 0..episode {
            let w = env.world();
            let to_base = w.base_pose().inverse();
            let mut actions = [[0.0f32; ARM_DOF]; 2];
            for (arm, action) in actions.iter_mut().enumerate() {
                let i = w.scene().objects.iter().position(|o| o.slot == arm).unwrap();
                let obj = w.objects()[i].pose;
                let tip = w.tools().fingertips[arm];
                let goal = match w.objects()[i].held[arm] {
                    None => {
                        // Straight down over the grasp point, fingers across the handle.
                        let mut y = yaw(&obj);
                        if wrap(y + std::f64::consts::PI - yaw(&tip)).abs() < wrap(y - yaw(&tip)).abs() {
                            y += std::f64::consts::PI;
                        }
                        Pose::from_parts(
                            Translation3::from(obj.translation.vector + Vector3::new(0.0, 0.0, above)),
                            down(y),
                        )
                    }
                    Some(rel) => {
                        let target = w.target_position(arm).unwrap();
                        let ty = w.scene().target_in_slot(arm).map_or(0.0, |t| t.yaw);
                        let place = pose_xyz_yaw(target.coords.into(), ty);
                        let g = place * rel.inverse();
                        // The bolt waits 0.15 m above its hole until the plate is placed.
                        let g = if arm == 1 && !env.info().placed[0] {
                            Translation3::new(0.0, 0.0, 0.15) * g
                        } else {
                            Translation3::new(0.0, 0.0, 0.04) * g
                        };
                        // Up first, then across: a straight line drags the plate through the
                        // beam's side.
                        let mut g = g;
                        if tip.translation.vector.z < g.translation.vector.z - 0.02 {
                            g.translation.vector.x = tip.translation.vector.x;
                            g.translation.vector.y = tip.translation.vector.y;
                        }
                        g
                    }
                };
                let d = (goal.translation.vector - tip.translation.vector).norm();
                let s = if d > step_m { step_m / d } else { 1.0 };
                let via = interpolate_pose(&tip, &goal, s);
                let model = &w.geometry().arms()[arm];
                let q = w.robot().arm_q[arm];
                if let Ok(sol) = model.solve_nearest(&(to_base * via), ToolFrame::Fingertips, &q) {
                    for j in 0..ARM_DOF {
                        action[j] = (sol.q[j] - q[j]) as f32;
                    }
                }
            }
            let out = env.step(&[&actions[0], &actions[1]]);
            for arm in 0..2 {
                ret[arm] += f64::from(out.rewards[arm]);
                collisions[arm] += u32::from(out.info.object_collisions[arm]);
                self_collisions += u32::from(arm == 0 && out.info.self_collisions > 0);
                if out.info.picked[arm] && when[0][arm].is_none() {
                    when[0][arm] = Some(t + 1);
                }
                if out.info.placed[arm] && when[1][arm].is_none() {
                    when[1][arm] = Some(t + 1);
                }
            }
            if out.episode_done {
                break;
            }
        }
        for k in 0..2 {
            for arm in 0..2 {
                totals[k][arm] += u32::from(when[k][arm].is_some_and(|s| s <= 30));
            }
        }
        mean_return[0] += ret[0] / n as f64;
        mean_return[1] += ret[1] / n as f64;
        println!(
            "seed {seed}: pick step L {:?} R {:?}, place step L {:?} R {:?}, return {:.3} {:.3}",
            when[0][0], when[0][1], when[1][0], when[1][1], ret[0], ret[1]
        );
    }
    println!(
        "mean return L {:.3} R {:.3}, steps with object collisions L {} R {}, with self-collisions {}",
        mean_return[0], mean_return[1], collisions[0], collisions[1], self_collisions
    );
    println!(
        "within 30 steps of {n}: pick L {} R {}, place L {} R {}",
        totals[0][0], totals[0][1], totals[1][0], totals[1][1]
    );
}
