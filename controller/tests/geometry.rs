//! Tests of `marc_controller::safety::geometry` against brute force, plus consistency, finite
//! differences, f32/f64 agreement, garbage input and determinism.
//!
//! Brute force: the distance between a segment and a convex set is a convex function of the
//! segment parameter, so it is sampled on a fine grid and refined by golden-section search around
//! the best sample; every evaluation is a realised distance (an upper bound of the minimum).
//! Point-to-segment, point-to-box, point-to-sphere and point-to-plane distances are computed
//! exactly here, independently of the library. Run with `--nocapture` to see the measured errors.

use marc_controller::safety::geometry::{
    Capsule, Cuboid, HalfSpace, MAX_COORDINATE, Proximity, SegmentClosest, Shape, Sphere, bounding_sphere,
    capsule_capsule, capsule_cuboid, capsule_halfspace, capsule_sphere, closest_point_segment,
    closest_points_segments, cuboid_halfspace, proximity, proximity_within, sphere_cuboid, sphere_halfspace,
    sphere_sphere,
};
use marc_ik::Pose;
use marc_ik::pose::{pose, rot_x, rot_y, rot_z};
use marc_ik::real;
use nalgebra::{Matrix3, Point3, Vector3};
use proptest::prelude::*;

type V = Vector3<f64>;

// ---------------------------------------------------------------------------------------------
// A small seeded RNG (SplitMix64).

struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
    fn vec(&mut self, half: f64) -> V {
        V::new(self.range(-half, half), self.range(-half, half), self.range(-half, half))
    }
    fn dir(&mut self) -> V {
        loop {
            let v = self.vec(1.0);
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
    fn rotation(&mut self) -> Matrix3<f64> {
        let pi = std::f64::consts::PI;
        rot_z(self.range(-pi, pi)) * rot_y(self.range(-pi, pi)) * rot_x(self.range(-pi, pi))
    }
}

/// A unit vector perpendicular to `d` (test-side).
fn perp(d: &V, rng: &mut Rng) -> V {
    loop {
        let c = d.normalize().cross(&rng.dir());
        if c.norm() > 0.1 {
            return c.normalize();
        }
    }
}

/// `n` scaled by the environment variable `MARC_GEOMETRY_STRESS` (a multiplier, default 1), for
/// longer runs: `MARC_GEOMETRY_STRESS=50 cargo test --release -p marc-controller --test geometry`.
fn cases(n: u64) -> u64 {
    let k = std::env::var("MARC_GEOMETRY_STRESS").ok().and_then(|v| v.parse::<u64>().ok()).unwrap_or(1);
    n * k.max(1)
}

// ---------------------------------------------------------------------------------------------
// Brute force.

fn golden_min(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, iters: usize) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    let mut best = f1.min(f2);
    for _ in 0..iters {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2);
        }
        best = best.min(f1).min(f2);
    }
    best
}

/// Minimum over `[0, 1]` of a convex function: `n + 1` samples, then golden section around the
/// best sample.
fn min_convex(f: &dyn Fn(f64) -> f64, n: usize) -> f64 {
    let (mut best, mut best_i) = (f(0.0), 0usize);
    for i in 1..=n {
        let v = f(i as f64 / n as f64);
        if v < best {
            best = v;
            best_i = i;
        }
    }
    let lo = best_i.saturating_sub(1) as f64 / n as f64;
    let hi = (best_i + 1).min(n) as f64 / n as f64;
    best.min(golden_min(f, lo, hi, 200))
}

fn at(a: &V, b: &V, s: f64) -> V {
    a + (b - a) * s
}

fn dist_point_segment(p: &V, a: &V, b: &V) -> f64 {
    let d = b - a;
    let dd = d.norm_squared();
    let mut best = (p - a).norm().min((p - b).norm());
    if dd > 0.0 {
        let t = ((p - a).dot(&d) / dd).clamp(0.0, 1.0);
        best = best.min((p - at(a, b, t)).norm());
    }
    best
}

/// Segment-segment distance: grid over each parameter with the exact inner minimum over the
/// other, refined, both ways round.
fn brute_segments(p1: &V, q1: &V, p2: &V, q2: &V) -> f64 {
    let one = min_convex(&|s| dist_point_segment(&at(p1, q1, s), p2, q2), 2000);
    let two = min_convex(&|t| dist_point_segment(&at(p2, q2, t), p1, q1), 2000);
    one.min(two)
}

fn sdf_box(p: &V, pose: &Pose<f64>, h: &V) -> f64 {
    let local = pose.inverse_transform_vector(&(p - pose.translation.vector));
    let q = local.abs() - h;
    let outside = q.map(|x| x.max(0.0)).norm();
    let inside = q.x.max(q.y).max(q.z).min(0.0);
    outside + inside
}

fn brute_capsule_cuboid(c: &Capsule<f64>, b: &Cuboid<f64>) -> f64 {
    min_convex(&|s| sdf_box(&at(&c.a, &c.b, s), &b.pose, &b.half_extents), 2000) - c.radius
}

fn brute_capsule_sphere(c: &Capsule<f64>, s: &Sphere<f64>) -> f64 {
    min_convex(&|u| (at(&c.a, &c.b, u) - s.center).norm(), 2000) - c.radius - s.radius
}

fn brute_capsule_halfspace(c: &Capsule<f64>, h: &HalfSpace<f64>) -> f64 {
    let n = h.normal / h.normal.norm();
    let off = h.offset / h.normal.norm();
    min_convex(&|u| n.dot(&at(&c.a, &c.b, u)) - off, 2000) - c.radius
}

