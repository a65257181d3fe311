//! The figure of the gain lever at the resonant speed: a_v,max and the smallest gap against
//! Ki, smooth and irregular (`results/paper/gain_lever.csv`; the table is [`crate::report::lever`]).

use super::Drawn;
use crate::plots::{Figure, Panel, Series, SeriesKind, DEFAULT_SIZE};
use crate::report::inputs::Inputs;
use crate::report::lever::{cells, mean, worst_gap};
use crate::results::GainLeverRow;
use crate::studies::paper::files::GAIN_LEVER_FIGURE;
use crate::studies::paper::files::GAIN_LEVER_FILE;

/// The figure: a_v,max and the smallest gap against Ki, smooth and irregular.
pub(super) fn figure(inputs: &Inputs) -> Drawn {
    const FILE: &str = GAIN_LEVER_FIGURE;
    let Some(rows) = &inputs.gain_lever else {
        return Drawn {
            figures: Vec::new(),
            skipped: vec![format!("{FILE}: missing {GAIN_LEVER_FILE}")],
            captions: Vec::new(),
        };
    };
    let cells = cells(rows);
    let ki = "integral gain Ki (V m/A/s)";
    let mut acc = Panel::new("car-body acceleration", ki, "a_v,max (m/s²)");
    let mut gap = Panel::new("gap margin", ki, "smallest gap / h0 (-)");
    let smooth = |f: fn(&GainLeverRow) -> f64| -> Vec<(f64, f64)> {
        cells
            .iter()
            .filter_map(|c| c.smooth.map(|r| (c.ki, f(r))))
            .collect()
    };
    acc.series.push(Series::new(
        "smooth",
        smooth(|r| r.a_v_max),
        SeriesKind::LinePoints,
        0,
    ));
    acc.series.push(Series::new(
        "irregular (mean over seeds)",
        cells
            .iter()
            .map(|c| (c.ki, mean(c.irregular.iter().map(|r| r.a_v_max))))
            .collect(),
        SeriesKind::Dashed,
        1,
    ));
    gap.series.push(Series::new(
        "smooth",
        smooth(|r| r.gap_min_ratio),
        SeriesKind::LinePoints,
        0,
    ));
    gap.series.push(Series::new(
        "irregular (worst seed)",
        cells
            .iter()
            .map(|c| (c.ki, worst_gap(&c.irregular)))
            .collect(),
        SeriesKind::Dashed,
        1,
    ));
    let (x0, x1) = (
        cells.first().map_or(0.0, |c| c.ki),
        cells.last().map_or(1.0, |c| c.ki),
    );
    gap.series.push(Series::hline("limit 0.3 h0", 0.3, x0, x1));
    let speed = rows.first().map_or(f64::NAN, |r| r.speed_kmh);
    Drawn {
        figures: vec![(
            FILE,
            Figure {
                title: format!("The lever of the PI gains at {speed} km/h (ems law)"),
                panels: vec![acc, gap],
                grid: (1, 2),
                size: DEFAULT_SIZE,
            },
        )],
        skipped: Vec::new(),
        captions: Vec::new(),
    }
}
