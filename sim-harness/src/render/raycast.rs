//! The solids of a view, by orthographic ray casting: one ray per pixel against every solid
//! analytically (box slabs, spheres, cylinders with caps, capsules as a cylinder and two
//! spheres), the nearest hit kept in a depth buffer and shaded with a fixed light (Lambert plus
//! ambient), a dark rim where a solid stands in front of something else, and collision outlines
//! as the silhouette of their coverage. No 2D drawing crate removes hidden surfaces of
//! interpenetrating solids exactly; this does, in about 400 lines.
//!
//! Every item is first validated into a [`Prim`] (finite, bounded pose and positive size) or
//! dropped, so nothing below meets a NaN: all the arithmetic after that works on numbers below
//! [`MAX_COORD_M`] and scales below [`MAX_PIXELS_PER_METRE`], and float-to-int casts saturate.

use marc_ik::Pose;
use nalgebra::{Matrix3, Vector3};

use super::{Image, Item, RenderOptions, Rgb, View};
use crate::robot::Geometry;

/// Largest coordinate or size magnitude drawn, m: beyond it an item is skipped, so one stray
/// value cannot shrink the whole scene to a dot (10 km is far outside any construction site).
const MAX_COORD_M: f64 = 1.0e4;
/// Largest rotation-matrix entry accepted (a rotation has entries in [-1, 1]; slack for rounding).
const MAX_ROTATION_ENTRY: f64 = 1.5;
/// Smallest scale, px/m: a floor for the fit, which cannot go lower with coordinates bounded.
const MIN_PIXELS_PER_METRE: f64 = 1.0e-6;
/// Largest scale, px/m (0.01 mm a pixel): keeps pixel coordinates of any accepted point, at
/// most 1e9 px, far inside `i64`.
const MAX_PIXELS_PER_METRE: f64 = 1.0e5;
/// Smallest extent the fit divides by, m (a single point would otherwise ask for infinite zoom).
const MIN_EXTENT_M: f64 = 1.0e-3;
/// Shading: the share of a solid's colour that does not depend on the light.
const AMBIENT: f64 = 0.35;
/// Brightness of a solid's rim where it stands in front of something else.
const RIM_SHADE: f64 = 0.55;
/// Depth step that counts as "in front" for the rim, m (coplanar neighbours get no rim).
const RIM_DEPTH_M: f64 = 1.0e-3;
/// Below this a direction component counts as parallel to a slab (dimensionless).
const PARALLEL_EPS: f64 = 1.0e-12;
/// Largest marker ring radius, px.
const MAX_MARKER_PX: u32 = 256;

/// Linear blend from `a` (t = 0) to `b` (t = 1).
pub(crate) fn blend(a: Rgb, b: Rgb, t: f64) -> Rgb {
    let mix =
        |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * t).round().clamp(0.0, 255.0) as u8;
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// `c` scaled by `f` (0 = black, 1 = `c`).
fn scaled(c: Rgb, f: f64) -> Rgb {
    blend(Rgb(0, 0, 0), c, f.clamp(0.0, 1.0))
}

/// A validated primitive shape in its own frame (half sizes, m).
#[derive(Clone, Copy, Debug)]
enum Shape {
    Box { half: Vector3<f64> },
    Cylinder { radius: f64, half: f64 },
    Capsule { radius: f64, half: f64 },
    Sphere { radius: f64 },
}

/// A positive, finite, bounded size.
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0 && x <= MAX_COORD_M
}

impl Shape {
    /// The shape of `geometry`, or `None` where a size is non-positive, non-finite or absurd.
    fn of(geometry: &Geometry) -> Option<Self> {
        match *geometry {
            Geometry::Box { size } if size.iter().all(|&s| positive(s)) => {
                Some(Self::Box { half: Vector3::new(size[0], size[1], size[2]) * 0.5 })
            }
            Geometry::Cylinder { radius, length } if positive(radius) && positive(length) => {
                Some(Self::Cylinder { radius, half: length * 0.5 })
            }
            // A capsule of length 0 is a sphere; still a capsule here.
            Geometry::Capsule { radius, length }
                if positive(radius) && (length == 0.0 || positive(length)) =>
            {
                Some(Self::Capsule { radius, half: length * 0.5 })
            }
            Geometry::Sphere { radius } if positive(radius) => Some(Self::Sphere { radius }),
            _ => None,
        }
    }

