//! Seeded fault injection for hardware-in-the-loop runs.
//!
//! [`FaultyLink`] wraps a [`Link`] whose peer answers at once (the in-process controller) and
//! spoils whole encoded frames between framing and transport: each sensor frame sent is one
//! control cycle, and the faults of a cycle act on its sensor frame (uplink) or on the
//! command frame that answers it (downlink). Reset frames (episode boundaries) pass untouched,
//! so every episode starts and ends in step. [`FaultyLink::spoil_sensor_frame`] spoils the
//! plant's sensor frame before it is encoded (the sensor-side faults).
//!
//! Everything is drawn from one SplitMix64 stream seeded by [`FaultSpec::seed`], in a fixed
//! order, so a run is the same every time. When no command answers a cycle,
//! [`run_episode_faulted`] applies the plant's *missed-command hold* (see [`missed_hold`]).

use std::collections::VecDeque;
use std::fmt;
use std::time::Duration;

use marc_controller::wire::{LinkStats, RESET_ENCODED_LEN};
use marc_controller::{Faults, SensorFrame};

use super::{HilError, Link, Lockstep};
use crate::eval::{ControllerStats, sensor_frame, world_command};
use crate::outcome::{EpisodeOutcome, Monitor};
use crate::world::{CONTROL_DT_S, Command, World};

/// One kind of fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FaultKind {
    /// A frame lost (either direction, drawn per frame).
    Drop,
    /// A burst of consecutive sensor frames lost.
    Burst,
    /// The link down both ways for some cycles, then restored.
    Outage,
    /// A frame delivered twice (either direction).
    Duplicate,
    /// A sensor frame held back and delivered after the next one (adjacent swap).
    Reorder,
    /// One bit of a frame flipped (either direction).
    Corrupt,
    /// A frame cut short (either direction): its tail and end delimiter lost.
    Truncate,
    /// A command frame delivered one cycle late (past the deadline: the plant times out).
    Delay,
    /// The controller restarted (reset, decoder and sequence numbers fresh) without the plant
    /// knowing.
    Restart,
    /// A NaN in a sensor field (a joint angle or an object coordinate).
    Nan,
    /// An infinity in a sensor field.
    Inf,
    /// A joint angle far outside its limits.
    OutOfRange,
    /// The previous sensor frame sent again, bit for bit.
    Stuck,
    /// An object displaced by [`JUMP_M`] in one frame.
    Jump,
    /// The previous frame's timestamp.
    Stale,
}

impl FaultKind {
    /// Every kind, in spec order.
    pub const ALL: [FaultKind; 15] = [
        FaultKind::Drop,
        FaultKind::Burst,
        FaultKind::Outage,
        FaultKind::Duplicate,
        FaultKind::Reorder,
        FaultKind::Corrupt,
        FaultKind::Truncate,
        FaultKind::Delay,
        FaultKind::Restart,
        FaultKind::Nan,
        FaultKind::Inf,
        FaultKind::OutOfRange,
        FaultKind::Stuck,
        FaultKind::Jump,
        FaultKind::Stale,
    ];

    /// Its name in a spec (`drop=0.1`).
    pub const fn name(self) -> &'static str {
        match self {
            FaultKind::Drop => "drop",
            FaultKind::Burst => "burst",
            FaultKind::Outage => "outage",
            FaultKind::Duplicate => "dup",
            FaultKind::Reorder => "reorder",
            FaultKind::Corrupt => "corrupt",
            FaultKind::Truncate => "truncate",
            FaultKind::Delay => "delay",
            FaultKind::Restart => "restart",
            FaultKind::Nan => "nan",
            FaultKind::Inf => "inf",
            FaultKind::OutOfRange => "range",
            FaultKind::Stuck => "stuck",
            FaultKind::Jump => "jump",
            FaultKind::Stale => "stale",
        }
    }

    const fn index(self) -> usize {
        self as usize
    }

    /// A sensor-side kind (the plant's frame spoiled before encoding).
    pub const fn is_sensor(self) -> bool {
        matches!(
            self,
            FaultKind::Nan
                | FaultKind::Inf
                | FaultKind::OutOfRange
                | FaultKind::Stuck
                | FaultKind::Jump
                | FaultKind::Stale
        )
    }

    /// The bit of this kind in a [`FaultSet`].
    pub const fn bit(self) -> FaultSet {
        FaultSet(1 << self as u16)
    }
}

