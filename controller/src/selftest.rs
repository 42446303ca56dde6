//! A scripted, deterministic sensor stream and a hash of the controller's answers: the golden
//! determinism check. The same code runs in the host tests and in the firmware example on the
//! Cortex-M4F, so equal hashes mean equal command bits on both.
//!
//! The stream is a kinematic loop (each command's joint targets become the next frame's joint
//! angles) at the bundle's control period, with a table in front of the robot, the task's
//! objects and targets fixed in the base frame, and the left arm's object placed 5 cm ahead of
//! its fingertips on the gripper axis, so the left arm hands over to IK in the first cycles.
//! Two frames are bad on purpose: a NaN joint angle at cycle 5000 and a repeated sequence
//! number at cycle 7000 (both must give the hold command and a fault).

use crate::controller::Controller;
use crate::frames::{CommandFrame, ObstacleBox, SensorFrame, WirePose};
use crate::phase::{Phase, Side};
use crate::task::TaskId;
use crate::task::spec::GraspPoint;
use marc_ik::{ARM_DOF, ArmModel, ToolFrame};

/// Start configuration of both arms, rad: elbows bent, grippers pointing forward and down.
pub const START_Q: [[f32; ARM_DOF]; 2] =
    [[0.3, 0.7, 0.0, -1.3, 0.0, 0.9, 0.0], [-0.3, 0.7, 0.0, -1.3, 0.0, 0.9, 0.0]];

/// Cycle at which the stream sends a NaN joint angle.
pub const NAN_CYCLE: u32 = 5000;
/// Cycle at which the stream repeats the previous sequence number.
pub const REPEAT_CYCLE: u32 = 7000;

