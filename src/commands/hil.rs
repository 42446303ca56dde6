//! `marc hil`: the evaluation with the controller across a wire link, in lockstep (the plant
//! waits for each command before it advances); `marc hil-serve`: the host's controller end.
//!
//! Targets: `inproc` (the controller in this process, the bytes through the codec in memory),
//! `host` (a `marc hil-serve` child over loopback TCP, or `--connect` to one already running),
//! `qemu` (the firmware's `wire_loop` image under QEMU's mps2-an386, its UART0 on loopback TCP).
//! The runner is `marc_sim::hil`; this file parses, spawns and prints.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use marc_controller::Controller;
use marc_controller::bundle::crc32::crc32;
use marc_controller::task::TaskId;
use marc_controller::wire::DropReason;
use marc_sim::env::TaskEnv;
use marc_sim::eval::ControllerStats;
use marc_sim::hil::{
    FaultCounts, FaultKind, FaultSpec, FaultyLink, InProcess, Link, LinkFigures, Lockstep, TcpLink,
    run_episode, run_episode_faulted, serve,
};
use marc_sim::world::{Fidelity, World};

use super::eval::{percentile, shipped_bundle};
use super::seeds::SeedArgs;
use marc_sim::seeds::SeedRange;

/// Where the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Target {
    /// In this process: the frames' bytes through the codec in memory.
    Inproc,
    /// A `marc hil-serve` process on this machine, over loopback TCP.
    Host,
    /// The firmware's `wire_loop` image under QEMU (mps2-an386), UART0 over loopback TCP.
    Qemu,
}

impl Target {
    fn name(self) -> &'static str {
        match self {
            Target::Inproc => "inproc",
            Target::Host => "host",
            Target::Qemu => "qemu",
        }
    }
}

/// `marc hil`.
#[derive(Debug, Args)]
pub struct HilArgs {
    /// Where the controller runs.
    #[arg(long, value_enum, default_value_t = Target::Inproc)]
    target: Target,
    /// Task name (`all` for inproc and host; the QEMU image embeds one task's bundle).
    #[arg(long)]
    task: String,
    /// Episodes per task (seeds from --seed on, all in the --set).
    #[arg(long, default_value_t = 10)]
    episodes: u64,
    #[command(flatten)]
    seeds: SeedArgs,
    /// kinematic or dynamic.
    #[arg(long, default_value = "dynamic")]
    mode: String,
    /// Bundle file (default: policy-export/bundles/TASK.bundle). For qemu it must be the
    /// bundle the image embeds (checked by its CRC-32).
    #[arg(long)]
    bundle: Option<PathBuf>,
    /// Simulated time limit per episode, s.
    #[arg(long, default_value_t = 10.0)]
    max_time: f64,
    /// A round trip longer than this is a deadline miss, ms (default: the 10 ms control period).
    #[arg(long, default_value_t = 10.0)]
    deadline_ms: f64,
    /// How long the plant waits for an answer before the run stops, s.
    #[arg(long, default_value_t = 10.0)]
    timeout_s: f64,
    /// host: connect to a `marc hil-serve` already running at this address instead of
    /// starting one.
    #[arg(long)]
    connect: Option<SocketAddr>,
    /// qemu: the image (default:
    /// controller/firmware/target/thumbv7em-none-eabihf/release/wire_loop).
    #[arg(long)]
    firmware: Option<PathBuf>,
    /// qemu: the emulator.
    #[arg(long, default_value = "qemu-system-arm")]
    qemu: String,
    /// qemu: run without `-icount shift=0` (SysTick then follows the host's clock, and the
    /// image's tick counts are not instruction counts).
    #[arg(long)]
    no_icount: bool,
    /// inproc: inject seeded faults between framing and transport and into the plant's sensor
    /// frames, e.g. `drop=0.1`, `burst=20`, `corrupt=0.01,nan=0.01`, `restart=500`; a cycle
    /// without a command is held by the plant (docs/hil.md, "Fault injection").
    #[arg(long, value_name = "SPEC")]
    faults: Option<String>,
    /// Write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// inproc: record every sensor frame the plant sent, with the episodes' boundaries, into
    /// this file (`marc_controller::replay`'s compact format; the firmware's cycle-budget image
    /// replays it: controller/firmware/README.md); with `--task all`, one file per task,
    /// FILE.TASK.frames.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
}

