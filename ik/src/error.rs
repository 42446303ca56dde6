//! Error types: why a model was refused, why a pose has no solution.

use core::fmt;

/// Why an [`ArmSpec`](crate::ArmSpec) was refused by [`ArmModel::new`](crate::ArmModel::new).
///
/// Joint numbers are 1-based, as on the robot's data sheet (joint 1 at the base, 7 at the wrist).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ModelError {
    /// A number in the spec is NaN or infinite.
    NonFinite {
        /// Joint number (1..=7), or 0 for the mount / flange / gripper frames.
        joint: u8,
    },
    /// A joint axis has (near) zero length.
    ZeroAxis {
        /// Joint number (1..=7).
        joint: u8,
    },
    /// `lower >= upper`, a limit outside [-π, π] or a non-positive speed limit.
    BadLimits {
        /// Joint number (1..=7).
        joint: u8,
    },
    /// At the zero configuration the axis is not parallel to the arm line (joints 1, 3, 5, 7) or
    /// not perpendicular to it (joints 2, 4, 6), so the closed-form solution does not apply.
    AxisNotSrs {
        /// Joint number (1..=7).
        joint: u8,
    },
    /// The shoulder axes (1, 2, 3) do not meet in one point (within 1e-9 m).
    ShoulderNotSpherical,
    /// The wrist axes (5, 6, 7) do not meet in one point (within 1e-9 m).
    WristNotSpherical,
    /// The elbow axis (4) does not cross the shoulder-wrist line, or the arm is not straight at
    /// the zero configuration (the wrist centre is off the joint-1 axis).
    ElbowNotOnArmLine,
    /// A link length (d_se or d_ew) is zero, or d_se = d_ew (the folded arm would reach the
    /// shoulder centre, where the arm angle is undefined).
    DegenerateLinks,
    /// The closed-form model and the joint chain disagree on a check configuration (a bug guard).
    SelfCheckFailed,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonFinite { joint: 0 } => write!(f, "a mount, flange or gripper frame is not finite"),
            Self::NonFinite { joint } => write!(f, "joint {joint}: a number is NaN or infinite"),
            Self::ZeroAxis { joint } => write!(f, "joint {joint}: the axis has zero length"),
            Self::BadLimits { joint } => {
                write!(f, "joint {joint}: limits must satisfy -pi <= lower < upper <= pi and velocity > 0")
            }
            Self::AxisNotSrs { joint } => write!(
                f,
                "joint {joint}: axis is not {} to the arm line at the zero configuration (SRS arm required)",
                if joint % 2 == 1 { "parallel" } else { "perpendicular" }
            ),
            Self::ShoulderNotSpherical => {
                write!(f, "the axes of joints 1, 2, 3 do not meet in one point (tolerance 1e-9 m)")
            }
            Self::WristNotSpherical => {
                write!(f, "the axes of joints 5, 6, 7 do not meet in one point (tolerance 1e-9 m)")
            }
            Self::ElbowNotOnArmLine => write!(
                f,
                "joint 4: the elbow axis does not cross the straight shoulder-wrist line at the zero configuration"
            ),
            Self::DegenerateLinks => {
                write!(f, "shoulder-elbow and elbow-wrist lengths must be positive and different")
            }
            Self::SelfCheckFailed => {
                write!(f, "closed-form model disagrees with the joint chain (internal check)")
            }
        }
    }
}

impl core::error::Error for ModelError {}

/// Why inverse kinematics gave no configuration.
///
/// There is no "singular" error: at the singular poses (θ2 = 0 or θ6 = 0, where only θ1 + θ3 or
/// θ5 + θ7 is defined; the stretched elbow; the wrist centre on the joint-1 axis, where the arm
/// angle's reference plane is undefined) the solver returns correct configurations under a stated
/// convention (see [`crate::srs`]). A Cartesian line that crosses a singularity and makes a joint
/// jump is refused as [`PathError::Discontinuous`](crate::PathError::Discontinuous).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum IkError {
    /// The target, the current configuration or the arm angle contains NaN or infinity, or
    /// finite numbers so large that the computation overflows (a target "rotation" with huge
    /// entries).
    NonFiniteInput,
    /// The wrist centre is farther from the shoulder than the stretched arm reaches, or closer
    /// than the folded arm.
    Unreachable,
    /// Solutions exist, but none within the joint limits (for this branch, arm angle or for all).
    OutsideJointLimits,
}

impl fmt::Display for IkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFiniteInput => "input contains NaN or infinity",
            Self::Unreachable => "target is out of the arm's reach",
            Self::OutsideJointLimits => "no solution within the joint limits",
        })
    }
}

impl core::error::Error for IkError {}
