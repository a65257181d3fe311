//! The `graded` benchmark: every method's setting on every hold-out case and a_rst, looked up
//! in the hold-out table of the whole box (every setting ran on every case, so a method's
//! row is the passage of its setting, bit for bit), the summary per level, and the goals of
//! the study (`docs/model.md` 5.10).

use serde::Serialize;

use super::choice::{best_constant, group_key, level_schedule, oracle_schedule, Table};
use super::models::{Chooser, ChooserKind};
use super::risk;
use super::Setting;
use maglev_env::benchmark::{Condition, NeuroPiRow};
use maglev_env::{ControlLaw, Params};

/// Method name of the best constant of the box (hindsight on the hold-out cases).
pub const BEST_CONSTANT: &str = "best-constant";
/// Method name of the earlier best constant, `ems` Ki 10 with the preset's filter and body
/// feedback (the paper pipeline's best constant).
pub const EARLIER_CONSTANT: &str = "constant-ems-ki10";
/// Method name of the base configuration's own law (for `resonance`: `ems` Ki 2.28,
/// lambda_c 20 m, beta 0.02 s), when the box holds it.
pub const PRESET: &str = "constant-preset";
/// Method name of the schedule that knows the level only (chosen on the database).
pub const LEVEL_SCHEDULE: &str = "level-schedule";
/// Method name of the oracle schedule (per speed and level, hindsight on the hold-out).
pub const ORACLE_SCHEDULE: &str = "oracle-schedule";

/// What a method's row says about where its choice came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// A fixed setting.
    Constant,
    /// Tuned in hindsight on the cases it is scored on.
    Hindsight,
    /// Knows the level, chosen on the database.
    Condition,
    /// Knows the hold-out outcomes per speed and level.
    Oracle,
    /// Learned or tabulated from the database, fed what the train measures.
    Learned,
}

/// The settings of the box each method applies, per hold-out case and a_rst.
pub struct Choices {
    /// Method name, kind and, per a_rst (outer) and case (inner), the setting index.
    pub methods: Vec<(String, Kind, Vec<Vec<usize>>)>,
    /// Each learned chooser's own choices before the risk filter ([`super::risk::filter`]),
    /// same layout (the filtered ones are in `methods`).
    pub unfiltered: Vec<(String, Vec<Vec<usize>>)>,
    /// Per hold-out case, whether the surrogate predicts no setting safe ([`risk::flags`]).
    pub flagged: Vec<bool>,
}

/// The index in `gain_box` of the `ems` setting (ki, lambda_c, beta), if present.
fn ems_index(gain_box: &[Setting], ki: f64, wavelength: f64, beta: f64) -> Option<usize> {
    gain_box
        .iter()
        .position(|s| s.law == ControlLaw::Ems && s.values == [ki, wavelength, beta])
}

