//! The line study's section: the settlement amplification table and figure, and the finding
//! of Yau's follow-up asked of each law.

use super::files::SETTLEMENT_FIGURE;
use super::{SettlementRow, GAPS_MM, LAWS, SEEDS, SETTLEMENT_SD, SPANS, SPEEDS};
use crate::plots::{Figure, Panel, Series, SeriesKind};
use crate::study::{Goal, Section};
use std::fmt::Write;

/// The least ratio of two gaps' amplifications that counts as an effect of the gap: 2 %, a
/// threshold of materiality, not a statistical test (the gaps are compared on the same
/// settlement draws; the amplification itself spreads by 9-56 % over the three draws).
pub const MATERIAL: f64 = 1.02;

/// A Markdown table's header with one column per speed (km/h): the leading cells `first`, then
/// the separator row's leading cells `rule` and each speed column's `align`.
pub(super) fn speed_header(md: &mut String, first: &str, rule: &str, align: &str, speeds: &[f64]) {
    md.push_str(first);
    for v in speeds {
        let _ = write!(md, " {v:.0} |");
    }
    md.push('\n');
    md.push_str(rule);
    for _ in speeds {
        md.push_str(align);
    }
    md.push('\n');
}

/// The amplification a_v,max settled / a_v,max unsettled of `law` at gap `h0_mm` and speed
/// `speed`, averaged over the seeds; `None` when a passage of either kind was infeasible.
pub fn amplification(rows: &[SettlementRow], law: &str, h0_mm: f64, speed: f64) -> Option<f64> {
    let of = |settled: bool| {
        rows.iter()
            .filter(move |r| {
                r.law == law && r.h0_mm == h0_mm && r.speed_kmh == speed && r.settled == settled
            })
            .map(|r| r.feasible().then_some((r.seed, r.a_v_max)))
            .collect::<Option<Vec<_>>>()
    };
    let (settled, flat) = (of(true)?, of(false)?);
    let ratios: Vec<f64> = settled
        .iter()
        .filter_map(|(seed, a)| flat.iter().find(|(s, _)| s == seed).map(|(_, f)| a / f))
        .collect();
    (!ratios.is_empty()).then(|| ratios.iter().sum::<f64>() / ratios.len() as f64)
}

/// The section: the table (law x gap rows, speeds columns), the infeasible count, the finding
/// per law, and the figure.
pub fn section(rows: &[SettlementRow]) -> Section {
    let mut md = String::new();
    let infeasible = rows.iter().filter(|r| !r.feasible()).count();
    let _ = writeln!(
        md,
        "## A line of spans: support settlement\n\n\
         Yau's follow-up on lines of girders (J. Sound Vib. 324, 2009) finds that with support \
         settlement a smaller air gap amplifies the response at higher speeds. Here: a line of \
         {SPANS} simply supported spans of the `resonance` preset, its {} piers settled by a \
         seeded normal draw of sigma {} mm (seeds {}), a smooth rail, the 12-vehicle train; the \
         amplification is a_v,max with settlement over a_v,max on the same line without, the \
         mean over the seeds. {} passages, {infeasible} of them infeasible (left the gap band \
         or lost levitation; such a case has no amplification below).\n",
        SPANS - 1,
        SETTLEMENT_SD * 1e3,
        SEEDS.map(|s| s.to_string()).join(", "),
        rows.len(),
    );
    speed_header(&mut md, "| law | h0 (mm) |", "|---|---:|", "---:|", &SPEEDS);
    for law in LAWS.map(|l| l.name()) {
        for h0 in GAPS_MM {
            let _ = write!(md, "| `{law}` | {h0:.0} |");
            for v in SPEEDS {
                match amplification(rows, law, h0, v) {
                    Some(a) => {
                        let _ = write!(md, " {a:.2} |");
                    }
                    None => md.push_str(" infeasible |"),
                }
            }
            md.push('\n');
        }
    }
    md.push('\n');
    let mean_a_v = |law: &str, speed: f64, settled: bool| {
        let a: Vec<f64> = rows
            .iter()
            .filter(|r| {
                r.law == law
                    && r.h0_mm == GAPS_MM[1]
                    && r.speed_kmh == speed
                    && r.settled == settled
                    && r.feasible()
            })
            .map(|r| r.a_v_max)
            .collect();
        a.iter().sum::<f64>() / a.len().max(1) as f64
    };
    let law = LAWS[0].name();
    let peak = SPEEDS
        .iter()
        .copied()
        .max_by(|a, b| mean_a_v(law, *a, false).total_cmp(&mean_a_v(law, *b, false)))
        .unwrap_or(SPEEDS[0]);
    let _ = writeln!(
        md,
        "With settlement a_v,max itself grows with speed (`{law}`, {} mm, the mean over the \
         draws: {:.3} m/s^2 at {:.0} km/h, {:.3} at {:.0} km/h); the ratio is lowest where the \
         unsettled passage is at its worst, {peak:.0} km/h ({:.3} m/s^2 there: the span's \
         resonance, Section 5.2).\n",
        GAPS_MM[1],
        mean_a_v(law, SPEEDS[0], true),
        SPEEDS[0],
        mean_a_v(law, SPEEDS[SPEEDS.len() - 1], true),
        SPEEDS[SPEEDS.len() - 1],
        mean_a_v(law, peak, false),
    );
    let mut goals = Vec::new();
    let (slow, fast) = (SPEEDS[0], SPEEDS[SPEEDS.len() - 1]);
    let (small, large) = (GAPS_MM[0], GAPS_MM[GAPS_MM.len() - 1]);
    for law in LAWS.map(|l| l.name()) {
        let at = |h0: f64, v: f64| amplification(rows, law, h0, v);
        let line = match (
            at(small, fast),
            at(large, fast),
            at(small, slow),
            at(large, slow),
        ) {
            (Some(sf), Some(lf), Some(ss), Some(ls)) => {
                let gap_effect = (sf / lf, ss / ls);
                let met = gap_effect.0 > MATERIAL && gap_effect.0 > gap_effect.1;
                let text = format!(
                    "`{law}`: the {small:.0} mm gap's amplification over the {large:.0} mm gap's is \
                     {:.3} at {fast:.0} km/h and {:.3} at {slow:.0} km/h, so Yau's finding (a \
                     smaller gap amplifies more, by over {:.0} %, and more so at the higher \
                     speed) {}; the {} mm gap's amplification goes from {:.2} at {slow:.0} km/h \
                     to {:.2} at {fast:.0} km/h.",
                    gap_effect.0,
                    gap_effect.1,
                    (MATERIAL - 1.0) * 100.0,
                    if met { "holds" } else { "does not hold" },
                    GAPS_MM[1],
                    at(GAPS_MM[1], slow).unwrap_or(f64::NAN),
                    at(GAPS_MM[1], fast).unwrap_or(f64::NAN),
                );
                Goal { text, met }
            }
            _ => Goal {
                text: format!("`{law}`: a case at the extremes was infeasible, no comparison"),
                met: false,
            },
        };
        let _ = writeln!(md, "- {}", line.text);
        goals.push(line);
    }
    let _ = writeln!(md, "\n![settlement amplification]({SETTLEMENT_FIGURE})");
    Section {
        markdown: md,
        figures: vec![(SETTLEMENT_FIGURE, figure(rows))],
        goals,
    }
}

