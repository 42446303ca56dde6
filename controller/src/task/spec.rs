//! Each task's facts as data, read by the controller and by the training harness alike: which
//! object each arm grasps and where, which target it takes it to, how it grasps and places,
//! what it holds (for the safety filter), its phase rules, and the contact rules of the
//! exchange. A task module (`bolt_pick_place`, ...) owns one `const` [`TaskSpec`];
//! [`crate::task::TaskId::spec`] is the one place that picks it.

use nalgebra::Vector3;

use crate::motion::place::{PlaceJob, PlaceStyle, PlaceYaw};
use crate::phase::{Phase, Side};
use crate::safety::geometry::Capsule;
use crate::safety::{AllowedContact, Part};
use crate::task::AgentRole;
use crate::task::predicates::{HANDOVER_GRASP_OFFSET_M, bolt_axis_point};
use marc_ik::pose::Pose;

/// A task: its agents, its episode and its two arms.
#[derive(Clone, Copy, Debug)]
pub struct TaskSpec {
    /// The CLI name (`bolt-pick-place`, ...).
    pub name: &'static str,
    /// The agents, in bundle order.
    pub agents: &'static [AgentRole],
    /// Decision steps per episode (paper section 4; one step is 0.1 s).
    pub episode_steps: u32,
    /// The arms, `[left, right]`.
    pub arms: [ArmSpec; 2],
    /// The hand-over's contact rule, where one arm hands an object to the other.
    pub exchange: Option<Exchange>,
    /// A frame object slot whose body the sensor frame also lists as an obstacle, where it
    /// stands now (task 4's box: the arms and the driving base keep their margins from it; the
    /// grippers are exempt while they grasp and hold, as for every obstacle).
    pub object_as_obstacle: Option<usize>,
}

impl TaskSpec {
    /// Arm `side`'s facts.
    pub fn arm(&self, side: Side) -> &ArmSpec {
        side.of(&self.arms)
    }

    /// The wheels are an agent: the base drives, so what is fixed in the world moves in the
    /// base frame.
    pub fn base_drives(&self) -> bool {
        self.agents.contains(&AgentRole::Wheels)
    }

    /// The arms lift one object together (task 4): the task is judged by that lift, not by
    /// picks and placements.
    pub fn lifts_together(&self) -> bool {
        self.arms.iter().all(|a| a.rules.lifts_with_partner)
    }
}

/// One arm's part in a task.
#[derive(Clone, Copy, Debug)]
pub struct ArmSpec {
    /// The frame's object slot the arm works on (grasps, carries, places; task 4: the box).
    pub object_slot: usize,
    /// Where the gripper closes on its object.
    pub grasp_point: GraspPoint,
    /// The frame's target slot the arm takes its object to (task 4: its handle).
    pub target_slot: usize,
    /// How the grasp line turns the gripper.
    pub grasp: GraspStyle,
    /// What the arm holds, as the safety filter sees it.
    pub held: HeldShape,
    /// How the place line sets the object down (`None`: the arm never places).
    pub place: Option<PlaceStyle>,
    /// The arm's phase transitions.
    pub rules: PhaseRules,
    /// The policy's approach is slowed near the object on the table (see
    /// [`crate::motion::grasp::APPROACH_SLOW_DISTANCE_M`]).
    pub slows_approach: bool,
    /// While it lets go and backs off (Release, Retreat) the safety filter changes the other
    /// arm's motion first ([`crate::motion::grasp::PRIORITY_ARM_WEIGHT`]).
    pub release_priority: bool,
}