    /// Half extents of the shape's bounding box in its own frame, m.
    fn half_extents(&self) -> Vector3<f64> {
        match *self {
            Self::Box { half } => half,
            Self::Cylinder { radius, half } => Vector3::new(radius, radius, half),
            Self::Capsule { radius, half } => Vector3::new(radius, radius, half + radius),
            Self::Sphere { radius } => Vector3::repeat(radius),
        }
    }

    /// Where the line `o + λ d` (own frame) enters the shape: the smallest λ and the outward
    /// normal there (not necessarily unit), or `None` when it misses.
    fn hit(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
        match *self {
            Self::Box { half } => hit_box(o, d, &half),
            Self::Cylinder { radius, half } => hit_cylinder(o, d, radius, half),
            Self::Sphere { radius } => hit_sphere(o, d, &Vector3::zeros(), radius),
            Self::Capsule { radius, half } => {
                // The union of a cylinder and two end spheres: its entry is the earliest of
                // theirs (the cylinder's flat caps lie inside the spheres, so never win).
                let top = hit_sphere(o, d, &Vector3::new(0.0, 0.0, half), radius);
                let bottom = hit_sphere(o, d, &Vector3::new(0.0, 0.0, -half), radius);
                let side = if half > 0.0 { hit_cylinder(o, d, radius, half) } else { None };
                [top, bottom, side].into_iter().flatten().fold(None, |best, h| match best {
                    Some((l, _)) if l <= h.0 => best,
                    _ => Some(h),
                })
            }
        }
    }
}

/// Slab test against the box `|p_i| ≤ half_i`.
fn hit_box(o: &Vector3<f64>, d: &Vector3<f64>, half: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
    let (mut enter, mut exit) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut normal = Vector3::zeros();
    for i in 0..3 {
        if d[i].abs() < PARALLEL_EPS {
            if o[i].abs() > half[i] {
                return None;
            }
            continue;
        }
        let (mut near, mut far) = ((-half[i] - o[i]) / d[i], (half[i] - o[i]) / d[i]);
        // Moving towards +i the line enters through the −i face, and the other way round.
        let mut sign = -1.0;
        if near > far {
            std::mem::swap(&mut near, &mut far);
            sign = 1.0;
        }
        if near > enter {
            enter = near;
            normal = Vector3::zeros();
            normal[i] = sign;
        }
        exit = exit.min(far);
    }
    (enter.is_finite() && enter <= exit).then_some((enter, normal))
}

/// The line against the sphere of `radius` about `centre`.
fn hit_sphere(
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    centre: &Vector3<f64>,
    radius: f64,
) -> Option<(f64, Vector3<f64>)> {
    let oc = o - centre;
    let a = d.dot(d);
    let b = oc.dot(d);
    let c = oc.dot(&oc) - radius * radius;
    let disc = b * b - a * c;
    if !(a > PARALLEL_EPS) || !(disc >= 0.0) {
        return None;
    }
    let lambda = (-b - disc.sqrt()) / a;
    Some((lambda, oc + d * lambda))
}

/// The line against the capped cylinder `x² + y² ≤ radius²`, `|z| ≤ half`.
fn hit_cylinder(o: &Vector3<f64>, d: &Vector3<f64>, radius: f64, half: f64) -> Option<(f64, Vector3<f64>)> {
    let (mut enter, mut exit) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut cap_normal = None;
    let a = d.x * d.x + d.y * d.y;
    let c = o.x * o.x + o.y * o.y - radius * radius;
    if a < PARALLEL_EPS {
        // Along the axis: inside the tube or never.
        if c > 0.0 {
            return None;
        }
    } else {
        let b = o.x * d.x + o.y * d.y;
        let disc = b * b - a * c;
        if !(disc >= 0.0) {
            return None;
        }
        let root = disc.sqrt();
        enter = (-b - root) / a;
        exit = (-b + root) / a;
    }
    if d.z.abs() < PARALLEL_EPS {
        if o.z.abs() > half {
            return None;
        }
    } else {
        let (mut near, mut far) = ((-half - o.z) / d.z, (half - o.z) / d.z);
        let mut sign = -1.0;
        if near > far {
            std::mem::swap(&mut near, &mut far);
            sign = 1.0;
        }
        if near > enter {
            enter = near;
            cap_normal = Some(Vector3::new(0.0, 0.0, sign));
        }
        exit = exit.min(far);
    }
    if !(enter.is_finite() && enter <= exit) {
        return None;
    }
    let normal = cap_normal.unwrap_or_else(|| {
        let p = o + d * enter;
        Vector3::new(p.x, p.y, 0.0)
    });
    Some((enter, normal))
}