/// A link that records what the plant sends (`--record`): each frame decoded on the way
/// (the wire codec), a reset frame as an episode start, a sensor frame as itself.
struct Recording<L> {
    inner: L,
    decoder: marc_controller::wire::Decoder,
    encoder: marc_controller::replay::Encoder,
    bytes: Vec<u8>,
    frames: u64,
}

impl<L: Link> Recording<L> {
    fn new(inner: L) -> Self {
        Recording {
            inner,
            decoder: marc_controller::wire::Decoder::new(),
            encoder: marc_controller::replay::Encoder::new(),
            bytes: Vec::new(),
            frames: 0,
        }
    }
}

impl<L: Link> Link for Recording<L> {
    fn send(&mut self, bytes: &[u8]) -> Result<(), marc_sim::hil::HilError> {
        let (encoder, out, frames) = (&mut self.encoder, &mut self.bytes, &mut self.frames);
        let mut item = [0u8; marc_controller::replay::MAX_ITEM_LEN];
        self.decoder.push_bytes(bytes, |result| {
            let n = match result.map(|f| f.message) {
                Ok(marc_controller::wire::Message::Reset) => encoder.reset(&mut item),
                Ok(marc_controller::wire::Message::Sensor(frame)) => {
                    *frames += 1;
                    encoder.frame(&frame, &mut item)
                }
                _ => 0,
            };
            out.extend_from_slice(&item[..n]);
        });
        self.inner.send(bytes)
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, marc_sim::hil::HilError> {
        self.inner.recv(buf, timeout)
    }

    fn peer(&self) -> String {
        self.inner.peer()
    }

    fn answers_at_once(&self) -> bool {
        self.inner.answers_at_once()
    }
}

/// `marc hil-serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Task name (the bundle must be this task's).
    #[arg(long)]
    task: String,
    /// Bundle file (default: policy-export/bundles/TASK.bundle).
    #[arg(long)]
    bundle: Option<PathBuf>,
    /// Address to listen on (port 0: any free port; the first line printed says which).
    #[arg(long, default_value = "127.0.0.1:0")]
    listen: SocketAddr,
}

/// The bundle of `task` (`path`, or the shipped one), its bytes, refused if it is another
/// task's or the controller refuses it.
fn load_bundle(task: TaskId, path: Option<&Path>) -> Result<(PathBuf, Vec<u8>), String> {
    let path = path.map_or_else(|| shipped_bundle(task), Path::to_path_buf);
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let controller = Controller::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    if controller.task() != task {
        return Err(format!("{} is a bundle for {}, not {task}", path.display(), controller.task()));
    }
    Ok((path, bytes))
}

fn task_of(name: &str) -> Result<TaskId, String> {
    TaskId::from_name(name).ok_or_else(|| format!("unknown task {name:?}"))
}

/// `marc hil-serve`: load the bundle, accept one connection, answer every frame until the peer
/// closes.
pub fn serve_one(args: &ServeArgs) -> Result<(), String> {
    let task = task_of(&args.task)?;
    let (path, bytes) = load_bundle(task, args.bundle.as_deref())?;
    let mut controller = Controller::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    let listener =
        TcpListener::bind(args.listen).map_err(|e| format!("listening on {}: {e}", args.listen))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    // The one line on stdout: `marc hil --target host` reads the port from it (and then
    // closes the pipe: everything else goes to stderr).
    let mut stdout = std::io::stdout();
    writeln!(stdout, "listening on {addr}").and_then(|()| stdout.flush()).map_err(|e| e.to_string())?;
    eprintln!("marc hil-serve: {task}, bundle {}, one connection", path.display());
    let (mut stream, peer) = listener.accept().map_err(|e| format!("accepting on {addr}: {e}"))?;
    let stats = serve(&mut controller, &mut stream).map_err(|e| format!("serving {peer}: {e}"))?;
    eprintln!(
        "marc hil-serve: {peer} closed; {} frames decoded, {} dropped, {} missing, {} out of order, {} bytes",
        stats.decoded,
        stats.total_dropped(),
        stats.missing,
        stats.out_of_order,
        stats.bytes
    );
    Ok(())
}