/// Every method's choices on the hold-out table `holdout` for each `a_rst`: the constants, the
/// schedules (the level one chosen on `database`) and the `choosers`, each learned choice
/// through the risk filter of the calibrated surrogate among them ([`super::risk`]).
pub fn choose(
    base: &Params,
    holdout: &Table,
    database: &Table,
    gain_box: &[Setting],
    choosers: &[Chooser],
    a_rst: &[f64],
) -> Choices {
    let n = holdout.cases.len();
    let mut methods = Vec::new();
    let fixed = |s: usize| a_rst.iter().map(|_| vec![s; n]).collect::<Vec<_>>();
    let best: Vec<Vec<usize>> = a_rst
        .iter()
        .map(|&a| vec![best_constant(holdout, a).unwrap_or(0); n])
        .collect();
    methods.push((BEST_CONSTANT.to_string(), Kind::Hindsight, best));
    if let Some(s) = ems_index(gain_box, 10.0, 20.0, 0.02) {
        methods.push((EARLIER_CONSTANT.to_string(), Kind::Constant, fixed(s)));
    }
    let c = &base.control;
    if let Some(s) = (c.law == ControlLaw::Ems)
        .then(|| ems_index(gain_box, c.ki, c.track_wavelength, c.body_feedback))
        .flatten()
    {
        methods.push((PRESET.to_string(), Kind::Constant, fixed(s)));
    }
    let level: Vec<Vec<usize>> = a_rst
        .iter()
        .map(|&a| {
            let schedule = level_schedule(database, a);
            holdout
                .cases
                .iter()
                .map(|c| schedule.get(&c.av_scale.to_bits()).copied().unwrap_or(0))
                .collect()
        })
        .collect();
    methods.push((LEVEL_SCHEDULE.to_string(), Kind::Condition, level));
    let oracle = oracle_schedule(holdout);
    let per_case: Vec<usize> = holdout
        .cases
        .iter()
        .map(|c| oracle.get(&group_key(c)).copied().unwrap_or(0))
        .collect();
    methods.push((
        ORACLE_SCHEDULE.to_string(),
        Kind::Oracle,
        a_rst.iter().map(|_| per_case.clone()).collect(),
    ));
    // The surrogate's predictions of every hold-out case (they do not depend on a_rst), once.
    let surrogate = choosers
        .iter()
        .find(|c| c.kind() == ChooserKind::Surrogate)
        .and_then(|s| Some((s.forward(&risk::queries(holdout, 0.0))?, s.margin())));
    let mut unfiltered = Vec::new();
    for chooser in choosers {
        let (own, chosen): (Vec<Vec<usize>>, Vec<Vec<usize>>) = a_rst
            .iter()
            .map(|&a| {
                let own = chooser.choose(&risk::queries(holdout, a));
                let safe = match &surrogate {
                    Some((pred, margin)) => risk::filter(pred, *margin, gain_box, &own),
                    None => own.clone(),
                };
                (own, safe)
            })
            .unzip();
        unfiltered.push((chooser.name().to_string(), own));
        methods.push((chooser.name().to_string(), Kind::Learned, chosen));
    }
    let flagged = match &surrogate {
        Some((pred, margin)) => risk::flags(pred, gain_box.len(), *margin),
        None => vec![false; n],
    };
    Choices {
        methods,
        unfiltered,
        flagged,
    }
}

/// The `neuro_pi.csv` rows of `choices` on `holdout` (condition `graded`): the outcome of
/// each chosen setting, its `settings` text, Kp and Ki for `ems` (empty for `lqr`).
pub fn rows(
    base: &Params,
    holdout: &Table,
    gain_box: &[Setting],
    choices: &Choices,
    a_rst: &[f64],
) -> Vec<NeuroPiRow> {
    let mut out = Vec::new();
    for (name, _, chosen) in &choices.methods {
        for (j, &a) in a_rst.iter().enumerate() {
            for (c, case) in holdout.cases.iter().enumerate() {
                let s = chosen[j][c];
                let o = holdout.at(c, s);
                let setting = &gain_box[s];
                let (kp, ki) = match setting.law {
                    ControlLaw::Ems => {
                        let mut p = base.clone();
                        p.control.ki = setting.values[0];
                        (p.kp(), setting.values[0])
                    }
                    _ => (f64::NAN, f64::NAN),
                };
                out.push(NeuroPiRow {
                    method: name.clone(),
                    condition: Condition::Graded,
                    a_rst: a,
                    speed_kmh: case.speed_kmh,
                    kp,
                    ki,
                    a_v_max: o.a_v_max,
                    a_g_max: o.a_g_max,
                    status: o.status,
                    seed: Some(case.seed),
                    energy_j: None,
                    v_rms_dev: Some(o.v_rms_dev),
                    saturated_fraction: None,
                    gap_min_ratio: Some(o.gap_min_ratio),
                    gap_max_ratio: Some(o.gap_max_ratio),
                    sperling_wz: None,
                    iso2631_awk_rms: None,
                    guard_interventions: None,
                    av_scale: case.av_scale,
                    roughness_index: Some(o.roughness_index),
                    settings: holdout.texts[c * holdout.settings + s].clone(),
                    train_seed: None,
                });
            }
        }
    }
    out
}

