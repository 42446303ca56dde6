//! Which contacts count, and for whom (the paper's `c_s` and `c_o`).
//!
//! - **Self-collision** (`c_s`): a body of one arm touches a body of the other arm, an arm
//!   touches the torso, the base or a wheel, or two links of one arm that are at least three
//!   joints apart touch (neighbours share a joint and overlap by design, so they never count;
//!   neither does link 0, which sits on the torso).
//! - **Object collision** (`c_o`) of an arm: one of its bodies touches a fixed body (floor,
//!   table, UGV, platform, beam) or an object it does not hold.
//! - **Base collision** (the wheel agent's `c_o`, task 4): the base or a wheel touches an
//!   object or a fixed body other than the floor.
//!
//! A held object's own contacts (a bolt set down on the platform, or carried into the UGV's
//! edge) are not collisions of the robot, which is what the paper counts; they are reported
//! apart (`held_object`), and training penalises them as `c_o` so policies carry objects clear.

use marc_ik::Pose;

use super::ObjectState;
use super::body::{RobotGeometry, RobotPart};
use super::collide::Posed;
use crate::robot::Geometry;
use crate::scene::{FixedRole, SceneSpec};

/// Contacts of one configuration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Contacts {
    /// Touching self-collision body pairs.
    pub self_pairs: u32,
    /// Per arm: touching a fixed body or an object it does not hold.
    pub arm_object: [bool; 2],
    /// Per arm: touching a fixed body (the obstacles of the sensor frame: table, UGV, platform,
    /// beam, floor), the part of `arm_object` the safety filter keeps margins from.
    pub arm_fixed: [bool; 2],
    /// The base or a wheel touches an object or a fixed body other than the floor.
    pub base_object: bool,
    /// Per arm: the object it holds touches a fixed body, the other arm, or another object
    /// (a penalty in training, so policies carry objects clear; not a robot collision).
    pub held_object: [bool; 2],
}

impl Contacts {
    /// Any self-collision.
    pub fn self_collision(&self) -> bool {
        self.self_pairs > 0
    }
}

/// The shapes and pair lists, built once per scene.
#[derive(Clone, Debug)]
pub struct ContactModel {
    body_shapes: Vec<Vec<(Geometry, Pose<f64>)>>,
    parts: Vec<RobotPart>,
    self_pairs: Vec<(usize, usize)>,
    fixed: Vec<(Posed, FixedRole)>,
    object_parts: Vec<Vec<(Geometry, Pose<f64>)>>,
}

/// Position of a part along its arm's chain: links 0-7, then the gripper and fingers as 8.
fn chain_index(part: RobotPart) -> Option<(usize, usize)> {
    match part {
        RobotPart::ArmLink(a, k) => Some((a, k)),
        RobotPart::Gripper(a) | RobotPart::Finger(a, _) => Some((a, 8)),
        _ => None,
    }
}

fn counts_as_self_collision(a: RobotPart, b: RobotPart) -> bool {
    match (chain_index(a), chain_index(b)) {
        (Some((arm_a, ka)), Some((arm_b, kb))) => {
            if arm_a != arm_b {
                true
            } else {
                ka.abs_diff(kb) >= 3
            }
        }
        (Some((_, k)), None) | (None, Some((_, k))) => k >= 1,
        (None, None) => false,
    }
}

impl ContactModel {
    /// The model for `geometry` in `scene`.
    pub fn new(geometry: &RobotGeometry, scene: &SceneSpec) -> Self {
        let bodies = geometry.bodies();
        let parts: Vec<RobotPart> = bodies.iter().map(|b| b.part).collect();
        let mut self_pairs = Vec::new();
        for i in 0..bodies.len() {
            for j in i + 1..bodies.len() {
                if counts_as_self_collision(parts[i], parts[j]) {
                    self_pairs.push((i, j));
                }
            }
        }
        ContactModel {
            body_shapes: bodies.iter().map(|b| b.shapes.clone()).collect(),
            parts,
            self_pairs,
            fixed: scene.fixed.iter().map(|f| (Posed::new(&f.geometry(), &f.pose), f.role)).collect(),
            object_parts: scene.objects.iter().map(|o| o.parts.clone()).collect(),
        }
    }

