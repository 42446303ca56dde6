//! Proximity geometry for the safety filter: signed distances, witness points and normals between
//! capsules, spheres, oriented boxes and half-spaces.
//!
//! # Units and conventions
//!
//! - Lengths are metres, everywhere.
//! - A query between a shape A and a shape B returns a [`Proximity`]:
//!   - `distance` is **signed**: `> 0` separated, `= 0` touching, `< 0` penetrating (the value is
//!     then minus the penetration depth along `normal`). For capsules and spheres this is the
//!     distance between the core segments/centres minus the radii; for a box it is the signed
//!     distance of the core segment to the box (negative inside: the depth below the nearest
//!     face) minus the radius; for a half-space the signed height above the boundary plane.
//!   - `normal` is a unit vector pointing **from B towards A**: translating A by `ε·normal`
//!     increases `distance` by `ε` to first order for separated pairs with a unique closest
//!     pair, and for penetrating pairs of round shapes and half-spaces. A capsule core piercing
//!     a box is the exception: the depth may grow more slowly or not at all along the face
//!     normal (see [`capsule_cuboid`]).
//!   - `point_a` lies on A's surface and `point_b` on B's surface, with
//!     `point_a - point_b = distance · normal` up to rounding (and up to the tiny core distance
//!     where a fallback normal is used, see [`capsule_capsule`]).
//! - Every function is total: it never panics, loops only over fixed-size arrays, allocates
//!   nothing and returns finite numbers (and a unit normal) for finite shapes whose coordinates
//!   stay within ±[`MAX_COORDINATE`] — including zero-length segments, zero radii, zero-size
//!   boxes and coincident points. Non-finite input gives unspecified (possibly NaN) output
//!   without panicking; callers check [`Shape::is_finite`] (or [`Shape::is_valid`]) first.
//! - Deterministic: only `+ - * /`, comparisons and `libm` square roots, evaluated in a fixed
//!   order, so the same inputs give the same bits on every target.
//!
//! # Accuracy
//!
//! All queries are exact up to rounding (no iterative search): segment-segment distances
//! enumerate the interior critical point and the four edge cases of the parameter square; the
//! segment-box distance enumerates the breakpoints of the piecewise-linear inside distance and
//! minimises the piecewise-quadratic outside distance piece by piece. The integration tests
//! (`controller/tests/geometry.rs`) compare against brute-force sampling: on a metre-sized scene
//! every distance is within 1e-15 m of the brute-force minimum in `f64` (a few ulps of the
//! coordinates far from the origin), and `f32` agrees with `f64` to 5e-7 m.
#![deny(
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::unreachable,
    clippy::todo,
    clippy::unimplemented
)]

use marc_ik::Pose;
use marc_ik::real::{self, Real};
use nalgebra::Vector3;

/// The largest coordinate magnitude (m) for which the queries promise finite output, for `f32`
/// and `f64`: squares and products of such numbers cannot overflow `f32`. A robot workspace is
/// a few metres; [`Shape::is_valid`] checks this bound.
pub const MAX_COORDINATE: f64 = 1.0e6;

/// A capsule: the segment `a`-`b` swept by a sphere of `radius` (m). `a == b` is a sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule<T: Real> {
    /// First end of the core segment (m).
    pub a: Vector3<T>,
    /// Second end of the core segment (m).
    pub b: Vector3<T>,
    /// Radius (m), `>= 0`.
    pub radius: T,
}

/// A sphere (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere<T: Real> {
    /// Centre (m).
    pub center: Vector3<T>,
    /// Radius (m), `>= 0`.
    pub radius: T,
}

/// An oriented box: `pose` maps box coordinates to the world (centre = translation, axes =
/// columns of the rotation, assumed orthonormal), the box is `|x_i| <= half_extents_i` in its
/// own coordinates (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid<T: Real> {
    /// Box frame in the world: centre and orientation.
    pub pose: Pose<T>,
    /// Half side lengths along the box's x, y, z axes (m), each `>= 0`.
    pub half_extents: Vector3<T>,
}

/// The solid half-space `{x : normal · x <= offset}`; `normal` points out of the solid (the
/// floor, solid below `z = h`, is `normal = +z`, `offset = h`).
///
/// `normal` should be a unit vector; the queries divide `normal` and `offset` by `|normal|`
/// (which changes nothing for a unit normal, up to rounding) and fall back to `+z` for a zero
/// normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace<T: Real> {
    /// Outward unit normal of the boundary plane.
    pub normal: Vector3<T>,
    /// Plane offset (m): the boundary is `normal · x = offset`.
    pub offset: T,
}

/// Any of the supported primitive shapes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape<T: Real> {
    /// A capsule (a link, a held bolt, a finger).
    Capsule(Capsule<T>),
    /// A sphere.
    Sphere(Sphere<T>),
    /// An oriented box (an obstacle, a platform, the base).
    Cuboid(Cuboid<T>),
    /// A half-space (floor, wall).
    HalfSpace(HalfSpace<T>),
}

