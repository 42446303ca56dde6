//! The rewards of tasks 2 and 3 rank doing the task above the behaviours their paper forms paid
//! more for (hovering aligned just out of the grant, holding the bolt out; see
//! `marc_sim::env::rewards`). Scripted agents command joint increments through
//! `TaskEnv::step`, as a policy does in training (instant grants), and their returns are
//! compared over the same 20 seeds, in the dynamic world where `rewards` records them. In the
//! kinematic world that training runs in, task 3's scripted right arm placed the bolt less
//! often and scored less for taking it than for hovering (seeds 0-7: placed in 2, a mean
//! return of −4.50 against −3.71; measured when these tests were written).

use marc_controller::task::TaskId;
use marc_ik::path::interpolate_pose;
use marc_ik::{ARM_DOF, Pose, ToolFrame};
use marc_sim::env::TaskEnv;
use marc_sim::expert::{down, sideways};
use marc_sim::scene::pose_xyz_yaw;
use marc_sim::world::{Fidelity, World};
use nalgebra::{Rotation3, Translation3, Vector3};

/// How far a scripted arm moves its fingertips per decision step at most, m.
const STEP_M: f64 = 0.06;

/// One scripted episode: each arm's return and the decision steps (from 1) at which its pick
/// and its placement were granted.
#[derive(Clone, Copy, Debug, Default)]
struct Episode {
    returns: [f64; 2],
    picked: [Option<u32>; 2],
    placed: [Option<u32>; 2],
}

fn at(p: Vector3<f64>, r: Rotation3<f64>) -> Pose<f64> {
    Pose::from_parts(Translation3::from(p), r)
}

fn yaw(p: &Pose<f64>) -> f64 {
    let m = p.rotation.matrix();
    m[(1, 0)].atan2(m[(0, 0)])
}

/// `a` wrapped into [-π, π).
fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The joint increment that moves `arm`'s fingertips at most [`STEP_M`] towards `goal` (world
/// frame), by the nearest IK solution; none when there is none.
fn increment_towards(w: &World, arm: usize, goal: &Pose<f64>) -> [f32; ARM_DOF] {
    let tip = w.tools().fingertips[arm];
    let d = (goal.translation.vector - tip.translation.vector).norm();
    let via = interpolate_pose(&tip, goal, if d > STEP_M { STEP_M / d } else { 1.0 });
    let q = w.robot().arm_q[arm];
    let mut action = [0.0f32; ARM_DOF];
    let model = &w.geometry().arms()[arm];
    if let Ok(sol) = model.solve_nearest(&(w.base_pose().inverse() * via), ToolFrame::Fingertips, &q) {
        for j in 0..ARM_DOF {
            action[j] = (sol.q[j] - q[j]) as f32;
        }
    }
    action
}

/// Runs `env` (reset to `seed`) to its end with `policy` choosing each arm's goal.
fn run(env: &mut TaskEnv, seed: u64, mut policy: impl FnMut(&TaskEnv) -> [Option<Pose<f64>>; 2]) -> Episode {
    env.reset(seed);
    let mut e = Episode::default();
    for t in 1..=env.max_steps() {
        let goals = policy(env);
        let w = env.world();
        let actions: [[f32; ARM_DOF]; 2] =
            std::array::from_fn(|arm| goals[arm].map_or([0.0; ARM_DOF], |g| increment_towards(w, arm, &g)));
        let out = env.step(&[&actions[0], &actions[1]]);
        for arm in 0..2 {
            e.returns[arm] += f64::from(out.rewards[arm]);
            if out.info.picked[arm] {
                e.picked[arm].get_or_insert(t);
            }
            if out.info.placed[arm] {
                e.placed[arm].get_or_insert(t);
            }
        }
        if out.episode_done {
            break;
        }
    }
    e
}

/// Task 2: each arm goes straight down over its object's grasp point, to `above` m over it,
/// fingers across the handle; holding it, up first and then to 0.04 m above its target (the
/// bolt 0.15 m above its hole until the plate is placed).
fn beam_plate(env: &mut TaskEnv, seed: u64, above: f64) -> Episode {
    run(env, seed, |env| {
        let w = env.world();
        std::array::from_fn(|arm| {
            let i = w.scene().objects.iter().position(|o| o.slot == arm)?;
            let obj = w.objects()[i].pose;
            let tip = w.tools().fingertips[arm];
            Some(match w.objects()[i].held[arm] {
                None => {
                    let mut y = yaw(&obj);
                    if wrap(y + std::f64::consts::PI - yaw(&tip)).abs() < wrap(y - yaw(&tip)).abs() {
                        y += std::f64::consts::PI;
                    }
                    at(obj.translation.vector + Vector3::new(0.0, 0.0, above), down(y))
                }
                Some(rel) => {
                    let target = w.target_position(arm)?;
                    let ty = w.scene().target_in_slot(arm).map_or(0.0, |t| t.yaw);
                    let g = pose_xyz_yaw(target.coords.into(), ty) * rel.inverse();
                    let lift = if arm == 1 && !env.info().placed[0] { 0.15 } else { 0.04 };
                    let mut g = Translation3::new(0.0, 0.0, lift) * g;
                    // Up first, then across: a straight line drags the plate through the beam.
                    if tip.translation.vector.z < g.translation.vector.z - 0.02 {
                        g.translation.vector.x = tip.translation.vector.x;
                        g.translation.vector.y = tip.translation.vector.y;
                    }
                    g
                }
            })
        })
    })
}

