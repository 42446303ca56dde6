//! `marc trace`: one controller-in-the-loop episode (the loop of `marc eval`), one row per
//! control cycle, as CSV or JSON lines, and the episode's outcome at the end.
//!
//! A row holds three groups of columns:
//! - what the controller answered: both arms' phases, faults, whether the policies ran, the
//!   safety filter's outcome, intervention, active constraints, barrier rows, iterations and
//!   smallest distance, the joint targets, the grippers and the wheel commands (task 4: also
//!   whether the base is closing in on the handles, `Controller::box_closing`);
//! - the world after the command ran for one period (world frame, m and rad): `time_s`,
//!   fingertips, the objects (position, tilt from upright, yaw) and targets by observation
//!   slot, which object each arm holds, finger openings, the base pose, contacts and the
//!   touching self-collision pairs;
//! - the sensor frame the controller read at the cycle's start (base frame, its f32 values
//!   exactly): joint angles, object poses (position and unit quaternion w, x, y, z) and targets.
//!
//! The last line is the outcome as JSON (in CSV behind `# outcome `): picked, placed and
//! success per arm, collisions, the controller's counts, and the command hash that
//! `marc eval --episodes 1` prints for the same seed and time limit.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

use clap::Args;
use marc_controller::frames::{FRAME_OBJECTS, FRAME_TARGETS};
use marc_controller::phase::Phase;
use marc_controller::{Controller, Faults};
use marc_sim::env::TaskEnv;
use marc_sim::eval::{ControllerStats, TracedCycle, run_episode_traced};

use super::policy::PolicyChoice;
use marc_sim::world::World;

use super::eval::shipped_bundle;
use super::seeds::SeedArgs;
use super::sim::{fidelity_of, task_of};

/// `marc trace`.
#[derive(Debug, Args)]
pub struct TraceArgs {
    /// Task: bolt-pick-place, beam-plate, bolt-handover or box-transport.
    #[arg(long)]
    task: String,
    /// The randomised start's seed (--seed) and its set (--set; default: the set's first seed,
    /// `marc eval`'s first).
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
    /// Who decides the agents' actions (as `marc eval --policy`).
    #[arg(long, value_enum, default_value_t = PolicyChoice::Shipped)]
    policy: PolicyChoice,
    /// Simulated time limit, s (the episode may end earlier, when the task is done).
    #[arg(long, default_value_t = 10.0)]
    max_time: f64,
    /// csv (a header line, then one line per cycle) or jsonl (one JSON object per cycle).
    #[arg(long, default_value = "csv")]
    format: String,
    /// Write the trace here instead of to standard output.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Csv,
    JsonLines,
}

/// One value of a row.
enum Cell {
    Int(i64),
    /// A number the controller computed: written exactly (shortest round-trip form).
    F32(f32),
    /// A number of the simulated world: written to the micrometre / microradian.
    F64(f64),
    Bool(bool),
    Text(String),
    /// Not there this cycle (an arm holding nothing): an empty CSV cell, JSON `null`.
    Empty,
}

impl Cell {
    fn csv(&self) -> String {
        match self {
            Cell::Int(v) => v.to_string(),
            Cell::F32(v) => v.to_string(),
            Cell::F64(v) => format!("{v:.6}"),
            Cell::Bool(v) => v.to_string(),
            Cell::Text(s) if s.contains([',', '"', '\n']) => format!("\"{}\"", s.replace('"', "\"\"")),
            Cell::Text(s) => s.clone(),
            Cell::Empty => String::new(),
        }
    }

    fn json(&self) -> String {
        match self {
            Cell::F32(v) if !v.is_finite() => "null".into(),
            Cell::F64(v) if !v.is_finite() => "null".into(),
            Cell::Text(s) => serde_json::Value::from(s.as_str()).to_string(),
            Cell::Empty => "null".into(),
            other => other.csv(),
        }
    }
}

/// One cycle's columns, in order.
#[derive(Default)]
struct Row {
    names: Vec<String>,
    cells: Vec<Cell>,
}

impl Row {
    fn push(&mut self, name: impl Into<String>, cell: Cell) {
        self.names.push(name.into());
        self.cells.push(cell);
    }

