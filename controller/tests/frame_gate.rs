//! The frame gate in the control loop (rules: `controller/src/gate.rs`): one bad frame of any
//! kind costs at most 2 held cycles (3 is the requirement), sequence numbers wrap past `u32::MAX`, a real gap holds
//! and resumes, and a long seeded stream of every kind of fault never gets a command outside
//! the joint, speed and step limits.

use marc_controller::frames::{Faults, SensorFrame};
use marc_controller::gate::{CONTENT_FAULTS, GATE_FAULTS, MAX_JOINT_SPEED_FACTOR, REANCHOR_FRAMES};
use marc_controller::phase::{Phase, Side};
use marc_controller::selftest;
use marc_controller::{CommandFrame, Controller};
use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, RIGHT_ARM};

mod support {
    #[path = "../../../tests/support/seeded_rng.rs"]
    pub mod seeded_rng;
}
use support::seeded_rng::Rng;

/// The committed bundles of the golden hashes (a two-arm and a three-agent task).
const GOLDEN_TWO_ARM: &[u8] = include_bytes!("data/golden-bolt-pick-place.bundle");
const GOLDEN_BOX: &[u8] = include_bytes!("data/golden-box-transport.bundle");
/// The bundles' control period, µs and s.
const PERIOD_US: u64 = 10_000;
const PERIOD_S: f32 = 0.01;
/// Most held cycles one bad frame may cost: itself and the correct frames before a run of
/// `REANCHOR_FRAMES` (the gate's stated bound, 2; the requirement is 3).
const HELD_BOUND: u32 = REANCHOR_FRAMES as u32;
const _: () = assert!(HELD_BOUND <= 3);

fn arms() -> [ArmModel<f32>; 2] {
    [ArmModel::new(&LEFT_ARM).expect("arm"), ArmModel::new(&RIGHT_ARM).expect("arm")]
}

/// The frame gate refused the frame (the command is the hold command).
fn held(cmd: &CommandFrame) -> bool {
    cmd.status.faults.contains(GATE_FAULTS)
}

/// Every `f32` of a frame, for edits.
fn floats_mut(f: &mut SensorFrame) -> impl Iterator<Item = &mut f32> {
    f.arm_q
        .iter_mut()
        .flatten()
        .chain(f.arm_qdot.iter_mut().flatten())
        .chain(f.wheels.iter_mut())
        .chain(f.objects.iter_mut().flat_map(|o| o.position.iter_mut().chain(o.rotation.iter_mut())))
        .chain(f.targets.iter_mut().flatten())
        .chain(f.obstacles.iter_mut().flat_map(|o| {
            o.center.iter_mut().chain(o.half_extents.iter_mut()).chain(core::iter::once(&mut o.yaw))
        }))
}

/// The kinematic closed loop of the self-test stream (each command's joint targets are where
/// the arms go), with frames sent by the test: the robot's true state, the controller, and the
/// limits every command is checked against.
struct Loop<'a> {
    controller: Controller<'a>,
    arms: [ArmModel<f32>; 2],
    /// The correct frame of the current slot.
    truth: SensorFrame,
    /// Slots so far (the self-test stream's cycle, for its targets).
    slot: u32,
    /// The correct frames sent so far, newest last (for replays).
    history: Vec<SensorFrame>,
    /// The last command (none before the first).
    last: Option<CommandFrame>,
    /// A frame has been accepted since the start.
    accepted_any: bool,
}

impl<'a> Loop<'a> {
    fn new(bundle: &'a [u8], first_sequence: u32) -> Self {
        let controller = Controller::from_bytes(bundle).expect("bundle");
        let arms = arms();
        let mut truth = selftest::first_frame(controller.task(), &arms[0]);
        truth.sequence = first_sequence;
        let mut l =
            Loop { controller, arms, truth, slot: 0, history: Vec::new(), last: None, accepted_any: false };
        l.update_targets();
        l
    }

