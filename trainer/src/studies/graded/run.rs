//! The graded study's pipeline (`trainer graded`, `docs/model.md` 5.10): the graded database
//! and the hold-out table (reused when their configuration matches), the choosers, the
//! benchmark rows, the per-level table, the goals, the section and its figures, all in
//! `results/graded/` ([`super::files`]).

use super::bench::{self, BEST_CONSTANT, LEVEL_SCHEDULE};
use super::choice::{best_constant, excursion_limit, level_schedule, target, Table};
use super::database::{self, GradedCase, GradedRow};
use super::files::{
    ARTIFACTS_DIR, DATABASE_FILE, DIR, GOALS_FILE, GUARD_FILE, HOLDOUT_FILE, HOLDOUT_GUARD_FILE,
    LEVELS_FILE, MARGINS_FILE, RISK_FILE, RISK_PAIRS_FILE, ROWS_FILE, SECTION_FILE,
};
use super::models::{Chooser, ChooserKind, Query};
use super::report::{self, Report};
use super::risk;
use super::{gain_box, Setting};
use crate::defaults::TRAIN_SEED;
use crate::results::{self, meta_path};
use crate::study::{self, StudyError};
use maglev_env::Params;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The levels the honest protocol holds out of the models' training.
pub const HELD_OUT_LEVELS: [f64; 2] = [0.03, 0.3];

/// What the study runs on: the base configuration, the grid, the seeds and the folders.
#[derive(Debug, Clone)]
pub struct Study {
    /// The base configuration.
    pub base: Params,
    /// Speeds (km/h).
    pub speeds: Vec<f64>,
    /// Track-quality levels (factors on Av).
    pub levels: Vec<f64>,
    /// Irregularity seeds of the database (the models and the level schedule are chosen on
    /// these).
    pub database_seeds: Vec<u64>,
    /// Hold-out irregularity seeds of the benchmark (never in the database).
    pub seeds: Vec<u64>,
    /// Prescribed accelerations a_rst (m/s^2).
    pub a_rst: Vec<f64>,
    /// Learning cycles of every model (`None`: each model's own).
    pub epochs: Option<usize>,
    /// Rebuild the tables even when matching ones exist.
    pub force: bool,
    /// The results folder (the study writes `<results>/graded/`).
    pub results: PathBuf,
    /// The models folder (the choosers go to `<artifacts>/graded/`).
    pub artifacts: PathBuf,
}

/// What a graded table was built from, saved beside it; it is reused only when this matches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GradedMeta {
    /// The base configuration.
    pub params: Params,
    /// The cases.
    pub cases: Vec<GradedCase>,
    /// The gain box.
    pub gain_box: Vec<Setting>,
}

/// The table of `cases` x the box at `path`: reused when its meta matches, else run (then with
/// the seconds it took).
fn table(
    path: &Path,
    base: &Params,
    cases: &[GradedCase],
    gain_box: &[Setting],
    force: bool,
    what: &str,
) -> Result<(Table, Option<f64>), StudyError> {
    let mut seconds = None;
    let wanted = GradedMeta {
        params: base.clone(),
        cases: cases.to_vec(),
        gain_box: gain_box.to_vec(),
    };
    let meta = meta_path(path);
    let existing = results::read_json::<GradedMeta>(&meta).ok();
    let rows: Vec<GradedRow> = if !force && path.exists() && existing.as_ref() == Some(&wanted) {
        eprintln!("graded: reusing {}", path.display());
        results::read_csv(path)?
    } else {
        let start = Instant::now();
        let rows = database::run(base, cases, gain_box, what)?;
        seconds = Some(start.elapsed().as_secs_f64());
        results::write_csv(path, &rows)?;
        results::write_json(&meta, &wanted)?;
        eprintln!(
            "graded: {what}: {} passages in {:.1} s -> {}",
            rows.len(),
            start.elapsed().as_secs_f64(),
            path.display()
        );
        rows
    };
    if rows.len() != cases.len() * gain_box.len() {
        return Err(StudyError::Input(format!(
            "invalid input: {}: {} rows, expected {} cases x {} settings",
            path.display(),
            rows.len(),
            cases.len(),
            gain_box.len()
        )));
    }
    let t = Table::from_rows(&rows, gain_box.len(), base.nominal_voltage());
    Ok((t, seconds))
}