    fn xyz(&mut self, name: &str, v: [f64; 3]) {
        for (axis, x) in ["x", "y", "z"].iter().zip(v) {
            self.push(format!("{name}_{axis}"), Cell::F64(x));
        }
    }
}

const ARMS: [&str; 2] = ["l", "r"];

/// A phase's name in the trace.
fn phase_name(code: u8) -> String {
    let name = match Phase::from_code(code) {
        Some(Phase::Approach) => "approach",
        Some(Phase::Grasp) => "grasp",
        Some(Phase::Transport) => "transport",
        Some(Phase::Place) => "place",
        Some(Phase::Release) => "release",
        Some(Phase::HandOver) => "hand-over",
        Some(Phase::Receive) => "receive",
        Some(Phase::AwaitLift) => "await-lift",
        Some(Phase::Lift) => "lift",
        Some(Phase::Done) => "done",
        Some(Phase::Hold) => "hold",
        Some(Phase::Retreat) => "retreat",
        None => return format!("unknown-{code}"),
    };
    name.into()
}

/// The safety filter's outcome code ([`marc_controller::frames::CycleStatus::filter_outcome`])
/// by name.
fn filter_outcome_name(code: u8) -> String {
    match code {
        0 => "solved".into(),
        1 => "max-iterations".into(),
        2 => "infeasible".into(),
        3 => "non-finite-input".into(),
        4 => "not-run".into(),
        other => format!("unknown-{other}"),
    }
}

/// The names of the set fault bits, `|`-separated (empty when none).
fn fault_names(faults: Faults) -> String {
    let names: Vec<&str> = Faults::NAMES
        .iter()
        .enumerate()
        .filter(|(bit, _)| faults.contains(Faults(1 << bit)))
        .map(|(_, name)| *name)
        .collect();
    names.join("|")
}

/// The scene's object in observation slot `slot`.
fn slot_object(world: &World, slot: usize) -> Option<usize> {
    world.scene().objects.iter().position(|o| o.slot == slot)
}

