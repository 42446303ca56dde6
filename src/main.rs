//! `marc`: the MARC command line. One subcommand per job; each lives in `commands/`.
//!
//! - `marc robot`: load and check the robot URDF, print both arms (SRS dimensions, limits) and
//!   compare them with the firmware's `const` copies.
//! - `marc fk`: forward kinematics of one arm.
//! - `marc ik`: closed-form inverse kinematics of one arm: the nearest in-limit solution, all
//!   eight branches and their feasible arm-angle intervals.
//! - `marc render`: draw a task's scene (top and side view) to a PNG, optionally after some
//!   steps of the scripted expert.
//! - `marc expert`: run the scripted expert over many seeds and print its success table.
//! - `marc export`: a training checkpoint → a controller bundle, accepted by the controller's
//!   own checks; `marc inspect`: a bundle's header, contents and the controller's verdict.
//! - `marc train`: multi-agent PPO on a task (progress line, CSV log, checkpoints, resume,
//!   Ctrl-C, learning curves); `marc curves`: the learning-curve PNG of an existing log.
//! - `marc eval`: the controller in the loop against the harness: the paper's Table 3.
//! - `marc trace`: one episode of that loop, one row per control cycle (CSV or JSON lines).
//! - `marc hil`: that loop across a wire link in lockstep (in process, a `marc hil-serve`
//!   process over TCP, or the firmware under QEMU); `marc hil-serve`: the host's controller
//!   end of such a link.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod commands;

/// MARC: deterministic multi-agent controller runtime for a two-arm construction robot.
#[derive(Debug, Parser)]
#[command(name = "marc", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Load and check the robot URDF and print its arms.
    Robot {
        /// URDF file (default: the shipped sim-harness/assets/marc_robot.urdf).
        #[arg(long)]
        urdf: Option<PathBuf>,
    },
    /// Forward kinematics: the pose of a tool frame for given joint values.
    Fk(commands::kinematics::FkArgs),
    /// Inverse kinematics: the nearest in-limit configuration reaching a pose.
    Ik(commands::kinematics::IkArgs),
    /// Draw a task's scene (top and side view) to a PNG.
    Render(commands::sim::RenderArgs),
    /// Run the scripted expert (analytic IK along waypoints) and print its success rates.
    Expert(commands::sim::ExpertArgs),
    /// Export a training checkpoint as a controller bundle (checked by the controller itself).
    Export(commands::export::ExportArgs),
    /// Print a bundle's header, contents and the controller's verdict (exit 1 if refused).
    Inspect(commands::export::InspectArgs),
    /// Train a task's policies with multi-agent PPO.
    Train(commands::train::TrainArgs),
    /// Draw a training log's learning curves (per agent) to a PNG.
    Curves(commands::train::CurvesArgs),
    /// Evaluate bundles with the controller in the loop (the paper's Table 3).
    Eval(commands::eval::EvalArgs),
    /// Trace one controller-in-the-loop episode: one row per control cycle (CSV or JSON lines).
    Trace(commands::trace::TraceArgs),
    /// Evaluate with the controller across a wire link in lockstep (in process, host, QEMU).
    Hil(commands::hil::HilArgs),
    /// Serve one wire link on TCP: the controller's end for `marc hil --target host`.
    HilServe(commands::hil::ServeArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Robot { urdf } => commands::robot::run(urdf.as_deref()),
        Command::Fk(args) => commands::kinematics::fk(&args),
        Command::Ik(args) => commands::kinematics::ik(&args),
        Command::Render(args) => commands::sim::render_scene(&args),
        Command::Expert(args) => commands::sim::run_expert(&args),
        Command::Export(args) => commands::export::export(&args),
        Command::Inspect(args) => commands::export::inspect(&args),
        Command::Train(args) => commands::train::run(&args),
        Command::Curves(args) => commands::train::curves(&args),
        Command::Eval(args) => commands::eval::run(&args),
        Command::Trace(args) => commands::trace::run(&args),
        Command::Hil(args) => commands::hil::run(&args),
        Command::HilServe(args) => commands::hil::serve_one(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
