//! Prints every failed episode of the scripted expert (a debugging aid: `marc expert` prints
//! the table).
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::expert::Expert;
use marc_sim::world::Fidelity;
fn main() {
    let fidelity = Fidelity::from_name(&std::env::args().nth(1).unwrap_or("dynamic".into()))
        .unwrap_or(Fidelity::Dynamic);
    let n: u64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    for task in TaskId::ALL {
        let mut env = TaskEnv::shipped(task, fidelity).expect("env");
        let mut ok = 0;
        for seed in 0..n {
            env.reset(seed);
            let (o, e) = Expert::run(env.world_mut(), 20.0);
            if o.complete() && o.self_collisions == 0 {
                ok += 1
            } else {
                println!("{task} seed {seed}: {o:?} ik failures {}", e.ik_failures());
            }
        }
        println!("{task}: {ok}/{n}");
    }
}
