//! Task 3 with the controller in the loop: the right arm's Receive phase, cycle by cycle
//! (every 10th): fingertips to the bolt's centre, the filter's smallest pair distance, active
//! constraints and pairs, and the right arm's joints nearest their limits (a debugging aid).
//! Args: bundle seed [dynamic] [nofilter]
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{sensor_frame, world_command};
use marc_sim::world::{CONTROL_DT_S, Fidelity};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).expect("bundle");
    let seed: u64 = args[2].parse().expect("seed");
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    c.set_filter_enabled(!args.iter().any(|a| a == "nofilter"));
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let mut env = TaskEnv::shipped(TaskId::BoltHandover, fidelity).expect("env");
    env.reset(seed);
    let w = env.world_mut();
    for k in 0..1000u32 {
        let f = sensor_frame(w, k + 1);
        let cmd = c.step(&f);
        let s = cmd.status;
        if s.phases[1] == 6 && k % 10 == 0 {
            let tip = w.tools().fingertips[1].translation.vector;
            let bolt = w.objects()[0].pose.translation.vector;
            let q = w.robot().arm_q[1];
            let arm = &w.geometry().arms()[1];
            let (lo, hi) = (arm.lower_limits(), arm.upper_limits());
            let margin: Vec<String> =
                (0..7).map(|j| format!("{:.2}", (q[j] - lo[j]).min(hi[j] - q[j]))).collect();
            println!(
                "t {:.2} tipR {:.3?} d bolt {:.3} smallest {:.3} active {} pairs {} outcome {} limit margins {}",
                w.time_s(),
                tip.as_slice(),
                (tip - bolt).norm(),
                s.smallest_distance_m,
                s.active_constraints,
                s.pairs_in_qp,
                s.filter_outcome,
                margin.join(" ")
            );
        }
        w.set_command(world_command(&cmd));
        w.advance(CONTROL_DT_S);
    }
}
