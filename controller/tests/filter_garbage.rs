//! No panic on any input: garbage states, proposals, obstacles and configurations give an
//! output (a solution or the fallback), never a panic, and the output is always finite.

use marc_controller::safety::filter::{FilterConfig, FilterInput, Obstacle, SafetyFilter};
use marc_controller::safety::geometry::{Capsule, Cuboid, HalfSpace, Shape, Sphere};
use marc_controller::safety::{FilterOutcome, SHIPPED_COLLISION_MODEL};
use marc_ik::{ARM_DOF, ArmModel, LEFT_ARM, RIGHT_ARM};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -3.0..3.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e300),
        1 => Just(0.0),
        1 => any::<f64>(),
    ]
}

fn vec3() -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(any_f64()).prop_map(|a| Vector3::new(a[0], a[1], a[2]))
}

fn shape() -> impl Strategy<Value = Shape<f64>> {
    prop_oneof![
        (vec3(), vec3(), any_f64()).prop_map(|(a, b, radius)| Shape::Capsule(Capsule { a, b, radius })),
        (vec3(), any_f64()).prop_map(|(center, radius)| Shape::Sphere(Sphere { center, radius })),
        (vec3(), vec3(), prop::array::uniform9(any_f64())).prop_map(|(c, h, m)| Shape::Cuboid(Cuboid {
            pose: marc_ik::pose::pose(Matrix3::from_row_slice(&m), c),
            half_extents: h
        })),
        (vec3(), any_f64()).prop_map(|(normal, offset)| Shape::HalfSpace(HalfSpace { normal, offset })),
    ]
}

fn filter() -> SafetyFilter<f64> {
    SafetyFilter::new(
        ArmModel::new(&LEFT_ARM).expect("left"),
        ArmModel::new(&RIGHT_ARM).expect("right"),
        &SHIPPED_COLLISION_MODEL,
        FilterConfig::default_100hz(),
    )
    .expect("config")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn garbage_never_panics(q in prop::array::uniform14(any_f64()), r in prop::array::uniform14(any_f64()),
                            prev in prop::array::uniform14(any_f64()), base in prop::option::of(prop::array::uniform3(any_f64())),
                            obstacles in prop::collection::vec(shape(), 0..20), held in prop::option::of((vec3(), vec3(), any_f64()))) {
        let mut f = filter();
        let split = |v: [f64; 14]| -> [[f64; ARM_DOF]; 2] { [core::array::from_fn(|i| v[i]), core::array::from_fn(|i| v[i + 7])] };
        let obs: Vec<Obstacle<f64>> = obstacles.into_iter().map(|shape| Obstacle { shape, collides_with_held: true }).collect();
        let held = held.map(|(a, b, radius)| Capsule { a, b, radius });
        let input = FilterInput { q: split(q), qdot_ref: split(r), qdot_prev: split(prev), base_ref: base, base_prev: [0.0; 3], obstacles: &obs, held: [held, None], allowed: &[], arm_weight: [1.0; 2] };
        let out = f.filter(&input);
        prop_assert!(out.qdot.iter().flatten().all(|x| x.is_finite()));
        prop_assert!(out.base.iter().all(|x| x.is_finite()));
        if out.report.outcome != FilterOutcome::Solved {
            prop_assert!(out.report.intervened);
        }
    }

    #[test]
    fn finite_random_states_solve_or_fall_back(q in prop::array::uniform14(-3.0..3.0f64), r in prop::array::uniform14(-3.0..3.0f64)) {
        let mut f = filter();
        let split = |v: [f64; 14]| -> [[f64; ARM_DOF]; 2] { [core::array::from_fn(|i| v[i]), core::array::from_fn(|i| v[i + 7])] };
        let input = FilterInput { q: split(q), qdot_ref: split(r), qdot_prev: [[0.0; ARM_DOF]; 2], base_ref: None, base_prev: [0.0; 3], obstacles: &[], held: [None, None], allowed: &[], arm_weight: [1.0; 2] };
        let out = f.filter(&input);
        // Without acceleration limits and with every pair outside the safety distance zero
        // velocity is feasible: it must solve. Inside it, a link in the robot's own static
        // bodies is asked to back out, which random states may not allow: then the brake.
        if out.report.smallest_distance >= FilterConfig::<f64>::default_100hz().safety_distance {
            prop_assert_eq!(out.report.outcome, FilterOutcome::Solved);
        } else {
            prop_assert!(matches!(out.report.outcome, FilterOutcome::Solved | FilterOutcome::Infeasible), "{:?}", out.report.outcome);
            if out.report.outcome != FilterOutcome::Solved {
                prop_assert!(out.report.intervened);
            }
        }
    }
}

#[test]
fn config_errors_are_reported() {
    let mut c = FilterConfig::<f64>::default_100hz();
    c.gamma = 0.0;
    assert!(
        SafetyFilter::new(
            ArmModel::new(&LEFT_ARM).expect("l"),
            ArmModel::new(&RIGHT_ARM).expect("r"),
            &SHIPPED_COLLISION_MODEL,
            c
        )
        .is_err()
    );
    let mut c = FilterConfig::<f64>::default_100hz();
    c.activation_distance = 0.01;
    assert_eq!(c.validate(), Err(marc_controller::safety::ConfigError::Distances));
    let mut c = FilterConfig::<f64>::default_100hz();
    c.dt = f64::NAN;
    assert_eq!(c.validate(), Err(marc_controller::safety::ConfigError::Period));
}
