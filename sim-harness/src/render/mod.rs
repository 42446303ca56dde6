//! Pictures of a scene for people: orthographic top and side views of shaded solids, collision
//! outlines, markers and paths, with axes in metres (what `marc render` and `marc eval --render`
//! produce), and the training curves' line charts ([`curves`]).
//!
//! A [`Drawing`] is a list of [`Item`]s in the world frame (metres; x forward, y left, z up).
//! Each view is a plotters chart whose two axes share one scale (px/m), fitted to the bounding
//! box of every drawable item: plotters draws the axes, ticks, grid and text (with the DejaVu
//! Sans subset shipped in `assets/fonts`), a ray caster of our own (module `raycast`) fills the
//! plotting area with the solids, hidden surfaces removed exactly, shaded with a fixed light so
//! shapes read as 3D, a dark rim where one stands in front of something else, and collision
//! outlines (silhouettes only, so the solid inside stays visible); segments and markers come on
//! top. [`render`] puts the top and side views side by side under a title strip;
//! [`encode_png`] / [`write_png`] (the `png` crate) and [`GifWriter`] (the `gif` crate, an
//! animated GIF with a NeuQuant palette per frame) write them.
//!
//! Rendering is deterministic (plain `f64` arithmetic, one thread, no clock; the same input
//! gives the same bytes) and never panics: items with non-finite or absurd poses or sizes are
//! skipped, sizes and scales are clamped.

pub mod curves;
mod encode;
mod font;
mod raycast;
mod scene;

use marc_ik::Pose;
use nalgebra::Point3;

use crate::robot::Geometry;

pub use encode::{GifWriter, encode_png, write_png};

/// Largest image side produced or encoded, px: beyond it a picture stops being useful and its
/// buffers (3 bytes a pixel plus a depth buffer) stop being small.
pub const MAX_SIDE_PX: u32 = 4096;
/// Smallest view side, px: below it the axes' labels leave no room for the scene.
pub const MIN_VIEW_SIDE_PX: u32 = 160;

/// Why a picture could not be drawn: the drawing library's report (with an in-memory canvas
/// and the shipped font, in practice never).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DrawError(String);

impl DrawError {
    pub(crate) fn new(message: String) -> Self {
        Self(message)
    }
}

impl std::fmt::Display for DrawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "drawing failed: {}", self.0)
    }
}

impl std::error::Error for DrawError {}

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>> for DrawError {
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> Self {
        Self(e.to_string())
    }
}

/// An 8-bit sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// One thing to draw, in the world frame (metres).
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// A shaded solid. Hidden surfaces are removed: what is nearer the viewer wins.
    Solid {
        /// The shape, in its own frame (see [`Geometry`] for the conventions).
        geometry: Geometry,
        /// The shape's frame in the world.
        pose: Pose<f64>,
        /// Base colour; faces turned from the light are darker.
        color: Rgb,
    },
    /// A see-through outline of a shape (used for collision capsules): drawn as its silhouette
    /// edge only, on top of solids.
    Outline {
        /// The shape, in its own frame.
        geometry: Geometry,
        /// The shape's frame in the world.
        pose: Pose<f64>,
        /// Line colour.
        color: Rgb,
    },
    /// A target or point of interest: a small cross/ring marker drawn on top.
    Marker {
        /// The point, m.
        at: Point3<f64>,
        /// Colour.
        color: Rgb,
        /// Ring radius, px (clamped to 1 ..= 256).
        radius_px: u32,
    },
    /// A line segment in 3D (e.g. a planned waypoint path), drawn on top.
    Segment {
        /// One end, m.
        a: Point3<f64>,
        /// The other end, m.
        b: Point3<f64>,
        /// Colour.
        color: Rgb,
    },
}

/// A scene to draw: items in drawing order (later markers and segments on top of earlier
/// ones; solids by depth) and a title for [`render`]'s title strip.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawing {
    /// What to draw.
    pub items: Vec<Item>,
    /// Printed in the title strip; control characters show as `?`, characters the font lacks as
    /// its empty box.
    pub title: String,
}

