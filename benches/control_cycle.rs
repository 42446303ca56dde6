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
use marc_controller::frames::SensorFrame;
use marc_controller::policy::{Mlp, MlpScratch, Normalizer};
use marc_controller::safety::{FilterConfig, FilterInput, Obstacle, SHIPPED_COLLISION_MODEL, SafetyFilter};
use marc_controller::selftest;
use marc_controller::task::observation::{ObservationInputs, build_observation};
use marc_controller::task::{AgentRole, OBS_DIM, POLICY_WIDTH, TaskId};
use marc_controller::{CommandFrame, Controller};
use marc_ik::{ArmModel, LEFT_ARM, RIGHT_ARM, ToolFrame};

mod support;
use support::{Rng, median_table};

const TWO_ARM: &[u8] = include_bytes!("../controller/tests/data/golden-bolt-pick-place.bundle");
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
            "policy" => {
                let mut scratch = MlpScratch::new();
                let x = norm.apply(&build_observation(AgentRole::LeftArm, &inputs)).expect("finite");
                for _ in 0..n {
                    black_box(net.forward(black_box(&x), &mut scratch));
                }
            }
            _ => eprintln!("MARC_COUNT parts: two-arm, box, two-arm-decision, box-decision, policy"),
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
            ("observation_and_normalisation", "one observation, built and normalised"),
            ("policy_forward_64x64", "one policy forward pass, 64 → 64 → 64 → 7"),
            ("ik_phase_step", "one IK-phase step (pose on the line + solve_nearest), f32"),
            ("safety_filter_f32", "safety filter, f32, the stream's states with random proposals"),
        ],
        None,
    );
}
