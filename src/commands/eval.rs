//! `marc eval`: the paper's Table 3 with the controller in the loop; what the policies
//! contributed to it; shards of a run (`--shard K/N`) and their merge (`marc eval merge`).
//!
//! A run's figures are computed from its episodes' records ([`EpisodeRecord`]) by one
//! function, [`TaskTally::of`], whether the episodes ran here or in shards: so a merged table
//! is the single run's table (the cycle times aside, a wall-clock measurement).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Subcommand};
use marc_controller::Controller;
use marc_controller::bundle::crc32::crc32;
use marc_controller::task::TaskId;
use marc_sim::campaign::{
    Contribution, ContributionMeter, CycleTimes, EpisodeRecord, MergeError, NamedShard, RunIdentity,
    SHARD_FORMAT, SHARD_VERSION, Shard, ShardFile, ShardTask, TaskTally,
};
use marc_sim::env::TaskEnv;
use marc_sim::eval::run_episode_traced;

use super::policy::PolicyChoice;
use super::seeds::SeedArgs;
use marc_sim::picture::world_drawing;
use marc_sim::render::{GifWriter, Image, RenderOptions, render, write_png};
use marc_sim::world::{CONTROL_DT_S, Fidelity, World};

/// `marc eval`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EvalArgs {
    #[command(subcommand)]
    command: Option<EvalCommand>,
    /// Task name, or `all`.
    #[arg(long, default_value = "all")]
    task: String,
    /// Episodes per task (seeds from --seed on, all in the --set).
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    #[command(flatten)]
    seeds: SeedArgs,
    /// kinematic or dynamic.
    #[arg(long, default_value = "dynamic")]
    mode: String,
    /// Bundle file (default: policy-export/bundles/TASK.bundle).
    #[arg(long)]
    bundle: Option<PathBuf>,
    /// Turn the safety filter off (the ablation).
    #[arg(long)]
    no_filter: bool,
    /// Who decides the agents' actions: the bundle's networks or an adversary in their place.
    #[arg(long, value_enum, default_value_t = PolicyChoice::Shipped)]
    policy: PolicyChoice,
    /// Simulated time limit per episode, s.
    #[arg(long, default_value_t = 10.0)]
    max_time: f64,
    /// Run only shard K of N (K from 0): the episodes k (from 0) of the range with
    /// k % N == K. Needs --json, which then writes the shard file `marc eval merge` reads.
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    shard: Option<Shard>,
    /// Write pictures (top and side view, PNG) of each task's first episode into this folder,
    /// one every --render-every seconds of simulated time, like the paper's Fig. 5-8, and an
    /// animated GIF of them, DIR/TASK.gif: in simulated time (the delay of a frame is the
    /// time to the next), the episode's last state added and held 2 s, looping forever;
    /// each frame's colours reduced to a 256-colour palette of its own (NeuQuant). With
    /// --shard, only shard 0 has the first episode.
    #[arg(long)]
    render: Option<PathBuf>,
    /// Simulated time between two pictures of --render, s.
    #[arg(long, default_value_t = 0.5)]
    render_every: f64,
    /// Write the table as JSON here (with --shard: the shard file).
    #[arg(long)]
    json: Option<PathBuf>,
}

/// `marc eval`'s subcommands.
#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// Merge the shard files of one run (`marc eval --shard K/N --json F`, every K once) into
    /// the run's table and JSON, the same as a single run's.
    Merge(MergeArgs),
}