fn box_vertices(b: &Cuboid<f64>) -> Vec<V> {
    let h = b.half_extents;
    let mut out = Vec::new();
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let p = b.pose.transform_point(&Point3::new(sx * h.x, sy * h.y, sz * h.z));
                out.push(p.coords);
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Case generators.

const SEGMENT_KINDS: u64 = 14;

/// Segment pairs of many kinds, around the unit cube.
fn segment_pair(rng: &mut Rng, kind: u64) -> [V; 4] {
    let p1 = rng.vec(1.0);
    let d1 = rng.dir() * rng.range(0.05, 1.5);
    let q1 = p1 + d1;
    match kind {
        // General position.
        0 => [p1, q1, rng.vec(1.0), rng.vec(1.0)],
        // Parallel, offset.
        1 => {
            let p2 = p1 + rng.vec(0.5);
            [p1, q1, p2, p2 + d1 * rng.range(0.1, 2.0)]
        }
        // Anti-parallel, offset.
        2 => {
            let p2 = p1 + rng.vec(0.5);
            [p1, q1, p2, p2 - d1 * rng.range(0.1, 2.0)]
        }
        // Collinear, overlapping or not.
        3 => {
            let (u, v) = (rng.range(-0.5, 1.5), rng.range(-0.5, 1.5));
            [p1, q1, p1 + d1 * u, p1 + d1 * v]
        }
        // First segment a point.
        4 => [p1, p1, rng.vec(1.0), rng.vec(1.0)],
        // Second segment a point.
        5 => {
            let p2 = rng.vec(1.0);
            [p1, q1, p2, p2]
        }
        // Both points (sometimes the same point).
        6 => {
            let p2 = if rng.below(4) == 0 { p1 } else { rng.vec(1.0) };
            [p1, p1, p2, p2]
        }
        // Intersecting at a random interior point.
        7 => {
            let x = p1 + d1 * rng.range(0.0, 1.0);
            let d2 = rng.dir() * rng.range(0.05, 1.5);
            let p2 = x - d2 * rng.range(0.0, 1.0);
            [p1, q1, p2, p2 + d2]
        }
        // Nearly parallel (angle 1e-9, 1e-12 or 1e-6), offset.
        8 | 9 => {
            let theta: f64 = [1e-9, 1e-12, 1e-6][rng.below(3) as usize];
            let len = d1.norm();
            let d2 = (d1 * real::cos(theta) + perp(&d1, rng) * len * real::sin(theta)) * rng.range(0.3, 1.5);
            let d2 = if rng.below(2) == 0 { d2 } else { -d2 };
            let p2 = if kind == 8 { p1 + rng.vec(0.3) } else { p1 + d1 * rng.range(-0.5, 0.5) };
            [p1, q1, p2, p2 + d2]
        }
        // Nearly parallel and crossing.
        10 => {
            let theta: f64 = [1e-9, 1e-6][rng.below(2) as usize];
            let x = p1 + d1 * rng.range(0.0, 1.0);
            let d2 = d1 * real::cos(theta) + perp(&d1, rng) * d1.norm() * real::sin(theta);
            let p2 = x - d2 * rng.range(0.0, 1.0);
            [p1, q1, p2, p2 + d2]
        }
        // Touching end to end.
        11 => [p1, q1, q1, rng.vec(1.0)],
        // One very short segment.
        12 => {
            let p2 = rng.vec(1.0);
            [p1, q1, p2, p2 + rng.dir() * 1e-10]
        }
        // Perpendicular, skew.
        _ => {
            let d2 = perp(&d1, rng) * rng.range(0.05, 1.5);
            let p2 = p1 + d1 * rng.range(-0.5, 1.5) + rng.vec(0.3);
            [p1, q1, p2, p2 + d2]
        }
    }
}

fn random_cuboid(rng: &mut Rng) -> Cuboid<f64> {
    let mut h = V::new(rng.range(0.0, 0.5), rng.range(0.0, 0.5), rng.range(0.0, 0.5));
    // Flat boxes, sticks and points too.
    match rng.below(8) {
        0 => h.x = 0.0,
        1 => {
            h.x = 0.0;
            h.y = 0.0;
        }
        2 => h = V::zeros(),
        _ => {}
    }
    Cuboid { pose: pose(rng.rotation(), rng.vec(0.5)), half_extents: h }
}

/// A capsule near a box: random, through it, inside it, parallel to a face, along an edge.
fn capsule_near_box(rng: &mut Rng, b: &Cuboid<f64>) -> Capsule<f64> {
    let world = |p: V| b.pose.transform_point(&Point3::from(p)).coords;
    let h = b.half_extents;
    let radius = if rng.below(4) == 0 { 0.0 } else { rng.range(0.0, 0.2) };
    let (a, e) = match rng.below(6) {
        0 => (rng.vec(1.2), rng.vec(1.2)),
        // Both ends inside the box.
        1 => {
            let inside = |rng: &mut Rng| {
                V::new(h.x * rng.range(-1.0, 1.0), h.y * rng.range(-1.0, 1.0), h.z * rng.range(-1.0, 1.0))
            };
            (world(inside(rng)), world(inside(rng)))
        }
        // Parallel to the top face at a random height (above, on, or below it).
        2 => {
            let z = h.z + rng.range(-0.2, 0.3);
            let a = V::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), z);
            let e = V::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), z);
            (world(a), world(e))
        }
        // Parallel to an edge.
        3 => {
            let off = V::new(0.0, h.y + rng.range(-0.1, 0.2), h.z + rng.range(-0.1, 0.2));
            (world(off + V::x() * rng.range(-1.0, 1.0)), world(off + V::x() * rng.range(-1.0, 1.0)))
        }
        // A point (sphere).
        4 => {
            let p = rng.vec(1.0);
            (p, p)
        }
        // Through the centre.
        _ => {
            let d = rng.dir() * rng.range(0.1, 1.5);
            let c = b.pose.translation.vector + rng.vec(0.1);
            (c - d, c + d)
        }
    };
    Capsule { a, b: e, radius }
}

fn random_halfspace(rng: &mut Rng) -> HalfSpace<f64> {
    HalfSpace { normal: rng.dir(), offset: rng.range(-0.5, 0.5) }
}

// ---------------------------------------------------------------------------------------------
// Checks shared by the tests.

#[derive(Default, Debug)]
struct Stats {
    n: usize,
    /// max(reported - brute): how much the library overestimates the minimum.
    over: f64,
    /// max(brute - reported): how much better than brute force (sampling error of the oracle).
    under: f64,
    worst_kind: u64,
}

impl Stats {
    fn add(&mut self, reported: f64, brute: f64, kind: u64) {
        self.n += 1;
        if reported - brute > self.over {
            self.over = reported - brute;
            self.worst_kind = kind;
        }
        self.under = self.under.max(brute - reported);
    }
}

fn assert_unit(n: &V, tol: f64, what: &str) {
    assert!((n.norm() - 1.0).abs() <= tol, "{what}: normal {n:?} not unit");
}

