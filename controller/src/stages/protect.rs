//! The safety stage: the proposal, the scene's obstacles, the held objects and the task's
//! contact rules go to the QP safety filter ([`crate::safety::SafetyFilter`]), which returns
//! the safe motion nearest the proposal (or brakes). The base's wheel command is rebuilt from
//! the safe twist where the filter changed it.

use nalgebra::Vector3;

use crate::base::{SHIPPED_WHEELS, twist_of, wheels_for};
use crate::clock::StageClock;
use crate::cycle::CycleView;
use crate::frames::{FRAME_OBSTACLES, ObstacleBox};
use crate::motion::grasp::PRIORITY_ARM_WEIGHT;
use crate::phase::{ArmState, Phase, Side};
use crate::safety::filter::{FilterOutput, FilterReport};
use crate::safety::geometry::{Capsule, Cuboid, Shape};
use crate::safety::{AllowedContact, FilterInput, Obstacle, SafetyFilter};
use crate::task::WHEEL_ACTION_DIM;
use crate::task::spec::TaskSpec;
use heapless::Vec;
use marc_ik::ARM_DOF;
use marc_ik::pose::pose;

/// What the safety stage needs besides the cycle's view and the arms.
#[derive(Clone, Copy, Debug)]
pub struct Proposal {
    /// Each arm's proposed joint velocities, rad/s.
    pub qdot_ref: [[f32; ARM_DOF]; 2],
    /// Last cycle's commanded joint velocities, rad/s.
    pub qdot_prev: [[f32; ARM_DOF]; 2],
    /// The wheels' command (steer angles, rad; wheel speeds, rad/s), where the task drives the
    /// base.
    pub wheels: Option<[f32; WHEEL_ACTION_DIM]>,
    /// Last cycle's filtered base twist `(vx, vy, ω)`.
    pub base_prev: [f32; 3],
}

/// The filter's verdict: the safe joint velocities, base twist and wheel command, and its
/// report.
#[derive(Clone, Copy, Debug)]
pub struct Protected {
    /// The filter's output.
    pub out: FilterOutput<f32>,
    /// The wheel command to send.
    pub wheels: [f32; WHEEL_ACTION_DIM],
}

/// Runs the filter (or, with `enabled` false, the evaluation's ablation: the proposal goes out
/// as it is) on `proposal`, with arm `side` holding `held[side]` (its capsule in link 7's
/// frame) while it carries it.
#[allow(clippy::too_many_arguments)]
pub fn protect(
    filter: &mut SafetyFilter<f32>,
    enabled: bool,
    spec: &TaskSpec,
    view: &CycleView<'_>,
    arms: &[ArmState; 2],
    held: &[Option<Capsule<f32>>; 2],
    proposal: &Proposal,
    clock: &mut impl StageClock,
) -> Protected {
    let frame = view.frame.get();
    let mut obstacles = [Obstacle {
        shape: Shape::Capsule(Capsule { a: Vector3::zeros(), b: Vector3::zeros(), radius: 0.0 }),
        collides_with_held: true,
    }; FRAME_OBSTACLES];
    let count = (frame.obstacle_count as usize).min(FRAME_OBSTACLES);
    for (slot, b) in obstacles.iter_mut().zip(frame.obstacles.iter()).take(count) {
        *slot = Obstacle { shape: obstacle_shape(b), collides_with_held: true };
    }
    let phases = arms.map(|a| a.phase);
    let allowed = allowed_contacts(spec, phases);
    let input = FilterInput {
        q: frame.arm_q,
        qdot_ref: proposal.qdot_ref,
        qdot_prev: proposal.qdot_prev,
        // The wheels move the whole robot relative to the obstacles: the filter constrains
        // their twist too, and the command is rebuilt from the safe twist.
        base_ref: proposal.wheels.map(|w| twist_of(&SHIPPED_WHEELS, &w)),
        base_prev: proposal.base_prev,
        obstacles: obstacles.get(..count).unwrap_or(&[]),
        // Near a surface on purpose (placing, releasing) the object may touch it.
        held: Side::ALL.map(|side| {
            let phase = *side.of(&phases);
            if phase.holds() && phase != Phase::Place { *side.of(held) } else { None }
        }),
        allowed: &allowed,
        arm_weight: Side::ALL.map(|side| {
            let releasing = matches!(side.of(&phases), Phase::Release | Phase::Retreat);
            if spec.arm(side).release_priority && releasing { PRIORITY_ARM_WEIGHT } else { 1.0 }
        }),
    };
    let out = if enabled {
        // The cycle view's link frames are the filter's own at `frame.arm_q` (same models).
        filter.filter_clocked(&input, Some(&view.links), clock)
    } else {
        FilterOutput {
            qdot: input.qdot_ref,
            base: input.base_ref.unwrap_or([0.0; 3]),
            report: FilterReport::untouched(),
        }
    };
    let wheels = match (input.base_ref, proposal.wheels) {
        // Unchanged by the filter: the policy's own command, bit for bit.
        (Some(proposed), Some(w)) if proposed == out.base => w,
        (Some(_), _) => {
            let [s0, s1, s2, s3, ..] = frame.wheels;
            wheels_for(&SHIPPED_WHEELS, &out.base, &[s0, s1, s2, s3])
        }
        (None, w) => w.unwrap_or([0.0; WHEEL_ACTION_DIM]),
    };
    Protected { out, wheels }
}

/// The contacts allowed with the arms in `phases`. The gripper's capsule bounds the whole
/// gripper and reaches 10 cm past the fingertip centre: it would keep the fingers from any
/// object on a table. The IK phases bring the gripper onto an object or set one down, and
/// while it holds one, the object's own capsule (which the fingers close around) keeps the
/// margin instead: in those phases the gripper may touch the obstacles. The task's exchange
/// adds its own while it is under way.
pub fn allowed_contacts(spec: &TaskSpec, phases: [Phase; 2]) -> Vec<AllowedContact, 6> {
    let mut allowed = Vec::new();
    for (arm, phase) in (0u8..).zip(phases) {
        let on_object =
            matches!(phase, Phase::Grasp | Phase::Place | Phase::Release | Phase::Receive | Phase::Retreat)
                || phase.holds();
        if on_object {
            // Capacity 6: two of these and the exchange's four.
            let _ = allowed.push(AllowedContact::gripper_on_obstacles(arm));
        }
    }
    if let Some(exchange) = spec.exchange.filter(|e| e.active(phases)) {
        for contact in exchange.allowed_contacts() {
            let _ = allowed.push(contact);
        }
    }
    allowed
}

/// The safety filter's shape of a frame's obstacle box (base frame).
pub fn obstacle_shape(b: &ObstacleBox) -> Shape<f32> {
    let ([cx, cy, cz], [hx, hy, hz]) = (b.center, b.half_extents);
    Shape::Cuboid(Cuboid {
        pose: pose(marc_ik::pose::rot_z(b.yaw), Vector3::new(cx, cy, cz)),
        half_extents: Vector3::new(hx, hy, hz),
    })
}