/// One method's result on one level and a_rst.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LevelRow {
    /// Method name.
    pub method: String,
    /// Where the method's choice comes from.
    pub kind: Kind,
    /// Prescribed a_rst (m/s²).
    pub a_rst: f64,
    /// Track level (factor on Av).
    pub av_scale: f64,
    /// Cases.
    pub cases: usize,
    /// Infeasible cases (lost, not converged, or a gap outside (0.3, 1.7) h0).
    pub infeasible: usize,
    /// Feasible cases meeting a_rst.
    pub met: usize,
    /// Mean a_v,max over the feasible cases (m/s²).
    pub mean_a_v_max: f64,
    /// Mean RMS voltage deviation over the feasible cases (V).
    pub mean_v_rms_dev: f64,
    /// Mean per-case ratio of a_v,max to the oracle schedule's, over the feasible cases.
    pub mean_ratio_to_oracle: f64,
    /// Smallest gap over h0 of any case.
    pub min_gap_ratio: f64,
}

/// One method's choices on the hold-out cases without and with the gap guard under them
/// (`docs/model.md` 5.16), over every case and a_rst (a row of `graded_guard.csv`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GuardRow {
    /// Method name.
    pub method: String,
    /// Where its choice came from.
    pub kind: Kind,
    /// Passages (cases x a_rst).
    pub passages: usize,
    /// Infeasible without the guard.
    pub infeasible_without: usize,
    /// Infeasible with it.
    pub infeasible_with: usize,
    /// Meeting a_rst (feasible, a_v,max <= a_rst) without and with.
    pub meets_without: usize,
    /// With the guard.
    pub meets_with: usize,
    /// Mean a_v,max (m/s^2) over the passages feasible both without and with the guard.
    pub mean_a_v_max_without: f64,
    /// With the guard, the same passages.
    pub mean_a_v_max_with: f64,
    /// The guard's mean share of the vehicle-steps.
    pub guard_interventions: f64,
}

/// The counts and means of passages in pairs (without, with: the guard or the filter), as the
/// comparison tables report them.
#[derive(Default)]
struct Tally {
    passages: usize,
    infeasible: [usize; 2],
    meets: [usize; 2],
    sum_a_v_max: [f64; 2],
    both_feasible: usize,
}

impl Tally {
    /// One passage at `a_rst`, its outcome without and with.
    fn add(&mut self, a_rst: f64, pair: [&super::database::Outcome; 2]) {
        self.passages += 1;
        for (i, o) in pair.iter().enumerate() {
            self.infeasible[i] += usize::from(!o.is_feasible());
            self.meets[i] += usize::from(o.meets(a_rst));
        }
        if pair.iter().all(|o| o.is_feasible()) {
            self.both_feasible += 1;
            for (i, o) in pair.iter().enumerate() {
                self.sum_a_v_max[i] += o.a_v_max;
            }
        }
    }

    /// Mean a_v,max without and with over the passages feasible both ways (NaN for none).
    fn means(&self) -> [f64; 2] {
        let n = self.both_feasible;
        self.sum_a_v_max
            .map(|s| if n == 0 { f64::NAN } else { s / n as f64 })
    }
}

/// Every method's choices looked up in the hold-out table `plain` and in the same table with
/// the guard, `guarded` (the same cases and settings).
pub fn with_guard(
    plain: &Table,
    guarded: &Table,
    choices: &Choices,
    a_rst: &[f64],
) -> Vec<GuardRow> {
    choices
        .methods
        .iter()
        .map(|(name, kind, per_a)| {
            let mut t = Tally::default();
            let mut share = 0.0;
            for (&a, settings) in a_rst.iter().zip(per_a) {
                for (c, &s) in settings.iter().enumerate() {
                    t.add(a, [plain.at(c, s), guarded.at(c, s)]);
                    share += guarded.interventions[c * guarded.settings + s];
                }
            }
            let mean = t.means();
            GuardRow {
                method: name.clone(),
                kind: *kind,
                passages: t.passages,
                infeasible_without: t.infeasible[0],
                infeasible_with: t.infeasible[1],
                meets_without: t.meets[0],
                meets_with: t.meets[1],
                mean_a_v_max_without: mean[0],
                mean_a_v_max_with: mean[1],
                guard_interventions: if t.passages == 0 {
                    f64::NAN
                } else {
                    share / t.passages as f64
                },
            }
        })
        .collect()
}