fn assert_finite(p: &Proximity<f64>) {
    let all = [p.distance, p.point_a.x, p.point_a.y, p.point_a.z, p.point_b.x, p.point_b.y, p.point_b.z];
    assert!(all.iter().chain(p.normal.iter()).all(|x| x.is_finite()), "non-finite output {p:?}");
}

/// `point_a - point_b == distance · normal`.
fn consistency_error(p: &Proximity<f64>) -> f64 {
    (p.point_a - p.point_b - p.normal * p.distance).norm()
}

// ---------------------------------------------------------------------------------------------
// Segment-segment.

fn check_segment_result(r: &SegmentClosest<f64>, seg: &[V; 4]) {
    let [p1, q1, p2, q2] = seg;
    assert!((0.0..=1.0).contains(&r.s) && (0.0..=1.0).contains(&r.t), "{r:?}");
    assert!((r.c1 - at(p1, q1, r.s)).norm() <= 1e-14, "c1 not at s: {r:?} {seg:?}");
    assert!((r.c2 - at(p2, q2, r.t)).norm() <= 1e-14, "c2 not at t: {r:?} {seg:?}");
    let d2 = (r.c1 - r.c2).norm_squared();
    assert!((r.distance_squared - d2).abs() <= 1e-15 * (1.0 + d2), "{r:?}");
}

#[test]
fn segment_segment_matches_brute_force() {
    let mut rng = Rng(0x5EED_0001);
    let mut per_kind: Vec<Stats> = (0..SEGMENT_KINDS).map(|_| Stats::default()).collect();
    let mut all = Stats::default();
    for i in 0..cases(14_000) {
        let kind = i % SEGMENT_KINDS;
        let seg = segment_pair(&mut rng, kind);
        let [p1, q1, p2, q2] = &seg;
        let r = closest_points_segments(p1, q1, p2, q2);
        check_segment_result(&r, &seg);
        let reported = r.distance_squared.sqrt();
        let brute = brute_segments(p1, q1, p2, q2);
        per_kind[kind as usize].add(reported, brute, kind);
        all.add(reported, brute, kind);
        assert!(reported <= brute + 1e-9, "kind {kind}: reported {reported} > brute {brute} for {seg:?}");
        // Swapping the segments (and reversing them) gives the same distance.
        let r2 = closest_points_segments(q2, p2, q1, p1);
        assert!((r2.distance_squared.sqrt() - reported).abs() <= 1e-12, "{seg:?}");
    }
    for (k, s) in per_kind.iter().enumerate() {
        println!(
            "segment kind {k:2}: n {:5}  max(reported - brute) {:9.2e}  max(brute - reported) {:9.2e}",
            s.n, s.over, s.under
        );
    }
    println!(
        "segment-segment, {} pairs: max(reported - brute) {:.2e} (kind {}), max(brute - reported) {:.2e}",
        all.n, all.over, all.worst_kind, all.under
    );
    // The brute force is a fine grid plus refinement: it should agree closely too.
    assert!(all.under <= 1e-9, "brute force found a pair {:.2e} closer than reported", all.under);
}

/// The literal 2000 x 2000 parameter grid on a few pairs of each kind.
#[test]
fn segment_segment_full_grid() {
    let mut rng = Rng(0x5EED_0002);
    let n = 2000;
    let mut worst: f64 = f64::NEG_INFINITY;
    for i in 0..(2 * SEGMENT_KINDS) {
        let seg = segment_pair(&mut rng, i % SEGMENT_KINDS);
        let [p1, q1, p2, q2] = &seg;
        let r = closest_points_segments(p1, q1, p2, q2);
        let pts2: Vec<V> = (0..=n).map(|j| at(p2, q2, j as f64 / n as f64)).collect();
        let mut grid = f64::INFINITY;
        for k in 0..=n {
            let c1 = at(p1, q1, k as f64 / n as f64);
            for c2 in &pts2 {
                grid = grid.min((c1 - c2).norm_squared());
            }
        }
        let diff = r.distance_squared.sqrt() - grid.sqrt();
        worst = worst.max(diff);
        assert!(diff <= 1e-9, "{seg:?}: reported {} vs grid {}", r.distance_squared.sqrt(), grid.sqrt());
    }
    println!("segment-segment vs 2001x2001 grid: max(reported - grid) {worst:.2e}");
}

#[test]
fn segment_special_cases() {
    let o = V::zeros();
    let x = V::x();
    let y = V::y();
    // Crossing at the origin: distance exactly 0, the crossing point.
    let r = closest_points_segments(&-x, &x, &-y, &y);
    assert_eq!(r.distance_squared, 0.0);
    assert_eq!((r.s, r.t), (0.5, 0.5));
    // Both points, coincident.
    let r = closest_points_segments(&o, &o, &o, &o);
    assert_eq!(r.distance_squared, 0.0);
    // Parallel overlapping: distance is the offset, the pair is valid.
    let r = closest_points_segments(&o, &(x * 2.0), &(x + y), &(x * 3.0 + y));
    assert!((r.distance_squared - 1.0).abs() < 1e-15);
    assert!((r.c1 - r.c2 + y).norm() < 1e-15);
    // Point vs segment: projection.
    let (t, p) = closest_point_segment(&(x * 0.25 + y), &o, &x);
    assert_eq!((t, p), (0.25, x * 0.25));
    let (t, p) = closest_point_segment(&(x * 5.0), &o, &o);
    assert_eq!((t, p), (0.0, o));
}

// ---------------------------------------------------------------------------------------------
// Capsules.

