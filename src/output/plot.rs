//! Figures as PNG and SVG (plotters, with the bundled DejaVu Sans font, so
//! no system font libraries are needed). Each figure is a grid of panels:
//! line plots or heat maps. Files are written to the temporary names the
//! run's [`super::OutputSet`] gives them, which renames them when complete.

use crate::error::EtdeError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static FONT_ONCE: std::sync::Once = std::sync::Once::new();

fn ensure_font() {
    FONT_ONCE.call_once(|| {
        // The bundled font is valid; a failure would only lose the text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line of a line plot.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Colour index into the palette.
    pub color: usize,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// A marker at every point (values at integers, e.g. per delay).
    pub markers: bool,
    /// A shaded band `(x, low, high)` under the line (e.g. ± one standard
    /// error of a simulated curve).
    pub band: Vec<(f64, f64, f64)>,
}

/// A line plot.
#[derive(Debug, Clone, Default)]
pub struct LinePanel {
    /// Title.
    pub title: String,
    /// x-axis label (with units).
    pub x_label: String,
    /// y-axis label (with units).
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Vertical marker lines (e.g. the cut at ±Δ).
    pub vlines: Vec<f64>,
    /// Fixed y range (else from the data).
    pub y_range: Option<(f64, f64)>,
    /// The x values are integers (delays, periods): ticks only there.
    pub x_integer: bool,
    /// Logarithmic x axis (drawn linear if the data are not all > 0).
    pub log_x: bool,
    /// Logarithmic y axis (drawn linear if the data are not all > 0).
    pub log_y: bool,
}

/// Whether positive values from `lo` to `hi` span more than a decade (the
/// figures' rule for a logarithmic axis).
pub(crate) fn spans_decades(lo: f64, hi: f64) -> bool {
    lo > 0.0 && hi.is_finite() && hi > 10.0 * lo
}

/// A heat map of `values[i * x.len() + j]` at `(x[j], y[i])`.
#[derive(Debug, Clone)]
pub struct HeatPanel {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Column coordinates.
    pub x: Vec<f64>,
    /// Row coordinates.
    pub y: Vec<f64>,
    /// Values, row-major.
    pub values: Vec<f64>,
    /// Colour-scale range.
    pub range: (f64, f64),
    /// The colour scale's quantity with its units, drawn beside the colour
    /// bar (e.g. `density [1/state^2]`).
    pub scale_label: String,
    /// Closed curves drawn over the map (e.g. the trigger ellipse).
    pub overlay: Vec<Vec<(f64, f64)>>,
    /// Both axes in the same units (a density over the state plane): the
    /// same units per pixel on both, so ellipses keep their shape.
    pub equal_aspect: bool,
}

/// A panel.
#[derive(Debug, Clone)]
pub enum Panel {
    /// Lines.
    Lines(LinePanel),
    /// Heat map.
    Heat(HeatPanel),
}

/// A figure: panels on a grid with `cols` columns.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Columns of the grid.
    pub cols: usize,
    /// Size of one panel in pixels.
    pub panel_size: (u32, u32),
}

/// Okabe and Ito's colour-blind-safe palette (blue, vermillion, bluish
/// green, reddish purple, orange, sky blue, yellow, grey).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
    RGBColor(110, 110, 110),
];

/// Pixel sizes times the resolution's scale (`dpi / 96`; 1 for SVG).
#[derive(Debug, Clone, Copy)]
struct Scale(f64);

impl Scale {
    fn px(self, v: u32) -> u32 {
        (f64::from(v) * self.0).round() as u32
    }

    fn font(self, pt: u32) -> (&'static str, f64) {
        ("sans-serif", f64::from(pt) * self.0)
    }
}

/// The figures' default resolution (PNG pixels per inch at scale 1).
pub const BASE_DPI: u32 = 96;

/// Colour index drawn in black.
pub(crate) const BLACK_INDEX: usize = usize::MAX;

fn color(i: usize) -> RGBColor {
    if i == BLACK_INDEX {
        RGBColor(0, 0, 0)
    } else {
        PALETTE[i % PALETTE.len()]
    }
}

/// Map `t ∈ [0, 1]` to a perceptually ordered blue→yellow colour.
fn heat_color(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let x = t * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    RGBColor((a.0 + f * (b.0 - a.0)) as u8, (a.1 + f * (b.1 - a.1)) as u8, (a.2 + f * (b.2 - a.2)) as u8)
}

