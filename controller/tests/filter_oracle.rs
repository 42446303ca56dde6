//! Acceptance: on 10,000 filter problems assembled from real robot states (random configurations,
//! near contact, near joint limits, singular arms, parallel capsules, with and without the base
//! twist and acceleration limits) our QP matches clarabel, both agree on infeasibility, the KKT
//! residuals are tiny, safe proposals come back unchanged and every output satisfies every
//! constraint.
#![allow(clippy::needless_range_loop)] // variable indices are the data's structure

mod support;

use marc_controller::safety::filter::{ARM_VARS, FilterConfig, FilterInput, Obstacle, SafetyFilter};
use marc_controller::safety::geometry::{Capsule, Cuboid, HalfSpace, Shape};
use marc_controller::safety::qp::QpSolver;
use marc_controller::safety::{MAX_PAIRS, MAX_VARS, SHIPPED_COLLISION_MODEL};
use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, RIGHT_ARM, Real};
use nalgebra::{Matrix3, Vector3};
use support::{Oracle, OracleTally, Rng, active_condition, clarabel_solve};

fn filter<T: Real>(config: FilterConfig<T>) -> SafetyFilter<T> {
    SafetyFilter::new(
        ArmModel::new(&LEFT_ARM).expect("left"),
        ArmModel::new(&RIGHT_ARM).expect("right"),
        &SHIPPED_COLLISION_MODEL,
        config,
    )
    .expect("valid config")
}

fn table<T: Real>() -> Obstacle<T> {
    Obstacle {
        shape: Shape::Cuboid(Cuboid {
            pose: marc_ik::pose::pose(Matrix3::identity(), Vector3::new(T::of(0.85), T::zero(), T::of(0.70))),
            half_extents: Vector3::new(T::of(0.30), T::of(0.50), T::of(0.05)),
        }),
        collides_with_held: true,
    }
}

fn floor<T: Real>() -> Obstacle<T> {
    Obstacle {
        shape: Shape::HalfSpace(HalfSpace { normal: Vector3::z(), offset: T::zero() }),
        collides_with_held: true,
    }
}

/// A random robot state of one of several kinds.
struct State {
    q: [[f64; ARM_DOF]; 2],
    qdot_ref: [[f64; ARM_DOF]; 2],
    qdot_prev: [[f64; ARM_DOF]; 2],
    base: Option<[f64; 3]>,
    held: [Option<Capsule<f64>>; 2],
}

fn random_state(rng: &mut Rng, arm: &ArmModel<f64>) -> State {
    let lo = arm.lower_limits();
    let hi = arm.upper_limits();
    let mut q = [[0.0; ARM_DOF]; 2];
    let kind = rng.below(5);
    for a in 0..2 {
        for j in 0..ARM_DOF {
            q[a][j] = rng.uniform(lo[j], hi[j]);
        }
        match kind {
            // Arms reaching towards the middle: near contact between them.
            0 => {
                q[a][1] = rng.uniform(0.6, 1.6);
                q[a][0] = if a == 0 { rng.uniform(-1.6, -0.3) } else { rng.uniform(0.3, 1.6) };
                q[a][3] = -rng.uniform(0.2, 1.5);
            }
            // Near a joint limit (some just inside the margin, some past it).
            1 => {
                let j = rng.below(ARM_DOF);
                q[a][j] = if rng.chance(0.5) {
                    hi[j] - rng.uniform(-0.03, 0.05)
                } else {
                    lo[j] + rng.uniform(-0.03, 0.05)
                };
                q[a][j] = q[a][j].clamp(lo[j], hi[j]);
            }
            // Singular arms: rank-deficient Jacobians.
            2 => {
                q[a][1] = 0.0;
                q[a][3] = if rng.chance(0.5) { 0.0 } else { q[a][3] };
                q[a][5] = 0.0;
            }
            // Parallel forearms, side by side.
            3 => {
                q[a] = [0.0, 0.9, 0.0, -1.2, 0.0, 0.3, 0.0];
                q[a][0] = if a == 0 { -rng.uniform(0.3, 0.45) } else { rng.uniform(0.3, 0.45) };
            }
            _ => {}
        }
    }
    let mut qdot_ref = [[0.0; ARM_DOF]; 2];
    let mut qdot_prev = [[0.0; ARM_DOF]; 2];
    for a in 0..2 {
        for j in 0..ARM_DOF {
            let v = arm.speed_limits()[j];
            qdot_ref[a][j] = rng.uniform(-1.3 * v, 1.3 * v);
            qdot_prev[a][j] = rng.uniform(-v, v);
        }
    }
    let base = if rng.chance(0.2) {
        Some([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-1.2, 1.2)])
    } else {
        None
    };
    let bolt = Capsule { a: Vector3::new(0.0, 0.0, 0.13), b: Vector3::new(0.0, 0.0, 0.23), radius: 0.008 };
    let held =
        [if rng.chance(0.2) { Some(bolt) } else { None }, if rng.chance(0.2) { Some(bolt) } else { None }];
    State { q, qdot_ref, qdot_prev, base, held }
}