/// Task 3's scripted right arm.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Right {
    /// Stays where it is.
    Stays,
    /// Waits 0.16 m short of the take pose, out of the grant.
    Hovers,
    /// Waits 0.10 m short, takes the bolt once the left gripper holds it, and brings it to the
    /// beam's hole.
    TakesAndPlaces,
}

/// Task 3: the scripted left arm picks the bolt from above and brings it to the hand-over
/// pose, facing the right arm; the right arm does `right` (the bolt's grasp points 0.025 m from
/// its centre).
fn bolt_handover(env: &mut TaskEnv, seed: u64, right: Right) -> Episode {
    let off = 0.025;
    let mut left_stage = 0;
    run(env, seed, |env| {
        let w = env.world();
        let Some(bolt_i) = w.scene().objects.iter().position(|o| o.slot == 0) else { return [None, None] };
        let (Some(handover), Some(hole)) = (w.target_position(0), w.target_position(1)) else {
            return [None, None];
        };
        let (handover, hole) = (handover.coords, hole.coords);
        let bolt = w.objects()[bolt_i].pose;
        let tips = w.tools().fingertips;
        let mut goals = [None, None];
        let held_left = w.held_by(0) == Some(bolt_i);
        let grasp = at(bolt.translation.vector + Vector3::new(0.0, 0.0, off), down(0.0));
        if !env.info().placed[0] {
            goals[0] = Some(if !held_left && !env.info().picked[0] {
                // From above: 0.12 m over the grasp point first.
                if left_stage == 0 && (tips[0].translation.vector - grasp.translation.vector).norm() > 0.13 {
                    Translation3::new(0.0, 0.0, 0.12) * grasp
                } else {
                    left_stage = 1;
                    grasp
                }
            } else {
                at(handover + Vector3::new(0.0, off, 0.0), sideways(-1.0))
            });
        }
        // Where the right fingertips take the bolt: its half away from the left fingertips,
        // the gripper axis along the bolt's; before the left arm holds it, at the hand-over
        // point.
        let take = if held_left {
            let c = bolt.translation.vector;
            let axis = bolt.rotation * Vector3::z();
            let dir = if axis.dot(&(c - tips[0].translation.vector)) > 0.0 { -axis } else { axis };
            let turn = Rotation3::rotation_between(&Vector3::y(), &dir).unwrap_or_else(Rotation3::identity);
            at(c - dir * off, turn * sideways(1.0))
        } else {
            at(handover - Vector3::new(0.0, off, 0.0), sideways(1.0))
        };
        let short_of_take =
            |m: f64| at(take.translation.vector - take.rotation * Vector3::z() * m, take.rotation);
        goals[1] = match right {
            Right::Stays => None,
            _ if w.held_by(1) == Some(bolt_i) => {
                // Turned to point down, the bolt's centre 0.05 m above the hole; up first when low.
                let z = tips[1].rotation * Vector3::z();
                let turn =
                    Rotation3::rotation_between(&z, &-Vector3::z()).unwrap_or_else(Rotation3::identity);
                let pointing_down = turn * tips[1].rotation;
                let tip = tips[1].translation.vector;
                Some(if tip.z < 0.75 && tip.y > -0.2 {
                    at(tip + Vector3::new(0.0, -0.05, 0.06), pointing_down)
                } else {
                    at(hole + Vector3::new(0.0, 0.0, 0.05 + off), pointing_down)
                })
            }
            Right::Hovers => Some(short_of_take(0.16)),
            Right::TakesAndPlaces if held_left => Some(take),
            Right::TakesAndPlaces => Some(short_of_take(0.10)),
        };
        goals
    })
}

fn env(task: TaskId, filter: bool) -> TaskEnv {
    let mut env = TaskEnv::shipped(task, Fidelity::Dynamic).expect("shipped env");
    assert_eq!(env.set_safety_filter(filter), filter);
    env
}