/// A drawable range around `[lo, hi]`: finite, ordered, wide against its
/// magnitude (plotters' tick search does not end on an infinite, empty
/// or rounding-thin range); constant data gets ±10 % around it.
fn drawable(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite()) {
        return (0.0, 1.0);
    }
    let scale = lo.abs().max(hi.abs());
    if hi - lo > 1e-6 * scale && hi > lo {
        return (lo, hi);
    }
    let mid = 0.5 * (lo + hi);
    let half = if scale > 0.0 { 0.1 * scale } else { 1.0 };
    (mid - half, mid + half)
}

fn bounds(points: impl Iterator<Item = (f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    // No finite point at all (an empty panel) gives a unit box.
    let (x0, x1) = drawable(x0, x1);
    let (y0, y1) = drawable(y0, y1);
    let pad = 0.05 * (y1 - y0);
    if (y1 + pad).is_finite() && (y0 - pad).is_finite() {
        ((x0, x1), (y0 - pad, y1 + pad))
    } else {
        ((x0, x1), (y0, y1))
    }
}

fn draw_lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &LinePanel,
    sc: Scale,
) -> Result<(), String> {
    let bands = p.series.iter().flat_map(|s| s.band.iter().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]));
    let ((x0, x1), (y0, y1)) = bounds(p.series.iter().flat_map(|s| s.points.iter().copied()).chain(bands));
    let (y0, y1) = p.y_range.map_or((y0, y1), |(a, b)| drawable(a, b));
    let positive = |f: fn(&(f64, f64)) -> f64| {
        p.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|v| v.0.is_finite() && v.1.is_finite())
            .all(|v| f(v) > 0.0)
    };
    let log_x = p.log_x && x0 > 0.0 && positive(|v| v.0);
    let log_y = p.log_y && positive(|v| v.1);
    // A log axis runs over the data's own (unpadded) positive range.
    let (ly0, ly1) = {
        let ys =
            p.series.iter().flat_map(|s| s.points.iter().map(|v| v.1)).filter(|v| v.is_finite() && *v > 0.0);
        let (lo, hi) = ys.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        if lo.is_finite() && hi > lo {
            (lo / 1.2, hi * 1.2)
        } else {
            (y0.max(f64::MIN_POSITIVE), y1.max(1.0))
        }
    };
    let mut cb = ChartBuilder::on(area);
    cb.caption(&p.title, sc.font(17))
        .margin(sc.px(8))
        .x_label_area_size(sc.px(42))
        .y_label_area_size(sc.px(62));
    let e = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    match (log_x, log_y) {
        (false, false) => fill_lines(
            cb.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?,
            p,
            sc,
            (x0, x1),
            (y0, y1),
            (false, false),
        ),
        (true, false) => fill_lines(
            cb.build_cartesian_2d((x0..x1).log_scale(), y0..y1).map_err(e)?,
            p,
            sc,
            (x0, x1),
            (y0, y1),
            (true, false),
        ),
        (false, true) => fill_lines(
            cb.build_cartesian_2d(x0..x1, (ly0..ly1).log_scale()).map_err(e)?,
            p,
            sc,
            (x0, x1),
            (ly0, ly1),
            (false, true),
        ),
        (true, true) => fill_lines(
            cb.build_cartesian_2d((x0..x1).log_scale(), (ly0..ly1).log_scale()).map_err(e)?,
            p,
            sc,
            (x0, x1),
            (ly0, ly1),
            (true, true),
        ),
    }
}

/// An integer's tick label, nothing between integers.
fn integer_tick(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        format!("{}", v.round() as i64)
    } else {
        String::new()
    }
}

/// A tick label with no trailing zeros of the axis' step (`0.5`, `2`).
fn plain_tick(v: &f64) -> String {
    let t = format!("{v:.6}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".into()
    } else {
        t.to_string()
    }
}

/// A log axis' tick label: powers of ten (and 2 and 5 times them), in
/// plain notation from 1e-3 to 1e4, else as `1e-5`; nothing between.
fn log_tick(v: &f64) -> String {
    if !(v.is_finite() && *v > 0.0) {
        return String::new();
    }
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    let m = [1.0, 2.0, 5.0, 10.0].into_iter().position(|k| (m / k - 1.0).abs() < 1e-6);
    match m {
        Some(i) => {
            let (k, e) = if i == 3 { (1.0, e + 1.0) } else { ([1.0, 2.0, 5.0][i], e) };
            if (-3.0..=4.0).contains(&e) {
                plain_tick(&(k * 10f64.powf(e)))
            } else {
                format!("{k}e{e}")
            }
        }
        None => String::new(),
    }
}