/// Amplification against speed, one panel per law, one series per gap.
fn figure(rows: &[SettlementRow]) -> Figure {
    let panels = LAWS
        .iter()
        .map(|law| {
            let name = law.name();
            let mut panel = Panel::new(
                format!("`{name}`"),
                "speed (km/h)",
                "a_v,max settled / unsettled",
            );
            for (i, h0) in GAPS_MM.into_iter().enumerate() {
                let points = SPEEDS
                    .iter()
                    .filter_map(|&v| amplification(rows, name, h0, v).map(|a| (v, a)))
                    .collect();
                panel.series.push(Series::new(
                    format!("h0 = {h0:.0} mm"),
                    points,
                    SeriesKind::LinePoints,
                    i,
                ));
            }
            panel
        })
        .collect();
    Figure {
        title: format!(
            "Support settlement (sigma {} mm, {} spans): amplification of a_v,max",
            SETTLEMENT_SD * 1e3,
            SPANS
        ),
        panels,
        grid: (1, LAWS.len()),
        size: (1400, 550),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use maglev_env::Status;

    fn row(law: &str, seed: u64, settled: bool, a_v_max: f64, gap_min_ratio: f64) -> SettlementRow {
        SettlementRow {
            law: law.into(),
            h0_mm: 10.0,
            speed_kmh: 300.0,
            seed,
            settled,
            status: Status::Ok,
            a_v_max,
            a_g_max: 1.0,
            gap_min_ratio,
            gap_max_ratio: 1.1,
        }
    }

    /// The amplification is the mean over the seeds of the paired ratios, and a case with an
    /// infeasible passage (settled or not) has none: it is never averaged away.
    #[test]
    fn amplification_pairs_the_seeds_and_refuses_infeasible_cases() {
        let rows = vec![
            row("ems", 1, false, 0.1, 0.9),
            row("ems", 1, true, 0.3, 0.8),
            row("ems", 2, false, 0.2, 0.9),
            row("ems", 2, true, 0.2, 0.8),
        ];
        let a = amplification(&rows, "ems", 10.0, 300.0).unwrap();
        assert!((a - 2.0).abs() < 1e-12, "{a}");
        let mut lost = rows.clone();
        lost[3].gap_min_ratio = 0.2;
        assert_eq!(amplification(&lost, "ems", 10.0, 300.0), None);
        assert_eq!(amplification(&rows, "gap-feedback", 10.0, 300.0), None);
    }

    /// A case's configuration: the 10-span line, smooth, settled by the draw only when asked.
    #[test]
    fn cases_set_the_line_and_its_settlement() {
        use super::super::{SettlementCase, SPANS};
        let cases = SettlementCase::all();
        assert_eq!(
            cases.len(),
            LAWS.len() * GAPS_MM.len() * SPEEDS.len() * SEEDS.len()
        );
        let p = cases[0]
            .params(&maglev_env::Params::resonance(), true)
            .unwrap();
        assert_eq!(p.guideway.spans, SPANS);
        assert_eq!(p.guideway.settlement_sd, SETTLEMENT_SD);
        assert_eq!(p.irregularity.kind, maglev_env::IrregularityKind::None);
        let flat = cases[0]
            .params(&maglev_env::Params::resonance(), false)
            .unwrap();
        assert_eq!(flat.guideway.settlement_sd, 0.0);
        assert_eq!(p.vehicle.h0, 8e-3);
    }
}
