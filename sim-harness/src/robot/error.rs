//! [`RobotError`]: why a URDF was refused, naming the joint or link at fault.

use std::fmt;
use std::path::PathBuf;

use marc_ik::ModelError;

use super::parts::ArmSide;
use super::types::{GeometryKind, JointKind, JointLimits};

/// Which kind of URDF element a name belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ElementKind {
    /// A `<link>`.
    Link,
    /// A `<joint>`.
    Joint,
}

impl fmt::Display for ElementKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Link => "link",
            Self::Joint => "joint",
        })
    }
}

/// Which end of a joint a [`RobotError::NotAChain`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JointEnd {
    /// The joint's `<parent link>`.
    Parent,
    /// The joint's `<child link>`.
    Child,
}

impl fmt::Display for JointEnd {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Parent => "parent",
            Self::Child => "child",
        })
    }
}

/// What is wrong with a joint's `<limit>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LimitProblem {
    /// A limit is NaN or infinite.
    NonFinite,
    /// `lower >= upper` (also what a missing `<limit>` reads as: both 0).
    LowerNotBelowUpper,
    /// A revolute arm joint's range leaves [-π, π] (the closed-form IK assumes it does not).
    BeyondHalfTurn,
    /// `velocity <= 0` (a missing `<limit>` reads as 0).
    NonPositiveVelocity,
    /// `effort <= 0`.
    NonPositiveEffort,
}

impl fmt::Display for LimitProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "a limit is NaN or infinite",
            Self::LowerNotBelowUpper => "lower must be below upper",
            Self::BeyondHalfTurn => "the range must lie within [-pi, pi] rad",
            Self::NonPositiveVelocity => "velocity must be positive",
            Self::NonPositiveEffort => "effort must be positive",
        })
    }
}

/// What is wrong with a link's `<inertial>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum InertiaProblem {
    /// The mass, the inertia or the origin is NaN or infinite.
    NonFinite,
    /// The mass is zero or negative although an inertia is given.
    NonPositiveMass,
    /// The inertia tensor is not positive definite.
    NotPositiveDefinite,
    /// The principal moments violate the triangle inequality (no physical body has them).
    TriangleInequality,
}

impl fmt::Display for InertiaProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "a number is NaN or infinite",
            Self::NonPositiveMass => "the mass must be positive",
            Self::NotPositiveDefinite => "the inertia tensor is not positive definite",
            Self::TriangleInequality => {
                "the principal moments violate the triangle inequality (I1 + I2 >= I3)"
            }
        })
    }
}