/// A child process killed when dropped (QEMU, or a `hil-serve` that did not exit).
struct ChildGuard(Child);

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}

/// Starts `marc hil-serve` for `task` and connects to it.
fn start_host(task: TaskId, bundle: &Path, timeout: Duration) -> Result<(ChildGuard, TcpLink), String> {
    let exe = std::env::current_exe().map_err(|e| format!("finding the marc binary: {e}"))?;
    let mut child = Command::new(&exe)
        .args(["hil-serve", "--task", task.name(), "--listen", "127.0.0.1:0", "--bundle"])
        .arg(bundle)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| format!("starting {} hil-serve: {e}", exe.display()))?;
    let stdout = child.stdout.take();
    let guard = ChildGuard(child);
    let mut line = String::new();
    if let Some(out) = stdout {
        BufReader::new(out).read_line(&mut line).map_err(|e| format!("reading hil-serve's address: {e}"))?;
    }
    let addr: SocketAddr =
        line.trim().strip_prefix("listening on ").and_then(|a| a.parse().ok()).ok_or_else(|| {
            format!("hil-serve did not say where it listens (it printed {:?})", line.trim())
        })?;
    let link = TcpLink::connect(addr, timeout).map_err(|e| e.to_string())?;
    Ok((guard, link))
}

/// The boot line of the `wire_loop` image.
#[derive(Clone, Debug, PartialEq)]
struct Banner {
    task: String,
    bundle_len: usize,
    bundle_crc: u32,
}

/// One run's report line of the `wire_loop` image (printed at each reset after a run).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct FirmwareRun {
    cycles: u64,
    ticks_mean: u64,
    ticks_max: u64,
    stack_from_top: u64,
}

/// The value after `key` up to the next space or comma.
fn field<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let at = line.find(key)? + key.len();
    line.get(at..)?.split([' ', ',']).next()
}

fn parse_banner(line: &str) -> Option<Banner> {
    let rest = line.strip_prefix("marc wire_loop: task ")?;
    Some(Banner {
        task: rest.split(',').next()?.trim().to_string(),
        bundle_len: field(line, "bundle ")?.parse().ok()?,
        bundle_crc: u32::from_str_radix(field(line, "crc32 ")?, 16).ok()?,
    })
}

fn parse_run(line: &str) -> Option<FirmwareRun> {
    let (_, rest) = line.strip_prefix("marc wire_loop: run ")?.split_once(": ")?;
    Some(FirmwareRun {
        cycles: rest.split(' ').next()?.parse().ok()?,
        ticks_mean: field(line, "mean ")?.parse().ok()?,
        ticks_max: field(line, "max ")?.parse().ok()?,
        stack_from_top: field(line, "stack ")?.parse().ok()?,
    })
}

/// The image under QEMU: the process, its semihosting output line by line.
struct Qemu {
    _child: ChildGuard,
    lines: Receiver<String>,
    banner: Banner,
}

impl Qemu {
    /// The next line that `parse` takes, waiting at most `timeout`; other lines are echoed.
    fn next_line<T>(&self, timeout: Duration, parse: impl Fn(&str) -> Option<T>) -> Option<T> {
        let end = Instant::now() + timeout;
        loop {
            let left = end.checked_duration_since(Instant::now())?;
            match self.lines.recv_timeout(left) {
                Ok(line) => match parse(&line) {
                    Some(v) => return Some(v),
                    None => eprintln!("qemu: {line}"),
                },
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => return None,
            }
        }
    }
}