/// How big to draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Preferred scale, px per metre: used when the scene fits in the view at this scale, reduced
    /// (the same in both views) when it does not. A fixed preference keeps pictures of one task
    /// comparable. Non-finite or non-positive values mean the default.
    pub pixels_per_metre: f64,
    /// Width of one view, px (clamped to [`MIN_VIEW_SIDE_PX`] ..= [`MAX_SIDE_PX`]; [`render`]
    /// also keeps two views and the gap within [`MAX_SIDE_PX`]).
    pub view_width_px: u32,
    /// Height of one view, px (clamped like the width).
    pub view_height_px: u32,
    /// Background colour; grid, axes and text are derived from it so they contrast.
    pub background: Rgb,
}

impl RenderOptions {
    /// Default scale, px/m: a 2.4 m × 1.6 m window at the default view size, about the reach of
    /// the robot's two arms over a table.
    pub const DEFAULT_PIXELS_PER_METRE: f64 = 300.0;
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            pixels_per_metre: Self::DEFAULT_PIXELS_PER_METRE,
            view_width_px: 720,
            view_height_px: 480,
            background: Rgb(246, 246, 242),
        }
    }
}

/// An 8-bit RGB raster: row-major, top row first, three bytes a pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `3 * width * height` bytes: R, G, B of pixel (0, 0), then (1, 0), ...
    pub rgb: Vec<u8>,
}

impl Image {
    /// An image of `width` × `height` px filled with `fill` (sides clamped to [`MAX_SIDE_PX`]).
    pub fn new(width: u32, height: u32, fill: Rgb) -> Self {
        let (width, height) = (width.min(MAX_SIDE_PX), height.min(MAX_SIDE_PX));
        let rgb = [fill.0, fill.1, fill.2].repeat(width as usize * height as usize);
        Self { width, height, rgb }
    }

    /// The colour at column `x`, row `y` (row 0 on top), or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<Rgb> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        self.rgb.get(i..i + 3).map(|p| Rgb(p[0], p[1], p[2]))
    }

    /// Sets the colour at (`x`, `y`); does nothing outside the image, so callers can clip lazily.
    pub(crate) fn set(&mut self, x: i64, y: i64, color: Rgb) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        if let Some(p) = self.rgb.get_mut(i..i + 3) {
            p.copy_from_slice(&[color.0, color.1, color.2]);
        }
    }
}

/// Which way a view looks. Both are orthographic and right-handed: image right is +x in both.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    /// From above, looking down −z: image right = +x, image up = +y.
    Top,
    /// From the −y side, looking along +y: image right = +x, image up = +z.
    Side,
}

impl View {
    /// The name [`render`] prints over the view.
    pub fn label(self) -> &'static str {
        match self {
            Self::Top => "top (x right, y up)",
            Self::Side => "side (x right, z up)",
        }
    }
}

/// Draws one view of `drawing`, `view_width_px` × `view_height_px` (clamped), axes included.
///
/// The view is centred on the bounding box of every drawable item, at
/// `options.pixels_per_metre` or less so the box fits inside a margin. The scale is fitted to
/// the box's extents in x, y and z together, so the top and side views of one drawing share it
/// and line up in x. An empty drawing shows the 2 m cube around the origin. The axes are in
/// metres with round ticks and a grid; the side view marks the ground z = 0.
pub fn render_view(drawing: &Drawing, view: View, options: &RenderOptions) -> Result<Image, DrawError> {
    scene::render_view(drawing, view, options)
}

