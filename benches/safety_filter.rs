//! Safety-filter benchmarks: the whole filter per cycle (geometry + QP assembly + solve) for a
//! typical and a crowded state, the QP solve alone, and clarabel on the same QPs.
//!
//! Run: `cargo bench --bench safety_filter` (add `-- --quick` for a shorter run). Instruction
//! counts of the crowded case: `bash benches/instructions.sh --filter`.

use std::hint::black_box;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT};
use criterion::Criterion;
use marc_controller::safety::filter::{FilterConfig, FilterInput, Obstacle, SafetyFilter};
use marc_controller::safety::geometry::{Capsule, Cuboid, Shape};
use marc_controller::safety::qp::{QpProblem, QpSolver, QpStatus};
use marc_controller::safety::{MAX_PAIRS, MAX_VARS, SHIPPED_COLLISION_MODEL};
use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, RIGHT_ARM};
use nalgebra::{Matrix3, Vector3};

mod support;
use support::{Rng, median_table};

struct Instance {
    q: [[f64; ARM_DOF]; 2],
    qdot_ref: [[f64; ARM_DOF]; 2],
    held: [Option<Capsule<f64>>; 2],
    problem: QpProblem<f64, MAX_VARS, MAX_PAIRS>,
}

fn obstacles() -> [Obstacle<f64>; 2] {
    let table = Shape::Cuboid(Cuboid {
        pose: marc_ik::pose::pose(Matrix3::identity(), Vector3::new(0.85, 0.0, 0.70)),
        half_extents: Vector3::new(0.30, 0.50, 0.05),
    });
    let beam = Shape::Capsule(Capsule {
        a: Vector3::new(0.7, -0.6, 1.25),
        b: Vector3::new(0.7, 0.6, 1.25),
        radius: 0.05,
    });
    [Obstacle { shape: table, collides_with_held: true }, Obstacle { shape: beam, collides_with_held: true }]
}

fn filter() -> SafetyFilter<f64> {
    let c = FilterConfig::<f64>::default_100hz();
    SafetyFilter::new(
        ArmModel::new(&LEFT_ARM).expect("l"),
        ArmModel::new(&RIGHT_ARM).expect("r"),
        &SHIPPED_COLLISION_MODEL,
        c,
    )
    .expect("config")
}

/// Seeded states, kept when their pair count is within `rows`.
fn instances(seed: u64, rows: std::ops::RangeInclusive<usize>, count: usize, crowded: bool) -> Vec<Instance> {
    let arm = ArmModel::<f64>::new(&LEFT_ARM).expect("arm");
    let mut rng = Rng::new(seed);
    let mut f = filter();
    let obs = obstacles();
    let mut out = Vec::new();
    let mut tries = 0;
    while out.len() < count && tries < 2_000_000 {
        tries += 1;
        let mut q = [[0.0; ARM_DOF]; 2];
        for (a, qa) in q.iter_mut().enumerate() {
            *qa = rng.config(&arm);
            if crowded {
                qa[0] = if a == 0 { rng.uniform(-1.3, -0.5) } else { rng.uniform(0.5, 1.3) };
                qa[1] = rng.uniform(0.8, 1.5);
                qa[3] = -rng.uniform(0.3, 1.2);
            }
        }
        let qdot_ref =
            [(); 2].map(|_| core::array::from_fn(|j| rng.uniform(-1.0, 1.0) * arm.speed_limits()[j]));
        let bolt = bolt();
        let held = if crowded { [Some(bolt), Some(bolt)] } else { [None, None] };
        let input = arm_input(q, qdot_ref, held, &obs);
        if f.build_problem(&input).is_err() {
            continue;
        }
        let p = f.problem().clone();
        if rows.contains(&p.m) {
            out.push(Instance { q, qdot_ref, held, problem: p });
        }
    }
    out
}

/// A cycle's input with the arms only: no base, no previous command (no acceleration limits).
fn arm_input<'a>(
    q: [[f64; ARM_DOF]; 2],
    qdot_ref: [[f64; ARM_DOF]; 2],
    held: [Option<Capsule<f64>>; 2],
    obstacles: &'a [Obstacle<f64>],
) -> FilterInput<'a, f64> {
    FilterInput {
        q,
        qdot_ref,
        qdot_prev: [[0.0; ARM_DOF]; 2],
        base_ref: None,
        base_prev: [0.0; 3],
        obstacles,
        held,
        allowed: &[],
        arm_weight: [1.0; 2],
    }
}

/// A bolt held in the gripper (link-7 frame): 10 cm long, 8 mm radius, between the fingers.
fn bolt() -> Capsule<f64> {
    Capsule { a: Vector3::new(0.0, 0.0, 0.13), b: Vector3::new(0.0, 0.0, 0.23), radius: 0.008 }
}

