//! The Rust side of `golden.c`'s check on any bundle: the golden stream's hash from
//! `marc_controller::selftest::run` (pure Rust, no C ABI), printed as `golden.c` prints its own.
//!
//! Run: `cargo run -p marc-controller-ffi --example selftest_hash -- BUNDLE`; `check.sh` runs
//! the C program on the shipped bundles and compares the two.

use marc_controller::{Controller, ik, selftest};
use marc_controller_ffi::{MARC_SELFTEST_CYCLES, MARC_SELFTEST_PERIOD_US};
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: selftest_hash BUNDLE");
        return ExitCode::from(2);
    };
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let (mut controller, left) = match (Controller::from_bytes(&bytes), ik::ArmModel::new(&ik::LEFT_ARM)) {
        (Ok(c), Ok(l)) => (c, l),
        (Err(e), _) => {
            eprintln!("{path}: {e}");
            return ExitCode::FAILURE;
        }
        (_, Err(e)) => {
            eprintln!("arm model: {e:?}");
            return ExitCode::FAILURE;
        }
    };
    let h = selftest::run(&mut controller, &left, MARC_SELFTEST_CYCLES, MARC_SELFTEST_PERIOD_US);
    println!("hash: {h:016x}");
    ExitCode::SUCCESS
}
