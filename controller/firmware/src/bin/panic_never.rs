//! The link-time proof that no panic is reachable: the same boot and golden run as the main
//! image, with no printing, and a panic handler that calls a function which exists nowhere.
//! The linker keeps only what `main` can reach, so this binary links if and only if no path
//! from boot or `Controller::step` can panic (no bounds check, unwrap, overflow check or
//! formatting panic survived optimisation). CI builds it; under QEMU it exits 0 on the host's
//! golden hash.
#![no_std]
#![no_main]
#![deny(unsafe_code)]

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;

#[path = "../golden.rs"]
#[allow(dead_code)] // the timed run is the main image's
mod golden;

#[entry]
fn main() -> ! {
    let ok = match (golden::left_arm(), golden::controller()) {
        (Ok(left), Ok(mut controller)) => golden::run(&mut controller, &left) == golden::EXPECTED_HASH,
        _ => false,
    };
    debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    loop {
        cortex_m::asm::nop();
    }
}

// Declared, never defined: a reachable call fails the link with this name in the error.
#[allow(unsafe_code)]
unsafe extern "C" {
    fn marc_controller_must_not_panic() -> !;
}

#[panic_handler]
#[allow(unsafe_code)]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // SAFETY: never executed: the binary only links when this call is unreachable and has been
    // removed, so no undefined function is ever called.
    unsafe { marc_controller_must_not_panic() }
}
