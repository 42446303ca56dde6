//! Task 4: at the first IK failure of an episode, recomputes the grasp line's first pose and
//! its IK from the frame (a debugging aid). Args: bundle seed [dynamic]
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_controller::task::predicates::{bar_grasp_rotation, yaw_of};
use marc_ik::pose::Pose;
use marc_ik::{ArmModel, ToolFrame};
use marc_sim::env::TaskEnv;
use marc_sim::eval::{sensor_frame, world_command};
use marc_sim::world::{CONTROL_DT_S, Fidelity};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).expect("bundle");
    let seed: u64 = args[2].parse().expect("seed");
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    let mut env = TaskEnv::shipped(TaskId::BoxTransport, fidelity).expect("env");
    env.reset(seed);
    let w = env.world_mut();
    let arms = [ArmModel::new(&marc_ik::LEFT_ARM).unwrap(), ArmModel::new(&marc_ik::RIGHT_ARM).unwrap()];
    for k in 0..1000u32 {
        let f = sensor_frame(w, k + 1);
        let cmd = c.step(&f);
        for (arm, model) in arms.iter().enumerate() {
            if cmd.status.phases[arm] == 10 {
                let q = f.arm_q[arm];
                let fr = model.frames(&q);
                let tip: Pose<f32> = fr.tool(ToolFrame::Fingertips);
                let x = tip.rotation.matrix().column(0).into_owned();
                let down = bar_grasp_rotation(yaw_of(f.objects[0].rotation), x.y.atan2(x.x));
                let goal = Pose::from_parts(
                    nalgebra::Translation3::from(nalgebra::Vector3::from(f.targets[arm])),
                    down,
                );
                let len = (goal.translation.vector - tip.translation.vector).norm();
                let cycles = (len / 0.001).ceil();
                let rel = tip.rotation.inverse() * goal.rotation;
                println!(
                    "t {:.2} arm {arm} q {:.3?} len {len:.3} cycles {cycles} rot {:.3} rad",
                    w.time_s(),
                    q,
                    rel.angle()
                );
                println!("  lo {:.3?}\n  hi {:.3?}", model.lower_limits(), model.upper_limits());
                for s in [1.0 / cycles, 0.5, 1.0] {
                    let g = marc_ik::path::interpolate_pose(&tip, &goal, s);
                    let r = model.solve_nearest(&g, ToolFrame::Fingertips, &q);
                    match r {
                        Ok(sol) => println!("  s {s:.3}: within {} q {:.3?}", sol.within_limits, sol.q),
                        Err(e) => println!("  s {s:.3}: err {e:?}"),
                    }
                }
                let g = marc_ik::path::interpolate_pose(&tip, &tip, 0.0);
                println!(
                    "  self: {:?}",
                    model.solve_nearest(&g, ToolFrame::Fingertips, &q).map(|s| s.within_limits)
                );
                return;
            }
        }
        w.set_command(world_command(&cmd));
        w.advance(CONTROL_DT_S);
    }
}