#[test]
fn capsule_capsule_matches_brute_force() {
    let mut rng = Rng(0x5EED_0003);
    let mut stats = Stats::default();
    let (mut consistency, mut surface, mut penetrating): (f64, f64, usize) = (0.0, 0.0, 0);
    for i in 0..cases(6_000) {
        let kind = i % SEGMENT_KINDS;
        let [p1, q1, p2, q2] = segment_pair(&mut rng, kind);
        let a = Capsule { a: p1, b: q1, radius: rng.range(0.0, 0.3) };
        let b = Capsule { a: p2, b: q2, radius: if i.is_multiple_of(5) { 0.0 } else { rng.range(0.0, 0.3) } };
        let r = capsule_capsule(&a, &b);
        assert_finite(&r);
        assert_unit(&r.normal, 1e-12, "capsule-capsule");
        let brute = brute_segments(&p1, &q1, &p2, &q2) - a.radius - b.radius;
        stats.add(r.distance, brute, kind);
        assert!((r.distance - brute).abs() <= 1e-9, "kind {kind}: {} vs brute {brute}", r.distance);
        if r.distance < 0.0 {
            penetrating += 1;
        }
        let core = r.distance + a.radius + b.radius;
        if core > 1e-9 {
            // Witness points on the surfaces, and consistent with the normal.
            consistency = consistency.max(consistency_error(&r));
            let ea = (dist_point_segment(&r.point_a, &p1, &q1) - a.radius).abs();
            let eb = (dist_point_segment(&r.point_b, &p2, &q2) - b.radius).abs();
            surface = surface.max(ea).max(eb);
        } else {
            // Cores touch or cross: the fallback normal is still a unit vector.
            assert!(consistency_error(&r) <= 1e-9 + core, "{r:?}");
        }
    }
    println!(
        "capsule-capsule, {} pairs ({penetrating} penetrating): |reported - brute| <= {:.2e}/{:.2e}, \
         consistency {consistency:.2e}, witness-on-surface {surface:.2e}",
        stats.n, stats.over, stats.under
    );
    assert!(consistency <= 1e-12 && surface <= 1e-12);
}

#[test]
fn capsule_capsule_degenerate_normals() {
    let x = V::x();
    let y = V::y();
    let z = V::z();
    let cap = |a: V, b: V, r: f64| Capsule { a, b, radius: r };
    // Crossing cores: normal along the cross product of the directions.
    let r = capsule_capsule(&cap(-x, x, 0.1), &cap(-y, y, 0.2));
    assert_eq!(r.normal, z);
    assert!((r.distance + 0.3).abs() < 1e-15);
    // Identical cores: a perpendicular of the direction.
    let r = capsule_capsule(&cap(-x, x, 0.1), &cap(-x, x, 0.1));
    assert_unit(&r.normal, 1e-15, "identical");
    assert!(r.normal.dot(&x).abs() < 1e-15);
    // Collinear, overlapping.
    let r = capsule_capsule(&cap(-x, x, 0.0), &cap(x * 0.5, x * 3.0, 0.0));
    assert_unit(&r.normal, 1e-15, "collinear");
    assert_eq!(r.distance, 0.0);
    // Two coincident points.
    let r = capsule_capsule(&cap(z, z, 0.1), &cap(z, z, 0.1));
    assert_eq!(r.normal, z);
    assert!((r.distance + 0.2).abs() < 1e-15);
    // Sphere centre on a capsule's core.
    let r = capsule_sphere(&cap(-x, x, 0.1), &Sphere { center: x * 0.3, radius: 0.05 });
    assert_unit(&r.normal, 1e-15, "centre on core");
    assert!((r.distance + 0.15).abs() < 1e-15);
    // Concentric spheres.
    let s = Sphere { center: y, radius: 0.5 };
    let r = sphere_sphere(&s, &s);
    assert_eq!(r.normal, z);
    assert_eq!(r.distance, -1.0);
}

#[test]
fn capsule_sphere_matches_brute_force() {
    let mut rng = Rng(0x5EED_0004);
    let mut stats = Stats::default();
    let mut consistency: f64 = 0.0;
    for i in 0..cases(4_000) {
        let [p1, q1, p2, _] = segment_pair(&mut rng, i % SEGMENT_KINDS);
        let a = Capsule { a: p1, b: q1, radius: rng.range(0.0, 0.3) };
        let center = if i.is_multiple_of(7) { at(&p1, &q1, rng.unit()) } else { p2 };
        let b = Sphere { center, radius: rng.range(0.0, 0.3) };
        let r = capsule_sphere(&a, &b);
        assert_finite(&r);
        assert_unit(&r.normal, 1e-12, "capsule-sphere");
        let brute = brute_capsule_sphere(&a, &b);
        stats.add(r.distance, brute, 0);
        assert!((r.distance - brute).abs() <= 1e-9, "{} vs {brute}", r.distance);
        assert!(((r.point_b - center).norm() - b.radius).abs() <= 1e-12);
        if r.distance + a.radius + b.radius > 1e-9 {
            consistency = consistency.max(consistency_error(&r));
        }
        // The dispatcher, both ways round.
        let fwd = proximity(&Shape::Capsule(a), &Shape::Sphere(b)).unwrap();
        let back = proximity(&Shape::Sphere(b), &Shape::Capsule(a)).unwrap();
        assert_eq!(fwd, r);
        assert_eq!(back, r.flipped());
    }
    println!(
        "capsule-sphere, {} pairs: max(reported - brute) {:.2e}, max(brute - reported) {:.2e}, consistency {consistency:.2e}",
        stats.n, stats.over, stats.under
    );
}

#[test]
fn capsule_cuboid_matches_brute_force() {
    let mut rng = Rng(0x5EED_0005);
    let mut stats = Stats::default();
    let (mut consistency, mut on_box, mut on_capsule): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut penetrating, mut core_inside) = (0usize, 0usize);
    for _ in 0..cases(8_000) {
        let b = random_cuboid(&mut rng);
        let a = capsule_near_box(&mut rng, &b);
        let r = capsule_cuboid(&a, &b);
        assert_finite(&r);
        assert_unit(&r.normal, 1e-12, "capsule-cuboid");
        let brute = brute_capsule_cuboid(&a, &b);
        stats.add(r.distance, brute, 0);
        assert!(r.distance <= brute + 1e-9, "{} vs brute {brute}: {a:?} {b:?}", r.distance);
        assert!(r.distance >= brute - 1e-9, "{} vs brute {brute}: {a:?} {b:?}", r.distance);
        penetrating += usize::from(r.distance < 0.0);
        core_inside += usize::from(r.distance + a.radius < 0.0);
        consistency = consistency.max(consistency_error(&r));
        on_box = on_box.max(sdf_box(&r.point_b, &b.pose, &b.half_extents).abs());
        if r.distance + a.radius > 1e-9 {
            on_capsule = on_capsule.max((dist_point_segment(&r.point_a, &a.a, &a.b) - a.radius).abs());
        }
        let back = proximity(&Shape::Cuboid(b), &Shape::Capsule(a)).unwrap();
        assert_eq!(back, r.flipped());
    }
    println!(
        "capsule-cuboid, {} pairs ({penetrating} penetrating, {core_inside} with the core inside): \
         max(reported - brute) {:.2e}, max(brute - reported) {:.2e}, consistency {consistency:.2e}, \
         point_b off the box {on_box:.2e}, point_a off the capsule {on_capsule:.2e}",
        stats.n, stats.over, stats.under
    );
    assert!(consistency <= 1e-12 && on_box <= 1e-12 && on_capsule <= 1e-12);
}

