//! Task 4 with the controller in the loop, per episode: the phase timeline of both arms, when
//! each gripper captured the box, the tips' distances to their handles as each arm left
//! Approach, the box's travel, contacts, and the outcome (a debugging aid).
//! Args: bundle episodes [dynamic] [nofilter] [first_seed] [verbose]
use marc_controller::Controller;
use marc_controller::task::TaskId;
use marc_sim::env::TaskEnv;
use marc_sim::eval::{sensor_frame, world_command};
use marc_sim::outcome::Monitor;
use marc_sim::world::{CONTROL_DT_S, Fidelity};

const NAMES: [&str; 12] =
    ["App", "Grasp", "Trans", "Place", "Rel", "HandO", "Recv", "Await", "Lift", "Done", "HOLD", "Retr"];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).expect("bundle");
    let episodes: u64 = args[2].parse().expect("episodes");
    let fidelity = if args.iter().any(|a| a == "dynamic") { Fidelity::Dynamic } else { Fidelity::Kinematic };
    let first: u64 = args.iter().skip(3).find_map(|a| a.parse().ok()).unwrap_or(1_000_000);
    let verbose = args.iter().any(|a| a == "verbose");
    let mut c = Controller::from_bytes(&bytes).expect("bundle ok");
    c.set_filter_enabled(!args.iter().any(|a| a == "nofilter"));
    let mut env = TaskEnv::shipped(TaskId::BoxTransport, fidelity).expect("env");
    let mut ok = 0;
    for e in 0..episodes {
        let seed = first + e;
        env.reset(seed);
        let w = env.world_mut();
        c.reset();
        let mut monitor = Monitor::new(w);
        let start = w.objects()[0].pose.translation.vector;
        let mut events: Vec<String> = Vec::new();
        let mut phases = [0u8; 2];
        let mut held = [false; 2];
        let mut faults = 0u32;
        let mut contact = [false; 3];
        for k in 0..1000u32 {
            let f = sensor_frame(w, k + 1);
            let cmd = c.step(&f);
            if cmd.status.faults.0 != 0 && faults == 0 {
                faults = cmd.status.faults.0;
                events.push(format!("{:.2} fault {:#x}", w.time_s(), faults));
            }
            for arm in 0..2 {
                let p = cmd.status.phases[arm];
                if p != phases[arm] {
                    let d = w
                        .target_position(arm)
                        .map_or(-1.0, |t| (w.tools().fingertips[arm].translation.vector - t.coords).norm());
                    events.push(format!(
                        "{:.2} {}:{}->{} d{:.3}",
                        w.time_s(),
                        ["L", "R"][arm],
                        NAMES[phases[arm] as usize],
                        NAMES[p as usize],
                        d
                    ));
                    phases[arm] = p;
                }
            }
            w.set_command(world_command(&cmd));
            w.advance(CONTROL_DT_S);
            monitor.observe(w);
            for arm in 0..2 {
                let h = w.held_by(arm) == Some(0);
                if h != held[arm] {
                    events.push(format!(
                        "{:.2} {} {}",
                        w.time_s(),
                        ["L", "R"][arm],
                        if h { "CAP" } else { "LOST" }
                    ));
                    held[arm] = h;
                }
            }
            if verbose && k % 20 == 0 {
                let d: Vec<String> = (0..2)
                    .map(|a| {
                        let t = w.target_position(a).unwrap();
                        format!("{:.3}", (w.tools().fingertips[a].translation.vector - t.coords).norm())
                    })
                    .collect();
                let b = w.robot().base;
                events.push(format!(
                    "{:.1} d {} base [{:.2} {:.2} {:.2}]",
                    w.time_s(),
                    d.join("/"),
                    b[0],
                    b[1],
                    b[2]
                ));
            }
            let ct = w.contacts();
            let now = [ct.arm_object[0], ct.arm_object[1], ct.base_object];
            for (i, (&n, b)) in now.iter().zip(contact.iter_mut()).enumerate() {
                if n && !*b && verbose {
                    let o = w.objects()[0].pose.translation.vector - start;
                    events.push(format!(
                        "{:.2} hit{} box moved [{:.3} {:.3} {:.3}]",
                        w.time_s(),
                        ["L", "R", "base"][i],
                        o.x,
                        o.y,
                        o.z
                    ));
                }
                *b = n;
            }
            if monitor.finished(w) {
                break;
            }
        }
        let out = monitor.outcome(w);
        if out.complete() {
            ok += 1;
        }
        let o = w.objects()[0].pose;
        let m = o.rotation.matrix();
        let moved = o.translation.vector - start;
        let base = w.robot().base;
        println!(
            "seed {seed} {} t {:.1} box moved [{:.3} {:.3} {:.3}] tilt {:.2} base [{:.2} {:.2} {:.2}] boxstart [{:.2} {:.2}] objcol {:?} basecol {} self {}",
            if out.complete() { "OK  " } else { "FAIL" },
            out.time_s,
            moved.x,
            moved.y,
            moved.z,
            m[(2, 2)].clamp(-1.0, 1.0).acos(),
            base[0],
            base[1],
            base[2],
            start.x,
            start.y,
            out.object_collisions,
            out.base_collisions,
            out.self_collisions
        );
        println!("    {}", events.join(" | "));
    }
    println!("success {ok} / {episodes}");
}