/// The mesh, bands, lines, markers and legend of a line panel on `chart`.
fn fill_lines<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    p: &LinePanel,
    sc: Scale,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    (log_x, log_y): (bool, bool),
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let e = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let integer_labels = ((x1 - x0).round() as usize + 1).clamp(2, 11);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(sc.font(13))
        .axis_desc_style(sc.font(14))
        .bold_line_style(RGBColor(225, 225, 225))
        .max_light_lines(0);
    if log_x {
        mesh.x_label_formatter(&log_tick);
    } else if p.x_integer {
        mesh.x_labels(integer_labels).x_label_formatter(&integer_tick);
    } else {
        mesh.x_label_formatter(&plain_tick);
    }
    mesh.y_label_formatter(if log_y { &log_tick } else { &plain_tick });
    mesh.draw().map_err(e)?;
    for &v in &p.vlines {
        if v >= x0 && v <= x1 {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(v, y0), (v, y1)],
                    4,
                    4,
                    RGBColor(120, 120, 120).into(),
                ))
                .map_err(e)?;
        }
    }
    for s in p.series.iter().filter(|s| !s.band.is_empty()) {
        let c = color(s.color);
        let mut outline: Vec<(f64, f64)> = s.band.iter().map(|&(x, lo, _)| (x, lo)).collect();
        outline.extend(s.band.iter().rev().map(|&(x, _, hi)| (x, hi)));
        chart.draw_series(std::iter::once(Polygon::new(outline, c.mix(0.22).filled()))).map_err(e)?;
    }
    let mut any_label = false;
    for s in &p.series {
        let c = color(s.color);
        let style = ShapeStyle::from(c).stroke_width(sc.px(2));
        if s.markers {
            let r = sc.px(3);
            chart.draw_series(s.points.iter().map(|&pt| Circle::new(pt, r, c.filled()))).map_err(e)?;
        }
        let drawn = if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(s.points.clone(), sc.px(8), sc.px(5), style))
                .map_err(e)?
        } else {
            chart.draw_series(LineSeries::new(s.points.clone(), style)).map_err(e)?
        };
        if !s.label.is_empty() {
            any_label = true;
            let (dashed, w, banded) = (s.dashed, sc.px(2), !s.band.is_empty());
            let len = sc.px(20) as i32;
            drawn.label(s.label.as_str()).legend(move |(x, y)| {
                let line = if dashed { vec![(x, y), (x + len / 2, y)] } else { vec![(x, y), (x + len, y)] };
                let band = if banded {
                    Rectangle::new([(x, y - len / 4), (x + len, y + len / 4)], c.mix(0.22).filled())
                } else {
                    Rectangle::new([(x, y), (x, y)], WHITE.mix(0.0).filled())
                };
                EmptyElement::at((0, 0)) + band + PathElement::new(line, ShapeStyle::from(c).stroke_width(w))
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(sc.font(12))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Width of a heat panel's colour-bar column (bar, ticks, label), pixels.
const BAR_WIDTH: u32 = 120;

/// Labels longer than this also go into the title (the bar's side holds
/// about this many characters).
const BAR_LABEL_FITS: usize = 40;

/// Cell edges of coordinate `i` of `v` (midpoints between neighbours).
fn cell(v: &[f64], i: usize) -> (f64, f64) {
    let n = v.len();
    let lo = if i == 0 {
        v[0] - 0.5 * (v.get(1).copied().unwrap_or(v[0] + 1.0) - v[0])
    } else {
        0.5 * (v[i - 1] + v[i])
    };
    let hi = if i + 1 == n {
        v[n - 1] + 0.5 * (v[n - 1] - v[n.saturating_sub(2)])
    } else {
        0.5 * (v[i] + v[i + 1])
    };
    (lo, hi)
}

/// Ranges holding `x` and `y` with the same data units per pixel on a
/// plotting area of `px` pixels: the axis that would be drawn at the
/// finer scale is widened about its centre.
pub fn equal_aspect(x: (f64, f64), y: (f64, f64), px: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let (w, h) = (f64::from(px.0.max(1)), f64::from(px.1.max(1)));
    let (sx, sy) = ((x.1 - x.0) / w, (y.1 - y.0) / h);
    if !(sx.is_finite() && sy.is_finite() && sx > 0.0 && sy > 0.0) {
        return (x, y);
    }
    let s = sx.max(sy);
    let widen = |r: (f64, f64), len: f64| {
        let (mid, half) = (0.5 * (r.0 + r.1), 0.5 * s * len);
        (mid - half, mid + half)
    };
    (widen(x, w), widen(y, h))
}

/// What a heat panel drew: the plotting area's size in pixels, the data
/// ranges of its axes, the title and the colour bar's label.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatLayout {
    /// Plotting area (inside the axes), pixels.
    pub plot_px: (u32, u32),
    /// x range drawn.
    pub x_range: (f64, f64),
    /// y range drawn.
    pub y_range: (f64, f64),
    /// The title drawn above the map.
    pub title: String,
    /// The label drawn beside the colour bar.
    pub bar_label: String,
}

fn draw_heat<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &HeatPanel,
    sc: Scale,
) -> Result<HeatLayout, String> {
    if p.x.is_empty() || p.y.is_empty() || p.values.len() < p.x.len() * p.y.len() {
        return Err(format!("heat map {:?} has no values to draw", p.title));
    }
    let (plot_area, bar_area) =
        area.split_horizontally(area.dim_in_pixel().0.saturating_sub(sc.px(BAR_WIDTH)));
    let data_x = drawable(cell(&p.x, 0).0, cell(&p.x, p.x.len() - 1).1);
    let data_y = drawable(cell(&p.y, 0).0, cell(&p.y, p.y.len() - 1).1);
    let title = if p.scale_label.chars().count() > BAR_LABEL_FITS {
        format!("{} [{}]", p.title, p.scale_label)
    } else {
        p.title.clone()
    };
    let titled = plot_area.titled(&title, sc.font(15)).map_err(|e| e.to_string())?;
    // The plotting area's pixels once the title, margins and label areas
    // are taken: measured on a chart that draws nothing.
    let px = {
        let probe = ChartBuilder::on(&titled)
            .margin(sc.px(8))
            .x_label_area_size(sc.px(40))
            .y_label_area_size(sc.px(55))
            .build_cartesian_2d(data_x.0..data_x.1, data_y.0..data_y.1)
            .map_err(|e| e.to_string())?;
        probe.plotting_area().dim_in_pixel()
    };
    let (xr, yr) = if p.equal_aspect { equal_aspect(data_x, data_y, px) } else { (data_x, data_y) };
    let mut chart = ChartBuilder::on(&titled)
        .margin(sc.px(8))
        .x_label_area_size(sc.px(40))
        .y_label_area_size(sc.px(55))
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(sc.font(13))
        .axis_desc_style(sc.font(14))
        .x_label_formatter(&plain_tick)
        .y_label_formatter(&plain_tick)
        .draw()
        .map_err(|e| e.to_string())?;
    let (lo, hi) = p.range;
    let span = if hi > lo { hi - lo } else { 1.0 };
    let q = p.x.len();
    chart
        .draw_series((0..p.y.len()).flat_map(|i| {
            (0..q).map(move |j| {
                let (x0, x1) = cell(&p.x, j);
                let (y0, y1) = cell(&p.y, i);
                let v = p.values[i * q + j];
                let c = if v.is_finite() { heat_color((v - lo) / span) } else { RGBColor(200, 200, 200) };
                Rectangle::new([(x0, y0), (x1, y1)], c.filled())
            })
        }))
        .map_err(|e| e.to_string())?;
    for curve in &p.overlay {
        chart
            .draw_series(LineSeries::new(curve.iter().copied(), WHITE.stroke_width(sc.px(2))))
            .map_err(|e| e.to_string())?;
    }
    // Colour bar with its quantity and units beside it.
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(sc.px(30))
        .margin_bottom(sc.px(48))
        .margin_right(sc.px(5))
        .y_label_area_size(sc.px(80))
        .build_cartesian_2d(0.0..1.0, lo..(lo + span))
        .map_err(|e| e.to_string())?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(p.scale_label.as_str())
        .label_style(sc.font(12))
        .axis_desc_style(sc.font(13))
        .draw()
        .map_err(|e| e.to_string())?;
    let steps = 64;
    bar.draw_series((0..steps).map(|k| {
        let a = lo + span * k as f64 / steps as f64;
        let b = lo + span * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], heat_color((k as f64 + 0.5) / steps as f64).filled())
    }))
    .map_err(|e| e.to_string())?;
    Ok(HeatLayout {
        plot_px: chart.plotting_area().dim_in_pixel(),
        x_range: xr,
        y_range: yr,
        title,
        bar_label: p.scale_label.clone(),
    })
}

