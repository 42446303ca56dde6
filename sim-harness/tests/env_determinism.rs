//! The environments: bit-identical trajectories for a seed (both fidelities, 1 and 2 threads),
//! episode lengths, the two fidelities agreeing without contact, and the scripted expert
//! completing every task in the dynamic mode.

use marc_controller::task::{MAX_AGENTS, TaskId};
use marc_sim::env::{StepOutcome, TaskEnv};
use marc_sim::expert::Expert;
use marc_sim::rng::Rng;
use marc_sim::vec_env::{ACTION_SLOTS, VecEnv};
use marc_sim::world::{CONTROL_DT_S, Command, Fidelity};

/// Hash of every observation, reward and done flag of a batch run.
fn batch_run_hash(task: TaskId, fidelity: Fidelity, threads: usize, steps: usize) -> u64 {
    let env = TaskEnv::shipped(task, fidelity).expect("env");
    let mut batch = VecEnv::new(&env, 6, threads, 42);
    let mut h = 0xCBF2_9CE4_8422_2325u64;
    let mut fold = |bits: u32| {
        for b in bits.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01B3);
        }
    };
    for obs in batch.reset() {
        obs.iter().flatten().for_each(|v| fold(v.to_bits()));
    }
    let mut rng = Rng::new(7);
    let mut actions = vec![0.0f32; batch.len() * MAX_AGENTS * ACTION_SLOTS];
    for _ in 0..steps {
        for a in actions.iter_mut() {
            *a = (0.3 * rng.normal()) as f32;
        }
        for s in batch.step(&actions) {
            s.outcome.observations.iter().flatten().for_each(|v| fold(v.to_bits()));
            s.outcome.rewards.iter().for_each(|v| fold(v.to_bits()));
            fold(u32::from(s.reset) | (u32::from(s.outcome.done[0]) << 1));
        }
    }
    h
}

#[test]
fn same_seed_same_bits_with_one_and_two_threads_kinematic() {
    for task in TaskId::ALL {
        let one = batch_run_hash(task, Fidelity::Kinematic, 1, 60);
        assert_eq!(one, batch_run_hash(task, Fidelity::Kinematic, 2, 60), "{task}");
        assert_eq!(one, batch_run_hash(task, Fidelity::Kinematic, 1, 60), "{task}");
    }
}

#[test]
fn same_seed_same_bits_with_one_and_two_threads_dynamic() {
    for task in [TaskId::BoltPickPlace, TaskId::BoxTransport] {
        let one = batch_run_hash(task, Fidelity::Dynamic, 1, 30);
        assert_eq!(one, batch_run_hash(task, Fidelity::Dynamic, 2, 30), "{task}");
    }
}

#[test]
fn a_reset_does_not_depend_on_earlier_episodes() {
    // Episode of seed 9 run fresh, and after another episode in the same environment.
    let run = |env: &mut TaskEnv| {
        env.reset(9);
        let mut h = Vec::new();
        for k in 0..15 {
            let a = [0.05 * (k as f32).sin(); 7];
            let out = env.step(&[&a, &a]);
            h.extend(out.observations[0].iter().map(|v| v.to_bits()));
        }
        h
    };
    for fidelity in [Fidelity::Kinematic, Fidelity::Dynamic] {
        let mut fresh = TaskEnv::shipped(TaskId::BoltPickPlace, fidelity).unwrap();
        let mut used = fresh.clone();
        used.reset(4);
        let (_, _) = Expert::run(used.world_mut(), 5.0);
        assert_eq!(run(&mut fresh), run(&mut used), "{fidelity:?}");
    }
}

#[test]
fn different_seeds_give_different_scenes() {
    let mut env = TaskEnv::shipped(TaskId::BoltPickPlace, Fidelity::Kinematic).unwrap();
    let a = env.reset(1);
    let b = env.reset(2);
    assert_ne!(a, b);
    assert_eq!(a, env.reset(1));
}

