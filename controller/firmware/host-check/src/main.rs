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

use marc_controller::Controller;
use marc_controller::safety::SafetyFilter;
use marc_ik::ArmModel;
use std::process::ExitCode;

fn main() -> ExitCode {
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
    println!("cycles: {}", golden::CYCLES);
    println!("hash: {hash:016x}");
    if hash == golden::EXPECTED_HASH {
        println!("hash matches the expected {:016x}", golden::EXPECTED_HASH);
        ExitCode::SUCCESS
    } else {
        eprintln!("hash differs from the expected {:016x}", golden::EXPECTED_HASH);
        ExitCode::FAILURE
    }
}
