//! Wire benchmarks: encoding and streaming-decoding one sensor and one command frame
//! (`controller/WIRE.md`: header, postcard, CRC-32, COBS), and the round trip of a sensor frame
//! over loopback TCP to a controller serving in another thread and back (`marc hil --target
//! host`'s link: encode, send, the controller's decode, `Controller::step`, encode, receive,
//! decode). Prints a Markdown table of medians.
//!
//! Run: `cargo bench --bench wire` (add `-- --quick` for a shorter run).

use std::hint::black_box;
use std::net::TcpListener;
use std::time::Duration;

use criterion::Criterion;
use marc_controller::selftest;
use marc_controller::wire::{
    COMMAND_MAX_ENCODED_LEN, Decoder, MAX_ENCODED_LEN, SENSOR_MAX_ENCODED_LEN, encode_command, encode_sensor,
};
use marc_controller::{CommandFrame, Controller};
use marc_sim::hil::{Link, TcpLink, serve};

mod support;
use support::median_table;

const TWO_ARM: &[u8] = include_bytes!("../controller/tests/data/golden-bolt-pick-place.bundle");

fn main() {
    let controller = Controller::from_bytes(TWO_ARM).expect("golden bundle");
    let left = marc_controller::ik::ArmModel::new(&marc_controller::ik::LEFT_ARM).expect("left arm");
    let sensor = selftest::first_frame(controller.task(), &left);
    let mut stepper = controller.clone();
    let command: CommandFrame = stepper.step(&sensor);

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("wire");
    let mut out = [0u8; MAX_ENCODED_LEN];
    g.bench_function("encode_sensor", |b| {
        b.iter(|| encode_sensor(1, black_box(&sensor), &mut out).expect("fits"))
    });
    g.bench_function("encode_command", |b| {
        b.iter(|| encode_command(1, black_box(&command), &mut out).expect("fits"))
    });
    let mut sensor_bytes = [0u8; SENSOR_MAX_ENCODED_LEN];
    let n_sensor = encode_sensor(1, &sensor, &mut sensor_bytes).expect("fits");
    let mut command_bytes = [0u8; COMMAND_MAX_ENCODED_LEN];
    let n_command = encode_command(1, &command, &mut command_bytes).expect("fits");
    let mut decoder = Decoder::new();
    let mut decode = |bytes: &[u8]| {
        let mut frames = 0u32;
        decoder.push_bytes(black_box(bytes), |f| frames += u32::from(f.is_ok()));
        assert_eq!(frames, 1);
    };
    g.bench_function("decode_sensor", |b| b.iter(|| decode(&sensor_bytes[..n_sensor])));
    g.bench_function("decode_command", |b| b.iter(|| decode(&command_bytes[..n_command])));

    // The controller in another thread, served over loopback TCP; the same state every period
    // (sequence and time advance, so every frame is a full control cycle).
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = listener.local_addr().expect("address");
    let server = std::thread::spawn(move || {
        let mut controller = Controller::from_bytes(TWO_ARM).expect("golden bundle");
        let (mut stream, _) = listener.accept().expect("accept");
        serve(&mut controller, &mut stream).expect("serve");
    });
    let mut link = TcpLink::connect(addr, Duration::from_secs(5)).expect("connect");
    let mut buf = [0u8; 4096];
    let mut client = Decoder::new();
    let mut sequence = 0u32;
    let mut frame = sensor;
    g.bench_function("round_trip_tcp", |b| {
        b.iter(|| {
            sequence = sequence.wrapping_add(1);
            frame.sequence = frame.sequence.wrapping_add(1);
            frame.timestamp_us += 10_000;
            let n = encode_sensor(sequence, &frame, &mut out).expect("fits");
            link.send(&out[..n]).expect("send");
            let mut answered = false;
            while !answered {
                let got = link.recv(&mut buf, Duration::from_secs(5)).expect("receive");
                assert!(got > 0, "no answer");
                client.push_bytes(&buf[..got], |f| answered |= f.is_ok());
            }
        })
    });
    g.finish();
    drop(link);
    server.join().expect("server");
    c.final_summary();

    median_table(
        "wire",
        &[
            ("encode_sensor", "encode a sensor frame (header, postcard, CRC-32, COBS)"),
            ("encode_command", "encode a command frame"),
            ("decode_sensor", "stream-decode a sensor frame, byte by byte"),
            ("decode_command", "stream-decode a command frame"),
            ("round_trip_tcp", "sensor frame to a controller over loopback TCP and its answer back"),
        ],
        None,
    );
}
