//! PNG line charts for the report: titled figures of one or more panels, each with labelled
//! axes and a legend, drawn with plotters' bitmap backend and written atomically (into a
//! temporary file in the same folder, then renamed over the target).
//!
//! The module knows nothing about maglev data: [`crate::report`] turns the CSVs into
//! [`Figure`]s and calls [`render_png`].

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;

/// The default figure size in pixels (width, height).
pub const DEFAULT_SIZE: (u32, u32) = (900, 600);

/// The series colours (matplotlib's `tab10`); [`Series::color`] indexes it modulo its length.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// An error while drawing or writing a figure; names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters failed to draw (fonts, backend, ranges).
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The figure being written.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// Creating the folder or renaming the temporary file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The figure being written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum SeriesKind {
    /// A solid line.
    Line,
    /// Markers only.
    Points,
    /// A solid line with markers.
    LinePoints,
    /// A dashed line (reference and target lines).
    Dashed,
}

/// One labelled series of `(x, y)` points. Non-finite points (and, on a log axis,
/// non-positive `y`) are dropped when drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// How to draw it.
    pub kind: SeriesKind,
    /// Index into [`PALETTE`]; `None` draws in black.
    pub color: Option<usize>,
}

impl Series {
    /// A series of `kind` in palette colour `color`.
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        kind: SeriesKind,
        color: usize,
    ) -> Self {
        Self {
            label: label.into(),
            points,
            kind,
            color: Some(color),
        }
    }

    /// A black dashed horizontal reference line at `y` across `x0..=x1`.
    pub fn hline(label: impl Into<String>, y: f64, x0: f64, x1: f64) -> Self {
        Self {
            label: label.into(),
            points: vec![(x0, y), (x1, y)],
            kind: SeriesKind::Dashed,
            color: None,
        }
    }
}

/// One chart: a caption, axis labels (with units) and its series.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Panel {
    /// Panel caption.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The series.
    pub series: Vec<Series>,
}

impl Panel {
    /// An empty linear panel.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_y: false,
            series: Vec::new(),
        }
    }

    /// Whether any series has a drawable point.
    pub fn has_data(&self) -> bool {
        self.series
            .iter()
            .any(|s| s.points.iter().any(|&p| drawable(p, self.log_y)))
    }
}

/// A titled figure of panels laid out on a `rows x cols` grid (row-major).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// Figure title.
    pub title: String,
    /// The panels; at most `rows * cols` are drawn.
    pub panels: Vec<Panel>,
    /// Grid (rows, cols).
    pub grid: (usize, usize),
    /// Size in pixels (width, height).
    pub size: (u32, u32),
}

impl Figure {
    /// A one-panel figure of [`DEFAULT_SIZE`].
    pub fn single(title: impl Into<String>, panel: Panel) -> Self {
        Self {
            title: title.into(),
            panels: vec![panel],
            grid: (1, 1),
            size: DEFAULT_SIZE,
        }
    }
}

/// Merge the series of a panel whose drawable points are identical into one, labelled
/// `"a = b"`, so that no series is drawn hidden under another (the legend says they agree).
pub fn merge_identical(series: Vec<Series>) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    for s in series {
        let key = |s: &Series| -> Vec<(u64, u64)> {
            s.points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|p| (p.0.to_bits(), p.1.to_bits()))
                .collect()
        };
        let k = key(&s);
        match out.iter_mut().find(|o| !k.is_empty() && key(o) == k) {
            Some(o) => o.label = format!("{} = {}", o.label, s.label),
            None => out.push(s),
        }
    }
    out
}

/// Check that every series of `fig` is drawn: each panel has data, each series has a drawable
/// point, and no two series of a panel have identical drawable points (identical ones must be
/// merged by [`merge_identical`], whose label says so). Returns what is wrong.
pub fn check_series_drawn(fig: &Figure) -> Result<(), String> {
    for p in &fig.panels {
        if !p.has_data() {
            return Err(format!("{}: panel `{}` has no data", fig.title, p.title));
        }
        let keys: Vec<Vec<(u64, u64)>> = p
            .series
            .iter()
            .map(|s| {
                s.points
                    .iter()
                    .filter(|&&q| drawable(q, p.log_y))
                    .map(|q| (q.0.to_bits(), q.1.to_bits()))
                    .collect()
            })
            .collect();
        for (i, s) in p.series.iter().enumerate() {
            if keys[i].is_empty() {
                return Err(format!(
                    "{}: series `{}` of `{}` has no drawable point",
                    fig.title, s.label, p.title
                ));
            }
            if let Some(j) = (0..i).find(|&j| keys[j] == keys[i]) {
                return Err(format!(
                    "{}: series `{}` of `{}` is identical to `{}`",
                    fig.title, s.label, p.title, p.series[j].label
                ));
            }
        }
    }
    Ok(())
}

