//! The neuro-PI evaluation (Sections 5.3-5.4): gains from each method for (v, a_g,max, a_rst),
//! a closed-loop passage with them, and the achieved a_v,max; plus the Fig. 13-14 check.

use crate::results::CheckRow;
use crate::studies::paper::database::point_params;
use crate::studies::paper::evaluation::baseline::DatabaseBaseline;
use crate::studies::paper::nn::{GainModel, KpRule};
use crate::study::progress;
use indicatif::ProgressBar;
use maglev_env::benchmark::{Case, Effort, NeuroPiRow, REFERENCE_GAINS};
use maglev_env::{batch, ConfigError, ControlLaw, IrregularityKind, Params, Summary};

/// Smallest integral gain a method may apply (V m/A/s): predictions are clipped to it.
pub const KI_FLOOR: f64 = 1e-3;

/// Method name of the constant PI at the grid's smallest Ki.
pub const CONSTANT_LOW: &str = "constant-pi-low";
/// Method name of the constant PI at the grid's largest Ki: the effort reference of the
/// benchmark ("the largest constant gain").
pub const CONSTANT_HIGH: &str = "constant-pi-high";
/// Method name of the database baseline (an oracle on the training condition: it re-simulates
/// exactly a database point).
pub const DATABASE_BASELINE: &str = "database-baseline";

/// A loaded gain model with its method name.
pub type NamedModel = (String, Box<dyn GainModel>);

/// How a method chooses gains.
pub enum Method<'a> {
    /// Fixed gains (kp, ki).
    Constant(f64, f64),
    /// A learned or tabulated model fed with (v, a_rst, a_g,max).
    Model(&'a dyn GainModel),
    /// A configuration change applied to every case (`section.key=value`, e.g. the model-based
    /// reference `control.law=lqr`), run with the gains the changed configuration gives (`kp`,
    /// `ki` empty in the rows of the `lqr` law, which does not use them).
    Configured(Vec<String>),
}

impl Method<'_> {
    /// Whether the gains depend on `a_rst` (otherwise one passage per case serves every
    /// `a_rst`).
    fn depends_on_a_rst(&self) -> bool {
        matches!(self, Method::Model(_))
    }
}

/// Gains clipped to what a method may apply: Kp >= 0, Ki >= [`KI_FLOOR`], non-finite values
/// to those floors.
fn clip_gains(kp: f64, ki: f64) -> (f64, f64) {
    (
        if kp.is_finite() { kp.max(0.0) } else { 0.0 },
        if ki.is_finite() {
            ki.max(KI_FLOOR)
        } else {
            KI_FLOOR
        },
    )
}

/// The row of one closed-loop passage of `case` under `params` (the case's, possibly changed)
/// with the gains (kp, ki) that gave `s` (its history recorded for the ride-comfort columns),
/// its `settings` the overrides of `params` on `base`; the row's `method` and `a_rst` are
/// left for the caller.
pub fn passage_row(
    base: &Params,
    case: &Case,
    params: &Params,
    (kp, ki): (f64, f64),
    s: &Summary,
) -> NeuroPiRow {
    let psd = params.irregularity.kind == IrregularityKind::Psd;
    let seed = psd.then_some(params.irregularity.seed);
    NeuroPiRow {
        method: String::new(),
        condition: case.condition,
        a_rst: f64::NAN,
        speed_kmh: case.speed_kmh,
        kp,
        ki,
        a_v_max: s.a_v_max,
        a_g_max: s.a_g_max,
        status: s.status,
        seed,
        energy_j: None,
        v_rms_dev: None,
        saturated_fraction: None,
        gap_min_ratio: None,
        gap_max_ratio: None,
        sperling_wz: None,
        iso2631_awk_rms: None,
        guard_interventions: None,
        av_scale: if psd {
            params.irregularity.av_scale
        } else {
            0.0
        },
        roughness_index: Some(s.roughness_index),
        settings: params.settings_from(base),
        train_seed: None,
    }
    .with_effort(Effort::of(s, params.vehicle.h0))
}

/// The summaries of the passages of `params` at the gains (kp, ki) of each, with their
/// histories when `history` (on the batch runner), advancing `bar`.
fn run_points(
    points: &[Params],
    history: bool,
    bar: &ProgressBar,
) -> Result<Vec<Summary>, ConfigError> {
    let options = batch::Options {
        history,
        ..batch::Options::default()
    };
    batch::run(points, options, &|_| bar.inc(1))
        .into_iter()
        .collect()
}

/// One passage of an evaluation: its case, method, configuration, gains and the a_rst
/// values it is reported under.
struct Passage {
    case: usize,
    method: usize,
    params: Params,
    kp: f64,
    ki: f64,
    a_rst: Vec<f64>,
}