fn config(rng: &mut Rng) -> FilterConfig<f64> {
    let mut c = FilterConfig::<f64>::default_100hz();
    if rng.chance(0.3) {
        // Acceleration limits make some instances infeasible (cannot stop before a limit).
        c.joint_acceleration = [rng.uniform(2.0, 20.0); ARM_DOF];
    }
    if rng.chance(0.5) {
        c.dt = 0.1;
        c.activation_distance = 0.3;
    }
    for w in c.joint_weight.iter_mut() {
        *w = rng.uniform(0.2, 5.0);
    }
    c
}

#[test]
fn matches_clarabel_on_10000_robot_states() {
    let mut rng = Rng::new(0xF117_0001);
    let arm = ArmModel::<f64>::new(&LEFT_ARM).expect("left");
    let obstacles = [table::<f64>(), floor::<f64>()];
    let mut solver = QpSolver::<f64, MAX_VARS, MAX_PAIRS>::default();
    let mut tally = OracleTally::default();
    let (mut with_rows, mut max_rows) = (0, 0);
    for case in 0..10_000 {
        let s = random_state(&mut rng, &arm);
        let mut f = filter(config(&mut rng));
        let input = FilterInput {
            q: s.q,
            qdot_ref: s.qdot_ref,
            qdot_prev: s.qdot_prev,
            base_ref: s.base,
            base_prev: [0.0; 3],
            obstacles: &obstacles,
            held: s.held,
            allowed: &[],
            arm_weight: [1.0; 2],
        };
        f.build_problem(&input).expect("finite input");
        let p = f.problem().clone();
        if p.m > 0 {
            with_rows += 1;
        }
        max_rows = max_rows.max(p.m);
        let ours = solver.solve(&p, &[]);
        if tally.check(case, &p, &ours).is_some() {
            // The filter itself returns the same motion.
            let out = f.filter(&input);
            for i in 0..ARM_VARS {
                assert_eq!(out.qdot[i / ARM_DOF][i % ARM_DOF].to_bits(), ours.x[i].to_bits());
            }
        }
    }
    println!("{}; {with_rows} with barrier rows (max {max_rows})", tally.summary());
    assert!(
        tally.infeasible > 20 && with_rows > 3000,
        "the corpus must exercise infeasible and contact cases"
    );
    assert!(tally.kkt_ok());
    assert!(tally.worst_iterations < FilterConfig::<f64>::default_100hz().max_iterations);
}

