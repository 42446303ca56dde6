//! The rasteriser behind [`super::render_view`] and [`super::render`]: orthographic ray casting
//! per pixel with a depth buffer, rims, silhouette outlines, lines, markers, the grid, the scale
//! bar and bitmap text.
//!
//! Every item is first validated into a [`Prim`] (finite, bounded pose and positive size) or
//! dropped, so nothing below meets a NaN: all the arithmetic after that works on numbers below
//! [`MAX_COORD_M`] and scales below [`MAX_PIXELS_PER_METRE`], and float-to-int casts saturate.

use marc_ik::Pose;
use nalgebra::{Matrix3, Vector3};

use super::font::{self, ADVANCE, GLYPH_H, GLYPH_W, LINE_H};
use super::gif::{MAX_COLORS, Palette};
use super::{Drawing, Image, Item, MAX_SIDE_PX, MIN_VIEW_SIDE_PX, RenderOptions, Rgb, View};
use crate::robot::Geometry;

/// Gap between the two views in [`render`], px.
pub(crate) const VIEW_GAP_PX: u32 = 8;
/// Height of [`render`]'s title strip (two lines of text at scale 2 and a rule), px.
pub(crate) const TITLE_STRIP_PX: u32 = 52;
/// Largest margin kept free around the fitted scene, px (room for the scale bar and markers).
const MARGIN_PX: f64 = 40.0;
/// Largest coordinate or size magnitude drawn, m: beyond it an item is skipped, so one stray
/// value cannot shrink the whole scene to a dot (10 km is far outside any construction site).
const MAX_COORD_M: f64 = 1.0e4;
/// Largest rotation-matrix entry accepted (a rotation has entries in [-1, 1]; slack for rounding).
const MAX_ROTATION_ENTRY: f64 = 1.5;
/// Smallest scale, px/m: a floor for the fit, which cannot go lower with coordinates bounded.
const MIN_PIXELS_PER_METRE: f64 = 1.0e-6;
/// Largest scale, px/m (0.01 mm a pixel): keeps pixel coordinates of any accepted point, at
/// most 1e9 px, far inside `i64` and grid loops short.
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
/// Grid lines closer than this are not drawn, px (they would fill the view).
const MIN_GRID_SPACING_PX: f64 = 4.0;
/// Metre lines get coordinate labels only this far apart or more, px (else they would collide).
const MIN_LABELLED_METRE_PX: f64 = 40.0;
/// Thickness of segments, px.
const SEGMENT_PX: i64 = 2;
/// Largest marker ring radius, px.
const MAX_MARKER_PX: u32 = 256;

/// Clamps a requested view side to what the renderer produces.
fn clamp_side(px: u32, max: u32) -> u32 {
    px.clamp(MIN_VIEW_SIDE_PX, max.max(MIN_VIEW_SIDE_PX))
}

/// Margin around the fitted scene in a `width` × `height` px view, px: [`MARGIN_PX`], or an
/// eighth of the smaller side in a small view.
fn margin_for(width: u32, height: u32) -> f64 {
    (f64::from(width.min(height)) / 8.0).min(MARGIN_PX)
}

/// Linear blend from `a` (t = 0) to `b` (t = 1).
fn blend(a: Rgb, b: Rgb, t: f64) -> Rgb {
    let mix =
        |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * t).round().clamp(0.0, 255.0) as u8;
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// `c` scaled by `f` (0 = black, 1 = `c`).
fn scaled(c: Rgb, f: f64) -> Rgb {
    blend(Rgb(0, 0, 0), c, f.clamp(0.0, 1.0))
}

