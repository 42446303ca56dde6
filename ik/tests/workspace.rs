//! The shipped robot's arms share a workspace in front of the robot: the table area of the tasks
//! is reachable by both with a top-down grasp, overlapping in the middle.

mod common;

use common::{left, right};
use marc_ik::{ARM_DOF, ArmModel, ToolFrame, pose};
use nalgebra::Vector3;

const READY: [f64; ARM_DOF] = [0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0];

fn top_down_reachable(arm: &ArmModel<f64>, x: f64, y: f64, z: f64) -> bool {
    // Gripper z axis pointing down; any yaw of the gripper is acceptable, so try a few.
    (0..8).any(|k| {
        let yaw = k as f64 * std::f64::consts::FRAC_PI_4;
        let r = pose::rot_z(yaw) * pose::rot_y(std::f64::consts::PI);
        let target = pose::pose(r, Vector3::new(x, y, z));
        arm.solve_nearest(&target, ToolFrame::Fingertips, &READY).is_ok()
    })
}

#[test]
fn shared_table_area_is_reachable_by_both_arms() {
    let (l, r) = (left::<f64>(), right::<f64>());
    // A work table whose top is at 0.75 m: grasp points 0.05 m above it (a bolt's centre).
    let z = 0.80;
    for i in 0..=6 {
        for j in 0..=6 {
            let x = 0.66 + 0.05 * i as f64; // 0.66 .. 0.96 m ahead of the base centre
            let y = -0.15 + 0.05 * j as f64; // ±0.15 m across the centre line
            assert!(top_down_reachable(&l, x, y, z), "left arm cannot reach ({x}, {y}, {z})");
            assert!(top_down_reachable(&r, x, y, z), "right arm cannot reach ({x}, {y}, {z})");
        }
    }
}

#[test]
fn reach_straight_ahead_of_each_arm() {
    // Prints the reachable x range for top-down grasps at a few heights straight ahead of the
    // left arm (y = 0.22), 1 cm steps: the numbers the README quotes.
    let l = left::<f64>();
    for z in [0.05, 0.45, 0.75, 0.80] {
        let xs: Vec<f64> = (0..=150)
            .map(|i| 0.3 + 0.01 * i as f64)
            .filter(|&x| top_down_reachable(&l, x, 0.22, z))
            .collect();
        match (xs.first(), xs.last()) {
            (Some(a), Some(b)) => println!("z {z:.2} m: x {a:.2} .. {b:.2} m"),
            _ => println!("z {z:.2} m: unreachable"),
        }
    }
    assert!(top_down_reachable(&l, 0.8, 0.22, 0.8));
    assert!(!top_down_reachable(&l, 1.3, 0.22, 0.8));
}