/// Draws the top and side views of `drawing` side by side under a title strip holding
/// `drawing.title` and each view's [`View::label`].
///
/// The result is `2 × view width + gap` wide and `title strip + view height` high, never more
/// than [`MAX_SIDE_PX`] a side (the views shrink to fit).
pub fn render(drawing: &Drawing, options: &RenderOptions) -> Result<Image, DrawError> {
    scene::render(drawing, options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    const RED: Rgb = Rgb(220, 30, 30);
    const GREEN: Rgb = Rgb(30, 190, 60);
    const BLUE: Rgb = Rgb(40, 60, 220);

    fn at(x: f64, y: f64, z: f64) -> Pose<f64> {
        Pose::from_parts(Translation3::new(x, y, z), nalgebra::Rotation3::identity())
    }

    fn solid(geometry: Geometry, pose: Pose<f64>, color: Rgb) -> Item {
        Item::Solid { geometry, pose, color }
    }

    fn sphere(x: f64, y: f64, z: f64, color: Rgb) -> Item {
        solid(Geometry::Sphere { radius: 0.1 }, at(x, y, z), color)
    }

    fn view(drawing: &Drawing, view: View) -> (Image, scene::Frame) {
        let options = RenderOptions::default();
        let image = render_view(drawing, view, &options).expect("drawn");
        (image, scene::view_frame(drawing, view, &options))
    }

    fn pixel(image: &Image, (x, y): (i64, i64)) -> Rgb {
        image.pixel(x as u32, y as u32).expect("inside the picture")
    }

    /// Pixels whose colour is dominated by channel `c` (0 = R, 1 = G, 2 = B): the solid of that
    /// base colour, whatever its shading.
    fn dominated_by(image: &Image, c: usize) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for y in 0..image.height {
            for x in 0..image.width {
                let p = image.pixel(x, y).unwrap();
                let ch = [i32::from(p.0), i32::from(p.1), i32::from(p.2)];
                if (0..3).all(|o| o == c || ch[c] > ch[o] + 40) {
                    out.push((x, y));
                }
            }
        }
        out
    }

    fn centroid(pixels: &[(u32, u32)]) -> (f64, f64) {
        assert!(!pixels.is_empty(), "colour not found");
        let n = pixels.len() as f64;
        let sx: f64 = pixels.iter().map(|p| f64::from(p.0)).sum();
        let sy: f64 = pixels.iter().map(|p| f64::from(p.1)).sum();
        (sx / n, sy / n)
    }

    fn is_reddish(p: Rgb) -> bool {
        i32::from(p.0) > i32::from(p.1) + 60 && i32::from(p.0) > i32::from(p.2) + 60
    }

    /// No colour: the background, the grid, the axes and the text are greys.
    fn is_greyish(p: Rgb) -> bool {
        p.0.abs_diff(p.1) <= 8 && p.1.abs_diff(p.2) <= 8
    }

    /// A grey segment across the cube [-1, 1]³: pins the fitted view's centre on the origin.
    fn frame() -> Item {
        Item::Segment {
            a: Point3::new(-1.0, -1.0, -1.0),
            b: Point3::new(1.0, 1.0, 1.0),
            color: Rgb(128, 128, 128),
        }
    }

    #[test]
    fn top_view_shows_a_red_box_at_the_centre_and_no_colour_far_away() {
        let drawing = Drawing {
            items: vec![solid(Geometry::Box { size: [0.4, 0.4, 0.4] }, at(0.0, 0.0, 0.0), RED)],
            title: String::new(),
        };
        let (image, frame) = view(&drawing, View::Top);
        assert_eq!((image.width, image.height), (720, 480));
        let (cx, cy) = frame.pixel_of(&Point3::origin());
        assert!(is_reddish(pixel(&image, (cx, cy))), "{:?}", pixel(&image, (cx, cy)));
        // The box is 120 px across at 300 px/m: 50 px off centre is still inside, 100 px past
        // its edge is not.
        assert!(is_reddish(pixel(&image, (cx + 50, cy - 50))));
        assert!(!is_reddish(pixel(&image, (cx + 160, cy))));
        let (ox, oy) = frame.origin;
        for corner in [(ox + 3, oy + 3), (ox + i64::from(frame.size.0) - 4, oy + 3), (3, 3), (715, 475)] {
            assert!(is_greyish(pixel(&image, corner)), "{corner:?}: {:?}", pixel(&image, corner));
        }
    }

    #[test]
    fn spheres_appear_where_the_axes_say() {
        let drawing = Drawing {
            items: vec![
                frame(),
                sphere(0.5, 0.0, 0.0, RED),
                sphere(0.0, 0.5, 0.0, GREEN),
                sphere(0.0, 0.0, 0.5, BLUE),
            ],
            title: String::new(),
        };
        let near = |(x, y): (f64, f64), (px, py): (i64, i64)| {
            (x - px as f64).abs() < 3.0 && (y - py as f64).abs() < 3.0
        };
        // Top: +x right of centre, +y above it, +z on the centre (seen from above).
        let (top, f) = view(&drawing, View::Top);
        let red = centroid(&dominated_by(&top, 0));
        assert!(near(red, f.pixel_of(&Point3::new(0.5, 0.0, 0.0))), "red at {red:?}");
        let green = centroid(&dominated_by(&top, 1));
        assert!(near(green, f.pixel_of(&Point3::new(0.0, 0.5, 0.0))), "green at {green:?}");
        let blue = centroid(&dominated_by(&top, 2));
        assert!(near(blue, f.pixel_of(&Point3::origin())), "blue at {blue:?}");
        let (cx, cy) = f.pixel_of(&Point3::origin());
        assert!(red.0 > cx as f64 + 60.0 && green.1 < cy as f64 - 60.0, "x right, y up");
        // Side: +x right of centre, +z above it.
        let (side, f) = view(&drawing, View::Side);
        let red = centroid(&dominated_by(&side, 0));
        assert!(near(red, f.pixel_of(&Point3::new(0.5, 0.0, 0.0))), "red at {red:?}");
        let blue = centroid(&dominated_by(&side, 2));
        assert!(near(blue, f.pixel_of(&Point3::new(0.0, 0.0, 0.5))), "blue at {blue:?}");
        assert!(blue.1 < f.pixel_of(&Point3::origin()).1 as f64 - 60.0, "z up");
    }

    #[test]
    fn the_nearer_solid_hides_the_farther_one() {
        let drawing = Drawing {
            items: vec![
                // Drawn first but above: must win in the top view.
                solid(Geometry::Box { size: [0.2, 0.2, 0.2] }, at(0.0, 0.0, 0.5), RED),
                solid(Geometry::Box { size: [1.0, 1.0, 0.1] }, at(0.0, 0.0, 0.0), BLUE),
            ],
            title: String::new(),
        };
        let (top, f) = view(&drawing, View::Top);
        assert!(is_reddish(pixel(&top, f.pixel_of(&Point3::origin()))));
        // In the side view the red box stands above the blue slab.
        let (side, _) = view(&drawing, View::Side);
        let (_, ry) = centroid(&dominated_by(&side, 0));
        let (_, by) = centroid(&dominated_by(&side, 2));
        assert!(ry < by - 50.0);
    }

    #[test]
    fn outlines_show_the_silhouette_and_not_the_inside() {
        let color = Rgb(250, 0, 250);
        let capsule = Item::Outline {
            geometry: Geometry::Capsule { radius: 0.2, length: 0.6 },
            pose: Pose::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2)
                    .to_rotation_matrix(),
            ),
            color,
        };
        let drawing = Drawing { items: vec![capsule], title: String::new() };
        let (image, f) = view(&drawing, View::Top);
        // Seen from above the capsule lies along x: 1.0 m long, 0.4 m wide.
        let (cx, cy) = f.pixel_of(&Point3::origin());
        assert_ne!(image.pixel(cx as u32, cy as u32), Some(color));
        let (left, right) =
            (f.pixel_of(&Point3::new(-0.5, 0.0, 0.0)).0, f.pixel_of(&Point3::new(0.5, 0.0, 0.0)).0);
        let row: Vec<i64> = (0..720).filter(|&x| image.pixel(x as u32, cy as u32) == Some(color)).collect();
        assert!(row.len() >= 2 && row.len() <= 6, "{row:?}");
        assert!(row.iter().all(|&x| x.abs_diff(left) <= 3 || x.abs_diff(right) <= 3), "{row:?}");
        let (top, bottom) =
            (f.pixel_of(&Point3::new(0.0, 0.2, 0.0)).1, f.pixel_of(&Point3::new(0.0, -0.2, 0.0)).1);
        let column: Vec<i64> =
            (0..480).filter(|&y| image.pixel(cx as u32, y as u32) == Some(color)).collect();
        assert!(column.len() >= 2, "{column:?}");
        assert!(column.iter().all(|&y| y.abs_diff(top) <= 3 || y.abs_diff(bottom) <= 3), "{column:?}");
    }

    #[test]
    fn markers_and_segments_draw_on_top() {
        let yellow = Rgb(240, 220, 0);
        let grey = Rgb(128, 128, 128);
        let drawing = Drawing {
            items: vec![
                frame(),
                Item::Marker { at: Point3::new(0.0, 0.0, 0.0), color: yellow, radius_px: 8 },
                solid(Geometry::Box { size: [0.5, 0.5, 0.5] }, at(0.0, 0.0, 0.0), RED),
            ],
            title: String::new(),
        };
        let (top, f) = view(&drawing, View::Top);
        let (cx, cy) = f.pixel_of(&Point3::origin());
        // Lines and rings are anti-aliased: a pixel within a few levels of the colour counts.
        let close = |p: Option<Rgb>, c: Rgb| {
            p.is_some_and(|p| {
                u32::from(p.0.abs_diff(c.0)) + u32::from(p.1.abs_diff(c.1)) + u32::from(p.2.abs_diff(c.2))
                    <= 30
            })
        };
        let around = |(x, y): (i64, i64), r: i64, c: Rgb| {
            (-r..=r).any(|dy| (-r..=r).any(|dx| close(top.pixel((x + dx) as u32, (y + dy) as u32), c)))
        };
        assert!(around((cx, cy), 1, yellow), "the marker's cross sits on the box");
        // The ring's edge blends into its halo: yellow-ish is enough there.
        let yellowish = |p: Option<Rgb>| p.is_some_and(|p| p.0 > 200 && p.1 > 180 && p.2 < 120);
        let ring: Vec<i64> =
            (cx + 3..cx + 12).filter(|&x| yellowish(top.pixel(x as u32, (cy - 5) as u32))).collect();
        assert!(
            !ring.is_empty() && ring.iter().all(|&x| (x - cx).abs() >= 5),
            "its ring is about 8 px out: {ring:?}"
        );
        // The frame's grey diagonal crosses the box too.
        assert!(around(f.pixel_of(&Point3::new(0.2, 0.2, 0.0)), 1, grey));
        assert!(is_reddish(pixel(&top, f.pixel_of(&Point3::new(0.2, -0.2, 0.0)))));
    }

    #[test]
    fn an_empty_drawing_renders_axes_and_no_colour() {
        let options = RenderOptions::default();
        let drawing = Drawing::default();
        for v in [View::Top, View::Side] {
            let (image, f) = view(&drawing, v);
            assert_eq!((image.width, image.height), (720, 480));
            let bg = options.background;
            assert!(image.rgb.chunks(3).all(|p| p[0] <= bg.0 && is_greyish(Rgb(p[0], p[1], p[2]))));
            assert_eq!(image.pixel(1, 1), Some(bg));
            // The axes and their labels: dark pixels left of and below the plotting area.
            let dark = |x0: i64, x1: i64, y0: i64, y1: i64| {
                (y0..y1)
                    .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                    .filter(|&p| pixel(&image, p).0 < 150)
                    .count()
            };
            let (ox, oy) = f.origin;
            let (pw, ph) = (i64::from(f.size.0), i64::from(f.size.1));
            assert!(dark(0, ox, oy, oy + ph) > 100, "vertical axis labels");
            assert!(dark(ox, ox + pw, oy + ph, 480) > 100, "x axis labels");
        }
        let both = render(&drawing, &options).expect("drawn");
        assert_eq!(both.rgb.len(), 3 * both.width as usize * both.height as usize);
    }

    #[test]
    fn render_puts_the_views_side_by_side_under_a_title_strip() {
        let options = RenderOptions::default();
        let drawing = Drawing { items: vec![sphere(0.0, 0.0, 0.0, RED)], title: "demo".into() };
        let both = render(&drawing, &options).expect("drawn");
        assert_eq!(both.width, 2 * 720 + scene::VIEW_GAP_PX);
        assert_eq!(both.height, scene::TITLE_STRIP_PX + 480);
        let (top, _) = view(&drawing, View::Top);
        let (side, _) = view(&drawing, View::Side);
        let y0 = scene::TITLE_STRIP_PX;
        // Each view is the single view, pixel for pixel.
        for y in 0..480 {
            for x in 0..720 {
                assert_eq!(both.pixel(x, y0 + y), top.pixel(x, y), "top ({x}, {y})");
                assert_eq!(
                    both.pixel(720 + scene::VIEW_GAP_PX + x, y0 + y),
                    side.pixel(x, y),
                    "side ({x}, {y})"
                );
            }
        }
        let frames = scene::render_frames(&drawing, &options);
        let red = centroid(&dominated_by(&both, 0));
        let at = frames[0].pixel_of(&Point3::origin());
        assert!((red.0 - at.0 as f64).abs() < 400.0, "both views show the sphere: {red:?}");
        // The title strip carries text: some pixels there differ from the background.
        let strip_marked =
            (0..y0).any(|y| (0..both.width).any(|x| both.pixel(x, y) != Some(options.background)));
        assert!(strip_marked);
    }

    #[test]
    fn rendering_is_deterministic() {
        let drawing = Drawing {
            items: vec![
                sphere(0.3, -0.2, 0.9, RED),
                solid(Geometry::Cylinder { radius: 0.1, length: 0.5 }, at(-0.4, 0.1, 0.5), GREEN),
                Item::Outline {
                    geometry: Geometry::Capsule { radius: 0.12, length: 0.3 },
                    pose: at(0.0, 0.0, 0.7),
                    color: BLUE,
                },
                Item::Marker { at: Point3::new(0.3, 0.0, 0.2), color: GREEN, radius_px: 6 },
            ],
            title: "same".into(),
        };
        let options = RenderOptions::default();
        let (a, b) = (render(&drawing, &options).unwrap(), render(&drawing, &options).unwrap());
        assert_eq!(a, b);
        assert_eq!(encode_png(&a).unwrap(), encode_png(&b).unwrap());
    }

    #[test]
    fn nan_poses_and_points_are_skipped_without_panicking() {
        let options = RenderOptions::default();
        let nan = f64::NAN;
        let mut bad_rotation = at(0.0, 0.0, 0.0);
        bad_rotation.rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::repeat(nan));
        let drawing = Drawing {
            items: vec![
                solid(Geometry::Box { size: [1.0, 1.0, 1.0] }, at(nan, 0.0, 0.0), RED),
                solid(Geometry::Sphere { radius: 1.0 }, bad_rotation, RED),
                Item::Outline {
                    geometry: Geometry::Capsule { radius: 0.1, length: 0.2 },
                    pose: at(0.0, f64::INFINITY, 0.0),
                    color: BLUE,
                },
                Item::Marker { at: Point3::new(nan, nan, nan), color: GREEN, radius_px: 5 },
                Item::Segment {
                    a: Point3::origin(),
                    b: Point3::new(f64::NEG_INFINITY, 0.0, 0.0),
                    color: GREEN,
                },
                solid(Geometry::Sphere { radius: 0.5 }, at(1.0e30, 0.0, 0.0), RED),
            ],
            title: "bad".into(),
        };
        let empty = Drawing { items: Vec::new(), title: "bad".into() };
        // Every item is skipped, so the picture is that of the empty drawing.
        assert_eq!(render(&drawing, &options).unwrap(), render(&empty, &options).unwrap());
    }

    #[test]
    fn degenerate_sizes_and_options_do_not_panic() {
        let items = vec![
            solid(Geometry::Box { size: [0.0, 1.0, 1.0] }, at(0.0, 0.0, 0.0), RED),
            solid(Geometry::Box { size: [-1.0, 1.0, 1.0] }, at(0.0, 0.0, 0.0), RED),
            solid(Geometry::Sphere { radius: 0.0 }, at(0.0, 0.0, 0.0), RED),
            solid(Geometry::Cylinder { radius: f64::NAN, length: 1.0 }, at(0.0, 0.0, 0.0), RED),
            solid(Geometry::Capsule { radius: 0.1, length: 0.0 }, at(0.0, 0.0, 0.0), RED),
            Item::Outline {
                geometry: Geometry::Capsule { radius: 0.1, length: -1.0 },
                pose: at(0.0, 0.0, 0.0),
                color: BLUE,
            },
            Item::Marker { at: Point3::origin(), color: GREEN, radius_px: u32::MAX },
            Item::Segment { a: Point3::origin(), b: Point3::origin(), color: GREEN },
        ];
        let drawing = Drawing { items, title: "\u{0}\n🙂".repeat(1000) };
        for (ppm, w, h) in [
            (0.0, 0, 0),
            (f64::NAN, 1, 100_000),
            (-5.0, 100_000, 100_000),
            (f64::INFINITY, 33, 33),
            (1.0e300, 720, 480),
        ] {
            let options = RenderOptions {
                pixels_per_metre: ppm,
                view_width_px: w,
                view_height_px: h,
                ..Default::default()
            };
            let image = render(&drawing, &options).expect("drawn");
            assert!(image.width <= MAX_SIDE_PX && image.height <= MAX_SIDE_PX);
            assert_eq!(image.rgb.len(), 3 * image.width as usize * image.height as usize);
            let view = render_view(&drawing, View::Side, &options).expect("drawn");
            assert!(view.width >= MIN_VIEW_SIDE_PX && view.width <= MAX_SIDE_PX);
        }
    }

    /// Writes a demo scene to the temporary folder for a person to look at:
    /// `cargo test -p marc-sim --lib render::tests::write_demo_picture -- --ignored`.
    #[test]
    #[ignore = "writes a file for a person to look at"]
    fn write_demo_picture() {
        let tilt = |x: f64, y: f64, z: f64, angle: f64| {
            Pose::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle).to_rotation_matrix(),
            )
        };
        let table = Rgb(170, 130, 90);
        let mut items = vec![
            // A table: top and four legs.
            solid(Geometry::Box { size: [1.2, 0.8, 0.05] }, at(0.8, 0.0, 0.725), table),
            solid(Geometry::Box { size: [0.05, 0.05, 0.7] }, at(0.25, 0.35, 0.35), table),
            solid(Geometry::Box { size: [0.05, 0.05, 0.7] }, at(0.25, -0.35, 0.35), table),
            solid(Geometry::Box { size: [0.05, 0.05, 0.7] }, at(1.35, 0.35, 0.35), table),
            solid(Geometry::Box { size: [0.05, 0.05, 0.7] }, at(1.35, -0.35, 0.35), table),
            // Bricks on it.
            solid(Geometry::Box { size: [0.2, 0.1, 0.06] }, at(0.7, 0.15, 0.78), Rgb(190, 60, 40)),
            solid(Geometry::Box { size: [0.2, 0.1, 0.06] }, at(0.9, -0.1, 0.78), Rgb(190, 60, 40)),
            // A block knocked askew and a pipe lying across the table.
            solid(
                Geometry::Box { size: [0.2, 0.2, 0.15] },
                Pose::from_parts(
                    Translation3::new(1.2, 0.2, 0.85),
                    UnitQuaternion::from_euler_angles(0.3, 0.2, 0.5).to_rotation_matrix(),
                ),
                Rgb(150, 150, 150),
            ),
            solid(
                Geometry::Cylinder { radius: 0.04, length: 0.6 },
                Pose::from_parts(
                    Translation3::new(1.2, -0.1, 0.79),
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
                        .to_rotation_matrix(),
                ),
                Rgb(70, 130, 180),
            ),
            // A robot base and a column with an arm link.
            solid(Geometry::Box { size: [0.6, 0.5, 0.3] }, at(-0.2, 0.0, 0.25), Rgb(90, 100, 120)),
            solid(Geometry::Cylinder { radius: 0.09, length: 0.6 }, at(-0.2, 0.0, 0.7), Rgb(230, 120, 20)),
            solid(
                Geometry::Capsule { radius: 0.07, length: 0.5 },
                tilt(0.1, 0.0, 1.05, 1.2),
                Rgb(230, 120, 20),
            ),
            solid(Geometry::Sphere { radius: 0.08 }, at(0.38, 0.0, 1.15), Rgb(60, 60, 60)),
        ];
        // Wheels.
        for (x, y) in [(-0.4, 0.27), (-0.4, -0.27), (0.0, 0.27), (0.0, -0.27)] {
            let axle_y = Pose::from_parts(
                Translation3::new(x, y, 0.1),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
                    .to_rotation_matrix(),
            );
            items.push(solid(Geometry::Cylinder { radius: 0.1, length: 0.06 }, axle_y, Rgb(40, 40, 40)));
        }
        // Collision capsules around the arm link and the column.
        items.push(Item::Outline {
            geometry: Geometry::Capsule { radius: 0.1, length: 0.5 },
            pose: tilt(0.1, 0.0, 1.05, 1.2),
            color: Rgb(0, 150, 255),
        });
        items.push(Item::Outline {
            geometry: Geometry::Capsule { radius: 0.12, length: 0.6 },
            pose: at(-0.2, 0.0, 0.7),
            color: Rgb(0, 150, 255),
        });
        // A target and the path to it.
        let target = Point3::new(0.9, -0.1, 0.86);
        items.push(Item::Segment {
            a: Point3::new(0.38, 0.0, 1.15),
            b: Point3::new(0.9, -0.1, 0.96),
            color: Rgb(20, 160, 60),
        });
        items.push(Item::Segment { a: Point3::new(0.9, -0.1, 0.96), b: target, color: Rgb(20, 160, 60) });
        items.push(Item::Marker { at: target, color: Rgb(220, 0, 120), radius_px: 7 });
        let drawing = Drawing { items, title: "demo: brick pick, seed 0 - 0.1 m grid".into() };
        let path = std::env::temp_dir().join("render_demo.png");
        write_png(&render(&drawing, &RenderOptions::default()).unwrap(), &path).unwrap();
        println!("wrote {}", path.display());
    }
}
