//! # marc-sim: the std side of MARC
//!
//! The simulation harness: the robot from its URDF, construction scenes, tasks, training,
//! evaluation and the hardware-in-the-loop runner. Everything the controller also needs
//! (kinematics, observation layouts, formats) lives in the no_std crates; this crate calls them.
//!
//! - [`robot`]: the shipped robot (`assets/marc_robot.urdf`) parsed with urdf-rs and checked: the
//!   link/joint tree, mass properties, primitive collision shapes, the two 7-DOF arms as
//!   [`marc_ik::ArmSpec`] with their checked [`marc_ik::ArmModel`]s, the grippers and the four
//!   steerable wheel modules.
//!
//! Units: metres, radians, kilograms, seconds, everywhere.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod campaign;
pub mod env;
mod error;
pub mod eval;
pub mod expert;
pub mod hil;
pub mod outcome;
pub mod physics;
pub mod picture;
pub mod render;
pub mod rng;
pub mod robot;
pub mod scene;
pub mod seeds;
pub mod train;
pub mod vec_env;
pub mod world;

pub use error::Error;
pub use robot::{RobotDescription, RobotError};