impl ArmSpec {
    /// What the arm's place line sets down, and how.
    pub fn place_job(&self) -> PlaceJob<'_> {
        PlaceJob { style: self.place.as_ref(), object_slot: self.object_slot }
    }

    /// The object is set down at a set yaw (task 2's plate), which training's placement grant
    /// and the evaluation's judge check as well as its position.
    pub fn places_at_set_yaw(&self) -> bool {
        matches!(self.place, Some(PlaceStyle { yaw: PlaceYaw::Fixed(_), .. }))
    }

    /// How far ahead of the fingertip centre the held object's centre is, m (task 3's bolt,
    /// held by one half; 0 for the rest).
    pub fn held_centre_ahead_m(&self) -> f32 {
        match self.held {
            HeldShape::Bolt { centre_ahead_m } => centre_ahead_m,
            HeldShape::Nothing | HeldShape::Plate => 0.0,
        }
    }
}

/// Where an arm's gripper closes on its object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GraspPoint {
    /// The centre of the frame's object in this slot.
    ObjectCentre(usize),
    /// A point on the bolt's axis (object 0) `offset_m` from its centre, on the half towards
    /// `toward`.
    BoltAxis {
        /// Which half.
        toward: BoltHalf,
        /// Distance from the bolt's centre along its axis, m.
        offset_m: f32,
    },
    /// The frame's target in this slot (task 4: the handles are targets and grasp points).
    Target(usize),
}

/// Which half of a bolt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoltHalf {
    /// The upper half of a standing bolt.
    Upper,
    /// The half away from the other arm's fingertips (the other gripper holds the other half).
    AwayFromPartner,
}

impl GraspPoint {
    /// The point, base frame, m, from the frame's `objects` (position, unit quaternion
    /// `(w, x, y, z)`) and `targets`, with the other arm's fingertips at `partner_tip`. A slot
    /// out of range gives the origin.
    pub fn locate(
        &self,
        objects: &[([f32; 3], [f32; 4])],
        targets: &[[f32; 3]],
        partner_tip: [f32; 3],
    ) -> [f32; 3] {
        let o = |k: usize| objects.get(k).map_or([0.0; 3], |p| p.0);
        match *self {
            GraspPoint::ObjectCentre(slot) => o(slot),
            GraspPoint::Target(slot) => targets.get(slot).copied().unwrap_or([0.0; 3]),
            GraspPoint::BoltAxis { toward, offset_m } => {
                let (centre, rotation) = objects.first().copied().unwrap_or((o(0), [1.0, 0.0, 0.0, 0.0]));
                let [cx, cy, cz] = centre;
                let toward = match toward {
                    BoltHalf::Upper => [cx, cy, cz + 1.0],
                    BoltHalf::AwayFromPartner => {
                        let [px, py, pz] = partner_tip;
                        [2.0 * cx - px, 2.0 * cy - py, 2.0 * cz - pz]
                    }
                };
                bolt_axis_point(centre, rotation, toward, offset_m)
            }
        }
    }
}

/// How the grasp line turns the gripper on the way to its grasp point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraspStyle {
    /// A bolt: straight along the gripper axis, which the hand-over condition has aligned with
    /// it. Turning the gripper on the way would sweep the fingers through the bolt (measured:
    /// bolts knocked over in the dynamic mode).
    AlongGripperAxis,
    /// A handle bar along object 0's x axis (the plate's handle, the box's bars): the gripper
    /// turned to point straight down with the fingers across the bar.
    AcrossBar,
}

/// What an arm holds, as the safety filter sees it (a capsule fixed in link 7's frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeldShape {
    /// Nothing of its own (task 4's box is held by both arms and left to the scene).
    Nothing,
    /// A bolt (0.10 m long, r 8 mm) along the gripper axis, its centre `centre_ahead_m` ahead
    /// of the fingertip centre.
    Bolt {
        /// How far ahead of the fingertip centre the bolt's centre is, m.
        centre_ahead_m: f32,
    },
    /// Task 2's plate: a capsule 0.20 m across the gripper, r 2 cm.
    Plate,
}

impl HeldShape {
    /// A bolt held by its centre.
    pub const BOLT: HeldShape = HeldShape::Bolt { centre_ahead_m: 0.0 };
    /// Task 3's bolt, held by one half ([`HANDOVER_GRASP_OFFSET_M`]).
    pub const BOLT_BY_ONE_HALF: HeldShape = HeldShape::Bolt { centre_ahead_m: HANDOVER_GRASP_OFFSET_M };