/// Kinds injected in one cycle, as bits ([`FaultKind::bit`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FaultSet(pub u16);

impl FaultSet {
    /// Whether `kind` is in the set.
    pub const fn has(self, kind: FaultKind) -> bool {
        self.0 & kind.bit().0 != 0
    }
    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
    fn add(&mut self, kind: FaultKind) {
        self.0 |= kind.bit().0;
    }
}

/// How far a [`FaultKind::Jump`] moves an object, m (over the gate's 3 m/s · 10 ms + 2 cm).
pub const JUMP_M: f32 = 0.5;
/// What a [`FaultKind::OutOfRange`] adds to a joint angle, rad (every joint's range is within
/// ±2π, so this is outside it from anywhere inside).
pub const OUT_OF_RANGE_OFFSET_RAD: f32 = 20.0;

/// What to inject: a probability per frame (or per cycle) for most kinds; lengths and periods
/// in cycles for bursts, outages and restarts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultSpec {
    /// Seed of the injector's random stream.
    pub seed: u64,
    /// Probability per cycle of each rate kind (index [`FaultKind`] order; 0 for the
    /// scheduled kinds).
    rates: [f64; 15],
    /// Bursts: (length, period) in cycles.
    pub burst: Option<(u32, u32)>,
    /// Outages: (length, period) in cycles.
    pub outage: Option<(u32, u32)>,
    /// Restart every this many cycles of an episode.
    pub restart_every: Option<u32>,
}

impl FaultSpec {
    /// The syntax, for messages.
    pub const SYNTAX: &'static str = "comma-separated KIND=VALUE: drop, dup, reorder, corrupt, truncate, delay, nan, inf, range, stuck, jump, stale = a probability per cycle in [0, 1]; burst=N[@EVERY], outage=N[@EVERY] = N cycles once in every EVERY (default 10·N) cycles of an episode; restart=N = every N cycles; seed=S";

    /// Parses `drop=0.1,burst=20@200,restart=500`; `seed` is the default seed (a `seed=` item
    /// overrides it). Refuses an unknown kind, a bad value or a repeated kind, naming it.
    pub fn parse(spec: &str, seed: u64) -> Result<FaultSpec, String> {
        let mut out = FaultSpec { seed, ..FaultSpec::default() };
        let mut seen: Vec<&str> = Vec::new();
        for item in spec.split(',').map(str::trim) {
            let bad = |why: &str| format!("--faults: {item:?}: {why} ({})", FaultSpec::SYNTAX);
            let (key, value) = item.split_once('=').ok_or_else(|| bad("expected KIND=VALUE"))?;
            let (key, value) = (key.trim(), value.trim());
            if seen.contains(&key) {
                return Err(bad("given twice"));
            }
            seen.push(key);
            let count = |v: &str| -> Result<u32, String> {
                v.parse::<u32>()
                    .ok()
                    .filter(|&n| n > 0)
                    .ok_or_else(|| bad("expected a whole number of cycles > 0"))
            };
            let length_period = |v: &str| -> Result<(u32, u32), String> {
                let (n, every) = match v.split_once('@') {
                    Some((n, every)) => (count(n)?, count(every)?),
                    None => {
                        let n = count(v)?;
                        (n, n.saturating_mul(10))
                    }
                };
                if every <= n {
                    return Err(bad("the period must be longer than the length"));
                }
                Ok((n, every))
            };
            match key {
                "seed" => out.seed = value.parse().map_err(|_| bad("expected a whole number"))?,
                "burst" => out.burst = Some(length_period(value)?),
                "outage" => out.outage = Some(length_period(value)?),
                "restart" => out.restart_every = Some(count(value)?),
                _ => {
                    let kind = FaultKind::ALL
                        .into_iter()
                        .find(|k| k.name() == key)
                        .ok_or_else(|| bad("unknown fault kind"))?;
                    let p: f64 = value
                        .parse()
                        .ok()
                        .filter(|p: &f64| (0.0..=1.0).contains(p))
                        .ok_or_else(|| bad("expected a probability in [0, 1]"))?;
                    out.rates[kind.index()] = p;
                }
            }
        }
        Ok(out)
    }

