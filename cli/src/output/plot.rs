//! SVG figures for `tradeoff` and `audit`, drawn with plotters' SVG backend. Text is written as
//! SVG `<text>` elements, laid out with the embedded DejaVu Sans (`fonts`), so nothing here needs
//! system fonts, and the figures are plain text files that review and version control can show.
//!
//! Two kinds of figure: grids of log-log panels (error against time, error against h) with a
//! legend column, and colour maps of per-target numbers over a 2-D particle layout.

use plotters::coord::Shift;
use plotters::prelude::*;

pub use plotters::chart::SeriesLabelPosition;

pub type Rgb = RGBColor;
pub const BLACK: Rgb = RGBColor(0, 0, 0);
pub const GREY: Rgb = RGBColor(110, 110, 110);

/// Colour `i` of a fixed palette (black first, then Tableau's ten).
pub fn colour(i: usize) -> Rgb {
    const PALETTE: [Rgb; 9] = [
        RGBColor(0, 0, 0),
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
    ];
    PALETTE[i % PALETTE.len()]
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Diamond,
    Cross,
}

impl Marker {
    pub const ALL: [Marker; 5] = [
        Marker::Circle,
        Marker::Triangle,
        Marker::Square,
        Marker::Diamond,
        Marker::Cross,
    ];
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Line {
    None,
    Solid,
    Dashed,
    Dotted,
}

/// One set of points, joined by a line or not, with markers or not.
pub struct Series {
    pub label: Option<String>,
    pub colour: Rgb,
    pub points: Vec<(f64, f64)>,
    pub line: Line,
    pub marker: Option<Marker>,
    /// Outline markers instead of filled ones.
    pub hollow: bool,
}

/// One log-log panel.
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Where the labelled series' legend goes (the corner the data leave empty).
    pub legend: SeriesLabelPosition,
}

/// The staircase through a Pareto front sorted by cost: each point holds until the next is
/// reached.
pub fn staircase(front: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for (i, &p) in front.iter().enumerate() {
        if i > 0 {
            out.push((p.0, front[i - 1].1));
        }
        out.push(p);
    }
    out
}

type Result<T> = std::result::Result<T, String>;

fn err(e: impl std::fmt::Display) -> String {
    format!("drawing the figure failed: {e}")
}

/// A positive range covering `values` on a log axis, with a margin, at least a decade wide.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (1.0, 10.0);
    }
    let (mut a, mut b) = (lo.log10() - 0.15, hi.log10() + 0.15);
    if b - a < 1.0 {
        let mid = 0.5 * (a + b);
        (a, b) = (mid - 0.5, mid + 0.5);
    }
    (10f64.powf(a), 10f64.powf(b))
}

/// Tick labels at 1, 2, 3 and 5 times a power of ten only, so that narrow log axes stay legible.
fn tick(v: f64) -> String {
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    let near = |x: f64| (m - x).abs() < 1e-6 * x;
    if near(1.0) {
        format!("1e{}", e as i32)
    } else if near(2.0) || near(3.0) || near(5.0) {
        format!("{}e{}", m.round(), e as i32)
    } else {
        String::new()
    }
}

fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    marker: Marker,
    at: (i32, i32),
    style: ShapeStyle,
) -> Result<()> {
    let r = 4;
    match marker {
        Marker::Circle => area.draw(&Circle::new(at, r, style)),
        Marker::Triangle => area.draw(&TriangleMarker::new(at, r + 1, style)),
        Marker::Square => area.draw(&Rectangle::new([(at.0 - r, at.1 - r), (at.0 + r, at.1 + r)], style)),
        Marker::Diamond => {
            let d = r + 1;
            let pts = vec![(at.0, at.1 - d), (at.0 + d, at.1), (at.0, at.1 + d), (at.0 - d, at.1)];
            if style.filled {
                area.draw(&Polygon::new(pts, style))
            } else {
                area.draw(&PathElement::new(pts, style))
            }
        }
        Marker::Cross => area.draw(&Cross::new(at, r, style)),
    }
    .map_err(err)
}

