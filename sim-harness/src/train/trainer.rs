//! The training loop: rollouts of `M` environment steps from the vectorised environments,
//! then `K` epochs of `n` mini-batches of PPO updates per agent.
//!
//! Determinism: the environments are bit-identical for any thread count (see `vec_env`), the
//! policies are evaluated on the calling thread in a fixed order, the update's networks are
//! trained as independent jobs (one per actor and per critic, on the config's threads) whose
//! random numbers are drawn before they start, and every random number comes from the run's
//! seed; so a seed reproduces the run bit for bit, whatever the thread count. A resumed run
//! restores the networks, optimiser states, normalisation statistics, counters and the RNG; its
//! environments start fresh episodes (their states are not checkpointed), so it continues the
//! learning, not the exact bit stream of an uninterrupted run.

use marc_controller::RobotArms;
use marc_controller::base::SHIPPED_WHEELS;
use marc_controller::policy::tanh;
use marc_controller::task::{AgentRole, MAX_AGENTS, OBS_DIM, TaskId};

use super::adam::clip_grad_norm;
use super::checkpoint::{AdamState, AgentCheckpoint, CHECKPOINT_FORMAT, Checkpoint, ObsStats};
use super::config::TrainConfig;
use super::net::{Activations, MlpShape, backward, forward, forward_one};
use super::ppo::{entropy, gae, log_prob, normalise, surrogate_into};
use crate::env::{DECISION_DT_S, TaskEnv};
use crate::rng::Rng;
use crate::vec_env::{ACTION_SLOTS, VecEnv};
use crate::world::Fidelity;

/// The wheel agent's speed scale, rad/s: 4 rad/s on a 0.15 m wheel is 0.6 m/s, just above the
/// base's 0.5 m/s limit.
pub const WHEEL_SPEED_SCALE_RAD_S: f32 = 4.0;
/// Observation clip after normalisation (the controller's `OBS_CLIP`).
const OBS_CLIP: f32 = marc_controller::policy::OBS_CLIP;
/// Observation standard deviations are floored at this (a constant entry stays finite).
const MIN_STD: f64 = 1e-2;

/// One agent's learner.
#[derive(Clone, Debug)]
struct Learner {
    role: AgentRole,
    actor_shape: MlpShape,
    critic_shape: MlpShape,
    actor: Vec<f32>,
    log_std: Vec<f32>,
    critic: Vec<f32>,
    actor_adam: AdamState,
    critic_adam: AdamState,
    stats: ObsStats,
    /// The normalisation in force (frozen for a rollout and its update).
    norm_mean: Vec<f32>,
    norm_std: Vec<f32>,
    scale: Vec<f32>,
}

impl Learner {
    fn new(role: AgentRole, hidden: usize, init_log_std: f32, rng: &mut Rng) -> Self {
        let k = role.action_dim();
        let actor_shape = MlpShape { input: OBS_DIM, hidden, output: k };
        let critic_shape = MlpShape { input: OBS_DIM, hidden, output: 1 };
        let scale = action_scale(role);
        let actor = actor_shape.init(rng, 0.01);
        let critic = critic_shape.init(rng, 1.0);
        Learner {
            role,
            actor_adam: AdamState::new(actor.len() + k),
            critic_adam: AdamState::new(critic.len()),
            actor,
            log_std: vec![init_log_std; k],
            critic,
            actor_shape,
            critic_shape,
            stats: ObsStats { count: 0.0, mean: vec![0.0; OBS_DIM], m2: vec![0.0; OBS_DIM] },
            norm_mean: vec![0.0; OBS_DIM],
            norm_std: vec![1.0; OBS_DIM],
            scale,
        }
    }

    fn normalise(&self, raw: &[f32; OBS_DIM]) -> [f32; OBS_DIM] {
        let mut out = [0.0f32; OBS_DIM];
        for j in 0..OBS_DIM {
            out[j] = ((raw[j] - self.norm_mean[j]) / self.norm_std[j]).clamp(-OBS_CLIP, OBS_CLIP);
        }
        out
    }

    fn observe(&mut self, raw: &[f32; OBS_DIM]) {
        let s = &mut self.stats;
        s.count += 1.0;
        for ((&r, mean), m2) in raw.iter().zip(s.mean.iter_mut()).zip(s.m2.iter_mut()) {
            let x = f64::from(r);
            let d = x - *mean;
            *mean += d / s.count;
            *m2 += d * (x - *mean);
        }
    }