/// One learned chooser's choices on the hold-out cases without and with the risk filter
/// ([`super::risk::filter`]), over every case and a_rst (a row of `graded_risk.csv`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RiskRow {
    /// Method name.
    pub method: String,
    /// Passages (cases x a_rst).
    pub passages: usize,
    /// Choices the filter changed.
    pub changed: usize,
    /// Passages of the cases flagged before the passage (no setting predicted safe).
    pub flagged: usize,
    /// Infeasible passages with the filter among the flagged ones.
    pub infeasible_flagged: usize,
    /// Infeasible with the chooser's own choices.
    pub infeasible_without: usize,
    /// Infeasible with the filtered ones.
    pub infeasible_with: usize,
    /// Meeting a_rst without the filter.
    pub meets_without: usize,
    /// Meeting a_rst with it.
    pub meets_with: usize,
    /// Mean a_v,max (m/s^2) over the passages feasible both without and with the filter.
    pub mean_a_v_max_without: f64,
    /// With the filter, the same passages.
    pub mean_a_v_max_with: f64,
}

/// Every learned chooser's choices before and after the risk filter, looked up in `holdout`.
pub fn with_risk_filter(holdout: &Table, choices: &Choices, a_rst: &[f64]) -> Vec<RiskRow> {
    choices
        .unfiltered
        .iter()
        .filter_map(|(name, own)| {
            let (_, _, safe) = choices.methods.iter().find(|(n, ..)| n == name)?;
            let mut t = Tally::default();
            let (mut changed, mut flagged, mut infeasible_flagged) = (0, 0, 0);
            for (j, &a) in a_rst.iter().enumerate() {
                for (c, (&s0, &s1)) in own[j].iter().zip(&safe[j]).enumerate() {
                    t.add(a, [holdout.at(c, s0), holdout.at(c, s1)]);
                    changed += usize::from(s0 != s1);
                    let flag = choices.flagged.get(c).copied().unwrap_or(false);
                    flagged += usize::from(flag);
                    infeasible_flagged += usize::from(flag && !holdout.at(c, s1).is_feasible());
                }
            }
            let mean = t.means();
            Some(RiskRow {
                method: name.clone(),
                passages: t.passages,
                changed,
                flagged,
                infeasible_flagged,
                infeasible_without: t.infeasible[0],
                infeasible_with: t.infeasible[1],
                meets_without: t.meets[0],
                meets_with: t.meets[1],
                mean_a_v_max_without: mean[0],
                mean_a_v_max_with: mean[1],
            })
        })
        .collect()
}

/// Per method, a_rst and level (and, with level NaN, over all levels): the counts and means.
pub fn by_level(
    holdout: &Table,
    choices: &Choices,
    a_rst: &[f64],
    levels: &[f64],
) -> Vec<LevelRow> {
    let oracle = choices
        .methods
        .iter()
        .find(|(n, ..)| n == ORACLE_SCHEDULE)
        .map(|(_, _, c)| c[0].clone());
    let mut out = Vec::new();
    for (name, kind, chosen) in &choices.methods {
        for (j, &a) in a_rst.iter().enumerate() {
            let mut groups: Vec<f64> = levels.to_vec();
            groups.push(f64::NAN);
            for level in groups {
                let cases: Vec<usize> = (0..holdout.cases.len())
                    .filter(|&c| level.is_nan() || holdout.cases[c].av_scale == level)
                    .collect();
                let outcomes: Vec<_> = cases
                    .iter()
                    .map(|&c| (c, holdout.at(c, chosen[j][c])))
                    .collect();
                let feasible: Vec<_> = outcomes.iter().filter(|(_, o)| o.is_feasible()).collect();
                let mean = |f: &dyn Fn(usize, &super::database::Outcome) -> f64| {
                    if feasible.is_empty() {
                        f64::NAN
                    } else {
                        feasible.iter().map(|(c, o)| f(*c, o)).sum::<f64>() / feasible.len() as f64
                    }
                };
                let ratio = |c: usize, o: &super::database::Outcome| match &oracle {
                    Some(best) => o.a_v_max / holdout.at(c, best[c]).a_v_max,
                    None => f64::NAN,
                };
                out.push(LevelRow {
                    method: name.clone(),
                    kind: *kind,
                    a_rst: a,
                    av_scale: level,
                    cases: cases.len(),
                    infeasible: outcomes.len() - feasible.len(),
                    met: outcomes.iter().filter(|(_, o)| o.meets(a)).count(),
                    mean_a_v_max: mean(&|_, o| o.a_v_max),
                    mean_v_rms_dev: mean(&|_, o| o.v_rms_dev),
                    mean_ratio_to_oracle: mean(&ratio),
                    min_gap_ratio: outcomes
                        .iter()
                        .map(|(_, o)| o.gap_min_ratio)
                        .fold(f64::INFINITY, f64::min),
                });
            }
        }
    }
    out
}