    fn update_targets(&mut self) {
        let [left, right] = &self.arms;
        selftest::update_targets(
            &self.controller,
            self.slot,
            &self.truth.arm_q,
            &mut self.truth.targets,
            left,
            Some(right),
        );
    }

    /// The next slot: `frames` periods later, the arms where the last command put them.
    fn advance(&mut self, frames: u32) {
        self.truth.sequence = self.truth.sequence.wrapping_add(frames);
        self.truth.timestamp_us += u64::from(frames) * PERIOD_US;
        self.slot += frames;
        self.update_targets();
    }

    /// Sends `sent` in this slot (`correct`: it is the slot's true frame), checks the command
    /// against the limits, moves the arms as commanded, and (when `next_slot`) goes on to the
    /// next slot.
    fn send(&mut self, sent: &SensorFrame, next_slot: bool) -> CommandFrame {
        let cmd = self.controller.step(sent);
        self.check(sent, &cmd);
        if sent == &self.truth {
            self.history.push(self.truth);
        }
        self.last = Some(cmd);
        self.truth.arm_q = cmd.arm_q_target;
        self.truth.arm_qdot = cmd.arm_qdot;
        if next_slot {
            self.advance(1);
        }
        cmd
    }

    /// The correct frame of this slot, sent.
    fn send_correct(&mut self) -> CommandFrame {
        let f = self.truth;
        self.send(&f, true)
    }

    /// Every command: finite. A hold: no motion; its joint targets the frame's angles when it
    /// was refused only for its order, else (once a frame was accepted) the last command's.
    /// An accepted frame's command: joint targets within the limits,
    /// joint speeds within the speed limits, targets one period of those speeds from the
    /// frame's angles.
    fn check(&mut self, sent: &SensorFrame, cmd: &CommandFrame) {
        let finite = cmd
            .arm_q_target
            .iter()
            .flatten()
            .chain(cmd.arm_qdot.iter().flatten())
            .chain(cmd.wheels.iter())
            .all(|x| x.is_finite());
        assert!(finite, "slot {}: {cmd:?}", self.slot);
        if held(cmd) {
            assert_eq!(cmd.arm_qdot, [[0.0; ARM_DOF]; 2], "slot {}: a hold commands no motion", self.slot);
            if !cmd.status.faults.contains(CONTENT_FAULTS) {
                assert_eq!(cmd.arm_q_target, sent.arm_q, "slot {}: a hold at the measured angles", self.slot);
            } else if let Some(last) = self.last.filter(|_| self.accepted_any) {
                assert_eq!(
                    cmd.arm_q_target, last.arm_q_target,
                    "slot {}: a hold keeps the targets",
                    self.slot
                );
            }
            return;
        }
        self.accepted_any = true;
        for (arm, (targets, (qdots, q))) in
            self.arms.iter().zip(cmd.arm_q_target.iter().zip(cmd.arm_qdot.iter().zip(sent.arm_q.iter())))
        {
            for j in 0..ARM_DOF {
                let (lo, hi, limit) = (arm.lower_limits()[j], arm.upper_limits()[j], arm.speed_limits()[j]);
                let (target, qdot) = (targets[j], qdots[j]);
                assert!(
                    lo <= target && target <= hi,
                    "slot {}: joint {j} target {target} outside [{lo}, {hi}]",
                    self.slot
                );
                assert!(
                    qdot.abs() <= limit * 1.0001,
                    "slot {}: joint {j} speed {qdot} over {limit}",
                    self.slot
                );
                let step = (target - q[j]).abs();
                assert!(
                    step <= limit * PERIOD_S * 1.0001 + 1e-6,
                    "slot {}: joint {j} steps {step} rad in one period",
                    self.slot
                );
            }
        }
    }
}