    /// The probability per cycle of `kind` (0 for bursts, outages and restarts).
    pub fn rate(&self, kind: FaultKind) -> f64 {
        self.rates[kind.index()]
    }

    /// Sets the probability per cycle of a rate kind.
    pub fn with_rate(mut self, kind: FaultKind, p: f64) -> Self {
        self.rates[kind.index()] = p;
        self
    }
}

impl fmt::Display for FaultSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut items = Vec::new();
        for kind in FaultKind::ALL {
            if self.rate(kind) > 0.0 {
                items.push(format!("{}={}", kind.name(), self.rate(kind)));
            }
        }
        if let Some((n, every)) = self.burst {
            items.push(format!("burst={n}@{every}"));
        }
        if let Some((n, every)) = self.outage {
            items.push(format!("outage={n}@{every}"));
        }
        if let Some(n) = self.restart_every {
            items.push(format!("restart={n}"));
        }
        items.push(format!("seed={}", self.seed));
        write!(f, "{}", items.join(","))
    }
}

/// SplitMix64: small, seeded, the same on every machine.
#[derive(Clone, Debug)]
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.unit() < p
    }
    /// Uniform in `0..n` (`n` > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// What a [`FaultyLink`] injected, per kind, and what the controller's end saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FaultCounts {
    /// Injected faults per kind ([`FaultKind`] order): frames for the frame kinds, cycles for
    /// bursts and outages, restarts.
    pub injected: [u64; 15],
    /// Of the drops, corruptions and truncations: those that hit a command frame (the rest hit
    /// sensor frames).
    pub downlink: [u64; 15],
}

impl FaultCounts {
    /// Injected faults of `kind`.
    pub fn of(&self, kind: FaultKind) -> u64 {
        self.injected[kind.index()]
    }
    /// Of those, the ones on the downlink (command frames).
    pub fn downlink_of(&self, kind: FaultKind) -> u64 {
        self.downlink[kind.index()]
    }
    /// "drop 12, corrupt 3" (or "none").
    pub fn summary(&self) -> String {
        let items: Vec<String> = FaultKind::ALL
            .iter()
            .filter(|k| self.of(**k) > 0)
            .map(|k| format!("{} {}", k.name(), self.of(*k)))
            .collect();
        if items.is_empty() { "none".into() } else { items.join(", ") }
    }
}

/// Which way a frame fault acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Way {
    Up,
    Down,
}

/// A [`Link`] that spoils frames as its [`FaultSpec`] says. See the module's notes.
pub struct FaultyLink<L: Link> {
    inner: L,
    spec: FaultSpec,
    rng: Rng,
    /// Sensor frames sent since the last reset frame (the episode's cycle number).
    cycle: u32,
    /// Phases of bursts and outages in this episode, cycles into each period.
    burst_phase: u32,
    outage_phase: u32,
    /// A sensor frame held back to be sent after the next one.
    reordered: Option<Vec<u8>>,
    /// Command bytes held back to the next cycle.
    late: Vec<u8>,
    /// Bytes ready for [`Link::recv`].
    inbox: VecDeque<u8>,
    /// The plant's previous sensor frame, for stuck and stale frames.
    previous: Option<SensorFrame>,
    counts: FaultCounts,
    /// Kinds injected in the current cycle.
    this_cycle: FaultSet,
}