/// `marc eval merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard files, in any order.
    #[arg(required = true, value_name = "SHARD.json")]
    files: Vec<PathBuf>,
    /// Write the merged table as JSON here (as `marc eval --json` does).
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Control cycles between two looks at the touching self-collision pairs (0.1 s, the judge's).
const SELF_PAIRS_EVERY: u32 = 10;

/// How long the animation holds the episode's last state, hundredths of a second.
const GIF_HOLD_CS: u16 = 200;

/// The GIF of an episode's pictures. A frame is written when the next one arrives, so its delay
/// is the simulated time between them.
struct Animation {
    path: PathBuf,
    gif: GifWriter<BufWriter<File>>,
    /// The last picture so far and its control cycle.
    pending: Option<(Image, u32)>,
}

impl Animation {
    /// Starts `path` at the size of `first`.
    fn create(path: &Path, first: &Image) -> Result<Self, String> {
        let fail = |e: std::io::Error| format!("{}: {e}", path.display());
        let file = BufWriter::new(File::create(path).map_err(fail)?);
        let gif = GifWriter::new(file, first.width, first.height).map_err(fail)?;
        Ok(Self { path: path.to_path_buf(), gif, pending: None })
    }

    /// Hundredths of a second of `cycles` control cycles (at least 2: viewers slow shorter
    /// delays down).
    fn delay_cs(cycles: u32) -> u16 {
        (f64::from(cycles) * CONTROL_DT_S * 100.0).round().clamp(2.0, 65535.0) as u16
    }

    /// Adds the picture of control cycle `cycle`.
    fn push(&mut self, image: &Image, cycle: u32) -> Result<(), String> {
        if self.pending.as_ref().is_some_and(|(_, c)| *c == cycle) {
            return Ok(());
        }
        if let Some((previous, at)) = self.pending.replace((image.clone(), cycle)) {
            let delay = Self::delay_cs(cycle.saturating_sub(at));
            self.gif.write_frame(&previous, delay).map_err(|e| format!("{}: {e}", self.path.display()))?;
        }
        Ok(())
    }

    /// The cycle of the last frame so far.
    fn last_cycle(&self) -> Option<u32> {
        self.pending.as_ref().map(|(_, c)| *c)
    }

    /// Writes the last frame (held [`GIF_HOLD_CS`]) and the trailer; returns the frame count.
    fn finish(mut self, every: u32) -> Result<u32, String> {
        let fail = |e: std::io::Error| format!("{}: {e}", self.path.display());
        if let Some((last, _)) = self.pending.take() {
            let delay = Self::delay_cs(every).saturating_add(GIF_HOLD_CS);
            self.gif.write_frame(&last, delay).map_err(fail)?;
        }
        let frames = self.gif.frames();
        self.gif.finish().map_err(fail)?;
        Ok(frames)
    }
}

/// The shipped bundle of a task.
pub fn shipped_bundle(task: TaskId) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("policy-export")
        .join("bundles")
        .join(format!("{}.bundle", task.name()))
}

/// The `p` quantile (0..=1, nearest rank) of sorted nanoseconds, in µs.
pub fn percentile(sorted: &[u64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k.min(sorted.len() - 1)] as f64 / 1000.0
}

/// The table's head: Table 3's columns.
const TABLE3_HEAD: &str = "| task | pick-up L / R (%) | placement L / R (%) | success L / R (%) | self-collisions / episode | object collisions / episode (of them with obstacles) | IK failures | filter interventions / fallbacks (cycles) | cycle µs mean / p99 / max |\n|---|---|---|---|---|---|---|---|---|";

/// The contribution table's head.
const CONTRIBUTION_HEAD: &str = "| task | grasp hand-over L / R (% of episodes) | place hand-over L / R (% of episodes) | policy phases L / R (% of cycles) | IK phases L / R | other scripted L / R | done L / R | fault hold L / R | wheels: policy / controller / stopped (% of cycles) |\n|---|---|---|---|---|---|---|---|---|";

/// The first line of the output: what was run.
fn header(run: &RunIdentity, shard: Option<Shard>) -> String {
    let mut line = format!(
        "evaluation, {} mode, policy {}, filter {}, {} episodes per task ({} seeds {}..{})",
        run.mode,
        run.policy,
        if run.filter { "on" } else { "off" },
        run.episodes,
        run.set,
        run.first_seed,
        run.first_seed + run.episodes
    );
    if let Some(s) = shard {
        let n = s.episodes(run.episodes).count();
        line += &format!(", shard {s}: its {n} episodes k with k % {} == {}", s.count, s.index);
    }
    line
}

/// `part` of `whole`, %.
fn percent(part: u64, whole: u64) -> f64 {
    100.0 * part as f64 / whole.max(1) as f64
}