/// What a bad frame does to a correct one.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Glitch {
    /// Sequence number 4 to 2³¹ - 1 ahead (serially: it is "increasing").
    SequenceAhead,
    /// Sequence number 1 to 2³¹ behind.
    SequenceBehind,
    SequenceRandom,
    /// Timestamp 4 periods to the end of time ahead.
    TimestampAhead,
    TimestampBehind,
    TimestampRandom,
    /// Both far ahead together, as after a real gap (but the stream goes on where it was).
    BothAhead,
    /// One sequence step and 1.5-2.5 periods ahead: within the tolerances, so accepted.
    SlightlyAhead,
    /// One number NaN or infinite.
    NonFinite,
    JointOutOfRange,
    JointSpeed,
    ObjectJump,
    BadObstacle,
    /// Every field random.
    RandomBits,
    /// A correct frame 1-30 slots old again.
    Replay,
}

impl Glitch {
    const ALL: [Glitch; 15] = [
        Glitch::SequenceAhead,
        Glitch::SequenceBehind,
        Glitch::SequenceRandom,
        Glitch::TimestampAhead,
        Glitch::TimestampBehind,
        Glitch::TimestampRandom,
        Glitch::BothAhead,
        Glitch::SlightlyAhead,
        Glitch::NonFinite,
        Glitch::JointOutOfRange,
        Glitch::JointSpeed,
        Glitch::ObjectJump,
        Glitch::BadObstacle,
        Glitch::RandomBits,
        Glitch::Replay,
    ];

    /// `correct` made bad; `history`: the correct frames sent before it.
    fn apply(
        self,
        correct: &SensorFrame,
        history: &[SensorFrame],
        arms: &[ArmModel<f32>; 2],
        rng: &mut Rng,
    ) -> SensorFrame {
        let mut f = *correct;
        let side = rng.below(2);
        let joint = rng.below(ARM_DOF);
        let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
        match self {
            Glitch::SequenceAhead => {
                f.sequence = f.sequence.wrapping_add(4 + rng.below((1 << 31) - 4) as u32)
            }
            Glitch::SequenceBehind => f.sequence = f.sequence.wrapping_sub(1 + rng.below(1 << 31) as u32),
            Glitch::SequenceRandom => f.sequence = rng.next_u64() as u32,
            Glitch::TimestampAhead => {
                let room = u64::MAX - f.timestamp_us - 4 * PERIOD_US;
                f.timestamp_us += 4 * PERIOD_US + rng.next_u64() % room;
            }
            Glitch::TimestampBehind => f.timestamp_us -= 1 + rng.next_u64() % f.timestamp_us,
            Glitch::TimestampRandom => f.timestamp_us = rng.next_u64(),
            Glitch::BothAhead => {
                let frames = 4 + rng.below(1_000_000) as u32;
                f.sequence = f.sequence.wrapping_add(frames);
                f.timestamp_us += u64::from(frames) * PERIOD_US;
            }
            Glitch::SlightlyAhead => {
                f.sequence = f.sequence.wrapping_add(1);
                f.timestamp_us += PERIOD_US * 3 / 2 + rng.next_u64() % (PERIOD_US + 1);
            }
            Glitch::NonFinite => {
                let value = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][rng.below(3)];
                let at = rng.below(floats_mut(&mut f).count());
                if let Some(x) = floats_mut(&mut f).nth(at) {
                    *x = value;
                }
            }
            Glitch::JointOutOfRange => {
                let beyond = [0.06, 0.5, 10.0, 1e30][rng.below(4)];
                let arm = &arms[side];
                f.arm_q[side][joint] = if sign > 0.0 {
                    arm.upper_limits()[joint] + beyond
                } else {
                    arm.lower_limits()[joint] - beyond
                };
            }
            Glitch::JointSpeed => {
                let factor = [1.01, 3.0, 1e6][rng.below(3)];
                let limit = arms[side].speed_limits()[joint];
                f.arm_qdot[side][joint] = sign * (MAX_JOINT_SPEED_FACTOR * limit * factor).min(f32::MAX);
            }
            Glitch::ObjectJump => {
                f.objects[rng.below(2)].position[rng.below(3)] += sign * [0.1, 0.5, 100.0][rng.below(3)];
            }
            Glitch::BadObstacle => {
                if rng.chance(0.5) {
                    f.obstacle_count = 5 + rng.below(251) as u8;
                } else {
                    f.obstacles[0].half_extents[rng.below(3)] = -0.01 - rng.unit() as f32;
                }
            }
            Glitch::RandomBits => {
                for x in floats_mut(&mut f) {
                    *x = f32::from_bits(rng.next_u64() as u32);
                }
                f.sequence = rng.next_u64() as u32;
                f.timestamp_us = rng.next_u64();
                f.obstacle_count = rng.next_u64() as u8;
            }
            Glitch::Replay => {
                let age = 1 + rng.below(30.min(history.len()).max(1));
                if let Some(old) = history.len().checked_sub(age).and_then(|i| history.get(i)) {
                    f = *old;
                }
            }
        }
        f
    }
}

