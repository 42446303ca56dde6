//! Task 3 under the training environment's own grant rules: scripted agents that command joint
//! increments through `TaskEnv::step` (like a policy, the safety filter in the loop) play
//! candidate behaviours, and the probe prints each agent's mean return and when the grants
//! happened, so one can see whether the reward ranks the task first (a debugging aid).
//!
//! Left behaviours: `none` (stays), `pick` (picks the bolt, lifts it and stays), `full` (picks
//! and brings it to the hand-over pose, facing the right arm). Right behaviours: `none`,
//! `hover` (waits 0.16 m short of the take pose, out of the grant), `full` (waits 0.10 m short,
//! takes the bolt once the left gripper holds it, brings it to the beam hole).
//!
//! `cargo run --release -p marc-sim --example handover_probe -- [episodes] [steps] [left]
//! [right] [max m per step] [filter 0/1]`
use marc_controller::task::TaskId;
use marc_ik::path::interpolate_pose;
use marc_ik::{ARM_DOF, Pose, ToolFrame};
use marc_sim::env::TaskEnv;
use marc_sim::expert::{down, sideways};
use marc_sim::world::Fidelity;
use nalgebra::{Translation3, Vector3};

fn at(p: Vector3<f64>, r: nalgebra::Rotation3<f64>) -> Pose<f64> {
    Pose::from_parts(Translation3::from(p), r)
}

