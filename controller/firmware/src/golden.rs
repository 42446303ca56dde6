//! The golden determinism run the firmware example executes, in plain `no_std` Rust with no
//! dependency on `cortex-m`: the firmware (`src/main.rs`, thumbv7em-none-eabihf) and the host
//! check (`host-check/`, x86_64, includes this file by `#[path]`) run the same code and must
//! print the same hash, the one the host test asserts.
//!
//! The run is `marc_controller::selftest`'s: the committed two-arm bundle (bolt pick-and-place,
//! embedded in flash), `Controller::from_bytes`, then [`CYCLES`] cycles of the scripted sensor
//! stream (a kinematic loop, a NaN frame at cycle 5000 and a repeated sequence number at 7000),
//! every command folded into an FNV-1a 64 hash.

use marc_controller::{Controller, ControllerError, selftest};
use marc_ik::{ArmModel, LEFT_ARM, ModelError};

/// The committed golden bundle (two-arm bolt pick-and-place, 2 × 64-wide arm policies), the same
/// file the host test embeds. 71 KB in `.rodata`; the controller borrows its tensors in place.
pub static BUNDLE: &[u8] = include_bytes!("../../tests/data/golden-bolt-pick-place.bundle");

/// Control cycles of the run (100 s at 100 Hz).
pub const CYCLES: u32 = 10_000;

/// The stream's control period, µs (the bundle's 100 Hz).
pub const PERIOD_US: u64 = 10_000;

/// The hash the run must give: the host's value, asserted by `golden_10k_cycle_hash` in
/// `controller/tests/controller_step.rs` (`GOLDEN_HASHES[0]`, the two-arm bundle). Change it only
/// together with that test.
pub const EXPECTED_HASH: u64 = 0xce5c_3389_3a3b_e301;

/// The left arm model the stream uses to place the first object ahead of the fingertips.
pub fn left_arm() -> Result<ArmModel<f32>, ModelError> {
    ArmModel::<f32>::new(&LEFT_ARM)
}

/// Boot: parse and check the embedded bundle, build the controller.
#[inline(always)]
pub fn controller() -> Result<Controller<'static>, ControllerError> {
    Controller::from_bytes(BUNDLE)
}

/// The golden run from the controller's current state: [`CYCLES`] cycles, the hash of every
/// command.
pub fn run(controller: &mut Controller<'_>, left: &ArmModel<f32>) -> u64 {
    selftest::run(controller, left, CYCLES, PERIOD_US)
}

/// Time per cycle, in the units of the clock given to [`run_timed`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Timing {
    /// The slowest cycle.
    pub max: u32,
    /// All cycles together (the first cycle's start to the last one's end).
    pub total: u64,
}

/// [`run`], timing each cycle with `now`, a counter that wraps at 2³² (differences are taken
/// with `wrapping_sub`). A cycle is the time from one command to the next: `step` plus the
/// stream's bookkeeping and the hash of the previous command. The hash does not depend on the
/// clock.
pub fn run_timed(
    controller: &mut Controller<'_>,
    left: &ArmModel<f32>,
    mut now: impl FnMut() -> u32,
) -> (u64, Timing) {
    let mut t = Timing::default();
    let mut last = now();
    let hash = selftest::run_observed(controller, left, CYCLES, PERIOD_US, |_, _| {
        let at = now();
        let dt = at.wrapping_sub(last);
        last = at;
        t.max = t.max.max(dt);
        t.total += u64::from(dt);
    });
    (hash, t)
}