/// A task's Table 3 row (and its self-collision pairs' line, if any).
fn table3_row(task: &ShardTask, t: &TaskTally) -> String {
    let n = t.episodes.max(1) as f64;
    let pct = |v: u64| 100.0 * v as f64 / n;
    let c = &task.cycle_times;
    let mut line = format!(
        "| {} | {:.0} / {:.0} | {:.0} / {:.0} | {:.0} / {:.0} | {:.2} | {:.2} ({:.2}) | {} | {} / {} | {:.1} / {:.1} / {:.1} |",
        task.task,
        pct(t.picked[0]),
        pct(t.picked[1]),
        pct(t.placed[0]),
        pct(t.placed[1]),
        pct(t.success[0]),
        pct(t.success[1]),
        t.self_collisions as f64 / n,
        t.object_collisions as f64 / n,
        t.obstacle_collisions as f64 / n,
        t.ik_failure_cycles,
        t.filter_interventions,
        t.filter_fallbacks,
        c.mean_us(),
        c.p99_ns as f64 / 1000.0,
        c.max_ns as f64 / 1000.0
    );
    if !t.self_collision_pairs.is_empty() {
        let list: Vec<String> = t.self_collision_pairs.iter().map(|(p, n)| format!("{p} ×{n}")).collect();
        line += &format!("\n|  | self-collision pairs of {}: {} |", task.task, list.join(", "));
    }
    line
}

/// The share of each driver in an arm's (or the wheels') cycles, %.
fn arm_shares(c: &Contribution) -> [[f64; 5]; 2] {
    c.arms.map(|a| {
        let all = a.total();
        [a.policy, a.ik, a.scripted, a.done, a.hold].map(|v| percent(v, all))
    })
}

/// A task's contribution row.
fn contribution_row(task: TaskId, t: &TaskTally) -> String {
    let c = &t.contribution;
    let spec = task.spec();
    let pair = |v: [f64; 2]| format!("{:.1} / {:.1}", v[0], v[1]);
    let grasp = pair(c.grasp_handovers.map(|v| percent(v, t.episodes)));
    let place = if (0..2).any(|a| Contribution::has_place_handover(spec, a)) {
        let cell = |a: usize| {
            if Contribution::has_place_handover(spec, a) {
                format!("{:.1}", percent(c.place_handovers[a], t.episodes))
            } else {
                "–".into()
            }
        };
        format!("{} / {}", cell(0), cell(1))
    } else {
        "–".into()
    };
    let s = arm_shares(c);
    let by = |k: usize| pair([s[0][k], s[1][k]]);
    let wheels = c.wheels.map_or("–".into(), |w| {
        let all = w.total();
        format!(
            "{:.1} / {:.1} / {:.1}",
            percent(w.policy, all),
            percent(w.scripted, all),
            percent(w.stopped, all)
        )
    });
    format!(
        "| {task} | {grasp} | {place} | {} | {} | {} | {} | {} | {wheels} |",
        by(0),
        by(1),
        by(2),
        by(3),
        by(4)
    )
}

/// The contribution figures of a task as JSON: rates and shares in %, and the exact counts.
fn contribution_json(task: TaskId, t: &TaskTally) -> serde_json::Value {
    let c = &t.contribution;
    let spec = task.spec();
    let place: Vec<serde_json::Value> = (0..2)
        .map(|a| {
            if Contribution::has_place_handover(spec, a) {
                percent(c.place_handovers[a], t.episodes).into()
            } else {
                serde_json::Value::Null
            }
        })
        .collect();
    let s = arm_shares(c);
    let both = |k: usize| [s[0][k], s[1][k]];
    serde_json::json!({
        "grasp_handover": c.grasp_handovers.map(|v| percent(v, t.episodes)),
        "place_handover": place,
        "arm_time": {"policy": both(0), "ik": both(1), "scripted": both(2), "done": both(3), "hold": both(4)},
        "wheel_time": c.wheels.map(|w| {
            let all = w.total();
            serde_json::json!({"policy": percent(w.policy, all), "controller": percent(w.scripted, all), "stopped": percent(w.stopped, all)})
        }),
        "counts": c,
    })
}