    /// The held object's capsule in link 7's frame, the fingertip frame there being
    /// `tip_in_l7`.
    pub fn capsule(&self, tip_in_l7: &Pose<f32>) -> Option<Capsule<f32>> {
        let c = tip_in_l7.translation.vector;
        let axis: Vector3<f32> = tip_in_l7.rotation.matrix().column(2).into_owned();
        let across: Vector3<f32> = tip_in_l7.rotation.matrix().column(0).into_owned();
        match *self {
            HeldShape::Nothing => None,
            HeldShape::Plate => Some(Capsule { a: c - across * 0.10, b: c + across * 0.10, radius: 0.02 }),
            HeldShape::Bolt { centre_ahead_m } => {
                let centre = c + axis * centre_ahead_m;
                Some(Capsule { a: centre - axis * 0.05, b: centre + axis * 0.05, radius: 0.008 })
            }
        }
    }
}

/// An arm's phase transitions where tasks differ (the rest is common: see
/// [`crate::phase::next_phase`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PhaseRules {
    /// Ready for IK in Approach, the arm receives its object from the other arm's gripper
    /// (Receive, only while the other arm carries or offers it) instead of grasping it.
    pub receives_from_partner: bool,
    /// In Transport the arm offers its object to the other arm (HandOver at the hand-over
    /// point, or as soon as the other arm comes for it) instead of placing it.
    pub offers_to_partner: bool,
    /// The arm places its object only once the other arm is Done (task 2: the bolt goes into
    /// the plate's hole, so the plate must lie on the beam and its arm be out of the way).
    pub places_after_partner: bool,
    /// After the grasp the arm waits for the other arm's grasp (AwaitLift), then both lift,
    /// instead of transporting.
    pub lifts_with_partner: bool,
    /// After letting go the arm backs straight up off the object (Retreat) before it is Done.
    pub retreats_after_release: bool,
}

impl PhaseRules {
    /// Grasp, transport, place, release.
    pub const PICK_AND_PLACE: PhaseRules = PhaseRules {
        receives_from_partner: false,
        offers_to_partner: false,
        places_after_partner: false,
        lifts_with_partner: false,
        retreats_after_release: false,
    };
}

/// The hand-over of task 3: from the giver's pick to its letting go, while the taker comes for
/// the object, the two grippers may meet, and each held object may touch the other arm's
/// gripper and the other held object (it is the same object). Every other pair keeps its
/// margin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Exchange {
    /// The arm that hands the object over.
    pub giver: Side,
}

impl Exchange {
    /// Whether the exchange's contacts are allowed with the arms in `phases` (`[left, right]`):
    /// the giver carries, offers or lets go of the object, the taker approaches, receives or
    /// has just taken it.
    pub fn active(&self, phases: [Phase; 2]) -> bool {
        matches!(*self.giver.of(&phases), Phase::Transport | Phase::HandOver | Phase::Release)
            && matches!(*self.giver.other().of(&phases), Phase::Approach | Phase::Receive | Phase::Transport)
    }

    /// The contacts the exchange allows: the two grippers, each held object with the other
    /// arm's gripper, and the two held objects (the receiving gripper closes around the bolt
    /// the other one holds; both gripper capsules, bounds of whole grippers, overlap long
    /// before the fingers do).
    pub const fn allowed_contacts(&self) -> [AllowedContact; 4] {
        [
            AllowedContact(Part::Gripper(0), Part::Gripper(1)),
            AllowedContact(Part::Held(0), Part::Gripper(1)),
            AllowedContact(Part::Held(1), Part::Gripper(0)),
            AllowedContact(Part::Held(0), Part::Held(1)),
        ]
    }

    /// The same rule where phases are unknown (training): while the giver holds the object.
    pub fn active_while_holding(&self, holding: [bool; 2]) -> bool {
        *self.giver.of(&holding)
    }
}