fn clarabel_solve(p: &QpProblem<f64, MAX_VARS, MAX_PAIRS>) -> bool {
    let n = p.n;
    let pd: Vec<Vec<f64>> =
        (0..n).map(|i| (0..n).map(|j| if i == j { p.weight[i] } else { 0.0 }).collect()).collect();
    let pm = CscMatrix::from(&pd).to_triu();
    let q: Vec<f64> = (0..n).map(|i| -p.weight[i] * p.reference[i]).collect();
    let mut a = Vec::new();
    let mut b = Vec::new();
    for i in 0..n {
        let mut lo = vec![0.0; n];
        lo[i] = -1.0;
        a.push(lo);
        b.push(-p.lower[i]);
        let mut hi = vec![0.0; n];
        hi[i] = 1.0;
        a.push(hi);
        b.push(p.upper[i]);
    }
    for k in 0..p.m {
        a.push((0..n).map(|i| -p.rows[k][i]).collect());
        b.push(-p.rhs[k]);
    }
    let am = CscMatrix::from(&a);
    let settings = DefaultSettingsBuilder::default().verbose(false).build().expect("settings");
    let mut s =
        DefaultSolver::new(&pm, &q, &am, &b, &[NonnegativeConeT(b.len())], settings).expect("clarabel");
    s.solve();
    matches!(s.solution.status, clarabel::solver::SolverStatus::Solved)
}

/// A closed-loop sequence: both arms, holding bolts, driven towards one point above the table at
/// the speed limits, 100 Hz; the inputs of every cycle, in order (the filter warm-starts from
/// the previous cycle, as in the running controller).
/// One cycle's joint positions and proposal, both arms.
type CycleInput = ([[f64; ARM_DOF]; 2], [[f64; ARM_DOF]; 2]);

fn pressing_sequence() -> Vec<CycleInput> {
    let arms = [ArmModel::<f64>::new(&LEFT_ARM).expect("l"), ArmModel::<f64>::new(&RIGHT_ARM).expect("r")];
    let down = |x: f64, y: f64, z: f64| {
        marc_ik::pose::pose(marc_ik::pose::rot_y(std::f64::consts::PI), Vector3::new(x, y, z))
    };
    let ready = [0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0];
    let fingertips = marc_ik::ToolFrame::Fingertips;
    let ql = arms[0].solve_nearest(&down(0.85, 0.30, 1.0), fingertips, &ready).expect("start").q;
    let qr = arms[1].solve_nearest(&down(0.85, -0.30, 1.0), fingertips, &ready).expect("start").q;
    let gl = arms[0].solve_nearest(&down(0.85, 0.0, 0.90), fingertips, &ql).expect("goal").q;
    let gr = arms[1].solve_nearest(&down(0.85, 0.0, 0.90), fingertips, &qr).expect("goal").q;
    let (goal, mut q) = ([gl, gr], [ql, qr]);
    let mut f = filter();
    let obs = obstacles();
    let bolt = bolt();
    let mut prev = [[0.0; ARM_DOF]; 2];
    let mut out = Vec::new();
    for _ in 0..300 {
        let qdot_ref: [[f64; ARM_DOF]; 2] = core::array::from_fn(|a| {
            core::array::from_fn(|j| {
                (8.0 * (goal[a][j] - q[a][j])).clamp(-arms[a].speed_limits()[j], arms[a].speed_limits()[j])
            })
        });
        out.push((q, qdot_ref));
        let r = f.filter(&FilterInput {
            q,
            qdot_ref,
            qdot_prev: prev,
            base_ref: None,
            base_prev: [0.0; 3],
            obstacles: &obs,
            held: [Some(bolt), Some(bolt)],
            allowed: &[],
            arm_weight: [1.0; 2],
        });
        for (qa, va) in q.iter_mut().zip(r.qdot.iter()) {
            for (x, v) in qa.iter_mut().zip(va.iter()) {
                *x += v * 0.01;
            }
        }
        prev = r.qdot;
    }
    out
}

