//! The rough-track study's pipeline (`trainer rough`, `docs/model.md` 5.13): the families
//! searched on tuning seeds, the chosen settings on hold-out seeds, the clairvoyant bound of
//! every hold-out case, the tables, the goals, the section and the figure, all in the output
//! folder (`results/rough/`, [`super::files`]).

use super::files::{BOUND_FILE, GOALS_FILE, HOLDOUT_FILE, SECTION_FILE, TUNING_FILE};
use super::report::{goals, section};
use super::{
    choose, settings, BoundRow, Choice, RoughCase, RoughRow, RoughSetting, BOUND_BANDS, FAMILIES,
};
use crate::results::{read_csv_optional, write_csv, write_json};
use crate::study::{self, progress, run_rows as run_study_rows, StudyError};
use maglev_env::benchmark::PSD_SEEDS;
use maglev_env::bound::{self, BoundOptions};
use maglev_env::{Params, Simulation};
use std::path::PathBuf;
use std::time::Instant;

/// What the study runs on: the base configuration, the speeds, the seeds and the folder.
#[derive(Debug, Clone)]
pub struct Study {
    /// The base configuration (the cases set the PSD guideway, the seed and the speed).
    pub base: Params,
    /// Speeds (km/h).
    pub speeds: Vec<f64>,
    /// Tuning seeds (the settings are chosen on these).
    pub tuning_seeds: Vec<u64>,
    /// Hold-out seeds (never used for a choice).
    pub seeds: Vec<u64>,
    /// Compute the clairvoyant bound of every hold-out case (else a `rough_bound.csv` in the
    /// folder is reused).
    pub bound: bool,
    /// The output folder (`results/rough`).
    pub out: PathBuf,
}

/// Run the study, write its files and return its section.
pub fn run(args: &Study) -> Result<study::Section, StudyError> {
    let base = &args.base;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| StudyError::Runtime(format!("cannot create {}: {e}", args.out.display())))?;
    let all = settings()?;
    let speeds = &args.speeds;
    let tuning_cases = RoughCase::grid(speeds, &args.tuning_seeds);
    let holdout_cases = RoughCase::grid(speeds, &args.seeds);
    let started = Instant::now();
    let tuning = run_rows(base, &all, &tuning_cases, "rough: tuning")?;
    write_csv(&args.out.join(TUNING_FILE), &tuning)?;
    let choices: Vec<Choice> = FAMILIES.iter().filter_map(|f| choose(&tuning, f)).collect();
    let chosen: Vec<RoughSetting> = choices
        .iter()
        .map(|c| RoughSetting {
            family: c.family.clone(),
            index: c.index,
            settings: c.settings.clone(),
        })
        .collect();
    let holdout = run_rows(base, &chosen, &holdout_cases, "rough: hold-out")?;
    write_csv(&args.out.join(HOLDOUT_FILE), &holdout)?;
    let bound_path = args.out.join(BOUND_FILE);
    let bounds = if args.bound {
        let rows = bounds(base, &holdout_cases)?;
        write_csv(&bound_path, &rows)?;
        rows
    } else {
        read_csv_optional::<BoundRow>(&bound_path)?
            .unwrap_or_default()
            .into_iter()
            .filter(|b| {
                holdout_cases
                    .iter()
                    .any(|c| c.speed_kmh == b.speed_kmh && c.seed == b.seed)
            })
            .collect()
    };
    let timing = |family: &str| -> Result<(f64, f64), StudyError> {
        let Some(s) = chosen.iter().find(|s| s.family == family) else {
            return Ok((f64::NAN, f64::NAN));
        };
        step_cost(base, s)
    };
    let goals = goals(&holdout, &bounds, &holdout_cases, &timing)?;
    write_json(&args.out.join(GOALS_FILE), &goals)?;
    let section = section(&choices, &holdout, &bounds, speeds, &goals);
    section.write(&args.out, SECTION_FILE)?;
    eprintln!(
        "rough: {} tuning and {} hold-out passages, {} bounds, {:.0} s; written to {}",
        tuning.len(),
        holdout.len(),
        bounds.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(section)
}

/// Every setting on every case, in parallel: rows in the order (setting, case).
fn run_rows(
    base: &Params,
    settings: &[RoughSetting],
    cases: &[RoughCase],
    what: &str,
) -> Result<Vec<RoughRow>, StudyError> {
    let h0 = base.vehicle.h0;
    Ok(run_study_rows(
        settings,
        cases,
        |s, c| c.with_setting(base, s),
        what,
        |s, c, _, summary| RoughRow::of(s, c, &summary, h0),
    )?)
}

/// The clairvoyant bound of each case in each band of [`BOUND_BANDS`] (the rail from the base
/// law's passage, sensed once per case; the start free).
fn bounds(base: &Params, cases: &[RoughCase]) -> Result<Vec<BoundRow>, StudyError> {
    let bar = progress(cases.len() * BOUND_BANDS.len(), "rough: bounds");
    let mut out = Vec::with_capacity(cases.len() * BOUND_BANDS.len());
    for c in cases {
        let p = c.params(base);
        let failed = |e: bound::BoundError| {
            StudyError::Runtime(format!(
                "bound at {} km/h, seed {}: {e}",
                c.speed_kmh, c.seed
            ))
        };
        let rail = bound::sense_rail(&p).map_err(failed)?;
        for band in BOUND_BANDS {
            let opt = BoundOptions {
                band,
                ..BoundOptions::default()
            };
            let b = bound::bound_on_rail(&p, &rail, &opt).map_err(failed)?;
            let of = |v: &bound::VehicleBound| v.a_v_max_bound.unwrap_or(f64::NAN);
            out.push(BoundRow {
                speed_kmh: c.speed_kmh,
                seed: c.seed,
                band,
                a_v_max_bound: b.a_v_max_bound.unwrap_or(f64::NAN),
                a_v_max_bound_lead: b.vehicles.first().map_or(f64::NAN, of),
                a_v_max_bound_followers: b.vehicles.iter().skip(1).map(of).fold(0.0, f64::max),
                amplifier_active: b.vehicles.iter().any(|v| v.amplifier_active),
                solve_seconds: b.solve_seconds,
            });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    Ok(out)
}

/// The stepper's time per vehicle and step (us) under `setting` at 360 km/h on seed 1001's
/// track, the least of three passages on this thread; and with MPC the median of its solves
/// over them (us, NaN without).
fn step_cost(base: &Params, setting: &RoughSetting) -> Result<(f64, f64), StudyError> {
    let case = RoughCase {
        speed_kmh: 360.0,
        seed: PSD_SEEDS[0],
    };
    let p = case.with_setting(base, setting)?;
    let model = std::sync::Arc::new(maglev_env::Model::new(&p)?);
    let mut best = f64::INFINITY;
    let mut solves = Vec::new();
    for _ in 0..3 {
        let mut sim = Simulation::new(std::sync::Arc::clone(&model));
        let t = Instant::now();
        let s = sim.run_to_end();
        let per = t.elapsed().as_secs_f64() / (s.steps.max(1) * model.count) as f64;
        best = best.min(per * 1e6);
        solves.extend_from_slice(sim.mpc_solve_seconds());
    }
    solves.sort_by(f64::total_cmp);
    let median = solves.get(solves.len() / 2).map_or(f64::NAN, |s| s * 1e6);
    Ok((best, median))
}
