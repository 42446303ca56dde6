//! Evaluation campaigns: what one `marc eval` episode leaves behind ([`EpisodeRecord`]), how a
//! run's figures follow from its episodes ([`TaskTally`]), what the policy contributed to them
//! ([`Contribution`]), and shards of a run ([`Shard`], [`ShardFile`]) that [`merge`] puts back
//! together into exactly the episodes a single run has, in seed order.
//!
//! A run is `episodes` consecutive seeds of one [`crate::seeds::SeedSet`]. Shard `K/N` runs the
//! episodes `k` (from 0) with `k % N == K`: interleaved, so every shard gets a mix of the range
//! (episode lengths vary with the seed, and a contiguous block could be all long ones), shard
//! sizes differ by at most one, and any `N` works for any range. Every figure of a run is a sum
//! of integer per-episode counts divided by the episode count, and the run's command hash is a
//! fold of the per-episode hashes in seed order ([`crate::eval::fold_episode_hash`], the hash
//! `marc eval` always printed): so the figures of merged shards are the single run's, bit for
//! bit. Only the cycle times are wall-clock measurements, different in any two runs.

use std::collections::BTreeMap;
use std::fmt;

use marc_controller::CommandFrame;
use marc_controller::phase::Phase;
use marc_controller::selftest::FNV64_START;
use marc_controller::task::spec::TaskSpec;
use serde::{Deserialize, Serialize};

use crate::eval::{ControllerStats, fold_episode_hash};
use crate::outcome::EpisodeOutcome;

/// One shard of a run: episodes `k` with `k % count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, from 0.
    pub index: u64,
    /// How many shards the run is cut into.
    pub count: u64,
}

impl Shard {
    /// The whole run as one shard.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// `K/N` with `0 ≤ K < N` (`$SLURM_ARRAY_TASK_ID/N`, `$JOB_COMPLETION_INDEX/N`).
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad =
            |why: &str| format!("{text:?} is not a shard: {why} (expected K/N with 0 <= K < N, e.g. 0/8)");
        let (k, n) = text.split_once('/').ok_or_else(|| bad("no '/'"))?;
        let index: u64 = k.trim().parse().map_err(|_| bad("K is not a whole number"))?;
        let count: u64 = n.trim().parse().map_err(|_| bad("N is not a whole number"))?;
        if count == 0 {
            return Err(bad("N must be at least 1"));
        }
        if index >= count {
            return Err(bad("K must be below N (shards count from 0)"));
        }
        Ok(Shard { index, count })
    }

    /// Episode `k` of the run (from 0) is this shard's.
    pub fn includes(&self, k: u64) -> bool {
        k % self.count == self.index
    }

    /// This shard's episodes of a run of `episodes`, in order.
    pub fn episodes(&self, episodes: u64) -> impl Iterator<Item = u64> + use<> {
        (self.index..episodes).step_by(self.count.max(1) as usize)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Who moved an arm in a control cycle, by its phase after the cycle (the phase whose motion
/// the cycle commanded).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArmDriver {
    /// A policy phase ([`Phase::uses_policy`]: Approach, Transport). The controller may still
    /// shape the policy's proposal there (slowing near the object, task 3's roll back), and the
    /// safety filter changes any proposal.
    Policy,
    /// An IK phase ([`Phase::uses_ik`]: the grasp, place, receive, lift and retreat lines, and
    /// the joint-space moves inside them).
    Ik,
    /// A scripted phase that is neither: opening the gripper (Release), holding still for the
    /// other arm (HandOver, AwaitLift), and task 4's arms holding above their handles in
    /// Approach while the controller drives the base closer.
    Scripted,
    /// Finished, waiting for the episode to end.
    Done,
    /// Stopped by a fault (or a phase code the harness does not know).
    Hold,
}

impl ArmDriver {
    /// The driver of an arm in `phase`; `base_closing`: the controller is driving the base
    /// towards the box ([`marc_controller::Controller::box_closing`]).
    pub fn of(phase: Option<Phase>, base_closing: bool) -> ArmDriver {
        match phase {
            None | Some(Phase::Hold) => ArmDriver::Hold,
            Some(Phase::Done) => ArmDriver::Done,
            Some(Phase::Approach) if base_closing => ArmDriver::Scripted,
            Some(p) if p.uses_policy() => ArmDriver::Policy,
            Some(p) if p.uses_ik() => ArmDriver::Ik,
            Some(_) => ArmDriver::Scripted,
        }
    }
}

/// Control cycles of one arm by [`ArmDriver`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArmTime {
    /// In a policy phase.
    pub policy: u64,
    /// In an IK phase.
    pub ik: u64,
    /// In another scripted phase.
    pub scripted: u64,
    /// Done.
    pub done: u64,
    /// Held after a fault.
    pub hold: u64,
}

