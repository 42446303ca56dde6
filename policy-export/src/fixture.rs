//! Seeded random checkpoints (untrained) for tests, demos and the CLI's tests: the same seed
//! gives the same checkpoint on every machine ([`marc_sim::rng::Rng`]).

use marc_controller::bundle::param_count;
use marc_controller::task::{AgentRole, OBS_DIM, POLICY_WIDTH, TaskId};
use marc_sim::rng::Rng;
use marc_sim::train::checkpoint::{AdamState, ObsStats};

use crate::{AgentCheckpoint, CHECKPOINT_FORMAT, Checkpoint};

/// Control period of the fixtures, s (the controller's 100 Hz).
pub const CONTROL_PERIOD_S: f32 = 0.01;
/// Control cycles per decision of the fixtures (0.1 s decisions).
pub const DECIMATION: u16 = 10;

/// A checkpoint for `task` with the controller's widths: see [`seeded_checkpoint_with_hidden`].
pub fn seeded_checkpoint(task: TaskId, seed: u64) -> Checkpoint {
    seeded_checkpoint_with_hidden(task, seed, POLICY_WIDTH)
}

/// A checkpoint for `task` with hidden width `hidden`: actor and critic weights uniform in
/// ±1/√fan-in, observation means uniform in [−0.5, 0.5] and standard deviations in [0.2, 2]
/// (small enough that some observations in ±3 hit the ±10 clamp), action scales at half the
/// controller's limit (arms: half a joint's speed limit × the 0.1 s decision period; wheels:
/// 0.5 rad and 10 rad/s), zeroed optimiser state, observation statistics matching the means
/// and deviations.
pub fn seeded_checkpoint_with_hidden(task: TaskId, seed: u64, hidden: usize) -> Checkpoint {
    let mut rng = Rng::new(seed);
    let decision = CONTROL_PERIOD_S * DECIMATION as f32;
    let agents = task
        .agents()
        .iter()
        .map(|&role| {
            let out = role.action_dim();
            let mlp = |outputs: usize, rng: &mut Rng| {
                let mut p = Vec::with_capacity(param_count(OBS_DIM, hidden, outputs));
                for (fan_in, count) in [
                    (OBS_DIM, hidden * OBS_DIM + hidden),
                    (hidden, hidden * hidden + hidden),
                    (hidden, outputs * hidden + outputs),
                ] {
                    let s = 1.0 / (fan_in as f64).sqrt();
                    p.extend((0..count).map(|_| rng.uniform(-s, s) as f32));
                }
                p
            };
            let actor = mlp(out, &mut rng);
            let critic = mlp(1, &mut rng);
            let obs_mean: Vec<f32> = (0..OBS_DIM).map(|_| rng.uniform(-0.5, 0.5) as f32).collect();
            let obs_std: Vec<f32> = (0..OBS_DIM).map(|_| rng.uniform(0.2, 2.0) as f32).collect();
            let half_speed = |arm: &marc_controller::ik::ArmSpec| -> Vec<f32> {
                arm.joints.iter().map(|j| 0.5 * j.velocity as f32 * decision).collect()
            };
            let action_scale = match role {
                AgentRole::LeftArm => half_speed(&marc_controller::ik::LEFT_ARM),
                AgentRole::RightArm => half_speed(&marc_controller::ik::RIGHT_ARM),
                AgentRole::Wheels => vec![0.5, 0.5, 0.5, 0.5, 10.0, 10.0, 10.0, 10.0],
            };
            let count = 1000.0;
            AgentCheckpoint {
                role: role.name().to_string(),
                log_std: vec![-0.5; out],
                actor_adam: AdamState {
                    m: vec![0.0; actor.len() + out],
                    v: vec![0.0; actor.len() + out],
                    t: 0,
                },
                critic_adam: AdamState { m: vec![0.0; critic.len()], v: vec![0.0; critic.len()], t: 0 },
                obs_stats: ObsStats {
                    count,
                    mean: obs_mean.iter().map(|&m| f64::from(m)).collect(),
                    m2: obs_std.iter().map(|&s| f64::from(s) * f64::from(s) * count).collect(),
                },
                actor,
                critic,
                obs_mean,
                obs_std,
                action_scale,
            }
        })
        .collect();
    Checkpoint {
        format: CHECKPOINT_FORMAT,
        task: task.name().to_string(),
        hidden,
        obs_dim: OBS_DIM,
        control_period_s: CONTROL_PERIOD_S,
        decimation: DECIMATION,
        agents,
        seed,
        env_steps: 0,
        updates: 0,
        wall_s: 0.0,
        rng_state: [rng.next_u64(), rng.next_u64(), rng.next_u64(), rng.next_u64()],
    }
}

/// Seed of `marc eval --policy random-net`'s networks (one fixed network per agent for a whole
/// evaluation).
pub const RANDOM_NET_SEED: u64 = 0x7a9d_0e75;

/// Weight scale of [`with_random_networks`]: weights uniform in ±`RANDOM_NET_GAIN`/√fan-in,
/// three times the usual initialisation, so that hidden units and outputs saturate: an agent
/// that pushes hard, one way, for long stretches (i.i.d. noise averages out instead).
pub const RANDOM_NET_GAIN: f64 = 3.0;

/// `bundle` with each agent's network replaced by a seeded random one (weights and biases
/// uniform in ±[`RANDOM_NET_GAIN`]/√fan-in), everything else kept: its normalisers, action
/// scales, timing and filter and phase parameters. The adversary of `marc eval --policy
/// random-net`: a policy as bad as a bundle can be while the controller still loads it.
pub fn with_random_networks(bundle: &[u8], seed: u64) -> Result<Vec<u8>, crate::ExportError> {
    use marc_controller::bundle::{Bundle, bundle_len, write_bundle};
    let parsed = Bundle::parse(bundle).map_err(crate::ExportError::Bundle)?;
    let mut rng = Rng::new(seed);
    let params: Vec<Vec<u8>> = parsed
        .payload
        .agents
        .iter()
        .map(|agent| {
            let outputs = agent.role.action_dim();
            let mut bytes = Vec::with_capacity(agent.params.len());
            for (fan_in, count) in [
                (OBS_DIM, POLICY_WIDTH * OBS_DIM + POLICY_WIDTH),
                (POLICY_WIDTH, POLICY_WIDTH * POLICY_WIDTH + POLICY_WIDTH),
                (POLICY_WIDTH, outputs * POLICY_WIDTH + outputs),
            ] {
                let s = RANDOM_NET_GAIN / (fan_in as f64).sqrt();
                for _ in 0..count {
                    bytes.extend_from_slice(&(rng.uniform(-s, s) as f32).to_le_bytes());
                }
            }
            bytes
        })
        .collect();
    let mut payload = parsed.payload;
    for (agent, p) in payload.agents.iter_mut().zip(&params) {
        agent.params = p;
    }
    let mut out = vec![0u8; bundle_len(&payload).map_err(crate::ExportError::Write)?];
    let written = write_bundle(&payload, &mut out).map_err(crate::ExportError::Write)?;
    out.truncate(written);
    marc_controller::Controller::from_bytes(&out).map_err(crate::ExportError::Controller)?;
    Ok(out)
}
