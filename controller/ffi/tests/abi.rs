//! The C ABI from Rust: the golden 10k-cycle hashes through `marc_controller_step` (the stream
//! driven the way `examples/golden.c` drives it), the shipped bundles against the Rust run, and
//! NULL, misaligned, too-small, overlapping, uninitialised and garbage arguments, each of which
//! must give its error code and touch nothing.
#![allow(unsafe_code)] // calling the extern "C" functions is the point
#![allow(clippy::undocumented_unsafe_blocks)] // each call's argument is the test's subject

use core::ffi::CStr;
use core::ptr;

use marc_controller::selftest::{self, FNV64_START, fnv1a64};
use marc_controller::{Controller, ik};
use marc_controller_ffi::*;

#[path = "../../../tests/support/seeded_rng.rs"]
mod seeded_rng;
use seeded_rng::Rng;

/// The committed golden bundles (the ones `golden_10k_cycle_hash` in
/// `controller/tests/controller_step.rs` hashes) and their asserted hashes.
const GOLDEN: [(&str, u64); 2] = [
    ("golden-bolt-pick-place.bundle", 0xce5c_3389_3a3b_e301),
    ("golden-box-transport.bundle", 0x91d2_3e03_8f27_77c2),
];

fn bundle(path: &str) -> Vec<u8> {
    let full = format!("{}/../{path}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(&full).unwrap_or_else(|e| panic!("{full}: {e}"))
}

/// Storage with the controller's alignment, `extra` bytes longer than it needs.
struct Storage {
    words: Vec<u128>,
}

impl Storage {
    fn new(extra: usize) -> Self {
        assert!(marc_controller_storage_align() <= align_of::<u128>());
        let bytes = marc_controller_storage_size() + extra;
        Storage { words: vec![0; bytes.div_ceil(16) + 1] }
    }
    fn ptr(&mut self) -> *mut core::ffi::c_void {
        self.words.as_mut_ptr().cast()
    }
    fn len(&self) -> usize {
        self.words.len() * 16
    }
}

fn init(storage: &mut Storage, bytes: &[u8]) -> *mut MarcController {
    let mut c = ptr::null_mut();
    let s =
        unsafe { marc_controller_init(storage.ptr(), storage.len(), bytes.as_ptr(), bytes.len(), &mut c) };
    assert_eq!(s, MarcStatus::Ok);
    assert_eq!(c.cast(), storage.ptr());
    c
}

/// `selftest::hash_command` over the C mirror, field by field as `examples/golden.c` does it.
fn hash_command(mut h: u64, c: &MarcCommandFrame) -> u64 {
    h = fnv1a64(h, &c.sequence.to_le_bytes());
    for v in c.arm_q_target.iter().flatten().chain(c.arm_qdot.iter().flatten()).chain(c.wheels.iter()) {
        h = fnv1a64(h, &v.to_bits().to_le_bytes());
    }
    let s = &c.status;
    h = fnv1a64(h, &[c.gripper_closed[0] as u8, c.gripper_closed[1] as u8, s.phases[0], s.phases[1]]);
    h = fnv1a64(
        h,
        &[s.policy_step as u8, s.filter_outcome, s.active_constraints, s.pairs_in_qp, s.intervened as u8],
    );
    h = fnv1a64(h, &s.iterations.to_le_bytes());
    h = fnv1a64(h, &s.smallest_distance_m.to_bits().to_le_bytes());
    fnv1a64(h, &s.faults.to_le_bytes())
}

/// The golden stream through the C ABI: what `examples/golden.c` does.
fn run_through_abi(c: *mut MarcController, cycles: u32) -> u64 {
    let mut frame = MarcSensorFrame::default();
    assert_eq!(unsafe { marc_selftest_first_frame(c, &mut frame) }, MarcStatus::Ok);
    let mut command = MarcCommandFrame::default();
    let mut h = FNV64_START;
    for k in 0..cycles {
        assert_eq!(unsafe { marc_selftest_update_targets(c, k, &mut frame) }, MarcStatus::Ok);
        let mut sent = frame;
        if k == MARC_SELFTEST_NAN_CYCLE {
            sent.arm_q[1][3] = f32::NAN;
        }
        if k == MARC_SELFTEST_REPEAT_CYCLE {
            sent.sequence = frame.sequence.saturating_sub(1);
        }
        assert_eq!(unsafe { marc_controller_step(c, &sent, &mut command) }, MarcStatus::Ok);
        h = hash_command(h, &command);
        frame.arm_q = command.arm_q_target;
        frame.arm_qdot = command.arm_qdot;
        frame.sequence = frame.sequence.wrapping_add(1);
        frame.timestamp_us = frame.timestamp_us.wrapping_add(MARC_SELFTEST_PERIOD_US);
    }
    h
}

#[test]
fn golden_10k_cycle_hash_through_the_c_abi() {
    for (name, expected) in GOLDEN {
        let bytes = bundle(&format!("tests/data/{name}"));
        let mut storage = Storage::new(0);
        let c = init(&mut storage, &bytes);
        let h = run_through_abi(c, MARC_SELFTEST_CYCLES);
        assert_eq!(h, expected, "{name}: {h:#018x}");
        // Reset gives the same run again.
        assert_eq!(unsafe { marc_controller_reset(c) }, MarcStatus::Ok);
        assert_eq!(run_through_abi(c, MARC_SELFTEST_CYCLES), expected, "{name} after reset");
    }
}

#[test]
fn shipped_bundles_give_the_rust_runs_hash() {
    // 2,000 cycles each: past the box task's target edits and the hand-overs to IK; the C
    // example runs all 10,000 of each in CI (check.sh).
    let left = ik::ArmModel::new(&ik::LEFT_ARM).expect("arm");
    for task in ["bolt-pick-place", "beam-plate", "bolt-handover", "box-transport"] {
        let bytes = bundle(&format!("../policy-export/bundles/{task}.bundle"));
        let mut rust = Controller::from_bytes(&bytes).expect("bundle");
        let expected = selftest::run(&mut rust, &left, 2000, MARC_SELFTEST_PERIOD_US);
        let mut storage = Storage::new(0);
        let c = init(&mut storage, &bytes);
        let mut code = 0;
        assert_eq!(unsafe { marc_controller_task(c, &mut code) }, MarcStatus::Ok);
        assert_eq!(code, task_code(rust.task()));
        assert_eq!(run_through_abi(c, 2000), expected, "{task}");
    }
}

#[test]
fn sizes_are_the_controllers() {
    let (size, align) = (marc_controller_storage_size(), marc_controller_storage_align());
    assert!(size >= size_of::<Controller<'static>>() && align >= align_of::<Controller<'static>>());
    assert!(align.is_power_of_two());
    println!("storage: {size} B, aligned to {align} B");
}

#[test]
fn init_refuses_bad_arguments() {
    let bytes = bundle("tests/data/golden-bolt-pick-place.bundle");
    let mut storage = Storage::new(64);
    let (s, n) = (storage.ptr(), storage.len());
    let mut c = ptr::dangling_mut::<MarcController>();
    let init =
        |s, n, b: *const u8, bl, c: *mut *mut MarcController| unsafe { marc_controller_init(s, n, b, bl, c) };

    // NULLs: the out pointer, the storage, the bundle.
    assert_eq!(init(s, n, bytes.as_ptr(), bytes.len(), ptr::null_mut()), MarcStatus::NullPointer);
    assert_eq!(init(ptr::null_mut(), n, bytes.as_ptr(), bytes.len(), &mut c), MarcStatus::NullPointer);
    assert!(c.is_null(), "the out pointer is cleared on an error");
    assert_eq!(init(s, n, ptr::null(), bytes.len(), &mut c), MarcStatus::NullPointer);
    assert_eq!(init(s, n, ptr::null(), 0, &mut c), MarcStatus::NullPointer);
    // Misaligned storage, a misaligned out pointer.
    let odd = unsafe { s.cast::<u8>().add(1) }.cast();
    assert_eq!(init(odd, n - 1, bytes.as_ptr(), bytes.len(), &mut c), MarcStatus::Misaligned);
    let mut outs = [0usize; 3];
    let odd_out = unsafe { outs.as_mut_ptr().cast::<u8>().add(1) }.cast();
    assert_eq!(init(s, n, bytes.as_ptr(), bytes.len(), odd_out), MarcStatus::Misaligned);
    assert_eq!(outs, [0; 3], "nothing written through a misaligned pointer");
    // Too small, by one byte and entirely.
    let need = marc_controller_storage_size();
    assert_eq!(init(s, need - 1, bytes.as_ptr(), bytes.len(), &mut c), MarcStatus::StorageTooSmall);
    assert_eq!(init(s, 0, bytes.as_ptr(), bytes.len(), &mut c), MarcStatus::StorageTooSmall);
    // A length no object can have; a bundle inside the storage.
    assert_eq!(init(s, n, bytes.as_ptr(), usize::MAX, &mut c), MarcStatus::BadLength);
    assert_eq!(init(s, n, s.cast::<u8>().cast_const(), 16, &mut c), MarcStatus::Overlap);
    // Bundles: empty, truncated, one flipped bit, random bytes, trailing bytes.
    assert_eq!(init(s, n, bytes.as_ptr(), 0, &mut c), MarcStatus::BundleTruncated);
    assert_eq!(init(s, n, bytes.as_ptr(), bytes.len() - 1, &mut c), MarcStatus::BundleTruncated);
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 0x10;
    assert_eq!(init(s, n, flipped.as_ptr(), flipped.len(), &mut c), MarcStatus::BundleCrcMismatch);
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(init(s, n, longer.as_ptr(), longer.len(), &mut c), MarcStatus::BundleTrailingBytes);
    let mut rng = Rng::new(0xFF1_0023);
    for len in [1, 7, 8, 64, 4096, bytes.len()] {
        let garbage: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
        let status = init(s, n, garbage.as_ptr(), garbage.len(), &mut c);
        assert!(
            matches!(status, MarcStatus::BundleTruncated | MarcStatus::BundleBadMagic),
            "{len} random bytes: {status:?}"
        );
        assert!(c.is_null());
    }
    // Random bytes behind a valid magic and version: refused further in.
    for _ in 0..50 {
        let mut g = bytes.clone();
        for b in g.iter_mut().skip(24) {
            *b = rng.next_u64() as u8;
        }
        let status = init(s, n, g.as_ptr(), g.len(), &mut c);
        assert_ne!(status, MarcStatus::Ok);
        assert!(c.is_null());
    }
    // After all that, a failed init leaves the storage uninitialised, and a good one works.
    let mut command = MarcCommandFrame::default();
    let frame = MarcSensorFrame::default();
    assert_eq!(unsafe { marc_controller_step(s.cast(), &frame, &mut command) }, MarcStatus::NotInitialised);
    assert_eq!(init(s, n, bytes.as_ptr(), bytes.len(), &mut c), MarcStatus::Ok);
    assert_eq!(c.cast(), s);
    // A failed init over a working controller un-initialises it.
    assert_eq!(init(s, n, flipped.as_ptr(), flipped.len(), &mut c), MarcStatus::BundleCrcMismatch);
    assert_eq!(unsafe { marc_controller_reset(s.cast()) }, MarcStatus::NotInitialised);
}

#[test]
fn step_refuses_bad_pointers_and_touches_nothing() {
    let bytes = bundle("tests/data/golden-bolt-pick-place.bundle");
    let mut storage = Storage::new(0);
    let c = init(&mut storage, &bytes);
    let mut frame = MarcSensorFrame::default();
    assert_eq!(unsafe { marc_selftest_first_frame(c, &mut frame) }, MarcStatus::Ok);
    let sentinel = MarcCommandFrame { sequence: 0xDEAD, ..MarcCommandFrame::default() };
    let mut command = sentinel;
    let step = |c, f, o| unsafe { marc_controller_step(c, f, o) };

    assert_eq!(step(c, ptr::null(), &mut command), MarcStatus::NullPointer);
    assert_eq!(step(c, &frame, ptr::null_mut()), MarcStatus::NullPointer);
    assert_eq!(step(ptr::null_mut(), &frame, &mut command), MarcStatus::NullPointer);
    assert_eq!(command, sentinel);
    // Misaligned frames and controller (copies one byte off an aligned buffer).
    let mut buf = vec![0u64; size_of::<MarcSensorFrame>() / 8 + 2];
    let odd_frame = unsafe { buf.as_mut_ptr().cast::<u8>().add(4) }.cast::<MarcSensorFrame>();
    assert_eq!(step(c, odd_frame, &mut command), MarcStatus::Misaligned);
    let mut out_buf = vec![0u64; size_of::<MarcCommandFrame>() / 8 + 2];
    let odd_out = unsafe { out_buf.as_mut_ptr().cast::<u8>().add(2) }.cast::<MarcCommandFrame>();
    assert_eq!(step(c, &frame, odd_out), MarcStatus::Misaligned);
    assert!(out_buf.iter().all(|&w| w == 0));
    let odd_c = unsafe { c.cast::<u8>().add(1) }.cast::<MarcController>();
    assert_eq!(step(odd_c, &frame, &mut command), MarcStatus::Misaligned);
    assert_eq!(unsafe { marc_controller_reset(odd_c) }, MarcStatus::Misaligned);
    assert_eq!(unsafe { marc_controller_reset(ptr::null_mut()) }, MarcStatus::NullPointer);
    let mut task = 0u8;
    assert_eq!(unsafe { marc_controller_task(c, ptr::null_mut()) }, MarcStatus::NullPointer);
    assert_eq!(unsafe { marc_controller_task(ptr::null(), &mut task) }, MarcStatus::NullPointer);
    assert_eq!(unsafe { marc_selftest_first_frame(c, ptr::null_mut()) }, MarcStatus::NullPointer);
    assert_eq!(unsafe { marc_selftest_update_targets(ptr::null(), 0, &mut frame) }, MarcStatus::NullPointer);
    assert_eq!(command, sentinel);
    // Zeroed storage (a `static` buffer nobody initialised) is not a controller.
    let mut zeroed = Storage::new(0);
    let z = zeroed.ptr().cast::<MarcController>();
    assert_eq!(step(z, &frame, &mut command), MarcStatus::NotInitialised);
    assert_eq!(unsafe { marc_controller_reset(z) }, MarcStatus::NotInitialised);
    assert_eq!(unsafe { marc_controller_task(z, &mut task) }, MarcStatus::NotInitialised);
    assert_eq!(unsafe { marc_selftest_first_frame(z, &mut frame) }, MarcStatus::NotInitialised);
    assert_eq!(command, sentinel);

    // None of that disturbed the controller: the stream still gives the golden hash.
    assert_eq!(run_through_abi(c, MARC_SELFTEST_CYCLES), GOLDEN[0].1);
}

#[test]
fn garbage_frames_are_faults_not_errors() {
    let bytes = bundle("tests/data/golden-bolt-pick-place.bundle");
    let mut storage = Storage::new(0);
    let c = init(&mut storage, &bytes);
    let mut good = MarcSensorFrame::default();
    assert_eq!(unsafe { marc_selftest_first_frame(c, &mut good) }, MarcStatus::Ok);
    let mut command = MarcCommandFrame::default();
    let step = |f: &MarcSensorFrame, o: &mut MarcCommandFrame| unsafe { marc_controller_step(c, f, o) };
    assert_eq!(step(&good, &mut command), MarcStatus::Ok);
    assert_eq!(command.status.faults, 0);

    // Every float NaN: the hold command, finite, with the fault bit.
    let mut nan = good;
    nan.sequence += 1;
    nan.timestamp_us += MARC_SELFTEST_PERIOD_US;
    for x in nan.arm_q.iter_mut().chain(nan.arm_qdot.iter_mut()).flatten().chain(nan.wheels.iter_mut()) {
        *x = f32::NAN;
    }
    for o in &mut nan.objects {
        o.position = [f32::NAN; 3];
        o.rotation = [f32::NAN; 4];
    }
    nan.targets = [[f32::NAN; 3]; 2];
    for b in &mut nan.obstacles {
        *b = MarcObstacleBox { center: [f32::NAN; 3], half_extents: [f32::NAN; 3], yaw: f32::NAN };
    }
    assert_eq!(step(&nan, &mut command), MarcStatus::Ok);
    assert_ne!(command.status.faults & MARC_FAULT_NON_FINITE_INPUT, 0);
    assert_ne!(command.status.faults & MARC_FAULTS_FORCING_HOLD, 0);
    assert_eq!(command.status.filter_outcome, MARC_FILTER_NOT_RUN);
    assert_eq!(command.sequence, nan.sequence);
    assert!(command.arm_q_target.iter().chain(command.arm_qdot.iter()).flatten().all(|x| x.is_finite()));

    // Frames of random bits: always a status of OK and a finite command.
    let mut rng = Rng::new(0x23_0023);
    for i in 0..500 {
        let mut raw = [0u8; size_of::<MarcSensorFrame>()];
        raw.iter_mut().for_each(|b| *b = rng.next_u64() as u8);
        // Every bit pattern is a valid MarcSensorFrame (floats and integers, no padding bytes
        // are read as values).
        let frame: MarcSensorFrame = unsafe { core::mem::transmute_copy(&raw) };
        assert_eq!(step(&frame, &mut command), MarcStatus::Ok, "frame {i}");
        assert!(command.arm_q_target.iter().chain(command.arm_qdot.iter()).flatten().all(|x| x.is_finite()));
        assert!(command.wheels.iter().all(|x| x.is_finite()));
    }
    // Out-of-range obstacle count.
    let mut many = good;
    many.sequence += 10_000;
    many.timestamp_us += MARC_SELFTEST_PERIOD_US;
    many.obstacle_count = 200;
    assert_eq!(step(&many, &mut command), MarcStatus::Ok);
    assert_ne!(command.status.faults & MARC_FAULT_BAD_OBSTACLE, 0);
}

#[test]
fn every_status_and_fault_has_a_static_message() {
    for s in MarcStatus::all() {
        let m = unsafe { CStr::from_ptr(marc_status_message(s as i32)) };
        assert!(!m.is_empty(), "{s:?}");
        assert_eq!(MarcStatus::from_code(s as i32), Some(s));
    }
    let mut codes: Vec<i32> = MarcStatus::all().iter().map(|s| *s as i32).collect();
    codes.sort_unstable();
    codes.dedup();
    assert_eq!(codes.len(), MarcStatus::all().len(), "codes are distinct");
    for unknown in [-1, 7, 9, 99, i32::MIN, i32::MAX] {
        let m = unsafe { CStr::from_ptr(marc_status_message(unknown)) };
        assert_eq!(m.to_bytes(), b"unknown status code");
    }
    for bit in 0..MARC_FAULT_BITS {
        assert!(!marc_fault_name(bit).is_null());
    }
    assert!(marc_fault_name(MARC_FAULT_BITS).is_null());
    assert!(marc_fault_name(u32::MAX).is_null());
}