/// Result of a proximity query between A and B (see the module documentation for the
/// conventions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proximity<T: Real> {
    /// Signed distance (m): `> 0` separated, `< 0` penetration depth (negated).
    pub distance: T,
    /// Witness point on A's surface (m).
    pub point_a: Vector3<T>,
    /// Witness point on B's surface (m).
    pub point_b: Vector3<T>,
    /// Unit normal from B towards A: moving A along `+normal` increases `distance`.
    pub normal: Vector3<T>,
}

impl<T: Real> Proximity<T> {
    /// The same result seen from the other side: A and B swapped (points swapped, normal
    /// negated, distance unchanged).
    pub fn flipped(&self) -> Self {
        Self { distance: self.distance, point_a: self.point_b, point_b: self.point_a, normal: -self.normal }
    }
}

/// Closest points of two segments `p1 + s·(q1 - p1)` and `p2 + t·(q2 - p2)`, `s, t ∈ [0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentClosest<T: Real> {
    /// Parameter of `c1` on the first segment, in `[0, 1]`.
    pub s: T,
    /// Parameter of `c2` on the second segment, in `[0, 1]`.
    pub t: T,
    /// Closest point on the first segment (m).
    pub c1: Vector3<T>,
    /// Closest point on the second segment (m).
    pub c2: Vector3<T>,
    /// `|c1 - c2|²` (m²), computed from the two points.
    pub distance_squared: T,
}

// ---------------------------------------------------------------------------------------------
// Small deterministic helpers (explicit evaluation order, independent of nalgebra internals).

#[inline]
fn dot<T: Real>(u: &Vector3<T>, v: &Vector3<T>) -> T {
    u.x * v.x + u.y * v.y + u.z * v.z
}

#[inline]
fn cross<T: Real>(u: &Vector3<T>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(u.y * v.z - u.z * v.y, u.z * v.x - u.x * v.z, u.x * v.y - u.y * v.x)
}

#[inline]
fn norm_sq<T: Real>(v: &Vector3<T>) -> T {
    dot(v, v)
}

/// The larger of two numbers (`a` when they compare equal or `b` is NaN).
#[inline]
fn max<T: Real>(a: T, b: T) -> T {
    if b > a { b } else { a }
}

#[inline]
fn max_abs<T: Real>(v: &Vector3<T>) -> T {
    max(max(real::fabs(v.x), real::fabs(v.y)), real::fabs(v.z))
}

#[inline]
fn unit_z<T: Real>() -> Vector3<T> {
    Vector3::new(T::zero(), T::zero(), T::one())
}

/// Squared lengths below this are treated as zero when normalising (also keeps the division
/// away from subnormal numbers, in `f32` as well).
#[inline]
fn tiny_sq<T: Real>() -> T {
    T::of(1.0e-30)
}

/// Distances below `tol_length(scale)` are "zero" for the purpose of choosing a direction: the
/// witness points carry rounding errors of a few ulps of the coordinates (`scale`).
#[inline]
fn tol_length<T: Real>(scale: T) -> T {
    T::of(256.0) * T::EPSILON * scale
}

/// A vector of squared length `n2` is long enough to normalise: `|v| > tol`, `|v|²` not tiny,
/// and finite.
#[inline]
fn normalisable<T: Real>(n2: T, tol: T) -> bool {
    n2 > tol * tol && n2 > tiny_sq() && real::is_finite(n2)
}

/// `v / |v|` when `|v| > tol` (and `|v|²` is not tiny), else `None`.
#[inline]
fn unit_or_none<T: Real>(v: &Vector3<T>, tol: T) -> Option<Vector3<T>> {
    let n2 = norm_sq(v);
    if normalisable(n2, tol) {
        let n = real::sqrt(n2);
        Some(Vector3::new(v.x / n, v.y / n, v.z / n))
    } else {
        None
    }
}

/// A unit vector perpendicular to `d` (`d` crossed with the axis of its smallest component),
/// `None` for a (near) zero `d`.
fn perpendicular<T: Real>(d: &Vector3<T>) -> Option<Vector3<T>> {
    if !(norm_sq(d) > tiny_sq()) {
        return None;
    }
    let (ax, ay, az) = (real::abs(d.x), real::abs(d.y), real::abs(d.z));
    let (o, l) = (T::zero(), T::one());
    let e = if ax <= ay && ax <= az {
        Vector3::new(l, o, o)
    } else if ay <= az {
        Vector3::new(o, l, o)
    } else {
        Vector3::new(o, o, l)
    };
    unit_or_none(&cross(d, &e), T::zero())
}

/// `a + s·(b - a)`, exactly `a` at `s = 0` and exactly `b` at `s >= 1`.
#[inline]
fn lerp<T: Real>(a: &Vector3<T>, b: &Vector3<T>, s: T) -> Vector3<T> {
    if s >= T::one() { *b } else { a + (b - a) * s }
}

