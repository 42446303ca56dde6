//! Lists the episodes an evaluation failed, with where each arm's object ended (a debugging
//! aid). Args: task bundle episodes [dynamic] [nofilter]
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::run_episode;
use marc_sim::world::Fidelity;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let task = TaskId::from_name(&args[1]).expect("task");
    let bytes = std::fs::read(&args[2]).expect("bundle");
    let episodes: u64 = args[3].parse().expect("episodes");
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    c.set_filter_enabled(!args.iter().any(|a| a == "nofilter"));
    let mut env = TaskEnv::shipped(task, fidelity).expect("env");
    for e in 0..episodes {
        let seed = 1_000_000 + e;
        env.reset(seed);
        let w = env.world_mut();
        let (out, stats) = run_episode(w, &mut c, 10.0);
        if !out.complete() {
            let ends: Vec<String> = (0..w.objects().len().min(2))
                .map(|i| {
                    let o = w.objects()[i].pose;
                    let t = w
                        .target_position(i)
                        .map(|t| (o.translation.vector - t.coords).norm())
                        .unwrap_or(-1.0);
                    let m = o.rotation.matrix();
                    format!(
                        "obj{i} off {:.3} m tilt {:.2} yaw {:.2}",
                        t,
                        m[(2, 2)].acos(),
                        m[(1, 0)].atan2(m[(0, 0)])
                    )
                })
                .collect();
            println!(
                "seed {seed} t {:.1} picked {:?} placed {:?} ik_fail {} {}",
                out.time_s,
                out.picked,
                out.placed,
                stats.ik_failures,
                ends.join(", ")
            );
        }
    }
}