/// FNV-1a 64 over bytes.
pub fn fnv1a64(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

/// The FNV-1a 64 offset basis.
pub const FNV64_START: u64 = 0xCBF2_9CE4_8422_2325;

/// Folds every bit of a command into `h`.
pub fn hash_command(mut h: u64, c: &CommandFrame) -> u64 {
    h = fnv1a64(h, &c.sequence.to_le_bytes());
    for v in c.arm_q_target.iter().flatten().chain(c.arm_qdot.iter().flatten()).chain(c.wheels.iter()) {
        h = fnv1a64(h, &v.to_bits().to_le_bytes());
    }
    let s = &c.status;
    h = fnv1a64(h, &[c.gripper_closed[0] as u8, c.gripper_closed[1] as u8, s.phases[0], s.phases[1]]);
    h = fnv1a64(
        h,
        &[s.policy_step as u8, s.filter_outcome, s.active_constraints, s.pairs_in_qp, s.intervened as u8],
    );
    h = fnv1a64(h, &s.iterations.to_le_bytes());
    h = fnv1a64(h, &s.smallest_distance_m.to_bits().to_le_bytes());
    fnv1a64(h, &s.faults.0.to_le_bytes())
}

/// The task's arms grasp its targets (the box's handles), not an object on the table: the
/// stream then places the targets ahead of the fingertips.
fn grasps_targets(task: TaskId) -> bool {
    matches!(task.spec().arm(Side::Left).grasp_point, GraspPoint::Target(_))
}

/// The first frame of the scripted stream for `task` (in the box task the handles, the arms'
/// grasp points, are the ones placed ahead of the fingertips).
pub fn first_frame(task: TaskId, left: &ArmModel<f32>) -> SensorFrame {
    let at = ahead(left);
    // The bolt 5 cm ahead on the gripper axis: IK takes over at once. The box's handles 12 cm
    // ahead of each gripper (the arms are mirror images in y at START_Q), coming 1 mm closer
    // each cycle for the first 30 (the base driving to the box): the arms approach (and the
    // base drives) first, and the grasp begins when both are near.
    let (object0, [target0, target1]) = if grasps_targets(task) {
        ([0.9, 0.0, 0.85], handles(left, 0))
    } else {
        (at(0.05), [[0.75, 0.15, 0.95], [0.75, -0.15, 0.95]])
    };
    SensorFrame {
        sequence: 1,
        timestamp_us: 1_000_000,
        arm_q: START_Q,
        arm_qdot: [[0.0; ARM_DOF]; 2],
        wheels: [0.0; 8],
        objects: [
            WirePose { position: object0, rotation: [1.0, 0.0, 0.0, 0.0] },
            WirePose { position: [0.80, -0.25, 0.80], rotation: [1.0, 0.0, 0.0, 0.0] },
        ],
        targets: [target0, target1],
        obstacles: [
            ObstacleBox { center: [0.85, 0.0, 0.70], half_extents: [0.30, 0.50, 0.05], yaw: 0.0 },
            ObstacleBox::default(),
            ObstacleBox::default(),
            ObstacleBox::default(),
        ],
        obstacle_count: 1,
    }
}

/// The point `d` m ahead of the left fingertips at START_Q on the gripper axis (base frame).
fn ahead(left: &ArmModel<f32>) -> impl Fn(f32) -> [f32; 3] {
    let tip = left.forward(&START_Q[0], ToolFrame::Fingertips);
    let palm = left.forward(&START_Q[0], ToolFrame::Palm);
    let axis = (tip.translation.vector - palm.translation.vector).normalize();
    move |d: f32| {
        let p = tip.translation.vector + axis * d;
        [p.x, p.y, p.z]
    }
}

/// The box's handles in cycle `k` of the stream: 12 cm ahead of each gripper, 1 mm closer per
/// cycle for the first 30 cycles.
fn handles(left: &ArmModel<f32>, k: u32) -> [[f32; 3]; 2] {
    let d = 0.12 - 0.001 * k.min(30) as f32;
    let [x, y, z] = ahead(left)(d);
    [[x, y, z], [x, -y, z]]
}

/// 5 cm ahead of `arm`'s fingertips at `q` on its gripper axis.
fn tip_ahead(arm: &ArmModel<f32>, q: &[f32; ARM_DOF]) -> [f32; 3] {
    let tip = arm.forward(q, ToolFrame::Fingertips);
    let palm = arm.forward(q, ToolFrame::Palm);
    let p = tip.translation.vector + (tip.translation.vector - palm.translation.vector).normalize() * 0.05;
    [p.x, p.y, p.z]
}

/// The stream's edit of the targets before cycle `k`, the frame's joint angles being `arm_q`:
/// where the task's arms grasp its targets (the box's handles), 12 cm ahead of each gripper
/// coming 1 mm closer per cycle for the first 20 cycles, then 5 cm ahead of where the fingertips
/// are (the policies have moved the arms) until the grasp begins (`right`: the right arm's
/// model, its target left alone without it); no change in the other tasks.
pub fn update_targets(
    controller: &Controller<'_>,
    k: u32,
    arm_q: &[[f32; ARM_DOF]; 2],
    targets: &mut [[f32; 3]; 2],
    left: &ArmModel<f32>,
    right: Option<&ArmModel<f32>>,
) {
    if !grasps_targets(controller.task()) {
        return;
    }
    if k < 20 {
        *targets = handles(left, k);
    } else if controller.phase(Side::Left) == Phase::Approach {
        let [left_q, right_q] = arm_q;
        let [left_target, right_target] = targets;
        *left_target = tip_ahead(left, left_q);
        if let Some(right) = right {
            *right_target = tip_ahead(right, right_q);
        }
    }
}

/// Runs `cycles` cycles of the scripted stream through `controller` (from its current state)
/// and returns the hash of every command.
pub fn run(controller: &mut Controller<'_>, left: &ArmModel<f32>, cycles: u32, period_us: u64) -> u64 {
    run_observed(controller, left, cycles, period_us, |_, _| {})
}

/// [`run`], showing every cycle's command to `observe`.
pub fn run_observed(
    controller: &mut Controller<'_>,
    left: &ArmModel<f32>,
    cycles: u32,
    period_us: u64,
    mut observe: impl FnMut(u32, &CommandFrame),
) -> u64 {
    let mut frame = first_frame(controller.task(), left);
    let right = ArmModel::new(&marc_ik::RIGHT_ARM).ok();
    let mut h = FNV64_START;
    for k in 0..cycles {
        update_targets(controller, k, &frame.arm_q, &mut frame.targets, left, right.as_ref());
        let mut sent = frame;
        if k == NAN_CYCLE {
            sent.arm_q[1][3] = f32::NAN;
        }
        if k == REPEAT_CYCLE {
            sent.sequence = frame.sequence.saturating_sub(1);
        }
        let command = controller.step(&sent);
        observe(k, &command);
        h = hash_command(h, &command);
        // The arms go where they were told; the next frame comes one period later.
        frame.arm_q = command.arm_q_target;
        frame.arm_qdot = command.arm_qdot;
        frame.sequence = frame.sequence.wrapping_add(1);
        frame.timestamp_us = frame.timestamp_us.wrapping_add(period_us);
    }
    h
}
