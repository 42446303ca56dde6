//! Contact exemptions as data: the pairs of robot parts that may touch this cycle (every other
//! pair keeps the safety margin). The caller lists them from the task's rules and the arms'
//! phases ([`crate::task::spec::Exchange::allowed_contacts`], a gripper on its object); the
//! filter resolves the list once per cycle into [`Exemptions`] and skips exactly those pairs.

/// A part of the robot (or of what it holds) that a contact exemption names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Arm `0` (left) or `1` (right)'s gripper body (its capsule bounds the whole gripper and
    /// reaches 10 cm past the fingertip centre).
    Gripper(u8),
    /// The object held by arm `0` or `1`.
    Held(u8),
    /// Every scene obstacle of the frame (tables, platform, beam, the box).
    Obstacles,
}

/// Two parts that may touch, either way round.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AllowedContact(pub Part, pub Part);

impl AllowedContact {
    /// Arm `arm`'s gripper may touch the scene obstacles: an IK phase brings it onto an object
    /// on a table or sets one down; while it holds one, the object's own capsule (which the
    /// fingers close around) keeps the margin instead.
    pub const fn gripper_on_obstacles(arm: u8) -> Self {
        AllowedContact(Part::Gripper(arm), Part::Obstacles)
    }

    fn is(&self, a: Part, b: Part) -> bool {
        (self.0 == a && self.1 == b) || (self.0 == b && self.1 == a)
    }
}

/// The allowed contacts of a cycle, resolved for the pair loops (what each loop asks).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Exemptions {
    /// The two grippers may meet.
    pub grippers_meet: bool,
    /// Per arm: its gripper may touch the obstacles.
    pub gripper_obstacles: [bool; 2],
    /// Per arm: its held object may touch the other arm's gripper.
    pub held_other_gripper: [bool; 2],
    /// The two held objects may touch (one object held by both grippers).
    pub held_held: bool,
}

impl Exemptions {
    /// Resolves `allowed`.
    pub fn of(allowed: &[AllowedContact]) -> Self {
        let any = |a, b| allowed.iter().any(|c| c.is(a, b));
        Exemptions {
            grippers_meet: any(Part::Gripper(0), Part::Gripper(1)),
            gripper_obstacles: [0, 1].map(|arm| any(Part::Gripper(arm), Part::Obstacles)),
            held_other_gripper: [0u8, 1].map(|arm| any(Part::Held(arm), Part::Gripper(1 - arm))),
            held_held: any(Part::Held(0), Part::Held(1)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exemptions_name_exactly_the_listed_pairs_either_way_round() {
        assert_eq!(Exemptions::of(&[]), Exemptions::default());
        let e = Exemptions::of(&[AllowedContact(Part::Obstacles, Part::Gripper(1))]);
        assert_eq!(e, Exemptions { gripper_obstacles: [false, true], ..Exemptions::default() });
        let e = Exemptions::of(&[
            AllowedContact(Part::Gripper(1), Part::Gripper(0)),
            AllowedContact(Part::Gripper(0), Part::Held(1)),
        ]);
        assert_eq!(
            e,
            Exemptions { grippers_meet: true, held_other_gripper: [false, true], ..Exemptions::default() }
        );
        // A held object against its own gripper is not the other gripper.
        let e = Exemptions::of(&[AllowedContact(Part::Held(0), Part::Gripper(0))]);
        assert_eq!(e, Exemptions::default());
    }
}
