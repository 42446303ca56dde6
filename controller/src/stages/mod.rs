//! The stages of [`crate::Controller::step`] after the frame gate ([`crate::gate`]) and the
//! cycle view ([`crate::cycle`]), in the order the cycle runs them:
//!
//! 1. the task's hooks before the phase machine ([`crate::task::hooks::TaskHooks::before_phases`]);
//! 2. [`phases`]: each arm's phase machine advances, and an arm entering a phase starts its line;
//! 3. [`decide`]: on decision cycles, the policies (observation → normalise → MLP → action);
//! 4. [`propose`]: each arm's proposed joint velocities: the policy's increment spread over the
//!    decision period (with the task's own motion on top) or one step along the IK line;
//! 5. [`protect`]: the safety filter makes the proposal safe (or brakes);
//! 6. [`command`]: the command frame and its status (or the hold command).

pub mod command;
pub mod decide;
pub mod phases;
pub mod propose;
pub mod protect;