/// The four choosers trained on `db`, the surrogate with its conformal margin calibrated
/// leave-one-seed-out on `db` ([`risk::calibrate`]), and that calibration.
fn train_all(
    db: &Table,
    gain_box: &[Setting],
    a_rst: &[f64],
    epochs: Option<usize>,
) -> Result<(Vec<Chooser>, risk::Calibration), StudyError> {
    let runtime = |e: crate::studies::paper::nn::NnError| StudyError::Runtime(e.to_string());
    let calibration = risk::calibrate(db, gain_box, epochs, risk::RISK_ALPHA).map_err(runtime)?;
    let choosers = ChooserKind::ALL
        .iter()
        .map(|&k| {
            Chooser::train(k, db, gain_box, a_rst, epochs, TRAIN_SEED)
                .map(|c| c.with_margin(calibration.margin))
                .map_err(runtime)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((choosers, calibration))
}

/// The margin calibrated on the first 2, 3, ... database seeds (the last row: all of them, the
/// study's `surrogate` and `calibration`), each with the hold-out coverage of a surrogate
/// trained on those seeds: what each further seed buys.
fn margins(
    db: &Table,
    holdout: &Table,
    gain_box: &[Setting],
    epochs: Option<usize>,
    surrogate: &Chooser,
    calibration: &risk::Calibration,
) -> Result<Vec<report::MarginRow>, StudyError> {
    let runtime = |e: crate::studies::paper::nn::NnError| StudyError::Runtime(e.to_string());
    let seeds = &calibration.seeds;
    let mut out = Vec::new();
    for k in 2..seeds.len() {
        let part = db.subset(|c| seeds[..k].contains(&c.seed));
        let cal = risk::calibrate(&part, gain_box, epochs, risk::RISK_ALPHA).map_err(runtime)?;
        let model = Chooser::train(
            ChooserKind::Surrogate,
            &part,
            gain_box,
            &[],
            epochs,
            TRAIN_SEED,
        )
        .map_err(runtime)?
        .with_margin(cal.margin);
        out.push(report::MarginRow {
            holdout: risk::coverage(&model, holdout),
            passages: part.outcomes.len(),
            calibration: cal,
        });
    }
    out.push(report::MarginRow {
        calibration: calibration.clone(),
        holdout: risk::coverage(surrogate, holdout),
        passages: db.outcomes.len(),
    });
    Ok(out)
}

/// The paper's protocol: per chooser, the share of database (case, a_rst) whose choice is the
/// database's target, and the number of those choices that are infeasible there.
fn paper_protocol(
    db: &Table,
    choosers: &[Chooser],
    a_rst: &[f64],
) -> Vec<(String, f64, usize, usize)> {
    let groups = db.groups();
    choosers
        .iter()
        .map(|ch| {
            let (mut same, mut infeasible, mut n) = (0, 0, 0);
            for cases in groups.values() {
                for &a in a_rst {
                    let t = target(db, cases, a);
                    let queries: Vec<Query> = cases
                        .iter()
                        .map(|&c| Query {
                            speed_kmh: db.cases[c].speed_kmh,
                            features: db.features[c],
                            a_rst: a,
                        })
                        .collect();
                    for (&c, s) in cases.iter().zip(ch.choose(&queries)) {
                        n += 1;
                        same += usize::from(s == t);
                        infeasible += usize::from(!db.at(c, s).is_feasible());
                    }
                }
            }
            (
                ch.name().to_string(),
                same as f64 / n.max(1) as f64,
                infeasible,
                n,
            )
        })
        .collect()
}

/// Run the study and write its files.
pub fn run(args: &Study) -> Result<study::Section, StudyError> {
    let start = Instant::now();
    let base = &args.base;
    let speeds = &args.speeds;
    let gain_box = gain_box();
    let results_dir = &study::folder(&args.results, DIR);
    std::fs::create_dir_all(results_dir).map_err(|e| {
        StudyError::Runtime(format!("cannot create {}: {e}", results_dir.display()))
    })?;
    let db_cases = GradedCase::grid(speeds, &args.levels, &args.database_seeds);
    let hold_cases = GradedCase::grid(speeds, &args.levels, &args.seeds);
    eprintln!(
        "[graded 1/4] tables: {} database and {} hold-out cases x {} settings",
        db_cases.len(),
        hold_cases.len(),
        gain_box.len()
    );
    let (mut db, db_seconds) = table(
        &results_dir.join(DATABASE_FILE),
        base,
        &db_cases,
        &gain_box,
        args.force,
        "graded database",
    )?;
    let (mut holdout, _) = table(
        &results_dir.join(HOLDOUT_FILE),
        base,
        &hold_cases,
        &gain_box,
        args.force,
        "graded hold-out",
    )?;
    let (limit, limit_check) = excursion_limit(&db, &args.a_rst);
    (db.limit, holdout.limit) = (limit, limit);
    eprintln!("graded: excursion limit {limit} h0 (leave-one-seed-out failures per limit: {limit_check:?})");
    eprintln!("[graded 2/4] training the choosers, the surrogate's margin leave-one-seed-out");
    let (choosers, calibration) = train_all(&db, &gain_box, &args.a_rst, args.epochs)?;
    eprintln!(
        "graded: excursion margin q = {:.3} h0 (alpha {}, {} scores)",
        calibration.margin, calibration.alpha, calibration.scores
    );
    for ch in &choosers {
        let dir = args.artifacts.join(ARTIFACTS_DIR).join(ch.name());
        ch.save(&dir)
            .map_err(|e| StudyError::Runtime(e.to_string()))?;
    }
    eprintln!("[graded 3/4] benchmark and protocols");
    let choices = bench::choose(base, &holdout, &db, &gain_box, &choosers, &args.a_rst);
    let rows = bench::rows(base, &holdout, &gain_box, &choices, &args.a_rst);
    results::write_csv(&results_dir.join(ROWS_FILE), &rows)?;
    let level_rows = bench::by_level(&holdout, &choices, &args.a_rst, &args.levels);
    results::write_csv(&results_dir.join(LEVELS_FILE), &level_rows)?;
    let tight = args.a_rst.iter().copied().fold(f64::INFINITY, f64::min);
    let loose = args.a_rst.iter().copied().fold(0.0, f64::max);
    let goals = bench::goals(&level_rows, &args.levels, tight, loose);
    results::write_csv(&results_dir.join(GOALS_FILE), &goals)?;
    // Every method's choices with the gap guard under them (`docs/model.md` 5.16): the same
    // settings on the same hold-out cases with `control.guard = band`.
    let mut guarded_base = base.clone();
    guarded_base.control.guard = maglev_env::GuardMode::Band;
    let (holdout_guard, _) = table(
        &results_dir.join(HOLDOUT_GUARD_FILE),
        &guarded_base,
        &hold_cases,
        &gain_box,
        args.force,
        "graded hold-out with the guard",
    )?;
    let guard_rows = bench::with_guard(&holdout, &holdout_guard, &choices, &args.a_rst);
    results::write_csv(&results_dir.join(GUARD_FILE), &guard_rows)?;
    // Choices that know their risk: the margin per set of database seeds, each learned
    // chooser without and with the filter.
    let risk_rows = bench::with_risk_filter(&holdout, &choices, &args.a_rst);
    results::write_csv(&results_dir.join(RISK_FILE), &risk_rows)?;
    let surrogate = choosers
        .iter()
        .find(|c| c.kind() == ChooserKind::Surrogate)
        .ok_or_else(|| StudyError::Runtime("no surrogate among the choosers".into()))?;
    let margin_rows = margins(
        &db,
        &holdout,
        &gain_box,
        args.epochs,
        surrogate,
        &calibration,
    )?;
    results::write_json(&results_dir.join(MARGINS_FILE), &margin_rows)?;
    let restriction = risk::speed_restriction(surrogate, &holdout, &args.a_rst);
    let pair_rows = risk::pairs(surrogate, &holdout, &gain_box);
    results::write_csv(&results_dir.join(RISK_PAIRS_FILE), &pair_rows)?;
    // The honest protocol: without the held-out levels in training.
    let held: Vec<f64> = HELD_OUT_LEVELS
        .iter()
        .copied()
        .filter(|l| args.levels.contains(l))
        .collect();
    let honest_rows = if held.is_empty() {
        Vec::new()
    } else {
        let db_part = db.subset(|c| !held.contains(&c.av_scale));
        let hold_part = holdout.subset(|c| held.contains(&c.av_scale));
        let (part, _) = train_all(&db_part, &gain_box, &args.a_rst, args.epochs)?;
        let ch = bench::choose(base, &hold_part, &db_part, &gain_box, &part, &args.a_rst);
        bench::by_level(&hold_part, &ch, &args.a_rst, &held)
            .into_iter()
            .filter(|r| r.kind == bench::Kind::Learned)
            .collect()
    };
    let paper = paper_protocol(&db, &choosers, &args.a_rst);
    // The constants chosen.
    let mut constants = Vec::new();
    for &a in &args.a_rst {
        if let Some(s) = best_constant(&holdout, a) {
            constants.push((BEST_CONSTANT.to_string(), a, gain_box[s].label()));
        }
        for (level, s) in level_schedule(&db, a) {
            constants.push((
                format!("{LEVEL_SCHEDULE} x{}", f64::from_bits(level)),
                a,
                gain_box[s].label(),
            ));
        }
    }
    // The roughness index per level and speed over the hold-out seeds.
    let mut roughness: Vec<(f64, f64, f64, f64)> = Vec::new();
    for (c, f) in holdout.cases.iter().zip(&holdout.features) {
        match roughness
            .iter_mut()
            .find(|r| r.0 == c.av_scale && r.1 == c.speed_kmh)
        {
            Some(r) => {
                r.2 = r.2.min(f.roughness_index);
                r.3 = r.3.max(f.roughness_index);
            }
            None => roughness.push((
                c.av_scale,
                c.speed_kmh,
                f.roughness_index,
                f.roughness_index,
            )),
        }
    }
    let section = report::section(&Report {
        levels_rows: &level_rows,
        goals: &goals,
        levels: &args.levels,
        a_rst: &args.a_rst,
        gain_box: &gain_box,
        constants,
        roughness,
        honest: &honest_rows,
        held_out_levels: &held,
        paper,
        sizes: format!(
            "A robust setting keeps every gap excursion |h/h0 - 1| within {limit} h0 on every \
             seed, the loosest limit under which choosing on one database seed never left the \
             band on the other (leave-one-seed-out failures per limit: {limit_check:?}). \
             The database ran every setting on {} cases ({} speeds x {} levels x seeds {:?}); \
             the benchmark runs every setting on {} hold-out cases (seeds {:?}, never in the \
             database), so each method's row is the passage of the setting it chose.",
            db.cases.len(),
            speeds.len(),
            args.levels.len(),
            args.database_seeds,
            holdout.cases.len(),
            args.seeds
        ),
        holdout: &holdout,
        figure_a_rst: [tight, loose],
    });
    let mut section = section;
    section.markdown.push_str(&report::guard_table(&guard_rows));
    let per_seed = db_seconds.map(|t| t / args.database_seeds.len().max(1) as f64);
    section.markdown.push_str(&report::risk_table(
        &margin_rows,
        &risk_rows,
        &restriction,
        per_seed,
    ));
    section.write(results_dir, SECTION_FILE)?;
    eprintln!(
        "[graded 4/4] done in {:.1} s: {} rows -> {}",
        start.elapsed().as_secs_f64(),
        rows.len(),
        results_dir.join(SECTION_FILE).display()
    );
    Ok(section)
}
