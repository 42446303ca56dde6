//! # marc-controller: the control cycle robot firmware links
//!
//! `#![no_std]`, no allocation, no clock, no global state: the control cycle of
//! `../shared/DESIGN.md`. Present today:
//!
//! - [`safety`]: the QP safety filter (step 5 of the cycle): proximity geometry, the robot's
//!   collision model, a Goldfarb-Idnani QP solver and [`safety::SafetyFilter`];
//! - [`RobotArms`]: the shipped arms, built from the `const` specs of [`marc_ik`].
//!
//! Still to come (see the open issues): bundle loading, observation builders, fixed-size
//! policies, the phase machine and `Controller::step`.
#![no_std]
#![deny(unsafe_code)]
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing))]
#![warn(missing_docs)]

pub mod bundle;
pub mod controller;
pub mod frames;
pub mod phase;
pub mod policy;
pub mod safety;
pub mod selftest;
pub mod task;

pub use controller::{Controller, ControllerError};
pub use frames::{CommandFrame, CycleStatus, Faults, SensorFrame};
pub use marc_ik as ik;

use marc_ik::{ArmModel, ModelError, Real};

/// The two arms of the shipped robot, built from the firmware's `const` specs.
#[derive(Clone, Debug)]
pub struct RobotArms<T: Real> {
    /// Left arm (+y side).
    pub left: ArmModel<T>,
    /// Right arm (-y side).
    pub right: ArmModel<T>,
}

impl<T: Real> RobotArms<T> {
    /// Builds and checks both arm models of the shipped robot.
    pub fn shipped() -> Result<Self, ModelError> {
        Ok(Self { left: ArmModel::new(&marc_ik::LEFT_ARM)?, right: ArmModel::new(&marc_ik::RIGHT_ARM)? })
    }
}
