//! The training checkpoint: everything `marc export` needs to write a bundle, and everything
//! `marc train --resume` needs to go on bit for bit. Stored as JSON (f32 values print and
//! parse back exactly with serde_json's shortest round-trip formatting).

use serde::{Deserialize, Serialize};

/// Version of the checkpoint layout.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// Adam's state of one parameter vector.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AdamState {
    /// First-moment estimates.
    pub m: Vec<f32>,
    /// Second-moment estimates.
    pub v: Vec<f32>,
    /// Steps taken.
    pub t: u64,
}

/// Running observation statistics (Welford in f64), frozen into the bundle at export.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObsStats {
    /// Samples seen.
    pub count: f64,
    /// Running means.
    pub mean: Vec<f64>,
    /// Running sums of squared deviations.
    pub m2: Vec<f64>,
}

/// One agent's networks and optimiser state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentCheckpoint {
    /// `"left arm"`, `"right arm"` or `"wheels"` ([`marc_controller::task::AgentRole::name`]).
    pub role: String,
    /// Actor parameters in the controller's MLP layout (`OBS_DIM → hidden → hidden →
    /// action_dim`; see `marc_controller::policy::mlp`): its output is the mean of the
    /// pre-squash Gaussian, the command is `tanh(mean) · action_scale`.
    pub actor: Vec<f32>,
    /// State-independent log standard deviations of the pre-squash Gaussian `[action_dim]`.
    pub log_std: Vec<f32>,
    /// Critic parameters, same layout with one output.
    pub critic: Vec<f32>,
    /// Observation normalisation: means `[OBS_DIM]`.
    pub obs_mean: Vec<f32>,
    /// Observation normalisation: standard deviations `[OBS_DIM]`, > 0.
    pub obs_std: Vec<f32>,
    /// Command scale per action entry (rad per decision step for arms).
    pub action_scale: Vec<f32>,
    /// Adam state of the actor (+ log-std) parameters.
    pub actor_adam: AdamState,
    /// Adam state of the critic parameters.
    pub critic_adam: AdamState,
    /// Observation statistics as accumulated.
    pub obs_stats: ObsStats,
}

/// A training checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// [`CHECKPOINT_FORMAT`].
    pub format: u32,
    /// The task's CLI name.
    pub task: String,
    /// Hidden width of every network (must equal the controller's compiled
    /// `POLICY_WIDTH` to export).
    pub hidden: usize,
    /// Observation length.
    pub obs_dim: usize,
    /// Control cycle period the bundle will run at, s (the controller's 100 Hz).
    pub control_period_s: f32,
    /// Control cycles per policy decision (0.1 s decisions: 10).
    pub decimation: u16,
    /// Agents in bundle order.
    pub agents: Vec<AgentCheckpoint>,
    /// The run's seed.
    pub seed: u64,
    /// Environment steps (decision steps summed over the batch) so far.
    pub env_steps: u64,
    /// PPO updates so far.
    pub updates: u64,
    /// Wall time spent training so far, s.
    pub wall_s: f64,
    /// The trainer's RNG state (xoshiro words), for resume.
    pub rng_state: [u64; 4],
}
