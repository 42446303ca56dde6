//! Task 4 with the controller in the loop: on every cycle both arms are in Approach and a
//! fingertip is within `near` of its handle, which of the controller's reach checks for the
//! grasp (`box_pregrasp`: rise, pre-grasp, grasp from the pre-grasp, elbow margin) fails, for
//! the bar's grasp yaw nearer the gripper's and for the other one (a debugging aid).
//! Args: bundle seed [dynamic] [near_m]
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_controller::task::predicates::yaw_of;
use marc_ik::pose::{Pose, pose};
use marc_ik::{ArmModel, ToolFrame};
use marc_sim::env::TaskEnv;
use marc_sim::eval::{sensor_frame, world_command};
use marc_sim::world::{CONTROL_DT_S, Fidelity};
use nalgebra::{Rotation3, Vector3};

fn check(arm: &ArmModel<f32>, tip: &Pose<f32>, q: &[f32; 7], point: [f32; 3], yaw: f32) -> String {
    let down = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), core::f32::consts::PI);
    let goal = Pose::from_parts(nalgebra::Translation3::from(Vector3::from(point)), down);
    let height = goal.translation.vector.z + 0.10;
    let mut pre = goal;
    pre.translation.vector.z = height;
    let v = tip.translation.vector;
    let top = pose(*tip.rotation.matrix(), Vector3::new(v.x, v.y, v.z.max(height)));
    let s = |p: &Pose<f32>, from: &[f32; 7]| match arm.solve_nearest(p, ToolFrame::Fingertips, from) {
        Ok(sol) if sol.within_limits => Ok(sol.q),
        Ok(_) => Err("lim"),
        Err(_) => Err("err"),
    };
    let direct = s(&goal, q).map(|g| g[3]);
    let top_r = s(&top, q);
    let pre_r = s(&pre, q);
    let goal_r = pre_r.and_then(|qp| s(&goal, &qp));
    format!(
        "direct {} top {} pre {} goal {} elbow {}",
        direct.map_or_else(|e| e.to_string(), |e| format!("ok(e{e:.2})")),
        top_r.map_or_else(|e| e, |_| "ok"),
        pre_r.map_or_else(|e| e, |_| "ok"),
        goal_r.map_or_else(|e| e, |_| "ok"),
        goal_r.map_or(f32::NAN, |g| g[3])
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).expect("bundle");
    let seed: u64 = args[2].parse().expect("seed");
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let near: f32 = args.get(4).and_then(|a| a.parse().ok()).unwrap_or(0.10);
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    let mut env = TaskEnv::shipped(TaskId::BoxTransport, fidelity).expect("env");
    env.reset(seed);
    let w = env.world_mut();
    let arms = [ArmModel::new(&marc_ik::LEFT_ARM).unwrap(), ArmModel::new(&marc_ik::RIGHT_ARM).unwrap()];
    for k in 0..400u32 {
        let f = sensor_frame(w, k + 1);
        let cmd = c.step(&f);
        if cmd.status.phases != [0, 0] {
            println!("t {:.2} phases {:?}", w.time_s(), cmd.status.phases);
            return;
        }
        let bar_yaw = yaw_of(f.objects[0].rotation);
        let mut lines = Vec::new();
        let mut any = false;
        for (a, model) in arms.iter().enumerate() {
            let q = f.arm_q[a];
            let tip: Pose<f32> = model.frames(&q).tool(ToolFrame::Fingertips);
            let d = (tip.translation.vector - Vector3::from(f.targets[a])).norm();
            any |= d < near;
            let x = tip.rotation.matrix().column(0).into_owned();
            let cur = x.y.atan2(x.x);
            let off = |y: f32| (y - cur).rem_euclid(core::f32::consts::TAU);
            let off = |y: f32| off(y).min(core::f32::consts::TAU - off(y));
            let (y1, y2) = if off(bar_yaw) <= off(bar_yaw + core::f32::consts::PI) {
                (bar_yaw, bar_yaw + core::f32::consts::PI)
            } else {
                (bar_yaw + core::f32::consts::PI, bar_yaw)
            };
            lines.push(format!(
                "  {} d {d:.3} q {:.2?}\n     near-yaw: {}\n     far-yaw:  {}",
                ["L", "R"][a],
                q,
                check(model, &tip, &q, f.targets[a], y1),
                check(model, &tip, &q, f.targets[a], y2)
            ));
        }
        // The smallest shift of both handles towards the base (horizontally, along the line
        // from their midpoint to the base origin) at which both full checks pass.
        let mid = (Vector3::from(f.targets[0]) + Vector3::from(f.targets[1])) * 0.5;
        let dir = Vector3::new(-mid.x, -mid.y, 0.0).normalize();
        let mut need = f32::NAN;
        for i in 0..40 {
            let dx = i as f32 * 0.01;
            let ok = arms.iter().enumerate().all(|(a, model)| {
                let q = f.arm_q[a];
                let tip: Pose<f32> = model.frames(&q).tool(ToolFrame::Fingertips);
                let p = Vector3::from(f.targets[a]) + dir * dx;
                [bar_yaw, bar_yaw + core::f32::consts::PI].iter().any(|&y| {
                    check(model, &tip, &q, [p.x, p.y, p.z], y).ends_with(|c: char| c.is_ascii_digit())
                        && check(model, &tip, &q, [p.x, p.y, p.z], y)
                            .rsplit(' ')
                            .next()
                            .and_then(|e| e.parse::<f32>().ok())
                            .is_some_and(|e| e.abs() >= 0.5)
                })
            });
            if ok {
                need = dx;
                break;
            }
        }
        lines.push(format!("  shift needed {need:.2} m; mid {:.2?} dir {:.2?}", mid, dir));
        if any && k % 2 == 0 {
            println!("t {:.2}\n{}", w.time_s(), lines.join("\n"));
            let tz: Vec<String> = (0..2)
                .map(|a| {
                    let tip: Pose<f32> = arms[a].frames(&f.arm_q[a]).tool(ToolFrame::Fingertips);
                    format!("{:.3}", tip.translation.vector.z - f.targets[a][2])
                })
                .collect();
            let b = w.robot().base;
            println!(
                "  dz {} filt int {} smallest {:.3} active {} qdot {:.2?} / {:.2?} wheels {:.2?} base [{:.2} {:.2} {:.2}]",
                tz.join("/"),
                cmd.status.intervened,
                cmd.status.smallest_distance_m,
                cmd.status.active_constraints,
                cmd.arm_qdot[0],
                f.arm_qdot[0],
                cmd.wheels,
                b[0],
                b[1],
                b[2]
            );
        }
        w.set_command(world_command(&cmd));
        w.advance(CONTROL_DT_S);
    }
}