fn main() {
    let arg = |k: usize| std::env::args().nth(k);
    let n: u64 = arg(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let episode: u32 = arg(2).and_then(|s| s.parse().ok()).unwrap_or(25);
    let left = arg(3).unwrap_or_else(|| "full".into());
    let right = arg(4).unwrap_or_else(|| "full".into());
    let step_m: f64 = arg(5).and_then(|s| s.parse().ok()).unwrap_or(0.06);
    let filter = arg(6).is_none_or(|s| s != "0");
    let verbose = std::env::var("PROBE_VERBOSE").is_ok();
    let mut env = TaskEnv::shipped(TaskId::BoltHandover, Fidelity::Dynamic).expect("env");
    env.set_max_steps(episode);
    env.set_safety_filter(filter);
    let off = 0.025;
    let mut mean_return = [0.0f64; 2];
    let mut counts = [0u32; 4];
    let mut self_collision_steps = 0u32;
    let mut object_collision_steps = [0u32; 2];
    for seed in 0..n {
        env.reset(seed);
        let mut when = [None::<u32>; 4];
        let mut ret = [0.0f64; 2];
        let mut left_stage = 0;
        for t in 0..episode {
            let w = env.world();
            let to_base = w.base_pose().inverse();
            let bolt_i = w.scene().objects.iter().position(|o| o.slot == 0).unwrap();
            let bolt = w.objects()[bolt_i].pose;
            let handover = w.target_position(0).unwrap().coords;
            let hole = w.target_position(1).unwrap().coords;
            let tips = w.tools().fingertips;
            let mut goals: [Option<Pose<f64>>; 2] = [None, None];
            // Left.
            let held_left = w.held_by(0) == Some(bolt_i);
            let grasp = at(bolt.translation.vector + Vector3::new(0.0, 0.0, off), down(0.0));
            let give = at(handover + Vector3::new(0.0, off, 0.0), sideways(-1.0));
            if left != "none" && !env.info().placed[0] {
                goals[0] = Some(if !held_left && !env.info().picked[0] {
                    if left_stage == 0
                        && (tips[0].translation.vector - grasp.translation.vector).norm() > 0.13
                    {
                        Translation3::new(0.0, 0.0, 0.12) * grasp
                    } else {
                        left_stage = 1;
                        grasp
                    }
                } else if left == "pick" {
                    at(grasp.translation.vector + Vector3::new(0.0, 0.0, 0.15), down(0.0))
                } else {
                    give
                });
            }
            // Right.
            // Where the right fingertips take the bolt: its half away from the left fingertips,
            // the gripper axis along the bolt's (towards its centre); before the left arm holds
            // it, as the expert, at the hand-over point.
            let take = if held_left {
                let c = bolt.translation.vector;
                let axis = bolt.rotation * Vector3::z();
                let away = c - tips[0].translation.vector;
                let dir = if axis.dot(&away) > 0.0 { -axis } else { axis };
                let turn = nalgebra::Rotation3::rotation_between(&Vector3::y(), &dir)
                    .unwrap_or_else(nalgebra::Rotation3::identity);
                at(c - dir * off, turn * sideways(1.0))
            } else {
                at(handover - Vector3::new(0.0, off, 0.0), sideways(1.0))
            };
            let held_right = w.held_by(1) == Some(bolt_i);
            if right != "none" {
                goals[1] = Some(if held_right {
                    // Turned to point down (the bolt upright below the fingertips), the bolt's
                    // centre 0.05 m above the hole; up first when low.
                    let z = tips[1].rotation * Vector3::z();
                    let turn = nalgebra::Rotation3::rotation_between(&z, &-Vector3::z())
                        .unwrap_or_else(nalgebra::Rotation3::identity);
                    let pointing_down = turn * tips[1].rotation;
                    let goal = at(hole + Vector3::new(0.0, 0.0, 0.05 + off), pointing_down);
                    if tips[1].translation.vector.z < 0.75 && tips[1].translation.vector.y > -0.2 {
                        at(tips[1].translation.vector + Vector3::new(0.0, -0.05, 0.06), pointing_down)
                    } else {
                        goal
                    }
                } else if right == "hover" {
                    let back = take.rotation * Vector3::z();
                    at(take.translation.vector - back * 0.16, take.rotation)
                } else if held_left && right == "full" {
                    take
                } else {
                    let back = take.rotation * Vector3::z();
                    at(take.translation.vector - back * 0.10, take.rotation)
                });
            }
            let mut actions = [[0.0f32; ARM_DOF]; 2];
            for (arm, action) in actions.iter_mut().enumerate() {
                let Some(goal) = goals[arm] else { continue };
                let tip = tips[arm];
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
            if verbose {
                let w = env.world();
                let b = w.objects()[bolt_i].pose.translation.vector;
                let tips = w.tools().fingertips.map(|t| t.translation.vector);
                println!(
                    "  t {t:2} r {:+.3} {:+.3} tipL {:.3?} tipR {:.3?} bolt {:.3?} dLR {:.3} self {}",
                    out.rewards[0],
                    out.rewards[1],
                    tips[0].as_slice(),
                    tips[1].as_slice(),
                    b.as_slice(),
                    (tips[0] - tips[1]).norm(),
                    out.info.self_collisions
                );
            }
            for arm in 0..2 {
                ret[arm] += f64::from(out.rewards[arm]);
                object_collision_steps[arm] += u32::from(out.info.object_collisions[arm]);
            }
            self_collision_steps += u32::from(out.info.self_collisions > 0);
            let facts = [out.info.picked[0], out.info.placed[0], out.info.picked[1], out.info.placed[1]];
            for (k, f) in facts.iter().enumerate() {
                if *f && when[k].is_none() {
                    when[k] = Some(t + 1);
                }
            }
            if out.episode_done {
                break;
            }
        }
        for k in 0..4 {
            counts[k] += u32::from(when[k].is_some());
        }
        mean_return[0] += ret[0] / n as f64;
        mean_return[1] += ret[1] / n as f64;
        println!(
            "seed {seed}: L pick {:?} hand-over {:?}; R receipt {:?} place {:?}; return {:.3} {:.3}",
            when[0], when[1], when[2], when[3], ret[0], ret[1]
        );
    }
    println!(
        "left {left} right {right}, {episode} steps, filter {filter}: mean return L {:.3} R {:.3}; of {n}: \
         L pick {} hand-over {}, R receipt {} place {}; steps with self-collisions {}, object \
         collisions L {} R {}",
        mean_return[0],
        mean_return[1],
        counts[0],
        counts[1],
        counts[2],
        counts[3],
        self_collision_steps,
        object_collision_steps[0],
        object_collision_steps[1]
    );
}
