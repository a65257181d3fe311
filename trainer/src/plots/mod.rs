//! PNG line charts for the report: titled figures of one or more panels, each with labelled
//! axes and a legend, drawn with plotters' bitmap backend and written atomically.
//!
//! The module knows nothing about maglev data: the report turns the CSVs into [`Figure`]s
//! and calls [`render::render_png`]. Here is what a figure is (panels of labelled series);
//! [`axes`] ranges and ticks the axes, [`legend`] places the legend where it covers no data,
//! and [`render`] draws the figure into a PNG.

pub mod axes;
pub mod legend;
pub mod render;

use plotters::style::RGBColor;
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
