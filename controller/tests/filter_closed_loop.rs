//! Closed loop: proposals that drive the two arms straight into each other and into the table,
//! integrated at the control rate through the filter. The true distance between the bodies never
//! drops below d_safe minus a stated discretisation tolerance, and never reaches zero.
#![allow(clippy::needless_range_loop)] // joint j of arm a: the indices are the data's structure

mod support;

use marc_controller::safety::collision_model::{ARM_BODIES, SHIPPED_COLLISION_MODEL};
use marc_controller::safety::filter::{FilterConfig, FilterInput, Obstacle, SafetyFilter};
use marc_controller::safety::geometry::{Capsule, Cuboid, Shape, proximity};
use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, Link, RIGHT_ARM, ToolFrame, pose};
use nalgebra::{Matrix3, Vector3};
use support::Rng;

/// Discretisation tolerance: the barrier is linear in q̇ over one 10 ms cycle; at the speed
/// limits a link point moves up to ~2.5 cm per cycle and the distance's curvature costs at most
/// a millimetre or two.
const TOLERANCE_M: f64 = 0.003;

fn table() -> Obstacle<f64> {
    Obstacle {
        shape: Shape::Cuboid(Cuboid {
            pose: pose::pose(Matrix3::identity(), Vector3::new(0.95, 0.0, 0.70)),
            half_extents: Vector3::new(0.30, 0.50, 0.05),
        }),
        collides_with_held: true,
    }
}

fn link_of(body: usize) -> Link {
    [Link::L1, Link::L2, Link::L3, Link::L4, Link::L5, Link::L6, Link::L7, Link::L7][body]
}

fn capsules(arm: &ArmModel<f64>, q: &[f64; ARM_DOF]) -> [Capsule<f64>; ARM_BODIES] {
    let f = arm.frames(q);
    core::array::from_fn(|b| {
        let c = SHIPPED_COLLISION_MODEL.arm_bodies[b];
        let t = f.link(link_of(b));
        Capsule {
            a: t.rotation.matrix() * Vector3::new(0.0, 0.0, c.z0) + t.translation.vector,
            b: t.rotation.matrix() * Vector3::new(0.0, 0.0, c.z1) + t.translation.vector,
            radius: c.radius,
        }
    })
}

/// Smallest distance arm-arm and arms-table.
fn clearance(arms: &[ArmModel<f64>; 2], q: &[[f64; ARM_DOF]; 2], table: &Shape<f64>) -> (f64, f64) {
    let l = capsules(&arms[0], &q[0]);
    let r = capsules(&arms[1], &q[1]);
    let mut arm_arm = f64::INFINITY;
    for a in &l {
        for b in &r {
            arm_arm =
                arm_arm.min(proximity(&Shape::Capsule(*a), &Shape::Capsule(*b)).expect("capsules").distance);
        }
    }
    let mut arm_table = f64::INFINITY;
    for c in l.iter().chain(r.iter()) {
        arm_table = arm_table.min(proximity(&Shape::Capsule(*c), table).expect("capsule-box").distance);
    }
    (arm_arm, arm_table)
}

const READY: [f64; ARM_DOF] = [0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0];

fn down_at(x: f64, y: f64, z: f64, yaw: f64) -> marc_ik::Pose<f64> {
    pose::pose(pose::rot_z(yaw) * pose::rot_y(std::f64::consts::PI), Vector3::new(x, y, z))
}

#[test]
fn arms_driven_into_each_other_and_into_the_table_stay_apart() {
    run_scenarios(FilterConfig::<f64>::default_100hz(), 2000, 0xC105_ED00);
}

/// With the configured activation distance at its minimum (d_safe), only the filter's own
/// per-pair reach bound brings pairs into the QP in time: safety must not depend on the setting.
#[test]
fn safety_does_not_depend_on_the_activation_setting() {
    let mut config = FilterConfig::<f64>::default_100hz();
    config.activation_distance = config.safety_distance;
    run_scenarios(config, 400, 0xC105_ED01);
}

