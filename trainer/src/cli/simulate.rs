//! `trainer simulate`: one passage, the Section 5 response maxima, optional histories.

use super::{CliError, ConfigArgs};
use clap::Args;
use maglev_env::{Params, Simulation, Summary};
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `trainer simulate`. Exit codes: 0 when the passage finished `ok`, 3 when it
/// ended `levitation_lost` or `not_converged` (the results are printed all the same), 2 for bad
/// input, 1 for a runtime failure.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Preset, config file and overrides.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Print one JSON object on stdout (and nothing else).
    #[arg(long)]
    pub json: bool,
    /// Write the time histories (t, u_mid, a_mid, gap_k, a_v_k, flux_error_k) as CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub history: Option<PathBuf>,
}

/// What `--json` prints: the summary plus the inputs that identify the run.
#[derive(Debug, Serialize)]
pub struct SimulateReport<'a> {
    /// The response summary (flattened).
    #[serde(flatten)]
    pub summary: &'a Summary,
    /// Speed (km/h).
    pub speed_kmh: f64,
    /// Control law.
    pub law: &'static str,
    /// Vehicle model.
    pub model: &'static str,
    /// Kp in force (V m/A).
    pub kp: f64,
    /// Ki in force (V m/A/s).
    pub ki: f64,
}

/// Run the passage of `params` to its end (or first failure), optionally recording histories;
/// the summary is left to the caller ([`Simulation::summary`], which computes the ride comfort
/// from the history, so it is taken once).
pub fn run_passage(params: &Params, history: bool) -> Result<Simulation, CliError> {
    let mut sim = Simulation::from_params(params)?;
    if history {
        sim.record_history();
    }
    sim.advance(usize::MAX);
    Ok(sim)
}

/// Entry point of `trainer simulate`.
pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let params = args.config.load()?;
    // The history feeds the ride-comfort indices (Sperling Wz, ISO 2631-1 a_w).
    let sim = run_passage(&params, true)?;
    let summary = sim.summary();
    if let (Some(path), Some(h)) = (&args.history, sim.history()) {
        crate::io::write_atomically(path, |w| h.write_csv(w))
            .map_err(|e| CliError::Runtime(format!("cannot write {}: {e}", path.display())))?;
        eprintln!(
            "history: {} rows x {} columns -> {}",
            h.rows(),
            h.width(),
            path.display()
        );
    }
    let report = SimulateReport {
        summary: &summary,
        speed_kmh: params.train.speed_kmh,
        law: params.control.law.name(),
        model: params.vehicle.model.name(),
        kp: params.kp(),
        ki: params.control.ki,
    };
    if args.json {
        let text = serde_json::to_string(&report).map_err(|e| CliError::Runtime(e.to_string()))?;
        println!("{text}");
    } else {
        print!("{}", markdown(&report));
    }
    match &summary.failure {
        Some(f) if summary.status != maglev_env::Status::Ok => Err(CliError::RunFailed(format!(
            "the passage ended {} at t = {:.3} s{}: {}",
            summary.status.as_str(),
            f.time,
            f.vehicle
                .map(|k| format!(" (vehicle {})", k + 1))
                .unwrap_or_default(),
            f.reason
        ))),
        _ => Ok(()),
    }
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.6}")).unwrap_or_else(|| "-".into())
}

/// The summary as a Markdown table.
pub fn markdown(r: &SimulateReport) -> String {
    let s = r.summary;
    let mut out = String::new();
    out.push_str(&format!(
        "{} vehicles at {} km/h, law {}, Kp = {:.4}, Ki = {:.4}\n\n",
        s.a_v_max_per_vehicle.len(),
        r.speed_kmh,
        r.law,
        r.kp,
        r.ki
    ));
    out.push_str("| quantity | value |\n|---|---|\n");
    out.push_str(&format!("| status | {} |\n", s.status.as_str()));
    if let Some(f) = &s.failure {
        let vehicle = f
            .vehicle
            .map(|k| format!(" (vehicle {})", k + 1))
            .unwrap_or_default();
        out.push_str(&format!(
            "| failure | t = {:.3} s{vehicle}: {} |\n",
            f.time, f.reason
        ));
    }
    out.push_str(&format!("| a_v,max (m/s^2) | {:.6} |\n", s.a_v_max));
    out.push_str(&format!(
        "| a_v,max first / last vehicle (m/s^2) | {:.6} / {:.6} |\n",
        s.a_v_max_first, s.a_v_max_last
    ));
    out.push_str(&format!("| a_g,max (m/s^2) | {:.6} |\n", s.a_g_max));
    out.push_str(&format!("| u_mid,max (m) | {:.6} |\n", s.u_mid_max));
    // After a failure the maxima cover the accepted steps only; the failing step's gap is in
    // the failure row, so the label says which steps the row covers.
    let gap_label = if s.failure.is_some() {
        "gap min / max before the failing step (m)"
    } else {
        "gap min / max (m)"
    };
    out.push_str(&format!(
        "| {gap_label} | {} / {} |\n",
        fmt_opt(s.gap_min),
        fmt_opt(s.gap_max)
    ));
    out.push_str(&format!(
        "| t_end (s) | {:.4} |\n| steps | {} |\n",
        s.t_end, s.steps
    ));
    out.push_str(&format!(
        "| mean iterations per step | {:.3} |\n",
        s.mean_iterations
    ));
    out.push_str(&format!(
        "| largest coil voltage (V) | {} |\n| share of steps at the voltage limit | {:.4} |\n",
        fmt_opt(s.v_max_used),
        s.saturated_fraction
    ));
    if let Some(g) = s.guard_interventions {
        out.push_str(&format!(
            "| share of vehicle-steps under the gap guard | {g:.4} |\n"
        ));
    }
    out.push_str(&format!(
        "| magnet energy (J) | {} |\n| RMS coil-voltage deviation from R0 i0 (V) | {} |\n",
        fmt_opt(s.energy_j),
        fmt_opt(s.v_rms_dev)
    ));
    if let Some(r) = &s.run_in {
        out.push_str(&format!(
            "| run-in ({:.0} m): a_v,max (m/s^2), gap min / max (m) | {:.6}, {} / {} |\n",
            r.distance,
            r.a_v_max,
            fmt_opt(r.gap_min),
            fmt_opt(r.gap_max)
        ));
        if let Some(g) = r.guard_interventions {
            out.push_str(&format!(
                "| run-in share of vehicle-steps under the gap guard | {g:.4} |\n"
            ));
        }
    }
    if let Some(c) = &s.comfort {
        out.push_str(&format!(
            "| Sperling Wz worst / first / last | {:.3} / {:.3} / {:.3} |\n",
            c.sperling_wz, c.sperling_wz_first, c.sperling_wz_last
        ));
        out.push_str(&format!(
            "| ISO 2631-1 a_w worst / first / last (m/s^2) | {:.4} / {:.4} / {:.4} |\n",
            c.iso2631_awk_rms, c.iso2631_awk_rms_first, c.iso2631_awk_rms_last
        ));
    }
    out
}
