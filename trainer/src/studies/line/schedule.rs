//! The line study's second part (`docs/studies.md` 5): schedules that follow the track along a
//! line whose quality changes span by span (`irregularity.quality_change`, `docs/model.md`
//! 6.1), against the best constant and the best per-passage choice.
//!
//! - **Lines**: 20 spans (600 m) of the `resonance` preset, the printed Av graded per span by
//!   the seeded Markov chain of the levels [`AV_SCALE_LEVELS`] (quality_change 0.5), 1024 rail
//!   components, the train's windowed roughness index over W = 30 m: `MaglevLine-v0`'s line.
//!   One line per seed, at [`SPEEDS`].
//! - **Database** (tuning seeds 1-2): every setting of the gain box on *uniform* lines at every
//!   level; per (law, speed, level) the setting robust on both seeds (feasible, gap excursion
//!   at most [`ROBUST_EXCURSION`]) with the least mean a_v,max, and the mean roughness index of
//!   that level, which maps an index back to a level (geometric midpoints).
//! - **Schedules** (one per law of the box: a gain change within a law is bumpless,
//!   `Simulation::set_controller`; a change of law is not): each time the lead vehicle reaches
//!   a pier, the setting of the level the windowed index reads (`window`, from the first pier
//!   after a full window of the line, W = 30 m), or of the roughest true level under the train
//!   and on the span ahead (`level oracle`: the levels the train cannot sense). A passage
//!   starts on the setting of the roughest level (the safe side).
//!   Which law's schedule is *the* per-span schedule is chosen on the tuning lines.
//! - **Baselines**: the best constant over the whole box (42 settings of both laws) chosen on
//!   the tuning lines (seeds 1-4; fewest infeasible, then mean a_v,max), and the best
//!   per-passage choice: per hold-out line and speed, the feasible setting of the box with the
//!   least a_v,max on that very passage (a hindsight oracle).
//! - **Hold-out** lines 1001-1004 and confirmation lines 2001-2004, never tuned on.

use super::super::graded::{gain_box, Setting};
use crate::study::{progress, run_rows};
use maglev_env::benchmark::AV_SCALE_LEVELS;
use maglev_env::control::gains::apply_settings;
use maglev_env::irregularity::span_quality;
use maglev_env::outcome::{choose_constant, Outcome};
use maglev_env::rl::action::GainAction;
use maglev_env::{ConfigError, ControlLaw, IrregularityKind, Params, Simulation, Status};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use maglev_env::benchmark::{
    LINE_COMPONENTS as COMPONENTS, LINE_CONFIRMATION_SEEDS as CONFIRMATION_SEEDS,
    LINE_DATABASE_SEEDS as DATABASE_SEEDS, LINE_HOLDOUT_SEEDS as HOLDOUT_SEEDS,
    LINE_QUALITY_CHANGE as QUALITY_CHANGE, LINE_SPANS as SPANS, LINE_SPEEDS as SPEEDS,
    LINE_TUNING_SEEDS as TUNING_SEEDS, LINE_WINDOW_M as WINDOW_M,
};
/// The comfort requirement a_rst (m/s^2) of the goal.
pub const A_RST: f64 = 0.05;
/// The largest gap excursion |h / h0 - 1| of a robust database choice (the band's is 0.7).
pub const ROBUST_EXCURSION: f64 = 0.5;
/// The laws of the schedules.
pub const LAWS: [ControlLaw; 2] = [ControlLaw::Ems, ControlLaw::Lqr];

/// How a schedule senses the track.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sensing {
    /// The windowed roughness index the train measures.
    Window,
    /// The true levels under the train and on the span ahead (an oracle).
    Oracle,
}

impl Sensing {
    /// The name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Sensing::Window => "window",
            Sensing::Oracle => "level oracle",
        }
    }
}