/// A validated shape placed in the world.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Placed {
    shape: Shape,
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
}

impl Placed {
    /// `None` for an invalid size, or a pose that is non-finite or farther than [`MAX_COORD_M`].
    fn new(geometry: &Geometry, pose: &Pose<f64>) -> Option<Self> {
        let shape = Shape::of(geometry)?;
        let rotation = *pose.rotation.matrix();
        let translation = pose.translation.vector;
        let finite = translation.iter().all(|t| t.is_finite() && t.abs() <= MAX_COORD_M)
            && rotation.iter().all(|r| r.is_finite() && r.abs() <= MAX_ROTATION_ENTRY);
        finite.then_some(Self { shape, rotation, translation })
    }

    /// World-frame bounding box (min, max), m: exact for boxes, a little loose for round shapes.
    fn bounds(&self) -> (Vector3<f64>, Vector3<f64>) {
        let reach = self.rotation.abs() * self.shape.half_extents();
        (self.translation - reach, self.translation + reach)
    }
}

/// A drawable item after validation.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Prim {
    Solid(Placed, Rgb),
    Outline(Placed, Rgb),
    Marker(Vector3<f64>, Rgb, u32),
    Segment(Vector3<f64>, Vector3<f64>, Rgb),
}

/// A finite point within [`MAX_COORD_M`] of the origin.
fn point(p: &nalgebra::Point3<f64>) -> Option<Vector3<f64>> {
    p.coords.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORD_M).then_some(p.coords)
}

impl Prim {
    pub(crate) fn of(item: &Item) -> Option<Self> {
        match item {
            Item::Solid { geometry, pose, color } => Some(Self::Solid(Placed::new(geometry, pose)?, *color)),
            Item::Outline { geometry, pose, color } => {
                Some(Self::Outline(Placed::new(geometry, pose)?, *color))
            }
            Item::Marker { at, color, radius_px } => {
                Some(Self::Marker(point(at)?, *color, (*radius_px).clamp(1, MAX_MARKER_PX)))
            }
            Item::Segment { a, b, color } => Some(Self::Segment(point(a)?, point(b)?, *color)),
        }
    }

    fn bounds(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Self::Solid(p, _) | Self::Outline(p, _) => p.bounds(),
            Self::Marker(at, _, _) => (*at, *at),
            Self::Segment(a, b, _) => (a.inf(b), a.sup(b)),
        }
    }
}

/// An orthographic camera: world point → continuous pixel coordinates (pixel (x, y) covers
/// [x, x + 1) × [y, y + 1), its centre at + 0.5).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Camera {
    /// World directions of image right, image up and the viewing direction (unit).
    right: Vector3<f64>,
    up: Vector3<f64>,
    dir: Vector3<f64>,
    /// World point at the middle of the view, m.
    centre: Vector3<f64>,
    /// Scale, px/m.
    scale: f64,
    /// The middle of the view, px.
    centre_px: (f64, f64),
}

impl Camera {
    pub(crate) fn new(view: View, centre: Vector3<f64>, scale: f64, width: u32, height: u32) -> Self {
        // Both right-handed: right = dir × up.
        let (right, up, dir) = match view {
            View::Top => (Vector3::x(), Vector3::y(), -Vector3::z()),
            View::Side => (Vector3::x(), Vector3::z(), Vector3::y()),
        };
        Self { right, up, dir, centre, scale, centre_px: (f64::from(width) * 0.5, f64::from(height) * 0.5) }
    }

    pub(crate) fn project(&self, p: &Vector3<f64>) -> (f64, f64) {
        let q = p - self.centre;
        (self.centre_px.0 + q.dot(&self.right) * self.scale, self.centre_px.1 - q.dot(&self.up) * self.scale)
    }

    /// The world coordinate along `right` at continuous image column `x`, m.
    pub(crate) fn right_at(&self, x: f64) -> f64 {
        self.centre.dot(&self.right) + (x - self.centre_px.0) / self.scale
    }