/// Why [`RobotDescription`](super::RobotDescription) refused a URDF. Every variant names the
/// element at fault; the `Display` text says what is wrong and where.
#[derive(Debug)]
#[non_exhaustive]
pub enum RobotError {
    /// The file could not be read.
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not a URDF that urdf-rs can parse (XML syntax, a missing attribute, an
    /// unknown joint type, a malformed number).
    Parse {
        /// The file, `None` when parsed from a string.
        path: Option<PathBuf>,
        /// urdf-rs's description of the problem.
        message: String,
    },
    /// Two links or two joints share a name.
    DuplicateName {
        /// Link or joint.
        kind: ElementKind,
        /// The repeated name.
        name: String,
    },
    /// A link that a joint refers to, or that the robot needs, does not exist.
    MissingLink {
        /// The missing link.
        name: String,
        /// The joint that names it as parent or child, `None` when the robot itself needs it.
        referenced_by: Option<String>,
    },
    /// A joint the robot needs (an arm, wheel or finger joint) does not exist.
    MissingJoint {
        /// The missing joint.
        name: String,
    },
    /// A link is the child of two joints.
    MultipleParents {
        /// The link.
        link: String,
        /// Two of the joints that name it as child.
        joints: [String; 2],
    },
    /// Every link is some joint's child: there is no root.
    NoRoot,
    /// More than one link is no joint's child (the tree falls apart).
    MultipleRoots {
        /// The parentless links, in document order.
        links: Vec<String>,
    },
    /// A link does not descend from the root: its ancestors form a cycle of joints.
    Cycle {
        /// A link on or below the cycle.
        link: String,
    },
    /// A joint has the wrong `type`.
    WrongJointType {
        /// The joint.
        joint: String,
        /// The type the robot needs there.
        expected: JointKind,
        /// The type the URDF gives.
        found: JointKind,
    },
    /// A joint's `<limit>` is unusable.
    BadLimits {
        /// The joint.
        joint: String,
        /// What is wrong.
        problem: LimitProblem,
        /// The limits as read (lower/upper in rad or m, effort in N·m or N, velocity in rad/s or
        /// m/s).
        limits: JointLimits,
    },
    /// A joint is not where the kinematic chain needs it: its parent or child link is not the one
    /// the chain continues with (or, for a named frame, the frame does not hang below the link it
    /// must be fixed to).
    NotAChain {
        /// The joint.
        joint: String,
        /// Which of its links is wrong.
        end: JointEnd,
        /// The link the URDF gives.
        found: String,
        /// The link the chain needs.
        expected: String,
    },
    /// A link that must hang below another is the root.
    NotBelow {
        /// The link.
        link: String,
        /// The link it must descend from.
        ancestor: String,
    },
    /// The arm is not a spherical-revolute-spherical arm (or its numbers are unusable), as
    /// [`marc_ik::ArmModel::new`] found.
    NotSrs {
        /// Which arm.
        side: ArmSide,
        /// The URDF joint the cause points at, `None` when it concerns a group (shoulder, wrist)
        /// or the whole arm; the message then names the group's joints.
        joint: Option<String>,
        /// What the IK model found.
        cause: ModelError,
    },
    /// A link's inertial is not physical.
    BadInertia {
        /// The link.
        link: String,
        /// What is wrong.
        problem: InertiaProblem,
    },
    /// A collision shape is a mesh (the harness supports primitives only).
    UnsupportedGeometry {
        /// The link.
        link: String,
    },
    /// A collision shape has a zero, negative or non-finite size, or a non-finite origin.
    BadGeometry {
        /// The link.
        link: String,
    },
    /// A link lacks a collision shape the robot needs (the wheels' cylinders give their radius).
    MissingShape {
        /// The link.
        link: String,
        /// The kind of shape needed.
        expected: GeometryKind,
    },
    /// A joint's origin or axis is NaN or infinite, or its axis has zero length.
    BadJointFrame {
        /// The joint.
        joint: String,
    },
}

impl RobotError {
    /// The arm joints a shoulder / wrist / whole-arm model error is about.
    fn group_of(side: ArmSide, cause: &ModelError) -> String {
        let p = side.prefix();
        let list = |ks: &[u8]| ks.iter().map(|k| format!("{p}_joint_{k}")).collect::<Vec<_>>().join(", ");
        match cause {
            ModelError::ShoulderNotSpherical => format!("shoulder: {}", list(&[1, 2, 3])),
            ModelError::WristNotSpherical => format!("wrist: {}", list(&[5, 6, 7])),
            ModelError::DegenerateLinks => {
                format!("link lengths between {}", list(&[2, 4, 6]))
            }
            ModelError::NonFinite { .. } => {
                format!("mount of {p}_link_0, {p}_flange_joint, palm or fingertip frame")
            }
            _ => format!("joints {p}_joint_1 .. {p}_joint_7"),
        }
    }
}

impl fmt::Display for RobotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Read { path, source } => {
                write!(f, "cannot read URDF `{}`: {source}", path.display())
            }
            Self::Parse { path: Some(path), message } => {
                write!(f, "cannot parse URDF `{}`: {message}", path.display())
            }
            Self::Parse { path: None, message } => write!(f, "cannot parse URDF text: {message}"),
            Self::DuplicateName { kind, name } => {
                write!(f, "two {kind}s are named `{name}`: names must be unique")
            }
            Self::MissingLink { name, referenced_by: Some(joint) } => {
                write!(f, "joint `{joint}` refers to link `{name}`, which does not exist")
            }
            Self::MissingLink { name, referenced_by: None } => {
                write!(f, "the robot needs link `{name}`, which does not exist")
            }
            Self::MissingJoint { name } => {
                write!(f, "the robot needs joint `{name}`, which does not exist")
            }
            Self::MultipleParents { link, joints: [a, b] } => {
                write!(f, "link `{link}` is the child of both `{a}` and `{b}`: a link has one parent joint")
            }
            Self::NoRoot => f.write_str("every link is a joint's child: the URDF has no root link"),
            Self::MultipleRoots { links } => write!(
                f,
                "the URDF has {} root links ({}): every link but one must be a joint's child",
                links.len(),
                links.iter().map(|l| format!("`{l}`")).collect::<Vec<_>>().join(", ")
            ),
            Self::Cycle { link } => {
                write!(f, "link `{link}` does not descend from the root: its parent joints form a cycle")
            }
            Self::WrongJointType { joint, expected, found } => {
                write!(f, "joint `{joint}` must be {expected}, but the URDF makes it {found}")
            }
            Self::BadLimits { joint, problem, limits } => {
                write!(
                    f,
                    "joint `{joint}`: bad <limit>: {problem} (lower {}, upper {}, effort {}, velocity {})",
                    limits.lower, limits.upper, limits.effort, limits.velocity
                )?;
                let JointLimits { lower, upper, effort, velocity } = *limits;
                if [lower, upper, effort, velocity].iter().all(|&x| x == 0.0) {
                    f.write_str("; is the <limit> element missing?")?;
                }
                Ok(())
            }
            Self::NotAChain { joint, end, found, expected } => write!(
                f,
                "joint `{joint}` is not in its place on the chain: its {end} link is `{found}`, \
                 the chain needs `{expected}`"
            ),
            Self::NotBelow { link, ancestor } => {
                write!(f, "link `{link}` must hang below `{ancestor}`, but it is the root of the tree")
            }
            Self::NotSrs { side, joint: Some(joint), cause } => {
                write!(f, "{side} arm is not an SRS arm at joint `{joint}`: {cause}")
            }
            Self::NotSrs { side, joint: None, cause } => {
                write!(f, "{side} arm is not an SRS arm ({}): {cause}", Self::group_of(*side, cause))
            }
            Self::BadInertia { link, problem } => {
                write!(f, "link `{link}`: bad <inertial>: {problem}")
            }
            Self::UnsupportedGeometry { link } => write!(
                f,
                "link `{link}`: collision meshes are not supported, use box, cylinder, capsule or sphere"
            ),
            Self::BadGeometry { link } => {
                write!(f, "link `{link}`: a collision shape has a non-positive or non-finite size or origin")
            }
            Self::MissingShape { link, expected } => {
                write!(f, "link `{link}` needs a {expected} collision shape")
            }
            Self::BadJointFrame { joint } => {
                write!(f, "joint `{joint}`: origin or axis is not finite, or the axis has zero length")
            }
        }
    }
}

impl std::error::Error for RobotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Read { source, .. } => Some(source),
            Self::NotSrs { cause, .. } => Some(cause),
            _ => None,
        }
    }
}