/// The deterministic normal for two segments whose cores touch or cross (distance ~ 0): the
/// normalised cross product of the directions (oriented from B's midpoint towards A's), else a
/// perpendicular of A's direction, else of B's, else `+z`.
fn fallback_normal_segments<T: Real>(
    a1: &Vector3<T>,
    b1: &Vector3<T>,
    a2: &Vector3<T>,
    b2: &Vector3<T>,
) -> Vector3<T> {
    let d1 = b1 - a1;
    let d2 = b2 - a2;
    let n = cross(&d1, &d2);
    let n2 = norm_sq(&n);
    // sin² of the angle between the directions above 64 ε: the cross product is well defined.
    let well_defined = n2 > T::of(64.0) * T::EPSILON * norm_sq(&d1) * norm_sq(&d2);
    if well_defined && let Some(u) = unit_or_none(&n, T::zero()) {
        let half = T::of(0.5);
        let mid = (a1 + b1) * half - (a2 + b2) * half;
        return if dot(&u, &mid) < T::zero() { -u } else { u };
    }
    perpendicular(&d1).or_else(|| perpendicular(&d2)).unwrap_or_else(unit_z)
}

// ---------------------------------------------------------------------------------------------
// Segments.

/// The point of the segment `a`-`b` closest to `p`: its parameter `t ∈ [0, 1]` and the point
/// `a + t·(b - a)` (m). A zero-length segment gives `(0, a)`.
pub fn closest_point_segment<T: Real>(p: &Vector3<T>, a: &Vector3<T>, b: &Vector3<T>) -> (T, Vector3<T>) {
    let d = b - a;
    let dd = norm_sq(&d);
    if !(dd > T::zero()) {
        return (T::zero(), *a);
    }
    let t = real::clamp(dot(&(p - a), &d) / dd, T::zero(), T::one());
    (t, lerp(a, b, t))
}

/// Closest points of the segments `p1`-`q1` and `p2`-`q2`.
///
/// The distance is a convex quadratic over the parameter square `[0, 1]²`, so its minimum is the
/// interior critical point or lies on one of the four edges, each a point-segment problem solved
/// exactly. This evaluates all five candidates and keeps the one whose *realised* squared
/// distance is smallest (first in the order interior, `s = 0`, `s = 1`, `t = 0`, `t = 1` on exact
/// ties), so it is exact for parallel, anti-parallel and collinear segments (a valid closest
/// pair is picked), for zero-length segments (points) and for intersecting segments (distance
/// 0), and it is never worse than the best edge candidate when the critical point is
/// ill-conditioned (nearly parallel segments).
///
/// The critical point uses the line-line formula with cross products (better conditioned than
/// `a·e - b²`), clamped to `[0, 1]` and polished by one exact re-projection of each parameter.
pub fn closest_points_segments<T: Real>(
    p1: &Vector3<T>,
    q1: &Vector3<T>,
    p2: &Vector3<T>,
    q2: &Vector3<T>,
) -> SegmentClosest<T> {
    let (o, l) = (T::zero(), T::one());
    let candidate = |s: T, t: T, c1: Vector3<T>, c2: Vector3<T>| SegmentClosest {
        s,
        t,
        c1,
        c2,
        distance_squared: norm_sq(&(c1 - c2)),
    };
    let mut best: Option<SegmentClosest<T>> = None;
    let mut consider = |c: SegmentClosest<T>| match best {
        Some(b) if !(c.distance_squared < b.distance_squared) => {}
        _ => best = Some(c),
    };

    // Interior critical point of the two lines.
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let n = cross(&d1, &d2);
    let nn = norm_sq(&n);
    if nn > o {
        let w = p2 - p1;
        let s0 = real::clamp(dot(&cross(&w, &d2), &n) / nn, o, l);
        if real::is_finite(s0) {
            let c1 = lerp(p1, q1, s0);
            let (t, c2) = closest_point_segment(&c1, p2, q2);
            let (s, c1) = closest_point_segment(&c2, p1, q1);
            let found = candidate(s, t, c1, c2);
            // Well away from parallel (angle > ~1e-3 rad) this clamp-and-project sequence is
            // Ericson's exact method for the convex quadratic over the parameter square; the
            // edge candidates below only matter for (nearly) parallel or degenerate segments.
            if nn > T::of(1e-6) * norm_sq(&d1) * norm_sq(&d2) {
                return found;
            }
            consider(found);
        }
    }
    // The four edges of the parameter square.
    let (t, c2) = closest_point_segment(p1, p2, q2);
    consider(candidate(o, t, *p1, c2));
    let (t, c2) = closest_point_segment(q1, p2, q2);
    consider(candidate(l, t, *q1, c2));
    let (s, c1) = closest_point_segment(p2, p1, q1);
    consider(candidate(s, o, c1, *p2));
    let (s, c1) = closest_point_segment(q2, p1, q1);
    consider(candidate(s, l, c1, *q2));

    // `best` is always set by the edge candidates above; the fallback only satisfies the types.
    best.unwrap_or_else(|| candidate(o, o, *p1, *p2))
}

