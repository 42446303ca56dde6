//! The golden self-test stream of [`marc_controller::selftest`] for C: the two parts of it that
//! need the arm's forward kinematics (the first frame, and the box task's handle targets),
//! so that a C program can run the rest of the stream (the kinematic loop, the two bad frames,
//! the FNV-1a 64 hash of every command) itself, through [`crate::marc_controller_step`], and
//! get the hash the Rust test asserts (`examples/golden.c`).
//!
//! `tests/abi.rs` checks that the stream driven through this module gives the committed golden
//! hashes of both golden bundles and the Rust run's hash of every shipped bundle.

use marc_controller::Controller;
use marc_controller::selftest as golden;
use marc_ik::{ArmModel, LEFT_ARM, RIGHT_ARM};

use crate::status::MarcStatus;
use crate::types::MarcSensorFrame;

/// Cycles of the golden run (100 s at 100 Hz).
pub const MARC_SELFTEST_CYCLES: u32 = 10_000;
/// The golden run's control period, µs: each frame's timestamp is this much after the last.
pub const MARC_SELFTEST_PERIOD_US: u64 = 10_000;
/// The cycle whose frame carries a NaN joint angle (right arm, joint 4: `arm_q[1][3]`).
pub const MARC_SELFTEST_NAN_CYCLE: u32 = 5000;
/// The cycle whose frame repeats the previous sequence number (`sequence - 1`, saturating).
pub const MARC_SELFTEST_REPEAT_CYCLE: u32 = 7000;

const _: () = {
    assert!(MARC_SELFTEST_NAN_CYCLE == golden::NAN_CYCLE);
    assert!(MARC_SELFTEST_REPEAT_CYCLE == golden::REPEAT_CYCLE);
};

/// The stream's first frame for the controller's task.
pub fn first_frame(c: &Controller<'_>) -> Result<marc_controller::SensorFrame, MarcStatus> {
    let left = ArmModel::new(&LEFT_ARM).map_err(|_| MarcStatus::ArmModel)?;
    Ok(golden::first_frame(c.task(), &left))
}

/// The stream's per-cycle target edit before cycle `k` (the box task's handles; no change in
/// the other tasks): [`marc_controller::selftest::update_targets`].
pub fn update_targets(c: &Controller<'_>, k: u32, frame: &mut MarcSensorFrame) -> Result<(), MarcStatus> {
    let left = ArmModel::new(&LEFT_ARM).map_err(|_| MarcStatus::ArmModel)?;
    let right = ArmModel::new(&RIGHT_ARM).ok();
    golden::update_targets(c, k, &frame.arm_q, &mut frame.targets, &left, right.as_ref());
    Ok(())
}