impl ArmTime {
    fn count(&mut self, driver: ArmDriver) {
        *match driver {
            ArmDriver::Policy => &mut self.policy,
            ArmDriver::Ik => &mut self.ik,
            ArmDriver::Scripted => &mut self.scripted,
            ArmDriver::Done => &mut self.done,
            ArmDriver::Hold => &mut self.hold,
        } += 1;
    }

    /// All cycles counted.
    pub fn total(&self) -> u64 {
        self.policy + self.ik + self.scripted + self.done + self.hold
    }

    fn add(&mut self, other: &ArmTime) {
        self.policy += other.policy;
        self.ik += other.ik;
        self.scripted += other.scripted;
        self.done += other.done;
        self.hold += other.hold;
    }
}

/// Control cycles of the wheels (tasks whose base drives), by who commanded them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct WheelTime {
    /// The wheel policy: both arms approach and the controller is not closing in (the
    /// controller uses the policy's wheel command only then).
    pub policy: u64,
    /// The controller drives the base towards the box (task 4's closing in).
    pub scripted: u64,
    /// Neither: the base stands (an arm has started its grasp).
    pub stopped: u64,
}

impl WheelTime {
    /// All cycles counted.
    pub fn total(&self) -> u64 {
        self.policy + self.scripted + self.stopped
    }

    fn add(&mut self, other: &WheelTime) {
        self.policy += other.policy;
        self.scripted += other.scripted;
        self.stopped += other.stopped;
    }
}

/// What the policies contributed to an episode (or, summed, to a run): who moved each arm
/// and the wheels, cycle by cycle, and whether each arm reached the controller's IK
/// hand-overs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Contribution {
    /// Each arm's cycles, `[left, right]`.
    pub arms: [ArmTime; 2],
    /// The wheels' cycles, where the task drives the base.
    pub wheels: Option<WheelTime>,
    /// Episodes in which the arm's policy brought it to its grasp: Approach → Grasp (or →
    /// Receive, task 3's right arm taking the bolt), the IK line started.
    pub grasp_handovers: [u64; 2],
    /// Episodes in which the arm's policy carried its object to the place hand-over:
    /// Transport → Place (the place line started), or → HandOver (task 3's left arm offering
    /// the bolt). Task 4's arms have no Transport: never.
    pub place_handovers: [u64; 2],
}

impl Contribution {
    /// Adds another episode's (or run's) counts.
    pub fn add(&mut self, other: &Contribution) {
        for a in 0..2 {
            self.arms[a].add(&other.arms[a]);
            self.grasp_handovers[a] += other.grasp_handovers[a];
            self.place_handovers[a] += other.place_handovers[a];
        }
        match (&mut self.wheels, &other.wheels) {
            (Some(w), Some(o)) => w.add(o),
            (None, Some(o)) => self.wheels = Some(*o),
            (_, None) => {}
        }
    }

    /// Arm `arm` of a task with `spec` has a place hand-over (it transports its object: not
    /// task 4's, which lift with the partner straight from the grasp).
    pub fn has_place_handover(spec: &TaskSpec, arm: usize) -> bool {
        spec.arms.get(arm).is_some_and(|a| !a.rules.lifts_with_partner)
    }
}

/// Counts an episode's [`Contribution`] cycle by cycle.
#[derive(Clone, Debug)]
pub struct ContributionMeter {
    tally: Contribution,
    previous: [Option<Phase>; 2],
    grasp: [bool; 2],
    place: [bool; 2],
}

impl ContributionMeter {
    /// At the start of an episode of a task whose base drives (`base_drives`) or not.
    pub fn new(base_drives: bool) -> Self {
        let tally = Contribution { wheels: base_drives.then(WheelTime::default), ..Contribution::default() };
        // Every arm starts in Approach (`ArmState::START`).
        Self { tally, previous: [Some(Phase::Approach); 2], grasp: [false; 2], place: [false; 2] }
    }

