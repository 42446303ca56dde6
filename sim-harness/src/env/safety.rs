//! The controller's safety filter in the training loop: a policy trained without it pushes
//! into obstacles the filter then refuses to approach, and the two deadlock (measured: the
//! shipped task-1 policy trained without it placed 43 / 43 % with the controller in the loop,
//! against 64 / 79 % with the filter off). With it, the policy learns to live with the filter.
//!
//! The same filter code, configuration and held-object capsules as the controller
//! (the task spec's held shapes and exchange rule, `marc_controller::stages::protect::obstacle_shape`),
//! run every control period
//! (10 ms) on the policy's constant joint-velocity proposal of the decision step, with the
//! scene's fixed bodies (except the floor) as obstacles. As in the controller, a gripper that
//! holds an object may touch obstacles (its object's capsule keeps the margin).

use marc_controller::frames::ObstacleBox;
use marc_controller::phase::Side;
use marc_controller::safety::geometry::Capsule;
use marc_controller::safety::{
    AllowedContact, FilterConfig, FilterInput, Obstacle, SHIPPED_COLLISION_MODEL, SafetyFilter,
};
use marc_controller::stages::protect::obstacle_shape;
use marc_controller::task::spec::Exchange;
use marc_ik::{ARM_DOF, ArmModel, Link, ToolFrame};

use crate::scene::{FixedRole, SceneSpec};

/// The filter and what it needs from the scene.
#[derive(Clone, Debug)]
pub struct TrainingFilter {
    filter: SafetyFilter<f32>,
    obstacles: Vec<Obstacle<f32>>,
    held: [Option<Capsule<f32>>; 2],
    last_qdot: [[f32; ARM_DOF]; 2],
    /// Task 3: while the giver holds the bolt, the grippers may meet (the task spec's exchange,
    /// which the controller applies by phase).
    exchange: Option<Exchange>,
    /// Control periods the filter changed the proposal (for statistics).
    pub interventions: u64,
}

impl TrainingFilter {
    /// The controller's default 100 Hz filter for `scene` (fixed obstacles in the base frame at
    /// the start; the tasks with obstacles keep the base still).
    pub fn new(scene: &SceneSpec) -> Option<Self> {
        let left = ArmModel::new(&marc_ik::LEFT_ARM).ok()?;
        let right = ArmModel::new(&marc_ik::RIGHT_ARM).ok()?;
        let held = [(Side::Left, &left), (Side::Right, &right)].map(|(side, arm)| {
            let f = arm.frames(&[0.0; ARM_DOF]);
            scene
                .task
                .spec()
                .arm(side)
                .held
                .capsule(&(f.link(Link::L7).inverse() * f.tool(ToolFrame::Fingertips)))
        });
        let filter =
            SafetyFilter::new(left, right, &SHIPPED_COLLISION_MODEL, FilterConfig::default_100hz()).ok()?;
        let obstacles = scene
            .fixed
            .iter()
            // Fixed in the world, they stay put in the base frame only while the base stands.
            .filter(|f| f.role != FixedRole::Floor && !scene.task.spec().base_drives())
            .take(marc_controller::frames::FRAME_OBSTACLES)
            .map(|f| {
                let t = f.pose.translation.vector;
                let m = f.pose.rotation.matrix();
                let b = ObstacleBox {
                    center: [t.x as f32, t.y as f32, t.z as f32],
                    half_extents: f.size.map(|s| (0.5 * s) as f32),
                    yaw: m[(1, 0)].atan2(m[(0, 0)]) as f32,
                };
                Obstacle { shape: obstacle_shape(&b), collides_with_held: true }
            })
            .collect();
        Some(TrainingFilter {
            filter,
            obstacles,
            held,
            last_qdot: [[0.0; ARM_DOF]; 2],
            exchange: scene.task.spec().exchange,
            interventions: 0,
        })
    }

    /// Starts an episode.
    pub fn reset(&mut self) {
        self.last_qdot = [[0.0; ARM_DOF]; 2];
    }

    /// The safe joint velocities (rad/s) for one control period at `q`, for the proposal
    /// `qdot_ref`, with `holding` telling which grippers hold their object.
    pub fn filter(
        &mut self,
        q: &[[f64; ARM_DOF]; 2],
        qdot_ref: &[[f32; ARM_DOF]; 2],
        holding: [bool; 2],
    ) -> [[f32; ARM_DOF]; 2] {
        // As in the controller: a gripper holding its object may touch the obstacles, and the
        // exchange's contacts while the giver holds the object.
        let mut allowed: Vec<AllowedContact> = (0u8..)
            .zip(holding)
            .filter(|&(_, h)| h)
            .map(|(arm, _)| AllowedContact::gripper_on_obstacles(arm))
            .collect();
        if let Some(e) = self.exchange.filter(|e| e.active_while_holding(holding)) {
            allowed.extend(e.allowed_contacts());
        }
        let input = FilterInput {
            q: q.map(|a| a.map(|v| v as f32)),
            qdot_ref: *qdot_ref,
            qdot_prev: self.last_qdot,
            base_ref: None,
            base_prev: [0.0; 3],
            obstacles: &self.obstacles,
            held: [0, 1].map(|a| if holding[a] { self.held[a] } else { None }),
            allowed: &allowed,
            // Training knows no phases: both arms weigh the same (the controller gives an arm
            // letting go of, or parked beside, its object priority).
            arm_weight: [1.0; 2],
        };
        let out = self.filter.filter(&input);
        self.interventions += u64::from(out.report.intervened);
        self.last_qdot = out.qdot;
        out.qdot
    }
}