impl<L: Link> FaultyLink<L> {
    /// `inner` with `spec`'s faults. Refused for a link whose peer does not answer inside
    /// [`Link::send`]: a frame lost on a real transport can only be told from a slow one by
    /// the wall clock, which would make the run depend on the machine.
    pub fn new(inner: L, spec: FaultSpec) -> Result<Self, String> {
        if !inner.answers_at_once() {
            return Err(format!("fault injection needs a link that answers at once, not {}", inner.peer()));
        }
        let rng = Rng(spec.seed);
        Ok(FaultyLink {
            inner,
            spec,
            rng,
            cycle: 0,
            burst_phase: 0,
            outage_phase: 0,
            reordered: None,
            late: Vec::new(),
            inbox: VecDeque::new(),
            previous: None,
            counts: FaultCounts::default(),
            this_cycle: FaultSet::default(),
        })
    }

    /// What was injected so far.
    pub fn counts(&self) -> &FaultCounts {
        &self.counts
    }

    /// The spec.
    pub fn spec(&self) -> &FaultSpec {
        &self.spec
    }

    /// The wrapped link.
    pub fn inner(&self) -> &L {
        &self.inner
    }

    /// Kinds injected since the last call (one cycle's, when called once a cycle).
    pub fn take_cycle_faults(&mut self) -> FaultSet {
        std::mem::take(&mut self.this_cycle)
    }

    fn inject(&mut self, kind: FaultKind, way: Way) {
        self.counts.injected[kind.index()] += 1;
        if way == Way::Down {
            self.counts.downlink[kind.index()] += 1;
        }
        self.this_cycle.add(kind);
    }

    /// Spoils the plant's sensor frame before it is encoded, with at most one sensor fault
    /// drawn in [`FaultKind::ALL`] order. Returns the frame to send.
    pub fn spoil_sensor_frame(&mut self, frame: SensorFrame) -> SensorFrame {
        let mut out = frame;
        for kind in FaultKind::ALL.into_iter().filter(|k| k.is_sensor()) {
            let p = self.spec.rate(kind);
            if p <= 0.0 || !self.rng.chance(p) {
                continue;
            }
            let applied = match kind {
                FaultKind::Nan | FaultKind::Inf => {
                    let value = if kind == FaultKind::Nan { f32::NAN } else { f32::INFINITY };
                    // 12 joint angles, then 6 object coordinates.
                    let field = self.rng.below(18);
                    match field {
                        0..12 => out.arm_q[field / 6][field % 6] = value,
                        _ => out.objects[(field - 12) / 3].position[(field - 12) % 3] = value,
                    }
                    true
                }
                FaultKind::OutOfRange => {
                    let field = self.rng.below(12);
                    out.arm_q[field / 6][field % 6] += OUT_OF_RANGE_OFFSET_RAD;
                    true
                }
                FaultKind::Stuck => match self.previous {
                    Some(previous) => {
                        out = previous;
                        true
                    }
                    None => false,
                },
                FaultKind::Jump => {
                    let slot = self.rng.below(2);
                    out.objects[slot].position[0] += JUMP_M;
                    true
                }
                FaultKind::Stale => match self.previous {
                    Some(previous) => {
                        out.timestamp_us = previous.timestamp_us;
                        true
                    }
                    None => false,
                },
                _ => false,
            };
            if applied {
                self.inject(kind, Way::Up);
                break;
            }
        }
        self.previous = Some(out);
        out
    }

    /// Whether `cycle` (1-based) falls in a window of `length` cycles once per `period`.
    fn in_window(cycle: u32, (length, period): (u32, u32), phase: u32) -> bool {
        let at = (cycle - 1) % period;
        at >= phase && at < phase + length
    }

