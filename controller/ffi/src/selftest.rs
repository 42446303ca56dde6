//! The golden self-test stream of [`marc_controller::selftest`] for C: the two parts of it that
//! need the arm's forward kinematics (the first frame, and the box task's handle targets),
//! so that a C program can run the rest of the stream (the kinematic loop, the two bad frames,
//! the FNV-1a 64 hash of every command) itself, through [`crate::marc_controller_step`], and
//! get the hash the Rust test asserts (`examples/golden.c`).
//!
//! The box task's target edits repeat `marc_controller::selftest::run_observed`'s (its helpers
//! are private there); `tests/abi.rs` checks that the stream driven through this module gives
//! the committed golden hashes of both golden bundles and the Rust run's hash of every shipped
//! bundle, so a drift between the two fails a test.

use marc_controller::Controller;
use marc_controller::phase::{Phase, Side};
use marc_controller::selftest::{self as golden, START_Q};
use marc_controller::task::TaskId;
use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, RIGHT_ARM, ToolFrame};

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

/// The box task's per-cycle target edit of the stream's state before cycle `k` (no change in the
/// other tasks), as `marc_controller::selftest::run_observed` does it.
pub fn update_targets(c: &Controller<'_>, k: u32, frame: &mut MarcSensorFrame) -> Result<(), MarcStatus> {
    if c.task() != TaskId::BoxTransport {
        return Ok(());
    }
    let left = ArmModel::new(&LEFT_ARM).map_err(|_| MarcStatus::ArmModel)?;
    if k < 20 {
        frame.targets = handles(&left, k);
    } else if c.phase(Side::Left) == Phase::Approach {
        // Then 5 cm ahead of where the fingertips are, until the grasp begins.
        let [left_q, right_q] = &frame.arm_q;
        let [left_target, right_target] = &mut frame.targets;
        *left_target = tip_ahead(&left, left_q);
        if let Ok(right) = ArmModel::new(&RIGHT_ARM) {
            *right_target = tip_ahead(&right, right_q);
        }
    }
    Ok(())
}

/// The point `d` m ahead of the left fingertips at `START_Q` on the gripper axis (base frame).
fn ahead(left: &ArmModel<f32>, d: f32) -> [f32; 3] {
    let [start, _] = &START_Q;
    let tip = left.forward(start, ToolFrame::Fingertips);
    let palm = left.forward(start, ToolFrame::Palm);
    let axis = (tip.translation.vector - palm.translation.vector).normalize();
    let p = tip.translation.vector + axis * d;
    [p.x, p.y, p.z]
}

/// The box's handles in cycle `k`: 12 cm ahead of each gripper, 1 mm closer per cycle for the
/// first 30 cycles.
fn handles(left: &ArmModel<f32>, k: u32) -> [[f32; 3]; 2] {
    let d = 0.12 - 0.001 * k.min(30) as f32;
    let [x, y, z] = ahead(left, d);
    [[x, y, z], [x, -y, z]]
}

/// 5 cm ahead of `arm`'s fingertips at `q` on its gripper axis.
fn tip_ahead(arm: &ArmModel<f32>, q: &[f32; ARM_DOF]) -> [f32; 3] {
    let tip = arm.forward(q, ToolFrame::Fingertips);
    let palm = arm.forward(q, ToolFrame::Palm);
    let p = tip.translation.vector + (tip.translation.vector - palm.translation.vector).normalize() * 0.05;
    [p.x, p.y, p.z]
}
