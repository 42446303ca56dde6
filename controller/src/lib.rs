//! # marc-controller: the control cycle robot firmware links
//!
//! `#![no_std]`, no allocation, no clock, no global state: [`Controller::step`] is the control
//! cycle of `../shared/DESIGN.md`, one bounded, deterministic cycle per sensor frame.
//!
//! - [`base`]: the wheeled base: wheel command ⇄ base twist for the safety filter;
//! - [`bundle`]: the policy bundle (format, checks with located errors, writer);
//! - [`frames`]: the sensor and command frames, fault bits, wire sizes;
//! - [`controller`]: [`Controller`]: validation → observations → policies or IK → safety
//!   filter → command;
//! - [`task`]: the four tasks, their agents, the observation layout and the hand-over
//!   predicates (shared with the training harness);
//! - [`phase`]: the per-arm phase machine (policy ⇄ analytic IK);
//! - [`policy`]: fixed-size MLPs over in-place weights, normalisation, action decoding;
//! - [`safety`]: the QP safety filter: proximity geometry, the collision model, the
//!   Goldfarb-Idnani solver and [`safety::SafetyFilter`];
//! - [`selftest`]: the scripted stream behind the golden determinism hash (host and firmware);
//! - [`RobotArms`]: the shipped arms, built from the `const` specs of [`marc_ik`].
#![no_std]
#![deny(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)
)]
#![warn(missing_docs)]

pub mod base;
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
