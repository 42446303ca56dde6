//! Shared helpers for the ik integration tests: a seeded RNG and pose comparisons.
#![allow(dead_code)]

use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, Pose, RIGHT_ARM, Real, pose};

#[path = "../../../tests/support/seeded_rng.rs"]
mod seeded_rng;
#[allow(unused_imports)] // not every test crate that includes this module draws numbers
pub use seeded_rng::Rng;

pub fn left<T: Real>() -> ArmModel<T> {
    ArmModel::new(&LEFT_ARM).expect("shipped left arm is SRS")
}

pub fn right<T: Real>() -> ArmModel<T> {
    ArmModel::new(&RIGHT_ARM).expect("shipped right arm is SRS")
}

/// (position error m, rotation error rad) between two poses.
pub fn pose_error<T: Real>(a: &Pose<T>, b: &Pose<T>) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm().to_f64();
    let dr = pose::rotation_distance(a.rotation.matrix(), b.rotation.matrix()).to_f64();
    (dp, dr)
}

pub fn max_joint_diff<T: Real>(a: &[T; ARM_DOF], b: &[T; ARM_DOF]) -> f64 {
    a.iter().zip(b.iter()).map(|(&x, &y)| (x - y).abs().to_f64()).fold(0.0, f64::max)
}
