//! Controller-in-the-loop episodes of a task: when a self-collision starts, the phases and the
//! touching pairs (a debugging aid). Args: task bundle episodes [dynamic]
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{sensor_frame, world_command};
use marc_sim::world::{CONTROL_DT_S, Fidelity};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let task = TaskId::from_name(&args[1]).expect("task");
    let bytes = std::fs::read(&args[2]).expect("bundle");
    let episodes: u64 = args[3].parse().expect("episodes");
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    let mut env = TaskEnv::shipped(task, fidelity).expect("env");
    for e in 0..episodes {
        let seed = 1_000_000 + e;
        env.reset(seed);
        c.reset();
        let w = env.world_mut();
        let mut touching = false;
        for k in 0..1000u32 {
            let cmd = c.step(&sensor_frame(w, k + 1));
            w.set_command(world_command(&cmd));
            w.advance(CONTROL_DT_S);
            let pairs = w.self_collision_pairs();
            if !pairs.is_empty() && !touching {
                println!(
                    "seed {seed} t {:.2} phases {:?} pairs {:?} held {:?}",
                    w.time_s(),
                    cmd.status.phases,
                    pairs,
                    [w.held_by(0), w.held_by(1)]
                );
            }
            touching = !pairs.is_empty();
        }
    }
}