    /// The world coordinate along `up` at continuous image row `y`, m.
    pub(crate) fn up_at(&self, y: f64) -> f64 {
        self.centre.dot(&self.up) - (y - self.centre_px.1) / self.scale
    }

    /// Light direction (towards the light): from the viewer's side, up and to the left, so
    /// faces turned up-left are bright and the three visible faces of a box differ.
    fn light(&self) -> Vector3<f64> {
        (self.right * -0.35 + self.up * 0.55 - self.dir * 0.76).normalize()
    }
}

/// Pixel rectangle `[x0, x1) × [y0, y1)`, clipped to the image.
#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: i64,
    y0: i64,
    x1: i64,
    y1: i64,
}

impl Rect {
    /// The pixels covered by the world box `(min, max)`, grown by `pad` px, clipped to w × h.
    fn around(cam: &Camera, (min, max): (Vector3<f64>, Vector3<f64>), pad: i64, w: u32, h: u32) -> Self {
        let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
        for corner in 0..8 {
            let p = Vector3::new(
                if corner & 1 == 0 { min.x } else { max.x },
                if corner & 2 == 0 { min.y } else { max.y },
                if corner & 4 == 0 { min.z } else { max.z },
            );
            let (x, y) = cam.project(&p);
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
        let clip = |v: f64, max: u32| (v as i64).clamp(0, i64::from(max));
        Self {
            x0: clip(lo.0.floor() - pad as f64, w),
            y0: clip(lo.1.floor() - pad as f64, h),
            x1: clip(hi.0.ceil() + pad as f64, w),
            y1: clip(hi.1.ceil() + pad as f64, h),
        }
    }

    fn width(&self) -> usize {
        (self.x1 - self.x0).max(0) as usize
    }

    fn height(&self) -> usize {
        (self.y1 - self.y0).max(0) as usize
    }
}

/// The view rays of `cam` in `placed`'s own frame: origin at pixel (x, y) is
/// `base + x·step_x + y·step_y`, direction `dir`.
struct LocalRays {
    base: Vector3<f64>,
    step_x: Vector3<f64>,
    step_y: Vector3<f64>,
    dir: Vector3<f64>,
}

impl LocalRays {
    fn new(cam: &Camera, placed: &Placed) -> Self {
        let inv = placed.rotation.transpose();
        // World origin of the ray through the centre of pixel (0, 0), on the plane through
        // `cam.centre` normal to the view; depth is measured from that plane.
        let origin = cam.centre + cam.right * ((0.5 - cam.centre_px.0) / cam.scale)
            - cam.up * ((0.5 - cam.centre_px.1) / cam.scale);
        Self {
            base: inv * (origin - placed.translation),
            step_x: inv * cam.right / cam.scale,
            step_y: -(inv * cam.up) / cam.scale,
            dir: inv * cam.dir,
        }
    }

