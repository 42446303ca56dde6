use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::expert::Expert;
use marc_sim::world::Fidelity;
fn main() {
    let fidelity = Fidelity::from_name(&std::env::args().nth(1).unwrap_or("kinematic".into())).unwrap();
    for task in TaskId::ALL {
        let mut env = TaskEnv::shipped(task, fidelity).unwrap();
        let mut ok = 0;
        let n = 20;
        for seed in 0..n {
            env.reset(seed);
            let (o, e) = Expert::run(env.world_mut(), 20.0);
            if o.complete() {
                ok += 1
            } else if seed < 3 {
                println!("{task} seed {seed}: {o:?} ik_fail {}", e.ik_failures());
            }
        }
        println!("{task}: {ok}/{n}");
    }
}
