//! `trainer stability`: eigenvalues of the linearised vehicle (rigid, smooth guideway).

use super::{CliError, ConfigArgs};
use clap::Args;
use maglev_env::{stability, Controller};

/// Arguments of `trainer stability`.
#[derive(Debug, Args)]
pub struct StabilityArgs {
    /// Preset, config file and overrides (use `--set control.law=paper` to see the instability).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Entry point of `trainer stability`.
pub fn run(args: &StabilityArgs) -> Result<(), CliError> {
    let params = args.config.load()?;
    let report = stability(&params, &Controller::new(&params));
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(|e| CliError::Runtime(e.to_string()))?
        );
        return Ok(());
    }
    println!(
        "law {}, Kp = {:.4}, Ki = {:.4}, kg = {:.1} V/m, kd = {:.1} V s/m: {}",
        report.law.name(),
        report.kp,
        report.ki,
        report.kg,
        report.kd,
        if report.stable { "STABLE" } else { "UNSTABLE" }
    );
    println!("\n| # | Re (1/s) | Im (rad/s) | note |\n|---|---|---|---|");
    for (i, z) in report.eigenvalues.iter().enumerate() {
        let note = if z.re.hypot(z.im) <= maglev_env::control::ZERO_ROOT {
            "structural zero root (no gap stiffness in flux-only PI)"
        } else if z.re > 0.0 {
            if z.im.abs() < 1e-9 {
                "real positive root: divergence"
            } else {
                "growing oscillation"
            }
        } else {
            ""
        };
        println!("| {} | {:.4} | {:.4} | {} |", i + 1, z.re, z.im, note);
    }
    println!(
        "\nmax real part (zero root excluded): {:.4} 1/s",
        report.max_real_part
    );
    Ok(())
}
