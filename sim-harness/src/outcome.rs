//! How an episode went, judged from the world alone (the same judge for the scripted expert,
//! the learned policies and the controller in the loop): the paper's Table 3 columns.
//!
//! - **Picked** (tasks 1-3): the arm held its object (task 3's right arm: it took the bolt
//!   from the left gripper).
//! - **Placed**: the object rests, let go, upright (tilt < 0.2 rad, either way up), within
//!   [`PLACE_TOLERANCE_M`] of its target (the plate also within 0.15 rad of its yaw; task 2's
//!   bolt only while the plate is placed, since its target is the plate's hole). Task 3's
//!   left arm "places" by handing over: the right gripper holds the bolt and the left has let
//!   go.
//! - **Success** (task 4, per arm): both grippers hold the box and it is 5 cm above where it
//!   stood.
//! - **Self-collisions** and **object collisions**: how many times a contact began, checked
//!   every 0.1 s (one decision step).

use marc_controller::phase::Side;
use marc_controller::task::TaskId;

use crate::env::PLATE_YAW_TOLERANCE_RAD;
use crate::world::{CONTROL_DT_S, World};

/// A placed object's centre is within this of its target, m.
pub const PLACE_TOLERANCE_M: f64 = 0.015;
/// The box counts as lifted this far above its start, m.
pub const LIFT_HEIGHT_M: f64 = 0.05;
/// Contacts are checked every this many control periods (0.1 s).
const CHECK_EVERY: u32 = 10;

/// One episode's result.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeOutcome {
    /// The task.
    pub task: Option<TaskId>,
    /// Pick-up per arm (tasks 1-3).
    pub picked: [bool; 2],
    /// Placement per arm (tasks 1-3).
    pub placed: [bool; 2],
    /// Task 4: success per arm.
    pub success: [bool; 2],
    /// Self-collisions that began during the episode.
    pub self_collisions: u32,
    /// Per arm: object collisions that began during the episode.
    pub object_collisions: [u32; 2],
    /// Per arm: contacts with a fixed body (an obstacle of the sensor frame) that began during
    /// the episode (part of `object_collisions`).
    pub fixed_collisions: [u32; 2],
    /// The base touched the box or a fixed body (task 4), times.
    pub base_collisions: u32,
    /// Simulated time, s.
    pub time_s: f64,
}

impl EpisodeOutcome {
    /// Every goal of the task reached.
    pub fn complete(&self) -> bool {
        match self.task {
            Some(task) if task.spec().lifts_together() => self.success.iter().all(|&s| s),
            Some(_) => self.picked.iter().all(|&s| s) && self.placed.iter().all(|&s| s),
            None => false,
        }
    }
}

/// Watches a world through an episode.
#[derive(Clone, Debug)]
pub struct Monitor {
    outcome: EpisodeOutcome,
    box_start_z: f64,
    in_self_collision: bool,
    in_object_collision: [bool; 2],
    in_fixed_collision: [bool; 2],
    in_base_collision: bool,
    periods: u32,
    /// Control periods the placement conditions have held in a row (settled objects).
    settled: u32,
}

fn slot_object(world: &World, slot: usize) -> Option<usize> {
    world.scene().objects.iter().position(|o| o.slot == slot)
}

impl Monitor {
    /// Starts watching `world` (just reset).
    pub fn new(world: &World) -> Self {
        let box_start_z = slot_object(world, 0).map_or(0.0, |i| world.objects()[i].pose.translation.vector.z);
        Monitor {
            outcome: EpisodeOutcome { task: Some(world.scene().task), ..Default::default() },
            box_start_z,
            in_self_collision: false,
            in_object_collision: [false; 2],
            in_fixed_collision: [false; 2],
            in_base_collision: false,
            periods: 0,
            settled: 0,
        }
    }

