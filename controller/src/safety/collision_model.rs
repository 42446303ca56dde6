//! The robot's collision geometry as the safety filter sees it: one capsule per moving arm body
//! (links 1-7 and the gripper, in their link frames) and the static bodies fixed to the base
//! (deck, torso column, mounting plate, the two arm base links), in the robot base frame.
//!
//! Plain `f64` data with `const` copies for the shipped robot, like [`marc_ik::spec`]; the
//! numbers are the URDF's collision shapes (`sim-harness/assets/marc_robot.urdf`), and a test
//! in the harness compares them. The gripper capsule is the filter's own bound: it contains the
//! URDF's gripper body and both fingers at any opening.

/// Moving bodies per arm: links 1..=7 and the gripper.
pub const ARM_BODIES: usize = 8;
/// Index of the gripper among an arm's bodies.
pub const GRIPPER_BODY: usize = 7;
/// Static bodies of the shipped robot.
pub const STATIC_BODIES: usize = 5;
/// Bodies of one arm (indices into [`CollisionModelSpec::arm_bodies`]: links 1-7, then the
/// gripper with its fingers) below this index are the upper arm (links 1-2).
pub const UPPER_ARM_BODIES: usize = 2;
/// Bodies of one arm from this index on are the wrist and hand (links 5-7, the gripper).
pub const FIRST_WRIST_BODY: usize = 4;

/// Whether the safety filter keeps bodies `i` and `j` of one arm apart: the upper arm against
/// the wrist and hand (a wrist folded back against the shoulder, the fingers against links 1-2).
/// Those are the pairs of one arm that the URDF's collision shapes can reach within the joint
/// limits; the harness's judge also counts the other pairs at least three joints apart, which
/// cannot touch within the limits (sampled by `sim-harness/tests/collision_model.rs`) but whose
/// capsule bounds could (link 5 against the gripper's bound, 7.6 cm apart at q = 0): guarding
/// them would block a hand-over wrist that cannot collide.
pub const fn same_arm_pair_guarded(i: usize, j: usize) -> bool {
    let (near, far) = if i < j { (i, j) } else { (j, i) };
    near < UPPER_ARM_BODIES && far >= FIRST_WRIST_BODY && far < ARM_BODIES
}

/// Links 1 and 2 (bodies 0 and 1) of arm `arm` (0 left, 1 right) sit on their own arm's base
/// link and on the plate: jointed neighbours of those static bodies, never checked against
/// them. Every other arm body × static body pair is.
pub const fn is_mount_neighbour(arm: usize, body: usize, owner: StaticOwner) -> bool {
    if body > 1 {
        return false;
    }
    matches!(
        (arm, owner),
        (_, StaticOwner::BothMounts) | (0, StaticOwner::LeftMount) | (1, StaticOwner::RightMount)
    )
}

/// A capsule along the z axis of a link frame: segment from `(0, 0, z0)` to `(0, 0, z1)`, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkCapsuleSpec {
    /// Start of the core segment on the link's z axis, m.
    pub z0: f64,
    /// End of the core segment on the link's z axis, m.
    pub z1: f64,
    /// Radius, m.
    pub radius: f64,
}

/// A static body of the robot, in the robot base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StaticBodySpec {
    /// An axis-aligned box: centre and half extents, m.
    Box {
        /// Centre, m.
        center: [f64; 3],
        /// Half extents along x, y, z, m.
        half_extents: [f64; 3],
    },
    /// A capsule: core segment `a`-`b` and radius, m.
    Capsule {
        /// One end of the core segment, m.
        a: [f64; 3],
        /// The other end, m.
        b: [f64; 3],
        /// Radius, m.
        radius: f64,
    },
}

/// Which arm a static body belongs to, if any: its own arm's links 1 and 2 sit on it (jointed
/// neighbours), so those pairs are never checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StaticOwner {
    /// Shared (deck, torso).
    Shared,
    /// Belongs to the left arm's mount (its base link), or is the plate both arms sit on.
    LeftMount,
    /// Belongs to the right arm's mount.
    RightMount,
    /// The plate under both arm bases: links 1 and 2 of either arm are its neighbours.
    BothMounts,
}

/// The whole collision description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionModelSpec {
    /// Per arm body (links 1..=7, gripper in link 7's frame): the capsule.
    pub arm_bodies: [LinkCapsuleSpec; ARM_BODIES],
    /// Static bodies in the robot base frame, and whose neighbours they are.
    pub static_bodies: [(StaticBodySpec, StaticOwner); STATIC_BODIES],
}

/// The shipped robot: the capsules of `marc_robot.urdf` (links 1-7), the gripper bound, and the
/// deck, torso column, mounting plate and arm base links.
pub const SHIPPED_COLLISION_MODEL: CollisionModelSpec = CollisionModelSpec {
    arm_bodies: [
        LinkCapsuleSpec { z0: 0.0, z1: 0.2025, radius: 0.09 },
        LinkCapsuleSpec { z0: 0.0, z1: 0.2045, radius: 0.09 },
        LinkCapsuleSpec { z0: 0.0, z1: 0.2155, radius: 0.08 },
        LinkCapsuleSpec { z0: 0.0, z1: 0.1845, radius: 0.08 },
        LinkCapsuleSpec { z0: 0.0, z1: 0.12, radius: 0.07 },
        LinkCapsuleSpec { z0: 0.0, z1: 0.04, radius: 0.07 },
        LinkCapsuleSpec { z0: 0.0, z1: 0.045, radius: 0.05 },
        // Gripper: flange at link-7 z 0.045; body 0.07 x 0.13 x 0.06 m beyond it, fingers to
        // 0.17 m beyond it and up to 0.053 m off-axis. Core from the flange to 0.135 m beyond
        // it, radius 0.075 m (covers the body's corners, 0.074 m off-axis, and the fingertips).
        LinkCapsuleSpec { z0: 0.045, z1: 0.18, radius: 0.075 },
    ],
    static_bodies: [
        // Base deck (top at 0.40 m).
        (
            StaticBodySpec::Box { center: [0.0, 0.0, 0.355], half_extents: [0.45, 0.30, 0.045] },
            StaticOwner::Shared,
        ),
        // Torso column.
        (
            StaticBodySpec::Box { center: [0.25, 0.0, 0.525], half_extents: [0.10, 0.15, 0.125] },
            StaticOwner::Shared,
        ),
        // Mounting plate (top at 0.70 m, under both arm bases).
        (
            StaticBodySpec::Box { center: [0.25, 0.0, 0.675], half_extents: [0.15, 0.35, 0.025] },
            StaticOwner::BothMounts,
        ),
        // Arm base links (link 0).
        (
            StaticBodySpec::Capsule { a: [0.25, 0.22, 0.79], b: [0.25, 0.22, 0.8575], radius: 0.09 },
            StaticOwner::LeftMount,
        ),
        (
            StaticBodySpec::Capsule { a: [0.25, -0.22, 0.79], b: [0.25, -0.22, 0.8575], radius: 0.09 },
            StaticOwner::RightMount,
        ),
    ],
};