#[test]
fn f32_filter_matches_clarabel_within_1e_4() {
    let mut rng = Rng::new(0xF117_0002);
    let arm = ArmModel::<f64>::new(&LEFT_ARM).expect("left");
    let obstacles = [table::<f32>(), floor::<f32>()];
    let (mut worst, mut worst_ill, mut worst_violation) = (0.0f64, 0.0f64, 0.0f64);
    let (mut compared, mut well_conditioned, mut ill) = (0, 0, 0);
    for case in 0..2000 {
        let s = random_state(&mut rng, &arm);
        let c64 = config(&mut rng);
        let c = FilterConfig::<f32> {
            dt: c64.dt as f32,
            safety_distance: c64.safety_distance as f32,
            activation_distance: c64.activation_distance as f32,
            gamma: c64.gamma as f32,
            joint_margin: c64.joint_margin as f32,
            joint_acceleration: c64.joint_acceleration.map(|x| x as f32),
            joint_weight: c64.joint_weight.map(|x| x as f32),
            base_speed: c64.base_speed.map(|x| x as f32),
            base_acceleration: c64.base_acceleration.map(|x| x as f32),
            base_weight: c64.base_weight.map(|x| x as f32),
            max_iterations: c64.max_iterations,
        };
        let mut f = filter(c);
        let m32 = |a: [[f64; ARM_DOF]; 2]| a.map(|r| r.map(|x| x as f32));
        let held = s.held.map(|h| {
            h.map(|c| Capsule { a: c.a.map(|x| x as f32), b: c.b.map(|x| x as f32), radius: c.radius as f32 })
        });
        let input = FilterInput {
            q: m32(s.q),
            qdot_ref: m32(s.qdot_ref),
            qdot_prev: m32(s.qdot_prev),
            base_ref: s.base.map(|b| b.map(|x| x as f32)),
            base_prev: [0.0; 3],
            obstacles: &obstacles,
            held,
            allowed: &[],
            arm_weight: [1.0; 2],
        };
        let out = f.filter(&input);
        // The oracle solves the f32 problem's data in f64.
        let p32 = f.problem();
        let mut p = marc_controller::safety::qp::QpProblem::<f64, MAX_VARS, MAX_PAIRS>::new(p32.n);
        for i in 0..p32.n {
            p.weight[i] = p32.weight[i] as f64;
            p.reference[i] = p32.reference[i] as f64;
            p.lower[i] = p32.lower[i] as f64;
            p.upper[i] = p32.upper[i] as f64;
        }
        for k in 0..p32.m {
            p.push_row(&p32.rows[k].map(|x| x as f64), p32.rhs[k] as f64);
        }
        if let Oracle::Solved(x) = clarabel_solve(&p) {
            if out.report.outcome != marc_controller::safety::FilterOutcome::Solved {
                panic!(
                    "case {case}: clarabel solved the f32 problem, the f32 filter said {:?}",
                    out.report.outcome
                );
            }
            let mut case_worst = 0.0f64;
            for i in 0..ARM_VARS {
                let d = (x[i] - out.qdot[i / ARM_DOF][i % ARM_DOF] as f64).abs();
                case_worst = case_worst.max(d);
            }
            // The exact optimum's active set (our f64 solver agrees with the oracle to 1e-9 on
            // the f64 corpus) and its conditioning.
            let exact = QpSolver::<f64, MAX_VARS, MAX_PAIRS>::default().solve(&p, &[]);
            let cond = active_condition(&p, exact.active_set());
            let xo: [f64; MAX_VARS] = core::array::from_fn(|i| {
                if i < ARM_VARS {
                    out.qdot[i / ARM_DOF][i % ARM_DOF] as f64
                } else if i < p.n {
                    out.base[i - ARM_VARS] as f64
                } else {
                    0.0
                }
            });
            let violation = (0..p.constraint_count()).map(|c| -p.slack(c as u16, &xo)).fold(0.0f64, f64::max);
            worst_violation = worst_violation.max(violation);
            if cond <= 1e3 {
                worst = worst.max(case_worst);
                well_conditioned += 1;
            } else {
                ill += 1;
                worst_ill = worst_ill.max(case_worst);
            }
            compared += 1;
        }
    }
    println!(
        "f32: {compared} compared; {well_conditioned} with active-set condition <= 1e3: worst |x - x_clarabel| \
         {worst:.2e}; {ill} worse conditioned: worst {worst_ill:.2e}; worst constraint violation (all) {worst_violation:.1e}"
    );
    // f32 arithmetic is good to cond · 6e-8: the 1e-4 bar holds where cond <= 1e3. On worse
    // conditioned instances (nearly opposite barrier rows of a state penetrating on two sides:
    // the feasible set is a thin wedge) only safety is checked: the output violates no
    // constraint by more than the f32 tolerance.
    assert!(worst <= 1e-4, "f32 differs by {worst}");
    assert!(worst_violation <= 1e-5, "f32 output violates a constraint by {worst_violation}");
    assert!(well_conditioned > 1500, "{well_conditioned}");
}