/// Assembles the result for two round shapes (cores `c1` on A, `c2` on B, radii `ra`, `rb`):
/// the normal is `c1 - c2` normalised when longer than `tol`, else `fallback()`. One square
/// root serves the normal and the distance.
fn round_pair<T: Real>(
    c1: &Vector3<T>,
    c2: &Vector3<T>,
    ra: T,
    rb: T,
    tol: T,
    fallback: impl FnOnce() -> Vector3<T>,
) -> Proximity<T> {
    let v = c1 - c2;
    let n2 = norm_sq(&v);
    let core = real::sqrt(n2);
    let normal =
        if normalisable(n2, tol) { Vector3::new(v.x / core, v.y / core, v.z / core) } else { fallback() };
    Proximity { distance: core - ra - rb, point_a: c1 - normal * ra, point_b: c2 + normal * rb, normal }
}

/// Capsule A against capsule B: distance of the core segments minus both radii.
///
/// The normal is the direction between the closest core points. When the cores touch, cross or
/// overlap (core distance below a few hundred ulps of the coordinates) that direction is
/// undefined and a deterministic fallback is used: the normalised cross product of the two
/// segment directions, oriented from B's midpoint towards A's; for (nearly) parallel cores a
/// perpendicular of A's direction (else of B's, else `+z`). The witness points are then
/// `c1 - r_a·normal` and `c2 + r_b·normal`, so `point_a - point_b = distance·normal` holds up to
/// the (tiny) core distance.
pub fn capsule_capsule<T: Real>(a: &Capsule<T>, b: &Capsule<T>) -> Proximity<T> {
    capsule_capsule_from(a, b, &closest_points_segments(&a.a, &a.b, &b.a, &b.b))
}

/// [`capsule_capsule`] from the cores' closest points `sc`.
fn capsule_capsule_from<T: Real>(a: &Capsule<T>, b: &Capsule<T>, sc: &SegmentClosest<T>) -> Proximity<T> {
    let scale = max(max(max_abs(&a.a), max_abs(&a.b)), max(max_abs(&b.a), max_abs(&b.b)));
    round_pair(&sc.c1, &sc.c2, a.radius, b.radius, tol_length(scale), || {
        fallback_normal_segments(&a.a, &a.b, &b.a, &b.b)
    })
}

/// Capsule A against sphere B: distance of the sphere's centre to the core segment minus both
/// radii. When the centre lies on the core segment the normal is a fixed perpendicular of the
/// segment (`+z` for a zero-length one).
pub fn capsule_sphere<T: Real>(a: &Capsule<T>, b: &Sphere<T>) -> Proximity<T> {
    let (_, c1) = closest_point_segment(&b.center, &a.a, &a.b);
    capsule_sphere_from(a, b, &c1)
}

/// [`capsule_sphere`] from the core point `c1` nearest the sphere's centre.
fn capsule_sphere_from<T: Real>(a: &Capsule<T>, b: &Sphere<T>, c1: &Vector3<T>) -> Proximity<T> {
    let scale = max(max(max_abs(&a.a), max_abs(&a.b)), max_abs(&b.center));
    round_pair(c1, &b.center, a.radius, b.radius, tol_length(scale), || {
        perpendicular(&(a.b - a.a)).unwrap_or_else(unit_z)
    })
}

/// Sphere A against sphere B (concentric spheres get the normal `+z`).
pub fn sphere_sphere<T: Real>(a: &Sphere<T>, b: &Sphere<T>) -> Proximity<T> {
    capsule_sphere(&sphere_as_capsule(a), b)
}

#[inline]
fn sphere_as_capsule<T: Real>(s: &Sphere<T>) -> Capsule<T> {
    Capsule { a: s.center, b: s.center, radius: s.radius }
}

// ---------------------------------------------------------------------------------------------
// Half-spaces.

/// Unit normal and offset of a half-space (normal divided by its length; `+z` for a zero or
/// non-finite normal).
fn normalised_plane<T: Real>(h: &HalfSpace<T>) -> (Vector3<T>, T) {
    let n2 = norm_sq(&h.normal);
    if n2 > tiny_sq() && real::is_finite(n2) {
        let l = real::sqrt(n2);
        (Vector3::new(h.normal.x / l, h.normal.y / l, h.normal.z / l), h.offset / l)
    } else {
        (unit_z(), h.offset)
    }
}

/// Capsule A against half-space B: the signed height of the deeper core endpoint above the
/// boundary plane minus the radius (exact). The normal is the plane normal; `point_b` is the
/// core point projected onto the plane. A core segment exactly parallel to the plane uses its
/// midpoint.
pub fn capsule_halfspace<T: Real>(a: &Capsule<T>, b: &HalfSpace<T>) -> Proximity<T> {
    let (n, off) = normalised_plane(b);
    let ha = dot(&n, &a.a) - off;
    let hb = dot(&n, &a.b) - off;
    let core = if ha < hb {
        a.a
    } else if hb < ha {
        a.b
    } else {
        (a.a + a.b) * T::of(0.5)
    };
    let h = dot(&n, &core) - off;
    Proximity { distance: h - a.radius, point_a: core - n * a.radius, point_b: core - n * h, normal: n }
}

