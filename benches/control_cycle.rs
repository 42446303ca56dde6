//! Control-cycle benchmarks: `Controller::step` for a two-arm task and the three-agent box task
//! (on a decision cycle, where the policies run, and averaged over a decimation period), and
//! its parts: one observation, one policy forward pass, one IK-phase step, the safety filter.
//!
//! Run: `cargo bench --bench control_cycle`. Instruction counts (deterministic, comparable
//! across machines): `benches/instructions.sh` runs this binary under callgrind with
//! `MARC_COUNT=<part>:<cycles>`.

use std::hint::black_box;

use criterion::Criterion;
use marc_controller::bundle::{Bundle, bundle_len, write_bundle};
use marc_controller::clock::{STAGES, Stage, StageTimes};
use marc_controller::frames::SensorFrame;
use marc_controller::policy::{Mlp, MlpScratch, Normalizer};
use marc_controller::replay::{Decoder, Item};
use marc_controller::safety::{FilterConfig, FilterInput, Obstacle, SHIPPED_COLLISION_MODEL, SafetyFilter};
use marc_controller::selftest;
use marc_controller::task::observation::{ObservationInputs, build_observation};
use marc_controller::task::{AgentRole, OBS_DIM, POLICY_WIDTH, TaskId};
use marc_controller::{CommandFrame, Controller};
use marc_ik::{ArmModel, LEFT_ARM, RIGHT_ARM, ToolFrame};

mod support;
use support::{Rng, median_table};

const TWO_ARM: &[u8] = include_bytes!("../controller/tests/data/golden-bolt-pick-place.bundle");

/// The cycle-budget replays (controller/firmware/README.md, "Cycle budget"): each task's shipped
/// bundle and its recorded episodes.
const REPLAYS: [(&str, &[u8], &[u8]); 4] = [
    (
        "bolt-pick-place",
        include_bytes!("../policy-export/bundles/bolt-pick-place.bundle"),
        include_bytes!("../controller/firmware/streams/bolt-pick-place.frames"),
    ),
    (
        "beam-plate",
        include_bytes!("../policy-export/bundles/beam-plate.bundle"),
        include_bytes!("../controller/firmware/streams/beam-plate.frames"),
    ),
    (
        "bolt-handover",
        include_bytes!("../policy-export/bundles/bolt-handover.bundle"),
        include_bytes!("../controller/firmware/streams/bolt-handover.frames"),
    ),
    (
        "box-transport",
        include_bytes!("../policy-export/bundles/box-transport.bundle"),
        include_bytes!("../controller/firmware/streams/box-transport.frames"),
    ),
];

/// Replays a recording through `c`, calling `each(k, controller before the step, frame)`.
fn replay<'a>(
    c: &mut Controller<'a>,
    frames: &[u8],
    mut each: impl FnMut(usize, &mut Controller<'a>, &SensorFrame),
) {
    let mut k = 0;
    for item in Decoder::new(frames) {
        match item {
            Item::Reset => c.reset(),
            Item::Frame(f) => {
                each(k, c, &f);
                k += 1;
            }
        }
    }
}

/// Per-stage host time of each task's replay (ns, `Instant` as the stage clock): the stage
/// accounting without QEMU (`MARC_STAGES=1 cargo bench --bench control_cycle`). Each cycle is
/// the fastest of `runs` replays (the machine is shared); the slowest such cycle is returned
/// per task, with the controller state before it, for the worst-state benchmark.
fn host_stages(runs: usize, print: bool) -> Vec<(&'static str, Controller<'static>, SensorFrame)> {
    let t0 = std::time::Instant::now();
    let now = move || t0.elapsed().as_nanos() as u32;
    let mut worst_states = Vec::new();
    for (task, bundle, frames) in REPLAYS {
        let mut best: Vec<[u32; STAGES]> = Vec::new();
        for _ in 0..runs {
            let mut c = Controller::from_bytes(bundle).expect("bundle");
            let mut clock = StageTimes::start(now);
            replay(&mut c, frames, |k, c, f| {
                clock.restart();
                black_box(c.step_clocked(f, &mut clock));
                if best.len() <= k {
                    best.push(clock.ticks);
                } else if clock.total() < best[k].iter().sum::<u32>() {
                    best[k] = clock.ticks;
                }
            });
        }
        let totals: Vec<u32> = best.iter().map(|s| s.iter().sum()).collect();
        let worst = (0..totals.len()).max_by_key(|&k| totals[k]).unwrap_or(0);
        if print {
            let mut sorted = totals.clone();
            sorted.sort_unstable();
            let n = sorted.len().max(1);
            let mean = totals.iter().map(|&t| t as u64).sum::<u64>() / n as u64;
            println!(
                "{task}: {} cycles, host ns per cycle mean {mean}, p99 {}, worst {} (cycle {worst})",
                totals.len(),
                sorted[(99 * n).div_ceil(100).clamp(1, n) - 1],
                totals[worst]
            );
            let stages: Vec<String> =
                Stage::ALL.iter().map(|s| format!("{} {}", s.name(), best[worst][s.index()])).collect();
            println!("  worst cycle: {}", stages.join(", "));
            let means: Vec<String> = Stage::ALL
                .iter()
                .map(|s| {
                    format!(
                        "{} {}",
                        s.name(),
                        best.iter().map(|c| c[s.index()] as u64).sum::<u64>() / n as u64
                    )
                })
                .collect();
            println!("  stage mean: {}", means.join(", "));
        }
        // The state before the worst cycle.
        let mut c = Controller::from_bytes(bundle).expect("bundle");
        let mut state = None;
        replay(&mut c, frames, |k, c, f| {
            if k == worst {
                state = Some((c.clone(), *f));
            }
            c.step(f);
        });
        if let Some((c, f)) = state {
            worst_states.push((task, c, f));
        }
    }
    worst_states
}
const BOX: &[u8] = include_bytes!("../controller/tests/data/golden-box-transport.bundle");

