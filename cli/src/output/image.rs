//! `--image map.png|map.svg`: one evaluated quantity of a 2-D grid as a colour map with axes, a
//! colour bar and a title. A quantity of both signs gets a diverging map (ColorBrewer's RdBu,
//! blue below zero, white at zero, red above) over a range symmetric about zero; any other a
//! sequential one (viridis); the range is that of the 1st to 99th percentile, with a note under
//! the bar when values beyond it are drawn in the end colours. Grid points whose target is not ok are drawn as a grey checkerboard
//! marked "no data" beside the colour bar, never as a colour of the scale.
//!
//! PNG is drawn by plotters' bitmap backend (text by ab_glyph with the embedded font, `fonts`);
//! SVG by its SVG backend, with the map embedded as a PNG `<image>` so that a 512 × 512 grid does
//! not become 262 144 rectangles.

use crate::failure::Failure;
use crate::flags::grid::GridArgs;
use crate::input::grid::Grid;
use crate::output::plot::viridis;
use crate::output::safe_file::refuse_stdout;
use crate::output::{Need, OutputFile, Results};
use base64::prelude::{BASE64_STANDARD, Engine as _};
use plotters::coord::Shift;
use plotters::element::BitMapElement;
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;

/// What to draw.
pub struct Map<'a> {
    pub grid: &'a Grid,
    /// One value per grid point (x fastest); NaN: no data.
    pub values: &'a [f64],
    pub title: String,
    /// The colour bar's label (the quantity's name, and its units where known).
    pub label: String,
    /// Axis labels, in grid-axis order.
    pub axis_labels: [String; 2],
}

/// ColorBrewer RdBu (11 classes), from negative (blue) through white to positive (red).
const RDBU: [(u8, u8, u8); 11] = [
    (5, 48, 97),
    (33, 102, 172),
    (67, 147, 195),
    (146, 197, 222),
    (209, 229, 240),
    (247, 247, 247),
    (253, 219, 199),
    (244, 165, 130),
    (214, 96, 77),
    (178, 24, 43),
    (103, 0, 31),
];

fn diverging(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0) * (RDBU.len() - 1) as f64;
    let i = (t.floor() as usize).min(RDBU.len() - 2);
    let f = t - i as f64;
    let (a, b) = (RDBU[i], RDBU[i + 1]);
    let mix = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The two greys of the "no data" checkerboard, and its square in pixels.
const NO_DATA: [RGBColor; 2] = [RGBColor(200, 200, 200), RGBColor(150, 150, 150)];
const CHECKER: u32 = 4;

/// The colour scale of a map.
struct Scale {
    lo: f64,
    hi: f64,
    diverging: bool,
    /// Some values lie beyond `lo..hi`.
    clipped: bool,
}

impl Scale {
    /// The range of the finite values between their 1st and 99th percentiles (values beyond are
    /// drawn in the end colours, and `clipped` says so): one extrapolated target at the edge of
    /// the particles should not wash out the map. Symmetric about 0 for values of both signs.
    fn of(values: &[f64]) -> Scale {
        let mut finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        if finite.is_empty() {
            return Scale {
                lo: 0.0,
                hi: 1.0,
                diverging: false,
                clipped: false,
            };
        }
        finite.sort_by(f64::total_cmp);
        let at = |p: f64| finite[((finite.len() - 1) as f64 * p).round() as usize];
        let (lo, hi) = (at(0.01), at(0.99));
        let clipped = finite[0] < lo || finite[finite.len() - 1] > hi;
        if lo < 0.0 && hi > 0.0 {
            let m = lo.abs().max(hi);
            return Scale {
                lo: -m,
                hi: m,
                diverging: true,
                clipped,
            };
        }
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 1e-3 };
            (lo - pad, hi + pad)
        };
        Scale {
            lo,
            hi,
            diverging: false,
            clipped,
        }
    }

    fn colour(&self, v: f64) -> RGBColor {
        let t = ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0);
        if self.diverging { diverging(t) } else { viridis(t) }
    }
}

/// A tick label: plain for moderate magnitudes, scientific otherwise, never `-0`.
fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// Pixel sizes of the figure's parts.
struct Layout {
    /// The plotting area (the map itself).
    pw: u32,
    ph: u32,
    left: u32,
    top: u32,
    bottom: u32,
    bar: u32,
}

