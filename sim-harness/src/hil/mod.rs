//! Hardware in the loop: the plant (the rapier world) and the controller in lockstep across a
//! byte link that carries wire frames (`controller/WIRE.md`).
//!
//! Each control period the plant reads the world into a [`SensorFrame`] ([`sensor_frame`],
//! as `marc eval` does), encodes it with the wire codec, sends it and waits for the command
//! frame that answers it (the streaming [`Decoder`] cuts the reply out of the byte stream);
//! only then does the world advance one period. The plant never runs ahead of the controller
//! and never skips a command, as in PX4's lockstep simulation: the run is the same whatever
//! the link's latency, and a slow answer is a deadline miss, not a different episode.
//!
//! - [`Link`]: a byte pipe to the controller: [`InProcess`] (the controller in this process,
//!   every byte through the codec in memory), [`TcpLink`] (a `marc hil-serve` process or the
//!   firmware under QEMU, over loopback TCP);
//! - [`Lockstep`]: the plant's end: sends frames, waits for answers, measures round trips and
//!   counts what the link did ([`LinkFigures`]);
//! - [`run_episode`]: one episode, judged by [`Monitor`] like `marc eval`'s;
//! - [`serve`]: the controller's end over TCP on the host (`marc hil-serve`).

mod faults;
mod inproc;
mod tcp;

pub use faults::{
    Applied, CycleRecord, FaultCounts, FaultKind, FaultSet, FaultSpec, FaultyLink, JUMP_M,
    OUT_OF_RANGE_OFFSET_RAD, missed_hold, run_episode_faulted,
};
pub use inproc::InProcess;
pub use tcp::{TcpLink, serve};

use std::collections::VecDeque;
use std::fmt;
use std::time::{Duration, Instant};

use marc_controller::wire::{
    Decoder, EncodeError, Frame, LinkStats, MAX_ENCODED_LEN, Message, encode_reset, encode_sensor,
};
use marc_controller::{CommandFrame, SensorFrame};

use crate::eval::{ControllerStats, sensor_frame, world_command};
use crate::outcome::{EpisodeOutcome, Monitor};
use crate::world::{CONTROL_DT_S, World};

/// A byte link to the controller.
pub trait Link {
    /// Sends all of `bytes`.
    fn send(&mut self, bytes: &[u8]) -> Result<(), HilError>;
    /// Receives what has arrived into `buf`, waiting at most `timeout` for the first byte;
    /// `Ok(0)` when nothing came in that time.
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, HilError>;
    /// Where the link goes, for messages ("in process", "tcp 127.0.0.1:40123").
    fn peer(&self) -> String;
    /// The peer answers inside [`Link::send`] (nothing comes later): an empty receive means
    /// no answer, and waiting would not change that.
    fn answers_at_once(&self) -> bool {
        false
    }
    /// Restarts the controller without telling the plant (fault injection); `false` where the
    /// link cannot.
    fn restart_remote(&mut self) -> bool {
        false
    }
    /// The controller's decoder, where the link can see it.
    fn remote_stats(&self) -> Option<LinkStats> {
        None
    }
}

/// Why a run over a link stopped.
#[derive(Debug)]
pub enum HilError {
    /// A socket operation failed.
    Io {
        /// What was done, and with which address.
        what: String,
        /// The error.
        source: std::io::Error,
    },
    /// The peer closed the link.
    Closed {
        /// The peer.
        peer: String,
    },
    /// No answer within the lockstep limit.
    Timeout {
        /// The peer.
        peer: String,
        /// What was awaited.
        awaiting: String,
        /// How long it was awaited.
        waited: Duration,
    },
    /// A frame could not be encoded (not reachable with [`MAX_ENCODED_LEN`] buffers).
    Encode(EncodeError),
}

impl fmt::Display for HilError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HilError::Io { what, source } => write!(f, "{what}: {source}"),
            HilError::Closed { peer } => write!(f, "{peer} closed the link"),
            HilError::Timeout { peer, awaiting, waited } => {
                write!(f, "no {awaiting} from {peer} within {:.1} s", waited.as_secs_f64())
            }
            HilError::Encode(e) => write!(f, "encoding a frame: {e}"),
        }
    }
}