#[test]
fn cuboid_special_cases() {
    let b = Cuboid { pose: pose(Matrix3::identity(), V::zeros()), half_extents: V::new(0.5, 0.2, 0.1) };
    // A point at the centre: depth = smallest half extent, normal +z (the first of the tied
    // ±z faces).
    let r = sphere_cuboid(&Sphere { center: V::zeros(), radius: 0.0 }, &b);
    assert!((r.distance + 0.1).abs() < 1e-15);
    assert_eq!(r.normal, V::z());
    assert_eq!(r.point_b, V::new(0.0, 0.0, 0.1));
    // A capsule lying on the top face: distance 0 (touching), normal +z.
    let c = Capsule { a: V::new(-1.0, 0.0, 0.15), b: V::new(1.0, 0.0, 0.15), radius: 0.05 };
    let r = capsule_cuboid(&c, &b);
    assert!(r.distance.abs() < 1e-15);
    assert_eq!(r.normal, V::z());
    // A capsule across the box through its centre along y: deepest at the centre, 0.1 deep
    // below the ±z faces.
    let c = Capsule { a: V::new(0.0, -1.0, 0.0), b: V::new(0.0, 1.0, 0.0), radius: 0.02 };
    let r = capsule_cuboid(&c, &b);
    assert!((r.distance + 0.12).abs() < 1e-15, "{r:?}");
    assert_unit(&r.normal, 0.0, "through");
    // Corner region: distance to the vertex.
    let p = V::new(1.5, 1.2, 1.1);
    let r = sphere_cuboid(&Sphere { center: p, radius: 0.0 }, &b);
    assert!((r.distance - 3f64.sqrt()).abs() < 1e-15);
    assert!((r.point_b - V::new(0.5, 0.2, 0.1)).norm() < 1e-15);
}

#[test]
fn halfspace_matches_brute_force() {
    let mut rng = Rng(0x5EED_0006);
    let mut stats = Stats::default();
    let mut consistency: f64 = 0.0;
    for i in 0..cases(4_000) {
        let [p1, q1, _, _] = segment_pair(&mut rng, i % SEGMENT_KINDS);
        let mut h = random_halfspace(&mut rng);
        if i.is_multiple_of(3) {
            h.normal *= rng.range(0.5, 2.0); // not unit: normalised inside
        }
        let a = Capsule { a: p1, b: q1, radius: rng.range(0.0, 0.3) };
        let r = capsule_halfspace(&a, &h);
        assert_finite(&r);
        assert_unit(&r.normal, 1e-15, "halfspace");
        let brute = brute_capsule_halfspace(&a, &h);
        stats.add(r.distance, brute, 0);
        assert!((r.distance - brute).abs() <= 1e-12, "{} vs {brute}", r.distance);
        consistency = consistency.max(consistency_error(&r));
        let (n, off) = (h.normal / h.normal.norm(), h.offset / h.normal.norm());
        assert!((n.dot(&r.point_b) - off).abs() <= 1e-12, "point_b off the plane");
        // Sphere and box against the half-space.
        let s = Sphere { center: rng.vec(1.0), radius: rng.range(0.0, 0.3) };
        let rs = sphere_halfspace(&s, &h);
        assert!((rs.distance - (n.dot(&s.center) - off - s.radius)).abs() <= 1e-12);
        let b = random_cuboid(&mut rng);
        let rb = cuboid_halfspace(&b, &h);
        let brute_box = box_vertices(&b).iter().map(|v| n.dot(v) - off).fold(f64::INFINITY, f64::min);
        assert!((rb.distance - brute_box).abs() <= 1e-12, "{} vs {brute_box}", rb.distance);
        assert!(sdf_box(&rb.point_a, &b.pose, &b.half_extents).abs() <= 1e-12);
        consistency = consistency.max(consistency_error(&rb));
        let back = proximity(&Shape::HalfSpace(h), &Shape::Cuboid(b)).unwrap();
        assert_eq!(back, rb.flipped());
    }
    // Parallel to the plane: the midpoint is the witness.
    let h = HalfSpace { normal: V::z(), offset: 0.0 };
    let a = Capsule { a: V::new(-1.0, 0.0, 0.5), b: V::new(1.0, 0.0, 0.5), radius: 0.1 };
    let r = capsule_halfspace(&a, &h);
    assert_eq!(r.point_a, V::new(0.0, 0.0, 0.4));
    assert_eq!(r.point_b, V::zeros());
    assert!((r.distance - 0.4).abs() < 1e-15);
    println!(
        "capsule-halfspace, {} pairs: max(reported - brute) {:.2e}, max(brute - reported) {:.2e}, consistency {consistency:.2e}",
        stats.n, stats.over, stats.under
    );
}

/// The same geometry far from the origin: the errors grow with the coordinates' ulps only.
#[test]
fn far_from_origin() {
    for offset in [10.0, 1e3, 1e5] {
        let mut rng = Rng(0x5EED_000B);
        let shift = V::new(offset, -0.7 * offset, 0.3 * offset);
        let (mut seg, mut cub): (f64, f64) = (0.0, 0.0);
        for i in 0..cases(1_000) {
            let [p1, q1, p2, q2] = segment_pair(&mut rng, i % SEGMENT_KINDS).map(|v| v + shift);
            let r = closest_points_segments(&p1, &q1, &p2, &q2);
            seg = seg.max((r.distance_squared.sqrt() - brute_segments(&p1, &q1, &p2, &q2)).abs());
            let mut b = random_cuboid(&mut rng);
            let mut a = capsule_near_box(&mut rng, &b);
            b.pose.translation.vector += shift;
            a.a += shift;
            a.b += shift;
            let r = capsule_cuboid(&a, &b);
            assert_finite(&r);
            cub = cub.max((r.distance - brute_capsule_cuboid(&a, &b)).abs());
        }
        println!(
            "offset {offset:.0e} m: segment-segment |reported - brute| {seg:.2e}, capsule-cuboid {cub:.2e} \
             (ulp of the offset {:.1e})",
            offset * f64::EPSILON
        );
        assert!(seg <= 1e-9 + 1e3 * f64::EPSILON * offset && cub <= 1e-9 + 1e3 * f64::EPSILON * offset);
    }
}

