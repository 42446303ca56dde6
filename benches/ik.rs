//! IK benchmarks: forward kinematics, Jacobian, one ψ solve (8 branches), `solve_nearest`, and the
//! numerical peer (the `k` crate's Jacobian IK, loading the same URDF through urdf-rs) on the same
//! seeded targets. Prints success rates first, then criterion timings, then a Markdown table of
//! medians for the README.
//!
//! Run: `cargo bench --bench ik` (add `-- --quick` for a shorter run).

use std::hint::black_box;

use criterion::Criterion;
use k::InverseKinematicsSolver;
use k::nalgebra as na30;
use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, Pose, SwivelSolver, ToolFrame};

mod support;
use support::{Rng, median_table};

const TARGETS: usize = 1000;
/// Tolerance the peer must reach (our closed form reproduces poses to ~1e-12).
const PEER_TOL_M: f64 = 1e-6;
const PEER_TOL_RAD: f64 = 1e-5;

struct Case {
    target: Pose<f64>,
    near_start: [f64; ARM_DOF],
    cold_start: [f64; ARM_DOF],
}

fn cases(arm: &ArmModel<f64>) -> Vec<Case> {
    let mut rng = Rng::new(0xBE4C_0001);
    (0..TARGETS)
        .map(|_| {
            let q = rng.config(arm);
            let mut near = q;
            for (i, x) in near.iter_mut().enumerate() {
                let lo = arm.lower_limits()[i];
                let hi = arm.upper_limits()[i];
                *x = (*x + rng.uniform(-0.1, 0.1)).clamp(lo, hi);
            }
            Case { target: arm.forward(&q, ToolFrame::Flange), near_start: near, cold_start: rng.config(arm) }
        })
        .collect()
}

fn to_k_pose(p: &Pose<f64>) -> na30::Isometry3<f64> {
    let m = p.rotation.matrix();
    let r = na30::Matrix3::new(
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 0)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 0)],
        m[(2, 1)],
        m[(2, 2)],
    );
    let q = na30::UnitQuaternion::from_rotation_matrix(&na30::Rotation3::from_matrix_unchecked(r));
    let t = p.translation.vector;
    na30::Isometry3::from_parts(na30::Translation3::new(t.x, t.y, t.z), q)
}

fn k_error(a: &na30::Isometry3<f64>, b: &na30::Isometry3<f64>) -> (f64, f64) {
    ((a.translation.vector - b.translation.vector).norm(), a.rotation.angle_to(&b.rotation))
}

/// Fraction of targets the `k` solver reaches (within tolerance and limits) from the given starts.
fn k_success(
    chain: &k::SerialChain<f64>,
    solver: &k::JacobianIkSolver<f64>,
    cases: &[Case],
    start: impl Fn(&Case) -> [f64; ARM_DOF],
    tol: (f64, f64),
) -> f64 {
    let mut ok = 0;
    for c in cases {
        chain.set_joint_positions_clamped(&start(c));
        let target = to_k_pose(&c.target);
        if solver.solve(chain, &target).is_ok() {
            chain.update_transforms();
            let (dp, dr) = k_error(&chain.end_transform(), &target);
            if dp <= tol.0 && dr <= tol.1 {
                ok += 1;
            }
        }
    }
    ok as f64 / cases.len() as f64
}

fn ours_success(arm: &ArmModel<f64>, cases: &[Case], start: impl Fn(&Case) -> [f64; ARM_DOF]) -> f64 {
    let mut ok = 0;
    for c in cases {
        if let Ok(sol) = arm.solve_nearest(&c.target, ToolFrame::Flange, &start(c)) {
            let p = arm.forward(&sol.q, ToolFrame::Flange);
            let dp = (p.translation.vector - c.target.translation.vector).norm();
            let dr = marc_ik::pose::rotation_distance(p.rotation.matrix(), c.target.rotation.matrix());
            if dp <= 1e-9 && dr <= 1e-9 && arm.within_limits(&sol.q) {
                ok += 1;
            }
        }
    }
    ok as f64 / cases.len() as f64
}

