//! Evaluation with the controller in the loop (the paper's Table 3 protocol, done the way the
//! robot would run): every 10 ms the world is read into a [`SensorFrame`], the no_std
//! [`Controller`] answers with a [`CommandFrame`] (policies → phase machine → IK for the last
//! 10 cm → safety filter), and the command drives the world. The episode is judged by
//! [`crate::outcome::Monitor`], the same judge as for the scripted expert.

use std::time::Instant;

use marc_controller::frames::{FRAME_OBSTACLES, ObstacleBox, WirePose};
use marc_controller::selftest::{FNV64_START, fnv1a64, hash_command};
use marc_controller::task::observation::quaternion_of;
use marc_controller::{CommandFrame, Controller, ExternalActions, Faults, SensorFrame};
use marc_ik::ARM_DOF;

use crate::outcome::{EpisodeOutcome, Monitor};
use crate::rng::Rng;
use crate::robot::Geometry;
use crate::scene::FixedRole;
use crate::world::{CONTROL_DT_S, Command, World};

/// What the controller did over an episode.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerStats {
    /// Control cycles run.
    pub cycles: u64,
    /// Cycles with an IK failure fault.
    pub ik_failures: u64,
    /// Cycles where the safety filter changed the proposal.
    pub filter_interventions: u64,
    /// Cycles where the filter fell back to braking.
    pub filter_fallbacks: u64,
    /// Cycles with any fault.
    pub faulted_cycles: u64,
    /// Wall time of each `Controller::step`, ns (on this machine, in this process).
    pub cycle_ns: Vec<u64>,
    /// FNV-1a 64 over every bit of every command ([`hash_command`]), episode after episode
    /// (merged in order): equal hashes mean the same command stream, bit for bit.
    pub command_hash: u64,
}

impl Default for ControllerStats {
    fn default() -> Self {
        Self {
            cycles: 0,
            ik_failures: 0,
            filter_interventions: 0,
            filter_fallbacks: 0,
            faulted_cycles: 0,
            cycle_ns: Vec::new(),
            command_hash: FNV64_START,
        }
    }
}

impl ControllerStats {
    /// Counts one cycle's command and folds it into the hash (every controller-in-the-loop
    /// runner counts the same way, so their hashes compare).
    pub fn count(&mut self, command: &CommandFrame) {
        self.command_hash = hash_command(self.command_hash, command);
        let s = &command.status;
        self.cycles += 1;
        self.ik_failures += u64::from(s.faults.contains(Faults::IK_FAILED));
        self.filter_fallbacks += u64::from(s.faults.contains(Faults::FILTER_FALLBACK));
        self.filter_interventions += u64::from(s.intervened);
        self.faulted_cycles += u64::from(s.faults != Faults::NONE);
    }

    /// Adds another episode's counts.
    pub fn merge(&mut self, other: &ControllerStats) {
        self.cycles += other.cycles;
        self.ik_failures += other.ik_failures;
        self.filter_interventions += other.filter_interventions;
        self.filter_fallbacks += other.filter_fallbacks;
        self.faulted_cycles += other.faulted_cycles;
        self.cycle_ns.extend_from_slice(&other.cycle_ns);
        self.command_hash = fold_episode_hash(self.command_hash, other.command_hash);
    }
}

/// A run's command hash after one more episode: FNV-1a 64 over the episode's hash (its little
/// endian bytes), from [`FNV64_START`] before the first. A run's hash is so a fold of its
/// episodes' hashes in seed order, which shards of the run can reproduce
/// ([`crate::campaign`]).
pub fn fold_episode_hash(run: u64, episode: u64) -> u64 {
    fnv1a64(run, &episode.to_le_bytes())
}