impl std::error::Error for HilError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            HilError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// What the plant's end of a link measured and counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkFigures {
    /// Round trip of each control cycle, ns: the sensor frame's first byte handed to the link
    /// to its command frame decoded (encode, transfer, the controller's decode, step and
    /// encode, transfer back, decode).
    pub round_trip_ns: Vec<u64>,
    /// Frames the plant sent (sensor and reset frames).
    pub sent: u64,
    /// Bytes the plant sent.
    pub bytes_sent: u64,
    /// Cycles whose round trip exceeded the deadline.
    pub deadline_misses: u64,
    /// Cycles whose command was the hold command (fault bits that force it,
    /// [`marc_controller::Faults::forces_hold`]).
    pub held_cycles: u64,
    /// Command frames that answered no frame being awaited (a remote watchdog's hold, or an
    /// answer to an earlier frame); not applied.
    pub stale_commands: u64,
    /// Cycles that no command answered (an answering-at-once link only: the plant then holds,
    /// [`Lockstep::exchange_or_miss`]).
    pub missed_commands: u64,
    /// Frames of a kind the plant does not expect (a sensor frame, or a reset it did not ask
    /// for); ignored.
    pub unexpected: u64,
    /// The plant's decoder: bytes and frames received, drops by cause, sequence gaps.
    pub received: LinkStats,
}

/// The plant's end of a link in lockstep: one frame out, wait for its answer.
pub struct Lockstep<L: Link> {
    link: L,
    decoder: Decoder,
    /// Link sequence number of the plant's next frame.
    sequence: u32,
    decoded: VecDeque<Frame>,
    rx: Vec<u8>,
    /// Longest wait for an answer before the run stops.
    timeout: Duration,
    /// A round trip longer than this is a deadline miss.
    deadline: Duration,
    figures: LinkFigures,
}

/// The default deadline: one control period (10 ms).
pub const DEFAULT_DEADLINE: Duration = Duration::from_millis((CONTROL_DT_S * 1000.0) as u64);
/// The default lockstep limit: how long the plant waits for an answer before it gives up.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(10);

impl<L: Link> Lockstep<L> {
    /// The plant's end of `link`, with the [`DEFAULT_DEADLINE`] and [`DEFAULT_TIMEOUT`].
    pub fn new(link: L) -> Self {
        Lockstep {
            link,
            decoder: Decoder::new(),
            sequence: 0,
            decoded: VecDeque::new(),
            rx: vec![0; 4096],
            timeout: DEFAULT_TIMEOUT,
            deadline: DEFAULT_DEADLINE,
            figures: LinkFigures::default(),
        }
    }

    /// Sets the deadline a round trip is counted against.
    pub fn with_deadline(mut self, deadline: Duration) -> Self {
        self.deadline = deadline;
        self
    }

    /// Sets how long the plant waits for an answer before the run stops with
    /// [`HilError::Timeout`].
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// The deadline.
    pub fn deadline(&self) -> Duration {
        self.deadline
    }

    /// The link.
    pub fn link(&self) -> &L {
        &self.link
    }

    /// The link, mutably (a fault injector's controls).
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    /// The link, to hand it back.
    pub fn into_link(self) -> L {
        self.link
    }

    /// What the link did so far.
    pub fn figures(&self) -> LinkFigures {
        LinkFigures { received: *self.decoder.stats(), ..self.figures.clone() }
    }

    /// A new run: sends a reset frame and waits for the controller's reset frame (it has reset
    /// by then).
    pub fn reset(&mut self) -> Result<(), HilError> {
        let mut tx = [0u8; MAX_ENCODED_LEN];
        let n = encode_reset(self.sequence, &mut tx).map_err(HilError::Encode)?;
        self.transmit(tx.get(..n).unwrap_or_default())?;
        self.await_frame("reset frame", |message| matches!(message, Message::Reset).then_some(()))
    }

