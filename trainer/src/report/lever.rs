//! The lever of the PI gains at the resonant speed (`results/paper/gain_lever.csv`): its rows per
//! Ki and the report's table of a_v,max, the gap margin and the coil voltage against Ki,
//! smooth and irregular (the figure, `figures/lever.rs`, draws these rows).

use std::fmt::Write as _;

use super::inputs::Inputs;
use super::ReportSummary;
use crate::results::{GainLeverRow, Guideway};
use crate::studies::paper::files::GAIN_LEVER_FILE;
use maglev_env::Status;

/// Per Ki: the smooth row and the irregular rows (all seeds).
pub(super) struct Cell<'a> {
    /// Integral gain Ki (V m/A/s).
    pub(super) ki: f64,
    /// The smooth-guideway row.
    pub(super) smooth: Option<&'a GainLeverRow>,
    /// The irregular-guideway rows, one per seed.
    pub(super) irregular: Vec<&'a GainLeverRow>,
}

pub(super) fn cells(rows: &[GainLeverRow]) -> Vec<Cell<'_>> {
    let mut kis: Vec<f64> = rows.iter().map(|r| r.ki).collect();
    kis.sort_by(f64::total_cmp);
    kis.dedup();
    kis.into_iter()
        .map(|ki| Cell {
            ki,
            smooth: rows
                .iter()
                .find(|r| r.ki == ki && r.guideway == Guideway::Smooth),
            irregular: rows
                .iter()
                .filter(|r| r.ki == ki && r.guideway == Guideway::Irregular)
                .collect(),
        })
        .collect()
}

pub(super) fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

pub(super) fn worst_gap(rows: &[&GainLeverRow]) -> f64 {
    rows.iter()
        .map(|r| r.gap_min_ratio)
        .fold(f64::INFINITY, f64::min)
}

/// The section: one row per Ki.
pub fn section(inputs: &Inputs, _summary: &ReportSummary, s: &mut String) {
    let Some(rows) = &inputs.gain_lever else {
        return;
    };
    let cells = cells(rows);
    let speed = rows.first().map_or(f64::NAN, |r| r.speed_kmh);
    let seeds: Vec<String> = {
        let mut v: Vec<u64> = rows
            .iter()
            .filter(|r| r.guideway == Guideway::Irregular)
            .map(|r| r.seed)
            .collect();
        v.sort_unstable();
        v.dedup();
        v.iter().map(u64::to_string).collect()
    };
    let _ = writeln!(s, "## The lever of the PI gains at {speed} km/h\n");
    let _ = writeln!(
        s,
        "Constant PI pairs (Kp by the zeta = 0.4 rule) under the default `ems` law, on the smooth \
         guideway and on the paper's irregular guideway (Eq. 26 as printed, seeds {}; the \
         database never used them). Ki sets the levitation bandwidth (docs/model.md 5.3). \
         Irregular columns: mean a_v,max and Sperling Wz over the seeds, the smallest gap and \
         the largest voltage over all of them.\n",
        seeds.join(", ")
    );
    s.push_str(
        "| Ki | Kp | smooth a_v,max (m/s²) | smooth gap min / h0 | smooth max abs V (V) | \
         irregular a_v,max (m/s²) | irregular gap min / h0 | irregular max abs V (V) | \
         irregular Wz | lost |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in &cells {
        let sm = |f: fn(&GainLeverRow) -> f64| c.smooth.map_or(f64::NAN, f);
        let lost = c
            .irregular
            .iter()
            .filter(|r| r.status != Status::Ok)
            .count()
            + usize::from(c.smooth.is_some_and(|r| r.status != Status::Ok));
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.4} | {:.3} | {:.0} | {:.4} | {:.3} | {:.0} | {:.3} | {} |",
            c.ki,
            sm(|r| r.kp),
            sm(|r| r.a_v_max),
            sm(|r| r.gap_min_ratio),
            sm(|r| r.v_max_used),
            mean(c.irregular.iter().map(|r| r.a_v_max)),
            worst_gap(&c.irregular),
            c.irregular.iter().map(|r| r.v_max_used).fold(0.0, f64::max),
            mean(c.irregular.iter().map(|r| r.sperling_wz)),
            lost
        );
    }
    let smooth: Vec<f64> = cells
        .iter()
        .filter_map(|c| c.smooth.map(|r| r.a_v_max))
        .collect();
    let (lo, hi) = smooth.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    let _ = writeln!(
        s,
        "\nOn the smooth guideway a_v,max spans {lo:.4}..{hi:.4} m/s² over the Ki range (a lever \
         of {:.2}x); on the irregular guideway the gains move mostly the gap margin and the \
         voltage. Figure: `fig_gain_lever.png`.\n",
        hi / lo
    );
}

/// The note when the input is missing.
pub fn skip_note(inputs: &Inputs) -> Option<String> {
    inputs
        .gain_lever
        .is_none()
        .then(|| format!("gain-lever section and figure: missing {GAIN_LEVER_FILE}"))
}