/// Sphere A against half-space B (exact).
pub fn sphere_halfspace<T: Real>(a: &Sphere<T>, b: &HalfSpace<T>) -> Proximity<T> {
    capsule_halfspace(&sphere_as_capsule(a), b)
}

// ---------------------------------------------------------------------------------------------
// Boxes.

/// A box frame: origin and the three axes (columns of the rotation).
struct Frame<T: Real> {
    origin: Vector3<T>,
    axes: [Vector3<T>; 3],
}

impl<T: Real> Frame<T> {
    fn of(pose: &Pose<T>) -> Self {
        let m = pose.rotation.matrix();
        Self {
            origin: pose.translation.vector,
            axes: [
                Vector3::new(m.m11, m.m21, m.m31),
                Vector3::new(m.m12, m.m22, m.m32),
                Vector3::new(m.m13, m.m23, m.m33),
            ],
        }
    }
    fn to_local(&self, p: &Vector3<T>) -> Vector3<T> {
        let d = p - self.origin;
        let [x, y, z] = &self.axes;
        Vector3::new(dot(x, &d), dot(y, &d), dot(z, &d))
    }
    fn dir_to_world(&self, v: &Vector3<T>) -> Vector3<T> {
        let [x, y, z] = &self.axes;
        x * v.x + y * v.y + z * v.z
    }
    fn point_to_world(&self, v: &Vector3<T>) -> Vector3<T> {
        self.origin + self.dir_to_world(v)
    }
}

/// Half extents made non-negative (garbage in, no NaN out).
#[inline]
fn half_extents<T: Real>(c: &Cuboid<T>) -> Vector3<T> {
    c.half_extents.map(real::abs)
}

/// `max_i (|q_i| - h_i)`: the signed distance to the box inside it, a lower bound outside.
#[inline]
fn inside_distance<T: Real>(q: &Vector3<T>, h: &Vector3<T>) -> T {
    max(max(real::abs(q.x) - h.x, real::abs(q.y) - h.y), real::abs(q.z) - h.z)
}

/// Squared Euclidean distance of the local point `q` to the box (0 inside).
#[inline]
fn outside_distance_sq<T: Real>(q: &Vector3<T>, h: &Vector3<T>) -> T {
    let ex = max(real::abs(q.x) - h.x, T::zero());
    let ey = max(real::abs(q.y) - h.y, T::zero());
    let ez = max(real::abs(q.z) - h.z, T::zero());
    ex * ex + ey * ey + ez * ez
}

/// The face whose plane is farthest out at `q` (the active term of [`inside_distance`]): its
/// outward local normal and the point of `q` projected onto that face's plane. Ties go to the
/// first of +x, -x, +y, -y, +z, -z.
fn active_face<T: Real>(q: &Vector3<T>, h: &Vector3<T>) -> (Vector3<T>, Vector3<T>) {
    let (o, l) = (T::zero(), T::one());
    let faces = [
        (q.x - h.x, Vector3::new(l, o, o), Vector3::new(h.x, q.y, q.z)),
        (-q.x - h.x, Vector3::new(-l, o, o), Vector3::new(-h.x, q.y, q.z)),
        (q.y - h.y, Vector3::new(o, l, o), Vector3::new(q.x, h.y, q.z)),
        (-q.y - h.y, Vector3::new(o, -l, o), Vector3::new(q.x, -h.y, q.z)),
        (q.z - h.z, Vector3::new(o, o, l), Vector3::new(q.x, q.y, h.z)),
        (-q.z - h.z, Vector3::new(o, o, -l), Vector3::new(q.x, q.y, -h.z)),
    ];
    let mut best: Option<(T, Vector3<T>, Vector3<T>)> = None;
    for f in faces {
        match best {
            Some((v, _, _)) if !(f.0 > v) => {}
            _ => best = Some(f),
        }
    }
    best.map_or((Vector3::new(l, o, o), *q), |(_, n, p)| (n, p))
}