#[test]
fn episodes_end_at_the_papers_lengths() {
    for task in TaskId::ALL {
        let mut env = TaskEnv::shipped(task, Fidelity::Kinematic).unwrap();
        env.reset(3);
        let mut steps = 0;
        loop {
            let out = env.step(&[&[0.0; 8], &[0.0; 8], &[0.0; 8]]);
            steps += 1;
            if out.episode_done {
                assert!(out.done.iter().all(|&d| d));
                break;
            }
            assert!(steps < 1000);
        }
        assert_eq!(steps, task.episode_steps(), "{task}");
    }
}

#[test]
fn kinematic_and_dynamic_grippers_agree_without_contact() {
    // The same joint trajectory in the air in front of the robot: the dynamic servo lags the
    // kinematic ideal by the PD response, within a stated 2 cm while moving and 1 mm after
    // settling.
    let mut kin = TaskEnv::shipped(TaskId::BoltPickPlace, Fidelity::Kinematic).unwrap();
    let mut dynm = TaskEnv::shipped(TaskId::BoltPickPlace, Fidelity::Dynamic).unwrap();
    assert!(dynm.world().physics_active());
    kin.reset(0);
    dynm.reset(0);
    let start = kin.world().robot().arm_q;
    let mut worst_moving = 0.0f64;
    for k in 0..150 {
        let t = k as f64 * CONTROL_DT_S;
        let mut q = start;
        for (arm, qa) in q.iter_mut().enumerate() {
            qa[0] += 0.3 * (1.5 * t).sin() * if arm == 0 { 1.0 } else { -1.0 };
            qa[3] += -0.3 * (1.0 * t).sin();
            qa[5] += 0.2 * (2.0 * t).sin();
        }
        let command = Command {
            arm_q_target: q,
            arm_qdot_feedforward: [[0.0; 7]; 2],
            gripper_closed: [false; 2],
            wheels: [0.0; 8],
        };
        for env in [&mut kin, &mut dynm] {
            env.world_mut().set_command(command);
            env.world_mut().advance(CONTROL_DT_S);
        }
        for arm in 0..2 {
            let d = (kin.fingertip(arm).translation.vector - dynm.fingertip(arm).translation.vector).norm();
            worst_moving = worst_moving.max(d);
        }
    }
    assert!(worst_moving < 0.02, "moving: {worst_moving} m");
    for env in [&mut kin, &mut dynm] {
        env.world_mut().advance(1.0);
    }
    for arm in 0..2 {
        let d = (kin.fingertip(arm).translation.vector - dynm.fingertip(arm).translation.vector).norm();
        assert!(d < 1e-3, "settled: {d} m");
    }
}

#[test]
fn scripted_expert_completes_every_task_in_the_dynamic_mode() {
    // 100 seeds per task (the bar: at least 95%).
    for task in TaskId::ALL {
        let mut env = TaskEnv::shipped(task, Fidelity::Dynamic).unwrap();
        let mut complete = 0;
        for seed in 0..100 {
            env.reset(seed);
            let (o, _) = Expert::run(env.world_mut(), 20.0);
            complete += u32::from(o.complete());
            assert_eq!(o.self_collisions, 0, "{task} seed {seed}: {o:?}");
        }
        assert!(complete >= 95, "{task}: {complete}/100");
    }
}

/// `task` reset to `seed`, arm `arm`'s fingertips put by IK `height` m straight above its
/// object (gripper pointing down), then one zero-action step: the env and that step.
fn tip_above_object(task: TaskId, seed: u64, arm: usize, height: f64) -> (TaskEnv, StepOutcome) {
    let mut env = TaskEnv::shipped(task, Fidelity::Kinematic).unwrap();
    env.reset(seed);
    let object = env.world().objects()[arm].pose.translation.vector;
    let goal = marc_ik::Pose::from_parts(
        nalgebra::Translation3::from(object + nalgebra::Vector3::new(0.0, 0.0, height)),
        marc_sim::expert::down(0.0),
    );
    let q = env.world().geometry().arms()[arm]
        .solve_nearest(&goal, marc_ik::ToolFrame::Fingertips, &env.world().robot().arm_q[arm])
        .expect("ik")
        .q;
    let mut cmd = env.hold_command();
    cmd.arm_q_target[arm] = q;
    env.world_mut().set_command(cmd);
    env.world_mut().advance(3.0);
    let out = env.step(&[&[0.0; 7], &[0.0; 7]]);
    (env, out)
}