    /// The self-collision pairs (body indices).
    pub fn self_pairs(&self) -> &[(usize, usize)] {
        &self.self_pairs
    }

    /// Every robot body's shapes at `body_poses`.
    fn posed_bodies(&self, body_poses: &[Pose<f64>]) -> Vec<Vec<Posed>> {
        self.body_shapes
            .iter()
            .zip(body_poses)
            .map(|(shapes, pose)| shapes.iter().map(|(g, local)| Posed::new(g, &(pose * local))).collect())
            .collect()
    }

    /// The touching self-collision pairs, as body indices (for diagnostics and pictures).
    pub fn touching_self_pairs(&self, body_poses: &[Pose<f64>]) -> Vec<(usize, usize)> {
        let posed = self.posed_bodies(body_poses);
        self.self_pairs
            .iter()
            .copied()
            .filter(|&(i, j)| posed[i].iter().any(|x| posed[j].iter().any(|y| x.touches(y, 0.0))))
            .collect()
    }

    /// Classifies the contacts of the robot at `body_poses` with `objects`.
    pub fn classify(&self, body_poses: &[Pose<f64>], objects: &[ObjectState]) -> Contacts {
        let posed = self.posed_bodies(body_poses);
        let object_posed: Vec<Vec<Posed>> = self
            .object_parts
            .iter()
            .zip(objects)
            .map(|(parts, o)| parts.iter().map(|(g, local)| Posed::new(g, &(o.pose * local))).collect())
            .collect();
        let touch = |a: &[Posed], b: &[Posed]| a.iter().any(|x| b.iter().any(|y| x.touches(y, 0.0)));
        let mut out = Contacts::default();
        for &(i, j) in &self.self_pairs {
            if touch(&posed[i], &posed[j]) {
                out.self_pairs += 1;
            }
        }
        for (i, (o, parts)) in objects.iter().zip(&object_posed).enumerate() {
            for (arm, held) in o.held.iter().enumerate() {
                if held.is_none() || out.held_object[arm] {
                    continue;
                }
                let fixed_hit = self.fixed.iter().any(|(f, _)| parts.iter().any(|s| s.touches(f, 0.0)));
                let other_arm = self
                    .parts
                    .iter()
                    .zip(&posed)
                    .any(|(p, shapes)| p.arm() == Some(1 - arm) && touch(shapes, parts));
                let other_object =
                    object_posed.iter().enumerate().any(|(j, other)| j != i && touch(parts, other));
                out.held_object[arm] = fixed_hit || other_arm || other_object;
            }
        }
        for (b, part) in self.parts.iter().enumerate() {
            let shapes = &posed[b];
            if let Some(arm) = part.arm() {
                if out.arm_object[arm] && out.arm_fixed[arm] {
                    continue;
                }
                let fixed_hit = self.fixed.iter().any(|(f, _)| shapes.iter().any(|s| s.touches(f, 0.0)));
                let object_hit = object_posed
                    .iter()
                    .zip(objects)
                    .any(|(parts, o)| o.held.get(arm).is_some_and(Option::is_none) && touch(shapes, parts));
                out.arm_object[arm] |= fixed_hit || object_hit;
                out.arm_fixed[arm] |= fixed_hit;
            } else if !out.base_object {
                let fixed_hit = self
                    .fixed
                    .iter()
                    .any(|(f, role)| *role != FixedRole::Floor && shapes.iter().any(|s| s.touches(f, 0.0)));
                let object_hit = object_posed.iter().any(|parts| touch(shapes, parts));
                out.base_object = fixed_hit || object_hit;
            }
        }
        out
    }
}
