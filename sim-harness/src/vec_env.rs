//! A batch of environments stepped on several threads, bit-identical whatever the thread
//! count: each environment is simulated by one thread from its own state and seed, the batch
//! is split into contiguous chunks, and results are written back in environment order.
//!
//! Finished episodes restart at once with the next seed of their environment's stream
//! ([`episode_stream`]), so a batch is a stream of episodes for training. The seeds are
//! training seeds ([`crate::seeds::training_seed`]): never a validation or test seed.

use crate::env::{Observations, StepOutcome, TaskEnv};
use crate::rng::Rng;
use crate::seeds::training_seed;
use marc_controller::task::MAX_AGENTS;

/// Action slots per agent in the flat action buffer (the longest action, the wheels').
pub const ACTION_SLOTS: usize = 8;

/// The stream environment `env` of a batch seeded `seed` draws its episodes' seeds from
/// (through [`training_seed`]).
pub fn episode_stream(seed: u64, env: u64) -> Rng {
    Rng::fork(seed, env)
}

/// One environment's result of a batch step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatchStep {
    /// The step's outcome (its observations are the next episode's first when `reset`).
    pub outcome: StepOutcome,
    /// The episode ended and the environment was reset.
    pub reset: bool,
}

/// A batch of environments of one task.
#[derive(Clone, Debug)]
pub struct VecEnv {
    envs: Vec<TaskEnv>,
    streams: Vec<Rng>,
    threads: usize,
}

impl VecEnv {
    /// `count` copies of `prototype`, stepped on `threads` threads (at least 1); episode
    /// seeds come from `seed`.
    pub fn new(prototype: &TaskEnv, count: usize, threads: usize, seed: u64) -> Self {
        VecEnv {
            envs: vec![prototype.clone(); count],
            streams: (0..count as u64).map(|k| episode_stream(seed, k)).collect(),
            threads: threads.max(1),
        }
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// True when the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments.
    pub fn envs(&self) -> &[TaskEnv] {
        &self.envs
    }

    /// Resets every environment with the next seed of its stream.
    pub fn reset(&mut self) -> Vec<Observations> {
        self.envs.iter_mut().zip(self.streams.iter_mut()).map(|(e, s)| e.reset(training_seed(s))).collect()
    }

    /// Steps every environment; `actions` holds, per environment, [`MAX_AGENTS`] ×
    /// [`ACTION_SLOTS`] values (agent-major, bundle order).
    pub fn step(&mut self, actions: &[f32]) -> Vec<BatchStep> {
        let per_env = MAX_AGENTS * ACTION_SLOTS;
        let n = self.envs.len();
        let mut out: Vec<Option<BatchStep>> = vec![None; n];
        let chunk = n.div_ceil(self.threads).max(1);
        let run =
            |envs: &mut [TaskEnv], streams: &mut [Rng], results: &mut [Option<BatchStep>], first: usize| {
                for (k, ((env, stream), slot)) in
                    envs.iter_mut().zip(streams.iter_mut()).zip(results.iter_mut()).enumerate()
                {
                    let base = (first + k) * per_env;
                    let agent = |a: usize| {
                        actions.get(base + a * ACTION_SLOTS..base + (a + 1) * ACTION_SLOTS).unwrap_or(&[])
                    };
                    let mut outcome = env.step(&[agent(0), agent(1), agent(2)]);
                    let reset = outcome.episode_done;
                    if reset {
                        outcome.observations = env.reset(training_seed(stream));
                    }
                    *slot = Some(BatchStep { outcome, reset });
                }
            };
        if self.threads == 1 || n <= 1 {
            run(&mut self.envs, &mut self.streams, &mut out, 0);
        } else {
            std::thread::scope(|scope| {
                let parts = self
                    .envs
                    .chunks_mut(chunk)
                    .zip(self.streams.chunks_mut(chunk))
                    .zip(out.chunks_mut(chunk));
                for (i, ((envs, streams), results)) in parts.enumerate() {
                    scope.spawn(move || run(envs, streams, results, i * chunk));
                }
            });
        }
        out.into_iter().flatten().collect()
    }
}
