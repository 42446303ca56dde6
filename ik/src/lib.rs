//! # marc-ik: kinematics of the MARC robot's 7-DOF arms
//!
//! `#![no_std]`, no allocation, no panics on any input, transcendental functions from `libm` only
//! (see [`real`]), generic over `f32` (firmware) and `f64` (reference).
//!
//! - [`spec`]: plain-data arm descriptions and the shipped robot's two arms (`const`).
//! - [`model`]: [`ArmModel`], built and checked from a spec: forward kinematics through the URDF
//!   chain, every link frame, geometric Jacobians at any point on any link.
//! - [`srs`]: closed-form inverse kinematics of the spherical-revolute-spherical arm with the arm
//!   angle ψ (Shimizu et al. 2008): all eight branches, the feasible ψ intervals under the joint
//!   limits in closed form, [`ArmModel::solve_nearest`] and [`ArmModel::arm_angle`].
//! - [`path`]: the straight-line Cartesian approach of the last 10 cm, solved into joint
//!   waypoints on one branch, continuous in ψ.
//! - [`pose`]: rotation helpers on [`Pose`] (rotation matrix + translation).
//!
//! Units: metres, radians, seconds, everywhere.
#![no_std]
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod error;
pub mod model;
pub mod path;
pub mod pose;
pub mod real;
pub mod spec;
pub mod srs;

pub use error::{IkError, ModelError};
pub use model::{ArmModel, Link, LinkFrames, SrsDimensions, ToolFrame};
pub use path::{PathError, cartesian_line};
pub use pose::Pose;
pub use real::Real;
pub use spec::{ARM_DOF, ArmSpec, FrameSpec, JointSpec, LEFT_ARM, RIGHT_ARM};
pub use srs::{Branch, PsiIntervals, Solution, SwivelSolver};