/// How long QEMU gets to connect and to boot the image (boot checks a 71 KB bundle).
const QEMU_START: Duration = Duration::from_secs(20);

/// Starts the image under QEMU with UART0 connected to a port this process listens on.
fn start_qemu(args: &HilArgs, image: &Path) -> Result<(Qemu, TcpLink), String> {
    if !image.is_file() {
        return Err(format!(
            "firmware image {} not found: build it with `cd controller/firmware && cargo build --release --locked`",
            image.display()
        ));
    }
    let listener =
        TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).map_err(|e| format!("listening on 127.0.0.1: {e}"))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    let mut command = Command::new(&args.qemu);
    command.args(["-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none"]);
    command.args(["-semihosting-config", "enable=on,target=native"]);
    if !args.no_icount {
        command.args(["-icount", "shift=0"]);
    }
    // QEMU connects to us (its serial a TCP client): no port to guess, no race.
    command.arg("-serial").arg(format!("tcp:{addr},nodelay=on")).arg("-kernel").arg(image);
    let mut child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("starting {}: {e} (Debian: apt-get install qemu-system-arm)", args.qemu))?;
    let (tx, lines) = channel();
    if let Some(out) = child.stdout.take() {
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
    }
    let stderr = child.stderr.take();
    let mut child = ChildGuard(child);
    let qemu_failed = |child: &mut ChildGuard, what: String| {
        let mut text = String::new();
        if let Some(mut e) = stderr {
            if matches!(child.0.try_wait(), Ok(None)) {
                let _ = child.0.kill();
            }
            let _ = e.read_to_string(&mut text);
        }
        format!("{what}; QEMU said: {}", text.trim())
    };
    listener.set_nonblocking(true).map_err(|e| e.to_string())?;
    let start = Instant::now();
    let stream: TcpStream = loop {
        match listener.accept() {
            Ok((s, _)) => break s,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) => return Err(format!("accepting QEMU's serial on {addr}: {e}")),
        }
        if let Ok(Some(status)) = child.0.try_wait() {
            return Err(qemu_failed(
                &mut child,
                format!("{} exited ({status}) before connecting to {addr}", args.qemu),
            ));
        }
        if start.elapsed() > QEMU_START {
            return Err(qemu_failed(&mut child, format!("QEMU did not connect to {addr} in {QEMU_START:?}")));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    stream.set_nonblocking(false).map_err(|e| e.to_string())?;
    let link = TcpLink::from_stream(stream).map_err(|e| e.to_string())?;
    let mut qemu =
        Qemu { _child: child, lines, banner: Banner { task: String::new(), bundle_len: 0, bundle_crc: 0 } };
    qemu.banner = qemu.next_line(QEMU_START, parse_banner).ok_or_else(|| {
        format!("{} printed no `marc wire_loop: task ...` line: is it the wire_loop image?", image.display())
    })?;
    Ok((qemu, link))
}

/// What one task's episodes gave.
struct TaskRun {
    totals: ControllerStats,
    picked: [u64; 2],
    placed: [u64; 2],
    success: [u64; 2],
    self_collisions: u64,
    object_collisions: u64,
    figures: LinkFigures,
    /// With `--faults`: what was injected, and the controller's decoder.
    faults: Option<(FaultCounts, marc_controller::wire::LinkStats)>,
    wall_s: f64,
}

/// One episode's runner: `run_episode`, or `run_episode_faulted`.
type EpisodeFn<L> =
    fn(
        &mut World,
        &mut Lockstep<L>,
        f64,
    ) -> Result<(marc_sim::outcome::EpisodeOutcome, ControllerStats), marc_sim::hil::HilError>;

