//! Drawing a [`Figure`] into a PNG with plotters' bitmap backend, written atomically (into a
//! temporary file in the same folder, then renamed over the target).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{axis_range, log_ticks, tick_on};
use super::legend::{corners, covered_points, headroom, legend_box, legend_corner};
use super::{drawable, segments, Figure, Panel, Series, SeriesKind, PALETTE};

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

    use crate::plots::DEFAULT_SIZE;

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
}
