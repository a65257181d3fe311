//! Where a panel's legend goes: the corner whose legend box covers the fewest drawn points
//! (lines counted between their vertices), or, when every corner holds data, above the data
//! with the y range raised to make room.

use plotters::chart::SeriesLabelPosition;

use super::{segments, Panel, SeriesKind};

/// The legend corner whose legend box holds the fewest points (coordinates normalised to the
/// axes; `bx` the box's width and height as fractions of the axes, [`legend_box`]).
pub(super) fn legend_corner(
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
pub(super) fn corners(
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
pub(super) fn legend_box(labels: usize, chars: usize, plot_w: f64, plot_h: f64) -> (f64, f64) {
    let w = (6.0 * chars as f64 + 50.0) / plot_w.max(1.0);
    let h = (18.0 * labels as f64 + 16.0) / plot_h.max(1.0);
    (w.clamp(0.05, 1.0), h.clamp(0.05, 1.0))
}

/// The drawable points of a panel with its lines filled in (16 points per segment, in the
/// axes' scale), so that a legend placed by point counts does not cover a line between
/// vertices either.
pub(super) fn covered_points(panel: &Panel, log_y: bool) -> Vec<(f64, f64)> {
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
pub(super) fn headroom(y: (f64, f64), log_y: bool, labels: usize, plot_px: f64) -> f64 {
    let legend_px = 18.0 * labels as f64 + 16.0;
    let frac = (legend_px / plot_px.max(1.0)).clamp(0.05, 0.6);
    let f = frac / (1.0 - frac);
    if log_y {
        y.1 * (y.1 / y.0).powf(f)
    } else {
        y.1 + f * (y.1 - y.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::plots::Series;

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
}