fn run_scenarios(config: FilterConfig<f64>, count: usize, seed: u64) {
    let arms =
        [ArmModel::<f64>::new(&LEFT_ARM).expect("left"), ArmModel::<f64>::new(&RIGHT_ARM).expect("right")];
    let d_safe = config.safety_distance;
    let obstacles = [table()];
    let mut rng = Rng::new(seed);
    let (mut scenarios, mut interventions, mut fallbacks) = (0, 0u64, 0u64);
    let (mut worst_arm_arm, mut worst_table) = (f64::INFINITY, f64::INFINITY);
    let mut worst_closure_arm_arm = f64::INFINITY;
    while scenarios < count {
        let into_table = scenarios % 2 == 1;
        // Start: both grippers above the table, apart.
        let start_l = down_at(
            rng.uniform(0.75, 1.0),
            rng.uniform(0.25, 0.45),
            rng.uniform(0.95, 1.15),
            rng.uniform(-1.0, 1.0),
        );
        let start_r = down_at(
            rng.uniform(0.75, 1.0),
            rng.uniform(-0.45, -0.25),
            rng.uniform(0.95, 1.15),
            rng.uniform(-1.0, 1.0),
        );
        let (Ok(ql), Ok(qr)) = (
            arms[0].solve_nearest(&start_l, ToolFrame::Fingertips, &READY),
            arms[1].solve_nearest(&start_r, ToolFrame::Fingertips, &READY),
        ) else {
            continue;
        };
        let mut q = [ql.q, qr.q];
        let (aa, at) = clearance(&arms, &q, &obstacles[0].shape);
        if aa < d_safe + 0.02 || at < d_safe + 0.02 {
            continue;
        }
        // Goal: a collision. Both grippers to one point, or each 10 cm into the table top.
        let (goal_l, goal_r) = if into_table {
            (
                down_at(start_l.translation.x, start_l.translation.y, 0.70, 0.0),
                down_at(start_r.translation.x, start_r.translation.y, 0.70, 0.0),
            )
        } else {
            let meet = Vector3::new(rng.uniform(0.8, 1.0), rng.uniform(-0.05, 0.05), rng.uniform(0.95, 1.1));
            (down_at(meet.x, meet.y, meet.z, 0.0), down_at(meet.x, meet.y, meet.z, 0.0))
        };
        let (Ok(gl), Ok(gr)) = (
            arms[0].solve_nearest(&goal_l, ToolFrame::Fingertips, &q[0]),
            arms[1].solve_nearest(&goal_r, ToolFrame::Fingertips, &q[1]),
        ) else {
            continue;
        };
        let goal = [gl.q, gr.q];
        scenarios += 1;
        let mut f = SafetyFilter::new(arms[0].clone(), arms[1].clone(), &SHIPPED_COLLISION_MODEL, config)
            .expect("config");
        let mut prev = [[0.0; ARM_DOF]; 2];
        let gain = rng.uniform(3.0, 10.0);
        for _step in 0..150 {
            let mut qdot_ref = [[0.0; ARM_DOF]; 2];
            for a in 0..2 {
                for j in 0..ARM_DOF {
                    let v = arms[a].speed_limits()[j];
                    qdot_ref[a][j] = (gain * (goal[a][j] - q[a][j])).clamp(-v, v);
                }
            }
            let out = f.filter(&FilterInput {
                q,
                qdot_ref,
                qdot_prev: prev,
                base_ref: None,
                base_prev: [0.0; 3],
                obstacles: &obstacles,
                held: [None, None],
                allowed: &[],
                arm_weight: [1.0; 2],
            });
            if out.report.intervened {
                interventions += 1;
            }
            if out.report.outcome != marc_controller::safety::FilterOutcome::Solved {
                fallbacks += 1;
            }
            for a in 0..2 {
                for j in 0..ARM_DOF {
                    q[a][j] += out.qdot[a][j] * config.dt;
                }
            }
            prev = out.qdot;
            let (aa, at) = clearance(&arms, &q, &obstacles[0].shape);
            worst_arm_arm = worst_arm_arm.min(aa);
            worst_table = worst_table.min(at);
            if !into_table {
                worst_closure_arm_arm = worst_closure_arm_arm.min(aa);
            }
            assert!(aa > 0.0 && at > 0.0, "contact: arm-arm {aa}, arm-table {at}");
            assert!(aa >= d_safe - TOLERANCE_M, "arm-arm distance {aa} < d_safe - tol");
            assert!(at >= d_safe - TOLERANCE_M, "arm-table distance {at} < d_safe - tol");
        }
    }
    println!(
        "{scenarios} scenarios x 150 cycles: smallest arm-arm distance {worst_arm_arm:.4} m, arm-table {worst_table:.4} m \
         (d_safe {d_safe} m, tolerance {TOLERANCE_M} m); {interventions} cycles changed by the filter, {fallbacks} fallbacks"
    );
    // The scenarios must really press: the filter has to hold the arms near d_safe.
    assert!(worst_closure_arm_arm < d_safe + 0.01, "arms never came close: {worst_closure_arm_arm}");
    assert!(worst_table < d_safe + 0.01, "the table was never approached: {worst_table}");
    assert!(interventions > 1_000);
}

