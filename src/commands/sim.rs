//! `marc render` and `marc expert`: look at a task's scene, and run the scripted expert.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::expert::Expert;
use marc_sim::picture::world_drawing;
use marc_sim::render::{RenderOptions, render, write_png};
use marc_sim::world::{CONTROL_DT_S, Fidelity};

pub(crate) fn task_of(name: &str) -> Result<TaskId, String> {
    TaskId::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = TaskId::ALL.iter().map(|t| t.name()).collect();
        format!("unknown task {name:?} (one of {})", names.join(", "))
    })
}

pub(crate) fn fidelity_of(name: &str) -> Result<Fidelity, String> {
    Fidelity::from_name(name).ok_or_else(|| format!("unknown mode {name:?} (kinematic or dynamic)"))
}

/// `marc render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Task: bolt-pick-place, beam-plate, bolt-handover or box-transport.
    #[arg(long)]
    task: String,
    /// Seed of the randomised start.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output PNG file.
    #[arg(long, default_value = "scene.png")]
    out: PathBuf,
    /// Run the scripted expert this many decision steps (0.1 s each) first.
    #[arg(long, default_value_t = 0)]
    expert_steps: u32,
    /// kinematic or dynamic.
    #[arg(long, default_value = "kinematic")]
    mode: String,
}

pub fn render_scene(args: &RenderArgs) -> Result<(), String> {
    let task = task_of(&args.task)?;
    let mut env = TaskEnv::shipped(task, fidelity_of(&args.mode)?).map_err(|e| e.to_string())?;
    env.reset(args.seed);
    let world = env.world_mut();
    if args.expert_steps > 0 {
        let mut expert = Expert::new(world);
        for _ in 0..args.expert_steps * 10 {
            let command = expert.control(world);
            world.set_command(command);
            world.advance(CONTROL_DT_S);
        }
    }
    let title = format!("{task}, seed {}, t = {:.1} s ({})", args.seed, world.time_s(), args.mode);
    let image =
        render(&world_drawing(world, &title), &RenderOptions::default()).map_err(|e| e.to_string())?;
    write_png(&image, &args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    println!("wrote {} ({} x {} px): {title}", args.out.display(), image.width, image.height);
    Ok(())
}

/// `marc expert`.
#[derive(Debug, Args)]
pub struct ExpertArgs {
    /// Task name, or `all`.
    #[arg(long, default_value = "all")]
    task: String,
    /// Episodes per task (seeds 0..episodes).
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// kinematic or dynamic.
    #[arg(long, default_value = "dynamic")]
    mode: String,
    /// Simulated time limit per episode, s.
    #[arg(long, default_value_t = 20.0)]
    max_time: f64,
}

pub fn run_expert(args: &ExpertArgs) -> Result<(), String> {
    let tasks = if args.task == "all" { TaskId::ALL.to_vec() } else { vec![task_of(&args.task)?] };
    let fidelity = fidelity_of(&args.mode)?;
    println!(
        "scripted expert, {} mode, {} episodes per task (seeds 0..{})",
        args.mode, args.episodes, args.episodes
    );
    println!(
        "| task | complete | pick-up L / R | placement L / R | self-collisions / episode | object collisions / episode | mean time (s) | wall (s) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for task in tasks {
        let mut env = TaskEnv::shipped(task, fidelity).map_err(|e| e.to_string())?;
        let started = Instant::now();
        let (mut complete, mut picked, mut placed, mut selfc, mut objc, mut time) =
            (0u64, [0u64; 2], [0u64; 2], 0u64, 0u64, 0.0);
        for seed in 0..args.episodes {
            env.reset(seed);
            let (o, _) = Expert::run(env.world_mut(), args.max_time);
            complete += u64::from(o.complete());
            for a in 0..2 {
                let (p, q) = if task.spec().lifts_together() {
                    (o.success[a], o.success[a])
                } else {
                    (o.picked[a], o.placed[a])
                };
                picked[a] += u64::from(p);
                placed[a] += u64::from(q);
            }
            selfc += u64::from(o.self_collisions);
            objc += u64::from(o.object_collisions[0] + o.object_collisions[1] + o.base_collisions);
            time += o.time_s;
        }
        let n = args.episodes.max(1) as f64;
        let pct = |k: u64| 100.0 * k as f64 / n;
        println!(
            "| {task} | {:.0}% | {:.0} / {:.0} | {:.0} / {:.0} | {:.2} | {:.2} | {:.1} | {:.1} |",
            pct(complete),
            pct(picked[0]),
            pct(picked[1]),
            pct(placed[0]),
            pct(placed[1]),
            selfc as f64 / n,
            objc as f64 / n,
            time / n,
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
