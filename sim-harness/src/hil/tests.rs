//! The lockstep runner against `marc eval`'s loop: same commands, bit for bit, in process and
//! over loopback TCP; errors that name the peer.

use std::net::{Ipv4Addr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::time::Duration;

use marc_controller::Controller;
use marc_controller::task::TaskId;

use super::{HilError, InProcess, Lockstep, TcpLink, run_episode, serve};
use crate::env::TaskEnv;
use crate::world::Fidelity;

const TASK: TaskId = TaskId::BoltPickPlace;
const SEED: u64 = 1_000_000;
/// Simulated seconds: long enough for the policies to decide several times.
const MAX_S: f64 = 0.3;

fn bundle() -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../policy-export/bundles")
        .join(format!("{}.bundle", TASK.name()));
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn eval_hash(bytes: &[u8]) -> u64 {
    let mut env = TaskEnv::shipped(TASK, Fidelity::Kinematic).expect("env");
    env.reset(SEED);
    let mut controller = Controller::from_bytes(bytes).expect("bundle");
    crate::eval::run_episode(env.world_mut(), &mut controller, MAX_S).1.command_hash
}

fn hil_hash<L: super::Link>(lockstep: &mut Lockstep<L>) -> u64 {
    let mut env = TaskEnv::shipped(TASK, Fidelity::Kinematic).expect("env");
    env.reset(SEED);
    run_episode(env.world_mut(), lockstep, MAX_S).expect("hil episode").1.command_hash
}

#[test]
fn in_process_lockstep_commands_the_same_bits_as_eval() {
    let bytes = bundle();
    let expected = eval_hash(&bytes);
    let mut lockstep = Lockstep::new(InProcess::new(Controller::from_bytes(&bytes).expect("bundle")));
    // Twice on one link: the reset frames make the second run the first one again.
    assert_eq!(hil_hash(&mut lockstep), expected);
    assert_eq!(hil_hash(&mut lockstep), expected);
    let f = lockstep.figures();
    let cycles = f.round_trip_ns.len() as u64;
    assert_eq!(cycles, 2 * (MAX_S / crate::world::CONTROL_DT_S).ceil() as u64, "no early end in 0.3 s");
    // Two resets per episode and a sensor frame per cycle, each answered, nothing dropped.
    assert_eq!(f.sent, cycles + 4);
    assert_eq!(u64::from(f.received.decoded), cycles + 4);
    assert_eq!((f.received.total_dropped(), f.received.missing, f.received.out_of_order), (0, 0, 0));
    assert_eq!((f.stale_commands, f.unexpected), (0, 0));
    let controller_side = lockstep.link().controller_stats();
    assert_eq!(u64::from(controller_side.decoded), cycles + 4);
}

#[test]
fn tcp_lockstep_to_a_serving_thread_commands_the_same_bits_as_eval() {
    let bytes = bundle();
    let expected = eval_hash(&bytes);
    let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).expect("bind");
    let addr = listener.local_addr().expect("address");
    let server_bytes = bytes.clone();
    let server = std::thread::spawn(move || {
        let mut controller = Controller::from_bytes(&server_bytes).expect("bundle");
        let (mut stream, _) = listener.accept().expect("accept");
        serve(&mut controller, &mut stream).expect("serve")
    });
    let link = TcpLink::connect(addr, Duration::from_secs(5)).expect("connect");
    let mut lockstep = Lockstep::new(link);
    assert_eq!(hil_hash(&mut lockstep), expected);
    let sent = lockstep.figures().sent;
    drop(lockstep);
    let served = server.join().expect("server thread");
    assert_eq!(u64::from(served.decoded), sent, "the server decoded every frame sent");
}

#[test]
fn a_silent_peer_times_out_naming_its_address() {
    let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).expect("bind");
    let addr = listener.local_addr().expect("address");
    let link = TcpLink::connect(addr, Duration::from_secs(5)).expect("connect");
    let mut lockstep = Lockstep::new(link).with_timeout(Duration::from_millis(50));
    let err = lockstep.reset().expect_err("nobody answers");
    assert!(matches!(err, HilError::Timeout { .. }), "{err}");
    assert!(err.to_string().contains(&addr.to_string()), "{err}");
}

#[test]
fn a_refused_connection_names_the_address() {
    // Bound and dropped: nothing listens there now.
    let addr: SocketAddr =
        TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).and_then(|l| l.local_addr()).expect("port");
    let err = TcpLink::connect(addr, Duration::from_secs(5)).err().expect("refused");
    assert!(err.to_string().contains(&format!("connecting to {addr}")), "{err}");
}