/// A task's row of `marc eval --json` (the same for a single run and merged shards).
fn row_json(
    run: &RunIdentity,
    index: usize,
    task: TaskId,
    part: &ShardTask,
    t: &TaskTally,
) -> serde_json::Value {
    let n = t.episodes.max(1) as f64;
    let pct = |v: u64| 100.0 * v as f64 / n;
    let c = &part.cycle_times;
    serde_json::json!({
        "task": task.name(), "mode": run.mode, "policy": run.policy, "filter": run.filter, "episodes": run.episodes, "first_seed": run.first_seed,
        "set": run.set, "max_time_s": run.max_time_s,
        "pick_up": [pct(t.picked[0]), pct(t.picked[1])], "placement": [pct(t.placed[0]), pct(t.placed[1])], "success": [pct(t.success[0]), pct(t.success[1])],
        "self_collisions_per_episode": t.self_collisions as f64 / n, "object_collisions_per_episode": t.object_collisions as f64 / n,
        "obstacle_collisions_per_episode": t.obstacle_collisions as f64 / n,
        "ik_failure_cycles": t.ik_failure_cycles, "filter_interventions": t.filter_interventions, "filter_fallbacks": t.filter_fallbacks,
        "cycle_us": {"mean": c.mean_us(), "p99": c.p99_ns as f64 / 1000.0, "max": c.max_ns as f64 / 1000.0},
        "wall_s": part.wall_s, "bundle": part.bundle, "bundle_crc32": run.bundle_crc32.get(index),
        "command_hash": format!("{:016x}", t.command_hash),
        "self_collision_pairs": t.self_collision_pairs,
        "contribution": contribution_json(task, t),
    })
}

/// Prints the tables of `parts` (one per task of `run`) and writes their JSON rows to `json`.
fn report(run: &RunIdentity, parts: &[ShardTask], json: Option<&Path>) -> Result<(), String> {
    println!("{TABLE3_HEAD}");
    let mut rows = Vec::new();
    let mut contribution = Vec::new();
    for (index, part) in parts.iter().enumerate() {
        let task = task_named(&part.task)?;
        let tally = TaskTally::of(&part.episodes);
        println!("{}", table3_row(part, &tally));
        contribution.push(contribution_row(task, &tally));
        rows.push(row_json(run, index, task, part, &tally));
    }
    print_contribution(&contribution);
    if let Some(p) = json {
        write_json(p, &serde_json::Value::from(rows), true)?;
    }
    Ok(())
}

fn print_contribution(rows: &[String]) {
    println!();
    println!(
        "what the policies contributed: the IK hand-overs reached, and who moved each arm (and the wheels) cycle by cycle"
    );
    println!("{CONTRIBUTION_HEAD}");
    for r in rows {
        println!("{r}");
    }
}

fn task_named(name: &str) -> Result<TaskId, String> {
    TaskId::from_name(name).ok_or_else(|| format!("unknown task {name:?}"))
}

/// Writes `value` as JSON to `path` (pretty: indented).
fn write_json(path: &Path, value: &serde_json::Value, pretty: bool) -> Result<(), String> {
    let fail = |e: String| format!("{}: {e}", path.display());
    let file = File::create(path).map_err(|e| fail(e.to_string()))?;
    let mut out = BufWriter::new(file);
    let written = if pretty {
        serde_json::to_writer_pretty(&mut out, value)
    } else {
        serde_json::to_writer(&mut out, value)
    };
    written.map_err(|e| fail(e.to_string()))?;
    out.flush().map_err(|e| fail(e.to_string()))
}

/// The CRC-32 of the running binary (hex), if it can be read.
fn binary_crc32() -> Option<String> {
    let exe = std::env::current_exe().ok()?;
    std::fs::read(exe).ok().map(|bytes| format!("{:08x}", crc32(&bytes)))
}