    /// One control cycle's command, and whether the controller is closing the base in on the
    /// box after it ([`marc_controller::Controller::box_closing`]).
    pub fn observe(&mut self, command: &CommandFrame, base_closing: bool) {
        let phases = [command.status.phase(0), command.status.phase(1)];
        for (a, &phase) in phases.iter().enumerate() {
            self.tally.arms[a].count(ArmDriver::of(phase, base_closing));
            match (self.previous[a], phase) {
                (Some(Phase::Approach), Some(Phase::Grasp | Phase::Receive)) => self.grasp[a] = true,
                (Some(Phase::Transport), Some(Phase::Place | Phase::HandOver)) => self.place[a] = true,
                _ => {}
            }
            self.previous[a] = phase;
        }
        if let Some(w) = &mut self.tally.wheels {
            let both_approach = phases.iter().all(|p| *p == Some(Phase::Approach));
            *if base_closing {
                &mut w.scripted
            } else if both_approach {
                &mut w.policy
            } else {
                &mut w.stopped
            } += 1;
        }
    }

    /// The episode's counts.
    pub fn finish(mut self) -> Contribution {
        self.tally.grasp_handovers = self.grasp.map(u64::from);
        self.tally.place_handovers = self.place.map(u64::from);
        self.tally
    }
}

/// Everything a run keeps of one episode: enough to compute every figure of `marc eval`'s
/// tables and its command hash, exactly.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// The scene seed.
    pub seed: u64,
    /// FNV-1a 64 of the episode's commands ([`ControllerStats::command_hash`]).
    #[serde(with = "hex64")]
    pub command_hash: u64,
    /// Control cycles run.
    pub cycles: u64,
    /// Each arm picked its object.
    pub picked: [bool; 2],
    /// Each arm placed it.
    pub placed: [bool; 2],
    /// Each arm succeeded.
    pub success: [bool; 2],
    /// Self-collisions counted by the judge.
    pub self_collisions: u64,
    /// Collisions with objects: both arms' and the base's.
    pub object_collisions: u64,
    /// Of the arms' collisions, those with fixed obstacles.
    pub obstacle_collisions: u64,
    /// Cycles with an IK failure fault.
    pub ik_failure_cycles: u64,
    /// Cycles in which the safety filter changed the proposal.
    pub filter_interventions: u64,
    /// Cycles in which the filter fell back to braking.
    pub filter_fallbacks: u64,
    /// Cycles with any fault.
    pub faulted_cycles: u64,
    /// Self-collision contacts by pair (`link+link`): how often each began.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub self_collision_pairs: BTreeMap<String, u64>,
    /// What the policies contributed.
    pub contribution: Contribution,
}

impl EpisodeRecord {
    /// The record of the episode of `seed` that ended with `outcome` and `stats`.
    pub fn new(
        seed: u64,
        outcome: &EpisodeOutcome,
        stats: &ControllerStats,
        self_collision_pairs: BTreeMap<String, u64>,
        contribution: Contribution,
    ) -> Self {
        let o = outcome;
        EpisodeRecord {
            seed,
            command_hash: stats.command_hash,
            cycles: stats.cycles,
            picked: o.picked,
            placed: o.placed,
            success: o.success,
            self_collisions: u64::from(o.self_collisions),
            object_collisions: u64::from(o.object_collisions[0] + o.object_collisions[1] + o.base_collisions),
            obstacle_collisions: u64::from(o.fixed_collisions[0] + o.fixed_collisions[1]),
            ik_failure_cycles: stats.ik_failures,
            filter_interventions: stats.filter_interventions,
            filter_fallbacks: stats.filter_fallbacks,
            faulted_cycles: stats.faulted_cycles,
            self_collision_pairs,
            contribution,
        }
    }
}

/// The sums over a run's episodes, in seed order: what its table row is computed from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskTally {
    /// Episodes.
    pub episodes: u64,
    /// Control cycles.
    pub cycles: u64,
    /// Episodes in which each arm picked.
    pub picked: [u64; 2],
    /// ... placed.
    pub placed: [u64; 2],
    /// ... succeeded.
    pub success: [u64; 2],
    /// Self-collisions.
    pub self_collisions: u64,
    /// Object collisions.
    pub object_collisions: u64,
    /// Of those, with obstacles.
    pub obstacle_collisions: u64,
    /// IK failure cycles.
    pub ik_failure_cycles: u64,
    /// Filter interventions (cycles).
    pub filter_interventions: u64,
    /// Filter fallbacks (cycles).
    pub filter_fallbacks: u64,
    /// Faulted cycles.
    pub faulted_cycles: u64,
    /// Self-collision pairs, summed.
    pub self_collision_pairs: BTreeMap<String, u64>,
    /// Contributions, summed.
    pub contribution: Contribution,
    /// The episodes' command hashes folded in order: `marc eval`'s `command_hash`.
    pub command_hash: u64,
}