impl Layout {
    fn of(grid: &Grid) -> Layout {
        // The map keeps the extent's aspect ratio within a 600 × 600 box (at most 4:1).
        let (wx, wy) = (grid.upper[0] - grid.lower[0], grid.upper[1] - grid.lower[1]);
        let ratio = (wx / wy).clamp(0.25, 4.0);
        let (pw, ph) = if ratio >= 1.0 {
            (600, (600.0 / ratio).round() as u32)
        } else {
            ((600.0 * ratio).round() as u32, 600)
        };
        Layout {
            pw,
            ph,
            left: 80,
            top: 56,
            bottom: 84,
            bar: 170,
        }
    }

    fn size(&self) -> (u32, u32) {
        (self.left + self.pw + 24 + self.bar, self.top + self.ph + self.bottom)
    }
}

/// The map's pixels at the plotting area's size (nearest grid point; y up), RGB.
fn raster(map: &Map, scale: &Scale, w: u32, h: u32) -> Vec<u8> {
    let (nx, ny) = (map.grid.counts[0], map.grid.counts[1]);
    let mut out = Vec::with_capacity((w * h * 3) as usize);
    for py in 0..h {
        let iy = ny - 1 - ((py as usize * ny) / h as usize).min(ny - 1);
        for px in 0..w {
            let ix = ((px as usize * nx) / w as usize).min(nx - 1);
            let v = map.values[iy * nx + ix];
            let c = if v.is_finite() {
                scale.colour(v)
            } else {
                NO_DATA[((px / CHECKER + py / CHECKER) % 2) as usize]
            };
            out.extend_from_slice(&[c.0, c.1, c.2]);
        }
    }
    out
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Everything but the map's pixels; returns the plotting area's top-left pixel.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &Map,
    scale: &Scale,
    l: &Layout,
) -> Result<(i32, i32), String> {
    let font = crate::output::fonts::FAMILY;
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = l.size();
    let (main, side) = root.split_horizontally(w - l.bar);
    let (x0, x1) = (map.grid.lower[0], map.grid.upper[0]);
    let (y0, y1) = (map.grid.lower[1], map.grid.upper[1]);
    let mut chart = ChartBuilder::on(&main)
        .margin_top(l.top)
        .margin_right(24)
        .x_label_area_size(l.bottom)
        .y_label_area_size(l.left)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .x_desc(map.axis_labels[0].as_str())
        .y_desc(map.axis_labels[1].as_str())
        .label_style((font, 14))
        .axis_desc_style((font, 16))
        .draw()
        .map_err(err)?;
    root.draw(&Text::new(map.title.clone(), (16, 18), (font, 18).into_font()))
        .map_err(err)?;
    let (xr, yr) = chart.plotting_area().get_pixel_range();

    // The colour bar, as tall as the map.
    let (bar_area, _) = side.split_vertically(l.top + l.ph);
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(l.top)
        .margin_left(8)
        .set_label_area_size(LabelAreaPosition::Right, 84)
        .build_cartesian_2d(0.0..1.0, scale.lo..scale.hi)
        .map_err(err)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(7)
        .y_label_formatter(&|v| tick(*v))
        .label_style((font, 13))
        .draw()
        .map_err(err)?;
    let steps = 100;
    bar.draw_series((0..steps).map(|i| {
        let a = scale.lo + (scale.hi - scale.lo) * i as f64 / steps as f64;
        let b = scale.lo + (scale.hi - scale.lo) * (i + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], scale.colour(0.5 * (a + b)).filled())
    }))
    .map_err(err)?;
    let bx = (w - l.bar + 8) as i32;
    side.draw(&Text::new(
        map.label.clone(),
        (8, (l.top as i32) - 22),
        (font, 15).into_font(),
    ))
    .map_err(err)?;
    if scale.clipped {
        let y = (l.top + l.ph + 40) as i32;
        side.draw(&Text::new("scale: 1st–99th", (8, y), (font, 12).into_font()))
            .map_err(err)?;
        side.draw(&Text::new("percentile, clipped", (8, y + 15), (font, 12).into_font()))
            .map_err(err)?;
    }
    // The "no data" key below the bar: the checkerboard's two greys.
    let ky = (l.top + l.ph + 14) as i32;
    for (i, c) in NO_DATA.iter().enumerate() {
        let x = bx - (w - l.bar) as i32 + 8 * i as i32;
        side.draw(&Rectangle::new([(x, ky), (x + 8, ky + 16)], c.filled()))
            .map_err(err)?;
    }
    side.draw(&Text::new(
        "no data",
        (bx - (w - l.bar) as i32 + 22, ky),
        (font, 14).into_font(),
    ))
    .map_err(err)?;
    Ok((xr.start, yr.start))
}

fn png_bytes(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(err)?;
        writer.write_image_data(rgb).map_err(err)?;
    }
    Ok(out)
}

