//! The cycle budget on the target: recorded harness episodes of all four tasks replayed
//! through `Controller::step_clocked` with each task's shipped bundle (`src/budget.rs`), every
//! cycle timed stage by stage with SysTick. Under QEMU's `-icount shift=0` a SysTick tick
//! (25 MHz core clock) is 40 instructions, so the counts are deterministic: per task the mean,
//! p50, p99 and worst instructions per cycle, the stages of the slowest cycles, and each
//! stage's mean and worst. Exits 1 when a task's worst cycle is over its budget
//! ([`budget::Case::budget`]), naming the stage that took most of that cycle; 0 otherwise.
//!
//! A measurement image, not a shipped one: it embeds all four bundles and the recordings
//! (about 1 MB of flash, which QEMU's mps2-an386 has: 4 MiB); `report.sh`'s 256 KiB budget is
//! for the example and `wire_loop`. Run: `controller/firmware/cycle_budget.sh`.
#![no_std]
#![no_main]
#![deny(unsafe_code)]

#[path = "../budget.rs"]
mod budget;

use budget::{Case, MAX_CYCLES, Report};
use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprint, hprintln};
use marc_controller::clock::Stage;
use panic_halt as _;

/// Instructions per SysTick tick under `-icount shift=0` (1 ns per instruction, 25 MHz).
const INSTRUCTIONS_PER_TICK: u64 = 40;

/// SysTick's largest reload value (24 bits).
const SYST_RELOAD: u32 = 0x00FF_FFFF;

/// The goal for every task's worst cycle, instructions: 1.5 ms at 168 MHz and one instruction a
/// clock (issue 24). Not met yet (the README's "Cycle budget" says why); printed with the
/// figures.
const GOAL: u32 = 250_000;

/// The four tasks. Each budget is the measured worst cycle with about 5 % to spare (README,
/// "Cycle budget": 558,480 / 573,560 / 716,440 / 662,040 instructions), so that the worst
/// case cannot creep back; lower it when a change lowers the worst cycle.
static CASES: [Case; 4] = [
    Case {
        task: "bolt-pick-place",
        bundle: include_bytes!("../../../../policy-export/bundles/bolt-pick-place.bundle"),
        frames: include_bytes!("../../streams/bolt-pick-place.frames"),
        budget: 587_000,
    },
    Case {
        task: "beam-plate",
        bundle: include_bytes!("../../../../policy-export/bundles/beam-plate.bundle"),
        frames: include_bytes!("../../streams/beam-plate.frames"),
        budget: 603_000,
    },
    Case {
        task: "bolt-handover",
        bundle: include_bytes!("../../../../policy-export/bundles/bolt-handover.bundle"),
        frames: include_bytes!("../../streams/bolt-handover.frames"),
        budget: 753_000,
    },
    Case {
        task: "box-transport",
        bundle: include_bytes!("../../../../policy-export/bundles/box-transport.bundle"),
        frames: include_bytes!("../../streams/box-transport.frames"),
        budget: 696_000,
    },
];

/// Ticks as instructions.
fn ins(ticks: u64) -> u64 {
    ticks * INSTRUCTIONS_PER_TICK
}

/// The stages of one cycle that took any time, as `name N` pairs.
fn print_stages(stages: &[u32]) {
    for (s, &t) in Stage::ALL.iter().zip(stages.iter()) {
        if t > 0 {
            hprint!(" {} {}", s.name(), ins(u64::from(t)));
        }
    }
    hprintln!("");
}

fn print_report(case: &Case, r: &Report) -> bool {
    let worst = r.worst[0];
    let over = ins(u64::from(worst.total)) > u64::from(case.budget);
    hprintln!(
        "cycle budget: {}: {} episodes, {} cycles; instructions per cycle mean {}, p50 {}, p99 {}, worst {} (budget {}, goal {}): {}",
        case.task,
        r.episodes,
        r.cycles,
        ins(r.mean()),
        ins(u64::from(r.p50)),
        ins(u64::from(r.p99)),
        ins(u64::from(worst.total)),
        case.budget,
        GOAL,
        if over { "OVER" } else { "ok" }
    );
    for w in r.worst.iter().filter(|w| w.total > 0) {
        hprint!("  cycle {} {}:", w.index, ins(u64::from(w.total)));
        print_stages(&w.stages);
    }
    hprint!("  stage mean:");
    let n = u64::from(r.cycles.max(1));
    for (s, &t) in Stage::ALL.iter().zip(r.stage_sum.iter()) {
        hprint!(" {} {}", s.name(), ins(t) / n);
    }
    hprintln!("");
    hprint!("  stage worst:");
    print_stages(&r.stage_max);
    hprintln!("  command hash {:016x}", r.hash);
    if over {
        hprintln!(
            "cycle budget: {} over budget: cycle {} took {} instructions > {}; the stage that took most: {} ({})",
            case.task,
            worst.index,
            ins(u64::from(worst.total)),
            case.budget,
            budget::longest_stage(&worst).name(),
            ins(u64::from(worst.stages[budget::longest_stage(&worst).index()]))
        );
    }
    over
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
    // SysTick counts down over 24 bits: an up-counter in the top 24 bits of a u32, so that
    // `wrapping_sub` gives the elapsed ticks (times 256) across a wrap.
    let now = || (SYST_RELOAD - SYST::get_current()) << 8;
    let mut totals = [0u32; MAX_CYCLES];
    let mut failed = false;
    for case in &CASES {
        match budget::replay(case, now, &mut totals) {
            Ok(mut r) => {
                r.sum >>= 8;
                r.p50 >>= 8;
                r.p99 >>= 8;
                for w in r.worst.iter_mut() {
                    w.total >>= 8;
                    w.stages.iter_mut().for_each(|t| *t >>= 8);
                }
                r.stage_sum.iter_mut().for_each(|t| *t >>= 8);
                r.stage_max.iter_mut().for_each(|t| *t >>= 8);
                failed |= print_report(case, &r);
            }
            Err(e) => {
                hprintln!("cycle budget: {}: the bundle does not boot: {:?}", case.task, e);
                failed = true;
            }
        }
    }
    if failed {
        hprintln!("cycle budget: FAILED");
    } else {
        hprintln!("cycle budget: every task's worst cycle within its budget");
    }
    debug::exit(if failed { debug::EXIT_FAILURE } else { debug::EXIT_SUCCESS });
    loop {
        cortex_m::asm::wfi();
    }
}
