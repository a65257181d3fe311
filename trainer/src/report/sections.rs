//! The sections of `REPORT.md`, each a function appending Markdown.
//!
//! A section is a [`Section`] in [`SECTIONS`]; to add one, write the function (it sees the
//! inputs and everything computed in the [`ReportSummary`]) and add it to the list, and add
//! its skip note, if it has inputs that may be missing, to [`skip_notes`].

use std::fmt::Write as _;
use std::path::Path;

use super::inputs::Inputs;
use super::tables::{by_speed, value, InfeasibleSpeeds};
use super::ReportSummary;
use crate::studies::paper::evaluation::benchmark::{methods, num};
use crate::studies::paper::files::{DATABASE_FILE, EVALUATION_FILE, FIG13_CHECK_FILE};
use maglev_env::benchmark::{Condition, A_RST, REFERENCE_GAINS};

/// Append a line to a `String` (writing to a `String` cannot fail).
macro_rules! md {
    ($dst:expr) => { $dst.push('\n') };
    ($dst:expr, $($arg:tt)*) => {{ let _ = writeln!($dst, $($arg)*); }};
}

/// A section of the report: appends its Markdown to the string.
pub type Section = fn(&Inputs, &ReportSummary, &mut String);

/// Every section, in report order.
pub const SECTIONS: [Section; 10] = [
    introduction,
    super::lever::section,
    figures,
    super::ranking::goals,
    super::external::studies,
    super::ranking::benchmark,
    super::external::rl_training,
    infeasibility,
    model_metrics,
    fig13_check,
];

