//! The controller on the wire: hardware in the loop on QEMU's mps2-an386 (`marc hil --target
//! qemu`). Boots the embedded bundle, then polls UART0 forever: every byte into the wire
//! [`Responder`] (the streaming decoder; a sensor frame → `Controller::step` → its command
//! frame; a reset frame → `Controller::reset` → a reset frame back), every answer written back.
//!
//! The bundle is chosen at build time: `MARC_WIRE_BUNDLE=path cargo build --release` (a path
//! relative to this folder; default the shipped `policy-export/bundles/bolt-pick-place.bundle`).
//! The boot line names the task and the bundle's CRC-32, so the plant can refuse an image built
//! for another.
//!
//! Watchdog: once a sensor frame was answered, if no frame decodes for [`WATCHDOG_PERIODS`]
//! SysTick periods of 10 µs (50 ms: five control periods), the hold command for the last frame
//! goes out with [`Faults::STALE_TIMESTAMP`], and again every 50 ms until a frame comes; a
//! reset frame disarms it (the plant sets up the next run). A hold leaves the controller's
//! state as it is. The periods are counted by polling SysTick's COUNTFLAG (no interrupt).
//!
//! Why SysTick wraps every 10 µs: QEMU's CMSDK UART model takes the next received byte from
//! the socket only when its main loop wakes, and a guest reading DATA does not wake it; a
//! timer expiring does. At SysTick's longest period (0.67 s) the first byte after power-up
//! waited 0.9 s and a cycle's round trip was about 67 ms; at 10 µs, 20-30 ms (QEMU 7.2,
//! `-icount shift=0`, a loaded 2-core host). A board's UART needs none of this.
//!
//! Semihosting lines (QEMU's stdout): the boot line, and at each reset after a run the run's
//! cycles, TIMER0 ticks (25 MHz) per answered sensor frame (decode, step, encode: mean and max;
//! under `-icount shift=0` a tick is 40 instructions) and the stack's high-water mark since
//! power-up (painted at start, boot included).
#![no_std]
#![no_main]
#![deny(unsafe_code)]

#[path = "../board.rs"]
mod board;
#[path = "../stack.rs"]
mod stack;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use marc_controller::bundle::crc32::crc32;
use marc_controller::wire::{MAX_ENCODED_LEN, Responder, Served};
use marc_controller::{Controller, Faults};
use panic_halt as _;

/// The bundle, chosen at build time (see `build.rs`).
static BUNDLE: &[u8] = include_bytes!(env!("MARC_WIRE_BUNDLE_PATH"));

/// Core clock of mps2-an386, Hz.
const CORE_HZ: u32 = 25_000_000;
/// UART0's baud rate (QEMU's model does not pace bytes by it; a board would).
const BAUD: u32 = 115_200;
/// SysTick period: 10 µs (250 core clock ticks; the reload is one less).
const SYST_TICKS: u32 = 250;
/// Watchdog window in SysTick periods: 50 ms (five 10 ms control periods).
const WATCHDOG_PERIODS: u32 = 5_000;

/// One run's counts, from a reset to the next.
#[derive(Clone, Copy, Default)]
struct Run {
    cycles: u32,
    ticks_total: u64,
    ticks_max: u32,
}

#[entry]
fn main() -> ! {
    let Some(mut core) = cortex_m::Peripherals::take() else { fail("core peripherals") };
    core.SYST.disable_interrupt();
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(SYST_TICKS - 1);
    core.SYST.clear_current();
    core.SYST.enable_counter();
    let painted = stack::paint(stack::sp());
    let Some(board::Board { mut uart0, mut timer0 }) = board::Board::take() else {
        fail("board peripherals")
    };
    timer0.start_free_running();
    // Borrowed in place, never moved: a move would copy the 21 KB controller in this frame.
    let mut booted = Controller::from_bytes(BUNDLE);
    let controller = match &mut booted {
        Ok(c) => c,
        Err(_) => {
            // Not the error's text: it formats `f32` values, and the float formatting alone
            // (about 9 KB) kept `wire_loop` with task 4's bundle over 256 KiB. The bundle is
            // the file it was built with, and the host says why it is refused.
            hprintln!(
                "marc wire_loop: boot failed: the bundle is refused (`marc inspect` it on the host for why)"
            );
            fail("boot")
        }
    };
    hprintln!(
        "marc wire_loop: task {}, bundle {} B, crc32 {:08x}, watchdog {} ms",
        controller.task().name(),
        BUNDLE.len(),
        crc32(BUNDLE),
        WATCHDOG_PERIODS / 100
    );
    uart0.enable(CORE_HZ / BAUD);
    let mut responder = Responder::new();
    let mut out = [0u8; MAX_ENCODED_LEN];
    let mut run = Run::default();
    let mut runs = 0u32;
    let mut armed = false;
    let mut idle = 0u32;
    loop {
        idle = idle.saturating_add(u32::from(core.SYST.has_wrapped()));
        let Some(byte) = uart0.try_read() else {
            if armed && idle >= WATCHDOG_PERIODS {
                idle = 0;
                if let Some(Served::Command { len, .. }) =
                    responder.hold(controller, Faults::STALE_TIMESTAMP, &mut out)
                {
                    uart0.write_all(out.get(..len).unwrap_or_default());
                }
            }
            continue;
        };
        let start = timer0.now();
        let Some(served) = responder.push(byte, controller, &mut out) else { continue };
        match served {
            Served::Command { len, .. } => {
                let ticks = timer0.now().wrapping_sub(start);
                run.cycles = run.cycles.saturating_add(1);
                run.ticks_total = run.ticks_total.saturating_add(u64::from(ticks));
                run.ticks_max = run.ticks_max.max(ticks);
                armed = true;
                idle = 0;
                uart0.write_all(out.get(..len).unwrap_or_default());
            }
            Served::Reset { len } => {
                if run.cycles > 0 {
                    runs = runs.saturating_add(1);
                    let mean = run.ticks_total / u64::from(run.cycles);
                    hprintln!(
                        "marc wire_loop: run {}: {} cycles, ticks per cycle mean {} max {}, stack {} B from the top of RAM",
                        runs,
                        run.cycles,
                        mean,
                        run.ticks_max,
                        painted.scan().from_top
                    );
                }
                run = Run::default();
                armed = false;
                idle = 0;
                uart0.write_all(out.get(..len).unwrap_or_default());
            }
            Served::Ignored => idle = 0,
            Served::Dropped(_) | Served::EncodeFailed(_) => {}
        }
    }
}

/// Reports `what` failed and stops the emulator with exit code 1.
fn fail(what: &str) -> ! {
    hprintln!("marc wire_loop: {} failed", what);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