/// Renders `map` to `path` (.png, or .svg by extension), as `output::safe_file` writes.
pub fn render(path: &Path, map: &Map) -> Result<(), Failure> {
    crate::output::fonts::register();
    let cannot = |e: &dyn std::fmt::Display| Failure(format!("cannot write {}: {e}", path.display()));
    let svg = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    let scale = Scale::of(map.values);
    let l = Layout::of(map.grid);
    let (w, h) = l.size();
    let pixels = raster(map, &scale, l.pw, l.ph);
    let mut out = OutputFile::create("--image", path, Need::Stream)?;
    if svg {
        let mut text = String::new();
        let at = {
            let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
            let at = draw(&root, map, &scale, &l).map_err(|e| cannot(&e))?;
            root.present().map_err(|e| cannot(&e))?;
            at
        };
        let png = png_bytes(&pixels, l.pw, l.ph).map_err(|e| cannot(&e))?;
        let image = format!(
            r#"<image x="{}" y="{}" width="{}" height="{}" preserveAspectRatio="none" href="data:image/png;base64,{}"/>"#,
            at.0,
            at.1,
            l.pw,
            l.ph,
            BASE64_STANDARD.encode(png)
        );
        // After the background, before the axes: the axes are drawn over the map's edge.
        let insert = text
            .find("<rect")
            .and_then(|i| text[i..].find("/>").map(|j| i + j + 2))
            .unwrap_or(text.len());
        text.insert_str(insert, &format!("\n{image}"));
        out.write_all(text.as_bytes()).map_err(|e| cannot(&e))?;
    } else {
        let mut buffer = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
            let at = draw(&root, map, &scale, &l).map_err(|e| cannot(&e))?;
            let element = BitMapElement::with_owned_buffer(at, (l.pw, l.ph), pixels)
                .ok_or_else(|| cannot(&"the map's pixel buffer has the wrong size"))?;
            root.draw(&element).map_err(|e| cannot(&e))?;
            root.present().map_err(|e| cannot(&e))?;
        }
        let png = png_bytes(&buffer, w, h).map_err(|e| cannot(&e))?;
        out.write_all(&png).map_err(|e| cannot(&e))?;
    }
    out.commit()
}

/// The quantity `--image` draws (checked before the work): `--show`, or the first output column.
/// `rcond` may be shown too.
pub fn quantity<'q>(
    args: &GridArgs,
    grid: Option<&Grid>,
    quantities: &'q [String],
) -> Result<Option<&'q str>, Failure> {
    if let Some(path) = &args.image {
        refuse_stdout("--image", path, "it carries the CSV without --out")?;
    }
    let (Some(path), Some(grid)) = (&args.image, grid) else {
        return Ok(None);
    };
    if grid.axes.len() != 2 {
        return Err(Failure(format!(
            "--image {}: a map needs a grid over two axes (this one has {}; slice a 3-D box with --slice)",
            path.display(),
            grid.axes.len()
        )));
    }
    const RCOND: &str = "rcond";
    match args.show.as_deref() {
        None => Ok(quantities.first().map(String::as_str)),
        Some(RCOND) => Ok(Some(RCOND)),
        Some(name) => match quantities.iter().find(|q| *q == name) {
            Some(q) => Ok(Some(q.as_str())),
            None => Err(Failure(format!(
                "--show {name}: not an output column of this run (they are {}, and rcond)",
                quantities.join(", ")
            ))),
        },
    }
}

/// Draws the map of `shown` over the grid.
pub fn render_results(path: &Path, grid: &Grid, r: &Results, shown: &str) -> Result<(), Failure> {
    let values: Vec<f64> = if shown == "rcond" {
        (0..r.evaluation.len())
            .map(|t| r.evaluation.rcond(t).unwrap_or(f64::NAN))
            .collect()
    } else {
        r.data().find(|c| c.name == shown).map(|c| c.values).unwrap_or_default()
    };
    let axes = ["x", "y", "z"];
    let slice = grid.slice_text();
    let config = &r.info;
    let get = |k: &str| {
        config
            .pairs
            .iter()
            .find(|(n, _)| *n == k)
            .map(|(_, v)| v.as_str())
            .unwrap_or("")
    };
    let title = format!(
        "{shown} from {}{}{}  (order {}, {})",
        r.snapshot.describe(),
        if slice.is_empty() { "" } else { " at " },
        slice,
        get("order"),
        get("kernel"),
    );
    let map = Map {
        grid,
        values: &values,
        title,
        label: shown.to_string(),
        axis_labels: [axes[grid.axes[0]].to_string(), axes[grid.axes[1]].to_string()],
    };
    render(path, &map)
}
