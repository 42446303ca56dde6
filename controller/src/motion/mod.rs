//! Motion primitives that several tasks use, task-independent: the straight IK line and the
//! joint-space move ([`line`](mod@line)), the check that a line can be followed ([`check`]), the grasp
//! line and its start check ([`grasp`]), and the place line with its one-candidate-per-cycle
//! search and its joint-space detour ([`place`]). A task says which it uses, and how, as data
//! ([`crate::task::spec`]).

pub mod check;
pub mod grasp;
pub mod line;
pub mod place;

pub use line::IkLine;

use marc_ik::ArmModel;

/// What the motion primitives need of the controller.
#[derive(Clone, Copy, Debug)]
pub struct MotionLimits<'c> {
    /// The arm models, `[left, right]`.
    pub arms: &'c [ArmModel<f32>; 2],
    /// Speed of the IK phases along their straight lines, m/s (the bundle's phase parameters).
    pub ik_speed_m_s: f32,
    /// Control period, s.
    pub dt: f32,
    /// The safety filter's joint margin, rad: a line the filter would stop short of its goal
    /// at a joint's margin is not followable.
    pub joint_margin_rad: f32,
}
