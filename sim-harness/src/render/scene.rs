//! The composition of [`super::render`] and [`super::render_view`]: plotters lays out each view
//! as a chart in metres (axes, ticks, a grid, the labels), the ray caster ([`super::raycast`])
//! fills the chart's plotting area with the solids and collision outlines, and plotters draws
//! the segments and markers on top in the same coordinates.
//!
//! The view's scale is one number in px/m for both axes (an orthographic picture must not be
//! stretched), so the chart's ranges are derived from the camera, never the other way round.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::raycast::{self, Camera, Layer, Prim, blend};
use super::{DrawError, Drawing, Image, MAX_SIDE_PX, MIN_VIEW_SIDE_PX, RenderOptions, Rgb, View, font};

/// Gap between the two views in [`render`], px.
pub(crate) const VIEW_GAP_PX: u32 = 8;
/// Height of [`render`]'s title strip (the title, the two view labels and a rule), px.
pub(crate) const TITLE_STRIP_PX: u32 = 56;
/// Free space around each view's chart, px.
const CHART_MARGIN_PX: u32 = 6;
/// Height of the x axis' tick labels and name under the plotting area, px.
const X_LABEL_AREA_PX: u32 = 40;
/// Width of the vertical axis' tick labels and name left of the plotting area, px.
const Y_LABEL_AREA_PX: u32 = 56;
/// Largest margin kept free between the fitted scene and the plotting area's edge, px (markers
/// reach past the points they mark).
const MARGIN_PX: f64 = 16.0;
/// Text sizes, px: the title, the view labels, the tick labels and axis names.
const TITLE_PX: f64 = 20.0;
const LABEL_PX: f64 = 16.0;
const TICK_PX: f64 = 14.0;
/// Where the title's and the view labels' text boxes start, px from the top. plotters 0.3.7
/// places ab_glyph text about a quarter of its size above the box it asks for, hence the room.
const TITLE_TOP_PX: i32 = 10;
const LABEL_TOP_PX: i32 = 36;
/// Wanted spacing of labelled ticks, px (plotters picks round values at most this dense).
const TICK_SPACING_PX: u32 = 70;
/// Thickness of segments, px.
const SEGMENT_PX: u32 = 2;
/// Longest title drawn, characters: a longer one would run off the picture anyway.
const MAX_TITLE_CHARS: usize = 200;

fn color(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Text and line colour that contrasts with `background`.
fn ink_for(background: Rgb) -> Rgb {
    let luma =
        0.299 * f64::from(background.0) + 0.587 * f64::from(background.1) + 0.114 * f64::from(background.2);
    if luma > 128.0 { Rgb(40, 40, 40) } else { Rgb(225, 225, 225) }
}

/// `text` with control characters shown as `?`, cut to [`MAX_TITLE_CHARS`].
fn printable(text: &str) -> String {
    text.chars().take(MAX_TITLE_CHARS).map(|c| if c.is_control() { '?' } else { c }).collect()
}

/// Clamps a requested view side to what the renderer produces.
fn clamp_side(px: u32, max: u32) -> u32 {
    px.clamp(MIN_VIEW_SIDE_PX, max.max(MIN_VIEW_SIDE_PX))
}

/// The plotting area of a `width` × `height` px view: its offset in the view and its size, px.
fn plotting_area(width: u32, height: u32) -> (u32, u32, u32, u32) {
    let x = CHART_MARGIN_PX + Y_LABEL_AREA_PX;
    let w = width.saturating_sub(2 * CHART_MARGIN_PX + Y_LABEL_AREA_PX).max(1);
    let h = height.saturating_sub(2 * CHART_MARGIN_PX + X_LABEL_AREA_PX).max(1);
    (x, CHART_MARGIN_PX, w, h)
}

/// One view placed in the picture: where its plotting area is (px) and its camera.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    /// Which view.
    pub(crate) view: View,
    /// Top-left corner of the plotting area in the picture, px.
    pub(crate) origin: (i64, i64),
    /// Size of the plotting area, px.
    pub(crate) size: (u32, u32),
    /// World → plotting-area pixels.
    pub(crate) cam: Camera,
}