/// Mean return of `arm` over the episodes for which `which` holds.
fn mean(episodes: &[Episode], arm: usize, which: impl Fn(usize) -> bool) -> f64 {
    let chosen: Vec<f64> =
        episodes.iter().enumerate().filter(|(k, _)| which(*k)).map(|(_, e)| e.returns[arm]).collect();
    chosen.iter().sum::<f64>() / chosen.len().max(1) as f64
}

fn count(episodes: &[Episode], fact: impl Fn(&Episode) -> bool) -> usize {
    episodes.iter().filter(|e| fact(e)).count()
}

/// The seeds of both tests.
const SEEDS: std::ops::Range<u64> = 0..20;

/// Task 2 (30 decision steps, dynamic world, filter off): the whole task pays both arms more
/// than hovering aligned 0.12 m over the grasp points, just out of the 0.10 m grant (which the
/// paper's alignment bonus paid more for). The right arm's margin is small (measured: −1.23
/// against −1.28; the left arm's −0.52 against −1.99).
#[test]
fn task_2_whole_task_outscores_hovering_out_of_the_grant() {
    let mut env = env(TaskId::BeamPlate, false);
    env.set_max_steps(30);
    let task: Vec<Episode> = SEEDS.map(|s| beam_plate(&mut env, s, 0.06)).collect();
    let hover: Vec<Episode> = SEEDS.map(|s| beam_plate(&mut env, s, 0.12)).collect();
    let all = |_| true;
    for arm in 0..2 {
        let (t, h) = (mean(&task, arm, all), mean(&hover, arm, all));
        println!("task 2, arm {arm}: mean return {t:.3} for the whole task, {h:.3} hovering");
        assert!(t > h, "arm {arm}: the whole task {t:.3}, hovering {h:.3}");
        assert_eq!(count(&hover, |e| e.picked[arm].is_some()), 0, "arm {arm}: hovering is out of the grant");
        let (picked, placed) =
            (count(&task, |e| e.picked[arm].is_some()), count(&task, |e| e.placed[arm].is_some()));
        println!("  the scripted task picked in {picked} and placed in {placed} of {} seeds", task.len());
        assert_eq!(picked, task.len(), "arm {arm}: the scripted task picks every time");
        // Measured: the plate in 18 seeds, the bolt (it goes into the placed plate) in 10.
        assert!(placed >= 8, "arm {arm}: the scripted task placed in {placed} of {} seeds", task.len());
    }
}

/// Task 3 (50 decision steps as trained, dynamic world, filter on; the left arm picks the bolt
/// and holds it out at the hand-over pose): the left arm scores more when the right arm takes
/// the bolt than when it hovers 0.16 m short of it or stays away; the right arm scores more for
/// taking it (and carrying it to the hole) than for hovering, overall and on the seeds where
/// its scripted carry placed the bolt.
#[test]
fn task_3_the_hand_over_outscores_holding_out_and_hovering() {
    let mut env = env(TaskId::BoltHandover, true);
    env.set_max_steps(50);
    let full: Vec<Episode> = SEEDS.map(|s| bolt_handover(&mut env, s, Right::TakesAndPlaces)).collect();
    let hover: Vec<Episode> = SEEDS.map(|s| bolt_handover(&mut env, s, Right::Hovers)).collect();
    let stay: Vec<Episode> = SEEDS.map(|s| bolt_handover(&mut env, s, Right::Stays)).collect();
    let all = |_| true;
    let (f, h, s) = (mean(&full, 0, all), mean(&hover, 0, all), mean(&stay, 0, all));
    println!(
        "task 3, left arm: mean return {f:.3} with the hand-over, {h:.3} the right arm hovering, {s:.3} staying"
    );
    assert!(f > h && f > s, "left: hand-over {f:.3}, right hovering {h:.3}, staying {s:.3}");
    assert_eq!(
        count(&full, |e| e.picked[1].is_some()),
        full.len(),
        "the scripted right arm takes the bolt every time"
    );
    assert_eq!(count(&hover, |e| e.picked[1].is_some()), 0, "hovering is out of the grant");
    let placed = |k: usize| full[k].placed[1].is_some();
    let n = count(&full, |e| e.placed[1].is_some());
    let (f, h) = (mean(&full, 1, all), mean(&hover, 1, all));
    let (fp, hp) = (mean(&full, 1, placed), mean(&hover, 1, placed));
    println!(
        "task 3, right arm: mean return {f:.3} taking the bolt, {h:.3} hovering; on the {n} seeds it placed it {fp:.3} and {hp:.3}"
    );
    assert!(n >= 5, "the scripted carry placed the bolt in {n} of {} seeds", full.len());
    assert!(f > h, "right: taking {f:.3}, hovering {h:.3}");
    assert!(fp > hp, "right, on the {n} seeds it placed the bolt: taking {fp:.3}, hovering {hp:.3}");
}
