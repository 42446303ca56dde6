//! The training configuration: one TOML file per task (`sim-harness/assets/train/<task>.toml`),
//! defaults from the paper's Table 2 and the authors' code.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// A PPO run's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The task's CLI name.
    pub task: String,
    /// The run's seed.
    pub seed: u64,
    /// N: environment steps in all (decision steps summed over the batch).
    pub total_steps: u64,
    /// M: environment steps per update.
    pub steps_per_update: usize,
    /// n: mini-batches per epoch.
    pub minibatches: usize,
    /// K: epochs per update.
    pub epochs: usize,
    /// Adam's learning rate at the start (it decays linearly to 0).
    pub learning_rate: f32,
    /// ζ: the clip of the probability ratio.
    pub clip: f32,
    /// λ1: the value loss coefficient.
    pub value_coef: f32,
    /// λ2: the entropy coefficient.
    pub entropy_coef: f32,
    /// ξ: GAE's λ.
    pub gae_lambda: f32,
    /// γ: the discount.
    pub gamma: f32,
    /// Gradient 2-norm clip per network.
    pub max_grad_norm: f32,
    /// Hidden width (must equal the controller's compiled width to export).
    pub hidden: usize,
    /// Environments stepped together (the rollout length is `steps_per_update / envs`).
    pub envs: usize,
    /// Threads stepping the environments.
    pub threads: usize,
    /// Initial log standard deviation of the pre-squash Gaussian.
    pub init_log_std: f32,
    /// Save a checkpoint every this many updates (0: only at the end).
    pub checkpoint_every: u64,
    /// Train with the controller's safety filter between the actions and the world (as
    /// deployed), so the policy learns to live with it.
    #[serde(default)]
    pub safety_filter: bool,
    /// Decision steps per training episode (default: the paper's, `TaskId::episode_steps`).
    #[serde(default)]
    pub episode_steps: Option<u32>,
}

impl TrainConfig {
    /// The shipped configuration file of a task.
    pub fn shipped_path(task: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join("train").join(format!("{task}.toml"))
    }

    /// Reads and checks a configuration file.
    pub fn from_file(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let c: TrainConfig = toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        c.check().map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(c)
    }

    /// Checks the ranges.
    pub fn check(&self) -> Result<(), String> {
        let positive = [
            ("steps_per_update", self.steps_per_update),
            ("minibatches", self.minibatches),
            ("epochs", self.epochs),
            ("hidden", self.hidden),
            ("envs", self.envs),
            ("threads", self.threads),
        ];
        for (name, v) in positive {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        if let Some(n) = self.episode_steps
            && !(1..=10_000).contains(&n)
        {
            return Err(format!("episode_steps must be in 1..=10000 (got {n})"));
        }
        if self.steps_per_update < self.envs {
            return Err(format!(
                "steps_per_update ({}) must be at least envs ({})",
                self.steps_per_update, self.envs
            ));
        }
        let unit = [("clip", self.clip), ("gae_lambda", self.gae_lambda), ("gamma", self.gamma)];
        for (name, v) in unit {
            if !(v > 0.0 && v <= 1.0) {
                return Err(format!("{name} must be in (0, 1] (got {v})"));
            }
        }
        let nonneg = [
            ("learning_rate", self.learning_rate),
            ("value_coef", self.value_coef),
            ("entropy_coef", self.entropy_coef),
            ("max_grad_norm", self.max_grad_norm),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be finite and ≥ 0 (got {v})"));
            }
        }
        if !self.init_log_std.is_finite() {
            return Err("init_log_std must be finite".into());
        }
        Ok(())
    }

    /// Rollout length per environment.
    pub fn rollout_len(&self) -> usize {
        (self.steps_per_update / self.envs).max(1)
    }
}