/// One bad frame in a clean stream, sent in place of a correct frame, between two, or as the
/// first frame, for every kind of glitch, several seeds and both golden bundles: at most 2 held cycles, after which
/// every correct frame is accepted. Most kinds cost 1; a frame within the tolerances
/// (`SlightlyAhead`) is accepted and costs the correct frame it got ahead of.
#[test]
fn one_bad_frame_costs_at_most_two_held_cycles() {
    let mut worst = [0u32; Glitch::ALL.len()];
    let mut rng = Rng::new(0x6A7E_0001);
    for bundle in [GOLDEN_TWO_ARM, GOLDEN_BOX] {
        for (kind, glitch) in Glitch::ALL.into_iter().enumerate() {
            // The bad frame in place of a correct one, between two, or first after the start
            // (the gate has nothing to compare it with).
            for (in_place, warm_up) in [(true, 60), (false, 60), (true, 0)].into_iter().cycle().take(9) {
                let mut l = Loop::new(bundle, (rng.next_u64() as u32).wrapping_add(1));
                for _ in 0..warm_up {
                    assert!(!held(&l.send_correct()));
                }
                let bad = glitch.apply(&l.truth, &l.history, &l.arms, &mut rng);
                let mut held_cycles = u32::from(held(&l.send(&bad, in_place)));
                for k in 1..=30u32 {
                    let cmd = l.send_correct();
                    if k >= HELD_BOUND {
                        assert!(
                            !held(&cmd),
                            "{glitch:?} ({bad:?}): correct frame {k} after it held: {:?}",
                            cmd.status
                        );
                        assert_eq!(cmd.status.faults, Faults::NONE, "{glitch:?}: correct frame {k} after it");
                    }
                    held_cycles += u32::from(held(&cmd));
                }
                assert!(held_cycles <= HELD_BOUND, "{glitch:?} cost {held_cycles} held cycles ({bad:?})");
                worst[kind] = worst[kind].max(held_cycles);
            }
        }
    }
    for (glitch, n) in Glitch::ALL.iter().zip(worst) {
        println!("{glitch:?}: at most {n} held cycles");
    }
}

/// A stream whose sequence numbers wrap past `u32::MAX` gets the same commands (but for the
/// sequence number they answer) as the stream from 1.
#[test]
fn sequence_numbers_wrap_past_u32_max_in_the_loop() {
    for bundle in [GOLDEN_TWO_ARM, GOLDEN_BOX] {
        let mut from_one = Loop::new(bundle, 1);
        let mut wrapping = Loop::new(bundle, u32::MAX - 150);
        for k in 0..400u32 {
            let (a, b) = (from_one.send_correct(), wrapping.send_correct());
            assert_eq!(b.sequence, (u32::MAX - 150).wrapping_add(k));
            assert_eq!(b.status.faults, Faults::NONE, "cycle {k}");
            assert_eq!(CommandFrame { sequence: a.sequence, ..b }, a, "cycle {k}");
        }
    }
}

