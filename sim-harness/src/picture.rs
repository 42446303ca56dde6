//! A [`World`] as a [`Drawing`]: fixed bodies, the robot's links, the objects, the targets,
//! and the safety filter's collision capsules as outlines (what the filter keeps apart).

use marc_controller::safety::collision_model::SHIPPED_COLLISION_MODEL;
use marc_ik::{Link, Pose};
use nalgebra::{Point3, Translation3};

use crate::render::{Drawing, Item, Rgb};
use crate::robot::Geometry;
use crate::scene::FixedRole;
use crate::world::{RobotPart, World};

const TABLE: Rgb = Rgb(150, 110, 70);
const UGV: Rgb = Rgb(90, 95, 100);
const PLATFORM: Rgb = Rgb(80, 140, 210);
const BEAM: Rgb = Rgb(120, 130, 150);
const BASE: Rgb = Rgb(170, 170, 165);
const WHEEL: Rgb = Rgb(40, 40, 40);
const ARM: [Rgb; 2] = [Rgb(235, 120, 30), Rgb(230, 230, 225)];
const GRIPPER: Rgb = Rgb(70, 70, 75);
const OBJECT: Rgb = Rgb(220, 180, 40);
const TARGET: Rgb = Rgb(30, 170, 60);
const CAPSULE: Rgb = Rgb(40, 90, 220);
const TIP: Rgb = Rgb(200, 30, 160);

/// The drawing of `world` under `title`.
pub fn world_drawing(world: &World, title: &str) -> Drawing {
    let mut items = Vec::new();
    for f in &world.scene().fixed {
        // The floor would set the picture's extent; the side view draws the ground line.
        let color = match f.role {
            FixedRole::Floor => continue,
            FixedRole::Table => TABLE,
            FixedRole::Ugv => UGV,
            FixedRole::Platform => PLATFORM,
            FixedRole::Beam => BEAM,
        };
        items.push(Item::Solid { geometry: f.geometry(), pose: f.pose, color });
    }
    for (body, pose) in world.geometry().bodies().iter().zip(world.body_poses()) {
        let color = match body.part {
            RobotPart::Base | RobotPart::Torso => BASE,
            RobotPart::Wheel(_) => WHEEL,
            RobotPart::ArmLink(_, k) => ARM[k % 2],
            RobotPart::Gripper(_) | RobotPart::Finger(..) => GRIPPER,
        };
        for (geometry, local) in &body.shapes {
            items.push(Item::Solid { geometry: *geometry, pose: pose * local, color });
        }
    }
    for (o, spec) in world.objects().iter().zip(&world.scene().objects) {
        for (geometry, local) in &spec.parts {
            items.push(Item::Solid { geometry: *geometry, pose: o.pose * local, color: OBJECT });
        }
    }
    // The filter's capsules: link k's capsule runs along its z axis from z0 to z1.
    let base = world.base_pose();
    for arm in 0..2 {
        let frames = world.geometry().arms()[arm].frames(&world.robot().arm_q[arm]);
        for (k, spec) in SHIPPED_COLLISION_MODEL.arm_bodies.iter().enumerate() {
            let link = Link::ALL[(k + 1).min(7)];
            let centre = Translation3::new(0.0, 0.0, 0.5 * (spec.z0 + spec.z1));
            let pose: Pose<f64> = base * frames.link(link) * centre;
            let geometry = Geometry::Capsule { radius: spec.radius, length: spec.z1 - spec.z0 };
            items.push(Item::Outline { geometry, pose, color: CAPSULE });
        }
    }
    for slot in 0..2 {
        if let Some(t) = world.target_position(slot) {
            items.push(Item::Marker { at: t, color: TARGET, radius_px: 7 });
        }
    }
    for tip in &world.tools().fingertips {
        items.push(Item::Marker { at: Point3::from(tip.translation.vector), color: TIP, radius_px: 4 });
    }
    Drawing { items, title: title.to_string() }
}