/// Evaluate every method on every case and a_rst (every passage on the batch runner). The
/// guideway input a_g,max of each case is the response under the reference constant PI, as in
/// Section 5.4. A method whose gains do not depend on `a_rst` runs one passage per case,
/// reported under every `a_rst`.
pub fn evaluate(
    base: &Params,
    cases: &[Case],
    methods: &[(String, Method)],
    a_rst: &[f64],
) -> Result<Vec<NeuroPiRow>, ConfigError> {
    let needs_reference = methods.iter().any(|(_, m)| m.depends_on_a_rst());
    let (kp0, ki0) = REFERENCE_GAINS;
    let references: Vec<Params> = if needs_reference {
        let at = |c: &Case| point_params(&c.params, c.speed_kmh, kp0, ki0);
        cases.iter().map(at).collect()
    } else {
        Vec::new()
    };
    let bar = progress(references.len(), "neuro-pi");
    let a_g_reference: Vec<f64> = if needs_reference {
        let summaries = run_points(&references, false, &bar)?;
        summaries.iter().map(|s| s.a_g_max).collect()
    } else {
        vec![f64::NAN; cases.len()]
    };
    let mut passages = Vec::new();
    for (c, case) in cases.iter().enumerate() {
        for (m, (_, method)) in methods.iter().enumerate() {
            let mut push = |params: Params, kp: f64, ki: f64, a_rst: Vec<f64>| {
                let params = point_params(&params, case.speed_kmh, kp, ki);
                passages.push(Passage {
                    case: c,
                    method: m,
                    params,
                    kp,
                    ki,
                    a_rst,
                })
            };
            match method {
                Method::Constant(kp, ki) => {
                    let (kp, ki) = clip_gains(*kp, *ki);
                    push(case.params.clone(), kp, ki, a_rst.to_vec());
                }
                Method::Configured(sets) => {
                    let params = case.params.with_overrides(sets)?;
                    let (kp, ki) = (params.kp(), params.control.ki);
                    push(params, kp, ki, a_rst.to_vec());
                }
                Method::Model(model) => {
                    for &target in a_rst {
                        let (kp, ki) =
                            model.predict_gains(case.speed_kmh, target, a_g_reference[c]);
                        let (kp, ki) = clip_gains(kp, ki);
                        push(case.params.clone(), kp, ki, vec![target]);
                    }
                }
            }
        }
    }
    bar.inc_length(passages.len() as u64);
    let points: Vec<Params> = passages.iter().map(|p| p.params.clone()).collect();
    let summaries = run_points(&points, true, &bar)?;
    bar.finish_and_clear();
    let mut rows = Vec::new();
    for (p, s) in passages.iter().zip(&summaries) {
        let mut row = passage_row(base, &cases[p.case], &p.params, (p.kp, p.ki), s);
        let name = &methods[p.method].0;
        if matches!(methods[p.method].1, Method::Configured(_))
            && p.params.control.law == ControlLaw::Lqr
        {
            // Not a PI method: its gains come from the LQR weights.
            (row.kp, row.ki) = (f64::NAN, f64::NAN);
        }
        for &target in &p.a_rst {
            rows.push(NeuroPiRow {
                method: name.clone(),
                a_rst: target,
                ..row.clone()
            });
        }
    }
    // Order: method, condition, a_rst, speed (stable for diffs and plots).
    let order = |name: &str| {
        methods
            .iter()
            .position(|(n, _)| n == name)
            .unwrap_or(usize::MAX)
    };
    rows.sort_by(|a, b| {
        (
            order(&a.method),
            a.condition,
            a.seed,
            a.a_rst.to_bits(),
            a.speed_kmh.to_bits(),
        )
            .cmp(&(
                order(&b.method),
                b.condition,
                b.seed,
                b.a_rst.to_bits(),
                b.speed_kmh.to_bits(),
            ))
    });
    Ok(rows)
}

/// Fig. 13-14: feed the constant PI's response to `model`, re-simulate with its gains.
pub fn reference_check(
    base: &Params,
    speeds: &[f64],
    model: &dyn GainModel,
) -> Result<Vec<CheckRow>, ConfigError> {
    let (kp0, ki0) = REFERENCE_GAINS;
    let bar = ProgressBar::hidden();
    let at = |v: f64, kp: f64, ki: f64| point_params(base, v, kp, ki);
    let references: Vec<Params> = speeds.iter().map(|&v| at(v, kp0, ki0)).collect();
    let references = run_points(&references, false, &bar)?;
    let gains: Vec<(f64, f64)> = speeds
        .iter()
        .zip(&references)
        .map(|(&v, reference)| {
            let (kp, ki) = model.predict_gains(v, reference.a_v_max, reference.a_g_max);
            (kp.max(0.0), ki.max(KI_FLOOR))
        })
        .collect();
    let points: Vec<Params> = speeds
        .iter()
        .zip(&gains)
        .map(|(&v, &(kp, ki))| at(v, kp, ki))
        .collect();
    let summaries = run_points(&points, false, &bar)?;
    let rows = speeds
        .iter()
        .zip(references.iter().zip(gains.iter().zip(summaries)));
    let rows = rows.map(|(&v, (reference, (&(kp, ki), s)))| CheckRow {
        speed_kmh: v,
        kp_target: kp0,
        ki_target: ki0,
        kp_pred: kp,
        ki_pred: ki,
        a_v_target: reference.a_v_max,
        a_v_resim: s.a_v_max,
        status: s.status,
    });
    Ok(rows.collect())
}

/// The standard method list: constant PI at the grid's low and high gains (Kp by `rule`), the
/// database baseline, then the given models.
pub fn methods<'a>(
    rule: KpRule,
    kis: (f64, f64),
    baseline: &'a DatabaseBaseline,
    models: &'a [NamedModel],
) -> Vec<(String, Method<'a>)> {
    let mut out = vec![
        (
            CONSTANT_LOW.to_string(),
            Method::Constant(rule.kp(kis.0), kis.0),
        ),
        (
            CONSTANT_HIGH.to_string(),
            Method::Constant(rule.kp(kis.1), kis.1),
        ),
        (DATABASE_BASELINE.to_string(), Method::Model(baseline)),
    ];
    out.extend(
        models
            .iter()
            .map(|(n, m)| (n.clone(), Method::Model(m.as_ref()))),
    );
    out
}