impl TaskTally {
    /// The sums over `records`, taken in the order given (seed order for a run).
    pub fn of(records: &[EpisodeRecord]) -> Self {
        let mut t = TaskTally {
            episodes: 0,
            cycles: 0,
            picked: [0; 2],
            placed: [0; 2],
            success: [0; 2],
            self_collisions: 0,
            object_collisions: 0,
            obstacle_collisions: 0,
            ik_failure_cycles: 0,
            filter_interventions: 0,
            filter_fallbacks: 0,
            faulted_cycles: 0,
            self_collision_pairs: BTreeMap::new(),
            contribution: Contribution::default(),
            command_hash: FNV64_START,
        };
        for r in records {
            t.episodes += 1;
            t.cycles += r.cycles;
            for a in 0..2 {
                t.picked[a] += u64::from(r.picked[a]);
                t.placed[a] += u64::from(r.placed[a]);
                t.success[a] += u64::from(r.success[a]);
            }
            t.self_collisions += r.self_collisions;
            t.object_collisions += r.object_collisions;
            t.obstacle_collisions += r.obstacle_collisions;
            t.ik_failure_cycles += r.ik_failure_cycles;
            t.filter_interventions += r.filter_interventions;
            t.filter_fallbacks += r.filter_fallbacks;
            t.faulted_cycles += r.faulted_cycles;
            for (pair, n) in &r.self_collision_pairs {
                *t.self_collision_pairs.entry(pair.clone()).or_default() += n;
            }
            t.contribution.add(&r.contribution);
            t.command_hash = fold_episode_hash(t.command_hash, r.command_hash);
        }
        t
    }
}

/// A summary of `Controller::step`'s wall times: a measurement of one machine at one time, not
/// part of what shards reproduce.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CycleTimes {
    /// Cycles timed.
    pub count: u64,
    /// Their sum, ns.
    pub sum_ns: u64,
    /// The longest, ns.
    pub max_ns: u64,
    /// The 99th percentile (nearest rank), ns. Merged: the largest of the shards' (no smaller
    /// than the campaign's own 99th percentile: each shard has at most 1 % of its cycles above
    /// its own).
    pub p99_ns: u64,
}

impl CycleTimes {
    /// The summary of `ns`, sorted here.
    pub fn of(ns: &[u64]) -> Self {
        let mut sorted = ns.to_vec();
        sorted.sort_unstable();
        let rank = |p: f64| {
            if sorted.is_empty() {
                return 0;
            }
            let k = ((sorted.len() - 1) as f64 * p).round() as usize;
            sorted[k.min(sorted.len() - 1)]
        };
        CycleTimes {
            count: sorted.len() as u64,
            sum_ns: sorted.iter().sum(),
            max_ns: rank(1.0),
            p99_ns: rank(0.99),
        }
    }

    /// The mean, µs.
    pub fn mean_us(&self) -> f64 {
        self.sum_ns as f64 / self.count.max(1) as f64 / 1000.0
    }

    fn merge(&mut self, other: &CycleTimes) {
        self.count += other.count;
        self.sum_ns += other.sum_ns;
        self.max_ns = self.max_ns.max(other.max_ns);
        self.p99_ns = self.p99_ns.max(other.p99_ns);
    }
}

/// The `format` of a shard file.
pub const SHARD_FORMAT: &str = "marc-eval-shard";
/// The version of the shard file's layout.
pub const SHARD_VERSION: u32 = 1;

/// What makes two shards parts of the same run: everything that decides an episode's bits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunIdentity {
    /// The tasks, in the order run.
    pub tasks: Vec<String>,
    /// Each task's bundle file's CRC-32 (hex), in task order.
    pub bundle_crc32: Vec<String>,
    /// `kinematic` or `dynamic`.
    pub mode: String,
    /// Who decided the actions (`shipped`, `zero`, ...).
    pub policy: String,
    /// The safety filter was on.
    pub filter: bool,
    /// The seed set.
    pub set: String,
    /// The run's first seed.
    pub first_seed: u64,
    /// Episodes per task of the whole run.
    pub episodes: u64,
    /// Simulated time limit per episode, s.
    pub max_time_s: f64,
    /// How many shards the run is cut into.
    pub shards: u64,
}