    fn freeze_normalisation(&mut self) {
        let s = &self.stats;
        if s.count < 2.0 {
            return;
        }
        for j in 0..OBS_DIM {
            self.norm_mean[j] = s.mean[j] as f32;
            self.norm_std[j] = (s.m2[j] / s.count).sqrt().max(MIN_STD) as f32;
        }
    }
}

/// Command scales of an agent: arms move at most their speed limit over a decision step;
/// the wheels steer within ±π/2 and turn at most [`WHEEL_SPEED_SCALE_RAD_S`].
pub fn action_scale(role: AgentRole) -> Vec<f32> {
    let arms = RobotArms::<f32>::shipped();
    let dt = DECISION_DT_S as f32;
    match (role, arms) {
        (AgentRole::LeftArm, Ok(a)) => a.left.speed_limits().iter().map(|v| v * dt).collect(),
        (AgentRole::RightArm, Ok(a)) => a.right.speed_limits().iter().map(|v| v * dt).collect(),
        (AgentRole::Wheels, _) => {
            let steer = SHIPPED_WHEELS.iter().map(|w| w.steer_limit as f32);
            steer.chain([WHEEL_SPEED_SCALE_RAD_S; 4]).collect()
        }
        _ => vec![0.1; role.action_dim()],
    }
}

/// Per-update statistics (no `PartialEq`: two runs' timings never agree).
#[derive(Clone, Debug, Default)]
pub struct UpdateStats {
    /// Environment steps so far.
    pub env_steps: u64,
    /// Episodes that ended during the rollout.
    pub episodes: u32,
    /// Mean return per agent of those episodes.
    pub mean_return: Vec<f32>,
    /// Fraction of those episodes with each arm's pick-up (task 4: success).
    pub pick_rate: [f32; 2],
    /// Fraction with each arm's placement (task 4: success).
    pub place_rate: [f32; 2],
    /// Mean policy loss, value loss and entropy over the update's mini-batches (first agent).
    pub losses: [f32; 3],
    /// Wall time of the rollout (environment steps and policy samples), s. Measured only: no
    /// result depends on it.
    pub rollout_s: f64,
    /// Wall time of the PPO update (GAE, epochs of mini-batch gradients, Adam), s.
    pub learn_s: f64,
}

/// A PPO run.
#[derive(Clone, Debug)]
pub struct Trainer {
    config: TrainConfig,
    task: TaskId,
    envs: VecEnv,
    learners: Vec<Learner>,
    rng: Rng,
    obs: Vec<[[f32; OBS_DIM]; MAX_AGENTS]>,
    /// Per env: whether each agent is still acting in the current episode.
    active: Vec<[bool; MAX_AGENTS]>,
    returns: Vec<[f32; MAX_AGENTS]>,
    env_steps: u64,
    updates: u64,
    wall_s: f64,
}

/// The rollout of one update, agent-major.
struct Rollout {
    obs: Vec<Vec<[f32; OBS_DIM]>>,
    u: Vec<Vec<f32>>,
    log_prob: Vec<Vec<f32>>,
    value: Vec<Vec<f32>>,
    reward: Vec<Vec<f32>>,
    terminal: Vec<Vec<bool>>,
    valid: Vec<Vec<bool>>,
}

impl Trainer {
    /// A fresh run.
    pub fn new(config: TrainConfig) -> Result<Self, String> {
        config.check()?;
        let task =
            TaskId::from_name(&config.task).ok_or_else(|| format!("unknown task {:?}", config.task))?;
        let mut env = TaskEnv::shipped(task, Fidelity::Kinematic).map_err(|e| e.to_string())?;
        if config.safety_filter && !env.set_safety_filter(true) {
            return Err("the safety filter could not be built for this scene".into());
        }
        if let Some(n) = config.episode_steps {
            env.set_max_steps(n);
        }
        let mut rng = Rng::new(config.seed);
        let learners = task
            .agents()
            .iter()
            .map(|r| Learner::new(*r, config.hidden, config.init_log_std, &mut rng))
            .collect();
        let mut envs = VecEnv::new(&env, config.envs, config.threads, config.seed);
        let obs = envs.reset();
        let n = config.envs;
        Ok(Trainer {
            config,
            task,
            envs,
            learners,
            rng,
            obs,
            active: vec![[true; MAX_AGENTS]; n],
            returns: vec![[0.0; MAX_AGENTS]; n],
            env_steps: 0,
            updates: 0,
            wall_s: 0.0,
        })
    }