fn panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    let (x0, x1) = log_range(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)));
    let (y0, y1) = log_range(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 14))
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(58)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 11))
        .axis_desc_style(("sans-serif", 12))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let mut labelled = false;
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|q| q.0 > 0.0 && q.1 > 0.0).collect();
        if pts.is_empty() {
            continue;
        }
        let style = s.colour.stroke_width(2);
        let anno = match s.line {
            Line::Solid => Some(chart.draw_series(LineSeries::new(pts.clone(), style)).map_err(err)?),
            Line::Dashed => Some(
                chart
                    .draw_series(DashedLineSeries::new(pts.clone(), 7, 4, style))
                    .map_err(err)?,
            ),
            Line::Dotted => Some(
                chart
                    .draw_series(DashedLineSeries::new(pts.clone(), 2, 3, style))
                    .map_err(err)?,
            ),
            Line::None => None,
        };
        if let (Some(anno), Some(label)) = (anno, &s.label) {
            let c = s.colour;
            let dashed = s.line != Line::Solid;
            anno.label(label.as_str()).legend(move |(x, y)| {
                let w = if dashed { 2 } else { 16 };
                PathElement::new(vec![(x, y), (x + w, y)], c.stroke_width(2))
            });
            labelled = true;
        }
        if let Some(m) = s.marker {
            let style = if s.hollow {
                s.colour.stroke_width(1)
            } else {
                s.colour.filled()
            };
            let r = 4;
            let d = r + 1;
            let diamond = vec![(0, -d), (d, 0), (0, d), (-d, 0), (0, -d)];
            let at = |q: &(f64, f64)| EmptyElement::at(*q);
            match m {
                Marker::Circle => chart
                    .draw_series(pts.iter().map(|q| at(q) + Circle::new((0, 0), r, style)))
                    .map(drop),
                Marker::Triangle => chart
                    .draw_series(pts.iter().map(|q| at(q) + TriangleMarker::new((0, 0), d, style)))
                    .map(drop),
                Marker::Square => chart
                    .draw_series(pts.iter().map(|q| at(q) + Rectangle::new([(-r, -r), (r, r)], style)))
                    .map(drop),
                Marker::Diamond if style.filled => chart
                    .draw_series(pts.iter().map(|q| at(q) + Polygon::new(diamond.clone(), style)))
                    .map(drop),
                Marker::Diamond => chart
                    .draw_series(pts.iter().map(|q| at(q) + PathElement::new(diamond.clone(), style)))
                    .map(drop),
                Marker::Cross => chart
                    .draw_series(pts.iter().map(|q| at(q) + Cross::new((0, 0), r, style)))
                    .map(drop),
            }
            .map_err(err)?;
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(p.legend.clone())
            .label_font(("sans-serif", 11))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

const PANEL_W: u32 = 440;
const PANEL_H: u32 = 340;
const LEGEND_W: u32 = 230;
const TITLE_H: u32 = 44;
const NOTE_H: u32 = 28;

/// The `tradeoff` figure: a row of panels (a), rows of panels (b) below it, a legend column
/// (label, colour, marker) on the right and a note at the bottom.
pub fn tradeoff_figure(
    title: &str,
    top: Vec<Panel>,
    bottom: Vec<Vec<Panel>>,
    legend: &[(String, Rgb, Option<Marker>)],
    note: &str,
) -> Result<String> {
    crate::output::fonts::register();
    let cols = bottom.iter().map(Vec::len).chain([top.len()]).max().unwrap_or(1).max(1) as u32;
    let rows = 1 + bottom.len() as u32;
    let (w, h) = (cols * PANEL_W + LEGEND_W, TITLE_H + rows * PANEL_H + NOTE_H);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (head, rest) = root.split_vertically(TITLE_H);
        head.draw(&Text::new(title.to_string(), (12, 14), ("sans-serif", 16).into_font()))
            .map_err(err)?;
        let (body, foot) = rest.split_vertically(rows * PANEL_H);
        foot.draw(&Text::new(note.to_string(), (12, 6), ("sans-serif", 12).into_font()))
            .map_err(err)?;
        let (plots, side) = body.split_horizontally(cols * PANEL_W);
        let grid = plots.split_evenly((rows as usize, cols as usize));
        for (i, p) in top.iter().enumerate() {
            panel(&grid[i], p)?;
        }
        for (r, row) in bottom.iter().enumerate() {
            for (c, p) in row.iter().enumerate() {
                panel(&grid[(r + 1) * cols as usize + c], p)?;
            }
        }
        let mut y = 40;
        for (label, c, marker) in legend {
            match marker {
                Some(m) => draw_marker(&side, *m, (18, y), c.filled())?,
                None => side
                    .draw(&PathElement::new(vec![(8, y), (28, y)], c.stroke_width(3)))
                    .map_err(err)?,
            }
            side.draw(&Text::new(label.clone(), (36, y - 7), ("sans-serif", 13).into_font()))
                .map_err(err)?;
            y += 22;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// One colour map: per-target values at 2-D positions, coloured by `log10` of the value.
pub struct MapPanel {
    pub title: String,
    /// `(x, y, value)`; `None` values are drawn grey.
    pub points: Vec<(f64, f64, Option<f64>)>,
}

/// A perceptually ordered colour map (viridis, by linear interpolation between five stops).
pub fn viridis(t: f64) -> Rgb {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn map_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &MapPanel) -> Result<()> {
    let (chart_area, bar_area) = area.split_horizontally(PANEL_W - 84);
    let logs: Vec<f64> = p
        .points
        .iter()
        .filter_map(|q| q.2)
        .filter(|v| *v > 0.0 && v.is_finite())
        .map(f64::log10)
        .collect();
    let (mut lo, mut hi) = logs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 0.0);
    }
    if hi - lo < 1e-3 {
        lo -= 0.5;
        hi += 0.5;
    }
    let bound = |f: fn(&(f64, f64, Option<f64>)) -> f64| {
        let (a, b) = p
            .points
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if a.is_finite() {
            let pad = 0.03 * (b - a).max(1e-300);
            (a - pad, b + pad)
        } else {
            (0.0, 1.0)
        }
    };
    let (x0, x1) = bound(|q| q.0);
    let (y0, y1) = bound(|q| q.1);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&p.title, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .label_style(("sans-serif", 10))
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&|v| format!("{v:.3}"))
        .y_label_formatter(&|v| format!("{v:.3}"))
        .draw()
        .map_err(err)?;
    let r = (300.0 / (p.points.len().max(1) as f64).sqrt()).clamp(1.0, 5.0) as i32;
    chart
        .draw_series(p.points.iter().map(|&(x, y, v)| {
            let c = match v {
                Some(v) if v > 0.0 && v.is_finite() => viridis((v.log10() - lo) / (hi - lo)),
                Some(0.0) => viridis(0.0),
                _ => RGBColor(190, 190, 190),
            };
            EmptyElement::at((x, y)) + Rectangle::new([(-r, -r), (r, r)], c.filled())
        }))
        .map_err(err)?;
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(36)
        .margin_bottom(38)
        .margin_left(6)
        .set_label_area_size(LabelAreaPosition::Right, 48)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(err)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(5)
        .y_label_formatter(&|v| format!("{:.0e}", 10f64.powf(*v)))
        .label_style(("sans-serif", 10))
        .draw()
        .map_err(err)?;
    let steps = 60;
    bar.draw_series((0..steps).map(|i| {
        let a = lo + (hi - lo) * i as f64 / steps as f64;
        let b = lo + (hi - lo) * (i + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], viridis((i as f64 + 0.5) / steps as f64).filled())
    }))
    .map_err(err)?;
    Ok(())
}

/// A grid of colour maps, two per row.
pub fn map_figure(title: &str, panels: &[MapPanel], note: &str) -> Result<String> {
    crate::output::fonts::register();
    let cols = 2u32.min(panels.len().max(1) as u32);
    let rows = (panels.len() as u32).div_ceil(cols).max(1);
    let (w, h) = (cols * PANEL_W, TITLE_H + rows * PANEL_H + NOTE_H);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (head, rest) = root.split_vertically(TITLE_H);
        head.draw(&Text::new(title.to_string(), (12, 14), ("sans-serif", 16).into_font()))
            .map_err(err)?;
        let (body, foot) = rest.split_vertically(rows * PANEL_H);
        foot.draw(&Text::new(note.to_string(), (12, 6), ("sans-serif", 12).into_font()))
            .map_err(err)?;
        let grid = body.split_evenly((rows as usize, cols as usize));
        for (area, p) in grid.iter().zip(panels) {
            map_panel(area, p)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}