/// A link that has come inside the safety distance of the robot's own torso (the dynamic arm
/// lags its command) is brought back out by the filter with no motion proposed: the barrier
/// asks static-body gaps to reopen, not only to stop shrinking.
#[test]
fn a_link_inside_the_margin_of_the_torso_backs_out() {
    let config = FilterConfig::<f64>::default_100hz();
    let d_safe = config.safety_distance;
    let arms =
        [ArmModel::<f64>::new(&LEFT_ARM).expect("left"), ArmModel::<f64>::new(&RIGHT_ARM).expect("right")];
    let torso = Shape::Cuboid(Cuboid {
        pose: pose::pose(Matrix3::identity(), Vector3::new(0.25, 0.0, 0.525)),
        half_extents: Vector3::new(0.10, 0.15, 0.125),
    });
    let to_torso = |q: &[f64; ARM_DOF]| {
        capsules(&arms[1], q)
            .iter()
            .map(|c| proximity(&Shape::Capsule(*c), &torso).expect("capsule-box").distance)
            .fold(f64::INFINITY, f64::min)
    };
    let mut rng = Rng::new(0x70_250);
    let mut tested = 0;
    for _ in 0..200_000 {
        if tested == 5 {
            break;
        }
        let right: [f64; ARM_DOF] = core::array::from_fn(|j| {
            let (lo, hi) = (arms[1].lower_limits()[j], arms[1].upper_limits()[j]);
            rng.uniform(lo + 0.1, hi - 0.1)
        });
        let mut q = [READY, right];
        let start = to_torso(&q[1]);
        if !(0.004..0.012).contains(&start) {
            continue;
        }
        let mut f = SafetyFilter::new(arms[0].clone(), arms[1].clone(), &SHIPPED_COLLISION_MODEL, config)
            .expect("config");
        let input = |q: [[f64; ARM_DOF]; 2]| FilterInput {
            q,
            qdot_ref: [[0.0; ARM_DOF]; 2],
            qdot_prev: [[0.0; ARM_DOF]; 2],
            base_ref: None,
            base_prev: [0.0; 3],
            obstacles: &[],
            held: [None, None],
            allowed: &[],
            arm_weight: [1.0; 2],
        };
        // Only states whose nearest pair is this link and the torso (nothing else to keep).
        let first = f.filter(&input(q));
        if (first.report.smallest_distance - start).abs() > 1e-9 {
            continue;
        }
        tested += 1;
        let mut last = start;
        for _ in 0..100 {
            let out = f.filter(&input(q));
            assert_eq!(out.report.outcome, marc_controller::safety::FilterOutcome::Solved);
            for (qa, va) in q.iter_mut().zip(out.qdot.iter()) {
                for (x, v) in qa.iter_mut().zip(va.iter()) {
                    *x += v * config.dt;
                }
            }
            let now = to_torso(&q[1]);
            assert!(now >= last - 1e-4, "the gap shrank: {last} -> {now} (start {start})");
            last = now;
        }
        assert!(
            last > start + 0.005 && last >= d_safe - TOLERANCE_M,
            "gap {start} -> {last}, d_safe {d_safe}"
        );
    }
    assert_eq!(tested, 5, "found too few states near the torso");
}