/// `base` on the line of `seed` at `speed_kmh` with `setting`; uniform at `level` (a factor
/// on the printed Av) when given, else the Markov line.
pub fn line_params(
    base: &Params,
    setting: &Setting,
    speed_kmh: f64,
    seed: u64,
    level: Option<f64>,
) -> Result<Params, ConfigError> {
    let mut p = apply_settings(base, &setting.settings()?)?;
    p.train.speed_kmh = speed_kmh;
    p.guideway.spans = SPANS;
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.seed = seed;
    p.irregularity.components = COMPONENTS;
    p.irregularity.av_scale = level.unwrap_or(1.0);
    p.irregularity.quality_change = if level.is_some() { 0.0 } else { QUALITY_CHANGE };
    p.irregularity.span_scale = Vec::new();
    p.control.roughness_window = WINDOW_M;
    p.validate()?;
    Ok(p)
}

/// A passage's outcome in the rows: the method, its line and what it measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScheduleRow {
    /// `database`, `tuning`, `holdout` or `confirmation`.
    pub part: String,
    /// `constant` (one setting of the box) or a schedule (`window ems`, `level oracle lqr`).
    pub method: String,
    /// The setting's label for a constant, the law for a schedule.
    pub setting: String,
    /// Speed (km/h).
    pub speed_kmh: f64,
    /// The line's seed.
    pub seed: u64,
    /// The uniform line's level (database), NaN on a Markov line.
    pub level: f64,
    /// How the run ended.
    pub status: Status,
    /// a_v,max (m/s^2).
    pub a_v_max: f64,
    /// Smallest gap over h0.
    pub gap_min_ratio: f64,
    /// Largest gap over h0.
    pub gap_max_ratio: f64,
    /// The passage's roughness index (m/s^2).
    pub roughness_index: f64,
    /// Gain changes made (schedules; 0 for a constant).
    pub changes: usize,
}

impl ScheduleRow {
    fn of(part: &str, method: &str, setting: String, p: &Params, o: &Outcome) -> ScheduleRow {
        let uniform = p.irregularity.quality_change == 0.0;
        ScheduleRow {
            part: part.into(),
            method: method.into(),
            setting,
            speed_kmh: p.train.speed_kmh,
            seed: p.irregularity.seed,
            level: if uniform {
                p.irregularity.av_scale
            } else {
                f64::NAN
            },
            status: o.status,
            a_v_max: o.a_v_max,
            gap_min_ratio: o.gap_min_ratio,
            gap_max_ratio: o.gap_max_ratio,
            roughness_index: o.roughness_index,
            changes: 0,
        }
    }

    /// The row's outcome (the fields it keeps).
    pub fn outcome(&self) -> Outcome {
        Outcome {
            status: self.status,
            a_v_max: self.a_v_max,
            a_g_max: f64::NAN,
            gap_min_ratio: self.gap_min_ratio,
            gap_max_ratio: self.gap_max_ratio,
            v_rms_dev: f64::NAN,
            roughness_index: self.roughness_index,
        }
    }

    /// Feasible: ok inside the gap band.
    pub fn feasible(&self) -> bool {
        self.outcome().is_feasible()
    }
}

/// The database's choices and index levels of one law.
#[derive(Debug, Clone, PartialEq)]
pub struct LawTable {
    /// The law.
    pub law: ControlLaw,
    /// `choice[speed][level]`: the index of the chosen setting in the box.
    pub choice: Vec<Vec<usize>>,
    /// `index[speed][level]`: the mean roughness index of the level's uniform lines (m/s^2).
    pub index: Vec<Vec<f64>>,
}