    /// Object `i` rests at target `slot`, let go (and at the target's yaw with `set_yaw`).
    fn at_target(world: &World, i: usize, slot: usize, set_yaw: bool) -> bool {
        let (Some(o), Some(t), Some(spec)) =
            (world.objects().get(i), world.target_position(slot), world.scene().target_in_slot(slot))
        else {
            return false;
        };
        if o.is_held() {
            return false;
        }
        let r = o.pose.rotation.matrix();
        // Either way up: the bolts are symmetric cylinders (task 3's right gripper holds the
        // bolt by the end that stood on the table and inserts that end last).
        let upright = r[(2, 2)].abs() > 0.2f64.cos();
        let yaw = r[(1, 0)].atan2(r[(0, 0)]);
        let mut yaw_error = (yaw - spec.yaw).abs() % std::f64::consts::TAU;
        if yaw_error > std::f64::consts::PI {
            yaw_error = std::f64::consts::TAU - yaw_error;
        }
        let yaw_ok = !set_yaw || yaw_error < PLATE_YAW_TOLERANCE_RAD;
        upright && yaw_ok && (o.pose.translation.vector - t.coords).norm() < PLACE_TOLERANCE_M
    }

    /// Looks at the world after a control period.
    pub fn observe(&mut self, world: &World) {
        self.periods += 1;
        let task = world.scene().task;
        let out = &mut self.outcome;
        out.time_s = world.time_s();
        let spec = task.spec();
        let arm = |a: usize| spec.arm(Side::from_index(a));
        let objects = [0, 1].map(|a| slot_object(world, arm(a).object_slot));
        let held = [0, 1].map(|a| objects[a].is_some_and(|i| world.held_by(a) == Some(i)));
        // Picks first, the giver's before the taker's (the taker's pick is the receipt).
        let order = match spec.exchange {
            Some(e) => [e.giver.index(), e.giver.other().index()],
            None => [0, 1],
        };
        for a in order {
            if objects[a].is_none() {
                continue;
            }
            if !arm(a).rules.receives_from_partner || (out.picked[1 - a] && held[a]) {
                out.picked[a] |= held[a];
            }
        }
        if spec.lifts_together() {
            if let Some(i) = objects[0] {
                let z = world.objects()[i].pose.translation.vector.z;
                if held.iter().all(|&h| h) && z > self.box_start_z + LIFT_HEIGHT_M {
                    out.success = [true; 2];
                }
            }
        } else {
            for a in 0..2 {
                let (spec_a, partner) = (arm(a), 1 - a);
                let Some(i) = objects[a] else { continue };
                out.placed[a] = if spec_a.rules.offers_to_partner {
                    // The giver "places" by handing over: the taker has the object and the
                    // giver has let go.
                    out.placed[a] || (out.picked[partner] && world.held_by(a).is_none())
                } else {
                    // Task 2's bolt goes into the plate's hole (the task spec's rule that it
                    // is placed after its partner's object): at its target without the plate
                    // there it is not installed (the controller's phase machine lets the right
                    // arm set it down first; measured, a policy's bolt "placed" in 23 of 30
                    // dynamic episodes with no plate placed).
                    let partner_there = !spec_a.rules.places_after_partner
                        || objects[partner].is_some_and(|p| {
                            Self::at_target(
                                world,
                                p,
                                arm(partner).target_slot,
                                arm(partner).places_at_set_yaw(),
                            )
                        });
                    out.picked[a]
                        && partner_there
                        && Self::at_target(world, i, spec_a.target_slot, spec_a.places_at_set_yaw())
                };
            }
        }
        if self.periods.is_multiple_of(CHECK_EVERY) {
            let c = world.contacts();
            let starts = |now: bool, before: &mut bool| {
                let began = now && !*before;
                *before = now;
                u32::from(began)
            };
            out.self_collisions += starts(c.self_collision(), &mut self.in_self_collision);
            for arm in 0..2 {
                out.object_collisions[arm] += starts(c.arm_object[arm], &mut self.in_object_collision[arm]);
                out.fixed_collisions[arm] += starts(c.arm_fixed[arm], &mut self.in_fixed_collision[arm]);
            }
            out.base_collisions += starts(c.base_object, &mut self.in_base_collision);
        }
        self.settled = if out.complete() { self.settled + 1 } else { 0 };
    }

    /// The task is complete and has stayed so for 0.3 s (placed objects have settled).
    pub fn finished(&self, _world: &World) -> bool {
        f64::from(self.settled) * CONTROL_DT_S >= 0.3
    }

    /// The result so far.
    pub fn outcome(&self, _world: &World) -> EpisodeOutcome {
        self.outcome
    }
}