#[test]
fn instant_grants_reward_the_pick_once() {
    // Put the left fingertips on the left bolt by IK: the next step grants the pick (+1).
    let (mut env, out) = tip_above_object(TaskId::BoltPickPlace, 5, 0, 0.03);
    assert!(out.info.picked[0] && !out.info.picked[1], "{:?}", out.info);
    assert!(out.rewards[0] > 0.5, "{:?}", out.rewards);
    assert!(env.world().held_by(0).is_some());
    let again = env.step(&[&[0.0; 7], &[0.0; 7]]);
    assert!(again.rewards[0] < 0.5, "the pick is rewarded once: {:?}", again.rewards);
}

#[test]
fn beam_plate_pays_nothing_for_hovering_before_the_pick() {
    // Task 2's alignment term is a penalty (cos − 1): the right gripper pointing straight down
    // 0.12 m above the bolt (aligned, just out of the grant) earns no positive step reward.
    // With the paper's +0.1 bonus this step paid −0.2 · 0.12 + 0.1 = +0.076.
    let (_, out) = tip_above_object(TaskId::BeamPlate, 3, 1, 0.12);
    assert!(!out.info.picked[1], "{:?}", out.info);
    assert!(out.rewards[1] <= 0.0 && out.rewards[1] > -0.05, "{:?}", out.rewards);
    // Task 1 keeps the paper's bonus.
    let (_, out) = tip_above_object(TaskId::BoltPickPlace, 3, 1, 0.12);
    assert!(!out.info.picked[1] && out.rewards[1] > 0.0, "{:?} {:?}", out.info, out.rewards);
}

#[test]
fn beam_plate_steps_without_a_grant_never_pay() {
    // Every term of task 2's reward but the grants is a penalty, whatever the arms do.
    let mut env = TaskEnv::shipped(TaskId::BeamPlate, Fidelity::Kinematic).unwrap();
    let mut rng = marc_sim::rng::Rng::new(7);
    for seed in 0..4 {
        env.reset(seed);
        let mut before = *env.info();
        loop {
            let a: Vec<Vec<f32>> =
                (0..2).map(|_| (0..7).map(|_| rng.uniform(-0.15, 0.15) as f32).collect()).collect();
            let out = env.step(&[&a[0], &a[1]]);
            for arm in 0..2 {
                let granted =
                    out.info.picked[arm] != before.picked[arm] || out.info.placed[arm] != before.placed[arm];
                assert!(granted || out.rewards[arm] <= 0.0, "seed {seed} arm {arm}: {:?}", out.rewards);
            }
            before = out.info;
            if out.episode_done {
                break;
            }
        }
    }
}

#[test]
fn beam_plate_bolt_counts_as_placed_only_with_the_plate_there() {
    use marc_sim::outcome::Monitor;
    use marc_sim::scene::pose_xyz_yaw;
    let mut env = TaskEnv::shipped(TaskId::BeamPlate, Fidelity::Kinematic).unwrap();
    env.reset(2);
    let w = env.world_mut();
    let slot =
        |w: &marc_sim::world::World, s: usize| w.scene().objects.iter().position(|o| o.slot == s).unwrap();
    let (plate, bolt) = (slot(w, 0), slot(w, 1));
    let target = |w: &marc_sim::world::World, s: usize| {
        let p = w.target_position(s).unwrap();
        pose_xyz_yaw(p.coords.into(), w.scene().target_in_slot(s).unwrap().yaw)
    };
    let mut monitor = Monitor::new(w);
    // The right arm holds the bolt, then it stands at its hole with no plate on the beam.
    w.attach(1, bolt);
    monitor.observe(w);
    let t1 = target(w, 1);
    w.grant_place(bolt, t1);
    monitor.observe(w);
    let o = monitor.outcome(w);
    assert!(o.picked[1] && !o.placed[1], "{o:?}");
    // The plate arrives (held, then at its place): now the bolt is installed too.
    w.attach(0, plate);
    monitor.observe(w);
    let t0 = target(w, 0);
    w.grant_place(plate, t0);
    monitor.observe(w);
    let o = monitor.outcome(w);
    assert!(o.placed[0] && o.placed[1], "{o:?}");
}

