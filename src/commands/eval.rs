//! `marc eval`: the paper's Table 3 with the controller in the loop.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{ControllerStats, run_episode_traced};

use super::policy::PolicyChoice;
use marc_sim::picture::world_drawing;
use marc_sim::render::{GifWriter, Image, RenderOptions, render, write_png};
use marc_sim::world::{CONTROL_DT_S, Fidelity, World};

/// `marc eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Task name, or `all`.
    #[arg(long, default_value = "all")]
    task: String,
    /// Episodes per task (seeds 0..episodes, offset by --seed).
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// First seed.
    #[arg(long, default_value_t = 1_000_000)]
    seed: u64,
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
    /// Write pictures (top and side view, PNG) of each task's first episode into this folder,
    /// one every --render-every seconds of simulated time, like the paper's Fig. 5-8, and an
    /// animated GIF of them, DIR/TASK.gif: in simulated time (the delay of a frame is the
    /// time to the next), the episode's last state added and held 2 s, looping forever;
    /// each frame's colours reduced to a 256-colour palette of its own (NeuQuant).
    #[arg(long)]
    render: Option<PathBuf>,
    /// Simulated time between two pictures of --render, s.
    #[arg(long, default_value_t = 0.5)]
    render_every: f64,
    /// Write the table as JSON here.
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

pub fn run(args: &EvalArgs) -> Result<(), String> {
    let tasks = if args.task == "all" {
        TaskId::ALL.to_vec()
    } else {
        vec![TaskId::from_name(&args.task).ok_or_else(|| format!("unknown task {:?}", args.task))?]
    };
    let fidelity = Fidelity::from_name(&args.mode).ok_or_else(|| format!("unknown mode {:?}", args.mode))?;
    let mut rows = Vec::new();
    println!(
        "evaluation, {} mode, policy {}, filter {}, {} episodes per task (seeds {}..{})",
        args.mode,
        args.policy.name(),
        if args.no_filter { "off" } else { "on" },
        args.episodes,
        args.seed,
        args.seed + args.episodes
    );
    println!(
        "| task | pick-up L / R (%) | placement L / R (%) | success L / R (%) | self-collisions / episode | object collisions / episode (of them with obstacles) | IK failures | filter interventions / fallbacks (cycles) | cycle µs mean / p99 / max |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for task in tasks {
        let path = args.bundle.clone().unwrap_or_else(|| shipped_bundle(task));
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let bytes = args.policy.bundle(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut controller =
            Controller::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        if controller.task() != task {
            return Err(format!("{} is a bundle for {}, not {task}", path.display(), controller.task()));
        }
        controller.set_filter_enabled(!args.no_filter);
        let mut env = TaskEnv::shipped(task, fidelity).map_err(|e| e.to_string())?;
        let started = Instant::now();
        let mut totals = ControllerStats::default();
        let (mut picked, mut placed, mut success) = ([0u64; 2], [0u64; 2], [0u64; 2]);
        let (mut selfc, mut objc, mut fixedc) = (0u64, 0u64, 0u64);
        let mut pair_starts: BTreeMap<String, u64> = BTreeMap::new();
        let every = (args.render_every / marc_sim::world::CONTROL_DT_S).round().max(1.0) as u32;
        if let Some(dir) = &args.render {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        for k in 0..args.episodes {
            let seed = args.seed + k;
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
            let (o, s) =
                run_episode_traced(env.world_mut(), &mut controller, args.max_time, &mut decider, |w, c| {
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
            totals.merge(&s);
            for a in 0..2 {
                picked[a] += u64::from(o.picked[a]);
                placed[a] += u64::from(o.placed[a]);
                success[a] += u64::from(o.success[a]);
            }
            selfc += u64::from(o.self_collisions);
            objc += u64::from(o.object_collisions[0] + o.object_collisions[1] + o.base_collisions);
            fixedc += u64::from(o.fixed_collisions[0] + o.fixed_collisions[1]);
        }
        let n = args.episodes.max(1) as f64;
        let pct = |v: u64| 100.0 * v as f64 / n;
        let mut ns = totals.cycle_ns.clone();
        ns.sort_unstable();
        let mean_us = ns.iter().sum::<u64>() as f64 / ns.len().max(1) as f64 / 1000.0;
        let row = serde_json::json!({
            "task": task.name(), "mode": args.mode, "policy": args.policy.name(), "filter": !args.no_filter, "episodes": args.episodes, "first_seed": args.seed,
            "pick_up": [pct(picked[0]), pct(picked[1])], "placement": [pct(placed[0]), pct(placed[1])], "success": [pct(success[0]), pct(success[1])],
            "self_collisions_per_episode": selfc as f64 / n, "object_collisions_per_episode": objc as f64 / n,
            "obstacle_collisions_per_episode": fixedc as f64 / n,
            "ik_failure_cycles": totals.ik_failures, "filter_interventions": totals.filter_interventions, "filter_fallbacks": totals.filter_fallbacks,
            "cycle_us": {"mean": mean_us, "p99": percentile(&ns, 0.99), "max": percentile(&ns, 1.0)},
            "wall_s": started.elapsed().as_secs_f64(), "bundle": path.display().to_string(),
            "command_hash": format!("{:016x}", totals.command_hash),
            "self_collision_pairs": pair_starts,
        });
        println!(
            "| {task} | {:.0} / {:.0} | {:.0} / {:.0} | {:.0} / {:.0} | {:.2} | {:.2} ({:.2}) | {} | {} / {} | {:.1} / {:.1} / {:.1} |",
            pct(picked[0]),
            pct(picked[1]),
            pct(placed[0]),
            pct(placed[1]),
            pct(success[0]),
            pct(success[1]),
            selfc as f64 / n,
            objc as f64 / n,
            fixedc as f64 / n,
            totals.ik_failures,
            totals.filter_interventions,
            totals.filter_fallbacks,
            mean_us,
            percentile(&ns, 0.99),
            percentile(&ns, 1.0)
        );
        if !pair_starts.is_empty() {
            let list: Vec<String> = pair_starts.iter().map(|(p, n)| format!("{p} ×{n}")).collect();
            println!("|  | self-collision pairs of {task}: {} |", list.join(", "));
        }
        rows.push(row);
    }
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?;
        std::fs::write(p, text).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}
