//! The subcommands. Each returns `Err(message)` for the user; `main` prints it and exits 1.

pub mod eval;
pub mod export;
pub mod hil;
pub mod kinematics;
pub mod policy;
pub mod robot;
pub mod seeds;
pub mod sim;
pub mod trace;
pub mod train;