/// Capsule A against oriented box B: the signed distance of the core segment to the box minus
/// the radius (exact up to rounding).
///
/// Inside the box the signed distance of a point is `max_i(|q_i| - h_i)` (minus the depth below
/// the nearest face), a convex piecewise-linear function along the segment: its minimum is at an
/// endpoint or where two of its six planes cross, and all 2 + 15 candidates are evaluated. When
/// that minimum is negative the core penetrates: `normal` is the outward normal of the nearest
/// face at the deepest core point and `point_b` that point projected onto the face. Otherwise
/// the Euclidean distance is minimised exactly: the six face-plane crossings cut the segment
/// into at most seven pieces on which the set of clamped box coordinates is fixed, so the
/// squared distance is a quadratic with a closed-form minimum on each piece (the crossings are
/// candidates too: a pierced zero-thickness box, a plate or a stick, gives 0 there). `normal`
/// points from the closest box point to the core point (the active face normal when they touch)
/// and `point_b` is the closest box point.
///
/// Cost: at most 17 + 15 point evaluations and 64 comparisons; no iteration.
///
/// Note for gradient use: while the core pierces the box, sliding it along the piercing
/// direction does not change the depth (e.g. a link through a thin plate), so the distance can
/// be flat along `normal` there; the normal is still the outward face normal.
pub fn capsule_cuboid<T: Real>(a: &Capsule<T>, b: &Cuboid<T>) -> Proximity<T> {
    let (o, l) = (T::zero(), T::one());
    let frame = Frame::of(&b.pose);
    let h = half_extents(b);
    let al = frame.to_local(&a.a);
    let bl = frame.to_local(&a.b);
    let dl = bl - al;
    let local_at = |s: T| lerp(&al, &bl, s);

    // 1. Deepest point of the core inside the box (piecewise-linear, exact breakpoints).
    let lines = [
        (al.x - h.x, dl.x),
        (-al.x - h.x, -dl.x),
        (al.y - h.y, dl.y),
        (-al.y - h.y, -dl.y),
        (al.z - h.z, dl.z),
        (-al.z - h.z, -dl.z),
    ];
    let mut deepest = (o, inside_distance(&al, &h));
    let mut consider_inside = |s: T| {
        let g = inside_distance(&local_at(s), &h);
        if g < deepest.1 {
            deepest = (s, g);
        }
    };
    consider_inside(l);
    // Both ends beyond the same face plane: the core never enters the box (the common case of
    // a link beside an obstacle), and the breakpoints need not be visited.
    let beyond_one_face = lines.iter().any(|&(alpha, beta)| alpha > o && alpha + beta > o);
    if !beyond_one_face {
        for (j, &(alpha_j, beta_j)) in lines.iter().enumerate() {
            for &(alpha_k, beta_k) in lines.iter().skip(j + 1) {
                let den = beta_j - beta_k;
                if den != o {
                    let s = (alpha_k - alpha_j) / den;
                    if s > o && s < l {
                        consider_inside(s);
                    }
                }
            }
        }
    }

    let (s, core_distance, normal_local, box_point_local) = if deepest.1 < o {
        let q = local_at(deepest.0);
        let (n, p) = active_face(&q, &h);
        (deepest.0, deepest.1, n, p)
    } else {
        // 2. Separated (or touching). Between two consecutive crossings of the six face planes
        //    every coordinate stays on one side of its slab, so the squared distance is a
        //    quadratic in s there: minimise it in closed form on each piece. The crossings
        //    themselves are candidates too (a pierced zero-thickness box gives 0 there).
        let mut closest = (o, outside_distance_sq(&al, &h));
        let mut consider_outside = |s: T| {
            let d2 = outside_distance_sq(&local_at(s), &h);
            if d2 < closest.1 {
                closest = (s, d2);
            }
        };
        let crossing = |(alpha, beta): (T, T)| {
            let s = if beta != o { -alpha / beta } else { l };
            if s > o && s < l { s } else { l }
        };
        let [c0, c1, c2, c3, c4, c5] = lines.map(crossing);
        let cuts = [o, c0, c1, c2, c3, c4, c5, l];
        let axes = [(al.x, dl.x, h.x), (al.y, dl.y, h.y), (al.z, dl.z, h.z)];
        for &lo in &cuts {
            consider_outside(lo);
            // The next cut above `lo` (duplicates and the unused crossings, set to 1, are
            // harmless).
            let hi = cuts.iter().fold(l, |m, &c| if c > lo && c < m { c } else { m });
            if !(hi > lo) {
                continue;
            }
            let mid = (lo + hi) * T::of(0.5);
            let (mut quad, mut lin) = (o, o);
            for &(start, slope, half) in &axes {
                let at_mid = start + slope * mid;
                let offset = if at_mid > half {
                    start - half
                } else if at_mid < -half {
                    start + half
                } else {
                    continue;
                };
                quad += slope * slope;
                lin += offset * slope;
            }
            if quad > o {
                consider_outside(real::clamp(-lin / quad, lo, hi));
            }
        }
        let q = local_at(closest.0);
        let p = Vector3::new(
            real::clamp(q.x, -h.x, h.x),
            real::clamp(q.y, -h.y, h.y),
            real::clamp(q.z, -h.z, h.z),
        );
        let v = q - p;
        let scale = max(max(max_abs(&al), max_abs(&bl)), max_abs(&h));
        let n = unit_or_none(&v, tol_length(scale)).unwrap_or_else(|| active_face(&q, &h).0);
        (closest.0, real::sqrt(norm_sq(&v)), n, p)
    };

    let core = lerp(&a.a, &a.b, s);
    let normal = frame.dir_to_world(&normal_local);
    Proximity {
        distance: core_distance - a.radius,
        point_a: core - normal * a.radius,
        point_b: frame.point_to_world(&box_point_local),
        normal,
    }
}