fn main() {
    let typical = instances(0x5AFE_0001, 1..=12, 200, false);
    let crowded = instances(0x5AFE_0002, 28..=36, 200, true);
    let obs = obstacles();
    let mean_rows =
        |v: &[Instance]| v.iter().map(|i| i.problem.m).sum::<usize>() as f64 / v.len().max(1) as f64;
    println!(
        "\ninstances: typical {} (mean {:.1} pairs in the QP), crowded {} (mean {:.1} pairs; 14 variables, both arms holding a bolt, table and beam)",
        typical.len(),
        mean_rows(&typical),
        crowded.len(),
        mean_rows(&crowded)
    );
    if let Ok(spec) = std::env::var("MARC_COUNT") {
        // `part:cycles` on the crowded set, then exit: for callgrind instruction counts
        // (`benches/instructions.sh --filter`).
        let (part, n) = spec.split_once(':').unwrap_or((spec.as_str(), "0"));
        let n: usize = n.parse().unwrap_or(0);
        let mut f = filter();
        let mut solver = QpSolver::<f64, MAX_VARS, MAX_PAIRS>::default();
        for k in 0..n {
            let i = &crowded[k % crowded.len()];
            let input = arm_input(i.q, i.qdot_ref, i.held, &obs);
            match part {
                "solve" => {
                    black_box(solver.solve(black_box(&i.problem), &[]));
                }
                "assembly" => {
                    black_box(f.build_problem(black_box(&input)).is_ok());
                }
                _ => {
                    f.reset();
                    black_box(f.filter(black_box(&input)));
                }
            }
        }
        return;
    }
    let mut solver = QpSolver::<f64, MAX_VARS, MAX_PAIRS>::default();
    for (name, set) in [("typical", &typical), ("crowded", &crowded)] {
        let iters: Vec<u32> = set.iter().map(|i| solver.solve(&i.problem, &[]).iterations).collect();
        let solved = set.iter().filter(|i| solver.solve(&i.problem, &[]).status == QpStatus::Solved).count();
        let mut sorted = iters.clone();
        sorted.sort_unstable();
        println!(
            "{name}: {solved}/{} solved, iterations median {} max {}",
            set.len(),
            sorted[sorted.len() / 2],
            sorted[sorted.len() - 1]
        );
    }

    let sequence = pressing_sequence();
    {
        let mut f = filter();
        let bolt = bolt();
        let (mut rows, mut iters) = (Vec::new(), Vec::new());
        for (q, r) in &sequence {
            let out = f.filter(&arm_input(*q, *r, [Some(bolt), Some(bolt)], &obs));
            rows.push(out.report.pairs_in_qp as usize);
            iters.push(out.report.iterations);
        }
        iters.sort_unstable();
        println!(
            "closed-loop sequence: {} cycles, mean {:.1} barrier rows (max {}), warm-started iterations median {} max {}",
            sequence.len(),
            rows.iter().sum::<usize>() as f64 / rows.len() as f64,
            rows.iter().max().unwrap_or(&0),
            iters[iters.len() / 2],
            iters[iters.len() - 1]
        );
    }
    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("safety_filter");
    {
        let mut f = filter();
        let bolt = bolt();
        let mut k = 0;
        g.bench_function("filter_closed_loop_warm", |b| {
            b.iter(|| {
                k = (k + 1) % sequence.len();
                let (q, r) = &sequence[k];
                let input = arm_input(*q, *r, [Some(bolt), Some(bolt)], &obs);
                black_box(f.filter(black_box(&input)))
            })
        });
    }
    for (name, set) in [("typical", &typical), ("crowded", &crowded)] {
        let mut f = filter();
        let mut k = 0;
        g.bench_function(format!("filter_{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % set.len();
                let i = &set[k];
                f.reset();
                let input = arm_input(i.q, i.qdot_ref, i.held, &obs);
                black_box(f.filter(black_box(&input)))
            })
        });
        let mut f = filter();
        let mut k = 0;
        g.bench_function(format!("assembly_{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % set.len();
                let i = &set[k];
                let input = arm_input(i.q, i.qdot_ref, i.held, &obs);
                black_box(f.build_problem(black_box(&input)).is_ok())
            })
        });
        let mut k = 0;
        g.bench_function(format!("qp_solve_{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % set.len();
                black_box(solver.solve(black_box(&set[k].problem), &[]).status)
            })
        });
        let mut k = 0;
        g.bench_function(format!("clarabel_{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % set.len();
                black_box(clarabel_solve(black_box(&set[k].problem)))
            })
        });
    }
    g.finish();
    c.final_summary();
    median_table(
        "safety_filter",
        &[
            ("filter_typical", "whole filter, typical state (geometry + assembly + solve)"),
            ("filter_crowded", "whole filter, crowded state (~32 pairs)"),
            (
                "filter_closed_loop_warm",
                "whole filter per cycle, closed loop pressing the arms together (warm start)",
            ),
            ("assembly_typical", "geometry + QP assembly alone, typical"),
            ("assembly_crowded", "geometry + QP assembly alone, crowded"),
            ("qp_solve_typical", "QP solve alone, typical"),
            ("qp_solve_crowded", "QP solve alone, crowded"),
            ("clarabel_typical", "clarabel, typical (setup + solve)"),
            ("clarabel_crowded", "clarabel, crowded (setup + solve)"),
        ],
        Some(("qp_solve_crowded", "clarabel_crowded")),
    );
}
