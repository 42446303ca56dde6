//! One controller-in-the-loop episode, printed phase by phase (a debugging aid).
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{sensor_frame, world_command};
use marc_sim::world::{CONTROL_DT_S, Fidelity};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let task = TaskId::from_name(&args[1]).expect("task");
    let bytes = std::fs::read(&args[2]).expect("bundle");
    let filter = args.get(3).is_none_or(|a| a != "nofilter");
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    c.set_filter_enabled(filter);
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let mut env = TaskEnv::shipped(task, fidelity).expect("env");
    let seed: u64 =
        args.iter().find_map(|a| a.strip_prefix("seed=").and_then(|v| v.parse().ok())).unwrap_or(1_000_003);
    env.reset(seed);
    let w = env.world_mut();
    let mut last = [255u8; 2];
    for k in 0..1000u32 {
        let f = sensor_frame(w, k + 1);
        let cmd = c.step(&f);
        if cmd.status.phases != last {
            last = cmd.status.phases;
            let arm: usize = if args.iter().any(|a| a == "right") { 1 } else { 0 };
            let o = w.objects()[arm.min(w.objects().len() - 1)].pose;
            let t = w.target_position(arm).unwrap();
            println!(
                "t {:.2} phases {:?} faults {:#x} intervened {} tip0 {:?} obj0 {:?} tgt0 {:?} tilt0 {:.3} held {:?}",
                w.time_s(),
                cmd.status.phases,
                cmd.status.faults.0,
                cmd.status.intervened,
                w.tools().fingertips[arm].translation.vector.as_slice(),
                o.translation.vector.as_slice(),
                t.coords.as_slice(),
                o.rotation.matrix()[(2, 2)].acos(),
                [w.held_by(0), w.held_by(1)]
            );
        }
        w.set_command(world_command(&cmd));
        w.advance(CONTROL_DT_S);
    }
}