    /// Forwards `bytes` and collects the answers (the peer answers at once).
    fn forward(&mut self, bytes: &[u8]) -> Result<Vec<u8>, HilError> {
        self.inner.send(bytes)?;
        let mut answers = Vec::new();
        let mut buf = [0u8; 1024];
        loop {
            let n = self.inner.recv(&mut buf, Duration::ZERO)?;
            if n == 0 {
                return Ok(answers);
            }
            answers.extend_from_slice(buf.get(..n).unwrap_or_default());
        }
    }

    /// One bit of an interior byte flipped, never into the delimiter (so the frame stays one
    /// frame and its decoder drops exactly one).
    fn corrupt(&mut self, frame: &mut [u8]) {
        if frame.len() < 3 {
            return;
        }
        let at = 1 + self.rng.below(frame.len() - 2);
        let bit = self.rng.below(8);
        if let Some(byte) = frame.get_mut(at) {
            let flipped = *byte ^ (1 << bit);
            *byte = if flipped == 0 { *byte ^ (1 << ((bit + 1) % 8)) } else { flipped };
        }
    }

    /// The frame cut after its opening delimiter and at least one byte, losing at least one
    /// byte and its closing delimiter (the next frame's opening delimiter ends it: one drop).
    fn truncate(&mut self, frame: &mut Vec<u8>) {
        if frame.len() < 4 {
            return;
        }
        let keep = 2 + self.rng.below(frame.len() - 3);
        frame.truncate(keep);
    }

    /// The frame fault of this cycle, if any: (kind, way).
    fn draw_frame_fault(&mut self) -> Option<(FaultKind, Way)> {
        const TWO_WAY: [FaultKind; 4] =
            [FaultKind::Drop, FaultKind::Corrupt, FaultKind::Truncate, FaultKind::Duplicate];
        for kind in [
            FaultKind::Drop,
            FaultKind::Duplicate,
            FaultKind::Reorder,
            FaultKind::Corrupt,
            FaultKind::Truncate,
            FaultKind::Delay,
        ] {
            let p = self.spec.rate(kind);
            if p > 0.0 && self.rng.chance(p) {
                let way = match kind {
                    FaultKind::Reorder => Way::Up,
                    FaultKind::Delay => Way::Down,
                    _ if TWO_WAY.contains(&kind) && self.rng.below(2) == 1 => Way::Down,
                    _ => Way::Up,
                };
                return Some((kind, way));
            }
        }
        None
    }

    fn send_reset(&mut self, bytes: &[u8]) -> Result<(), HilError> {
        // What was held back goes first: the reset then starts the next episode clean.
        let late = std::mem::take(&mut self.late);
        self.inbox.extend(late);
        if let Some(frame) = self.reordered.take() {
            let answers = self.forward(&frame)?;
            self.inbox.extend(answers);
        }
        let answers = self.forward(bytes)?;
        self.inbox.extend(answers);
        self.cycle = 0;
        self.previous = None;
        if let Some((n, every)) = self.spec.burst {
            self.burst_phase = self.rng.below((every - n + 1) as usize) as u32;
        }
        if let Some((n, every)) = self.spec.outage {
            self.outage_phase = self.rng.below((every - n + 1) as usize) as u32;
        }
        Ok(())
    }