/// The same bundle with the policies running every cycle (action scales shrunk with the
/// decision period, which bounds them).
fn every_cycle(bytes: &[u8]) -> Vec<u8> {
    let original = Bundle::parse(bytes).expect("bundle").payload;
    let shrink = 1.0 / original.decimation as f32;
    let scales: Vec<Vec<u8>> = original
        .agents
        .iter()
        .map(|a| {
            a.action_scale
                .chunks_exact(4)
                .flat_map(|c| (f32::from_le_bytes([c[0], c[1], c[2], c[3]]) * shrink).to_le_bytes())
                .collect()
        })
        .collect();
    let mut payload = original.clone();
    payload.decimation = 1;
    for (agent, scale) in payload.agents.iter_mut().zip(&scales) {
        agent.action_scale = scale;
    }
    let mut out = vec![0u8; bundle_len(&payload).expect("size")];
    write_bundle(&payload, &mut out).expect("write");
    out
}

/// A controller running the self-test stream, restarted every 2,000 cycles so the states stay
/// like the golden run's.
struct Stream<'a> {
    controller: Controller<'a>,
    first: SensorFrame,
    frame: SensorFrame,
    k: u32,
}

impl<'a> Stream<'a> {
    fn new(bytes: &'a [u8], left: &ArmModel<f32>) -> Self {
        let controller = Controller::from_bytes(bytes).expect("controller");
        let first = selftest::first_frame(controller.task(), left);
        Stream { controller, first, frame: first, k: 0 }
    }

    fn step(&mut self) -> CommandFrame {
        if self.k == 2000 {
            self.controller.reset();
            self.frame = self.first;
            self.k = 0;
        }
        let c = self.controller.step(black_box(&self.frame));
        self.frame.arm_q = c.arm_q_target;
        self.frame.arm_qdot = c.arm_qdot;
        self.frame.sequence += 1;
        self.frame.timestamp_us += 10_000;
        self.k += 1;
        c
    }
}