    /// A run continuing from `checkpoint` with `config` (which must be for the same task and
    /// network width).
    pub fn resume(config: TrainConfig, checkpoint: &Checkpoint) -> Result<Self, String> {
        let mut t = Trainer::new(config)?;
        if checkpoint.task != t.task.name() || checkpoint.hidden != t.config.hidden {
            return Err(format!(
                "checkpoint is for {} (width {}), the config for {} (width {})",
                checkpoint.task, checkpoint.hidden, t.config.task, t.config.hidden
            ));
        }
        if checkpoint.agents.len() != t.learners.len() {
            return Err("checkpoint has a different number of agents".into());
        }
        for (l, a) in t.learners.iter_mut().zip(&checkpoint.agents) {
            let ok = a.actor.len() == l.actor.len()
                && a.critic.len() == l.critic.len()
                && a.log_std.len() == l.log_std.len()
                && a.obs_mean.len() == OBS_DIM
                && a.obs_std.len() == OBS_DIM
                && a.actor_adam.m.len() == l.actor.len() + l.log_std.len()
                && a.critic_adam.m.len() == l.critic.len();
            if !ok || a.role != l.role.name() {
                return Err(format!("checkpoint agent {} does not fit the networks", a.role));
            }
            l.actor.clone_from(&a.actor);
            l.log_std.clone_from(&a.log_std);
            l.critic.clone_from(&a.critic);
            l.norm_mean.clone_from(&a.obs_mean);
            l.norm_std.clone_from(&a.obs_std);
            l.actor_adam = a.actor_adam.clone();
            l.critic_adam = a.critic_adam.clone();
            l.stats = a.obs_stats.clone();
        }
        t.rng = Rng::from_state(checkpoint.rng_state);
        t.env_steps = checkpoint.env_steps;
        t.updates = checkpoint.updates;
        t.wall_s = checkpoint.wall_s;
        Ok(t)
    }

    /// Wall time spent training, s (resumed runs included).
    pub fn wall_s(&self) -> f64 {
        self.wall_s
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }
    /// Environment steps so far.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }
    /// Updates so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }
    /// Total updates of the run.
    pub fn total_updates(&self) -> u64 {
        self.config.total_steps.div_ceil((self.config.rollout_len() * self.config.envs) as u64)
    }
    /// True when the run has done its steps.
    pub fn finished(&self) -> bool {
        self.updates >= self.total_updates()
    }
    /// Adds wall time to the run's account.
    pub fn add_wall_time(&mut self, s: f64) {
        self.wall_s += s;
    }

    /// The deterministic command of agent `k` for raw observation `raw` (what the exported
    /// bundle will compute): `tanh(mean(normalise(raw))) · scale`.
    pub fn deterministic_action(&self, k: usize, raw: &[f32; OBS_DIM]) -> Vec<f32> {
        let l = &self.learners[k];
        let x = l.normalise(raw);
        let h = l.actor_shape.hidden;
        let (mut h1, mut h2, mut mean) = (vec![0.0; h], vec![0.0; h], vec![0.0; l.actor_shape.output]);
        forward_one(&l.actor_shape, &l.actor, &x, &mut h1, &mut h2, &mut mean);
        mean.iter().zip(&l.scale).map(|(m, s)| tanh(*m) * s).collect()
    }

