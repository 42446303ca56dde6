//! Line charts of training curves (like the paper's Fig. 4): one panel, several series of
//! (x, y) points, axes with their ranges written at the ends, a legend. Deterministic and
//! panic-free: non-finite points are skipped, an empty or flat range is widened.

use super::font::{ADVANCE, LINE_H};
use super::raster::{draw_line, draw_text, fill_rect, text_width};
use super::{Image, Rgb};

/// One curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub color: Rgb,
    /// Points in data units, in x order.
    pub points: Vec<(f64, f64)>,
}

const MARGIN_LEFT: i64 = 90;
const MARGIN_RIGHT: i64 = 20;
const MARGIN_TOP: i64 = 34;
const MARGIN_BOTTOM: i64 = 40;
const WHITE: Rgb = Rgb(255, 255, 255);
const INK: Rgb = Rgb(40, 40, 40);
const GRID: Rgb = Rgb(225, 225, 225);

/// A `width` × `height` px chart titled `title` with `x_label` under the x axis.
pub fn line_chart(title: &str, x_label: &str, series: &[Series], width: u32, height: u32) -> Image {
    let mut image = Image::new(width.max(200), height.max(120), WHITE);
    let (w, h) = (i64::from(image.width), i64::from(image.height));
    let finite = series.iter().flat_map(|s| s.points.iter()).filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in finite {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !(x0 < x1) {
        (x0, x1) = if x0.is_finite() { (x0 - 0.5, x0 + 0.5) } else { (0.0, 1.0) };
    }
    if !(y0 < y1) {
        (y0, y1) = if y0.is_finite() { (y0 - 0.5, y0 + 0.5) } else { (0.0, 1.0) };
    }
    let (left, right, top, bottom) = (MARGIN_LEFT, w - MARGIN_RIGHT, MARGIN_TOP, h - MARGIN_BOTTOM);
    let to_px = |x: f64, y: f64| {
        let px = left as f64 + (x - x0) / (x1 - x0) * (right - left) as f64;
        let py = bottom as f64 - (y - y0) / (y1 - y0) * (bottom - top) as f64;
        (px, py)
    };
    // Grid at quarters, frame, zero line when in range.
    for k in 1..4 {
        let gy = top + (bottom - top) * k / 4;
        fill_rect(&mut image, left, gy, right - left, 1, GRID);
    }
    if y0 < 0.0 && y1 > 0.0 {
        let (_, zy) = to_px(x0, 0.0);
        fill_rect(&mut image, left, zy.round() as i64, right - left, 1, Rgb(170, 170, 170));
    }
    for (x, y, ww, hh) in [
        (left, top, right - left, 1),
        (left, bottom, right - left, 1),
        (left, top, 1, bottom - top),
        (right, top, 1, bottom - top + 1),
    ] {
        fill_rect(&mut image, x, y, ww, hh, INK);
    }
    for s in series {
        let mut last: Option<(f64, f64)> = None;
        for &(x, y) in &s.points {
            if !(x.is_finite() && y.is_finite()) {
                last = None;
                continue;
            }
            let p = to_px(x, y);
            if let Some(q) = last {
                draw_line(&mut image, q, p, 2, s.color);
            }
            last = Some(p);
        }
    }
    let line = i64::from(LINE_H) * 2;
    draw_text(&mut image, left, 8, title, 2, INK);
    draw_text(&mut image, 6, top, &short(y1), 2, INK);
    draw_text(&mut image, 6, bottom - line + 4, &short(y0), 2, INK);
    draw_text(&mut image, left, bottom + 8, &short(x0), 2, INK);
    let xr = short(x1);
    draw_text(&mut image, right - text_width(&xr, 2), bottom + 8, &xr, 2, INK);
    draw_text(&mut image, (left + right - text_width(x_label, 2)) / 2, bottom + 8, x_label, 2, INK);
    // Legend, top right inside the frame, on white.
    let widest = series.iter().map(|s| text_width(&s.label, 2)).max().unwrap_or(0);
    let box_x = right - 12 - widest - 2 * i64::from(ADVANCE) * 2 - 6;
    fill_rect(&mut image, box_x, top + 4, right - box_x - 2, line * series.len() as i64 + 6, WHITE);
    let mut ly = top + 8;
    for s in series {
        let lw = text_width(&s.label, 2);
        let lx = right - 12 - lw - 2 * i64::from(ADVANCE) * 2;
        fill_rect(&mut image, lx, ly + 5, 18, 4, s.color);
        draw_text(&mut image, lx + 24, ly, &s.label, 2, INK);
        ly += line;
    }
    image
}

/// A short label for an axis end: 3 significant digits, k/M for large values.
fn short(v: f64) -> String {
    let a = v.abs();
    if a >= 1e6 {
        format!("{:.1}M", v / 1e6)
    } else if a >= 1e3 {
        format!("{:.0}k", v / 1e3)
    } else if a >= 10.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_draws_its_series_in_their_colours_and_survives_garbage() {
        let red = Rgb(220, 30, 30);
        let s =
            Series { label: "left".into(), color: red, points: vec![(0.0, -1.0), (1.0, 0.5), (2.0, 2.0)] };
        let image = line_chart("returns", "env steps", &[s], 400, 240);
        let reds = (0..image.height)
            .flat_map(|y| (0..image.width).map(move |x| (x, y)))
            .filter(|&(x, y)| image.pixel(x, y) == Some(red))
            .count();
        assert!(reds > 100, "only {reds} red pixels");
        // NaN, flat and empty series draw a chart without a curve, never panic.
        let nan =
            Series { label: "nan".into(), color: red, points: vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)] };
        let flat =
            Series { label: "flat".into(), color: Rgb(0, 0, 200), points: vec![(1.0, 1.0), (1.0, 1.0)] };
        let empty = Series { label: "empty".into(), color: Rgb(0, 200, 0), points: vec![] };
        let image = line_chart("", "", &[nan, flat, empty], 10, 10);
        assert_eq!((image.width, image.height), (200, 120));
    }
}
