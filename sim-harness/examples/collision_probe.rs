//! Prints when and where the scripted expert's arms touch (a debugging aid).
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::expert::Expert;
use marc_sim::world::{CONTROL_DT_S, Fidelity};
fn main() {
    let task = TaskId::from_name(&std::env::args().nth(1).unwrap_or("beam-plate".into())).expect("task");
    let seed: u64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let mut env = TaskEnv::shipped(task, Fidelity::Dynamic).expect("env");
    env.reset(seed);
    let world = env.world_mut();
    let mut expert = Expert::new(world);
    for k in 0..1500 {
        let c = expert.control(world);
        world.set_command(c);
        world.advance(CONTROL_DT_S);
        if k % 10 == 0 {
            let pairs = world.self_collision_pairs();
            let c = world.contacts();
            if !pairs.is_empty() || c.arm_object.iter().any(|&x| x) {
                println!(
                    "t {:.2}: self {:?} object {:?} held {:?}",
                    world.time_s(),
                    pairs,
                    c.arm_object,
                    [world.held_by(0), world.held_by(1)]
                );
            }
        }
    }
}