    fn collect(&mut self) -> (Rollout, UpdateStats) {
        let t_len = self.config.rollout_len();
        let n_env = self.config.envs;
        let agents = self.learners.len();
        let cap = t_len * n_env;
        let mut r = Rollout {
            obs: vec![Vec::with_capacity(cap); agents],
            u: vec![Vec::with_capacity(cap * 8); agents],
            log_prob: vec![Vec::with_capacity(cap); agents],
            value: vec![Vec::with_capacity(cap); agents],
            reward: vec![Vec::with_capacity(cap); agents],
            terminal: vec![Vec::with_capacity(cap); agents],
            valid: vec![Vec::with_capacity(cap); agents],
        };
        let mut stats = UpdateStats { mean_return: vec![0.0; agents], ..Default::default() };
        let (mut picks, mut places) = ([0u32; 2], [0u32; 2]);
        let mut actions = vec![0.0f32; n_env * MAX_AGENTS * ACTION_SLOTS];
        let mut raw_seen: Vec<Vec<[f32; OBS_DIM]>> = vec![Vec::new(); agents];
        for _ in 0..t_len {
            // Time-major within the rollout: index = t · n_env + e.
            for e in 0..n_env {
                for (a, l) in self.learners.iter().enumerate() {
                    let raw = self.obs[e][a];
                    let x = l.normalise(&raw);
                    if self.active[e][a] {
                        raw_seen[a].push(raw);
                    }
                    let h = l.actor_shape.hidden;
                    let (mut h1, mut h2) = (vec![0.0; h], vec![0.0; h]);
                    let mut mean = vec![0.0; l.actor_shape.output];
                    forward_one(&l.actor_shape, &l.actor, &x, &mut h1, &mut h2, &mut mean);
                    let mut v = [0.0f32];
                    forward_one(&l.critic_shape, &l.critic, &x, &mut h1, &mut h2, &mut v);
                    let u: Vec<f32> = mean
                        .iter()
                        .zip(&l.log_std)
                        .map(|(m, ls)| m + ls.exp() * self.rng.normal() as f32)
                        .collect();
                    let lp = log_prob(&u, &mean, &l.log_std);
                    let base = (e * MAX_AGENTS + a) * ACTION_SLOTS;
                    for (j, (uj, s)) in u.iter().zip(&l.scale).enumerate() {
                        actions[base + j] = tanh(*uj) * s;
                    }
                    r.obs[a].push(x);
                    r.u[a].extend_from_slice(&u);
                    r.log_prob[a].push(lp);
                    r.value[a].push(v[0]);
                    r.valid[a].push(self.active[e][a]);
                }
            }
            let steps = self.envs.step(&actions);
            for (e, s) in steps.iter().enumerate() {
                for a in 0..agents {
                    let reward = if self.active[e][a] { s.outcome.rewards[a] } else { 0.0 };
                    r.reward[a].push(reward);
                    r.terminal[a].push(s.outcome.done[a] || s.reset);
                    self.returns[e][a] += reward;
                }
                if s.reset {
                    stats.episodes += 1;
                    for a in 0..agents {
                        stats.mean_return[a] += self.returns[e][a];
                    }
                    let info = s.outcome.info;
                    for arm in 0..2 {
                        picks[arm] += u32::from(info.picked[arm]);
                        places[arm] += u32::from(info.placed[arm]);
                    }
                    self.returns[e] = [0.0; MAX_AGENTS];
                    self.active[e] = [true; MAX_AGENTS];
                } else {
                    for a in 0..agents {
                        self.active[e][a] &= !s.outcome.done[a];
                    }
                }
                self.obs[e] = s.outcome.observations;
            }
            self.env_steps += n_env as u64;
        }
        if stats.episodes > 0 {
            let n = stats.episodes as f32;
            stats.mean_return.iter_mut().for_each(|v| *v /= n);
            stats.pick_rate = picks.map(|p| p as f32 / n);
            stats.place_rate = places.map(|p| p as f32 / n);
        }
        for (l, seen) in self.learners.iter_mut().zip(&raw_seen) {
            for raw in seen {
                l.observe(raw);
            }
        }
        stats.env_steps = self.env_steps;
        (r, stats)
    }

    /// One update: a rollout, then PPO. Returns the rollout's statistics.
    ///
    /// The PPO part runs as independent jobs, one per network (each agent's actor and critic
    /// have their own parameters and Adam state), on the config's `threads` threads. Every
    /// random number the update uses (the mini-batch shuffles) is drawn first, on this thread,
    /// in the order of the single-threaded loop (agent by agent, epoch by epoch); each job then
    /// runs its own network's epochs in the original order. So the result does not depend on
    /// the thread count or on which thread runs which job.
    pub fn update(&mut self) -> UpdateStats {
        let t0 = std::time::Instant::now();
        let (rollout, mut stats) = self.collect();
        stats.rollout_s = t0.elapsed().as_secs_f64();
        let t1 = std::time::Instant::now();
        let progress = self.updates as f32 / self.total_updates().max(1) as f32;
        let lr = self.config.learning_rate * (1.0 - progress).max(0.0);
        // Per agent: advantages, returns and the epochs' sample orders.
        let mut plans = Vec::with_capacity(self.learners.len());
        for a in 0..self.learners.len() {
            let (adv, ret, samples) = self.advantages(a, &rollout);
            let orders = shuffled_orders(&samples, self.config.epochs, &mut self.rng);
            let mb_size = samples.len().div_ceil(self.config.minibatches).max(1);
            plans.push(Plan { agent: a, orders, mb_size, adv, ret });
        }
        let c = &self.config;
        // One job per network: actors first (they cost a little more), then critics.
        let mut results = vec![JobResult::default(); 2 * self.learners.len()];
        let (actor_results, critic_results) = results.split_at_mut(self.learners.len());
        let mut jobs = Vec::new();
        let mut critics = Vec::new();
        for (((l, plan), ar), cr) in
            self.learners.iter_mut().zip(&plans).zip(actor_results).zip(critic_results)
        {
            let Learner {
                actor_shape, critic_shape, actor, log_std, critic, actor_adam, critic_adam, ..
            } = l;
            let data = Batches { rollout: &rollout, plan, config: c, lr };
            jobs.push(Job {
                net: Net::Actor { shape: *actor_shape, params: actor, log_std, adam: actor_adam },
                data,
                result: ar,
            });
            critics.push(Job {
                net: Net::Critic { shape: *critic_shape, params: critic, adam: critic_adam },
                data,
                result: cr,
            });
        }
        jobs.extend(critics);
        run_jobs(jobs, c.threads);
        if let (Some(actor), Some(critic)) = (results.first(), results.get(self.learners.len())) {
            let batches = actor.batches.max(1) as f32;
            stats.losses = [actor.sums[0] / batches, critic.sums[0] / batches, actor.sums[1] / batches];
        }
        for l in &mut self.learners {
            l.freeze_normalisation();
        }
        self.updates += 1;
        stats.learn_s = t1.elapsed().as_secs_f64();
        stats
    }