#[test]
fn safe_proposals_come_back_unchanged_and_outputs_are_feasible() {
    let mut rng = Rng::new(0xF117_0003);
    let arm = ArmModel::<f64>::new(&LEFT_ARM).expect("left");
    let obstacles = [table::<f64>(), floor::<f64>()];
    let (mut unchanged, mut checked) = (0, 0);
    for _ in 0..3000 {
        let s = random_state(&mut rng, &arm);
        let mut f = filter(FilterConfig::default_100hz());
        // A small proposal: mostly safe.
        let qdot_ref = s.qdot_ref.map(|r| r.map(|x| x * 0.05));
        let input = FilterInput {
            q: s.q,
            qdot_ref,
            qdot_prev: [[0.0; ARM_DOF]; 2],
            base_ref: None,
            base_prev: [0.0; 3],
            obstacles: &obstacles,
            held: [None, None],
            allowed: &[],
            arm_weight: [1.0; 2],
        };
        f.build_problem(&input).expect("finite");
        let p = f.problem().clone();
        let out = f.filter(&input);
        if out.report.outcome != marc_controller::safety::FilterOutcome::Solved {
            continue;
        }
        checked += 1;
        let x: [f64; MAX_VARS] =
            core::array::from_fn(|i| if i < ARM_VARS { out.qdot[i / ARM_DOF][i % ARM_DOF] } else { 0.0 });
        let proposal_safe = (0..p.constraint_count()).all(|c| {
            let r: [f64; MAX_VARS] =
                core::array::from_fn(|i| if i < ARM_VARS { qdot_ref[i / ARM_DOF][i % ARM_DOF] } else { 0.0 });
            p.slack(c as u16, &r) >= 0.0
        });
        if proposal_safe {
            assert_eq!(out.qdot, qdot_ref, "a safe proposal must pass bit for bit");
            assert!(!out.report.intervened);
            unchanged += 1;
        }
        for c in 0..p.constraint_count() {
            assert!(p.slack(c as u16, &x) >= -1e-9, "constraint {c} violated by {}", p.slack(c as u16, &x));
        }
    }
    println!("{checked} solved, {unchanged} safe proposals passed unchanged");
    assert!(unchanged > 500 && checked > 2000);
}