fn drawable((x, y): (f64, f64), log_y: bool) -> bool {
    x.is_finite() && y.is_finite() && (!log_y || y > 0.0)
}

/// A padded range of `values`; a degenerate or empty one is widened.
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return if log { (0.1, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        let (lo, hi) = if hi / lo < 1.0 + 1e-9 {
            (lo / 2.0, hi * 2.0)
        } else {
            let f = (hi / lo).powf(0.05);
            (lo / f, hi * f)
        };
        (lo, hi)
    } else if hi - lo <= 1e-12 * hi.abs().max(1.0) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    } else {
        let d = 0.05 * (hi - lo);
        (lo - d, hi + d)
    }
}

/// A tick label of an axis spanning `span`: a value within 1e-9 of the span from zero is
/// rounding noise of the tick arithmetic and reads `0` (not `-2.8e-17`).
fn tick_on(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    tick(&v)
}

/// A tick label with about three significant digits and no trailing zeros.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() {
        return if a == 0.0 { "0".into() } else { v.to_string() };
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let decimals = (2 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Labelled and light tick values of a log axis over `lo..hi`: `1, 2, 5 x 10^k` (every
/// integer mantissa when that gives fewer than four), and every integer mantissa as light lines.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let in_range = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let with = |mantissas: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k)))
            .filter(in_range)
            .collect()
    };
    let all = with(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    let mut bold = with(&[1.0, 2.0, 5.0]);
    if bold.len() < 4 {
        bold = all.clone();
    }
    if (k1 - k0) > 6 {
        bold = with(&[1.0]);
    }
    (bold, all)
}

/// The legend corner whose legend box holds the fewest points (coordinates normalised to the
/// axes; `bx` the box's width and height as fractions of the axes, [`legend_box`]).
fn legend_corner(
    pts: &[(f64, f64)],
    x: (f64, f64),
    y: (f64, f64),
    log_y: bool,
    bx: (f64, f64),
) -> SeriesLabelPosition {
    corners(pts, x, y, log_y, bx)
        .into_iter()
        .min_by_key(|c| c.1)
        .map_or(SeriesLabelPosition::UpperRight, |c| c.0)
}

/// The four legend corners (upper ones first) with the number of points that a legend box of
/// `bx` = (width, height), fractions of the axes, would cover there.
fn corners(
    pts: &[(f64, f64)],
    x: (f64, f64),
    y: (f64, f64),
    log_y: bool,
    bx: (f64, f64),
) -> [(SeriesLabelPosition, usize); 4] {
    let ny = |v: f64| {
        if log_y {
            (v.ln() - y.0.ln()) / (y.1.ln() - y.0.ln())
        } else {
            (v - y.0) / (y.1 - y.0)
        }
    };
    let count = |right: bool, upper: bool| {
        pts.iter()
            .filter(|&&(px, py)| {
                let (u, w) = ((px - x.0) / (x.1 - x.0), ny(py));
                (if right { u > 1.0 - bx.0 } else { u < bx.0 })
                    && (if upper { w > 1.0 - bx.1 } else { w < bx.1 })
            })
            .count()
    };
    [
        (SeriesLabelPosition::UpperRight, count(true, true)),
        (SeriesLabelPosition::UpperLeft, count(false, true)),
        (SeriesLabelPosition::LowerRight, count(true, false)),
        (SeriesLabelPosition::LowerLeft, count(false, false)),
    ]
}

/// The legend box of `labels` entries whose longest label has `chars` characters, as fractions
/// (width, height) of a plot `plot_w` x `plot_h` pixels: 18 px per entry and 16 px of border
/// (as [`headroom`]), about 6 px per character of the 13 px font and 50 px for the marker and
/// padding.
fn legend_box(labels: usize, chars: usize, plot_w: f64, plot_h: f64) -> (f64, f64) {
    let w = (6.0 * chars as f64 + 50.0) / plot_w.max(1.0);
    let h = (18.0 * labels as f64 + 16.0) / plot_h.max(1.0);
    (w.clamp(0.05, 1.0), h.clamp(0.05, 1.0))
}

/// The drawable points of a panel with its lines filled in (16 points per segment, in the
/// axes' scale), so that a legend placed by point counts does not cover a line between
/// vertices either.
fn covered_points(panel: &Panel, log_y: bool) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for s in &panel.series {
        for run in segments(s, log_y) {
            out.extend_from_slice(&run);
            if s.kind == SeriesKind::Points {
                continue;
            }
            for pair in run.windows(2) {
                let ((xa, ya), (xb, yb)) = (pair[0], pair[1]);
                for j in 1..16 {
                    let t = f64::from(j) / 16.0;
                    let yv = if log_y {
                        (ya.ln() + t * (yb.ln() - ya.ln())).exp()
                    } else {
                        ya + t * (yb - ya)
                    };
                    out.push((xa + t * (xb - xa), yv));
                }
            }
        }
    }
    out
}