    /// Agent `a`'s advantages and returns per rollout sample (GAE per environment, bootstrapped
    /// with the critic's value of the state after the rollout) and its valid samples.
    fn advantages(&self, a: usize, rollout: &Rollout) -> (Vec<f32>, Vec<f32>, Vec<usize>) {
        let (c, l) = (&self.config, &self.learners[a]);
        let n_env = c.envs;
        let t_len = c.rollout_len();
        // Bootstrap values of the states after the rollout.
        let h = l.critic_shape.hidden;
        let (mut h1, mut h2) = (vec![0.0; h], vec![0.0; h]);
        let last: Vec<f32> = (0..n_env)
            .map(|e| {
                let mut v = [0.0f32];
                forward_one(
                    &l.critic_shape,
                    &l.critic,
                    &l.normalise(&self.obs[e][a]),
                    &mut h1,
                    &mut h2,
                    &mut v,
                );
                v[0]
            })
            .collect();
        // GAE per environment (its samples are strided by n_env).
        let mut adv = vec![0.0f32; t_len * n_env];
        let mut ret = vec![0.0f32; t_len * n_env];
        for (e, &last_value) in last.iter().enumerate() {
            let idx: Vec<usize> = (0..t_len).map(|t| t * n_env + e).collect();
            let rw: Vec<f32> = idx.iter().map(|&i| rollout.reward[a][i]).collect();
            let vl: Vec<f32> = idx.iter().map(|&i| rollout.value[a][i]).collect();
            let tm: Vec<bool> = idx.iter().map(|&i| rollout.terminal[a][i]).collect();
            let (ad, rt) = gae(&rw, &vl, &tm, last_value, c.gamma, c.gae_lambda);
            for (k, &i) in idx.iter().enumerate() {
                adv[i] = ad[k];
                ret[i] = rt[k];
            }
        }
        let samples: Vec<usize> = (0..t_len * n_env).filter(|&i| rollout.valid[a][i]).collect();
        (adv, ret, samples)
    }

    /// The run as a checkpoint.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            format: CHECKPOINT_FORMAT,
            task: self.task.name().to_string(),
            hidden: self.config.hidden,
            obs_dim: OBS_DIM,
            control_period_s: crate::world::CONTROL_DT_S as f32,
            decimation: (DECISION_DT_S / crate::world::CONTROL_DT_S).round() as u16,
            agents: self
                .learners
                .iter()
                .map(|l| AgentCheckpoint {
                    role: l.role.name().to_string(),
                    actor: l.actor.clone(),
                    log_std: l.log_std.clone(),
                    critic: l.critic.clone(),
                    obs_mean: l.norm_mean.clone(),
                    obs_std: l.norm_std.clone(),
                    action_scale: l.scale.clone(),
                    actor_adam: l.actor_adam.clone(),
                    critic_adam: l.critic_adam.clone(),
                    obs_stats: l.stats.clone(),
                })
                .collect(),
            seed: self.config.seed,
            env_steps: self.env_steps,
            updates: self.updates,
            wall_s: self.wall_s,
            rng_state: self.rng.state(),
        }
    }
}

/// What one agent's networks learn from in an update: advantages and returns per rollout
/// sample, and the sample order of each epoch (drawn before the update runs).
struct Plan {
    agent: usize,
    /// One permutation of the agent's valid samples per epoch.
    orders: Vec<Vec<usize>>,
    /// Samples per mini-batch (the last one of an epoch may be shorter).
    mb_size: usize,
    adv: Vec<f32>,
    ret: Vec<f32>,
}