#[test]
fn non_finite_input_gives_the_braking_fallback() {
    let mut c = FilterConfig::<f64>::default_100hz();
    c.joint_acceleration = [10.0; ARM_DOF];
    let mut f = filter(c);
    let mut q = [[0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0]; 2];
    q[1][3] = f64::NAN;
    let prev = [[0.5; ARM_DOF]; 2];
    let out = f.filter(&FilterInput {
        q,
        qdot_ref: [[0.1; ARM_DOF]; 2],
        qdot_prev: prev,
        base_ref: None,
        base_prev: [0.0; 3],
        obstacles: &[],
        held: [None, None],
        allowed: &[],
        arm_weight: [1.0; 2],
    });
    assert_eq!(out.report.outcome, marc_controller::safety::FilterOutcome::NonFiniteInput);
    // Brakes at 10 rad/s² for one 10 ms cycle: 0.5 -> 0.4 rad/s.
    for v in out.qdot.iter().flatten() {
        assert!((v - 0.4).abs() < 1e-12, "{v}");
    }
    let bad_obstacle = [Obstacle {
        shape: Shape::HalfSpace(HalfSpace { normal: Vector3::new(0.0, 0.0, f64::INFINITY), offset: 0.0 }),
        collides_with_held: true,
    }];
    let out = f.filter(&FilterInput {
        q: [[0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0]; 2],
        qdot_ref: [[0.1; ARM_DOF]; 2],
        qdot_prev: [[0.0; ARM_DOF]; 2],
        base_ref: None,
        base_prev: [0.0; 3],
        obstacles: &bad_obstacle,
        held: [None, None],
        allowed: &[],
        arm_weight: [1.0; 2],
    });
    assert_eq!(out.report.outcome, marc_controller::safety::FilterOutcome::NonFiniteInput);
    assert_eq!(out.qdot, [[0.0; ARM_DOF]; 2]);
}

/// An arm's objective weight gives it priority: pressing both grippers together, the arm
/// weighted 100 keeps nearly its proposal and the other gives way; the same output for weights
/// [1, 1] changes both. A weight that is not positive and finite is refused like a NaN.
#[test]
fn arm_weight_gives_an_arm_priority() {
    use marc_ik::{ToolFrame, pose};
    let mut f = filter(FilterConfig::<f64>::default_100hz());
    let arms = f.arms().clone();
    let down = |y: f64| pose::pose(pose::rot_y(std::f64::consts::PI), Vector3::new(0.85, y, 1.0));
    let ready = [0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0];
    let solve =
        |a: usize, y: f64| arms[a].solve_nearest(&down(y), ToolFrame::Fingertips, &ready).expect("ik").q;
    let q = [solve(0, 0.12), solve(1, -0.12)];
    let goal = [solve(0, -0.02), solve(1, 0.02)];
    let qdot_ref: [[f64; ARM_DOF]; 2] = core::array::from_fn(|a| {
        core::array::from_fn(|j| {
            let v = arms[a].speed_limits()[j];
            ((goal[a][j] - q[a][j]) / 0.02).clamp(-v, v)
        })
    });
    let input = |arm_weight: [f64; 2]| FilterInput {
        q,
        qdot_ref,
        qdot_prev: [[0.0; ARM_DOF]; 2],
        base_ref: None,
        base_prev: [0.0; 3],
        obstacles: &[],
        held: [None, None],
        allowed: &[],
        arm_weight,
    };
    let change = |out: &marc_controller::safety::FilterOutput<f64>, a: usize| {
        out.qdot[a].iter().zip(qdot_ref[a].iter()).map(|(x, r)| (x - r).powi(2)).sum::<f64>().sqrt()
    };
    let even = f.filter(&input([1.0, 1.0]));
    assert_eq!(even.report.outcome, marc_controller::safety::FilterOutcome::Solved);
    assert!(even.report.active_pairs > 0, "the proposal must hit a barrier: {:?}", even.report);
    let left_first = f.filter(&input([100.0, 1.0]));
    assert_eq!(left_first.report.outcome, marc_controller::safety::FilterOutcome::Solved);
    let (even_l, even_r) = (change(&even, 0), change(&even, 1));
    let (first_l, first_r) = (change(&left_first, 0), change(&left_first, 1));
    assert!(even_l > 1e-3 && even_r > 1e-3, "both give way at equal weights: {even_l} {even_r}");
    assert!(
        first_l < 0.1 * even_l && first_r > even_r,
        "left {first_l} vs {even_l}, right {first_r} vs {even_r}"
    );
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let out = f.filter(&input([1.0, bad]));
        assert_eq!(out.report.outcome, marc_controller::safety::FilterOutcome::NonFiniteInput, "{bad}");
    }
}