    fn origin(&self, x: i64, y: i64) -> Vector3<f64> {
        self.base + self.step_x * x as f64 + self.step_y * y as f64
    }
}

/// Calls `f(x, y, hit)` for every pixel of `rect`, row by row, with where the view ray through
/// that pixel enters `placed` (depth along the view from the plane through the view's centre, m,
/// and the normal in `placed`'s frame). A callback rather than a list: a solid filling a
/// 4096 × 4096 view would otherwise need half a gigabyte of hits.
fn for_each_ray(
    cam: &Camera,
    placed: &Placed,
    rect: &Rect,
    mut f: impl FnMut(i64, i64, Option<(f64, Vector3<f64>)>),
) {
    let rays = LocalRays::new(cam, placed);
    for y in rect.y0..rect.y1 {
        for x in rect.x0..rect.x1 {
            f(x, y, placed.shape.hit(&rays.origin(x, y), &rays.dir));
        }
    }
}

/// No solid at this pixel.
const NO_SOLID: u32 = u32::MAX;

/// The scene's fit: the world point at the middle of every view and the common scale, px/m.
pub(crate) fn fit(
    prims: &[Prim],
    options: &RenderOptions,
    width: u32,
    height: u32,
    margin: f64,
) -> (Vector3<f64>, f64) {
    let (mut min, mut max) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for prim in prims {
        let (lo, hi) = prim.bounds();
        min = min.inf(&lo);
        max = max.sup(&hi);
    }
    if prims.is_empty() {
        (min, max) = (Vector3::repeat(-1.0), Vector3::repeat(1.0));
    }
    let centre = (min + max) * 0.5;
    let extent = (max - min).map(|e| e.max(MIN_EXTENT_M));
    let preferred = if options.pixels_per_metre.is_finite() && options.pixels_per_metre > 0.0 {
        options.pixels_per_metre
    } else {
        RenderOptions::DEFAULT_PIXELS_PER_METRE
    };
    let avail_w = (f64::from(width) - 2.0 * margin).max(1.0);
    let avail_h = (f64::from(height) - 2.0 * margin).max(1.0);
    // x is horizontal in both views, y and z vertical in one each: one scale fits both.
    let scale = preferred.min(avail_w / extent.x).min(avail_h / extent.y).min(avail_h / extent.z);
    (centre, scale.clamp(MIN_PIXELS_PER_METRE, MAX_PIXELS_PER_METRE))
}

/// What the ray caster drew over one view's plotting area: the pixels, and which of them it
/// set (the others keep the grid drawn underneath).
pub(crate) struct Layer {
    image: Image,
    drawn: Vec<bool>,
}

impl Layer {
    /// An empty `width` × `height` px layer.
    pub(crate) fn new(width: u32, height: u32, background: Rgb) -> Self {
        let image = Image::new(width, height, background);
        let drawn = vec![false; image.width as usize * image.height as usize];
        Self { image, drawn }
    }

    fn set(&mut self, x: i64, y: i64, color: Rgb) {
        if x < 0 || y < 0 || x >= i64::from(self.image.width) || y >= i64::from(self.image.height) {
            return;
        }
        self.image.set(x, y, color);
        self.drawn[y as usize * self.image.width as usize + x as usize] = true;
    }

    /// Copies the drawn pixels onto `target` with the layer's top-left corner at (`x0`, `y0`).
    pub(crate) fn paint_onto(&self, target: &mut Image, x0: i64, y0: i64) {
        let w = self.image.width as usize;
        for (i, _) in self.drawn.iter().enumerate().filter(|(_, d)| **d) {
            let (x, y) = ((i % w) as u32, (i / w) as u32);
            if let Some(c) = self.image.pixel(x, y) {
                target.set(x0 + i64::from(x), y0 + i64::from(y), c);
            }
        }
    }
}

/// Shaded solids with hidden surfaces removed, then a dark rim where a solid stands in front of
/// the background or of another solid farther away.
pub(crate) fn draw_solids(layer: &mut Layer, cam: &Camera, prims: &[Prim]) {
    let (w, h) = (layer.image.width, layer.image.height);
    let n = w as usize * h as usize;
    let mut depth = vec![f64::INFINITY; n];
    let mut owner = vec![NO_SOLID; n];
    let light = cam.light();
    for (id, prim) in prims.iter().enumerate() {
        let Prim::Solid(placed, color) = prim else { continue };
        let id = u32::try_from(id).unwrap_or(NO_SOLID - 1);
        let rect = Rect::around(cam, placed.bounds(), 2, w, h);
        for_each_ray(cam, placed, &rect, |x, y, hit| {
            let Some((lambda, normal)) = hit else { return };
            let i = y as usize * w as usize + x as usize;
            // Strictly nearer: on a tie the earlier item keeps the pixel (deterministic).
            if !(lambda < depth[i]) {
                return;
            }
            depth[i] = lambda;
            owner[i] = id;
            let world = placed.rotation * normal;
            let norm = world.norm();
            let lambert = if norm > 0.0 { (world.dot(&light) / norm).max(0.0) } else { 0.0 };
            layer.set(x, y, scaled(*color, AMBIENT + (1.0 - AMBIENT) * lambert));
        });
    }
    let mut rims = Vec::new();
    for y in 0..h as usize {
        for x in 0..w as usize {
            let i = y * w as usize + x;
            if owner[i] == NO_SOLID {
                continue;
            }
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < w as usize).then(|| i + 1),
                (y > 0).then(|| i - w as usize),
                (y + 1 < h as usize).then(|| i + w as usize),
            ];
            let rim = neighbours
                .into_iter()
                .flatten()
                .any(|j| owner[j] != owner[i] && (owner[j] == NO_SOLID || depth[j] > depth[i] + RIM_DEPTH_M));
            if rim {
                rims.push((x, y));
            }
        }
    }
    for (x, y) in rims {
        if let Some(c) = layer.image.pixel(x as u32, y as u32) {
            layer.set(x as i64, y as i64, scaled(c, RIM_SHADE));
        }
    }
}