    fn send_sensor(&mut self, bytes: &[u8]) -> Result<(), HilError> {
        self.cycle += 1;
        // Last cycle's late commands arrive before this cycle's answer.
        let late = std::mem::take(&mut self.late);
        self.inbox.extend(late);
        if self.spec.restart_every.is_some_and(|n| self.cycle.is_multiple_of(n))
            && self.inner.restart_remote()
        {
            self.inject(FaultKind::Restart, Way::Up);
        }
        if let Some(window) = self.spec.outage
            && Self::in_window(self.cycle, window, self.outage_phase)
        {
            self.inject(FaultKind::Outage, Way::Up);
            return Ok(());
        }
        if let Some(window) = self.spec.burst
            && Self::in_window(self.cycle, window, self.burst_phase)
        {
            self.inject(FaultKind::Burst, Way::Up);
            return Ok(());
        }
        if let Some(held) = self.reordered.take() {
            // The swap's second half: this frame, then the one held back.
            let mut answers = self.forward(bytes)?;
            answers.extend(self.forward(&held)?);
            self.inbox.extend(answers);
            return Ok(());
        }
        let fault = self.draw_frame_fault();
        let mut frame = bytes.to_vec();
        let answers = match fault {
            Some((FaultKind::Drop, Way::Up)) => Vec::new(),
            Some((FaultKind::Reorder, _)) => {
                self.reordered = Some(frame);
                Vec::new()
            }
            Some((FaultKind::Duplicate, Way::Up)) => {
                let mut answers = self.forward(&frame)?;
                answers.extend(self.forward(&frame)?);
                answers
            }
            Some((FaultKind::Corrupt, Way::Up)) => {
                self.corrupt(&mut frame);
                self.forward(&frame)?
            }
            Some((FaultKind::Truncate, Way::Up)) => {
                self.truncate(&mut frame);
                self.forward(&frame)?
            }
            _ => self.forward(&frame)?,
        };
        let mut answers = answers;
        match fault {
            Some((FaultKind::Drop, Way::Down)) => answers.clear(),
            Some((FaultKind::Duplicate, Way::Down)) => answers.extend(answers.clone()),
            Some((FaultKind::Corrupt, Way::Down)) => self.corrupt(&mut answers),
            Some((FaultKind::Truncate, Way::Down)) => self.truncate(&mut answers),
            Some((FaultKind::Delay, _)) => self.late = std::mem::take(&mut answers),
            _ => {}
        }
        if let Some((kind, way)) = fault {
            self.inject(kind, way);
        }
        self.inbox.extend(answers);
        Ok(())
    }
}

impl<L: Link> Link for FaultyLink<L> {
    fn send(&mut self, bytes: &[u8]) -> Result<(), HilError> {
        // The lockstep sends one whole frame per call; only a reset frame is this short.
        if bytes.len() <= RESET_ENCODED_LEN { self.send_reset(bytes) } else { self.send_sensor(bytes) }
    }

    fn recv(&mut self, buf: &mut [u8], _timeout: Duration) -> Result<usize, HilError> {
        let n = buf.len().min(self.inbox.len());
        for (slot, byte) in buf.iter_mut().zip(self.inbox.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }

    fn peer(&self) -> String {
        format!("{} (faults {})", self.inner.peer(), self.spec)
    }

    fn answers_at_once(&self) -> bool {
        true
    }

    fn restart_remote(&mut self) -> bool {
        self.inner.restart_remote()
    }

    fn remote_stats(&self) -> Option<LinkStats> {
        self.inner.remote_stats()
    }
}

/// What the plant applied in one cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Applied {
    /// The controller's command, with its fault bits.
    Command(Faults),
    /// No command answered the cycle: the plant's missed-command hold ([`missed_hold`]).
    MissedHold,
}

impl Applied {
    /// The cycle held: the plant's hold, or a command whose faults force the hold command.
    pub fn held(self) -> bool {
        match self {
            Applied::Command(f) => f.forces_hold(),
            Applied::MissedHold => true,
        }
    }
}

/// One cycle of a faulted episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CycleRecord {
    /// The kinds injected in this cycle.
    pub injected: FaultSet,
    /// What the plant applied.
    pub applied: Applied,
    /// The world's self-collision pairs after the period.
    pub self_pairs: u32,
    /// Whether an arm touched a fixed body after the period.
    pub arm_on_fixed: bool,
}

/// The plant's missed-command hold: the arms' joint targets at their measured angles with zero
/// feed-forward (stop where they are), the wheels steered as last commanded at zero speed, the
/// grippers as last commanded. Counted as a missed command.
pub fn missed_hold(world: &World) -> Command {
    let last = world.command();
    let mut wheels = last.wheels;
    for speed in wheels.iter_mut().skip(4) {
        *speed = 0.0;
    }
    Command {
        arm_q_target: world.robot().arm_q,
        arm_qdot_feedforward: [[0.0; marc_ik::ARM_DOF]; 2],
        gripper_closed: last.gripper_closed,
        wheels,
    }
}