// ---------------------------------------------------------------------------------------------
// All pairs: dispatcher symmetry, finite differences along the normal, bounding spheres.

fn random_shape(rng: &mut Rng) -> Shape<f64> {
    match rng.below(4) {
        0 => {
            let kind = rng.below(SEGMENT_KINDS);
            let [p1, q1, _, _] = segment_pair(rng, kind);
            Shape::Capsule(Capsule { a: p1, b: q1, radius: rng.range(0.0, 0.3) })
        }
        1 => Shape::Sphere(Sphere { center: rng.vec(1.0), radius: rng.range(0.0, 0.3) }),
        2 => Shape::Cuboid(random_cuboid(rng)),
        _ => Shape::HalfSpace(HalfSpace { normal: rng.dir(), offset: rng.range(-1.5, -0.5) }),
    }
}

/// `proximity_within(a, b, limit)` is `proximity(a, b)` kept when `distance < limit`, bit for
/// bit, for every pair kind, limits far from and within a few ulps of the distance, and boxes
/// against capsules near and along their faces (the case its face test prunes).
#[test]
fn proximity_within_is_proximity_below_the_limit() {
    let mut rng = Rng(0x5EED_0777);
    let (mut kept, mut refused, mut near_limit) = (0usize, 0usize, 0usize);
    for i in 0..cases(40_000) {
        let (a, b) = if i % 4 == 0 {
            let c = random_cuboid(&mut rng);
            let cap = Shape::Capsule(capsule_near_box(&mut rng, &c));
            if i % 8 == 0 { (cap, Shape::Cuboid(c)) } else { (Shape::Cuboid(c), cap) }
        } else {
            (random_shape(&mut rng), random_shape(&mut rng))
        };
        let exact = proximity(&a, &b);
        let limit = match (exact, rng.below(3)) {
            // At the distance itself, or one ulp either side.
            (Some(p), 0) if p.distance.is_finite() => {
                near_limit += 1;
                let d = p.distance.max(1e-3);
                [d, d.next_up(), d.next_down()][rng.below(3) as usize]
            }
            _ => rng.range(0.001, 0.6),
        };
        let expected = exact.filter(|p| p.distance < limit);
        let got = proximity_within(&a, &b, limit);
        let bits = |p: &Option<Proximity<f64>>| {
            p.map(|p| {
                [p.distance, p.point_a.x, p.point_a.y, p.point_a.z, p.point_b.x, p.point_b.y, p.point_b.z]
                    .map(f64::to_bits)
            })
        };
        assert_eq!(bits(&got), bits(&expected), "limit {limit}: {a:?} vs {b:?}");
        if got.is_some() { kept += 1 } else { refused += 1 }
    }
    println!("proximity_within: {kept} kept, {refused} refused, {near_limit} limits at the distance");
    assert!(kept > 1000 && refused > 1000, "both outcomes exercised: {kept} / {refused}");
}

fn shape_kind(s: &Shape<f64>) -> usize {
    match s {
        Shape::Capsule(_) => 0,
        Shape::Sphere(_) => 1,
        Shape::Cuboid(_) => 2,
        Shape::HalfSpace(_) => 3,
    }
}

fn translated(s: &Shape<f64>, d: &V) -> Shape<f64> {
    match *s {
        Shape::Capsule(c) => Shape::Capsule(Capsule { a: c.a + d, b: c.b + d, ..c }),
        Shape::Sphere(x) => Shape::Sphere(Sphere { center: x.center + d, ..x }),
        Shape::Cuboid(b) => Shape::Cuboid(Cuboid {
            pose: pose(*b.pose.rotation.matrix(), b.pose.translation.vector + d),
            ..b
        }),
        Shape::HalfSpace(h) => {
            let n = h.normal / h.normal.norm();
            Shape::HalfSpace(HalfSpace { normal: n, offset: h.offset / h.normal.norm() + n.dot(d) })
        }
    }
}

#[test]
fn finite_difference_along_normal() {
    let mut rng = Rng(0x5EED_0007);
    let eps = 1e-6;
    let (mut worst_sep, mut n_sep): (f64, usize) = (0.0, 0);
    // Penetrating pairs by kind of A and B: count, count with forward rate < 0.999, min rate.
    let mut pen = [[(0usize, 0usize, f64::INFINITY); 4]; 4];
    let (mut swap_err, mut unsupported) = (0.0f64, 0usize);
    for _ in 0..cases(20_000) {
        let a = random_shape(&mut rng);
        let b = random_shape(&mut rng);
        let Some(r) = proximity(&a, &b) else {
            unsupported += 1;
            assert!(matches!(
                (&a, &b),
                (Shape::Cuboid(_), Shape::Cuboid(_)) | (Shape::HalfSpace(_), Shape::HalfSpace(_))
            ));
            continue;
        };
        assert_finite(&r);
        assert_unit(&r.normal, 1e-12, "dispatch");
        let back = proximity(&b, &a).unwrap();
        swap_err = swap_err
            .max((back.distance - r.distance).abs())
            .max((back.normal + r.normal).norm())
            .max((back.point_a - r.point_b).norm())
            .max((back.point_b - r.point_a).norm());
        let plus = proximity(&translated(&a, &(r.normal * eps)), &b).unwrap().distance;
        let minus = proximity(&translated(&a, &(-r.normal * eps)), &b).unwrap().distance;
        let rate = (plus - minus) / (2.0 * eps);
        if r.distance > 1e-3 {
            n_sep += 1;
            worst_sep = worst_sep.max((rate - 1.0).abs());
            assert!((rate - 1.0).abs() <= 1e-4, "rate {rate} for {a:?} vs {b:?}: {r:?}");
        } else if r.distance < -1e-3 {
            // One-sided: at a kink (crossing cores, a core piercing a box) the central difference
            // is meaningless. Moving along the normal never makes things worse.
            let forward = (plus - r.distance) / eps;
            let e = &mut pen[shape_kind(&a)][shape_kind(&b)];
            e.0 += 1;
            e.1 += usize::from(forward < 0.999);
            e.2 = e.2.min(forward);
            assert!(forward >= -1e-6, "penetration deepens along the normal: {a:?} vs {b:?}: {r:?}");
        }
    }
    println!(
        "finite differences d(distance)/d(step along normal), step 1e-6: separated n {n_sep}, max |rate - 1| \
         {worst_sep:.2e}; swap asymmetry {swap_err:.2e}; unsupported pairs {unsupported}"
    );
    let names = ["capsule", "sphere", "cuboid", "halfspace"];
    for (i, row) in pen.iter().enumerate() {
        for (j, &(n, slow, min)) in row.iter().enumerate() {
            if n > 0 {
                println!(
                    "  penetrating {:>9} vs {:<9}: n {n:4}, forward rate < 0.999 in {slow:3}, min rate {min:.3}",
                    names[i], names[j]
                );
            }
        }
    }
    assert!(swap_err <= 1e-12);
}

