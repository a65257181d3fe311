//! The line study's pipeline (`trainer line`): every settlement case settled and not, then the
//! schedule part (`super::schedule`), the section and the figures, all in the output folder
//! (`results/line/`, [`super::files`]).

use super::files::{SCHEDULE_FIGURE, SCHEDULE_FILE, SECTION_FILE, SETTLEMENT_FILE};
use super::report::section;
use super::{SettlementCase, SettlementRow};
use crate::results::write_csv;
use crate::study::{self, run_rows, StudyError};
use maglev_env::Params;
use std::path::PathBuf;
use std::time::Instant;

/// What the study runs on: the base configuration and the output folder.
#[derive(Debug, Clone)]
pub struct Study {
    /// The base configuration (the cases set the law, the gap, the speed, the line and its
    /// settlement, and a smooth rail).
    pub base: Params,
    /// The output folder (`results/line`).
    pub out: PathBuf,
}

/// Run the study, write its files and return its section.
pub fn run(args: &Study) -> Result<study::Section, StudyError> {
    std::fs::create_dir_all(&args.out)
        .map_err(|e| StudyError::Runtime(format!("cannot create {}: {e}", args.out.display())))?;
    let cases = SettlementCase::all();
    let started = Instant::now();
    let rows: Vec<SettlementRow> = run_rows(
        &[false, true],
        &cases,
        |&settled, c| c.params(&args.base, settled),
        "line: settlement",
        |&settled, c, _, summary| SettlementRow::of(c, settled, &summary),
    )?;
    write_csv(&args.out.join(SETTLEMENT_FILE), &rows)?;
    let mut section = section(&rows);
    let settled = started.elapsed().as_secs_f64();
    let schedules = super::schedule::run(&args.base)?;
    write_csv(&args.out.join(SCHEDULE_FILE), &schedules.rows)?;
    let (md, goals, figure) = super::schedule_report::section(&schedules);
    section.markdown.push('\n');
    section.markdown.push_str(&md);
    section.goals.extend(goals);
    section.figures.push((SCHEDULE_FIGURE, figure));
    section.write(&args.out, SECTION_FILE)?;
    eprintln!(
        "line: {} settlement passages, {settled:.0} s; {} schedule-part passages, {:.0} s; \
         written to {}",
        rows.len(),
        schedules.rows.len(),
        started.elapsed().as_secs_f64() - settled,
        args.out.display()
    );
    Ok(section)
}