impl RunIdentity {
    /// The fields in which `other` differs from `self`: `name: ours vs theirs`.
    pub fn differences(&self, other: &RunIdentity) -> Vec<String> {
        let mut out = Vec::new();
        let mut check = |name: &str, a: String, b: String| {
            if a != b {
                out.push(format!("{name} {a} vs {b}"));
            }
        };
        check("tasks", self.tasks.join(","), other.tasks.join(","));
        check("bundle CRC-32s", self.bundle_crc32.join(","), other.bundle_crc32.join(","));
        check("mode", self.mode.clone(), other.mode.clone());
        check("policy", self.policy.clone(), other.policy.clone());
        check("filter", self.filter.to_string(), other.filter.to_string());
        check("set", self.set.clone(), other.set.clone());
        check("first seed", self.first_seed.to_string(), other.first_seed.to_string());
        check("episodes", self.episodes.to_string(), other.episodes.to_string());
        // Rust prints the shortest text that reads back to the same bits, so different bits
        // print differently (and the JSON round trip keeps them: serde_json's float_roundtrip).
        check("max time", format!("{} s", self.max_time_s), format!("{} s", other.max_time_s));
        check("shard count", self.shards.to_string(), other.shards.to_string());
        out
    }
}

/// One task's part of a shard.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardTask {
    /// The task's CLI name.
    pub task: String,
    /// The bundle file as the shard's machine named it.
    pub bundle: String,
    /// The shard's episodes of this task, in seed order.
    pub episodes: Vec<EpisodeRecord>,
    /// The controller's cycle times in them.
    pub cycle_times: CycleTimes,
    /// Wall time of the task's episodes, s (merged: the shards' sum).
    pub wall_s: f64,
}

/// What `marc eval --shard K/N --json F` writes: the run it belongs to, which shard it is, and
/// its episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardFile {
    /// [`SHARD_FORMAT`].
    pub format: String,
    /// [`SHARD_VERSION`].
    pub version: u32,
    /// The run.
    pub run: RunIdentity,
    /// Which shard.
    pub shard: Shard,
    /// Each task's episodes, in the run's task order.
    pub tasks: Vec<ShardTask>,
    /// The CRC-32 of the `marc` binary that ran it (hex): shards from different builds are
    /// merged with a warning, since a rebuilt controller may command other bits.
    pub binary_crc32: Option<String>,
}

/// A shard file and the name it is known by (its path).
#[derive(Clone, Debug)]
pub struct NamedShard {
    /// Where it came from.
    pub name: String,
    /// Its contents.
    pub file: ShardFile,
}

/// A run put back together from its shards.
#[derive(Clone, Debug, PartialEq)]
pub struct MergedRun {
    /// The run.
    pub run: RunIdentity,
    /// Each task's episodes in seed order, cycle times merged, wall times summed, the bundle
    /// named as shard 0 named it.
    pub tasks: Vec<ShardTask>,
    /// Names of shards built by another binary than shard 0 (see [`ShardFile::binary_crc32`]).
    pub other_binaries: Vec<String>,
}

/// Why shards do not make one run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MergeError {
    /// Nothing to merge.
    NoShards,
    /// A file is not a shard of this format version.
    NotAShard {
        /// The file.
        name: String,
        /// What it says it is.
        found: String,
    },
    /// A shard is of another run.
    OtherRun {
        /// The shard.
        name: String,
        /// The first shard, whose run the others must match.
        first: String,
        /// How they differ.
        differences: Vec<String>,
    },
    /// A shard's index is not below the run's shard count.
    BadIndex {
        /// The shard.
        name: String,
        /// Its shard.
        shard: Shard,
        /// The run's shard count.
        shards: u64,
    },
    /// Two files are the same shard.
    Duplicate {
        /// The shard.
        shard: Shard,
        /// The file that had it first.
        first: String,
        /// The file that has it again.
        again: String,
    },
    /// Shards are missing.
    Missing {
        /// The missing shards' indices.
        missing: Vec<u64>,
        /// The run's shard count.
        shards: u64,
    },
    /// A shard does not hold exactly its episodes.
    WrongEpisodes {
        /// The shard.
        name: String,
        /// The task.
        task: String,
        /// What is wrong.
        why: String,
    },
}

impl fmt::Display for MergeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MergeError::NoShards => write!(f, "no shard files to merge"),
            MergeError::NotAShard { name, found } => write!(
                f,
                "{name} is not a `marc eval --shard` file ({found}; expected format {SHARD_FORMAT:?} version {SHARD_VERSION})"
            ),
            MergeError::OtherRun { name, first, differences } => {
                write!(f, "{name} is a shard of another run than {first}: {}", differences.join("; "))
            }
            MergeError::BadIndex { name, shard, shards } => {
                write!(f, "{name} is shard {shard}, but its run has {shards} shards")
            }
            MergeError::Duplicate { shard, first, again } => {
                write!(f, "shard {shard} is there twice: {first} and {again}")
            }
            MergeError::Missing { missing, shards } => {
                let list: Vec<String> = missing.iter().map(|k| format!("{k}/{shards}")).collect();
                write!(f, "the run has {shards} shards; missing: {}", list.join(", "))
            }
            MergeError::WrongEpisodes { name, task, why } => write!(f, "{name}, {task}: {why}"),
        }
    }
}

