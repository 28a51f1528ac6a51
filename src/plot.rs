//! Figures as PNG and SVG (plotters, with the bundled DejaVu Sans font, so
//! no system font libraries are needed). Each figure is a grid of panels:
//! line plots or heat maps. Files are written under temporary names and
//! renamed when complete.

use crate::error::EtdeError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
static FONT_ONCE: std::sync::Once = std::sync::Once::new();

fn ensure_font() {
    FONT_ONCE.call_once(|| {
        // The bundled font is valid; a failure would only lose the text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line of a line plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Colour index into the palette.
    pub color: usize,
    /// Dashed instead of solid.
    pub dashed: bool,
}

/// A line plot.
#[derive(Debug, Clone)]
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
    /// Name of the colour-scale quantity (shown in the title).
    pub scale_label: String,
    /// Closed curves drawn over the map (e.g. the trigger ellipse).
    pub overlay: Vec<Vec<(f64, f64)>>,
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

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Colour index drawn in black.
pub const BLACK_INDEX: usize = usize::MAX;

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
    if x0.partial_cmp(&x1) != Some(std::cmp::Ordering::Less) {
        x1 = x0 + 1.0;
    }
    let scale = y0.abs().max(y1.abs());
    if (y1 - y0).partial_cmp(&(1e-6 * scale)) != Some(std::cmp::Ordering::Greater) {
        // Constant data (up to rounding): show ±10 % around it.
        let mid = 0.5 * (y0 + y1);
        let half = if scale > 0.0 { 0.1 * scale } else { 1.0 };
        (y0, y1) = (mid - half, mid + half);
    }
    let pad = 0.05 * (y1 - y0);
    ((x0, x1), (y0 - pad, y1 + pad))
}

fn draw_lines<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &LinePanel) -> Result<(), String> {
    let ((x0, x1), (y0, y1)) = bounds(p.series.iter().flat_map(|s| s.points.iter().copied()));
    let (y0, y1) = p.y_range.unwrap_or((y0, y1));
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    for &v in &p.vlines {
        if v >= x0 && v <= x1 {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(v, y0), (v, y1)],
                    4,
                    4,
                    RGBColor(120, 120, 120).into(),
                ))
                .map_err(|e| e.to_string())?;
        }
    }
    let mut any_label = false;
    for s in &p.series {
        let c = color(s.color);
        let style = ShapeStyle::from(c).stroke_width(2);
        let drawn = if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(s.points.clone(), 8, 5, style))
                .map_err(|e| e.to_string())?
        } else {
            chart.draw_series(LineSeries::new(s.points.clone(), style)).map_err(|e| e.to_string())?
        };
        if !s.label.is_empty() {
            any_label = true;
            let dashed = s.dashed;
            drawn.label(s.label.as_str()).legend(move |(x, y)| {
                if dashed {
                    PathElement::new(vec![(x, y), (x + 8, y)], ShapeStyle::from(c).stroke_width(2))
                } else {
                    PathElement::new(vec![(x, y), (x + 20, y)], ShapeStyle::from(c).stroke_width(2))
                }
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 12))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn draw_heat<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &HeatPanel) -> Result<(), String> {
    let (plot_area, bar_area) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(95));
    let half = |v: &[f64], i: usize| -> (f64, f64) {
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
    };
    let (xa, xb) = (half(&p.x, 0).0, half(&p.x, p.x.len() - 1).1);
    let (ya, yb) = (half(&p.y, 0).0, half(&p.y, p.y.len() - 1).1);
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(format!("{} [{}]", p.title, p.scale_label), ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(xa..xb, ya..yb)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    let (lo, hi) = p.range;
    let span = if hi > lo { hi - lo } else { 1.0 };
    let q = p.x.len();
    chart
        .draw_series((0..p.y.len()).flat_map(|i| {
            (0..q).map(move |j| {
                let (x0, x1) = half(&p.x, j);
                let (y0, y1) = half(&p.y, i);
                let v = p.values[i * q + j];
                let c = if v.is_finite() { heat_color((v - lo) / span) } else { RGBColor(200, 200, 200) };
                Rectangle::new([(x0, y0), (x1, y1)], c.filled())
            })
        }))
        .map_err(|e| e.to_string())?;
    for curve in &p.overlay {
        chart
            .draw_series(LineSeries::new(curve.iter().copied(), WHITE.stroke_width(2)))
            .map_err(|e| e.to_string())?;
    }
    // Colour bar.
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(30)
        .margin_bottom(48)
        .margin_right(5)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..1.0, lo..(lo + span))
        .map_err(|e| e.to_string())?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| e.to_string())?;
    let steps = 64;
    bar.draw_series((0..steps).map(|k| {
        let a = lo + span * k as f64 / steps as f64;
        let b = lo + span * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], heat_color((k as f64 + 0.5) / steps as f64).filled())
    }))
    .map_err(|e| e.to_string())?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let cols = fig.cols.max(1);
    let rows = fig.panels.len().div_ceil(cols);
    let areas = root.split_evenly((rows, cols));
    for (panel, area) in fig.panels.iter().zip(&areas) {
        match panel {
            Panel::Lines(p) => draw_lines(area, p)?,
            Panel::Heat(p) => draw_heat(area, p)?,
        }
    }
    root.present().map_err(|e| e.to_string())
}

fn tmp_for(path: &Path) -> PathBuf {
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_extension(format!("tmp-{}.{ext}", std::process::id()))
}

/// Draw the figure into `png` and `svg` (written in place: the run's
/// output set gives these temporary names and renames them).
pub fn save_to(fig: &Figure, png: &Path, svg: &Path) -> Result<(), EtdeError> {
    ensure_font();
    let cols = fig.cols.max(1) as u32;
    let rows = fig.panels.len().div_ceil(fig.cols.max(1)) as u32;
    let size = (fig.panel_size.0 * cols, fig.panel_size.1 * rows);
    let err = |p: &Path, e: String| EtdeError::Output { path: p.display().to_string(), msg: e };
    draw(BitMapBackend::new(png, size).into_drawing_area(), fig).map_err(|e| err(png, e))?;
    draw(SVGBackend::new(svg, size).into_drawing_area(), fig).map_err(|e| err(svg, e))
}

/// Write `stem.png` and `stem.svg`; returns their paths.
pub fn save(fig: &Figure, stem: &Path) -> Result<Vec<PathBuf>, EtdeError> {
    ensure_font();
    let cols = fig.cols.max(1) as u32;
    let rows = fig.panels.len().div_ceil(fig.cols.max(1)) as u32;
    let size = (fig.panel_size.0 * cols, fig.panel_size.1 * rows);
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let err = |p: &Path, e: String| EtdeError::Output { path: p.display().to_string(), msg: e };
    let (tp, ts) = (tmp_for(&png), tmp_for(&svg));
    draw(BitMapBackend::new(&tp, size).into_drawing_area(), fig).map_err(|e| err(&png, e))?;
    draw(SVGBackend::new(&ts, size).into_drawing_area(), fig).map_err(|e| err(&svg, e))?;
    std::fs::rename(&tp, &png).map_err(|e| err(&png, e.to_string()))?;
    std::fs::rename(&ts, &svg).map_err(|e| err(&svg, e.to_string()))?;
    Ok(vec![png, svg])
}
