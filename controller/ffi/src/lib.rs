//! # marc-controller-ffi: the control cycle for firmware written in C
//!
//! A C ABI over [`marc_controller`]: the caller owns every byte (the controller lives in storage
//! it provides, the bundle stays where it is, in flash, and is borrowed), every pointer is
//! checked for null and alignment, and every failure is a [`MarcStatus`] code with a static
//! message ([`marc_status_message`]). No heap, no clock, no global state. The header
//! `include/marc_controller.h` is generated from this crate by cbindgen (`cbindgen.toml`) and
//! committed; `check.sh` fails when it is stale.
//!
//! - [`types`]: `#[repr(C)]` mirrors of the sensor frame, the command frame and the cycle
//!   status, the fault bits and the sizes of their arrays;
//! - [`status`]: the error codes and their messages;
//! - [`api`]: the `extern "C"` functions: storage size and alignment, init, step, reset, the
//!   task, the fault names;
//! - [`selftest`]: the golden stream's frame generator, so a C program reproduces the golden
//!   10k-cycle hash through the public step API (`examples/golden.c`).
//!
//! ## Unsafe code
//!
//! The workspace denies `unsafe_code`; this crate is where the C boundary is, so [`api`] (and
//! only it) allows it: dereferencing the caller's raw pointers, borrowing the bundle from a
//! pointer and a length, and writing the controller into caller storage. Every block has a
//! `// SAFETY:` comment (`clippy::undocumented_unsafe_blocks` is denied) and every function
//! states its contract under `# Safety`.
//!
//! ## Panics
//!
//! None reach the caller: a panic cannot unwind out of an `extern "C"` function (Rust aborts),
//! and on bare metal the `panic-never` feature proves at link time that no panic is reachable
//! from any entry point at all (`check.sh`). On hosted targets `std` is linked only to provide
//! the panic runtime a static library needs; the code here uses `core` alone.
#![no_std]
#![deny(unsafe_code)]
#![deny(clippy::undocumented_unsafe_blocks)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)
)]
#![warn(missing_docs)]

// A static library is a final artifact: it needs a panic runtime. On hosted targets std's is
// the one (and the only one that agrees with the host tests, which link std too); on bare
// metal the handler below is it.
#[cfg(not(target_os = "none"))]
extern crate std;

pub mod api;
pub mod selftest;
pub mod status;
pub mod types;

pub use api::*;
pub use selftest::*;
pub use status::MarcStatus;
pub use types::*;

#[cfg(all(target_os = "none", not(feature = "panic-never")))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // Unreachable from the entry points (the panic-never link proves it); should it ever run,
    // stopping here lets a watchdog reset the part.
    loop {
        core::hint::spin_loop();
    }
}

#[cfg(all(target_os = "none", feature = "panic-never"))]
#[allow(unsafe_code)]
mod panic_never {
    // Declared, never defined: a reachable panic fails the link with this name in the error.
    unsafe extern "C" {
        fn marc_ffi_must_not_panic() -> !;
    }

    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        // SAFETY: never executed: an image links only when this call is unreachable and its
        // section was discarded (--gc-sections), so the undefined function is never called.
        unsafe { marc_ffi_must_not_panic() }
    }
}