/// Sphere A against oriented box B: signed distance of the centre to the box minus the radius.
pub fn sphere_cuboid<T: Real>(a: &Sphere<T>, b: &Cuboid<T>) -> Proximity<T> {
    capsule_cuboid(&sphere_as_capsule(a), b)
}

/// Oriented box A against half-space B (exact): the signed height of the box's deepest point
/// (its support point against the normal) above the boundary plane. A box face or edge exactly
/// parallel to the plane uses its centre as `point_a`.
pub fn cuboid_halfspace<T: Real>(a: &Cuboid<T>, b: &HalfSpace<T>) -> Proximity<T> {
    let (n, off) = normalised_plane(b);
    let frame = Frame::of(&a.pose);
    let h = half_extents(a);
    let [ax, ay, az] = &frame.axes;
    let pick = |m: T, e: T| {
        if m > T::zero() {
            -e
        } else if m < T::zero() {
            e
        } else {
            T::zero()
        }
    };
    let v = Vector3::new(pick(dot(ax, &n), h.x), pick(dot(ay, &n), h.y), pick(dot(az, &n), h.z));
    let deepest = frame.point_to_world(&v);
    let height = dot(&n, &deepest) - off;
    Proximity { distance: height, point_a: deepest, point_b: deepest - n * height, normal: n }
}

// ---------------------------------------------------------------------------------------------
// Dispatch, pruning, validation.

/// Proximity of any two shapes A and B, or `None` for the unsupported pairs (box-box, and
/// half-space-half-space, whose distance is not defined by a closest pair). The argument order
/// is honoured for every supported pair: the result is always "A relative to B" (swapped
/// internally and [`Proximity::flipped`] back where needed).
pub fn proximity<T: Real>(a: &Shape<T>, b: &Shape<T>) -> Option<Proximity<T>> {
    use Shape::{Capsule as C, Cuboid as B, HalfSpace as H, Sphere as S};
    let p = match (a, b) {
        (C(x), C(y)) => capsule_capsule(x, y),
        (C(x), S(y)) => capsule_sphere(x, y),
        (C(x), B(y)) => capsule_cuboid(x, y),
        (C(x), H(y)) => capsule_halfspace(x, y),
        (S(x), C(y)) => capsule_sphere(y, x).flipped(),
        (S(x), S(y)) => sphere_sphere(x, y),
        (S(x), B(y)) => sphere_cuboid(x, y),
        (S(x), H(y)) => sphere_halfspace(x, y),
        (B(x), C(y)) => capsule_cuboid(y, x).flipped(),
        (B(x), S(y)) => sphere_cuboid(y, x).flipped(),
        (B(x), H(y)) => cuboid_halfspace(x, y),
        (H(x), C(y)) => capsule_halfspace(y, x).flipped(),
        (H(x), S(y)) => sphere_halfspace(y, x).flipped(),
        (H(x), B(y)) => cuboid_halfspace(y, x).flipped(),
        (B(_), B(_)) | (H(_), H(_)) => return None,
    };
    Some(p)
}

/// [`proximity`], for a pair that matters only when nearer than `limit` (m): `None` when the
/// signed distance is not below `limit` (and for the unsupported pairs). Equal to `proximity`
/// filtered by `distance < limit`, bit for bit.
///
/// Cheaper for far pairs of round shapes: once the closest core points are known, a pair whose
/// squared core distance clearly exceeds `(limit + r_a + r_b)²` is refused before the square
/// roots and the normal. "Clearly": with a relative margin of 1e-4 on the square, far above
/// rounding, so a pair kept by the exact test is never refused by the cheap one.
pub fn proximity_within<T: Real>(a: &Shape<T>, b: &Shape<T>, limit: T) -> Option<Proximity<T>> {
    let far_cores = |core_squared: T, ra: T, rb: T| {
        let reach = limit + real::fabs(ra) + real::fabs(rb);
        reach > T::zero() && core_squared > reach * reach * T::of(1.0001)
    };
    let p = match (a, b) {
        (Shape::Capsule(x), Shape::Capsule(y)) => {
            let sc = closest_points_segments(&x.a, &x.b, &y.a, &y.b);
            if far_cores(sc.distance_squared, x.radius, y.radius) {
                return None;
            }
            capsule_capsule_from(x, y, &sc)
        }
        (Shape::Capsule(x), Shape::Sphere(y)) => {
            let (_, c1) = closest_point_segment(&y.center, &x.a, &x.b);
            if far_cores(norm_sq(&(c1 - y.center)), x.radius, y.radius) {
                return None;
            }
            capsule_sphere_from(x, y, &c1)
        }
        (Shape::Capsule(x), Shape::Cuboid(y)) => {
            if capsule_beyond_face(x, y, limit) {
                return None;
            }
            capsule_cuboid(x, y)
        }
        (Shape::Cuboid(x), Shape::Capsule(y)) => {
            if capsule_beyond_face(y, x, limit) {
                return None;
            }
            capsule_cuboid(y, x).flipped()
        }
        _ => proximity(a, b)?,
    };
    (p.distance < limit).then_some(p)
}