/// The top of the y range raised so that a legend of `labels` entries fits above the data in
/// a plot `plot_px` pixels high (when every corner holds data). Returns the new top.
fn headroom(y: (f64, f64), log_y: bool, labels: usize, plot_px: f64) -> f64 {
    let legend_px = 18.0 * labels as f64 + 16.0;
    let frac = (legend_px / plot_px.max(1.0)).clamp(0.05, 0.6);
    let f = frac / (1.0 - frac);
    if log_y {
        y.1 * (y.1 / y.0).powf(f)
    } else {
        y.1 + f * (y.1 - y.0)
    }
}

/// The drawable runs of a series: lines break at non-drawable points (a NaN marks a gap);
/// markers-only series are one run.
fn segments(s: &Series, log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &p in &s.points {
        if drawable(p, log_y) {
            out.last_mut().expect("never empty").push(p);
        } else if s.kind != SeriesKind::Points && !out.last().expect("never empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|v| !v.is_empty());
    out
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), String> {
    let es = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let log_y = panel.log_y;
    let pts = |s: &Series| -> Vec<(f64, f64)> {
        s.points
            .iter()
            .copied()
            .filter(|&p| drawable(p, log_y))
            .collect()
    };
    let all: Vec<(f64, f64)> = panel.series.iter().flat_map(pts).collect();
    let (x0, x1) = axis_range(all.iter().map(|p| p.0), false);
    let (y0, mut y1) = axis_range(all.iter().map(|p| p.1), log_y);
    let labels = panel.series.iter().filter(|s| !s.label.is_empty()).count();
    let chars = panel
        .series
        .iter()
        .map(|s| s.label.chars().count())
        .max()
        .unwrap_or(0);
    // The plot is the panel less its caption, x-label area and margins (about 100 px each way).
    let (plot_w, plot_h) = (
        f64::from(area.dim_in_pixel().0) - 100.0,
        f64::from(area.dim_in_pixel().1) - 100.0,
    );
    let bx = legend_box(labels, chars, plot_w, plot_h);
    let covered = covered_points(panel, log_y);
    let mut legend_at = legend_corner(&covered, (x0, x1), (y0, y1), log_y, bx);
    if labels > 0
        && corners(&covered, (x0, x1), (y0, y1), log_y, bx)
            .iter()
            .all(|c| c.1 > 0)
    {
        // Every corner holds data: make room above it, so the legend hides no series.
        y1 = headroom((y0, y1), log_y, labels, plot_h);
        let [right, left, ..] = corners(&covered, (x0, x1), (y0, y1), log_y, bx);
        legend_at = if left.1 < right.1 { left.0 } else { right.0 };
    }
    let title = if all.is_empty() {
        format!("{} (no data)", panel.title)
    } else {
        panel.title.clone()
    };
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70);

    // Marker shapes by series index: filled circle, hollow triangle, hollow square, cross,
    // hollow circle, filled triangle (then again), so that series drawn on top of each other
    // stay apart; the legend shows the same shape.
    macro_rules! markers {
        ($chart:ident, $pts:expr, $shape:expr, $color:expr, $label:expr) => {{
            let (c, hollow) = ($color, $color.stroke_width(1));
            macro_rules! arm {
                ($el:expr) => {{
                    let anno = $chart
                        .draw_series($pts.into_iter().map(|q| EmptyElement::at(q) + $el))
                        .map_err(es)?;
                    if let Some(l) = $label {
                        anno.label(l)
                            .legend(move |(x, y)| EmptyElement::at((x + 10, y)) + $el);
                    }
                }};
            }
            match $shape % 6 {
                0 => arm!(Circle::new((0, 0), 3, c.filled())),
                1 => arm!(PathElement::new(
                    vec![(0, -5), (-4, 3), (4, 3), (0, -5)],
                    hollow
                )),
                2 => arm!(Rectangle::new([(-4, -4), (4, 4)], hollow)),
                3 => arm!(Cross::new((0, 0), 4, c.stroke_width(2))),
                4 => arm!(Circle::new((0, 0), 5, hollow)),
                _ => arm!(TriangleMarker::new((0, 0), 5, c.filled())),
            }
        }};
    }

    macro_rules! body {
        ($chart:ident) => {{
            $chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .x_label_formatter(&|v: &f64| tick_on(*v, x1 - x0))
                .y_label_formatter(&|v: &f64| tick_on(*v, y1 - y0))
                .y_labels(10)
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15))
                .draw()
                .map_err(es)?;
            let mut labelled = false;
            let n_series = panel.series.len();
            // Pixels across the plotting area: a series with more points than half of them is
            // dense and drawn 1 px wide (thick polylines grow miter spikes at every zigzag,
            // which plotters draws beyond the axes).
            let width_px = f64::from(area.dim_in_pixel().0).max(1.0);
            for (i, s) in panel.series.iter().enumerate() {
                let color = s.color.map_or(BLACK, |c| PALETTE[c % PALETTE.len()]);
                let dense = s.points.len() as f64 > 0.5 * width_px;
                // Earlier series are drawn wider, so a later one on top leaves them visible.
                let w = if dense {
                    1
                } else {
                    1 + (n_series - 1 - i).min(3) as u32
                };
                let line = color.stroke_width(w);
                let shape = s.color.unwrap_or(0);
                for (k, p) in segments(s, log_y).into_iter().enumerate() {
                    let label = (k == 0 && !s.label.is_empty()).then_some(s.label.as_str());
                    labelled |= label.is_some();
                    match s.kind {
                        SeriesKind::Line | SeriesKind::Dashed => {
                            let anno = if s.kind == SeriesKind::Line {
                                $chart.draw_series(LineSeries::new(p, line)).map_err(es)?
                            } else {
                                $chart
                                    .draw_series(DashedLineSeries::new(p, 8, 5, line))
                                    .map_err(es)?
                            };
                            if let Some(l) = label {
                                // The legend shows the same stroke: solid, or two dashes.
                                let dashed = s.kind == SeriesKind::Dashed;
                                anno.label(l).legend(move |(x, y)| {
                                    let (a, b) = if dashed { (8, 12) } else { (20, 20) };
                                    EmptyElement::at((x, y))
                                        + PathElement::new(vec![(0, 0), (a, 0)], line)
                                        + PathElement::new(vec![(b, 0), (20, 0)], line)
                                });
                            }
                        }
                        SeriesKind::LinePoints | SeriesKind::Points => {
                            if s.kind == SeriesKind::LinePoints {
                                $chart
                                    .draw_series(LineSeries::new(p.clone(), line))
                                    .map_err(es)?;
                            }
                            markers!($chart, p, shape, color, label);
                        }
                    }
                }
            }
            if labelled {
                $chart
                    .configure_series_labels()
                    .position(legend_at.clone())
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(es)?;
            }
        }};
    }

    if log_y {
        let (bold, light) = log_ticks(y0, y1);
        let y_spec = (y0..y1)
            .log_scale()
            .with_key_points(bold)
            .with_light_points(light);
        let mut chart = builder.build_cartesian_2d(x0..x1, y_spec).map_err(es)?;
        body!(chart);
    } else {
        let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(es)?;
        body!(chart);
    }
    Ok(())
}