fn main() {
    let left = ArmModel::<f32>::new(&LEFT_ARM).expect("left");
    let right = ArmModel::<f32>::new(&RIGHT_ARM).expect("right");
    let (two_arm_1, box_1) = (every_cycle(TWO_ARM), every_cycle(BOX));
    let record = Bundle::parse(TWO_ARM).expect("bundle").payload.agents[0];
    let net = Mlp::<OBS_DIM, POLICY_WIDTH, 7>::from_le_bytes(record.params).expect("net");
    let norm = Normalizer::<OBS_DIM>::new(record.obs_mean, record.obs_std).expect("norm");
    let inputs = ObservationInputs { arm_q: selftest::START_Q, ..ObservationInputs::default() };
    let mut filter = SafetyFilter::new(
        left.clone(),
        right.clone(),
        &SHIPPED_COLLISION_MODEL,
        FilterConfig::<f32>::default_100hz(),
    )
    .expect("filter");
    let frame = selftest::first_frame(TaskId::BoltPickPlace, &left);
    let table = frame.obstacles[0];
    let obstacles = [Obstacle {
        shape: marc_controller::safety::geometry::Shape::Cuboid(marc_controller::safety::geometry::Cuboid {
            pose: marc_ik::pose::pose(nalgebra::Matrix3::identity(), nalgebra::Vector3::from(table.center)),
            half_extents: nalgebra::Vector3::from(table.half_extents),
        }),
        collides_with_held: true,
    }];
    // Filter inputs: the self-test stream's states with seeded proposals at up to the speed limits.
    let mut rng = Rng::new(0xC7C1E);
    let mut states = Vec::new();
    {
        let mut s = Stream::new(TWO_ARM, &left);
        for _ in 0..200 {
            let q = s.frame.arm_q;
            let qdot_ref = [0, 1].map(|_| {
                core::array::from_fn(|j| (rng.uniform(-1.0, 1.0) * LEFT_ARM.joints[j].velocity) as f32)
            });
            states.push((q, qdot_ref));
            for _ in 0..10 {
                s.step();
            }
        }
    }
    let tip = left.forward(&selftest::START_Q[0], ToolFrame::Fingertips);
    let goal = marc_ik::pose::pose(
        *tip.rotation.matrix(),
        tip.translation.vector + nalgebra::Vector3::new(0.0, 0.0, -0.001),
    );

    if std::env::var_os("MARC_STAGES").is_some() {
        host_stages(5, true);
        return;
    }
    if let Ok(spec) = std::env::var("MARC_COUNT") {
        // `part:cycles`: run one part `cycles` times and exit (for callgrind).
        let (part, n) = spec.split_once(':').unwrap_or((spec.as_str(), "0"));
        let n: u32 = n.parse().unwrap_or(0);
        match part {
            "two-arm" | "box" | "two-arm-decision" | "box-decision" => {
                let bytes: &[u8] = match part {
                    "two-arm" => TWO_ARM,
                    "box" => BOX,
                    "two-arm-decision" => &two_arm_1,
                    _ => &box_1,
                };
                let mut s = Stream::new(bytes, &left);
                for _ in 0..n {
                    black_box(s.step());
                }
            }
            p if p.starts_with("replay-") => {
                // The whole recording of one task, `n` times (per cycle: divide by its cycles).
                let (_, bundle, frames) =
                    REPLAYS.iter().find(|(t, _, _)| Some(*t) == p.strip_prefix("replay-")).expect("task");
                let mut c = Controller::from_bytes(bundle).expect("bundle");
                for _ in 0..n {
                    replay(&mut c, frames, |_, c, f| {
                        black_box(c.step(f));
                    });
                }
            }
            "policy" => {
                let mut scratch = MlpScratch::new();
                let x = norm.apply(&build_observation(AgentRole::LeftArm, &inputs)).expect("finite");
                for _ in 0..n {
                    black_box(net.forward(black_box(&x), &mut scratch));
                }
            }
            _ => eprintln!(
                "MARC_COUNT parts: two-arm, box, two-arm-decision, box-decision, policy, replay-<task>"
            ),
        }
        return;
    }

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("control_cycle");
    for (name, bytes) in [
        ("two_arm_decision", &two_arm_1[..]),
        ("box_decision", &box_1[..]),
        ("two_arm_mean", TWO_ARM),
        ("box_mean", BOX),
    ] {
        let mut s = Stream::new(bytes, &left);
        g.bench_function(name, |b| b.iter(|| black_box(s.step())));
    }
    // The slowest recorded cycle of each task (host time), from the controller state before it.
    for (task, state, frame) in host_stages(3, false) {
        g.bench_function(format!("worst_{task}"), |b| {
            b.iter_batched_ref(
                || state.clone(),
                |c| black_box(c.step(black_box(&frame))),
                criterion::BatchSize::SmallInput,
            )
        });
    }
    g.bench_function("observation_and_normalisation", |b| {
        b.iter(|| black_box(norm.apply(&build_observation(AgentRole::LeftArm, black_box(&inputs)))))
    });
    let x = norm.apply(&build_observation(AgentRole::LeftArm, &inputs)).expect("finite");
    let mut scratch = MlpScratch::new();
    g.bench_function("policy_forward_64x64", |b| {
        b.iter(|| black_box(net.forward(black_box(&x), &mut scratch)))
    });
    g.bench_function("ik_phase_step", |b| {
        b.iter(|| {
            let pose = marc_ik::path::interpolate_pose(&tip, black_box(&goal), 0.5);
            black_box(left.solve_nearest(&pose, ToolFrame::Fingertips, &selftest::START_Q[0]))
        })
    });
    let mut k = 0;
    g.bench_function("safety_filter_f32", |b| {
        b.iter(|| {
            k = (k + 1) % states.len();
            let (q, qdot_ref) = states[k];
            let input = FilterInput {
                q,
                qdot_ref,
                qdot_prev: [[0.0; 7]; 2],
                base_ref: None,
                base_prev: [0.0; 3],
                obstacles: &obstacles,
                held: [None, None],
                allowed: &[],
                arm_weight: [1.0; 2],
            };
            black_box(filter.filter(black_box(&input)))
        })
    });
    g.finish();
    c.final_summary();
    median_table(
        "control_cycle",
        &[
            ("two_arm_decision", "whole cycle, two-arm task, decision cycle (2 policies run)"),
            ("box_decision", "whole cycle, box task, decision cycle (3 policies run)"),
            ("two_arm_mean", "whole cycle, two-arm task, decimation 10 (median over the stream)"),
            ("box_mean", "whole cycle, box task, decimation 10 (median over the stream)"),
            ("worst_bolt-pick-place", "task 1's slowest recorded cycle (cycle-budget replay)"),
            ("worst_beam-plate", "task 2's slowest recorded cycle"),
            ("worst_bolt-handover", "task 3's slowest recorded cycle"),
            ("worst_box-transport", "task 4's slowest recorded cycle"),
            ("observation_and_normalisation", "one observation, built and normalised"),
            ("policy_forward_64x64", "one policy forward pass, 64 → 64 → 64 → 7"),
            ("ik_phase_step", "one IK-phase step (pose on the line + solve_nearest), f32"),
            ("safety_filter_f32", "safety filter, f32, the stream's states with random proposals"),
        ],
        None,
    );
}