/// Frames really lost: up to 2 in a row (a gap of 3 periods) pass unnoticed; more are
/// TIMESTAMP_JUMP for the first frame of the resumed stream (the gate re-anchors on the
/// second), then the stream is accepted again; also across the sequence wrap.
#[test]
fn a_real_gap_holds_one_cycle_then_resumes() {
    for lost in [1u32, 2, 3, 5, 20, 1000, 1_000_000] {
        for first_sequence in [1, u32::MAX - 80] {
            let mut l = Loop::new(GOLDEN_TWO_ARM, first_sequence);
            for _ in 0..60 {
                assert!(!held(&l.send_correct()));
            }
            l.advance(lost);
            for k in 0..30u32 {
                let cmd = l.send_correct();
                let expected = if lost >= 3 && k < u32::from(REANCHOR_FRAMES) - 1 {
                    Faults::TIMESTAMP_JUMP
                } else {
                    Faults::NONE
                };
                assert_eq!(cmd.status.faults, expected, "{lost} frames lost, frame {k} after");
            }
        }
    }
}

/// A long seeded stream with faults of every kind (single bad frames, bursts of 1-4, real
/// gaps of 1-50 frames), its sequence numbers wrapping past `u32::MAX` in the middle, for both
/// golden bundles: every command is checked against the limits (`Loop::check`); the second
/// correct frame after any fault is accepted; once the faults stop, every cycle is clean.
#[test]
fn seeded_fault_stream_resumes_and_keeps_the_limits() {
    const SLOTS: u32 = 12_000;
    const FAULTS_UNTIL: u32 = 9_000;
    let mut rng = Rng::new(0x6A7E_0002);
    for bundle in [GOLDEN_TWO_ARM, GOLDEN_BOX] {
        let mut l = Loop::new(bundle, u32::MAX - 4_000);
        let (mut glitches, mut gaps, mut held_cycles) = ([0u32; Glitch::ALL.len()], 0u32, 0u32);
        // Correct frames sent since the last fault (a gap counts as one).
        let mut clean = u32::MAX;
        let mut burst = 0u32;
        while l.slot < SLOTS {
            let faulty = l.slot < FAULTS_UNTIL;
            if faulty && burst == 0 && rng.chance(0.05) {
                if rng.chance(0.2) {
                    gaps += 1;
                    l.advance(1 + rng.below(50) as u32);
                    clean = 0;
                    continue;
                }
                burst = 1 + rng.below(4) as u32;
            }
            let cmd = if faulty && burst > 0 {
                burst -= 1;
                let kind = rng.below(Glitch::ALL.len());
                glitches[kind] += 1;
                let bad = Glitch::ALL[kind].apply(&l.truth, &l.history, &l.arms, &mut rng);
                clean = 0;
                let in_place = rng.chance(0.5);
                l.send(&bad, in_place)
            } else {
                clean = clean.saturating_add(1);
                let cmd = l.send_correct();
                if clean >= HELD_BOUND {
                    assert!(
                        !held(&cmd),
                        "slot {}: correct frame {clean} after a fault held: {:?}",
                        l.slot,
                        cmd.status
                    );
                }
                if !faulty && clean >= HELD_BOUND {
                    assert_eq!(cmd.status.faults, Faults::NONE, "slot {} after the faults stopped", l.slot);
                }
                cmd
            };
            held_cycles += u32::from(held(&cmd));
        }
        for side in Side::ALL {
            assert_ne!(l.controller.phase(side), Phase::Hold, "no fault latched");
        }
        println!(
            "{}: {} glitches {glitches:?}, {gaps} gaps, {held_cycles} held cycles, phases at the end {:?} {:?}",
            l.controller.task(),
            glitches.iter().sum::<u32>(),
            l.controller.phase(Side::Left),
            l.controller.phase(Side::Right)
        );
    }
}