/// The epochs' sample orders: Fisher-Yates with the run's RNG, each epoch shuffling the previous
/// epoch's order (the first shuffles `samples`), drawn in the order the update used to draw
/// them while it ran, so a seed gives the same bits as before the update was split into jobs.
fn shuffled_orders(samples: &[usize], epochs: usize, rng: &mut Rng) -> Vec<Vec<usize>> {
    let mut order = samples.to_vec();
    let mut orders = Vec::with_capacity(epochs);
    for _ in 0..epochs {
        for i in (1..order.len()).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
        orders.push(order.clone());
    }
    orders
}

/// The read-only inputs of a job.
#[derive(Clone, Copy)]
struct Batches<'a> {
    rollout: &'a Rollout,
    plan: &'a Plan,
    config: &'a TrainConfig,
    lr: f32,
}

impl Batches<'_> {
    /// The mini-batches in the order they are learnt from: epoch by epoch, in chunks of the
    /// epoch's order.
    fn minibatches(&self) -> impl Iterator<Item = &[usize]> {
        let size = self.plan.mb_size;
        self.plan.orders.iter().flat_map(move |order| order.chunks(size))
    }

    /// The normalised observations of mini-batch `mb`, `[mb.len()][OBS_DIM]`.
    fn observations(&self, mb: &[usize], x: &mut Vec<f32>) {
        let obs = &self.rollout.obs[self.plan.agent];
        x.clear();
        x.extend(mb.iter().flat_map(|&i| obs[i]));
    }
}

/// The network a job updates, borrowed from its learner.
enum Net<'a> {
    /// The policy: the MLP's parameters and the log-std, one Adam state for both.
    Actor { shape: MlpShape, params: &'a mut Vec<f32>, log_std: &'a mut Vec<f32>, adam: &'a mut AdamState },
    /// The value function.
    Critic { shape: MlpShape, params: &'a mut Vec<f32>, adam: &'a mut AdamState },
}

/// What a job reports: its loss sums over the mini-batches (actor: policy loss and entropy;
/// critic: value loss) and the number of mini-batches.
#[derive(Clone, Copy, Debug, Default)]
struct JobResult {
    sums: [f32; 2],
    batches: u32,
}

/// One network's share of an update.
struct Job<'a> {
    net: Net<'a>,
    data: Batches<'a>,
    result: &'a mut JobResult,
}

impl Job<'_> {
    fn run(self) {
        *self.result = match self.net {
            Net::Actor { shape, params, log_std, adam } => {
                actor_epochs(shape, params, log_std, adam, &self.data)
            }
            Net::Critic { shape, params, adam } => critic_epochs(shape, params, adam, &self.data),
        };
    }
}

/// Runs `jobs` on up to `threads` threads (this one included), each thread taking the next
/// job in order when it is free. Jobs share no mutable state, so the results do not depend on
/// the thread count or the schedule.
fn run_jobs(jobs: Vec<Job<'_>>, threads: usize) {
    let threads = threads.clamp(1, jobs.len().max(1));
    if threads == 1 {
        jobs.into_iter().for_each(Job::run);
        return;
    }
    let queue = std::sync::Mutex::new(jobs.into_iter());
    // A poisoned lock only means another job panicked; the scope re-raises that panic.
    let next = || queue.lock().unwrap_or_else(std::sync::PoisonError::into_inner).next();
    let work = || {
        while let Some(job) = next() {
            job.run();
        }
    };
    std::thread::scope(|scope| {
        for _ in 1..threads {
            scope.spawn(work);
        }
        work();
    });
}