impl LawTable {
    /// From the database rows (every setting of `settings` on every uniform case).
    pub fn new(law: ControlLaw, settings: &[Setting], rows: &[ScheduleRow]) -> LawTable {
        let mut choice = vec![vec![0; AV_SCALE_LEVELS.len()]; SPEEDS.len()];
        let mut index = vec![vec![0.0; AV_SCALE_LEVELS.len()]; SPEEDS.len()];
        for (i, &v) in SPEEDS.iter().enumerate() {
            for (j, &level) in AV_SCALE_LEVELS.iter().enumerate() {
                let at = |s: &Setting| {
                    let label = s.label();
                    rows.iter()
                        .filter(move |r| {
                            r.part == "database"
                                && r.speed_kmh == v
                                && r.level == level
                                && r.setting == label
                        })
                        .collect::<Vec<_>>()
                };
                let mut best: Option<(bool, f64, usize)> = None;
                let (mut sum, mut n) = (0.0, 0);
                for (k, s) in settings.iter().enumerate().filter(|(_, s)| s.law == law) {
                    let r = at(s);
                    if r.is_empty() {
                        continue;
                    }
                    sum += r.iter().map(|r| r.roughness_index).sum::<f64>();
                    n += r.len();
                    let robust = r
                        .iter()
                        .all(|r| r.feasible() && r.outcome().excursion() <= ROBUST_EXCURSION);
                    // Robust first by the least mean a_v,max, else the least worst excursion.
                    let score = if robust {
                        r.iter().map(|r| r.a_v_max).sum::<f64>() / r.len() as f64
                    } else {
                        r.iter()
                            .map(|r| r.outcome().excursion())
                            .fold(0.0, f64::max)
                    };
                    let better = best.is_none_or(|(b_robust, b_score, _)| {
                        (robust && !b_robust) || (robust == b_robust && score < b_score)
                    });
                    if better {
                        best = Some((robust, score, k));
                    }
                }
                choice[i][j] = best.map_or(0, |b| b.2);
                index[i][j] = sum / n.max(1) as f64;
            }
        }
        LawTable { law, choice, index }
    }

    /// The level (an index into [`AV_SCALE_LEVELS`]) a roughness index reads at speed `i`:
    /// the nearest level's mean index, nearest on a log scale (the thresholds are the geometric
    /// midpoints of consecutive levels' indices).
    pub fn level_of(&self, i: usize, roughness_index: f64) -> usize {
        let idx = &self.index[i];
        let mut level = 0;
        for j in 1..idx.len() {
            if roughness_index > (idx[j - 1] * idx[j]).sqrt() {
                level = j;
            }
        }
        level
    }
}

/// The level index of the roughest of `levels` (factors per span) from span `from` to `to`
/// (inclusive, clipped to the line).
fn roughest(levels: &[f64], from: usize, to: usize) -> usize {
    let worst = levels[from.min(levels.len() - 1)..=to.min(levels.len() - 1)]
        .iter()
        .copied()
        .fold(0.0, f64::max);
    AV_SCALE_LEVELS
        .iter()
        .position(|&l| l >= worst)
        .unwrap_or(AV_SCALE_LEVELS.len() - 1)
}

/// One scheduled passage of `law`'s table at speed `i` on the line of `seed`: the outcome and
/// the number of gain changes.
pub fn run_schedule(
    base: &Params,
    settings: &[Setting],
    table: &LawTable,
    action: &GainAction,
    sensing: Sensing,
    (i, seed): (usize, u64),
) -> Result<(Params, Outcome, usize), ConfigError> {
    let top = AV_SCALE_LEVELS.len() - 1;
    let first = &settings[table.choice[i][top]];
    let p = line_params(base, first, SPEEDS[i], seed, None)?;
    let levels = span_quality(&p.guideway, &p.irregularity);
    let (l, n) = (p.guideway.length, p.guideway.spans);
    let train = (p.train.count - 1) as f64 * p.train.spacing;
    let mut sim = Simulation::from_params(&p)?;
    let (mut next, mut changes) = (0usize, 0usize);
    while !sim.is_done() {
        let x = sim.lead_position();
        if next < n && x >= next as f64 * l {
            while next < n && x >= next as f64 * l {
                next += 1;
            }
            let level = match sensing {
                // A full window of the line first: before it the index has not read the line,
                // and the passage keeps its start (the roughest level's setting).
                Sensing::Window => (x >= p.control.roughness_window)
                    .then(|| table.level_of(i, sim.roughness_index())),
                Sensing::Oracle => {
                    let tail = ((x - train).max(0.0) / l) as usize;
                    Some(roughest(&levels, tail, next))
                }
            };
            if let Some(level) = level {
                let s = &settings[table.choice[i][level]];
                if let Some(c) = action.controller(&sim.controller(), &s.values) {
                    if c != sim.controller() {
                        sim.set_controller(c)?;
                        changes += 1;
                    }
                }
            }
        }
        sim.advance(1);
    }
    let s = sim.summary();
    let o = Outcome::of(&s, p.vehicle.h0);
    Ok((p, o, changes))
}