/// [`super::run_episode`] through a [`FaultyLink`]: the sensor frame spoiled before encoding,
/// a cycle without an answer held by the plant ([`missed_hold`]), every cycle recorded.
pub fn run_episode_faulted<L: Link>(
    world: &mut World,
    lockstep: &mut Lockstep<FaultyLink<L>>,
    max_s: f64,
) -> Result<(EpisodeOutcome, ControllerStats, Vec<CycleRecord>), HilError> {
    lockstep.reset()?;
    lockstep.link_mut().take_cycle_faults();
    let mut monitor = Monitor::new(world);
    let mut stats = ControllerStats::default();
    let mut trace = Vec::new();
    let periods = (max_s / CONTROL_DT_S).ceil() as u32;
    for k in 0..periods {
        let frame = lockstep.link_mut().spoil_sensor_frame(sensor_frame(world, k + 1));
        let applied = match lockstep.exchange_or_miss(&frame)? {
            Some((command, rtt)) => {
                stats.cycle_ns.push(rtt.as_nanos().min(u64::MAX as u128) as u64);
                stats.count(&command);
                world.set_command(world_command(&command));
                Applied::Command(command.status.faults)
            }
            None => {
                world.set_command(missed_hold(world));
                Applied::MissedHold
            }
        };
        world.advance(CONTROL_DT_S);
        monitor.observe(world);
        let contacts = world.contacts();
        trace.push(CycleRecord {
            injected: lockstep.link_mut().take_cycle_faults(),
            applied,
            self_pairs: contacts.self_pairs,
            arm_on_fixed: contacts.arm_fixed.iter().any(|&c| c),
        });
        if monitor.finished(world) {
            break;
        }
    }
    lockstep.reset()?;
    Ok((monitor.outcome(world), stats, trace))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_parses_and_prints_back() {
        let spec = FaultSpec::parse("drop=0.1, burst=20, outage=5@50, restart=500, nan=0.01", 3).unwrap();
        assert_eq!(spec.rate(FaultKind::Drop), 0.1);
        assert_eq!(spec.burst, Some((20, 200)));
        assert_eq!(spec.outage, Some((5, 50)));
        assert_eq!(spec.restart_every, Some(500));
        assert_eq!(spec.to_string(), "drop=0.1,nan=0.01,burst=20@200,outage=5@50,restart=500,seed=3");
        assert_eq!(FaultSpec::parse(&spec.to_string(), 0).unwrap(), spec);
        for (bad, names) in [
            ("drop=-1", "\"drop=-1\""),
            ("jitter=0.1", "unknown fault kind"),
            ("burst=0", "whole number of cycles"),
            ("seed=x", "\"seed=x\""),
        ] {
            let e = FaultSpec::parse(bad, 0).unwrap_err();
            assert!(e.contains(names), "{bad}: {e}");
        }
    }

    #[test]
    fn corruption_and_truncation_keep_one_frame() {
        let link = FaultyLink::new(super::super::InProcess::new(test_controller()), FaultSpec::default());
        let mut link = link.unwrap();
        for _ in 0..500 {
            let mut frame = vec![0, 1, 2, 4, 8, 16, 32, 64, 128, 0];
            link.corrupt(&mut frame);
            assert!(frame[1..frame.len() - 1].iter().all(|&b| b != 0), "{frame:?}");
            let mut frame = vec![0, 1, 2, 3, 4, 5, 0];
            link.truncate(&mut frame);
            assert!((2..=5).contains(&frame.len()), "{frame:?}");
        }
    }

    fn test_controller() -> marc_controller::Controller<'static> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../policy-export/bundles/bolt-pick-place.bundle");
        let bytes: &'static [u8] = Box::leak(std::fs::read(path).unwrap().into_boxed_slice());
        marc_controller::Controller::from_bytes(bytes).unwrap()
    }
}