pub fn run(args: &EvalArgs) -> Result<(), String> {
    if let Some(EvalCommand::Merge(m)) = &args.command {
        return merge(m);
    }
    let tasks = if args.task == "all" { TaskId::ALL.to_vec() } else { vec![task_named(&args.task)?] };
    let fidelity = Fidelity::from_name(&args.mode).ok_or_else(|| format!("unknown mode {:?}", args.mode))?;
    if !(args.max_time > 0.0 && args.max_time.is_finite()) {
        return Err(format!("--max-time must be a positive number of seconds, not {}", args.max_time));
    }
    let seeds = args.seeds.range(args.episodes)?;
    if args.shard.is_some() && args.json.is_none() {
        return Err("--shard needs --json F: the shard file is what `marc eval merge` reads".into());
    }
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    // Every bundle first: the run's identity names them all, and a bad one fails at once.
    let mut bundles = Vec::new();
    for &task in &tasks {
        let path = args.bundle.clone().unwrap_or_else(|| shipped_bundle(task));
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let crc = format!("{:08x}", crc32(&bytes));
        let bytes = args.policy.bundle(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        bundles.push((task, path, bytes, crc));
    }
    let run = RunIdentity {
        tasks: tasks.iter().map(|t| t.name().to_string()).collect(),
        bundle_crc32: bundles.iter().map(|b| b.3.clone()).collect(),
        mode: args.mode.clone(),
        policy: args.policy.name().into(),
        filter: !args.no_filter,
        set: seeds.set.name().into(),
        first_seed: seeds.first,
        episodes: seeds.count,
        max_time_s: args.max_time,
        shards: shard.count,
    };
    println!("{}", header(&run, args.shard));
    println!("{TABLE3_HEAD}");
    let mut parts = Vec::new();
    let mut contribution = Vec::new();
    let mut rows = Vec::new();
    for (index, (task, path, bytes, _)) in bundles.iter().enumerate() {
        let task = *task;
        let mut controller = Controller::from_bytes(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        if controller.task() != task {
            return Err(format!("{} is a bundle for {}, not {task}", path.display(), controller.task()));
        }
        controller.set_filter_enabled(!args.no_filter);
        let mut env = TaskEnv::shipped(task, fidelity).map_err(|e| e.to_string())?;
        let started = Instant::now();
        let mut cycle_ns = Vec::new();
        let mut records = Vec::new();
        let every = (args.render_every / CONTROL_DT_S).round().max(1.0) as u32;
        if let Some(dir) = &args.render {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        for k in shard.episodes(seeds.count) {
            let seed = seeds.seed(k);
            env.reset(seed);
            let (mut pictures, mut failed) = (0u32, None::<String>);
            let mut animation: Option<Animation> = None;
            let options = RenderOptions::default();
            let title = |world: &World| {
                format!("{task}, seed {seed}, t = {:.1} s ({}, controller)", world.time_s(), args.mode)
            };
            let mut picture = |world: &World, cycle: u32| {
                let Some(dir) = args.render.as_ref().filter(|_| k == 0) else { return };
                if !cycle.is_multiple_of(every) || failed.is_some() {
                    return;
                }
                let image = match render(&world_drawing(world, &title(world)), &options) {
                    Ok(image) => image,
                    Err(e) => {
                        failed = Some(e.to_string());
                        return;
                    }
                };
                let path = dir.join(format!("{task}-seed{seed}-{cycle:05}.png"));
                let gif = match animation.take() {
                    Some(a) => Ok(a),
                    None => Animation::create(&dir.join(format!("{task}.gif")), &image),
                };
                let written = write_png(&image, &path)
                    .map_err(|e| format!("{}: {e}", path.display()))
                    .and(gif)
                    .and_then(|mut a| a.push(&image, cycle).map(|()| a));
                match written {
                    Ok(a) => {
                        pictures += 1;
                        animation = Some(a);
                    }
                    Err(e) => failed = Some(e),
                }
            };
            let mut decider = args.policy.decider(seed);
            // Which pairs the self-collisions were: a contact begins where the judge counts one
            // (checked every 0.1 s, as the judge does).
            let mut touching: Vec<(String, String)> = Vec::new();
            let mut pair_starts: BTreeMap<String, u64> = BTreeMap::new();
            let mut meter = ContributionMeter::new(task.spec().base_drives());
            let (o, s) =
                run_episode_traced(env.world_mut(), &mut controller, args.max_time, &mut decider, |w, c| {
                    if let Some(c) = c {
                        meter.observe(c.command, c.controller.box_closing());
                    }
                    let cycle = c.map_or(0, |c| c.number);
                    if cycle > 0 && cycle.is_multiple_of(SELF_PAIRS_EVERY) {
                        let now = w.self_collision_pairs();
                        for pair in now.iter().filter(|p| !touching.contains(p)) {
                            *pair_starts.entry(format!("{}+{}", pair.0, pair.1)).or_default() += 1;
                        }
                        touching = now;
                    }
                    picture(w, cycle)
                });
            if let Some(e) = failed {
                return Err(e);
            }
            if let (Some(dir), 0) = (&args.render, k) {
                let mut line =
                    format!("wrote {pictures} pictures of {task}, seed {seed}, to {}", dir.display());
                if let Some(mut a) = animation {
                    // The episode's last state, where it fell between two pictures.
                    let end = s.cycles as u32;
                    if a.last_cycle() != Some(end) {
                        let world = env.world();
                        let image = render(&world_drawing(world, &title(world)), &options)
                            .map_err(|e| e.to_string())?;
                        a.push(&image, end)?;
                    }
                    let path = a.path.clone();
                    let frames = a.finish(every)?;
                    line += &format!(" and an animation of {frames} frames, {}", path.display());
                }
                println!("{line}");
            }
            cycle_ns.extend_from_slice(&s.cycle_ns);
            records.push(EpisodeRecord::new(seed, &o, &s, pair_starts, meter.finish()));
        }
        let part = ShardTask {
            task: task.name().into(),
            bundle: path.display().to_string(),
            episodes: records,
            cycle_times: CycleTimes::of(&cycle_ns),
            wall_s: started.elapsed().as_secs_f64(),
        };
        let tally = TaskTally::of(&part.episodes);
        println!("{}", table3_row(&part, &tally));
        contribution.push(contribution_row(task, &tally));
        rows.push(row_json(&run, index, task, &part, &tally));
        parts.push(part);
    }
    print_contribution(&contribution);
    match (&args.json, args.shard) {
        (Some(p), Some(shard)) => {
            let file = ShardFile {
                format: SHARD_FORMAT.into(),
                version: SHARD_VERSION,
                run,
                shard,
                tasks: parts,
                binary_crc32: binary_crc32(),
            };
            // Compact: a campaign's shards hold every episode.
            let value = serde_json::to_value(&file).map_err(|e| e.to_string())?;
            write_json(p, &value, false)?;
            println!("wrote shard {shard} to {}", p.display());
        }
        (Some(p), None) => write_json(p, &serde_json::Value::from(rows), true)?,
        (None, _) => {}
    }
    Ok(())
}

/// Reads a shard file, or says why it is not one.
fn read_shard(path: &Path) -> Result<NamedShard, String> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{name}: {e}"))?;
    let damaged = match serde_json::from_str::<ShardFile>(&text) {
        // The format and version are checked with the rest of the run by the merge.
        Ok(file) => return Ok(NamedShard { name, file }),
        Err(e) => e,
    };
    // Why not: another kind of file, another version, or a damaged shard.
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{name}: not JSON: {e}"))?;
    let (format, version) = (value.get("format"), value.get("version"));
    if format.and_then(|f| f.as_str()) == Some(SHARD_FORMAT)
        && version.and_then(|v| v.as_u64()) == Some(u64::from(SHARD_VERSION))
    {
        return Err(format!("{name}: a damaged shard file: {damaged}"));
    }
    let found = match (format, version) {
        (None, _) if value.is_array() => {
            "a table of `marc eval --json`, not a shard: run with --shard K/N".into()
        }
        (None, _) => "no \"format\" field".into(),
        (Some(f), v) => format!("format {f}, version {}", v.map_or("none".into(), |v| v.to_string())),
    };
    Err(MergeError::NotAShard { name, found }.to_string())
}

/// `marc eval merge`.
fn merge(args: &MergeArgs) -> Result<(), String> {
    let shards = args.files.iter().map(|p| read_shard(p)).collect::<Result<Vec<_>, _>>()?;
    let merged = marc_sim::campaign::merge(&shards).map_err(|e| e.to_string())?;
    for name in &merged.other_binaries {
        eprintln!(
            "warning: {name} was run by another marc binary than shard 0 (its CRC-32 differs): a rebuilt controller may command other bits"
        );
    }
    println!("{}", header(&merged.run, None));
    report(&merged.run, &merged.tasks, args.json.as_deref())?;
    let wall: f64 = merged.tasks.iter().map(|t| t.wall_s).sum();
    println!();
    println!("merged {} shards ({:.1} s of episodes in all)", merged.run.shards, wall);
    Ok(())
}
