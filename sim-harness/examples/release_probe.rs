//! Traces one arm's object around its release, period by period (a debugging aid).
//! Args: task bundle seed arm [dynamic]. `FRAME_AT_PHASE=<code>` also prints, in full, the sensor
//! frame of the cycle in which the arm enters that phase.
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{sensor_frame, world_command};
use marc_sim::world::{CONTROL_DT_S, Fidelity};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let task = TaskId::from_name(&args[1]).expect("task");
    let bytes = std::fs::read(&args[2]).expect("bundle");
    let seed: u64 = args[3].parse().expect("seed");
    let arm: usize = args[4].parse().expect("arm");
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    let mut env = TaskEnv::shipped(task, fidelity).expect("env");
    env.reset(seed);
    let w = env.world_mut();
    let mut released_at = None;
    let frame_at: Option<u8> = std::env::var("FRAME_AT_PHASE").ok().and_then(|v| v.parse().ok());
    let mut frame_printed = false;
    for k in 0..1000u32 {
        let f = sensor_frame(w, k + 1);
        let cmd = c.step(&f);
        let phase = cmd.status.phases[arm];
        if frame_at == Some(phase) && !frame_printed {
            frame_printed = true;
            println!("frame at cycle {k}: {f:?}");
        }
        if phase >= 3 && released_at.is_none() {
            released_at = Some(k);
        }
        let every: u32 = std::env::var("EVERY").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
        if (every > 0 && k % every == 0) || (every == 0 && released_at.is_some_and(|r| k < r + 200)) {
            let i = arm.min(w.objects().len() - 1);
            let o = w.objects()[i].pose;
            let tip = w.tools().fingertips[arm].translation.vector;
            let other = w.tools().fingertips[1 - arm].translation.vector;
            println!(
                "t {:.2} meas {:.3} ph {:?} grip {:?} obj [{:.3} {:.3} {:.3}] tilt {:.3} tip [{:.3} {:.3} {:.3}] other [{:.3} {:.3} {:.3}] contacts {:?} q {:.2?} qd {:.2?} dmin {:.3} int {}",
                w.time_s(),
                f.arm_qdot[arm].iter().fold(0.0f32, |m, v| m.max(v.abs())),
                cmd.status.phases,
                cmd.gripper_closed,
                o.translation.x,
                o.translation.y,
                o.translation.z,
                o.rotation.matrix()[(2, 2)].acos(),
                tip.x,
                tip.y,
                tip.z,
                other.x,
                other.y,
                other.z,
                w.contacts(),
                f.arm_q[arm],
                cmd.arm_qdot[arm],
                cmd.status.smallest_distance_m,
                cmd.status.intervened
            );
        }
        w.set_command(world_command(&cmd));
        w.advance(CONTROL_DT_S);
    }
}
