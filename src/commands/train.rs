//! `marc train`: multi-agent PPO on a task, with a progress line, a CSV log, checkpoints,
//! resume, and a checkpoint on Ctrl-C.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::Args;
use marc_controller::task::TaskId;
use marc_sim::train::checkpoint::Checkpoint;
use marc_sim::train::config::TrainConfig;
use marc_sim::train::trainer::{Trainer, UpdateStats};

/// `marc train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Task: bolt-pick-place, beam-plate, bolt-handover or box-transport.
    #[arg(long)]
    task: String,
    /// Seed (default: the config's).
    #[arg(long)]
    seed: Option<u64>,
    /// Config file (default: sim-harness/assets/train/TASK.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Total environment steps (default: the config's).
    #[arg(long)]
    steps: Option<u64>,
    /// Output folder for checkpoint.json and log.csv (default: runs/TASK-seedSEED).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue from this checkpoint.
    #[arg(long)]
    resume: Option<PathBuf>,
}

fn save(path: &Path, ckpt: &Checkpoint) -> Result<(), String> {
    let json = serde_json::to_string(ckpt).map_err(|e| e.to_string())?;
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, json).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// `marc curves`.
#[derive(Debug, Args)]
pub struct CurvesArgs {
    /// Task the log is of (names the agents).
    #[arg(long)]
    task: String,
    /// The training log (`log.csv` of `marc train`).
    #[arg(long)]
    log: PathBuf,
    /// PNG to write (default: learning_curves.png next to the log).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Draws the learning curves of a log.
pub fn curves(args: &CurvesArgs) -> Result<(), String> {
    let task = TaskId::from_name(&args.task).ok_or_else(|| format!("unknown task {:?}", args.task))?;
    let png = args.out.clone().unwrap_or_else(|| args.log.with_file_name("learning_curves.png"));
    write_curves(task, &args.log, &png)?;
    println!("learning curves of {}: {}", args.log.display(), png.display());
    Ok(())
}

/// Draws the training log `log_path` into the PNG `png`.
fn write_curves(task: TaskId, log_path: &Path, png: &Path) -> Result<PathBuf, String> {
    let text = std::fs::read_to_string(log_path).map_err(|e| format!("{}: {e}", log_path.display()))?;
    let image = marc_sim::train::curves::learning_curves(&text, task.agents())
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
    marc_sim::render::write_png(&image, png).map_err(|e| format!("{}: {e}", png.display()))?;
    Ok(png.to_path_buf())
}

fn csv_line(t: &Trainer, s: &UpdateStats) -> String {
    let r = |k: usize| s.mean_return.get(k).copied().unwrap_or(0.0);
    format!(
        "{},{},{:.3},{},{:.5},{:.5},{:.5},{:.4},{:.4},{:.4},{:.4},{:.6},{:.6},{:.4}\n",
        t.updates(),
        s.env_steps,
        t.wall_s(),
        s.episodes,
        r(0),
        r(1),
        r(2),
        s.pick_rate[0],
        s.pick_rate[1],
        s.place_rate[0],
        s.place_rate[1],
        s.losses[0],
        s.losses[1],
        s.losses[2]
    )
}

pub fn run(args: &TrainArgs) -> Result<(), String> {
    let task = TaskId::from_name(&args.task).ok_or_else(|| format!("unknown task {:?}", args.task))?;
    let config_path = args.config.clone().unwrap_or_else(|| TrainConfig::shipped_path(task.name()));
    let mut config = TrainConfig::from_file(&config_path)?;
    if config.task != task.name() {
        return Err(format!("{} is a config for {}, not {task}", config_path.display(), config.task));
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(steps) = args.steps {
        config.total_steps = steps;
    }
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("runs/{task}-seed{}", config.seed)));
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut trainer = match &args.resume {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            let ckpt: Checkpoint =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?;
            Trainer::resume(config.clone(), &ckpt)?
        }
        None => Trainer::new(config.clone())?,
    };
    let log_path = out.join("log.csv");
    let fresh_log = args.resume.is_none() || !log_path.exists();
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(!fresh_log)
        .write(true)
        .truncate(fresh_log)
        .open(&log_path)
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
    if fresh_log {
        let header = "update,env_steps,wall_s,episodes,return_0,return_1,return_2,pick_left,pick_right,place_left,place_right,policy_loss,value_loss,entropy\n";
        log.write_all(header.as_bytes()).map_err(|e| e.to_string())?;
    }
    let ckpt_path = out.join("checkpoint.json");
    println!(
        "training {task}: seed {}, {} steps ({} updates of {} steps), {} envs on {} threads -> {}",
        config.seed,
        config.total_steps,
        trainer.total_updates(),
        config.rollout_len() * config.envs,
        config.envs,
        config.threads,
        out.display()
    );
    // Ctrl-C: finish the update under way, save a checkpoint, stop.
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = Arc::clone(&interrupted);
        ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
            .map_err(|e| format!("could not install the Ctrl-C handler: {e}"))?;
    }
    // The end of a run, finished or interrupted: checkpoint, log on disk, learning curves.
    let wrap_up = |trainer: &Trainer, log: &mut std::fs::File| -> Result<PathBuf, String> {
        save(&ckpt_path, &trainer.checkpoint())?;
        log.flush().map_err(|e| e.to_string())?;
        write_curves(task, &log_path, &out.join("learning_curves.png"))
    };
    let started = Instant::now();
    let steps_at_start = trainer.env_steps();
    while !trainer.finished() {
        if interrupted.load(Ordering::SeqCst) {
            let png = wrap_up(&trainer, &mut log)?;
            println!(
                "\ninterrupted after update {} ({} steps): checkpoint {}, curves {}; continue with --resume {}",
                trainer.updates(),
                trainer.env_steps(),
                ckpt_path.display(),
                png.display(),
                ckpt_path.display()
            );
            return Ok(());
        }
        let t0 = Instant::now();
        let stats = trainer.update();
        trainer.add_wall_time(t0.elapsed().as_secs_f64());
        log.write_all(csv_line(&trainer, &stats).as_bytes()).map_err(|e| e.to_string())?;
        let rate = (trainer.env_steps() - steps_at_start) as f64 / started.elapsed().as_secs_f64().max(1e-9);
        let returns: Vec<String> = stats.mean_return.iter().map(|r| format!("{r:+.2}")).collect();
        print!(
            "\r[{:>4}/{}] {:>9} steps {:>6.0} steps/s  return {}  pick {:.0}/{:.0}%  place {:.0}/{:.0}%   ",
            trainer.updates(),
            trainer.total_updates(),
            trainer.env_steps(),
            rate,
            returns.join(" "),
            100.0 * stats.pick_rate[0],
            100.0 * stats.pick_rate[1],
            100.0 * stats.place_rate[0],
            100.0 * stats.place_rate[1]
        );
        let _ = std::io::stdout().flush();
        if config.checkpoint_every > 0 && trainer.updates().is_multiple_of(config.checkpoint_every) {
            save(&ckpt_path, &trainer.checkpoint())?;
        }
    }
    let png = wrap_up(&trainer, &mut log)?;
    println!(
        "\ndone: {} steps in {:.1} s of training ({:.1} s this run); checkpoint {}, log {}, curves {}",
        trainer.env_steps(),
        trainer.wall_s(),
        started.elapsed().as_secs_f64(),
        ckpt_path.display(),
        log_path.display(),
        png.display()
    );
    Ok(())
}