/// The actor's epochs: per mini-batch the clipped surrogate with the entropy bonus, its
/// gradient clipped, one Adam step on the MLP's parameters and the log-std together.
fn actor_epochs(
    shape: MlpShape,
    actor: &mut [f32],
    log_std: &mut [f32],
    adam: &mut AdamState,
    data: &Batches<'_>,
) -> JobResult {
    let (c, r, plan) = (data.config, data.rollout, data.plan);
    let a = plan.agent;
    let k = shape.output;
    let n_actor = actor.len();
    let mut out = JobResult::default();
    let mut acts = Activations::default();
    let (mut x, mut mb_adv, mut d_mean) = (Vec::new(), Vec::new(), Vec::new());
    let (mut d_ls, mut d_log_std) = (vec![0.0f32; k], vec![0.0f32; k]);
    let mut grad = vec![0.0f32; n_actor + k];
    let mut params = vec![0.0f32; n_actor + k];
    for mb in data.minibatches() {
        let b = mb.len();
        data.observations(mb, &mut x);
        mb_adv.clear();
        mb_adv.extend(mb.iter().map(|&i| plan.adv[i]));
        normalise(&mut mb_adv);
        forward(&shape, actor, &x, b, &mut acts);
        d_mean.clear();
        d_mean.resize(b * k, 0.0f32);
        d_log_std.iter_mut().for_each(|g| *g = 0.0);
        let mut pg = 0.0f32;
        for (s, &i) in mb.iter().enumerate() {
            let u = &r.u[a][i * k..(i + 1) * k];
            let d_m = &mut d_mean[s * k..(s + 1) * k];
            let mean = &acts.out[s * k..(s + 1) * k];
            let (loss, _, _) =
                surrogate_into(u, r.log_prob[a][i], mb_adv[s], mean, log_std, c.clip, d_m, &mut d_ls);
            pg += loss / b as f32;
            for ((dm, dl), gl) in d_m.iter_mut().zip(d_log_std.iter_mut()).zip(&d_ls) {
                *dm /= b as f32;
                *dl += gl / b as f32;
            }
        }
        // Entropy bonus: −λ2·H, ∂H/∂log_std = 1.
        d_log_std.iter_mut().for_each(|g| *g -= c.entropy_coef);
        grad.iter_mut().for_each(|g| *g = 0.0);
        backward(&shape, actor, &acts, &d_mean, &mut grad[..n_actor]);
        grad[n_actor..].copy_from_slice(&d_log_std);
        clip_grad_norm(&mut grad, c.max_grad_norm);
        params[..n_actor].copy_from_slice(actor);
        params[n_actor..].copy_from_slice(log_std);
        adam.step(&mut params, &grad, data.lr);
        actor.copy_from_slice(&params[..n_actor]);
        log_std.copy_from_slice(&params[n_actor..]);
        out.sums[0] += pg;
        out.sums[1] += entropy(log_std);
        out.batches += 1;
    }
    out
}