fn run_task<L: Link>(
    args: &HilArgs,
    seeds: SeedRange,
    task: TaskId,
    fidelity: Fidelity,
    lockstep: &mut Lockstep<L>,
    episode: EpisodeFn<L>,
) -> Result<TaskRun, String> {
    let mut env = TaskEnv::shipped(task, fidelity).map_err(|e| e.to_string())?;
    let started = Instant::now();
    let mut run = TaskRun {
        totals: ControllerStats::default(),
        picked: [0; 2],
        placed: [0; 2],
        success: [0; 2],
        self_collisions: 0,
        object_collisions: 0,
        figures: LinkFigures::default(),
        faults: None,
        wall_s: 0.0,
    };
    for k in 0..seeds.count {
        env.reset(seeds.seed(k));
        let (o, s) = episode(env.world_mut(), lockstep, args.max_time)
            .map_err(|e| format!("{task}, seed {}: {e}", seeds.seed(k)))?;
        run.totals.merge(&s);
        for a in 0..2 {
            run.picked[a] += u64::from(o.picked[a]);
            run.placed[a] += u64::from(o.placed[a]);
            run.success[a] += u64::from(o.success[a]);
        }
        run.self_collisions += u64::from(o.self_collisions);
        run.object_collisions +=
            u64::from(o.object_collisions[0] + o.object_collisions[1] + o.base_collisions);
    }
    run.figures = lockstep.figures();
    run.wall_s = started.elapsed().as_secs_f64();
    Ok(run)
}

/// "0", or "bad CRC 2, too short 1".
fn drops_by_cause(stats: &marc_controller::wire::LinkStats) -> String {
    let causes: Vec<String> = DropReason::ALL
        .iter()
        .filter(|&&r| stats.dropped(r) > 0)
        .map(|&r| format!("{} {}", r.name(), stats.dropped(r)))
        .collect();
    if causes.is_empty() { "0".into() } else { causes.join(", ") }
}