/// Draw one heat panel alone as SVG text of `size` pixels, with its layout
/// (for checks of what a figure shows without comparing images).
pub fn heat_svg(p: &HeatPanel, size: (u32, u32)) -> Result<(String, HeatLayout), EtdeError> {
    ensure_font();
    let mut text = String::new();
    let layout = {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| EtdeError::Output { path: "svg".into(), msg: e.to_string() })?;
        let l =
            draw_heat(&root, p, Scale(1.0)).map_err(|e| EtdeError::Output { path: "svg".into(), msg: e })?;
        root.present().map_err(|e| EtdeError::Output { path: "svg".into(), msg: e.to_string() })?;
        l
    };
    Ok((text, layout))
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure, sc: Scale) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let cols = fig.cols.max(1);
    let rows = fig.panels.len().div_ceil(cols);
    let areas = root.split_evenly((rows, cols));
    for (panel, area) in fig.panels.iter().zip(&areas) {
        match panel {
            Panel::Lines(p) => draw_lines(area, p, sc)?,
            Panel::Heat(p) => {
                draw_heat(area, p, sc)?;
            }
        }
    }
    root.present().map_err(|e| e.to_string())
}

/// Draw the figure into `png` at `dpi` pixels per inch (a panel is
/// `panel_size` pixels at [`BASE_DPI`]) and `svg` (written in place: the
/// run's output set gives these temporary names and renames them).
pub fn save_to(fig: &Figure, png: &Path, svg: &Path, dpi: u32) -> Result<(), EtdeError> {
    ensure_font();
    let cols = fig.cols.max(1) as u32;
    let rows = fig.panels.len().div_ceil(fig.cols.max(1)) as u32;
    let size = (fig.panel_size.0 * cols, fig.panel_size.1 * rows);
    let sc = Scale(f64::from(dpi) / f64::from(BASE_DPI));
    let png_size = (sc.px(size.0), sc.px(size.1));
    let err = |p: &Path, e: String| EtdeError::Output { path: p.display().to_string(), msg: e };
    draw(BitMapBackend::new(png, png_size).into_drawing_area(), fig, sc).map_err(|e| err(png, e))?;
    draw(SVGBackend::new(svg, size).into_drawing_area(), fig, Scale(1.0)).map_err(|e| err(svg, e))
}

