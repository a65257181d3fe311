//! Figs. 8-9: the Section 5.2 time histories at the resonant speed (the guideway's mid-span
//! acceleration and the first and last vehicle's).

use super::Drawn;
use crate::plots::{Figure, Panel, Series, SeriesKind, DEFAULT_SIZE};
use crate::report::inputs::{History, Inputs};
use crate::studies::paper::files::HISTORY_FIGURES;

/// Figs. 8-9: the Section 5.2 histories at the resonant speed.
pub(super) fn resonance_histories(inputs: &Inputs) -> Drawn {
    const FILES: [&str; 2] = HISTORY_FIGURES;
    let h = &inputs.histories;
    let missing = inputs.missing_histories.join(" and ");
    if h.is_empty() {
        return Drawn::skip_all(&FILES, &format!("missing {missing}"));
    }
    let mut drawn = Drawn {
        figures: vec![(FILES[0], fig08(h)), (FILES[1], fig09(h))],
        skipped: Vec::new(),
        captions: Vec::new(),
    };
    if !inputs.missing_histories.is_empty() {
        drawn.skipped.push(format!(
            "figs. 8-9 show one gain pair only: missing {missing}"
        ));
    }
    drawn
}

/// Fig. 8: the mid-span acceleration under the reference gains and, below, how much the other
/// gain pair changes it (the two curves would lie on top of each other: the gains barely move
/// the guideway).
fn fig08(histories: &[(String, History)]) -> Figure {
    let t_label = "time t (s)";
    let series = |h: &History| -> Vec<(f64, f64)> {
        h.t.iter().copied().zip(h.a_mid.iter().copied()).collect()
    };
    // The reference gains (the last history) on top; the others as differences from them.
    let Some((ref_label, reference)) = histories.last() else {
        return Figure::single(
            "Fig. 8: resonant response of the guideway",
            Panel::new("no history", t_label, "a_mid (m/s²)"),
        );
    };
    let mut top = Panel::new(
        format!("mid-span acceleration at 360 km/h, {ref_label} (modes up to max(30 Hz, f3))"),
        t_label,
        "mid-span acceleration a_mid (m/s²)",
    );
    top.series.push(Series::new(
        ref_label.clone(),
        series(reference),
        SeriesKind::Line,
        0,
    ));
    let mut panels = vec![top];
    let others = &histories[..histories.len() - 1];
    if !others.is_empty() {
        let mut diff = Panel::new(
            format!("the other gains minus {ref_label}"),
            t_label,
            "difference in a_mid (m/s²)",
        );
        for (i, (label, h)) in others.iter().enumerate() {
            let pts =
                h.t.iter()
                    .zip(&h.a_mid)
                    .zip(&reference.a_mid)
                    .map(|((&t, &a), &b)| (t, a - b))
                    .collect();
            diff.series.push(Series::new(
                format!("{label} minus {ref_label}"),
                pts,
                SeriesKind::Line,
                i + 1,
            ));
        }
        panels.push(diff);
    }
    Figure {
        title: "Fig. 8: resonant response of the guideway".into(),
        grid: (panels.len(), 1),
        panels,
        size: DEFAULT_SIZE,
    }
}

fn fig09(histories: &[(String, History)]) -> Figure {
    let panels = histories
        .iter()
        .map(|(label, h)| {
            let mut panel = Panel::new(
                format!("vehicles at 360 km/h, {label}"),
                "time t (s)",
                "vehicle acceleration a_v (m/s²)",
            );
            let mut picks: Vec<&(usize, Vec<f64>)> = h.a_v.iter().take(1).collect();
            if h.a_v.len() > 1 {
                picks.extend(h.a_v.last());
            }
            for (k, (n, a)) in picks.into_iter().enumerate() {
                let which = if k == 0 { "first" } else { "last" };
                let pts = h.t.iter().copied().zip(a.iter().copied()).collect();
                panel.series.push(Series::new(
                    format!("{which} vehicle (#{n})"),
                    pts,
                    SeriesKind::Line,
                    k,
                ));
            }
            panel
        })
        .collect::<Vec<_>>();
    Figure {
        title: "Fig. 9: vertical acceleration of the first and last vehicle".into(),
        grid: (panels.len(), 1),
        panels,
        size: DEFAULT_SIZE,
    }
}