pub fn run(args: &HilArgs) -> Result<(), String> {
    let tasks = if args.task == "all" {
        if args.target == Target::Qemu {
            return Err("--target qemu runs one task: the image embeds one bundle".into());
        }
        TaskId::ALL.to_vec()
    } else {
        vec![task_of(&args.task)?]
    };
    let fidelity = Fidelity::from_name(&args.mode).ok_or_else(|| format!("unknown mode {:?}", args.mode))?;
    if !(args.deadline_ms > 0.0) || !(args.timeout_s > 0.0) || !(args.max_time > 0.0) {
        return Err("--deadline-ms, --timeout-s and --max-time must be positive".into());
    }
    let seeds = args.seeds.range(args.episodes)?;
    let faults = match &args.faults {
        None => None,
        Some(_) if args.target != Target::Inproc => {
            return Err("--faults needs --target inproc: over a real transport a lost frame could only be told from a slow one by the wall clock".into());
        }
        Some(spec) => Some(FaultSpec::parse(spec, seeds.first)?),
    };
    if args.record.is_some() && (args.target != Target::Inproc || faults.is_some()) {
        return Err("--record needs --target inproc without --faults".into());
    }
    let deadline = Duration::from_secs_f64(args.deadline_ms / 1000.0);
    let timeout = Duration::from_secs_f64(args.timeout_s);
    println!(
        "hardware in the loop, target {}, {} mode, {} episodes per task ({} seeds {}..{}), lockstep, deadline {} ms",
        args.target.name(),
        args.mode,
        seeds.count,
        seeds.set,
        seeds.first,
        seeds.end(),
        args.deadline_ms
    );
    let mut rows = Vec::new();
    let mut table3 = Vec::new();
    let mut links = Vec::new();
    let mut firmware_lines = Vec::new();
    let mut fault_lines = Vec::new();
    for task in tasks {
        let (path, bytes) = load_bundle(task, args.bundle.as_deref())?;
        let mut firmware = None;
        let (run, peer) = match args.target {
            Target::Inproc => {
                let controller =
                    Controller::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
                let link = InProcess::new(controller);
                match &faults {
                    None if args.record.is_some() => {
                        let link = Recording::new(link);
                        let mut lockstep = Lockstep::new(link).with_deadline(deadline).with_timeout(timeout);
                        let run = run_task(args, seeds, task, fidelity, &mut lockstep, run_episode)?;
                        let rec = lockstep.link();
                        if let Some(path) = &args.record {
                            // One file per task: `--task all` adds the task's name.
                            let path = if args.task == "all" {
                                path.with_extension(format!("{}.frames", task.name()))
                            } else {
                                path.clone()
                            };
                            std::fs::write(&path, &rec.bytes)
                                .map_err(|e| format!("writing {}: {e}", path.display()))?;
                            println!(
                                "recorded {} sensor frames ({} B) in {}",
                                rec.frames,
                                rec.bytes.len(),
                                path.display()
                            );
                        }
                        (run, rec.peer())
                    }
                    None => {
                        let mut lockstep = Lockstep::new(link).with_deadline(deadline).with_timeout(timeout);
                        (
                            run_task(args, seeds, task, fidelity, &mut lockstep, run_episode)?,
                            lockstep.link().peer(),
                        )
                    }
                    Some(spec) => {
                        let link = FaultyLink::new(link, spec.clone())?;
                        let mut lockstep = Lockstep::new(link).with_deadline(deadline).with_timeout(timeout);
                        let mut run = run_task(args, seeds, task, fidelity, &mut lockstep, |w, l, t| {
                            run_episode_faulted(w, l, t).map(|(o, s, _)| (o, s))
                        })?;
                        let link = lockstep.link();
                        run.faults = Some((*link.counts(), *link.inner().controller_stats()));
                        (run, link.peer())
                    }
                }
            }
            Target::Host => {
                let (server, link) = match args.connect {
                    Some(addr) => (None, TcpLink::connect(addr, timeout).map_err(|e| e.to_string())?),
                    None => {
                        let (server, link) = start_host(task, &path, timeout)?;
                        (Some(server), link)
                    }
                };
                let mut lockstep = Lockstep::new(link).with_deadline(deadline).with_timeout(timeout);
                let run = run_task(args, seeds, task, fidelity, &mut lockstep, run_episode)?;
                let peer = lockstep.link().peer();
                // Closing the link ends the server.
                drop(lockstep);
                if let Some(mut server) = server {
                    let status = server.0.wait().map_err(|e| e.to_string())?;
                    if !status.success() {
                        return Err(format!("hil-serve exited with {status}"));
                    }
                }
                (run, peer)
            }
            Target::Qemu => {
                let default_image = || {
                    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                        .join("controller/firmware/target/thumbv7em-none-eabihf/release/wire_loop")
                };
                let image = args.firmware.clone().unwrap_or_else(default_image);
                let (qemu, link) = start_qemu(args, &image)?;
                let b = &qemu.banner;
                if b.task != task.name() {
                    return Err(format!("{} embeds a bundle for {}, not {task}", image.display(), b.task));
                }
                if (b.bundle_len, b.bundle_crc) != (bytes.len(), crc32(&bytes)) {
                    return Err(format!(
                        "{} embeds another bundle than {} ({} B, CRC-32 {:08x}; the file: {} B, {:08x}): rebuild it with MARC_WIRE_BUNDLE={}",
                        image.display(),
                        path.display(),
                        b.bundle_len,
                        b.bundle_crc,
                        bytes.len(),
                        crc32(&bytes),
                        path.display()
                    ));
                }
                let mut lockstep = Lockstep::new(link).with_deadline(deadline).with_timeout(timeout);
                let run = run_task(args, seeds, task, fidelity, &mut lockstep, run_episode)?;
                // Each episode's closing reset made the image print its run.
                let runs: Vec<FirmwareRun> = (0..args.episodes)
                    .map_while(|_| qemu.next_line(Duration::from_secs(5), parse_run))
                    .collect();
                firmware = Some((runs, image));
                (run, lockstep.link().peer())
            }
        };
        let n = args.episodes.max(1) as f64;
        let pct = |v: u64| 100.0 * v as f64 / n;
        let t = &run.totals;
        let f = &run.figures;
        let mut rtt = f.round_trip_ns.clone();
        rtt.sort_unstable();
        let hash = format!("{:016x}", t.command_hash);
        table3.push(format!(
            "| {task} | {:.0} / {:.0} | {:.0} / {:.0} | {:.0} / {:.0} | {:.2} | {:.2} | {} | {} / {} |",
            pct(run.picked[0]),
            pct(run.picked[1]),
            pct(run.placed[0]),
            pct(run.placed[1]),
            pct(run.success[0]),
            pct(run.success[1]),
            run.self_collisions as f64 / n,
            run.object_collisions as f64 / n,
            t.ik_failures,
            t.filter_interventions,
            t.filter_fallbacks,
        ));
        links.push(format!(
            "| {task} | {} | {} | {:.1} / {:.1} / {:.1} | {} | {} / {} | {} | {} | {} | {hash} |",
            args.target.name(),
            t.cycles,
            percentile(&rtt, 0.5),
            percentile(&rtt, 0.99),
            percentile(&rtt, 1.0),
            f.deadline_misses,
            f.sent,
            f.received.decoded,
            drops_by_cause(&f.received),
            f.stale_commands,
            f.held_cycles,
        ));
        let drops: serde_json::Map<String, serde_json::Value> =
            DropReason::ALL.iter().map(|&r| (r.name().to_string(), f.received.dropped(r).into())).collect();
        let mut row = serde_json::json!({
            "task": task.name(), "target": args.target.name(), "mode": args.mode, "episodes": args.episodes, "first_seed": seeds.first, "set": seeds.set.name(),
            "max_time_s": args.max_time, "bundle": path.display().to_string(), "peer": peer,
            "pick_up": [pct(run.picked[0]), pct(run.picked[1])], "placement": [pct(run.placed[0]), pct(run.placed[1])], "success": [pct(run.success[0]), pct(run.success[1])],
            "self_collisions_per_episode": run.self_collisions as f64 / n, "object_collisions_per_episode": run.object_collisions as f64 / n,
            "ik_failure_cycles": t.ik_failures, "filter_interventions": t.filter_interventions, "filter_fallbacks": t.filter_fallbacks,
            "cycles": t.cycles, "faulted_cycles": t.faulted_cycles,
            "round_trip_us": {"p50": percentile(&rtt, 0.5), "p99": percentile(&rtt, 0.99), "max": percentile(&rtt, 1.0)},
            "deadline_ms": args.deadline_ms, "deadline_misses": f.deadline_misses,
            "frames_sent": f.sent, "bytes_sent": f.bytes_sent, "frames_received": f.received.decoded, "bytes_received": f.received.bytes,
            "dropped": drops, "dropped_total": f.received.total_dropped(), "missing": f.received.missing, "out_of_order": f.received.out_of_order,
            "stale_commands": f.stale_commands, "unexpected_frames": f.unexpected, "held_cycles": f.held_cycles, "missed_commands": f.missed_commands,
            "wall_s": run.wall_s, "command_hash": hash,
        });
        if let Some((counts, remote)) = &run.faults {
            fault_lines.push(format!(
                "| {task} | {} | {} | {} | {} | {} | {} | {} |",
                counts.summary(),
                f.missed_commands,
                f.held_cycles,
                drops_by_cause(&f.received),
                drops_by_cause(remote),
                f.stale_commands,
                f.received.out_of_order,
            ));
            let injected: serde_json::Map<String, serde_json::Value> =
                FaultKind::ALL.iter().map(|&k| (k.name().to_string(), counts.of(k).into())).collect();
            let downlink: serde_json::Map<String, serde_json::Value> = FaultKind::ALL
                .iter()
                .map(|&k| (k.name().to_string(), counts.downlink_of(k).into()))
                .collect();
            let remote_drops: serde_json::Map<String, serde_json::Value> =
                DropReason::ALL.iter().map(|&r| (r.name().to_string(), remote.dropped(r).into())).collect();
            row["faults"] = serde_json::json!({
                "spec": faults.as_ref().map(ToString::to_string), "injected": injected, "injected_on_commands": downlink,
                "missed_commands": f.missed_commands, "held_cycles": f.held_cycles,
                "controller_dropped": remote_drops, "controller_missing": remote.missing, "controller_out_of_order": remote.out_of_order,
                "plant_out_of_order": f.received.out_of_order,
            });
        }
        if let Some((runs, image)) = firmware {
            let cycles: u64 = runs.iter().map(|r| r.cycles).sum();
            let mean = runs.iter().map(|r| r.ticks_mean * r.cycles).sum::<u64>() / cycles.max(1);
            let max = runs.iter().map(|r| r.ticks_max).max().unwrap_or(0);
            let stack = runs.iter().map(|r| r.stack_from_top).max().unwrap_or(0);
            let icount = !args.no_icount;
            firmware_lines.push(format!(
                "{task} on {}: {} runs reported, {cycles} cycles; TIMER0 ticks (25 MHz) per cycle (decode, step, encode) mean {mean}, max {max}{}; stack {stack} B from the top of RAM",
                image.display(),
                runs.len(),
                if icount {
                    format!(" (-icount shift=0: ≈ {}k / {}k instructions)", mean * 40 / 1000, max * 40 / 1000)
                } else {
                    " (host clock: not instruction counts)".into()
                },
            ));
            row["firmware"] = serde_json::json!({
                "image": image.display().to_string(), "runs_reported": runs.len(), "cycles": cycles, "icount": icount,
                "ticks_per_cycle": {"mean": mean, "max": max},
                "instructions_per_cycle": if icount { serde_json::json!({"mean": mean * 40, "max": max * 40}) } else { serde_json::Value::Null },
                "stack_from_top_b": stack,
            });
        }
        rows.push(row);
    }
    println!(
        "| task | pick-up L / R (%) | placement L / R (%) | success L / R (%) | self-collisions / episode | object collisions / episode | IK failures | filter interventions / fallbacks (cycles) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for line in &table3 {
        println!("{line}");
    }
    println!();
    println!(
        "| task | target | cycles | round trip µs p50 / p99 / max | deadline misses (> {} ms) | frames sent / received | dropped (by cause) | stale commands | held cycles | command hash |",
        args.deadline_ms
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for line in &links {
        println!("{line}");
    }
    for line in &firmware_lines {
        println!("{line}");
    }
    if let Some(spec) = &faults {
        println!();
        println!("faults {spec}; a cycle without a command is the plant's missed-command hold");
        println!(
            "| task | injected | missed commands | held cycles | plant decoder dropped | controller decoder dropped | stale commands | plant out of order |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for line in &fault_lines {
            println!("{line}");
        }
    }
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?;
        std::fs::write(p, text).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn firmware_lines_parse() {
        let b = parse_banner(
            "marc wire_loop: task bolt-pick-place, bundle 71379 B, crc32 0a1b2c3d, watchdog 50 ms",
        );
        assert_eq!(
            b,
            Some(Banner { task: "bolt-pick-place".into(), bundle_len: 71379, bundle_crc: 0x0a1b_2c3d })
        );
        let r = parse_run(
            "marc wire_loop: run 2: 31 cycles, ticks per cycle mean 6471 max 40254, stack 52000 B from the top of RAM",
        );
        assert_eq!(
            r,
            Some(FirmwareRun { cycles: 31, ticks_mean: 6471, ticks_max: 40254, stack_from_top: 52000 })
        );
        assert_eq!(parse_run("marc wire_loop: task x"), None);
    }
}
