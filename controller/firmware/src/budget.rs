//! The cycle budget: recorded harness episodes of every task (`marc hil --target inproc
//! --record`, `marc_controller::replay`'s format), replayed through `Controller::step_clocked`
//! with the shipped bundle of each task, every cycle timed stage by stage with the caller's
//! clock. Plain `no_std` code without any cortex-m dependency: `src/bin/cycle_budget.rs` runs it
//! on QEMU with SysTick as the clock (under `-icount shift=0` a tick is 40 instructions), and
//! `host-check` can include it by `#[path]` for the command hash.
//!
//! A replay is open loop: the frames are what the plant measured while the host's controller
//! (the same code) commanded it, so with the same controller and bundle each cycle is the
//! cycle of that closed-loop run, bit for bit (the command hash says so).

use marc_controller::clock::{STAGES, Stage, StageTimes};
use marc_controller::replay::{Decoder, Item};
use marc_controller::selftest::{FNV64_START, hash_command};
use marc_controller::{Controller, ControllerError};

/// One task's replay: its name, shipped bundle, recording and worst-cycle budget.
pub struct Case {
    /// The task's CLI name.
    pub task: &'static str,
    /// The shipped bundle (`policy-export/bundles/`).
    pub bundle: &'static [u8],
    /// The recorded episodes (`streams/TASK.frames`).
    pub frames: &'static [u8],
    /// The budget of the worst cycle, Thumb-2 instructions (under QEMU's `-icount shift=0`).
    pub budget: u32,
}

/// Most cycles of one task's replay kept for the percentiles (the recordings hold fewer).
pub const MAX_CYCLES: usize = 8192;

/// The slowest cycles kept with their stage times.
pub const WORST_KEPT: usize = 4;

/// One timed cycle.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cycle {
    /// Its index in the replay (frames, resets not counted).
    pub index: u32,
    /// Each stage's ticks ([`Stage::index`]).
    pub stages: [u32; STAGES],
    /// All stages.
    pub total: u32,
}

/// What one task's replay measured, in clock ticks.
#[derive(Clone, Copy, Debug)]
pub struct Report {
    /// Cycles replayed (sensor frames).
    pub cycles: u32,
    /// Episodes (runs of frames after a reset).
    pub episodes: u32,
    /// All cycles' ticks together.
    pub sum: u64,
    /// The 99th percentile of a cycle's ticks (nearest rank).
    pub p99: u32,
    /// The 50th percentile.
    pub p50: u32,
    /// The slowest cycles, slowest first.
    pub worst: [Cycle; WORST_KEPT],
    /// Each stage's ticks over all cycles.
    pub stage_sum: [u64; STAGES],
    /// Each stage's slowest ticks in any cycle.
    pub stage_max: [u32; STAGES],
    /// FNV-1a 64 of every command (`selftest::hash_command`).
    pub hash: u64,
}

impl Report {
    /// Mean ticks per cycle.
    pub fn mean(&self) -> u64 {
        self.sum / u64::from(self.cycles.max(1))
    }
}

/// Replays `case`'s recording through a controller built from its bundle; `now` is the clock
/// (an up-counter wrapping at 2³²), `totals` scratch for the percentiles.
pub fn replay(
    case: &Case,
    now: impl FnMut() -> u32,
    totals: &mut [u32; MAX_CYCLES],
) -> Result<Report, ControllerError> {
    let mut controller = Controller::from_bytes(case.bundle)?;
    let mut clock = StageTimes::start(now);
    let mut r = Report {
        cycles: 0,
        episodes: 0,
        sum: 0,
        p99: 0,
        p50: 0,
        worst: [Cycle::default(); WORST_KEPT],
        stage_sum: [0; STAGES],
        stage_max: [0; STAGES],
        hash: FNV64_START,
    };
    let mut after_reset = false;
    for item in Decoder::new(case.frames) {
        let frame = match item {
            Item::Reset => {
                controller.reset();
                after_reset = true;
                continue;
            }
            Item::Frame(frame) => frame,
        };
        // Each recorded episode starts and ends with a reset.
        r.episodes += u32::from(after_reset);
        after_reset = false;
        clock.restart();
        let command = controller.step_clocked(&frame, &mut clock);
        let cycle = Cycle { index: r.cycles, stages: clock.ticks, total: clock.total() };
        r.hash = hash_command(r.hash, &command);
        if let Some(slot) = totals.get_mut(r.cycles as usize) {
            *slot = cycle.total;
        }
        r.cycles += 1;
        r.sum += u64::from(cycle.total);
        for ((sum, max), &t) in r.stage_sum.iter_mut().zip(r.stage_max.iter_mut()).zip(cycle.stages.iter()) {
            *sum += u64::from(t);
            *max = (*max).max(t);
        }
        // Keep the slowest, slowest first.
        if let Some(at) = r.worst.iter().position(|w| cycle.total > w.total) {
            r.worst.copy_within(at..WORST_KEPT - 1, at + 1);
            if let Some(slot) = r.worst.get_mut(at) {
                *slot = cycle;
            }
        }
    }
    let kept = totals.get_mut(..(r.cycles as usize).min(MAX_CYCLES)).unwrap_or_default();
    kept.sort_unstable();
    let rank = |p: u64| -> u32 {
        let n = kept.len() as u64;
        if n == 0 {
            return 0;
        }
        let k = (p * n).div_ceil(100).clamp(1, n) - 1;
        kept.get(k as usize).copied().unwrap_or(0)
    };
    r.p99 = rank(99);
    r.p50 = rank(50);
    Ok(r)
}

/// The stage that took longest in `cycle`.
pub fn longest_stage(cycle: &Cycle) -> Stage {
    let mut best = Stage::Gate;
    for (&s, &t) in Stage::ALL.iter().zip(cycle.stages.iter()) {
        if t > cycle.stages.get(best.index()).copied().unwrap_or(0) {
            best = s;
        }
    }
    best
}
