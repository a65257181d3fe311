//! The gap-guard study's pipeline (`trainer guard`, `docs/model.md` 5.16): every setting of the
//! gain box on every case without and with the guard, the best constants chosen on the tuning
//! seeds, the rough study's choices with the guard, the goals, the section and the figure, all
//! in the output folder (`results/guard/`, [`super::files`]).

use super::files::{GOALS_FILE, ROUGH_FILE, ROWS_FILE, SECTION_FILE};
use super::report::{goals, section, Chosen};
use super::{GuardCase, GuardRow, Role, ROUGH_FAMILIES};
use crate::results::{read_csv, write_csv, write_json};
use crate::studies::graded::gain_box;
use crate::studies::rough::RoughRow;
use crate::study::{self, run_rows, StudyError};
use maglev_env::outcome::choose_constant;
use maglev_env::Params;
use std::path::PathBuf;
use std::time::Instant;

/// What the study runs on: the base configuration, the rough study's hold-out rows and the
/// output folder.
#[derive(Debug, Clone)]
pub struct Study {
    /// The base configuration (the cases set the PSD guideway, its level, the seed, the speed).
    pub base: Params,
    /// The rough study's hold-out rows (`results/rough/rough.csv`), whose chosen settings are
    /// run with the guard; `None` leaves that table out.
    pub rough: Option<PathBuf>,
    /// The output folder (`results/guard`).
    pub out: PathBuf,
}

/// One setting of the study: its label and overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct Labelled {
    /// The label (`box-<index>` or the rough family).
    pub label: String,
    /// The overrides.
    pub settings: String,
}

/// Run the study, write its files and return its section.
pub fn run(args: &Study) -> Result<study::Section, StudyError> {
    let base = &args.base;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| StudyError::Runtime(format!("cannot create {}: {e}", args.out.display())))?;
    let settings: Vec<Labelled> = gain_box()
        .iter()
        .enumerate()
        .map(|(i, s)| {
            Ok(Labelled {
                label: format!("box-{i}"),
                settings: s.settings()?,
            })
        })
        .collect::<Result<_, maglev_env::ConfigError>>()?;
    let cases = GuardCase::all();
    // A base the guard cannot run on (a vehicle without a gap) is refused here, before any
    // passage, by the configuration's own check of `control.guard`.
    cases[0].params(base, "", true)?;
    let started = Instant::now();
    let mut rows = Vec::with_capacity(2 * settings.len() * cases.len());
    for guard in [false, true] {
        let what = if guard {
            "guard: with"
        } else {
            "guard: without"
        };
        rows.extend(passages(base, &settings, &cases, guard, what)?);
    }
    write_csv(&args.out.join(ROWS_FILE), &rows)?;
    let chosen = [false, true].map(|guard| best_constant(&rows, &settings, guard));
    let rough = match &args.rough {
        Some(path) if path.is_file() => {
            let held: Vec<RoughRow> = read_csv(path)?;
            let mut out = Vec::new();
            for family in ROUGH_FAMILIES {
                let family_rows: Vec<&RoughRow> =
                    held.iter().filter(|r| r.family == family).collect();
                let Some(first) = family_rows.first() else {
                    continue;
                };
                let setting = Labelled {
                    label: family.to_string(),
                    settings: first.settings.clone(),
                };
                // Its hold-out cases, and the same speeds on the confirmation seeds (never
                // chosen on by the rough study or the guard).
                let mut cases: Vec<GuardCase> = family_rows
                    .iter()
                    .map(|r| GuardCase {
                        speed_kmh: r.speed_kmh,
                        av_scale: 1.0,
                        seed: r.seed,
                        role: Role::Holdout,
                    })
                    .collect();
                let mut speeds: Vec<f64> = cases.iter().map(|c| c.speed_kmh).collect();
                speeds.sort_by(f64::total_cmp);
                speeds.dedup();
                for &seed in Role::Confirmation.seeds() {
                    cases.extend(speeds.iter().map(|&speed_kmh| GuardCase {
                        speed_kmh,
                        av_scale: 1.0,
                        seed,
                        role: Role::Confirmation,
                    }));
                }
                for guard in [false, true] {
                    let what = format!("guard: rough {family}");
                    out.extend(passages(
                        base,
                        std::slice::from_ref(&setting),
                        &cases,
                        guard,
                        &what,
                    )?);
                }
            }
            write_csv(&args.out.join(ROUGH_FILE), &out)?;
            out
        }
        _ => Vec::new(),
    };
    let goals = goals(&rows, &chosen);
    write_json(&args.out.join(GOALS_FILE), &goals)?;
    let section = section(&rows, &rough, &settings, &chosen, &goals);
    section.write(&args.out, SECTION_FILE)?;
    eprintln!(
        "guard: {} passages of the box and {} of the rough choices, {:.0} s; written to {}",
        rows.len(),
        rough.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(section)
}

/// Every setting on every case, the guard on when `guard`: rows in the order (setting, case).
fn passages(
    base: &Params,
    settings: &[Labelled],
    cases: &[GuardCase],
    guard: bool,
    what: &str,
) -> Result<Vec<GuardRow>, StudyError> {
    let h0 = base.vehicle.h0;
    Ok(run_rows(
        settings,
        cases,
        |s, c| c.params(base, &s.settings, guard),
        what,
        |s, c, _, summary| GuardRow::of(&s.label, &s.settings, c, guard, &summary, h0),
    )?)
}

/// The best constant of the box with the guard on or off (`guard`), chosen feasibility first
/// on the tuning cases of every level.
fn best_constant(rows: &[GuardRow], settings: &[Labelled], guard: bool) -> Option<Chosen> {
    let choice = choose_constant(settings.iter().enumerate().map(|(i, s)| {
        let outcomes = rows
            .iter()
            .filter(move |r| r.guard == guard && r.role == Role::Tuning && r.setting == s.label)
            .map(|r| (r.feasible(), r.a_v_max));
        (i, outcomes)
    }))?;
    Some(Chosen {
        guard,
        label: settings[choice.index].label.clone(),
        settings: settings[choice.index].settings.clone(),
        choice,
    })
}