/// The row of one cycle: `world` after it ran.
fn row(world: &World, cycle: &TracedCycle<'_, '_>) -> Row {
    let (c, f) = (cycle.command, cycle.frame);
    let s = &c.status;
    let mut r = Row::default();
    r.push("cycle", Cell::Int(i64::from(cycle.number)));
    r.push("time_s", Cell::F64(world.time_s()));
    for (arm, side) in ARMS.iter().enumerate() {
        r.push(format!("phase_{side}"), Cell::Text(phase_name(s.phases[arm])));
    }
    r.push("faults", Cell::Int(i64::from(s.faults.0)));
    r.push("fault_names", Cell::Text(fault_names(s.faults)));
    r.push("policy_step", Cell::Bool(s.policy_step));
    r.push("filter_outcome", Cell::Text(filter_outcome_name(s.filter_outcome)));
    r.push("intervened", Cell::Bool(s.intervened));
    r.push("active_constraints", Cell::Int(i64::from(s.active_constraints)));
    r.push("pairs_in_qp", Cell::Int(i64::from(s.pairs_in_qp)));
    r.push("iterations", Cell::Int(i64::from(s.iterations)));
    r.push("smallest_distance_m", Cell::F32(s.smallest_distance_m));
    for (arm, side) in ARMS.iter().enumerate() {
        for (j, q) in c.arm_q_target[arm].iter().enumerate() {
            r.push(format!("q_target_{side}{}", j + 1), Cell::F32(*q));
        }
    }
    for (arm, side) in ARMS.iter().enumerate() {
        r.push(format!("gripper_closed_{side}"), Cell::Bool(c.gripper_closed[arm]));
    }
    if world.scene().task.spec().lifts_together() {
        r.push("box_closing", Cell::Bool(cycle.controller.box_closing()));
    }
    for (k, w) in c.wheels.iter().enumerate() {
        let name = if k < 4 { format!("steer_target_{}", k + 1) } else { format!("wheel_speed_{}", k - 3) };
        r.push(name, Cell::F32(*w));
    }
    // The world after the cycle.
    let tools = world.tools();
    for (arm, side) in ARMS.iter().enumerate() {
        r.xyz(&format!("tip_{side}"), tools.fingertips[arm].translation.vector.into());
    }
    for slot in 0..FRAME_OBJECTS {
        let Some(i) = slot_object(world, slot) else { continue };
        let pose = world.objects()[i].pose;
        let m = pose.rotation.matrix();
        r.xyz(&format!("obj{slot}"), pose.translation.vector.into());
        r.push(format!("obj{slot}_tilt"), Cell::F64(m[(2, 2)].clamp(-1.0, 1.0).acos()));
        r.push(format!("obj{slot}_yaw"), Cell::F64(m[(1, 0)].atan2(m[(0, 0)])));
    }
    for slot in 0..FRAME_TARGETS {
        if let Some(t) = world.target_position(slot) {
            r.xyz(&format!("target{slot}"), t.coords.into());
        }
    }
    for (arm, side) in ARMS.iter().enumerate() {
        let held = world.held_by(arm).map(|i| world.scene().objects[i].slot);
        r.push(format!("holds_obj_{side}"), held.map_or(Cell::Empty, |s| Cell::Int(s as i64)));
    }
    for (arm, side) in ARMS.iter().enumerate() {
        r.push(format!("finger_opening_{side}"), Cell::F64(world.robot().finger_opening[arm]));
    }
    let [x, y, yaw] = world.robot().base;
    r.push("base_x", Cell::F64(x));
    r.push("base_y", Cell::F64(y));
    r.push("base_yaw", Cell::F64(yaw));
    let contacts = world.contacts();
    r.push("self_pairs", Cell::Int(i64::from(contacts.self_pairs)));
    let pairs = if contacts.self_collision() {
        let named: Vec<String> =
            world.self_collision_pairs().iter().map(|(a, b)| format!("{a}+{b}")).collect();
        named.join("|")
    } else {
        String::new()
    };
    r.push("self_pair_names", Cell::Text(pairs));
    for (arm, side) in ARMS.iter().enumerate() {
        r.push(format!("arm_object_contact_{side}"), Cell::Bool(contacts.arm_object[arm]));
        r.push(format!("arm_fixed_contact_{side}"), Cell::Bool(contacts.arm_fixed[arm]));
    }
    r.push("base_object_contact", Cell::Bool(contacts.base_object));
    for (arm, side) in ARMS.iter().enumerate() {
        r.push(format!("held_object_contact_{side}"), Cell::Bool(contacts.held_object[arm]));
    }
    // The sensor frame the controller read.
    for (arm, side) in ARMS.iter().enumerate() {
        for (j, q) in f.arm_q[arm].iter().enumerate() {
            r.push(format!("frame_q_{side}{}", j + 1), Cell::F32(*q));
        }
    }
    for slot in 0..FRAME_OBJECTS {
        if slot_object(world, slot).is_none() {
            continue;
        }
        let o = &f.objects[slot];
        for (axis, v) in ["x", "y", "z"].iter().zip(o.position) {
            r.push(format!("frame_obj{slot}_{axis}"), Cell::F32(v));
        }
        for (axis, v) in ["qw", "qx", "qy", "qz"].iter().zip(o.rotation) {
            r.push(format!("frame_obj{slot}_{axis}"), Cell::F32(v));
        }
    }
    for slot in 0..FRAME_TARGETS {
        if world.target_position(slot).is_none() {
            continue;
        }
        for (axis, v) in ["x", "y", "z"].iter().zip(f.targets[slot]) {
            r.push(format!("frame_target{slot}_{axis}"), Cell::F32(v));
        }
    }
    r
}

/// Writes rows as they come; keeps the first error (the episode runs on, unwritten).
struct TraceWriter {
    out: BufWriter<Box<dyn Write>>,
    name: String,
    format: Format,
    header: Option<usize>,
    rows: u64,
    error: Option<String>,
}