/// The figure as SVG text (for checks of its labels).
pub fn svg_text(fig: &Figure) -> Result<String, EtdeError> {
    ensure_font();
    let cols = fig.cols.max(1) as u32;
    let rows = fig.panels.len().div_ceil(fig.cols.max(1)) as u32;
    let size = (fig.panel_size.0 * cols, fig.panel_size.1 * rows);
    let mut text = String::new();
    draw(SVGBackend::with_string(&mut text, size).into_drawing_area(), fig, Scale(1.0))
        .map_err(|e| EtdeError::Output { path: "svg".into(), msg: e })?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_aspect_gives_both_axes_one_scale_and_holds_the_data() {
        // 20 × 5 units on 300 × 330 pixels: x is the coarser (0.0667/px), y is widened.
        let ((x0, x1), (y0, y1)) = equal_aspect((0.0, 20.0), (0.0, 5.0), (300, 330));
        assert!((((x1 - x0) / 300.0) / ((y1 - y0) / 330.0) - 1.0).abs() < 1e-14);
        assert_eq!((x0, x1), (0.0, 20.0));
        assert!(y0 < 0.0 && y1 > 5.0 && ((y0 + y1) / 2.0 - 2.5).abs() < 1e-14);
        // The other way round widens x.
        let ((x0, x1), (y0, y1)) = equal_aspect((0.0, 1.0), (-10.0, 10.0), (400, 200));
        assert_eq!((y0, y1), (-10.0, 10.0));
        assert!(((x1 - x0) / 400.0 - 20.0 / 200.0).abs() < 1e-14);
    }

    #[test]
    fn ranges_without_finite_data_are_drawable() {
        // An empty line panel (the order-4 --plot hang): a unit box (y padded by 5 %).
        assert_eq!(bounds(std::iter::empty()), ((0.0, 1.0), (-0.05, 1.05)));
        assert_eq!(drawable(f64::INFINITY, f64::INFINITY), (0.0, 1.0));
        assert_eq!(drawable(-1e308, 1e308), (0.0, 1.0));
        let (a, b) = drawable(3.0, 3.0);
        assert!(a < 3.0 && b > 3.0);
    }
}