/// The silhouette of `placed`: a 2 px line straddling the boundary of its coverage.
pub(crate) fn draw_outline(layer: &mut Layer, cam: &Camera, placed: &Placed, color: Rgb) {
    let rect = Rect::around(cam, placed.bounds(), 3, layer.image.width, layer.image.height);
    let mut hits = Vec::with_capacity(rect.width() * rect.height());
    for_each_ray(cam, placed, &rect, |_, _, hit| hits.push(hit.is_some()));
    let (rw, rh) = (rect.width() as i64, rect.height() as i64);
    let inside = |x: i64, y: i64| x >= 0 && y >= 0 && x < rw && y < rh && hits[(y * rw + x) as usize];
    for y in 0..rh {
        for x in 0..rw {
            let here = inside(x, y);
            let edge = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                .iter()
                .any(|&(nx, ny)| inside(nx, ny) != here);
            if edge {
                layer.set(rect.x0 + x, rect.y0 + y, color);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn box_slab_test_enters_through_the_facing_face() {
        let half = v(0.5, 1.0, 2.0);
        let (lambda, n) = hit_box(&v(0.0, 0.0, 10.0), &v(0.0, 0.0, -1.0), &half).unwrap();
        assert_eq!((lambda, n), (8.0, v(0.0, 0.0, 1.0)));
        let (lambda, n) = hit_box(&v(-3.0, 0.2, 0.0), &v(1.0, 0.0, 0.0), &half).unwrap();
        assert_eq!((lambda, n), (2.5, v(-1.0, 0.0, 0.0)));
        assert!(hit_box(&v(0.6, 0.0, 10.0), &v(0.0, 0.0, -1.0), &half).is_none());
    }

    #[test]
    fn sphere_and_cylinder_hits_are_on_the_surface() {
        let (lambda, n) = hit_sphere(&v(0.3, 0.0, -5.0), &v(0.0, 0.0, 1.0), &v(0.0, 0.0, 0.0), 0.5).unwrap();
        assert!((lambda - (5.0 - 0.4)).abs() < 1e-12 && (n.norm() - 0.5).abs() < 1e-12);
        // Across the axis: hits the side; along it: hits the cap.
        let (lambda, n) = hit_cylinder(&v(-5.0, 0.0, 0.2), &v(1.0, 0.0, 0.0), 0.5, 1.0).unwrap();
        assert_eq!((lambda, n), (4.5, v(-0.5, 0.0, 0.0)));
        let (lambda, n) = hit_cylinder(&v(0.1, 0.1, 5.0), &v(0.0, 0.0, -1.0), 0.5, 1.0).unwrap();
        assert_eq!((lambda, n), (4.0, v(0.0, 0.0, 1.0)));
        assert!(hit_cylinder(&v(-5.0, 0.0, 1.2), &v(1.0, 0.0, 0.0), 0.5, 1.0).is_none());
        assert!(hit_cylinder(&v(0.6, 0.0, 5.0), &v(0.0, 0.0, -1.0), 0.5, 1.0).is_none());
    }

    #[test]
    fn capsule_is_a_cylinder_with_round_ends() {
        let capsule = Shape::Capsule { radius: 0.5, half: 1.0 };
        // Down the axis: the top of the upper end sphere, 1.5 above the centre.
        let (lambda, _) = capsule.hit(&v(0.0, 0.0, 5.0), &v(0.0, 0.0, -1.0)).unwrap();
        assert!((lambda - 3.5).abs() < 1e-12);
        // Across the middle: the tube.
        let (lambda, n) = capsule.hit(&v(-5.0, 0.0, 0.0), &v(1.0, 0.0, 0.0)).unwrap();
        assert_eq!((lambda, n), (4.5, v(-0.5, 0.0, 0.0)));
        // Past the end spheres' reach: nothing.
        assert!(capsule.hit(&v(-5.0, 0.0, 1.6), &v(1.0, 0.0, 0.0)).is_none());
    }
}