impl Frame {
    /// The chart's x range and vertical range, m: pixel column 0 starts at the x range's start
    /// and row 0 at the vertical range's end, one pixel per `1 / scale` m, as plotters maps
    /// `lo..hi` onto `size - 1` pixels.
    fn ranges(&self) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
        let (w, h) = (f64::from(self.size.0), f64::from(self.size.1));
        let x = self.cam.right_at(0.0)..self.cam.right_at(w - 1.0);
        let y = self.cam.up_at(h - 1.0)..self.cam.up_at(0.0);
        (x, y)
    }

    /// The chart coordinates of a world point, m: (x, y) from the top, (x, z) from the side.
    fn chart_xy(&self, p: &nalgebra::Vector3<f64>) -> (f64, f64) {
        match self.view {
            View::Top => (p.x, p.y),
            View::Side => (p.x, p.z),
        }
    }

    /// The picture pixel that holds world point `p` (tests check positions with it).
    #[cfg(test)]
    pub(crate) fn pixel_of(&self, p: &nalgebra::Point3<f64>) -> (i64, i64) {
        let (x, y) = self.cam.project(&p.coords);
        (self.origin.0 + x.floor() as i64, self.origin.1 + y.floor() as i64)
    }
}

/// The picture's layout: its size and one [`Frame`] per view, the views at `origins` (px).
fn layout(
    prims: &[Prim],
    options: &RenderOptions,
    views: &[(View, (u32, u32))],
    view_w: u32,
    view_h: u32,
) -> Vec<Frame> {
    let (px, py, pw, ph) = plotting_area(view_w, view_h);
    let margin = (f64::from(pw.min(ph)) / 8.0).min(MARGIN_PX);
    let (centre, scale) = raycast::fit(prims, options, pw, ph, margin);
    views
        .iter()
        .map(|&(view, (x, y))| Frame {
            view,
            origin: (i64::from(x + px), i64::from(y + py)),
            size: (pw, ph),
            cam: Camera::new(view, centre, scale, pw, ph),
        })
        .collect()
}

/// The chart of `frame` in the picture `root`, drawn on the view's area at `at` (px).
fn view_chart<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    frame: &Frame,
    at: (u32, u32),
    view_size: (u32, u32),
) -> Result<ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>, DrawError> {
    let area = root.clone().shrink((at.0 as i32, at.1 as i32), view_size);
    let (x, y) = frame.ranges();
    let chart = ChartBuilder::on(&area)
        .margin(CHART_MARGIN_PX)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX)
        .build_cartesian_2d(x, y)?;
    Ok(chart)
}

/// Draws `views` of `drawing` side by side (each `view_w` × `view_h` px), under a title strip
/// when `title` is set.
fn compose(
    drawing: &Drawing,
    views: &[View],
    options: &RenderOptions,
    view_w: u32,
    view_h: u32,
    title: bool,
) -> Result<Image, DrawError> {
    font::register()?;
    let prims: Vec<Prim> = drawing.items.iter().filter_map(Prim::of).collect();
    let strip = if title { TITLE_STRIP_PX } else { 0 };
    let n = views.len() as u32;
    let width = n * view_w + n.saturating_sub(1) * VIEW_GAP_PX;
    let height = strip + view_h;
    let at: Vec<(View, (u32, u32))> =
        views.iter().enumerate().map(|(k, &v)| (v, (k as u32 * (view_w + VIEW_GAP_PX), strip))).collect();
    let frames = layout(&prims, options, &at, view_w, view_h);

    let background = options.background;
    let ink = ink_for(background);
    let mut image = Image::new(width, height, background);
    // Pass 1: the strip, the axes and the grid, the ground line.
    {
        let (w, h) = (image.width, image.height);
        let root = BitMapBackend::with_buffer(&mut image.rgb, (w, h)).into_drawing_area();
        let rule = color(blend(background, ink, 0.3));
        if title {
            root.draw(&Rectangle::new([(0, strip as i32 - 2), (w as i32, strip as i32)], rule.filled()))?;
            let style = font::style(TITLE_PX, color(ink));
            root.draw_text(&printable(&drawing.title), &style, (8, TITLE_TOP_PX))?;
        }
        for (k, frame) in frames.iter().enumerate() {
            let (_, corner) = at[k];
            if k > 0 {
                let x = corner.0 as i32 - VIEW_GAP_PX as i32;
                root.draw(&Rectangle::new([(x, 0), (corner.0 as i32, h as i32)], rule.filled()))?;
            }
            if title {
                let style = font::style(LABEL_PX, color(ink)).pos(Pos::new(HPos::Center, VPos::Top));
                let centre = (corner.0 + view_w / 2) as i32;
                root.draw_text(frame.view.label(), &style, (centre, LABEL_TOP_PX))?;
            }
            let mut chart = view_chart(&root, frame, corner, (view_w, view_h))?;
            let (pw, ph) = frame.size;
            let vertical = match frame.view {
                View::Top => "y (m)",
                View::Side => "z (m)",
            };
            chart
                .configure_mesh()
                .x_labels((pw / TICK_SPACING_PX).max(2) as usize)
                .y_labels((ph / TICK_SPACING_PX).max(2) as usize)
                .x_desc("x (m)")
                .y_desc(vertical)
                .label_style(font::style(TICK_PX, color(ink)))
                .axis_desc_style(font::style(TICK_PX, color(ink)))
                .axis_style(color(blend(background, ink, 0.6)))
                .bold_line_style(color(blend(background, ink, 0.16)))
                .light_line_style(color(blend(background, ink, 0.06)))
                .max_light_lines(4)
                .draw()?;
            let (x, _) = frame.ranges();
            if frame.view == View::Side && frame.ranges().1.contains(&0.0) {
                let ground = color(blend(background, ink, 0.45)).stroke_width(2);
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x.start, 0.0), (x.end, 0.0)],
                    ground,
                )))?;
            }
        }
    }
    // Pass 2: the solids and outlines, ray cast.
    for frame in &frames {
        let mut layer = Layer::new(frame.size.0, frame.size.1, background);
        raycast::draw_solids(&mut layer, &frame.cam, &prims);
        for prim in &prims {
            if let Prim::Outline(placed, c) = prim {
                raycast::draw_outline(&mut layer, &frame.cam, placed, *c);
            }
        }
        layer.paint_onto(&mut image, frame.origin.0, frame.origin.1);
    }
    // Pass 3: segments, then markers (a target stays visible where a path ends on it), with a
    // halo in the background colour so they read on any solid.
    {
        let (w, h) = (image.width, image.height);
        let root = BitMapBackend::with_buffer(&mut image.rgb, (w, h)).into_drawing_area();
        for (k, frame) in frames.iter().enumerate() {
            let mut chart = view_chart(&root, frame, at[k].1, (view_w, view_h))?;
            let segments = prims.iter().filter_map(|p| match p {
                Prim::Segment(a, b, c) => Some(PathElement::new(
                    vec![frame.chart_xy(a), frame.chart_xy(b)],
                    color(*c).stroke_width(SEGMENT_PX),
                )),
                _ => None,
            });
            chart.draw_series(segments)?;
            let halo = color(background).stroke_width(3);
            for prim in &prims {
                if let Prim::Marker(p, c, radius) = prim {
                    let r = (*radius).min(i32::MAX as u32 / 2) as i32;
                    let arm = r + r / 2 + 2;
                    for style in [halo, color(*c).stroke_width(1)] {
                        let marker = EmptyElement::at(frame.chart_xy(p))
                            + Circle::new((0, 0), r, style)
                            + PathElement::new(vec![(-arm, 0), (arm, 0)], style)
                            + PathElement::new(vec![(0, -arm), (0, arm)], style);
                        chart.plotting_area().draw(&marker)?;
                    }
                }
            }
        }
    }
    Ok(image)
}