/// Text and line colour that contrasts with `background`.
fn ink_for(background: Rgb) -> Rgb {
    let luma =
        0.299 * f64::from(background.0) + 0.587 * f64::from(background.1) + 0.114 * f64::from(background.2);
    if luma > 128.0 { Rgb(40, 40, 40) } else { Rgb(225, 225, 225) }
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
struct Placed {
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
enum Prim {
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
    fn of(item: &Item) -> Option<Self> {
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
struct Camera {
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
    fn new(view: View, centre: Vector3<f64>, scale: f64, width: u32, height: u32) -> Self {
        // Both right-handed: right = dir × up.
        let (right, up, dir) = match view {
            View::Top => (Vector3::x(), Vector3::y(), -Vector3::z()),
            View::Side => (Vector3::x(), Vector3::z(), Vector3::y()),
        };
        Self { right, up, dir, centre, scale, centre_px: (f64::from(width) * 0.5, f64::from(height) * 0.5) }
    }

    fn project(&self, p: &Vector3<f64>) -> (f64, f64) {
        let q = p - self.centre;
        (self.centre_px.0 + q.dot(&self.right) * self.scale, self.centre_px.1 - q.dot(&self.up) * self.scale)
    }

    /// The world coordinate along `right` at continuous image column `x`, m.
    fn right_at(&self, x: f64) -> f64 {
        self.centre.dot(&self.right) + (x - self.centre_px.0) / self.scale
    }

    /// The world coordinate along `up` at continuous image row `y`, m.
    fn up_at(&self, y: f64) -> f64 {
        self.centre.dot(&self.up) - (y - self.centre_px.1) / self.scale
    }

    /// Continuous column of world coordinate `s` along `right`.
    fn column_of(&self, s: f64) -> f64 {
        self.centre_px.0 + (s - self.centre.dot(&self.right)) * self.scale
    }

    /// Continuous row of world coordinate `t` along `up`.
    fn row_of(&self, t: f64) -> f64 {
        self.centre_px.1 - (t - self.centre.dot(&self.up)) * self.scale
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
fn fit(prims: &[Prim], options: &RenderOptions, width: u32, height: u32) -> (Vector3<f64>, f64) {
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
    let margin = margin_for(width, height);
    let avail_w = (f64::from(width) - 2.0 * margin).max(1.0);
    let avail_h = (f64::from(height) - 2.0 * margin).max(1.0);
    // x is horizontal in both views, y and z vertical in one each: one scale fits both.
    let scale = preferred.min(avail_w / extent.x).min(avail_h / extent.y).min(avail_h / extent.z);
    (centre, scale.clamp(MIN_PIXELS_PER_METRE, MAX_PIXELS_PER_METRE))
}

/// See [`super::gif_palette`].
pub(crate) fn gif_palette(drawing: &Drawing, options: &RenderOptions) -> Palette {
    let background = options.background;
    let ink = ink_for(background);
    // The flat colours: the background, text, grid, ground line, labels and view frames, then
    // outlines, segments and markers.
    let mut flat = vec![background, ink];
    flat.extend([0.07, 0.16, 0.3, 0.45, 0.5].map(|t| blend(background, ink, t)));
    let mut solids: Vec<Rgb> = Vec::new();
    for item in &drawing.items {
        match item {
            Item::Solid { color, .. } => {
                if !solids.contains(color) {
                    solids.push(*color);
                }
            }
            Item::Outline { color, .. } | Item::Marker { color, .. } | Item::Segment { color, .. } => {
                flat.push(*color);
            }
        }
    }
    let mut colors = Palette::new(&flat).colors().to_vec();
    // Faces square to the world axes (tables, the base, most boxes) get one of a few shades
    // in either view: those exactly, and their rims.
    let mut face_shades: Vec<f64> = Vec::new();
    for view in [View::Top, View::Side] {
        let light = Camera::new(view, Vector3::zeros(), 1.0, MIN_VIEW_SIDE_PX, MIN_VIEW_SIDE_PX).light();
        for axis in [Vector3::x(), Vector3::y(), Vector3::z()] {
            for normal in [axis, -axis] {
                let f = AMBIENT + (1.0 - AMBIENT) * normal.dot(&light).max(0.0);
                if !face_shades.contains(&f) {
                    face_shades.push(f);
                }
            }
        }
    }
    let exact: Vec<Rgb> = solids
        .iter()
        .flat_map(|&c| face_shades.iter().map(move |&f| scaled(c, f)))
        .flat_map(|shade| [shade, scaled(shade, RIM_SHADE)])
        .collect();
    colors = Palette::new(&[colors, exact].concat()).colors().to_vec();
    // The rest: per solid colour, an even ramp of lit shades (AMBIENT to full) and a shorter
    // one of rim shades.
    let room = MAX_COLORS.saturating_sub(colors.len());
    let per = if solids.is_empty() { 0 } else { (room / solids.len()).min(64) };
    if per >= 2 {
        let rims = per / 4;
        let lit = per - rims;
        let ramp = |n: usize, lo: f64, hi: f64| {
            (0..n).map(move |k| if n == 1 { hi } else { lo + (hi - lo) * k as f64 / (n - 1) as f64 })
        };
        for &c in &solids {
            colors.extend(ramp(lit, AMBIENT, 1.0).map(|f| scaled(c, f)));
            colors.extend(ramp(rims, AMBIENT * RIM_SHADE, RIM_SHADE).map(|f| scaled(c, f)));
        }
    }
    Palette::new(&colors)
}

/// See [`super::render_view`].
pub(crate) fn render_view(drawing: &Drawing, view: View, options: &RenderOptions) -> Image {
    let width = clamp_side(options.view_width_px, MAX_SIDE_PX);
    let height = clamp_side(options.view_height_px, MAX_SIDE_PX);
    let prims: Vec<Prim> = drawing.items.iter().filter_map(Prim::of).collect();
    let (centre, scale) = fit(&prims, options, width, height);
    let cam = Camera::new(view, centre, scale, width, height);
    let background = options.background;
    let ink = ink_for(background);

    let mut image = Image::new(width, height, background);
    draw_grid(&mut image, &cam, view, background, ink);
    draw_solids(&mut image, &cam, &prims);

    for prim in &prims {
        if let Prim::Outline(placed, color) = prim {
            draw_outline(&mut image, &cam, placed, *color);
        }
    }
    // Segments before markers: a target stays visible where a path ends on it.
    for prim in &prims {
        if let Prim::Segment(a, b, color) = prim {
            draw_line(&mut image, cam.project(a), cam.project(b), SEGMENT_PX, *color);
        }
    }
    for prim in &prims {
        if let Prim::Marker(at, color, radius) = prim {
            draw_marker(&mut image, cam.project(at), *radius, *color, background);
        }
    }
    draw_scale_bar(&mut image, &cam, margin_for(width, height), ink);
    image
}

/// The 0.1 m grid (a stronger line every metre) and, in the side view, the ground z = 0.
fn draw_grid(image: &mut Image, cam: &Camera, view: View, background: Rgb, ink: Rgb) {
    let minor = blend(background, ink, 0.07);
    let major = blend(background, ink, 0.16);
    let (w, h) = (image.width, image.height);
    for (step, color, every) in [(0.1, minor, 1), (1.0, major, 10)] {
        if step * cam.scale < MIN_GRID_SPACING_PX {
            continue;
        }
        // Grid index m is the coordinate in tenths of a metre, so lines sit on exact multiples.
        let tenths = |v: f64| v * 10.0;
        let (s0, s1) = (cam.right_at(0.0), cam.right_at(f64::from(w)));
        for m in (tenths(s0).ceil() as i64)..=(tenths(s1).floor() as i64) {
            if m.rem_euclid(every) == 0 {
                let x = cam.column_of(m as f64 / 10.0).floor() as i64;
                fill_rect(image, x, 0, 1, i64::from(h), color);
            }
        }
        let (t0, t1) = (cam.up_at(f64::from(h)), cam.up_at(0.0));
        for m in (tenths(t0).ceil() as i64)..=(tenths(t1).floor() as i64) {
            if m.rem_euclid(every) == 0 {
                let y = cam.row_of(m as f64 / 10.0).floor() as i64;
                fill_rect(image, 0, y, i64::from(w), 1, color);
            }
        }
    }
    if view == View::Side {
        let y = cam.row_of(0.0).floor() as i64;
        fill_rect(image, 0, y, i64::from(w), 2, blend(background, ink, 0.45));
    }
    // Coordinates of the metre lines along the top and left edges, so positions can be read off.
    if cam.scale >= MIN_LABELLED_METRE_PX {
        let label = blend(background, ink, 0.5);
        let (horizontal, vertical) = match view {
            View::Top => ('x', 'y'),
            View::Side => ('x', 'z'),
        };
        let (s0, s1) = (cam.right_at(0.0), cam.right_at(f64::from(w)));
        for m in (s0.ceil() as i64)..=(s1.floor() as i64) {
            let x = cam.column_of(m as f64).floor() as i64;
            draw_text(image, x + 3, 3, &format!("{horizontal}={m}"), 1, label);
        }
        let (t0, t1) = (cam.up_at(f64::from(h)), cam.up_at(0.0));
        for m in (t0.ceil() as i64)..=(t1.floor() as i64) {
            let y = cam.row_of(m as f64).floor() as i64;
            draw_text(image, 3, y - i64::from(LINE_H) - 1, &format!("{vertical}={m}"), 1, label);
        }
    }
}

/// Shaded solids with hidden surfaces removed, then a dark rim where a solid stands in front of
/// the background or of another solid farther away.
fn draw_solids(image: &mut Image, cam: &Camera, prims: &[Prim]) {
    let (w, h) = (image.width, image.height);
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
            image.set(x, y, scaled(*color, AMBIENT + (1.0 - AMBIENT) * lambert));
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
        if let Some(c) = image.pixel(x as u32, y as u32) {
            image.set(x as i64, y as i64, scaled(c, RIM_SHADE));
        }
    }
}

/// The silhouette of `placed`: a 2 px line straddling the boundary of its coverage.
fn draw_outline(image: &mut Image, cam: &Camera, placed: &Placed, color: Rgb) {
    let rect = Rect::around(cam, placed.bounds(), 3, image.width, image.height);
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
                image.set(rect.x0 + x, rect.y0 + y, color);
            }
        }
    }
}

/// Fills the `w` × `h` rectangle at (`x`, `y`), clipped to the image.
pub(crate) fn fill_rect(image: &mut Image, x: i64, y: i64, w: i64, h: i64, color: Rgb) {
    let (x0, y0) = (x.max(0), y.max(0));
    let x1 = x.saturating_add(w).min(i64::from(image.width));
    let y1 = y.saturating_add(h).min(i64::from(image.height));
    for py in y0..y1 {
        for px in x0..x1 {
            image.set(px, py, color);
        }
    }
}

/// A line `thickness` px wide between two continuous pixel positions, clipped to the image
/// first (Liang-Barsky) so a line to a far point costs no more than one across the view.
pub(crate) fn draw_line(image: &mut Image, a: (f64, f64), b: (f64, f64), thickness: i64, color: Rgb) {
    let pad = thickness as f64;
    let (xmin, ymin) = (-pad, -pad);
    let (xmax, ymax) = (f64::from(image.width) + pad, f64::from(image.height) + pad);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0 - xmin), (dx, xmax - a.0), (-dy, a.1 - ymin), (dy, ymax - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if !(t0 <= t1) {
        return;
    }
    let (ax, ay) = (a.0 + dx * t0, a.1 + dy * t0);
    let (bx, by) = (a.0 + dx * t1, a.1 + dy * t1);
    let steps = (bx - ax).abs().max((by - ay).abs()).ceil().max(1.0) as i64;
    // The brush covers the `thickness` pixels whose centres are nearest the point.
    let offset = thickness as f64 * 0.5;
    for i in 0..=steps {
        let t = i as f64 / steps as f64;
        let (x, y) = (ax + (bx - ax) * t, ay + (by - ay) * t);
        fill_rect(
            image,
            (x - offset + 0.5).floor() as i64,
            (y - offset + 0.5).floor() as i64,
            thickness,
            thickness,
            color,
        );
    }
}

/// A target marker: a ring of `radius` px and a cross through it, centred on the pixel that
/// holds the point, with a one-pixel `halo` around every stroke so it reads on any solid.
fn draw_marker(image: &mut Image, at: (f64, f64), radius: u32, color: Rgb, halo: Rgb) {
    let (cx, cy) = (at.0.floor() as i64, at.1.floor() as i64);
    let r = i64::from(radius);
    let arm = r + r / 2 + 2;
    let mut strokes = Vec::new();
    for dy in -r - 1..=r + 1 {
        for dx in -r - 1..=r + 1 {
            let d = ((dx * dx + dy * dy) as f64).sqrt();
            if (d - r as f64).abs() < 0.75 {
                strokes.push((dx, dy));
            }
        }
    }
    for i in -arm..=arm {
        strokes.push((i, 0));
        strokes.push((0, i));
    }
    for &(dx, dy) in &strokes {
        fill_rect(image, cx + dx - 1, cy + dy - 1, 3, 3, halo);
    }
    for &(dx, dy) in &strokes {
        image.set(cx + dx, cy + dy, color);
    }
}

/// A length from the 1-2-5 sequence, `mantissa · 10^exponent` m.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Nice {
    mantissa: u32,
    exponent: i32,
}

impl Nice {
    fn metres(self) -> f64 {
        // Repeated exact steps rather than powi, whose last bit may differ between targets.
        let mut v = f64::from(self.mantissa);
        for _ in 0..self.exponent.max(0) {
            v *= 10.0;
        }
        for _ in 0..(-self.exponent).max(0) {
            v /= 10.0;
        }
        v
    }

    fn larger(self) -> Self {
        match self.mantissa {
            1 => Self { mantissa: 2, ..self },
            2 => Self { mantissa: 5, ..self },
            _ => Self { mantissa: 1, exponent: self.exponent + 1 },
        }
    }

    fn smaller(self) -> Self {
        match self.mantissa {
            5 => Self { mantissa: 2, ..self },
            2 => Self { mantissa: 1, ..self },
            _ => Self { mantissa: 5, exponent: self.exponent - 1 },
        }
    }
}

/// A scale bar in the bottom-left margin: 1 m where it fits, else the nearest 1-2-5 length.
fn draw_scale_bar(image: &mut Image, cam: &Camera, margin: f64, ink: Rgb) {
    const MIN_BAR_PX: f64 = 20.0;
    let label_room = f64::from(ADVANCE * 2 * 8);
    let max_bar = (f64::from(image.width) - 2.0 * margin - label_room).max(MIN_BAR_PX);
    let mut bar = Nice { mantissa: 1, exponent: 0 };
    // Bounded loops: the scale is clamped, so a few dozen steps reach any length.
    for _ in 0..40 {
        if bar.metres() * cam.scale <= max_bar {
            break;
        }
        bar = bar.smaller();
    }
    for _ in 0..40 {
        if bar.metres() * cam.scale >= MIN_BAR_PX {
            break;
        }
        bar = bar.larger();
    }
    let len = (bar.metres() * cam.scale).round() as i64;
    let x0 = margin.round() as i64;
    let y = (f64::from(image.height) - margin * 0.5).round() as i64;
    fill_rect(image, x0, y - 1, len, 3, ink);
    fill_rect(image, x0, y - 5, 2, 11, ink);
    fill_rect(image, x0 + len - 2, y - 5, 2, 11, ink);
    let label = format!("{} m", bar.metres());
    draw_text(image, x0 + len + 8, y - i64::from(GLYPH_H), &label, 2, ink);
}

/// Width of `text` drawn at `scale`, px.
pub(crate) fn text_width(text: &str, scale: u32) -> i64 {
    let n = text.chars().count() as i64;
    (n * i64::from(ADVANCE) - 1).max(0) * i64::from(scale)
}

/// Draws `text` with its top-left corner at (`x`, `y`), each font pixel `scale` px square.
/// Stops at the right edge, so a very long title costs no more than a full line.
pub(crate) fn draw_text(image: &mut Image, x: i64, y: i64, text: &str, scale: u32, color: Rgb) {
    let s = i64::from(scale.max(1));
    let mut pen = x;
    for c in text.chars() {
        if pen >= i64::from(image.width) {
            break;
        }
        let (rows, drop) = font::glyph(c);
        let top = y + i64::from(drop) * s;
        for (row, bits) in rows.iter().enumerate() {
            for col in 0..GLYPH_W {
                if bits & (1 << (GLYPH_W - 1 - col)) != 0 {
                    fill_rect(image, pen + i64::from(col) * s, top + row as i64 * s, s, s, color);
                }
            }
        }
        pen += i64::from(ADVANCE) * s;
    }
}

/// See [`super::render`].
pub(crate) fn render(drawing: &Drawing, options: &RenderOptions) -> Image {
    let view_w = clamp_side(options.view_width_px, (MAX_SIDE_PX - VIEW_GAP_PX) / 2);
    let view_h = clamp_side(options.view_height_px, MAX_SIDE_PX - TITLE_STRIP_PX);
    let options = RenderOptions { view_width_px: view_w, view_height_px: view_h, ..*options };
    let top = render_view(drawing, View::Top, &options);
    let side = render_view(drawing, View::Side, &options);

    let background = options.background;
    let ink = ink_for(background);
    let mut image = Image::new(2 * view_w + VIEW_GAP_PX, TITLE_STRIP_PX + view_h, background);
    let strip = i64::from(TITLE_STRIP_PX);
    // The gap and a rule under the strip frame the two views.
    let frame = blend(background, ink, 0.3);
    let (total_w, total_h) = (i64::from(image.width), i64::from(image.height));
    fill_rect(&mut image, i64::from(view_w), 0, i64::from(VIEW_GAP_PX), total_h, frame);
    fill_rect(&mut image, 0, strip - 2, total_w, 2, frame);
    image.blit(&top, 0, strip);
    image.blit(&side, i64::from(view_w + VIEW_GAP_PX), strip);

    let line_h = i64::from(LINE_H) * 2;
    draw_text(&mut image, 8, 4, &drawing.title, 2, ink);
    for (view, x0) in [(View::Top, 0), (View::Side, i64::from(view_w + VIEW_GAP_PX))] {
        let label = view.label();
        // Centred over the view, unless it is too narrow for that.
        let x = x0 + ((i64::from(view_w) - text_width(label, 2)) / 2).max(8);
        draw_text(&mut image, x, 4 + line_h + 6, label, 2, ink);
    }
    image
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

    #[test]
    fn scale_bar_lengths_follow_1_2_5() {
        let one = Nice { mantissa: 1, exponent: 0 };
        assert_eq!(one.smaller().metres(), 0.5);
        assert_eq!(one.smaller().smaller().smaller().metres(), 0.1);
        assert_eq!(one.larger().larger().larger().metres(), 10.0);
        assert_eq!(format!("{}", one.smaller().smaller().metres()), "0.2");
    }
}