impl TraceWriter {
    fn write(&mut self, row: &Row) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.try_write(row) {
            self.error = Some(format!("{}: {e}", self.name));
        }
    }

    fn try_write(&mut self, row: &Row) -> std::io::Result<()> {
        match self.header {
            None => {
                self.header = Some(row.names.len());
                if self.format == Format::Csv {
                    writeln!(self.out, "{}", row.names.join(","))?;
                }
            }
            // The columns are fixed by the scene: the same in every row.
            Some(n) => debug_assert_eq!(n, row.names.len()),
        }
        let line: Vec<String> = match self.format {
            Format::Csv => row.cells.iter().map(Cell::csv).collect(),
            Format::JsonLines => row
                .names
                .iter()
                .zip(&row.cells)
                .map(|(n, c)| format!("{}:{}", serde_json::Value::from(n.as_str()), c.json()))
                .collect(),
        };
        match self.format {
            Format::Csv => writeln!(self.out, "{}", line.join(","))?,
            Format::JsonLines => writeln!(self.out, "{{{}}}", line.join(","))?,
        }
        self.rows += 1;
        Ok(())
    }
}

pub fn run(args: &TraceArgs) -> Result<(), String> {
    let task = task_of(&args.task)?;
    let fidelity = fidelity_of(&args.mode)?;
    let format = match args.format.as_str() {
        "csv" => Format::Csv,
        "jsonl" => Format::JsonLines,
        other => return Err(format!("unknown format {other:?} (csv or jsonl)")),
    };
    if !(args.max_time > 0.0 && args.max_time.is_finite()) {
        return Err(format!("--max-time must be a positive number of seconds, not {}", args.max_time));
    }
    let seeds = args.seeds.range(1)?;
    let seed = seeds.first;
    let path = args.bundle.clone().unwrap_or_else(|| shipped_bundle(task));
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let bytes = args.policy.bundle(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut controller = Controller::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    if controller.task() != task {
        return Err(format!("{} is a bundle for {}, not {task}", path.display(), controller.task()));
    }
    controller.set_filter_enabled(!args.no_filter);
    let mut env = TaskEnv::shipped(task, fidelity).map_err(|e| e.to_string())?;
    env.reset(seed);
    let (out, name): (Box<dyn Write>, String) = match &args.out {
        Some(p) => {
            let file = File::create(p).map_err(|e| format!("{}: {e}", p.display()))?;
            (Box::new(file), p.display().to_string())
        }
        None => (Box::new(std::io::stdout().lock()), "standard output".into()),
    };
    let mut writer =
        TraceWriter { out: BufWriter::new(out), name, format, header: None, rows: 0, error: None };
    let (outcome, stats) = run_episode_traced(
        env.world_mut(),
        &mut controller,
        args.max_time,
        &mut args.policy.decider(seed),
        |world, cycle| {
            if let Some(cycle) = cycle {
                writer.write(&row(world, cycle));
            }
        },
    );
    if let Some(e) = writer.error {
        return Err(e);
    }
    // As `marc eval` hashes its episodes: the same number for `--episodes 1`.
    let mut totals = ControllerStats::default();
    totals.merge(&stats);
    let summary = serde_json::json!({
        "task": task.name(), "seed": seed, "set": seeds.set.name(), "mode": args.mode, "filter": !args.no_filter,
        "bundle": path.display().to_string(), "cycles": stats.cycles, "time_s": outcome.time_s,
        "picked": outcome.picked, "placed": outcome.placed, "success": outcome.success,
        "complete": outcome.complete(), "self_collisions": outcome.self_collisions,
        "object_collisions": outcome.object_collisions, "base_collisions": outcome.base_collisions,
        "ik_failure_cycles": stats.ik_failures, "filter_interventions": stats.filter_interventions,
        "filter_fallbacks": stats.filter_fallbacks, "faulted_cycles": stats.faulted_cycles,
        "command_hash": format!("{:016x}", totals.command_hash),
    });
    let last = match format {
        Format::Csv => format!("# outcome {summary}"),
        Format::JsonLines => serde_json::json!({ "outcome": summary }).to_string(),
    };
    let fail = |e: std::io::Error| format!("{}: {e}", writer.name);
    writeln!(writer.out, "{last}").map_err(fail)?;
    writer.out.flush().map_err(fail)?;
    if let Some(p) = &args.out {
        println!(
            "wrote {} cycles of {task}, seed {}, to {}: {}",
            writer.rows,
            seed,
            p.display(),
            if outcome.complete() { "complete" } else { "not complete" }
        );
    }
    Ok(())
}