/// See [`super::render_view`].
pub(crate) fn render_view(
    drawing: &Drawing,
    view: View,
    options: &RenderOptions,
) -> Result<Image, DrawError> {
    let w = clamp_side(options.view_width_px, MAX_SIDE_PX);
    let h = clamp_side(options.view_height_px, MAX_SIDE_PX);
    compose(drawing, &[view], options, w, h, false)
}

/// See [`super::render`].
pub(crate) fn render(drawing: &Drawing, options: &RenderOptions) -> Result<Image, DrawError> {
    let w = clamp_side(options.view_width_px, (MAX_SIDE_PX - VIEW_GAP_PX) / 2);
    let h = clamp_side(options.view_height_px, MAX_SIDE_PX - TITLE_STRIP_PX);
    compose(drawing, &[View::Top, View::Side], options, w, h, true)
}

/// The frame of the single view [`render_view`] draws, for tests that look for a world point.
#[cfg(test)]
pub(crate) fn view_frame(drawing: &Drawing, view: View, options: &RenderOptions) -> Frame {
    let prims: Vec<Prim> = drawing.items.iter().filter_map(Prim::of).collect();
    let w = clamp_side(options.view_width_px, MAX_SIDE_PX);
    let h = clamp_side(options.view_height_px, MAX_SIDE_PX);
    layout(&prims, options, &[(view, (0, 0))], w, h)[0]
}

/// The frames of [`render`]'s two views.
#[cfg(test)]
pub(crate) fn render_frames(drawing: &Drawing, options: &RenderOptions) -> Vec<Frame> {
    let prims: Vec<Prim> = drawing.items.iter().filter_map(Prim::of).collect();
    let w = clamp_side(options.view_width_px, (MAX_SIDE_PX - VIEW_GAP_PX) / 2);
    let h = clamp_side(options.view_height_px, MAX_SIDE_PX - TITLE_STRIP_PX);
    let at = [(View::Top, (0, TITLE_STRIP_PX)), (View::Side, (w + VIEW_GAP_PX, TITLE_STRIP_PX))];
    layout(&prims, options, &at, w, h)
}