/// The critic's epochs: per mini-batch λ1 · mean((V − R)²), its gradient clipped, one Adam
/// step.
fn critic_epochs(shape: MlpShape, critic: &mut [f32], adam: &mut AdamState, data: &Batches<'_>) -> JobResult {
    let (c, plan) = (data.config, data.plan);
    let mut out = JobResult::default();
    let mut acts = Activations::default();
    let (mut x, mut d_v) = (Vec::new(), Vec::new());
    let mut grad = vec![0.0f32; critic.len()];
    for mb in data.minibatches() {
        let b = mb.len();
        data.observations(mb, &mut x);
        forward(&shape, critic, &x, b, &mut acts);
        d_v.clear();
        let mut vl = 0.0f32;
        for (s, &i) in mb.iter().enumerate() {
            let e = acts.out[s] - plan.ret[i];
            vl += e * e / b as f32;
            d_v.push(2.0 * c.value_coef * e / b as f32);
        }
        grad.iter_mut().for_each(|g| *g = 0.0);
        backward(&shape, critic, &acts, &d_v, &mut grad);
        clip_grad_norm(&mut grad, c.max_grad_norm);
        adam.step(critic, &grad, data.lr);
        out.sums[0] += vl;
        out.batches += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::net::tests::backward_by_index;
    use crate::train::ppo::surrogate;

    /// A shipped config made small: 8 environments, 30 steps each per update.
    fn small(task: &str, threads: usize) -> TrainConfig {
        let mut c = TrainConfig::from_file(&TrainConfig::shipped_path(task)).expect("shipped config");
        c.envs = 8;
        c.steps_per_update = 240;
        c.total_steps = 10 * 240;
        c.threads = threads;
        c
    }

    /// The update as it was before it ran as jobs: one thread, agent after agent, per
    /// mini-batch the actor then the critic, the RNG drawn while it runs, the allocating
    /// `surrogate` and the index-loop backward pass. The reference the jobs must match bit
    /// for bit.
    fn reference_update(t: &mut Trainer) -> [f32; 3] {
        let (rollout, _) = t.collect();
        let c = t.config.clone();
        let progress = t.updates as f32 / t.total_updates().max(1) as f32;
        let lr = c.learning_rate * (1.0 - progress).max(0.0);
        let mut first = [0.0f32; 3];
        for a in 0..t.learners.len() {
            let (adv, ret, samples) = t.advantages(a, &rollout);
            let r = &rollout;
            let mut order = samples.clone();
            let mb_size = order.len().div_ceil(c.minibatches).max(1);
            let mut sums = [0.0f32; 3];
            let mut batches = 0u32;
            let mut acts = Activations::default();
            for _ in 0..c.epochs {
                for i in (1..order.len()).rev() {
                    let j = (t.rng.next_u64() % (i as u64 + 1)) as usize;
                    order.swap(i, j);
                }
                for mb in order.chunks(mb_size) {
                    let l = &mut t.learners[a];
                    let k = l.actor_shape.output;
                    let b = mb.len();
                    let x: Vec<f32> = mb.iter().flat_map(|&i| r.obs[a][i]).collect();
                    let mut mb_adv: Vec<f32> = mb.iter().map(|&i| adv[i]).collect();
                    normalise(&mut mb_adv);
                    forward(&l.actor_shape, &l.actor, &x, b, &mut acts);
                    let mut d_mean = vec![0.0f32; b * k];
                    let mut d_log_std = vec![0.0f32; k];
                    let mut pg = 0.0f32;
                    for (s, &i) in mb.iter().enumerate() {
                        let u = &r.u[a][i * k..(i + 1) * k];
                        let mean = &acts.out[s * k..(s + 1) * k];
                        let g = surrogate(u, r.log_prob[a][i], mb_adv[s], mean, &l.log_std, c.clip);
                        pg += g.loss / b as f32;
                        for j in 0..k {
                            d_mean[s * k + j] = g.d_mean[j] / b as f32;
                            d_log_std[j] += g.d_log_std[j] / b as f32;
                        }
                    }
                    d_log_std.iter_mut().for_each(|g| *g -= c.entropy_coef);
                    let mut grad = vec![0.0f32; l.actor.len() + k];
                    backward_by_index(&l.actor_shape, &l.actor, &acts, &d_mean, &mut grad[..l.actor.len()]);
                    grad[l.actor.len()..].copy_from_slice(&d_log_std);
                    clip_grad_norm(&mut grad, c.max_grad_norm);
                    let mut params: Vec<f32> = l.actor.iter().chain(&l.log_std).copied().collect();
                    l.actor_adam.step(&mut params, &grad, lr);
                    let n_actor = l.actor.len();
                    l.actor.copy_from_slice(&params[..n_actor]);
                    l.log_std.copy_from_slice(&params[n_actor..]);
                    forward(&l.critic_shape, &l.critic, &x, b, &mut acts);
                    let mut d_v = vec![0.0f32; b];
                    let mut vl = 0.0f32;
                    for (s, &i) in mb.iter().enumerate() {
                        let e = acts.out[s] - ret[i];
                        vl += e * e / b as f32;
                        d_v[s] = 2.0 * c.value_coef * e / b as f32;
                    }
                    let mut grad = vec![0.0f32; l.critic.len()];
                    backward_by_index(&l.critic_shape, &l.critic, &acts, &d_v, &mut grad);
                    clip_grad_norm(&mut grad, c.max_grad_norm);
                    l.critic_adam.step(&mut l.critic, &grad, lr);
                    sums[0] += pg;
                    sums[1] += vl;
                    sums[2] += entropy(&l.log_std);
                    batches += 1;
                }
            }
            if a == 0 {
                first = sums.map(|s| s / batches.max(1) as f32);
            }
        }
        for l in &mut t.learners {
            l.freeze_normalisation();
        }
        t.updates += 1;
        first
    }

    /// From the same state (after two updates, so the Adam moments and the normalisation are
    /// not trivial), one update on 1, 2, 3 or 8 threads gives the reference's parameters,
    /// optimiser states, RNG state and losses bit for bit: two agents (4 jobs) and three (6).
    #[test]
    fn the_update_equals_the_single_threaded_reference_on_any_thread_count() {
        for task in ["bolt-pick-place", "box-transport"] {
            let mut start = Trainer::new(small(task, 2)).expect("trainer");
            start.update();
            start.update();
            let mut reference = start.clone();
            let losses = reference_update(&mut reference);
            let expect = reference.checkpoint();
            assert!(losses.iter().all(|l| l.is_finite() && *l != 0.0), "{task}: {losses:?}");
            for threads in [1, 2, 3, 8] {
                let mut t = start.clone();
                t.config.threads = threads;
                let stats = t.update();
                let got = t.checkpoint();
                assert_eq!(got.agents, expect.agents, "{task}, {threads} threads");
                assert_eq!(got.rng_state, expect.rng_state, "{task}, {threads} threads");
                assert_eq!(
                    stats.losses.map(f32::to_bits),
                    losses.map(f32::to_bits),
                    "{task}, {threads} threads"
                );
            }
            // And the update did move every network.
            let before = start.checkpoint();
            for (b, e) in before.agents.iter().zip(&expect.agents) {
                assert_ne!(b.actor, e.actor, "{task}");
                assert_ne!(b.critic, e.critic, "{task}");
                assert_ne!(b.log_std, e.log_std, "{task}");
            }
        }
    }
}
