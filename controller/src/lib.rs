//! # marc-controller: the control cycle robot firmware links
//!
//! `#![no_std]`, no allocation, no clock, no global state: [`Controller::step`] is the control
//! cycle of `../shared/DESIGN.md`, one bounded, deterministic cycle per sensor frame.
//!
//! The cycle, in the order it runs:
//! - [`controller`]: [`Controller`] and its `step`, the pipeline of the stages below;
//! - [`gate`]: the frame gate: a [`SensorFrame`] in, a checked frame or the fault bits out;
//! - [`cycle`]: the cycle view: forward kinematics once, each arm's grasp point and target;
//! - [`task`]: the four tasks, one module each (their spec as data, their state and scripted
//!   stages behind one dispatch), the observation layout and the hand-over predicates
//!   (shared with the training harness);
//! - [`phase`]: the per-arm phase machine (policy ⇄ analytic IK) and each arm's state;
//! - [`stages`]: phase advance, policy decisions, proposals, the safety stage, the command;
//! - [`motion`]: task-independent motion primitives: IK lines, joint-space moves, line checks,
//!   grasp and place lines.
//!
//! What the cycle is built on:
//! - [`clock`]: stage accounting of a cycle with the caller's clock ([`Controller::step_clocked`]);
//! - [`frames`]: the sensor and command frames, fault bits, wire sizes;
//! - [`wire`]: those frames on a byte stream (hardware in the loop): header, CRC-32, COBS
//!   framing, a byte-at-a-time decoder that resynchronises and counts its drops;
//! - [`bundle`]: the policy bundle (format, checks with located errors, writer);
//! - [`policy`]: fixed-size MLPs over in-place weights, normalisation, action decoding;
//! - [`safety`]: the QP safety filter: proximity geometry, the collision model, the
//!   Goldfarb-Idnani solver and [`safety::SafetyFilter`];
//! - [`base`]: the wheeled base: wheel command ⇄ base twist for the safety filter;
//! - [`replay`]: a compact recording of sensor frames (harness episodes replayed on the target);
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
pub mod clock;
pub mod controller;
pub mod cycle;
pub mod frames;
pub mod gate;
pub mod motion;
pub mod phase;
pub mod policy;
pub mod replay;
pub mod safety;
pub mod selftest;
pub mod stages;
pub mod task;
pub mod wire;

pub use controller::{Controller, ControllerError};
pub use frames::{CommandFrame, CycleStatus, Faults, SensorFrame};
pub use marc_ik as ik;
pub use stages::decide::ExternalActions;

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