/// The schedule rows of `part` on `seeds`: both sensings of every law.
fn schedule_rows(
    base: &Params,
    settings: &[Setting],
    tables: &[LawTable],
    part: &str,
    seeds: &[u64],
) -> Result<Vec<ScheduleRow>, ConfigError> {
    let mut jobs = Vec::new();
    for (t, table) in tables.iter().enumerate() {
        for sensing in [Sensing::Window, Sensing::Oracle] {
            for &seed in seeds {
                for i in 0..SPEEDS.len() {
                    jobs.push((t, table.law, sensing, seed, i));
                }
            }
        }
    }
    let actions: Vec<GainAction> = tables
        .iter()
        .map(|t| -> Result<GainAction, ConfigError> {
            let setting = settings.iter().find(|s| s.law == t.law).ok_or_else(|| {
                ConfigError::new("gain box", t.law.name(), "a setting of every law")
            })?;
            Ok(GainAction::new(&apply_settings(
                base,
                &setting.settings()?,
            )?))
        })
        .collect::<Result<_, _>>()?;
    let bar = progress(jobs.len(), &format!("line: schedules ({part})"));
    let rows = jobs
        .par_iter()
        .map(|&(t, law, sensing, seed, i)| {
            let (p, o, changes) =
                run_schedule(base, settings, &tables[t], &actions[t], sensing, (i, seed))?;
            bar.inc(1);
            let method = format!("{} {}", sensing.name(), law.name());
            let mut row = ScheduleRow::of(part, &method, law.name().into(), &p, &o);
            row.changes = changes;
            Ok(row)
        })
        .collect::<Result<Vec<_>, ConfigError>>();
    bar.finish_and_clear();
    rows
}

/// Every setting of the box on the lines of `seeds` (uniform at every level when `uniform`).
fn constant_rows(
    base: &Params,
    settings: &[Setting],
    part: &str,
    seeds: &[u64],
    uniform: bool,
) -> Result<Vec<ScheduleRow>, ConfigError> {
    let mut cases = Vec::new();
    for &seed in seeds {
        let levels: Vec<Option<f64>> = if uniform {
            AV_SCALE_LEVELS.iter().map(|&l| Some(l)).collect()
        } else {
            vec![None]
        };
        for level in levels {
            for v in SPEEDS {
                cases.push((v, seed, level));
            }
        }
    }
    run_rows(
        settings,
        &cases,
        |s, &(v, seed, level)| line_params(base, s, v, seed, level),
        &format!("line: constants ({part})"),
        |s, _, p, summary| {
            ScheduleRow::of(
                part,
                "constant",
                s.label(),
                p,
                &Outcome::of(&summary, p.vehicle.h0),
            )
        },
    )
}

/// Everything the schedule part measured.
#[derive(Debug, Clone)]
pub struct Schedules {
    /// Every row: database, tuning, hold-out and confirmation, constants and schedules.
    pub rows: Vec<ScheduleRow>,
    /// The database's tables, one per law.
    pub tables: Vec<LawTable>,
    /// The best constant's label (chosen on the tuning lines).
    pub best_constant: String,
    /// The law of the per-span schedule (chosen on the tuning lines).
    pub law: ControlLaw,
}