fn draw_figure(tmp: &Path, fig: &Figure) -> Result<(), String> {
    let root = BitMapBackend::new(tmp, fig.size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let body = root
        .titled(&fig.title, ("sans-serif", 24))
        .map_err(|e| e.to_string())?;
    let (rows, cols) = (fig.grid.0.max(1), fig.grid.1.max(1));
    for (area, panel) in body.split_evenly((rows, cols)).iter().zip(&fig.panels) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Draw `fig` into the PNG file `path`, atomically: the image is written to a temporary
/// `.png` in the same folder and renamed over `path` once complete.
pub fn render_png(path: &Path, fig: &Figure) -> Result<(), PlotError> {
    // The bitmap encoder picks the format from the extension, so the temp name ends in .png.
    crate::io::create_atomically(
        path,
        ".png",
        |tmp| {
            draw_figure(tmp, fig).map_err(|message| PlotError::Draw {
                path: path.to_path_buf(),
                message,
            })
        },
        |source| PlotError::Io {
            path: path.to_path_buf(),
            source,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    use std::fs;

    fn is_png(path: &Path) -> bool {
        fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n"))
    }

    #[test]
    fn renders_a_two_panel_figure_with_log_axis_and_leaves_no_temp_file() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let path = dir.join("fig.png");
        let mut lin = Panel::new("linear", "speed (km/h)", "a (m/s²)");
        lin.series.push(Series::new(
            "a",
            vec![(100.0, 0.1), (200.0, f64::NAN), (300.0, 0.3)],
            SeriesKind::LinePoints,
            0,
        ));
        lin.series.push(Series::hline("limit", 0.2, 100.0, 300.0));
        let mut log = lin.clone();
        log.log_y = true;
        log.series.push(Series::new(
            "pts",
            vec![(150.0, 0.0), (250.0, 0.05)],
            SeriesKind::Points,
            1,
        ));
        let fig = Figure {
            title: "test".into(),
            panels: vec![lin, log],
            grid: (1, 2),
            size: DEFAULT_SIZE,
        };
        render_png(&path, &fig).unwrap();
        assert!(is_png(&path));
        let names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, vec!["fig.png".to_string()]);
    }

    #[test]
    fn an_empty_panel_still_renders() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let path = dir.join("empty.png");
        let panel = Panel::new("nothing", "t (s)", "y (-)");
        assert!(!panel.has_data());
        render_png(&path, &Figure::single("empty", panel)).unwrap();
        assert!(is_png(&path));
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(&0.30000000000000004), "0.3");
        assert_eq!(tick(&100.0), "100");
        assert_eq!(tick(&0.05), "0.05");
        assert_eq!(tick(&2.5), "2.5");
        assert_eq!(tick(&-0.125), "-0.125");
        assert_eq!(tick(&0.0), "0");
        assert_eq!(tick(&2e-5), "2.0e-5");
    }

    #[test]
    fn rounding_noise_at_zero_reads_zero() {
        assert_eq!(tick_on(-2.8e-17, 0.16), "0");
        assert_eq!(tick_on(6.9e-18, 0.16), "0");
        assert_eq!(tick_on(0.02, 0.16), "0.02");
        assert_eq!(tick_on(2e-5, 1e-4), "2.0e-5");
    }

    #[test]
    fn the_series_check_catches_empty_and_identical_series() {
        let pts = vec![(0.0, 1.0), (1.0, 2.0)];
        let mut p = Panel::new("p", "x", "y");
        p.series
            .push(Series::new("a", pts.clone(), SeriesKind::Line, 0));
        p.series.push(Series::new(
            "b",
            vec![(0.0, 1.0), (1.0, 3.0)],
            SeriesKind::Line,
            1,
        ));
        assert!(check_series_drawn(&Figure::single("ok", p.clone())).is_ok());
        let mut twin = p.clone();
        twin.series
            .push(Series::new("c", pts.clone(), SeriesKind::Line, 2));
        let err = check_series_drawn(&Figure::single("twin", twin.clone())).unwrap_err();
        assert!(err.contains("`c`") && err.contains("`a`"), "{err}");
        twin.series = merge_identical(twin.series);
        assert_eq!(twin.series.len(), 2);
        assert_eq!(twin.series[0].label, "a = c");
        assert!(check_series_drawn(&Figure::single("merged", twin)).is_ok());
        let mut empty = p.clone();
        empty.series.push(Series::new(
            "nan",
            vec![(0.0, f64::NAN)],
            SeriesKind::Line,
            3,
        ));
        let err = check_series_drawn(&Figure::single("empty", empty)).unwrap_err();
        assert!(err.contains("`nan`"), "{err}");
        let mut log = p;
        log.log_y = true;
        log.series
            .push(Series::new("neg", vec![(0.0, -1.0)], SeriesKind::Line, 3));
        assert!(check_series_drawn(&Figure::single("log", log)).is_err());
    }

    #[test]
    fn log_ticks_are_round() {
        let (bold, light) = log_ticks(0.015, 0.35);
        let want = [0.02, 0.05, 0.1, 0.2];
        assert_eq!(bold.len(), want.len());
        assert!(bold.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12));
        assert_eq!(light.len(), 8 + 3);
        let (bold, _) = log_ticks(0.11, 0.35);
        assert_eq!(bold.len(), 2);
    }

    #[test]
    fn lines_break_at_gaps() {
        let pts = vec![
            (0.0, 1.0),
            (1.0, f64::NAN),
            (2.0, 2.0),
            (3.0, 3.0),
            (4.0, f64::NAN),
        ];
        let line = Series::new("l", pts.clone(), SeriesKind::Line, 0);
        assert_eq!(
            segments(&line, false),
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]
        );
        let dots = Series::new("p", pts, SeriesKind::Points, 0);
        assert_eq!(segments(&dots, false).len(), 1);
    }

    #[test]
    fn headroom_fits_the_legend_above_the_data() {
        // 6 entries (124 px) in a 400 px plot: the data keeps the lower 69 %.
        let top = headroom((0.0, 1.0), false, 6, 400.0);
        assert!((1.0 / top - (1.0 - 124.0 / 400.0)).abs() < 1e-12, "{top}");
        let top = headroom((0.01, 1.0), true, 1, 400.0);
        assert!(top > 1.0 && top < 10.0, "{top}");
    }

    #[test]
    fn legend_avoids_the_data() {
        let pts = [(0.9, 0.9), (0.8, 0.95), (0.1, 0.1), (0.9, 0.1)];
        let pos = legend_corner(&pts, (0.0, 1.0), (0.0, 1.0), false, (0.4, 0.4));
        assert!(matches!(pos, SeriesLabelPosition::UpperLeft));
        // A wide legend box (70 % of the width) in the upper left would cover (0.65, 0.9).
        let pts = [(0.9, 0.1), (0.65, 0.9), (0.1, 0.1)];
        let pos = legend_corner(&pts, (0.0, 1.0), (0.0, 1.0), false, (0.4, 0.4));
        assert!(matches!(pos, SeriesLabelPosition::UpperLeft));
        let pos = legend_corner(&pts, (0.0, 1.0), (0.0, 1.0), false, (0.7, 0.4));
        assert!(!matches!(pos, SeriesLabelPosition::UpperLeft), "{pos:?}");
    }

    /// A line between two distant vertices counts where it runs, not only at its ends.
    #[test]
    fn legend_avoids_lines_between_vertices() {
        let mut p = Panel::new("t", "x", "y");
        p.series.push(Series::new(
            "diagonal",
            vec![(0.0, 1.0), (1.0, 0.0)],
            SeriesKind::Line,
            0,
        ));
        let covered = covered_points(&p, false);
        assert_eq!(covered.len(), 2 + 15);
        let c = corners(&covered, (0.0, 1.0), (0.0, 1.0), false, (0.45, 0.45));
        // The diagonal crosses the upper-left and lower-right boxes, not the other two.
        assert!(
            c[1].1 > 0 && c[2].1 > 0 && c[0].1 == 0 && c[3].1 == 0,
            "{c:?}"
        );
    }

    #[test]
    fn axis_ranges_are_padded_and_never_degenerate() {
        let (a, b) = axis_range([1.0, 1.0].into_iter(), false);
        assert!(a < 1.0 && b > 1.0);
        let (a, b) = axis_range([0.0, 10.0].into_iter(), false);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
        let (a, b) = axis_range([0.01, 1.0].into_iter(), true);
        assert!(a > 0.0 && a < 0.01 && b > 1.0);
        assert_eq!(axis_range(std::iter::empty(), false), (0.0, 1.0));
    }
}