/// The whole core of capsule `a` lies beyond one face plane of box `b` by clearly more than
/// `limit` plus the radius: then the capsule is at least `limit` from the box (the face's
/// outward normal separates them), found with two point transforms instead of
/// [`capsule_cuboid`]'s full search. The same 1e-4 relative margin as in
/// [`proximity_within`].
fn capsule_beyond_face<T: Real>(a: &Capsule<T>, b: &Cuboid<T>, limit: T) -> bool {
    let frame = Frame::of(&b.pose);
    let (al, bl) = (frame.to_local(&a.a), frame.to_local(&a.b));
    let h = half_extents(b);
    let reach = (limit + real::fabs(a.radius)) * T::of(1.0001);
    if !(reach > T::zero()) {
        return false;
    }
    let beyond = |p: T, q: T, half: T| {
        let wall = half + reach;
        (p > wall && q > wall) || (p < -wall && q < -wall)
    };
    beyond(al.x, bl.x, h.x) || beyond(al.y, bl.y, h.y) || beyond(al.z, bl.z, h.z)
}

/// A sphere containing the shape, for cheap pruning (`None` for a half-space). The radius is
/// inflated by a few ulps of the shape's size and position so that rounding never makes it too
/// small.
pub fn bounding_sphere<T: Real>(shape: &Shape<T>) -> Option<Sphere<T>> {
    let (center, radius) = match shape {
        Shape::Capsule(c) => {
            let center = (c.a + c.b) * T::of(0.5);
            (center, real::sqrt(norm_sq(&(c.b - c.a))) * T::of(0.5) + real::abs(c.radius))
        }
        Shape::Sphere(s) => (s.center, real::abs(s.radius)),
        Shape::Cuboid(b) => (b.pose.translation.vector, real::sqrt(norm_sq(&half_extents(b)))),
        Shape::HalfSpace(_) => return None,
    };
    let slack = T::of(8.0) * T::EPSILON * (radius + max_abs(&center));
    Some(Sphere { center, radius: radius + slack })
}

#[inline]
fn vec_finite<T: Real>(v: &Vector3<T>) -> bool {
    v.iter().all(|&x| real::is_finite(x))
}

#[inline]
fn vec_within<T: Real>(v: &Vector3<T>, bound: T) -> bool {
    v.iter().all(|&x| real::abs(x) <= bound)
}

impl<T: Real> Shape<T> {
    /// True when every number is finite, radii and half extents are `>= 0` and a half-space
    /// normal is non-zero. Check this before trusting a query's output.
    pub fn is_finite(&self) -> bool {
        let nonneg = |x: T| real::is_finite(x) && x >= T::zero();
        match self {
            Shape::Capsule(c) => vec_finite(&c.a) && vec_finite(&c.b) && nonneg(c.radius),
            Shape::Sphere(s) => vec_finite(&s.center) && nonneg(s.radius),
            Shape::Cuboid(b) => {
                marc_ik::pose::pose_is_finite(&b.pose) && b.half_extents.iter().all(|&x| nonneg(x))
            }
            Shape::HalfSpace(h) => {
                vec_finite(&h.normal) && real::is_finite(h.offset) && norm_sq(&h.normal) > tiny_sq()
            }
        }
    }

    /// [`Shape::is_finite`], and every coordinate, radius, extent and offset within
    /// ±[`MAX_COORDINATE`], a box rotation orthonormal to 1e-4 per entry of `RᵀR - I` and a
    /// half-space normal of length within 1e-4 of 1. For such shapes every query returns finite
    /// numbers and a unit normal.
    pub fn is_valid(&self) -> bool {
        if !self.is_finite() {
            return false;
        }
        let bound = T::of(MAX_COORDINATE);
        let tol = T::of(1.0e-4);
        match self {
            Shape::Capsule(c) => vec_within(&c.a, bound) && vec_within(&c.b, bound) && c.radius <= bound,
            Shape::Sphere(s) => vec_within(&s.center, bound) && s.radius <= bound,
            Shape::Cuboid(b) => {
                let f = Frame::of(&b.pose);
                let [x, y, z] = &f.axes;
                let (o, l) = (T::zero(), T::one());
                let gram = [
                    (dot(x, x), l),
                    (dot(y, y), l),
                    (dot(z, z), l),
                    (dot(x, y), o),
                    (dot(x, z), o),
                    (dot(y, z), o),
                ];
                vec_within(&f.origin, bound)
                    && vec_within(&b.half_extents, bound)
                    && gram.iter().all(|&(g, want)| real::abs(g - want) <= tol)
            }
            Shape::HalfSpace(h) => {
                real::abs(h.offset) <= bound && real::abs(real::sqrt(norm_sq(&h.normal)) - T::one()) <= tol
            }
        }
    }
}