/// Run the schedule part on `base`.
pub fn run(base: &Params) -> Result<Schedules, ConfigError> {
    let settings = gain_box();
    let mut rows = constant_rows(base, &settings, "database", &DATABASE_SEEDS, true)?;
    let tables: Vec<LawTable> = LAWS
        .iter()
        .map(|&law| LawTable::new(law, &settings, &rows))
        .collect();
    rows.extend(constant_rows(
        base,
        &settings,
        "tuning",
        &TUNING_SEEDS,
        false,
    )?);
    let tuning: Vec<&ScheduleRow> = rows.iter().filter(|r| r.part == "tuning").collect();
    let choice = choose_constant(settings.iter().enumerate().map(|(k, s)| {
        let label = s.label();
        (
            k,
            tuning
                .iter()
                .filter(|r| r.setting == label)
                .map(|r| (r.feasible(), r.a_v_max))
                .collect::<Vec<_>>(),
        )
    }))
    .ok_or_else(|| ConfigError::new("gain box", "empty", "at least one setting"))?;
    let best_constant = settings[choice.index].label();
    rows.extend(schedule_rows(
        base,
        &settings,
        &tables,
        "tuning",
        &TUNING_SEEDS,
    )?);
    // The per-span schedule's law: the window schedule with the fewest infeasible tuning
    // passages, then the least mean a_v,max.
    let law = LAWS
        .iter()
        .map(|&law| {
            let method = format!("{} {}", Sensing::Window.name(), law.name());
            let r: Vec<&ScheduleRow> = rows
                .iter()
                .filter(|r| r.part == "tuning" && r.method == method)
                .collect();
            let bad = r.iter().filter(|r| !r.feasible()).count();
            let mean = r.iter().map(|r| r.a_v_max).sum::<f64>() / r.len().max(1) as f64;
            (bad, mean, law)
        })
        .min_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)))
        .map_or(ControlLaw::Ems, |c| c.2);
    for (part, seeds) in [
        ("holdout", &HOLDOUT_SEEDS),
        ("confirmation", &CONFIRMATION_SEEDS),
    ] {
        rows.extend(constant_rows(base, &settings, part, seeds, false)?);
        rows.extend(schedule_rows(base, &settings, &tables, part, seeds)?);
    }
    Ok(Schedules {
        rows,
        tables,
        best_constant,
        law,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An index maps to the nearest level on a log scale, and the roughest level under the
    /// train is found.
    #[test]
    fn levels_from_the_index_and_from_the_line() {
        let t = LawTable {
            law: ControlLaw::Ems,
            choice: vec![vec![0; 6]; SPEEDS.len()],
            index: vec![vec![1.0, 2.0, 4.0, 8.0, 16.0, 32.0]; SPEEDS.len()],
        };
        assert_eq!(t.level_of(0, 0.5), 0);
        assert_eq!(t.level_of(0, 1.4), 0);
        assert_eq!(t.level_of(0, 1.5), 1);
        assert_eq!(t.level_of(0, 5.0), 2);
        assert_eq!(t.level_of(0, 100.0), 5);
        let levels = [0.0, 0.3, 0.01, 1.0, 0.03];
        assert_eq!(roughest(&levels, 0, 0), 0);
        assert_eq!(roughest(&levels, 0, 2), 4);
        assert_eq!(roughest(&levels, 2, 9), 5);
        assert_eq!(roughest(&levels, 4, 4), 2);
    }

    /// A scheduled passage on a short line: it changes gains when the sensed level changes,
    /// ends ok, and with a table that chooses one setting everywhere it is that constant
    /// passage bit for bit (a schedule that never changes the gains changes nothing).
    #[test]
    fn a_schedule_that_never_changes_is_the_constant() {
        let mut base = Params::resonance();
        base.train.count = 2;
        let settings = gain_box();
        let k = settings
            .iter()
            .position(|s| s.law == ControlLaw::Ems)
            .unwrap();
        let table = LawTable {
            law: ControlLaw::Ems,
            choice: vec![vec![k; 6]; SPEEDS.len()],
            index: vec![vec![1e-3, 1e-2, 0.03, 0.1, 0.3, 1.0]; SPEEDS.len()],
        };
        let action =
            GainAction::new(&apply_settings(&base, &settings[k].settings().unwrap()).unwrap());
        let (p, o, changes) =
            run_schedule(&base, &settings, &table, &action, Sensing::Window, (5, 7)).unwrap();
        assert_eq!(changes, 0);
        let constant = Simulation::from_params(&p).unwrap().run_to_end();
        assert_eq!(o.a_v_max.to_bits(), constant.a_v_max.to_bits());
        // A table that alternates between two settings by level changes the gains.
        let other = settings
            .iter()
            .rposition(|s| s.law == ControlLaw::Ems)
            .unwrap();
        let mut switching = table.clone();
        for row in &mut switching.choice {
            for (j, c) in row.iter_mut().enumerate() {
                *c = if j % 2 == 0 { k } else { other };
            }
        }
        let (_, o, changes) = run_schedule(
            &base,
            &settings,
            &switching,
            &action,
            Sensing::Oracle,
            (5, 7),
        )
        .unwrap();
        assert!(changes > 0);
        assert_eq!(o.status, Status::Ok);
    }
}
