//! The QP safety filter: the joint motion closest to the proposal that keeps joint limits, speed
//! and acceleration limits and collision margins.
//!
//! - [`geometry`]: proximity of capsules, spheres, boxes and half-spaces (signed distance,
//!   witness points, normal).
//! - [`qp`]: a dense dual active-set QP solver (Goldfarb-Idnani) in a fixed-size workspace.
//! - [`collision_model`]: the robot's capsules and static bodies (`const` for the shipped robot).
//! - [`contacts`]: which robot parts may touch this cycle, as data.
//! - [`filter`]: [`SafetyFilter`]: assembles and solves the cycle's QP, or brakes.

pub mod collision_model;
pub mod contacts;
pub mod filter;
pub mod geometry;
pub mod qp;

pub use collision_model::{CollisionModelSpec, SHIPPED_COLLISION_MODEL};
pub use contacts::{AllowedContact, Part};
pub use filter::{
    ConfigError, FilterConfig, FilterInput, FilterOutcome, FilterOutput, FilterReport, MAX_OBSTACLES,
    MAX_PAIRS, MAX_VARS, Obstacle, SafetyFilter,
};