#[test]
fn bounding_spheres_contain_the_shapes() {
    let mut rng = Rng(0x5EED_0008);
    for _ in 0..5_000 {
        let s = random_shape(&mut rng);
        let Some(bs) = bounding_sphere(&s) else {
            assert!(matches!(s, Shape::HalfSpace(_)));
            continue;
        };
        let inside = |p: &V| (p - bs.center).norm() <= bs.radius;
        match s {
            Shape::Capsule(c) => {
                let axis = c.b - c.a;
                for _ in 0..8 {
                    let u = rng.dir();
                    let p = at(&c.a, &c.b, rng.unit().round()) + u * c.radius;
                    assert!(inside(&p) || axis.norm() == 0.0 && (p - c.a).norm() <= bs.radius);
                }
            }
            Shape::Sphere(x) => assert!(inside(&(x.center + rng.dir() * x.radius))),
            Shape::Cuboid(b) => assert!(box_vertices(&b).iter().all(inside)),
            Shape::HalfSpace(_) => unreachable!(),
        }
        // Pruning is conservative: the bounding spheres' distance never exceeds the true one.
        let other = Shape::Sphere(Sphere { center: rng.vec(1.5), radius: rng.range(0.0, 0.3) });
        let exact = proximity(&s, &other).unwrap().distance;
        let coarse = sphere_sphere(&bs, &bounding_sphere(&other).unwrap()).distance;
        assert!(coarse <= exact + 1e-12, "{coarse} > {exact}");
    }
}

// ---------------------------------------------------------------------------------------------
// f32 against f64.

fn to_f32_shape(s: &Shape<f64>) -> Shape<f32> {
    let v = |v: &V| v.map(|x| x as f32);
    match s {
        Shape::Capsule(c) => Shape::Capsule(Capsule { a: v(&c.a), b: v(&c.b), radius: c.radius as f32 }),
        Shape::Sphere(x) => Shape::Sphere(Sphere { center: v(&x.center), radius: x.radius as f32 }),
        Shape::Cuboid(b) => Shape::Cuboid(Cuboid {
            pose: marc_ik::pose::convert_pose(&b.pose),
            half_extents: v(&b.half_extents),
        }),
        Shape::HalfSpace(h) => Shape::HalfSpace(HalfSpace { normal: v(&h.normal), offset: h.offset as f32 }),
    }
}

fn to_f64_shape(s: &Shape<f32>) -> Shape<f64> {
    let v = |v: &Vector3<f32>| v.map(f64::from);
    match s {
        Shape::Capsule(c) => Shape::Capsule(Capsule { a: v(&c.a), b: v(&c.b), radius: c.radius.into() }),
        Shape::Sphere(x) => Shape::Sphere(Sphere { center: v(&x.center), radius: x.radius.into() }),
        Shape::Cuboid(b) => Shape::Cuboid(Cuboid {
            pose: marc_ik::pose::convert_pose(&b.pose),
            half_extents: v(&b.half_extents),
        }),
        Shape::HalfSpace(h) => Shape::HalfSpace(HalfSpace { normal: v(&h.normal), offset: h.offset.into() }),
    }
}

#[test]
fn f32_agrees_with_f64() {
    let mut rng = Rng(0x5EED_0009);
    let (mut worst_d, mut worst_n): (f64, f64) = (0.0, 0.0);
    let mut n = 0;
    for _ in 0..cases(20_000) {
        let a32 = to_f32_shape(&random_shape(&mut rng));
        let b32 = to_f32_shape(&random_shape(&mut rng));
        // The same (rounded) geometry in both precisions.
        let (a64, b64) = (to_f64_shape(&a32), to_f64_shape(&b32));
        let (Some(r32), Some(r64)) = (proximity(&a32, &b32), proximity(&a64, &b64)) else { continue };
        n += 1;
        let err = (f64::from(r32.distance) - r64.distance).abs();
        worst_d = worst_d.max(err);
        assert!(err <= 2e-6, "f32 {} vs f64 {}: {a64:?} {b64:?}", r32.distance, r64.distance);
        assert!((r32.normal.norm() - 1.0).abs() <= 1e-6);
        if r64.distance > 1e-2 {
            let n32 = r32.normal.map(f64::from);
            worst_n = worst_n.max((n32 - r64.normal).norm());
        }
    }
    println!(
        "f32 vs f64 on {n} pairs (coordinates within 1.5 m): max |distance difference| {worst_d:.2e} m, \
         max normal difference (distance > 1 cm) {worst_n:.2e}"
    );
    assert!(worst_n <= 1e-3);
}

// ---------------------------------------------------------------------------------------------
// Garbage and in-range input (proptest).

fn garbage() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        -1e300..1e300f64,
        -2.0..2.0f64,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(f64::MIN_POSITIVE / 4.0),
    ]
}

fn shape_from(kind: u8, x: &[f64; 16]) -> Shape<f64> {
    let v = |i: usize| V::new(x[i], x[i + 1], x[i + 2]);
    match kind % 4 {
        0 => Shape::Capsule(Capsule { a: v(0), b: v(3), radius: x[6] }),
        1 => Shape::Sphere(Sphere { center: v(0), radius: x[3] }),
        2 => Shape::Cuboid(Cuboid {
            pose: pose(Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]), v(9)),
            half_extents: v(12),
        }),
        _ => Shape::HalfSpace(HalfSpace { normal: v(0), offset: x[3] }),
    }
}