#[test]
fn bolt_handover_steps_without_a_grant_never_pay() {
    // Every term of task 3's reward but the grants is a penalty (the alignment and the
    // grippers' facing as cos − 1): no step pays for hovering, holding the bolt out or facing.
    let mut env = TaskEnv::shipped(TaskId::BoltHandover, Fidelity::Kinematic).unwrap();
    let mut rng = Rng::new(11);
    for seed in 0..4 {
        env.reset(seed);
        let mut before = *env.info();
        loop {
            let a: Vec<Vec<f32>> =
                (0..2).map(|_| (0..7).map(|_| rng.uniform(-0.15, 0.15) as f32).collect()).collect();
            let out = env.step(&[&a[0], &a[1]]);
            for arm in 0..2 {
                let granted =
                    out.info.picked[arm] != before.picked[arm] || out.info.placed[arm] != before.placed[arm];
                assert!(granted || out.rewards[arm] <= 0.0, "seed {seed} arm {arm}: {:?}", out.rewards);
            }
            before = out.info;
            if out.episode_done {
                break;
            }
        }
    }
}

/// Task 3 reset to `seed`, the left fingertips put by IK at the hand-over point pointing at the
/// right arm (−y), holding the bolt: the env.
fn left_offers_bolt(seed: u64) -> TaskEnv {
    let mut env = TaskEnv::shipped(TaskId::BoltHandover, Fidelity::Kinematic).unwrap();
    env.reset(seed);
    let handover = env.world().target_position(0).unwrap().coords;
    let goal = marc_ik::Pose::from_parts(
        nalgebra::Translation3::from(handover + nalgebra::Vector3::new(0.0, 0.025, 0.0)),
        marc_sim::expert::sideways(-1.0),
    );
    let q = env.world().geometry().arms()[0]
        .solve_nearest(&goal, marc_ik::ToolFrame::Fingertips, &env.world().robot().arm_q[0])
        .expect("ik")
        .q;
    let mut cmd = env.hold_command();
    cmd.arm_q_target[0] = q;
    env.world_mut().set_command(cmd);
    env.world_mut().advance(3.0);
    let bolt = env.world().scene().objects.iter().position(|o| o.slot == 0).unwrap();
    env.world_mut().grant_grasp(0, bolt, 0.025);
    env
}

#[test]
fn bolt_handover_left_arm_waits_at_the_hand_over_point() {
    // As the controller's HandOver phase: holding the bolt within 0.10 m of the hand-over point,
    // the left arm stays where it is whatever its policy asks; the right arm still moves.
    let mut env = left_offers_bolt(3);
    assert_eq!(env.hand_over_hold(), Some(0), "the left arm gives");
    let q0 = env.world().robot().arm_q;
    for _ in 0..3 {
        let out = env.step(&[&[0.1; 7], &[0.1; 7]]);
        assert!(!out.info.handed_over, "{:?}", out.info);
    }
    let q1 = env.world().robot().arm_q;
    let moved = |a: usize| (0..7).map(|j| (q1[a][j] - q0[a][j]).abs()).fold(0.0, f64::max);
    assert!(moved(0) < 1e-3, "left moved {}", moved(0));
    assert!(moved(1) > 0.1, "right moved {}", moved(1));
    // Without the bolt the left arm is the policy's again.
    let mut env = TaskEnv::shipped(TaskId::BoltHandover, Fidelity::Kinematic).unwrap();
    env.reset(3);
    assert_eq!(env.hand_over_hold(), None);
}
