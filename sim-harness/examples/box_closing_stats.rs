//! Task 4 with the controller in the loop: per episode, whether the base closed in on the
//! handles (`Controller::box_closing`), for how long, and the outcome (a debugging aid).
//! Args: bundle episodes [dynamic] [first_seed]
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{sensor_frame, world_command};
use marc_sim::outcome::Monitor;
use marc_sim::world::{CONTROL_DT_S, Fidelity};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).expect("bundle");
    let episodes: u64 = args[2].parse().expect("episodes");
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let first: u64 = args.iter().skip(3).find_map(|a| a.parse().ok()).unwrap_or(1_000_000);
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    let mut env = TaskEnv::shipped(TaskId::BoxTransport, fidelity).expect("env");
    let (mut closed, mut ok, mut longest) = (0, 0, 0u32);
    let mut hist = [0u32; 12];
    for e in 0..episodes {
        let seed = first + e;
        env.reset(seed);
        let w = env.world_mut();
        c.reset();
        let mut monitor = Monitor::new(w);
        let mut cycles = 0u32;
        for k in 0..1000u32 {
            let cmd = c.step(&sensor_frame(w, k + 1));
            cycles += c.box_closing() as u32;
            w.set_command(world_command(&cmd));
            w.advance(CONTROL_DT_S);
            monitor.observe(w);
            if monitor.finished(w) {
                break;
            }
        }
        let out = monitor.outcome(w);
        ok += out.complete() as u32;
        if cycles > 0 {
            closed += 1;
            longest = longest.max(cycles);
            hist[((cycles / 50) as usize).min(11)] += 1;
            if !out.complete() {
                println!("seed {seed} closed {:.2} s FAIL", cycles as f32 * CONTROL_DT_S as f32);
            }
        }
    }
    println!(
        "success {ok} / {episodes}; closed in {closed} episodes, longest {:.2} s; per 0.5 s: {hist:?}",
        longest as f32 * CONTROL_DT_S as f32
    );
}
