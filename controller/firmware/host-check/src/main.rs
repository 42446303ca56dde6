//! The firmware example's golden run on the host (x86_64): prints the hash that the
//! thumbv7em-none-eabihf image prints under QEMU. Same source (`../src/golden.rs`: the embedded
//! two-arm bundle, `Controller::from_bytes`, 10,000 cycles of `marc_controller::selftest`), same
//! IEEE `f32` operations (no FMA contraction in Rust, `libm` for the transcendental functions),
//! so the two must be equal bit for bit, and equal to the host test's golden hash.
//!
//! Run: `cd controller/firmware/host-check && cargo run --release --locked`; it exits 1 when the
//! hash is not [`golden::EXPECTED_HASH`].

#[path = "../../src/golden.rs"]
#[allow(dead_code)]
mod golden;

#[path = "../../src/budget.rs"]
#[allow(dead_code)]
mod budget;

use marc_controller::Controller;
use marc_controller::safety::SafetyFilter;
use marc_ik::ArmModel;
use std::process::ExitCode;

/// The cycle-budget recordings (`../streams/`) with the shipped bundles.
const REPLAYS: [(&str, &[u8], &[u8]); 4] = [
    (
        "bolt-pick-place",
        include_bytes!("../../../../policy-export/bundles/bolt-pick-place.bundle"),
        include_bytes!("../../streams/bolt-pick-place.frames"),
    ),
    (
        "beam-plate",
        include_bytes!("../../../../policy-export/bundles/beam-plate.bundle"),
        include_bytes!("../../streams/beam-plate.frames"),
    ),
    (
        "bolt-handover",
        include_bytes!("../../../../policy-export/bundles/bolt-handover.bundle"),
        include_bytes!("../../streams/bolt-handover.frames"),
    ),
    (
        "box-transport",
        include_bytes!("../../../../policy-export/bundles/box-transport.bundle"),
        include_bytes!("../../streams/box-transport.frames"),
    ),
];

/// The cycle-budget replays on the host: each task's command hash, to compare with the one the
/// `cycle_budget` image prints under QEMU (the same bits on both targets). With
/// `MARC_REPLAY=TASK` only that task, and nothing else: a run to count under callgrind
/// (`valgrind --tool=callgrind`), the per-function split of the target's stages without QEMU.
fn replays(only: Option<&str>) -> bool {
    let mut totals = Box::new([0u32; budget::MAX_CYCLES]);
    let mut ok = true;
    for (task, bundle, frames) in REPLAYS.iter().filter(|(t, _, _)| only.is_none_or(|o| o == *t)) {
        let case = budget::Case { task, bundle, frames, budget: u32::MAX };
        match budget::replay(&case, || 0, &mut totals) {
            Ok(r) => println!(
                "replay {task}: {} episodes, {} cycles, command hash {:016x}",
                r.episodes, r.cycles, r.hash
            ),
            Err(e) => {
                eprintln!("replay {task}: the bundle does not boot: {e}");
                ok = false;
            }
        }
    }
    ok
}

fn main() -> ExitCode {
    if let Ok(task) = std::env::var("MARC_REPLAY") {
        return if replays(Some(&task)) { ExitCode::SUCCESS } else { ExitCode::FAILURE };
    }
    println!(
        "marc-firmware-host-check: {}, f32, golden two-arm bundle ({} B)",
        std::env::consts::ARCH,
        golden::BUNDLE.len()
    );
    println!(
        "size_of: Controller {} B (SafetyFilter<f32> {} B, ArmModel<f32> {} B)",
        size_of::<Controller<'static>>(),
        size_of::<SafetyFilter<f32>>(),
        size_of::<ArmModel<f32>>()
    );
    let (mut controller, left) = match (golden::controller(), golden::left_arm()) {
        (Ok(c), Ok(l)) => (c, l),
        (Err(e), _) => {
            eprintln!("boot failed: {e}");
            return ExitCode::FAILURE;
        }
        (_, Err(e)) => {
            eprintln!("boot failed: {e:?}");
            return ExitCode::FAILURE;
        }
    };
    let hash = golden::run(&mut controller, &left);
    let replayed = replays(None);
    println!("cycles: {}", golden::CYCLES);
    println!("hash: {hash:016x}");
    if hash == golden::EXPECTED_HASH && replayed {
        println!("hash matches the expected {:016x}", golden::EXPECTED_HASH);
        ExitCode::SUCCESS
    } else {
        eprintln!("hash differs from the expected {:016x}", golden::EXPECTED_HASH);
        ExitCode::FAILURE
    }
}