impl std::error::Error for MergeError {}

/// Checks that `shards` are the parts of one run, each exactly once and each holding exactly
/// its episodes, and puts the run back together.
pub fn merge(shards: &[NamedShard]) -> Result<MergedRun, MergeError> {
    let first = shards.first().ok_or(MergeError::NoShards)?;
    for s in shards {
        if s.file.format != SHARD_FORMAT || s.file.version != SHARD_VERSION {
            let found = format!("format {:?} version {}", s.file.format, s.file.version);
            return Err(MergeError::NotAShard { name: s.name.clone(), found });
        }
    }
    let run = &first.file.run;
    for s in shards {
        let differences = run.differences(&s.file.run);
        if !differences.is_empty() {
            return Err(MergeError::OtherRun {
                name: s.name.clone(),
                first: first.name.clone(),
                differences,
            });
        }
        if s.file.shard.count != run.shards || s.file.shard.index >= run.shards {
            return Err(MergeError::BadIndex {
                name: s.name.clone(),
                shard: s.file.shard,
                shards: run.shards,
            });
        }
    }
    let mut by_index: BTreeMap<u64, &NamedShard> = BTreeMap::new();
    for s in shards {
        if let Some(had) = by_index.insert(s.file.shard.index, s) {
            return Err(MergeError::Duplicate {
                shard: s.file.shard,
                first: had.name.clone(),
                again: s.name.clone(),
            });
        }
    }
    let missing: Vec<u64> = (0..run.shards).filter(|k| !by_index.contains_key(k)).collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing { missing, shards: run.shards });
    }
    for s in by_index.values() {
        check_episodes(s, run)?;
    }
    let mut tasks = Vec::new();
    for (t, name) in run.tasks.iter().enumerate() {
        let mut episodes: Vec<EpisodeRecord> = Vec::with_capacity(run.episodes as usize);
        let mut cycle_times = CycleTimes::default();
        let mut wall_s = 0.0;
        for s in by_index.values() {
            let part = &s.file.tasks[t];
            episodes.extend(part.episodes.iter().cloned());
            cycle_times.merge(&part.cycle_times);
            wall_s += part.wall_s;
        }
        // The shards' seeds were checked: disjoint, covering the range.
        episodes.sort_by_key(|r| r.seed);
        let bundle = by_index.values().next().map(|s| s.file.tasks[t].bundle.clone()).unwrap_or_default();
        tasks.push(ShardTask { task: name.clone(), bundle, episodes, cycle_times, wall_s });
    }
    let binary = &by_index.values().next().map(|s| s.file.binary_crc32.clone()).unwrap_or_default();
    let other_binaries =
        by_index.values().filter(|s| &s.file.binary_crc32 != binary).map(|s| s.name.clone()).collect();
    Ok(MergedRun { run: run.clone(), tasks, other_binaries })
}

/// Shard `s` holds its run's tasks in order, and for each exactly its episodes' seeds.
fn check_episodes(s: &NamedShard, run: &RunIdentity) -> Result<(), MergeError> {
    let names: Vec<&str> = s.file.tasks.iter().map(|t| t.task.as_str()).collect();
    if names != run.tasks.iter().map(String::as_str).collect::<Vec<_>>() {
        return Err(MergeError::WrongEpisodes {
            name: s.name.clone(),
            task: names.join(","),
            why: format!("holds tasks {} where the run has {}", names.join(","), run.tasks.join(",")),
        });
    }
    for t in &s.file.tasks {
        let expected: Vec<u64> = s.file.shard.episodes(run.episodes).map(|k| run.first_seed + k).collect();
        let found: Vec<u64> = t.episodes.iter().map(|r| r.seed).collect();
        if found != expected {
            let at = expected
                .iter()
                .zip(&found)
                .position(|(a, b)| a != b)
                .unwrap_or(expected.len().min(found.len()));
            let show = |v: Option<&u64>| v.map_or("nothing".to_string(), |s| format!("seed {s}"));
            return Err(MergeError::WrongEpisodes {
                name: s.name.clone(),
                task: t.task.clone(),
                why: format!(
                    "shard {} should hold {} episodes (seeds {} + k, k % {} == {}) and holds {}; episode {at} of it is {} where {} was expected",
                    s.file.shard,
                    expected.len(),
                    run.first_seed,
                    s.file.shard.count,
                    s.file.shard.index,
                    found.len(),
                    show(found.get(at)),
                    show(expected.get(at)),
                ),
            });
        }
    }
    Ok(())
}

