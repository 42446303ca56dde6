//! Line charts of training curves (like the paper's Fig. 4), drawn with plotters: panels stacked
//! one above the other, each with labelled axes and ticks, a light grid and a legend.
//! Deterministic and panic-free: non-finite points break a line rather than draw it, an empty
//! or flat range is widened.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{DrawError, Image, MAX_SIDE_PX, Rgb, font};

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

/// Where a panel's legend sits inside its plotting area.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Legend {
    /// Top left.
    UpperLeft,
    /// Bottom right.
    LowerRight,
}

/// One chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Printed above the chart.
    pub title: String,
    /// Name of the x axis.
    pub x_label: String,
    /// Name of the y axis.
    pub y_label: String,
    /// The y range, or `None` to fit the data.
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes (where the curves are not, in the usual case).
    pub legend: Legend,
    /// The curves.
    pub series: Vec<Series>,
}

/// Smallest panel, px: below it the axes' labels leave no plotting area.
const MIN_PANEL: (u32, u32) = (240, 160);
const WHITE_BG: RGBColor = RGBColor(255, 255, 255);
const INK: RGBColor = RGBColor(40, 40, 40);
const GRID: RGBColor = RGBColor(225, 225, 225);
const LIGHT_GRID: RGBColor = RGBColor(242, 242, 242);

/// `panels` stacked, each `width` × `panel_height` px (at least 240 × 160, the whole at
/// most [`MAX_SIDE_PX`] a side).
pub fn line_charts(panels: &[Panel], width: u32, panel_height: u32) -> Result<Image, DrawError> {
    font::register()?;
    let n = (panels.len() as u32).max(1);
    let width = width.clamp(MIN_PANEL.0, MAX_SIDE_PX);
    let panel_height = panel_height.clamp(MIN_PANEL.1, (MAX_SIDE_PX / n).max(MIN_PANEL.1));
    let mut image = Image::new(width, (n * panel_height).min(MAX_SIDE_PX), Rgb(255, 255, 255));
    {
        let (w, h) = (image.width, image.height);
        let root = BitMapBackend::with_buffer(&mut image.rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE_BG)?;
        for (k, panel) in panels.iter().enumerate() {
            let area = root.clone().shrink((0, k as i32 * panel_height as i32), (width, panel_height));
            draw_panel(&area, panel)?;
        }
    }
    Ok(image)
}

/// The finite runs of `points`: a NaN or infinity ends a line, the next finite point starts one.
fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    points
        .split(|(x, y)| !(x.is_finite() && y.is_finite()))
        .filter(|run| !run.is_empty())
        .map(<[_]>::to_vec)
        .collect()
}

/// `lo..hi` widened to a unit range about a single value (or 0..1 when there is none).
fn widened(lo: f64, hi: f64) -> (f64, f64) {
    if lo < hi {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 0.5, lo + 0.5)
    } else {
        (0.0, 1.0)
    }
}

fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, panel: &Panel) -> Result<(), DrawError> {
    let finite =
        panel.series.iter().flat_map(|s| s.points.iter()).filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in finite {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let (x0, x1) = widened(x0, x1);
    let (y0, y1) = match panel.y_range {
        Some((lo, hi)) if lo.is_finite() && hi.is_finite() => widened(lo, hi),
        _ => {
            // 5 % headroom so a curve does not run along the frame.
            let (lo, hi) = widened(y0, y1);
            let pad = (hi - lo) * 0.05;
            (lo - pad, hi + pad)
        }
    };
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, font::style(18.0, INK))
        .margin(10)
        .margin_right(32)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&|v| short(*v))
        .y_label_formatter(&|v| short(*v))
        .label_style(font::style(14.0, INK))
        .axis_desc_style(font::style(14.0, INK))
        .axis_style(INK)
        .bold_line_style(GRID)
        .light_line_style(LIGHT_GRID)
        .max_light_lines(4)
        .draw()?;
    if y0 < 0.0 && y1 > 0.0 {
        let zero = RGBColor(170, 170, 170).stroke_width(1);
        chart.draw_series(std::iter::once(PathElement::new(vec![(x0, 0.0), (x1, 0.0)], zero)))?;
    }
    for s in &panel.series {
        let style = RGBColor(s.color.0, s.color.1, s.color.2).stroke_width(2);
        let mut runs = finite_runs(&s.points);
        if runs.is_empty() {
            // An empty line still carries the series' legend entry.
            runs.push(Vec::new());
        }
        for (k, run) in runs.into_iter().enumerate() {
            let drawn = chart.draw_series(LineSeries::new(run, style))?;
            if k == 0 {
                drawn
                    .label(s.label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
    }
    let position = match panel.legend {
        Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
        Legend::LowerRight => SeriesLabelPosition::LowerRight,
    };
    chart
        .configure_series_labels()
        .position(position)
        .label_font(font::style(14.0, INK))
        .background_style(WHITE_BG.mix(0.9))
        .border_style(GRID)
        .draw()?;
    Ok(())
}

/// A short tick label: k / M for large values, at most 3 decimals otherwise, no trailing zeros.
fn short(v: f64) -> String {
    let trim = |s: String| {
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
    };
    let a = v.abs();
    let s = if a >= 1e6 {
        format!("{}M", trim(format!("{:.2}", v / 1e6)))
    } else if a >= 1e3 {
        format!("{}k", trim(format!("{:.1}", v / 1e3)))
    } else {
        trim(format!("{v:.3}"))
    };
    if s == "-0" { "0".into() } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(series: Vec<Series>) -> Panel {
        Panel {
            title: "returns".into(),
            x_label: "env steps".into(),
            y_label: "return".into(),
            y_range: None,
            legend: Legend::LowerRight,
            series,
        }
    }

    #[test]
    fn a_chart_draws_its_series_in_their_colours_and_survives_garbage() {
        let red = Rgb(220, 30, 30);
        let s =
            Series { label: "left".into(), color: red, points: vec![(0.0, -1.0), (1.0, 0.5), (2.0, 2.0)] };
        let image = line_charts(&[panel(vec![s])], 400, 240).expect("drawn");
        assert_eq!((image.width, image.height), (400, 240));
        let reds = image.rgb.chunks(3).filter(|p| *p == [red.0, red.1, red.2]).count();
        assert!(reds > 100, "only {reds} red pixels");
        // NaN, flat and empty series draw a chart without a curve, never panic.
        let nan =
            Series { label: "nan".into(), color: red, points: vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)] };
        let flat =
            Series { label: "flat".into(), color: Rgb(0, 0, 200), points: vec![(1.0, 1.0), (1.0, 1.0)] };
        let empty = Series { label: "empty".into(), color: Rgb(0, 200, 0), points: vec![] };
        let image = line_charts(&[panel(vec![nan, flat, empty])], 10, 10).expect("drawn");
        assert_eq!((image.width, image.height), MIN_PANEL);
        let image = line_charts(&[], 400, 240).expect("drawn");
        assert!(image.rgb.iter().all(|&b| b == 255), "no panel: a blank page");
    }

    #[test]
    fn the_x_axis_has_ticks_between_its_ends() {
        // A dark tick label pixel column pattern is hard to read back; count the grid instead:
        // the columns where the light grey vertical grid lines of the ticks cross mid-height.
        let s = Series { label: "a".into(), color: Rgb(0, 0, 200), points: vec![(0.0, 0.0), (1.0e6, 1.0)] };
        let image = line_charts(&[panel(vec![s])], 600, 300).expect("drawn");
        let y = 150;
        let grid =
            (0..image.width).filter(|&x| image.pixel(x, y) == Some(Rgb(GRID.0, GRID.1, GRID.2))).count();
        assert!(grid >= 4, "{grid} tick lines across the middle");
    }

    #[test]
    fn non_finite_points_break_the_line() {
        let runs = finite_runs(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0), (f64::INFINITY, 0.0)]);
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(short(2_500_000.0), "2.5M");
        assert_eq!(short(40_000.0), "40k");
        assert_eq!(short(1_500.0), "1.5k");
        assert_eq!(short(0.25), "0.25");
        assert_eq!(short(-4.0), "-4");
        assert_eq!(short(-0.0), "0");
    }
}