fn f3(v: &nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// The sensor frame of `world` now (base frame, f32), numbered `sequence`.
pub fn sensor_frame(world: &World, sequence: u32) -> SensorFrame {
    let to_base = world.base_pose().inverse();
    let mut frame = SensorFrame {
        sequence,
        timestamp_us: 1_000_000 + u64::from(sequence) * (CONTROL_DT_S * 1e6).round() as u64,
        arm_q: world.robot().arm_q.map(|q| q.map(|v| v as f32)),
        arm_qdot: world.arm_qdot().map(|q| q.map(|v| v as f32)),
        ..SensorFrame::default()
    };
    for k in 0..4 {
        frame.wheels[k] = world.robot().steer[k] as f32;
        frame.wheels[4 + k] = world.robot().wheel_speed[k] as f32;
    }
    for slot in 0..2 {
        if let Some(i) = world.scene().objects.iter().position(|o| o.slot == slot) {
            let p = to_base * world.objects()[i].pose;
            let r = p.rotation.matrix().map(|x| x as f32);
            frame.objects[slot] =
                WirePose { position: f3(&p.translation.vector), rotation: quaternion_of(&r) };
        }
        if let Some(t) = world.target_position(slot) {
            frame.targets[slot] = f3(&(to_base * t).coords);
        }
    }
    let mut count = 0usize;
    for f in world.scene().fixed.iter().filter(|f| f.role != FixedRole::Floor).take(FRAME_OBSTACLES) {
        let p = to_base * f.pose;
        let m = p.rotation.matrix();
        frame.obstacles[count] = ObstacleBox {
            center: f3(&p.translation.vector),
            half_extents: f.size.map(|s| (0.5 * s) as f32),
            yaw: m[(1, 0)].atan2(m[(0, 0)]) as f32,
        };
        count += 1;
    }
    // The object the task spec lists as an obstacle (task 4's box body: its first part,
    // without the handles), where it stands now.
    if let Some(slot) = world.scene().task.spec().object_as_obstacle
        && count < FRAME_OBSTACLES
        && let Some(o) = world.scene().objects.iter().position(|o| o.slot == slot)
        && let Some((Geometry::Box { size }, local)) = world.scene().objects[o].parts.first()
    {
        let p = to_base * world.objects()[o].pose * local;
        let m = p.rotation.matrix();
        frame.obstacles[count] = ObstacleBox {
            center: f3(&p.translation.vector),
            half_extents: size.map(|s| (0.5 * s) as f32),
            yaw: m[(1, 0)].atan2(m[(0, 0)]) as f32,
        };
        count += 1;
    }
    frame.obstacle_count = count as u8;
    frame
}

/// The world command of a controller command.
pub fn world_command(command: &CommandFrame) -> Command {
    let mut q = [[0.0f64; ARM_DOF]; 2];
    for (qa, ca) in q.iter_mut().zip(&command.arm_q_target) {
        for (v, c) in qa.iter_mut().zip(ca) {
            *v = f64::from(*c);
        }
    }
    let arm_qdot_feedforward = command.arm_qdot.map(|arm| arm.map(f64::from));
    Command {
        arm_q_target: q,
        arm_qdot_feedforward,
        gripper_closed: command.gripper_closed,
        wheels: command.wheels.map(f64::from),
    }
}

/// Runs one episode of `controller` (reset first) on `world` (reset by the caller) for at most
/// `max_s` simulated seconds.
pub fn run_episode(
    world: &mut World,
    controller: &mut Controller<'_>,
    max_s: f64,
) -> (EpisodeOutcome, ControllerStats) {
    run_episode_observed(world, controller, max_s, |_, _| {})
}

/// [`run_episode`], showing `observe` the world before the first cycle (cycle 0) and after
/// each one (its number, from 1): pictures of an episode.
pub fn run_episode_observed(
    world: &mut World,
    controller: &mut Controller<'_>,
    max_s: f64,
    mut observe: impl FnMut(&World, u32),
) -> (EpisodeOutcome, ControllerStats) {
    run_episode_traced(world, controller, max_s, &mut Decider::Bundle, |w, cycle| {
        observe(w, cycle.map_or(0, |c| c.number))
    })
}

/// Who decides the agents' actions in an episode: the bundle's networks, or an adversary in
/// their place (the controller's [`Controller::set_external_actions`]) that shows what safety
/// owes nothing to the policy. The phase machine, IK lines, scripts and filter run as always.
#[derive(Clone, Debug)]
pub enum Decider {
    /// The bundle's networks.
    Bundle,
    /// Every action zero: the arms move only along IK lines and scripted motions.
    Zero,
    /// Every action uniform over its whole range, a new draw every decision, for every agent.
    Random(Rng),
}

impl Decider {
    /// The uniform random adversary of episode `seed` (its own stream, apart from the scene's).
    pub fn random(seed: u64) -> Self {
        Decider::Random(Rng::fork(RANDOM_DECIDER_SEED, seed))
    }

    /// Sets the controller up before the cycle.
    fn before_cycle(&mut self, controller: &mut Controller<'_>, first: bool) {
        match self {
            Decider::Bundle if first => controller.set_external_actions(None),
            Decider::Bundle => {}
            Decider::Zero if first => controller.set_external_actions(Some(ExternalActions::default())),
            Decider::Zero => {}
            Decider::Random(rng) if controller.decides_next() => {
                let mut draw = || rng.uniform(-1.0, 1.0) as f32;
                let mut actions = ExternalActions::default();
                for v in actions.arms.iter_mut().flatten().chain(actions.wheels.iter_mut()) {
                    *v = draw();
                }
                controller.set_external_actions(Some(actions));
            }
            Decider::Random(_) => {}
        }
    }
}

/// The stream [`Decider::random`] forks its episodes' streams from.
const RANDOM_DECIDER_SEED: u64 = 0x0adf_e25a_0000_0001;

/// What one control cycle of [`run_episode_traced`] read and answered.
#[derive(Clone, Copy)]
pub struct TracedCycle<'a, 'b> {
    /// The cycle's number, from 1 (the sensor frame's sequence number).
    pub number: u32,
    /// The sensor frame the controller read: the world at the start of the cycle.
    pub frame: &'a SensorFrame,
    /// The controller's answer to it.
    pub command: &'a CommandFrame,
    /// The controller after the cycle (its state beyond the command's status).
    pub controller: &'a Controller<'b>,
}

/// [`run_episode`], showing `observe` the world before the first cycle (with `None`) and after
/// each one, with the frame that cycle read and the command it answered (a trace of the
/// episode). The loop of every controller-in-the-loop evaluation.
pub fn run_episode_traced(
    world: &mut World,
    controller: &mut Controller<'_>,
    max_s: f64,
    decider: &mut Decider,
    mut observe: impl FnMut(&World, Option<&TracedCycle<'_, '_>>),
) -> (EpisodeOutcome, ControllerStats) {
    controller.reset();
    observe(world, None);
    let mut monitor = Monitor::new(world);
    let mut stats = ControllerStats::default();
    let periods = (max_s / CONTROL_DT_S).ceil() as u32;
    for k in 0..periods {
        let frame = sensor_frame(world, k + 1);
        decider.before_cycle(controller, k == 0);
        let t0 = Instant::now();
        let command = controller.step(&frame);
        stats.cycle_ns.push(t0.elapsed().as_nanos() as u64);
        stats.count(&command);
        world.set_command(world_command(&command));
        world.advance(CONTROL_DT_S);
        monitor.observe(world);
        let cycle = TracedCycle { number: k + 1, frame: &frame, command: &command, controller: &*controller };
        observe(world, Some(&cycle));
        if monitor.finished(world) {
            break;
        }
    }
    (monitor.outcome(world), stats)
}