/// A `u64` as 16 hex digits in JSON (JSON readers that hold numbers as doubles would round a
/// 64-bit hash).
mod hex64 {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &u64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{v:016x}"))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        let text = String::deserialize(d)?;
        u64::from_str_radix(&text, 16).map_err(|e| serde::de::Error::custom(format!("hash {text:?}: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cut_a_run_into_disjoint_covering_parts() {
        assert_eq!(Shard::parse("2/5"), Ok(Shard { index: 2, count: 5 }));
        for bad in ["5/5", "1/0", "x/2", "3", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let mut seen = vec![0u32; 23];
        for index in 0..4 {
            for k in (Shard { index, count: 4 }).episodes(23) {
                assert!(Shard { index, count: 4 }.includes(k));
                seen[k as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&n| n == 1), "{seen:?}");
        assert_eq!(Shard::WHOLE.episodes(3).collect::<Vec<_>>(), vec![0, 1, 2]);
    }

    #[test]
    fn arm_drivers_follow_the_phase() {
        assert_eq!(ArmDriver::of(Some(Phase::Approach), false), ArmDriver::Policy);
        assert_eq!(ArmDriver::of(Some(Phase::Approach), true), ArmDriver::Scripted);
        assert_eq!(ArmDriver::of(Some(Phase::Transport), false), ArmDriver::Policy);
        for p in [Phase::Grasp, Phase::Place, Phase::Receive, Phase::Lift, Phase::Retreat] {
            assert_eq!(ArmDriver::of(Some(p), false), ArmDriver::Ik, "{p:?}");
        }
        for p in [Phase::Release, Phase::HandOver, Phase::AwaitLift] {
            assert_eq!(ArmDriver::of(Some(p), false), ArmDriver::Scripted, "{p:?}");
        }
        assert_eq!(ArmDriver::of(Some(Phase::Done), false), ArmDriver::Done);
        assert_eq!(ArmDriver::of(Some(Phase::Hold), false), ArmDriver::Hold);
        assert_eq!(ArmDriver::of(None, false), ArmDriver::Hold);
    }

    fn command(left: Phase, right: Phase) -> CommandFrame {
        let mut c = CommandFrame::default();
        c.status.phases = [left.code(), right.code()];
        c
    }

    #[test]
    fn the_meter_counts_hand_overs_once_and_every_cycle() {
        let mut m = ContributionMeter::new(true);
        let cycles = [
            (Phase::Approach, Phase::Approach, false),
            (Phase::Approach, Phase::Approach, true),
            (Phase::Grasp, Phase::Approach, false),
            (Phase::Transport, Phase::Receive, false),
            (Phase::Place, Phase::Transport, false),
            (Phase::Transport, Phase::Hold, false),
            (Phase::Place, Phase::Hold, false),
            (Phase::Done, Phase::Hold, false),
        ];
        for (l, r, closing) in cycles {
            m.observe(&command(l, r), closing);
        }
        let c = m.finish();
        assert_eq!(c.grasp_handovers, [1, 1]);
        // The left arm went Transport → Place twice (a restart): one episode, counted once.
        assert_eq!(c.place_handovers, [1, 0]);
        assert_eq!(c.arms[0], ArmTime { policy: 3, ik: 3, scripted: 1, done: 1, hold: 0 });
        assert_eq!(c.arms[1], ArmTime { policy: 3, ik: 1, scripted: 1, done: 0, hold: 3 });
        assert_eq!(c.wheels, Some(WheelTime { policy: 1, scripted: 1, stopped: 6 }));
        assert_eq!(c.arms[0].total(), cycles.len() as u64);
        let mut sum = c;
        sum.add(&c);
        assert_eq!(sum.grasp_handovers, [2, 2]);
        assert_eq!(sum.wheels.map(|w| w.total()), Some(16));
        assert_eq!(ContributionMeter::new(false).finish().wheels, None);
    }

    fn record(seed: u64) -> EpisodeRecord {
        EpisodeRecord {
            seed,
            command_hash: seed.wrapping_mul(0x9E37_79B9_7F4A_7C15),
            cycles: 10 + seed % 7,
            picked: [seed.is_multiple_of(2), true],
            placed: [seed.is_multiple_of(3), false],
            success: [false, seed.is_multiple_of(5)],
            self_collisions: seed % 2,
            object_collisions: 0,
            obstacle_collisions: 0,
            ik_failure_cycles: 1,
            filter_interventions: seed,
            filter_fallbacks: 0,
            faulted_cycles: 1,
            self_collision_pairs: BTreeMap::new(),
            contribution: Contribution::default(),
        }
    }

    fn run(shards: u64) -> RunIdentity {
        RunIdentity {
            tasks: vec!["bolt-pick-place".into()],
            bundle_crc32: vec!["01234567".into()],
            mode: "kinematic".into(),
            policy: "shipped".into(),
            filter: true,
            set: "validation".into(),
            first_seed: 1_000_000,
            episodes: 7,
            max_time_s: 10.0,
            shards,
        }
    }

    fn shard(index: u64, count: u64) -> NamedShard {
        let r = run(count);
        let s = Shard { index, count };
        let episodes = s.episodes(r.episodes).map(|k| record(r.first_seed + k)).collect();
        let task = ShardTask {
            task: r.tasks[0].clone(),
            bundle: "b".into(),
            episodes,
            cycle_times: CycleTimes { count: 3, sum_ns: 30, max_ns: 20 + index, p99_ns: 10 + index },
            wall_s: 1.0,
        };
        let file = ShardFile {
            format: SHARD_FORMAT.into(),
            version: SHARD_VERSION,
            run: r,
            shard: s,
            tasks: vec![task],
            binary_crc32: Some("00000000".into()),
        };
        NamedShard { name: format!("s{index}.json"), file }
    }

    #[test]
    fn merged_shards_are_the_single_run() {
        let single = shard(0, 1);
        let parts = [shard(2, 3), shard(0, 3), shard(1, 3)];
        let merged = merge(&parts).expect("a complete set");
        assert_eq!(merged.tasks[0].episodes, single.file.tasks[0].episodes);
        assert_eq!(TaskTally::of(&merged.tasks[0].episodes), TaskTally::of(&single.file.tasks[0].episodes));
        assert_eq!(merged.tasks[0].cycle_times, CycleTimes { count: 9, sum_ns: 90, max_ns: 22, p99_ns: 12 });
        assert_eq!(merged.tasks[0].wall_s, 3.0);
        // A different fold order gives a different hash: the order is part of the definition.
        let mut reversed = single.file.tasks[0].episodes.clone();
        reversed.reverse();
        assert_ne!(
            TaskTally::of(&reversed).command_hash,
            TaskTally::of(&single.file.tasks[0].episodes).command_hash
        );
    }

    #[test]
    fn incomplete_or_foreign_shards_are_refused() {
        assert_eq!(merge(&[]), Err(MergeError::NoShards));
        let missing = merge(&[shard(0, 3), shard(2, 3)]);
        assert_eq!(missing, Err(MergeError::Missing { missing: vec![1], shards: 3 }));
        let twice = merge(&[shard(0, 2), shard(1, 2), shard(1, 2)]);
        assert!(
            matches!(twice, Err(MergeError::Duplicate { shard: Shard { index: 1, count: 2 }, .. })),
            "{twice:?}"
        );
        let mut other = shard(1, 2);
        other.file.run.mode = "dynamic".into();
        let e = merge(&[shard(0, 2), other]);
        assert!(
            matches!(&e, Err(MergeError::OtherRun { differences, .. }) if differences == &["mode kinematic vs dynamic"]),
            "{e:?}"
        );
        let mut crc = shard(1, 2);
        crc.file.run.bundle_crc32 = vec!["89abcdef".into()];
        assert!(matches!(merge(&[shard(0, 2), crc]), Err(MergeError::OtherRun { .. })));
        let mut short = shard(1, 2);
        short.file.tasks[0].episodes.pop();
        assert!(matches!(merge(&[shard(0, 2), short]), Err(MergeError::WrongEpisodes { .. })));
        let mut wrong = shard(1, 2);
        wrong.file.tasks[0].episodes[0].seed += 2;
        assert!(matches!(merge(&[shard(0, 2), wrong]), Err(MergeError::WrongEpisodes { .. })));
        let mut format = shard(1, 2);
        format.file.version = 2;
        assert!(matches!(merge(&[shard(0, 2), format]), Err(MergeError::NotAShard { .. })));
    }

    #[test]
    fn cycle_times_summarise_like_marc_eval() {
        let t = CycleTimes::of(&[5, 1, 3, 2, 4]);
        assert_eq!(t, CycleTimes { count: 5, sum_ns: 15, max_ns: 5, p99_ns: 5 });
        assert_eq!(CycleTimes::of(&[]), CycleTimes::default());
    }
}