    /// One cycle: sends `frame` and waits for the command that answers it (its `sequence`).
    /// Returns the command and the round trip.
    pub fn exchange(&mut self, frame: &SensorFrame) -> Result<(CommandFrame, Duration), HilError> {
        let mut tx = [0u8; MAX_ENCODED_LEN];
        let n = encode_sensor(self.sequence, frame, &mut tx).map_err(HilError::Encode)?;
        let t0 = Instant::now();
        self.transmit(tx.get(..n).unwrap_or_default())?;
        let awaiting = frame.sequence;
        let command = self.await_frame("command frame", |message| match message {
            Message::Command(c) if c.sequence == awaiting => Some(*c),
            _ => None,
        })?;
        let rtt = t0.elapsed();
        self.figures.round_trip_ns.push(rtt.as_nanos().min(u64::MAX as u128) as u64);
        self.figures.deadline_misses += u64::from(rtt > self.deadline);
        self.figures.held_cycles += u64::from(command.status.faults.forces_hold());
        Ok((command, rtt))
    }

    /// [`Lockstep::exchange`], where a link that answers at once and gave no answer is a
    /// missed command (`None`, counted) rather than [`HilError::Timeout`].
    pub fn exchange_or_miss(
        &mut self,
        frame: &SensorFrame,
    ) -> Result<Option<(CommandFrame, Duration)>, HilError> {
        match self.exchange(frame) {
            Err(HilError::Timeout { .. }) if self.link.answers_at_once() => {
                self.figures.missed_commands += 1;
                Ok(None)
            }
            other => other.map(Some),
        }
    }

    fn transmit(&mut self, bytes: &[u8]) -> Result<(), HilError> {
        self.link.send(bytes)?;
        self.sequence = self.sequence.wrapping_add(1);
        self.figures.sent += 1;
        self.figures.bytes_sent += bytes.len() as u64;
        Ok(())
    }

    /// Waits for the first decoded frame that `wanted` takes; counts the others.
    fn await_frame<T>(
        &mut self,
        awaiting: &str,
        mut wanted: impl FnMut(&Message) -> Option<T>,
    ) -> Result<T, HilError> {
        let start = Instant::now();
        loop {
            while let Some(frame) = self.decoded.pop_front() {
                if let Some(found) = wanted(&frame.message) {
                    return Ok(found);
                }
                match frame.message {
                    Message::Command(_) => self.figures.stale_commands += 1,
                    Message::Sensor(_) | Message::Reset => self.figures.unexpected += 1,
                }
            }
            let waited = start.elapsed();
            let Some(left) = self.timeout.checked_sub(waited).filter(|d| !d.is_zero()) else {
                return Err(HilError::Timeout { peer: self.link.peer(), awaiting: awaiting.into(), waited });
            };
            let n = self.link.recv(&mut self.rx, left)?;
            if n == 0 && self.link.answers_at_once() {
                return Err(HilError::Timeout { peer: self.link.peer(), awaiting: awaiting.into(), waited });
            }
            let decoded = &mut self.decoded;
            self.decoder.push_bytes(self.rx.get(..n).unwrap_or_default(), |result| {
                if let Ok(frame) = result {
                    decoded.push_back(frame);
                }
            });
        }
    }
}

/// One episode on `world` (reset by the caller) for at most `max_s` simulated seconds, the
/// controller across `lockstep`'s link: a reset exchange, then one sensor frame and its command
/// per control period until the judge says the episode is over (as `marc eval`'s loop), then a
/// closing reset (the remote controller idles between episodes instead of timing out, and
/// the firmware reports the run). `ControllerStats::cycle_ns` holds the round trips.
pub fn run_episode<L: Link>(
    world: &mut World,
    lockstep: &mut Lockstep<L>,
    max_s: f64,
) -> Result<(EpisodeOutcome, ControllerStats), HilError> {
    lockstep.reset()?;
    let mut monitor = Monitor::new(world);
    let mut stats = ControllerStats::default();
    let periods = (max_s / CONTROL_DT_S).ceil() as u32;
    for k in 0..periods {
        let frame = sensor_frame(world, k + 1);
        let (command, rtt) = lockstep.exchange(&frame)?;
        stats.cycle_ns.push(rtt.as_nanos().min(u64::MAX as u128) as u64);
        stats.count(&command);
        world.set_command(world_command(&command));
        world.advance(CONTROL_DT_S);
        monitor.observe(world);
        if monitor.finished(world) {
            break;
        }
    }
    lockstep.reset()?;
    Ok((monitor.outcome(world), stats))
}

#[cfg(test)]
mod tests;