/// The notes of the sections whose inputs are missing, for the list of skipped items.
pub fn skip_notes(inputs: &Inputs) -> Vec<String> {
    let mut out: Vec<String> = super::lever::skip_note(inputs).into_iter().collect();
    out.extend(super::external::skip_notes(inputs));
    if inputs.database.is_none() {
        out.push(format!("infeasibility section: missing {DATABASE_FILE}"));
    }
    if inputs.check.is_none() {
        out.push(format!(
            "Fig. 13-14 check summary: missing {FIG13_CHECK_FILE}"
        ));
    }
    if !inputs.missing_evaluations.is_empty() {
        out.push(format!(
            "model metrics: missing {}",
            inputs
                .missing_evaluations
                .iter()
                .map(|m| format!("artifacts/{m}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    out
}

/// The distinct speeds (km/h) of one condition, ascending.
fn speeds(inputs: &Inputs, condition: Condition) -> Vec<f64> {
    let mut v: Vec<f64> = inputs
        .neuro
        .iter()
        .filter(|r| r.condition == condition)
        .map(|r| r.speed_kmh)
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// One sentence on the learning database (empty without one).
fn database_sentence(inputs: &Inputs) -> String {
    let Some(db) = &inputs.database else {
        return String::new();
    };
    let mut kis: Vec<f64> = db.iter().map(|r| r.ki).collect();
    kis.sort_by(f64::total_cmp);
    kis.dedup();
    format!(
        "The learning database (Figs. 10-11) holds {} runs: {} speeds x {} integral gains \
         (Ki {}..{}), {} of them not ok. ",
        db.len(),
        by_speed(db).len(),
        kis.len(),
        kis.first().copied().unwrap_or(f64::NAN),
        kis.last().copied().unwrap_or(f64::NAN),
        db.iter().filter(|r| !r.is_ok()).count()
    )
}

/// The standard a_rst values in words: `0.05, 0.10, 0.15 and 0.20`.
fn a_rst_list() -> String {
    let words: Vec<String> = A_RST.iter().map(|a| format!("{a:.2}")).collect();
    match words.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// The title and the paragraph on what the report holds.
fn introduction(inputs: &Inputs, _summary: &ReportSummary, s: &mut String) {
    md!(
        s,
        "# maglev-gym: neuro-PI control of maglev vehicles on a flexible guideway"
    );
    md!(s);
    let methods = methods(&inputs.neuro);
    md!(
        s,
        "This report reproduces Section 5 of J.D. Yau's neuro-PI study: controlled maglev \
         oscillators crossing a flexible guideway, a learning database of maximum accelerations \
         vs speed and PI gains, neural models mapping (v, a_v,max, a_g,max) to (Kp, Ki), and the \
         neuro-PI benchmark in which each method picks gains per speed to hold the vehicle \
         acceleration under a preset a_rst. {}The benchmark compares {} methods ({}) on \
         the training condition ({} speeds, smooth guideway), the unseen condition ({} \
         off-grid speeds, smooth guideway) and the irregular condition ({} speeds on the \
         paper's irregular guideway with seeds the database never used), for a_rst = {} \
         m/s^2: {} simulation runs in all.",
        database_sentence(inputs),
        methods.len(),
        methods.join(", "),
        speeds(inputs, Condition::Training).len(),
        speeds(inputs, Condition::Unseen).len(),
        speeds(inputs, Condition::Irregular).len(),
        a_rst_list(),
        inputs.neuro.len()
    );
    md!(s);
}

fn rel(results: &Path, p: &Path) -> String {
    p.strip_prefix(results)
        .unwrap_or(p)
        .to_string_lossy()
        .into_owned()
}

/// The embedded figures and the list of what was skipped.
fn figures(inputs: &Inputs, summary: &ReportSummary, s: &mut String) {
    md!(s, "## Figures");
    md!(s);
    for f in &summary.figures {
        let r = rel(&inputs.results, f);
        md!(s, "![{r}]({r})");
        md!(s);
        for (_, caption) in summary.captions.iter().filter(|(p, _)| p == f) {
            md!(s, "*{caption}*");
            md!(s);
        }
    }
    if !summary.skipped.is_empty() {
        md!(s, "### Skipped");
        md!(s);
        for k in &summary.skipped {
            md!(s, "- {k}");
        }
        md!(s);
    }
}

fn speeds_list(v: &[f64]) -> String {
    v.iter()
        .map(|s| format!("{s}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// One line of the infeasibility list.
fn infeasible_line(s: &mut String, inf: &InfeasibleSpeeds, n_speeds: usize) {
    if inf.speeds_kmh.is_empty() {
        md!(
            s,
            "- a_rst = {:.2} m/s²: some gain in the trained range meets a_rst at every \
             database speed.",
            inf.a_rst
        );
        return;
    }
    let best = inf
        .speeds_kmh
        .iter()
        .zip(&inf.best_a_v_max)
        .map(|(v, b)| format!("{v} km/h: {}", num(*b, 4)))
        .collect::<Vec<_>>()
        .join("; ");
    md!(
        s,
        "- a_rst = {:.2} m/s²: no gain in the trained range can meet a_rst at these \
         speeds: {} km/h ({} of {} speeds; smallest ok a_v,max in m/s²: {best}).",
        inf.a_rst,
        speeds_list(&inf.speeds_kmh),
        inf.speeds_kmh.len(),
        n_speeds
    );
}

/// The database speeds where no gain meets a_rst.
fn infeasibility(inputs: &Inputs, summary: &ReportSummary, s: &mut String) {
    md!(s, "## Infeasibility");
    md!(s);
    match &inputs.database {
        None => md!(s, "Skipped: {DATABASE_FILE} is missing."),
        Some(db) => {
            let max_ki = db.iter().map(|r| r.ki).fold(f64::NEG_INFINITY, f64::max);
            md!(
                s,
                "From the database (training condition): the speeds at which no run with status \
                 ok, up to the largest gain Ki = {max_ki}, keeps a_v,max within a_rst. No \
                 method restricted to the trained gain range can meet a_rst there."
            );
            md!(s);
            let n_speeds = by_speed(db).len();
            for inf in &summary.infeasible {
                infeasible_line(s, inf, n_speeds);
            }
        }
    }
    md!(s);
}

/// The protocol scores of every model.
fn model_metrics(inputs: &Inputs, summary: &ReportSummary, s: &mut String) {
    md!(s, "## Model metrics");
    md!(s);
    let Some(first) = summary.metrics.first() else {
        md!(
            s,
            "Skipped: no {EVALUATION_FILE} with metric fields under {}.",
            inputs.artifacts.display()
        );
        md!(s);
        return;
    };
    let cols: Vec<&str> = first.scores.metrics().iter().map(|(k, _)| *k).collect();
    md!(s, "| model | protocol | {} |", cols.join(" | "));
    md!(s, "| --- | --- |{}", " ---: |".repeat(cols.len()));
    for r in &summary.metrics {
        let cells: Vec<String> = r.scores.metrics().iter().map(|(_, v)| value(*v)).collect();
        md!(
            s,
            "| {} | {} | {} |",
            r.model.name(),
            r.scores.protocol.as_str(),
            cells.join(" | ")
        );
    }
    md!(s);
    md!(
        s,
        "The paper protocol tests on rows drawn from the training set (fit only); the honest \
         protocol holds out speeds and gains."
    );
    if !inputs.missing_evaluations.is_empty() {
        md!(s);
        md!(s, "Missing: {}.", inputs.missing_evaluations.join(", "));
    }
    md!(s);
}

fn percent(x: Option<f64>) -> String {
    x.map_or("—".into(), |x| format!("{:.1}%", 100.0 * x))
}

/// The Fig. 13-14 check in numbers.
fn fig13_check(_inputs: &Inputs, summary: &ReportSummary, s: &mut String) {
    md!(s, "## Fig. 13-14 check");
    md!(s);
    let Some(f) = &summary.fig13 else {
        md!(s, "Skipped: {FIG13_CHECK_FILE} is missing.");
        return;
    };
    md!(
        s,
        "The BPN fed with the response (v, a_v,max, a_g,max) of the constant PI \
         Kp = {}, Ki = {} at {} speeds ({} re-simulated ok):",
        REFERENCE_GAINS.0,
        REFERENCE_GAINS.1,
        f.n_rows,
        f.n_ok
    );
    md!(s);
    md!(
        s,
        "- max |Ki_pred - Ki_target| = {}",
        num(f.max_abs_ki_error, 3)
    );
    md!(
        s,
        "- max |Kp_pred - Kp_target| = {}",
        num(f.max_abs_kp_error, 4)
    );
    md!(
        s,
        "- max relative a_v,max error of the re-simulation = {} (mean {})",
        percent(f.max_rel_a_v_error),
        percent(f.mean_rel_a_v_error)
    );
}