/// One goal of the study for one learned method: the measured figure, its mark, met or not.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Goal {
    /// Which goal (1-4).
    pub goal: usize,
    /// The learned method.
    pub method: String,
    /// What is measured, in words.
    pub what: String,
    /// The measured figure.
    pub value: f64,
    /// The mark it must reach.
    pub mark: f64,
    /// Whether it is met.
    pub met: bool,
}

fn find<'a>(rows: &'a [LevelRow], method: &str, a_rst: f64, level: f64) -> Option<&'a LevelRow> {
    rows.iter().find(|r| {
        r.method == method
            && r.a_rst == a_rst
            && (r.av_scale == level || (r.av_scale.is_nan() && level.is_nan()))
    })
}

/// The goals of the study for every learned method of `rows` (tight a_rst `tight`, loose
/// `loose`, the good levels those <= 0.03).
pub fn goals(rows: &[LevelRow], levels: &[f64], tight: f64, loose: f64) -> Vec<Goal> {
    let learned: Vec<String> = {
        let mut v: Vec<String> = rows
            .iter()
            .filter(|r| r.kind == Kind::Learned)
            .map(|r| r.method.clone())
            .collect();
        v.dedup();
        v
    };
    let mut out = Vec::new();
    let nan = f64::NAN;
    for m in learned {
        let (Some(all), Some(best)) = (
            find(rows, &m, tight, nan),
            find(rows, BEST_CONSTANT, tight, nan),
        ) else {
            continue;
        };
        let ratio = all.met as f64 / (best.met as f64).max(1.0);
        out.push(Goal {
            goal: 1,
            method: m.clone(),
            what: format!(
                "cases meeting a_rst = {tight} vs best-constant's ({} vs {} of {}), with {} infeasible",
                all.met, best.met, all.cases, all.infeasible
            ),
            value: ratio,
            mark: 1.3,
            met: ratio >= 1.3 && all.infeasible == 0,
        });
        let mut worst_good: f64 = 0.0;
        let mut worst_any: f64 = 0.0;
        for &l in levels {
            let (Some(a), Some(b)) = (
                find(rows, &m, tight, l),
                find(rows, BEST_CONSTANT, tight, l),
            ) else {
                continue;
            };
            let r = if a.infeasible > 0 {
                f64::INFINITY
            } else {
                a.mean_a_v_max / b.mean_a_v_max
            };
            if l <= 0.03 {
                worst_good = worst_good.max(r);
            }
            worst_any = worst_any.max(r);
        }
        out.push(Goal {
            goal: 2,
            method: m.clone(),
            what: format!(
                "worst per-level mean a_v,max vs best-constant's at a_rst = {tight}: levels <= 0.03 \
                 (mark 0.6); every level {worst_any:.3} (mark 1)"
            ),
            value: worst_good,
            mark: 0.6,
            met: worst_good <= 0.6 && worst_any <= 1.0,
        });
        out.push(Goal {
            goal: 3,
            method: m.clone(),
            what: format!("mean per-case a_v,max ratio to oracle-schedule at a_rst = {tight}"),
            value: all.mean_ratio_to_oracle,
            mark: 1.15,
            met: all.mean_ratio_to_oracle <= 1.15 && all.infeasible == 0,
        });
        if let (Some(a), Some(b)) = (
            find(rows, &m, loose, nan),
            find(rows, BEST_CONSTANT, loose, nan),
        ) {
            let r = a.mean_v_rms_dev / b.mean_v_rms_dev;
            out.push(Goal {
                goal: 4,
                method: m.clone(),
                what: format!(
                    "mean v_rms_dev vs best-constant's at a_rst = {loose} ({:.2} vs {:.2} V), \
                     {} infeasible",
                    a.mean_v_rms_dev, b.mean_v_rms_dev, a.infeasible
                ),
                value: r,
                mark: 1.0,
                met: r < 1.0 && a.infeasible == 0,
            });
        }
    }
    out
}