fn main() {
    let arm = ArmModel::<f64>::new(&LEFT_ARM).expect("shipped arm");
    let arm32 = ArmModel::<f32>::new(&LEFT_ARM).expect("shipped arm");
    let cases = cases(&arm);
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/sim-harness/assets/marc_robot.urdf");
    let chain = k::Chain::<f64>::from_urdf_file(urdf).expect("k loads the URDF");
    let serial = k::SerialChain::from_end(chain.find("left_flange_joint").expect("flange joint"));
    assert_eq!(serial.dof(), ARM_DOF);
    // Same robot on both sides: k's FK of the URDF equals ours.
    for c in cases.iter().take(50) {
        serial.set_joint_positions_clamped(&c.cold_start);
        serial.update_transforms();
        let ours = to_k_pose(&arm.forward(&c.cold_start, ToolFrame::Flange));
        let (dp, dr) = k_error(&serial.end_transform(), &ours);
        assert!(dp < 1e-9 && dr < 1e-9, "k and marc-ik disagree on FK: {dp} m {dr} rad");
    }

    let tuned = k::JacobianIkSolver::new(PEER_TOL_M, PEER_TOL_RAD, 1.0, 200);
    let defaults = k::JacobianIkSolver::<f64>::default();
    let ready = [0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0];
    let tol = (PEER_TOL_M, PEER_TOL_RAD);
    println!(
        "\nSuccess on {TARGETS} reachable targets (FK of random in-limit configurations, seed 0xBE4C0001):"
    );
    println!("| solver | near start (±0.1 rad) | fixed start | random start |");
    println!("|---|---|---|---|");
    println!(
        "| marc-ik solve_nearest (pose ≤ 1e-9) | {:.1}% | {:.1}% | {:.1}% |",
        100.0 * ours_success(&arm, &cases, |c| c.near_start),
        100.0 * ours_success(&arm, &cases, |_| ready),
        100.0 * ours_success(&arm, &cases, |c| c.cold_start)
    );
    println!(
        "| k JacobianIkSolver tuned (1e-6 m, 1e-5 rad, ×1.0, 200 it) | {:.1}% | {:.1}% | {:.1}% |",
        100.0 * k_success(&serial, &tuned, &cases, |c| c.near_start, tol),
        100.0 * k_success(&serial, &tuned, &cases, |_| ready, tol),
        100.0 * k_success(&serial, &tuned, &cases, |c| c.cold_start, tol)
    );
    let dtol = (defaults.allowable_target_distance, defaults.allowable_target_angle);
    println!(
        "| k JacobianIkSolver defaults ({} m, {} rad) | {:.1}% | {:.1}% | {:.1}% |\n",
        dtol.0,
        dtol.1,
        100.0 * k_success(&serial, &defaults, &cases, |c| c.near_start, dtol),
        100.0 * k_success(&serial, &defaults, &cases, |_| ready, dtol),
        100.0 * k_success(&serial, &defaults, &cases, |c| c.cold_start, dtol)
    );

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("ik");
    let n = cases.len();
    let mut i = 0;
    let mut next = || {
        i = (i + 1) % n;
        &cases[i]
    };
    g.bench_function("fk_f64", |b| {
        b.iter(|| arm.forward(black_box(&next().cold_start), ToolFrame::Fingertips))
    });
    let q32: Vec<[f32; ARM_DOF]> = cases.iter().map(|c| c.cold_start.map(|x| x as f32)).collect();
    let mut j = 0;
    g.bench_function("fk_f32", |b| {
        b.iter(|| {
            j = (j + 1) % n;
            arm32.forward(black_box(&q32[j]), ToolFrame::Fingertips)
        })
    });
    g.bench_function("jacobian_f64", |b| {
        b.iter(|| {
            let f = arm.frames(black_box(&next().cold_start));
            f.tool_jacobian(ToolFrame::Fingertips)
        })
    });
    g.bench_function("psi_solve_8_branches_f64", |b| {
        b.iter(|| {
            let c = next();
            let s = SwivelSolver::new(&arm, black_box(&c.target), ToolFrame::Flange).ok()?;
            s.solve_all(black_box(0.3)).ok()
        })
    });
    g.bench_function("feasible_psi_8_branches_f64", |b| {
        b.iter(|| {
            let c = next();
            let s = SwivelSolver::new(&arm, black_box(&c.target), ToolFrame::Flange).ok()?;
            Some(s.feasible_psi_all().map(|set| set.len()))
        })
    });
    g.bench_function("solve_nearest_near_f64", |b| {
        b.iter(|| {
            let c = next();
            arm.solve_nearest(black_box(&c.target), ToolFrame::Flange, black_box(&c.near_start)).ok()
        })
    });
    g.bench_function("solve_nearest_random_f64", |b| {
        b.iter(|| {
            let c = next();
            arm.solve_nearest(black_box(&c.target), ToolFrame::Flange, black_box(&c.cold_start)).ok()
        })
    });
    let t32: Vec<(Pose<f32>, [f32; ARM_DOF])> = cases
        .iter()
        .map(|c| (marc_ik::pose::convert_pose(&c.target), c.near_start.map(|x| x as f32)))
        .collect();
    let mut k32 = 0;
    g.bench_function("solve_nearest_near_f32", |b| {
        b.iter(|| {
            k32 = (k32 + 1) % n;
            let (t, q) = &t32[k32];
            arm32.solve_nearest(black_box(t), ToolFrame::Flange, black_box(q)).ok()
        })
    });
    let targets_k: Vec<na30::Isometry3<f64>> = cases.iter().map(|c| to_k_pose(&c.target)).collect();
    let mut kk = 0;
    g.bench_function("k_jacobian_ik_near_f64", |b| {
        b.iter(|| {
            kk = (kk + 1) % n;
            serial.set_joint_positions_clamped(&cases[kk].near_start);
            tuned.solve(&serial, black_box(&targets_k[kk])).is_ok()
        })
    });
    g.finish();
    c.final_summary();

    median_table(
        "ik",
        &[
            ("fk_f64", "forward kinematics (fingertips), f64"),
            ("fk_f32", "forward kinematics (fingertips), f32"),
            ("jacobian_f64", "all link frames + 6x7 tool Jacobian, f64"),
            ("psi_solve_8_branches_f64", "one ψ solve, 8 branches, f64"),
            ("feasible_psi_8_branches_f64", "feasible ψ intervals, 8 branches, f64"),
            ("solve_nearest_near_f64", "solve_nearest, start ±0.1 rad, f64"),
            ("solve_nearest_random_f64", "solve_nearest, random start, f64"),
            ("solve_nearest_near_f32", "solve_nearest, start ±0.1 rad, f32"),
            ("k_jacobian_ik_near_f64", "k JacobianIkSolver (tuned), start ±0.1 rad"),
        ],
        Some(("solve_nearest_near_f64", "k_jacobian_ik_near_f64")),
    );
}