fn run_all<T: marc_ik::Real>(a: &Shape<T>, b: &Shape<T>) -> Option<Proximity<T>> {
    let _ = (a.is_finite(), a.is_valid(), bounding_sphere(a), bounding_sphere(b));
    if let (Shape::Capsule(x), Shape::Capsule(y)) = (a, b) {
        let _ = closest_points_segments(&x.a, &x.b, &y.a, &y.b);
        let _ = closest_point_segment(&x.a, &y.a, &y.b);
    }
    proximity(a, b)
}

fn in_range() -> impl Strategy<Value = f64> {
    prop_oneof![
        -MAX_COORDINATE..MAX_COORDINATE,
        -2.0..2.0f64,
        -1e-6..1e-6f64,
        Just(0.0),
        Just(1.0),
        Just(MAX_COORDINATE),
        Just(-MAX_COORDINATE),
    ]
}

fn valid_shape(kind: u8, x: &[f64; 16]) -> Shape<f64> {
    let v = |i: usize| V::new(x[i], x[i + 1], x[i + 2]);
    let rmax = |r: f64| r.abs().min(MAX_COORDINATE);
    match kind % 4 {
        0 => Shape::Capsule(Capsule {
            a: v(0),
            b: if kind & 4 == 0 { v(3) } else { v(0) },
            radius: rmax(x[6]),
        }),
        1 => Shape::Sphere(Sphere { center: v(0), radius: rmax(x[3]) }),
        2 => Shape::Cuboid(Cuboid {
            pose: pose(rot_z(x[0] % 4.0) * rot_y(x[1] % 4.0) * rot_x(x[2] % 4.0), v(9)),
            half_extents: v(12).map(rmax),
        }),
        _ => {
            let n = v(0);
            let n = if n.norm() > 1e-3 { n / n.norm() } else { V::z() };
            Shape::HalfSpace(HalfSpace { normal: n, offset: x[3] })
        }
    }
}

fn finite_and_unit<T: marc_ik::Real>(p: &Proximity<T>, tol: f64) -> bool {
    let all = [p.distance, p.point_a.x, p.point_a.y, p.point_a.z, p.point_b.x, p.point_b.y, p.point_b.z];
    all.iter().chain(p.normal.iter()).all(|x| x.to_f64().is_finite())
        && (p.normal.map(|x| x.to_f64()).norm() - 1.0).abs() <= tol
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4096, failure_persistence: None, ..ProptestConfig::default() })]

    /// Garbage in (NaN, ±inf, subnormal, 1e300, non-orthonormal rotations, negative radii): no
    /// panic, in f64 and f32.
    #[test]
    fn garbage_never_panics(ka in 0u8..4, kb in 0u8..4, xa in prop::array::uniform16(garbage()),
                            xb in prop::array::uniform16(garbage())) {
        let (a, b) = (shape_from(ka, &xa), shape_from(kb, &xb));
        let _ = run_all(&a, &b);
        let _ = run_all(&b, &a);
        let _ = run_all(&to_f32_shape(&a), &to_f32_shape(&b));
    }

    /// Finite, in-range shapes (coordinates up to ±1e6 m, tiny and zero sizes): finite output and
    /// a unit normal, in f64 and f32.
    #[test]
    fn in_range_gives_finite_output(ka in 0u8..8, kb in 0u8..8, xa in prop::array::uniform16(in_range()),
                                    xb in prop::array::uniform16(in_range())) {
        let (a, b) = (valid_shape(ka, &xa), valid_shape(kb, &xb));
        prop_assert!(a.is_valid() && b.is_valid());
        if let Some(p) = proximity(&a, &b) {
            prop_assert!(finite_and_unit(&p, 1e-12), "{:?} {:?} -> {:?}", a, b, p);
        }
        let (a32, b32) = (to_f32_shape(&a), to_f32_shape(&b));
        if let Some(p) = proximity(&a32, &b32) {
            prop_assert!(finite_and_unit(&p, 1e-5), "{:?} {:?} -> {:?}", a32, b32, p);
        }
        prop_assert!(bounding_sphere(&a).is_none_or(|s| s.radius.is_finite()));
    }
}

// ---------------------------------------------------------------------------------------------
// Determinism.

fn fnv(hash: &mut u64, bits: u64) {
    for byte in bits.to_le_bytes() {
        *hash ^= u64::from(byte);
        *hash = hash.wrapping_mul(0x0100_0000_01B3);
    }
}

fn hash_outputs(seed: u64) -> (u64, u64, Vec<u64>) {
    let mut rng = Rng(seed);
    let (mut h64, mut h32) = (0xCBF2_9CE4_8422_2325u64, 0xCBF2_9CE4_8422_2325u64);
    let mut bits = Vec::new();
    for _ in 0..3_000 {
        let a = random_shape(&mut rng);
        let b = random_shape(&mut rng);
        if let Some(p) = proximity(&a, &b) {
            for x in
                [p.distance].iter().chain(p.point_a.iter()).chain(p.point_b.iter()).chain(p.normal.iter())
            {
                fnv(&mut h64, x.to_bits());
                bits.push(x.to_bits());
            }
        }
        if let Some(p) = proximity(&to_f32_shape(&a), &to_f32_shape(&b)) {
            for x in
                [p.distance].iter().chain(p.point_a.iter()).chain(p.point_b.iter()).chain(p.normal.iter())
            {
                fnv(&mut h32, u64::from(x.to_bits()));
            }
        }
    }
    (h64, h32, bits)
}

#[test]
fn same_inputs_same_bits() {
    let (h64, h32, first) = hash_outputs(0x5EED_000A);
    let (h64b, h32b, second) = hash_outputs(0x5EED_000A);
    assert_eq!(first, second);
    assert_eq!((h64, h32), (h64b, h32b));
    println!("golden hashes: f64 {h64:#018x}, f32 {h32:#018x}");
    // Golden values: the inputs come from the seeded RNG and libm (marc_ik::real), the outputs
    // are IEEE `+ - * /` and correctly rounded square roots in a fixed order, so these must hold
    // on every target (x86_64, aarch64, thumbv7em). Update them only for a deliberate change of
    // the algorithms or of the case generators in this file (and say so in the commit).
    assert_eq!(h64, GOLDEN_F64, "f64 golden hash changed: {h64:#018x}");
    assert_eq!(h32, GOLDEN_F32, "f32 golden hash changed: {h32:#018x}");
}

const GOLDEN_F64: u64 = 0x46f0_7245_01fe_6b44;
const GOLDEN_F32: u64 = 0x7574_cb53_484e_db98;
