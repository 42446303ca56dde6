//! The controller on the wire: hardware in the loop on QEMU's mps2-an386 (`marc hil --target
//! qemu`). Boots the embedded bundle, then polls UART0 forever: every byte into the wire
//! [`Responder`] (the streaming decoder; a sensor frame → `Controller::step` → its command
//! frame; a reset frame → `Controller::reset` → a reset frame back), every answer written back.
//!
//! The bundle is chosen at build time: `MARC_WIRE_BUNDLE=path cargo build --release` (default:
//! the shipped `policy-export/bundles/bolt-pick-place.bundle`). The boot line says which task
//! and the bundle's CRC-32, so the plant can refuse an image built for another.
//!
//! Watchdog: once a sensor frame was answered, if no frame decodes for [`WATCHDOG_TICKS`]
//! SysTick ticks (50 ms at the 25 MHz core clock: five control periods), the hold command for
//! the last frame goes out with [`Faults::STALE_TIMESTAMP`], and again every 50 ms until a frame
//! comes; a reset frame disarms it (the plant sets up the next run). The controller's state is
//! not touched by a hold. Under `-icount shift=0`, a tick is 40 instructions of virtual time.
//!
//! Semihosting lines (QEMU's stdout): the boot line, and at each reset after a run, the run's
//! cycles, SysTick ticks per answered sensor frame (decode, step, encode: mean and max) and the
//! stack's high-water mark since power-up (painted at start, boot included).
#![no_std]
#![no_main]
#![deny(unsafe_code)]

#[path = "../stack.rs"]
mod stack;
#[path = "../uart.rs"]
mod uart;

use cortex_m::peripheral::SYST;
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
/// Watchdog window: 50 ms of SysTick (five 10 ms control periods).
const WATCHDOG_TICKS: u32 = CORE_HZ / 20;
/// SysTick's largest reload value (24 bits, counting down).
const SYST_RELOAD: u32 = 2_499;

/// One run's counts, from a reset to the next.
#[derive(Clone, Copy, Default)]
struct Run {
    cycles: u32,
    ticks_total: u64,
    ticks_max: u32,
}

/// Ticks from SysTick value `earlier` to `later` (it counts down and wraps at 24 bits; any
/// interval under 0.67 s reads right).
fn ticks_between(earlier: u32, later: u32) -> u32 {
    earlier.wrapping_sub(later) & SYST_RELOAD
}

#[entry]
fn main() -> ! {
    if let Some(mut p) = cortex_m::Peripherals::take() {
        p.SYST.disable_interrupt();
        p.SYST.set_clock_source(SystClkSource::Core);
        p.SYST.set_reload(SYST_RELOAD);
        p.SYST.clear_current();
        p.SYST.enable_counter();
    }
    let painted = stack::paint(stack::sp());
    let Some(mut uart) = uart::Uart::uart0() else { fail("UART0 taken") };
    // Borrowed in place, never moved: a move would copy the 21 KB controller in this frame.
    let mut booted = Controller::from_bytes(BUNDLE);
    let controller = match &mut booted {
        Ok(c) => c,
        Err(e) => {
            hprintln!("marc wire_loop: boot failed: {}", e);
            fail("boot")
        }
    };
    hprintln!(
        "marc wire_loop: task {}, bundle {} B, crc32 {:08x}, watchdog {} ticks",
        controller.task().name(),
        BUNDLE.len(),
        crc32(BUNDLE),
        WATCHDOG_TICKS
    );
    uart.enable(CORE_HZ / BAUD);
    let mut responder = Responder::new();
    let mut out = [0u8; MAX_ENCODED_LEN];
    let mut run = Run::default();
    let mut runs = 0u32;
    let mut armed = false;
    let mut idle = 0u32;
    let mut last = SYST::get_current();
    loop {
        let now = SYST::get_current();
        idle = idle.saturating_add(ticks_between(last, now));
        last = now;
        let Some(byte) = uart.try_read() else {
            if armed && idle >= WATCHDOG_TICKS {
                idle = 0;
                if let Some(Served::Command { len, .. }) =
                    responder.hold(controller, Faults::STALE_TIMESTAMP, &mut out)
                {
                    uart.write_all(out.get(..len).unwrap_or_default());
                }
            }
            continue;
        };
        let Some(served) = responder.push(byte, controller, &mut out) else { continue };
        match served {
            Served::Command { len, .. } => {
                let ticks = ticks_between(now, SYST::get_current());
                run.cycles = run.cycles.saturating_add(1);
                run.ticks_total = run.ticks_total.saturating_add(u64::from(ticks));
                run.ticks_max = run.ticks_max.max(ticks);
                armed = true;
                idle = 0;
                uart.write_all(out.get(..len).unwrap_or_default());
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
                uart.write_all(out.get(..len).unwrap_or_default());
            }
            Served::Ignored => idle = 0,
            Served::Dropped(_) | Served::EncodeFailed(_) => {}
        }
        // The time spent serving (and printing) is not idle time.
        last = SYST::get_current();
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
