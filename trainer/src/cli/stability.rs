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
    let g = &report.outer;
    println!(
        "law {}, Kp = {:.4}, Ki = {:.4}: {}",
        report.law.name(),
        report.kp,
        report.ki,
        if report.stable { "STABLE" } else { "UNSTABLE" }
    );
    println!(
        "outer gains: kg = {:.1} V/m, kd = {:.1} V s/m, kv = {:.1} V s/m, ka = {:.2} V s^2/m, \
         kb = {:.1} V/m, kI = {:.1} V/(m s); levitation bandwidth {:.2} rad/s",
        g.kg, g.kd, g.kv, g.ka, g.kb, g.ki_gap, report.bandwidth
    );
    if report.law == maglev_env::ControlLaw::Lqr {
        println!(
            "lqr gains (docs/model.md 5.9): ks = {:.1} V/m on y2 - y1, kw = {:.1} V s/m on y2', \
             ke = {:.3} V m/A on e (Kp, Ki unused)",
            g.ks, g.kw, g.ke
        );
    }
    println!(
        "\n| # | Re (1/s) | Im (rad/s) | damping | f (Hz) | note |\n|---|---|---|---|---|---|"
    );
    for (i, z) in report.roots.iter().enumerate() {
        let note = if report.structural_zero_root
            && z.re.hypot(z.im) <= maglev_env::control::stability::ZERO_ROOT
        {
            "structural zero root (no gap stiffness in flux-only PI)"
        } else if z.re > 0.0 {
            if z.im.abs() < 1e-9 {
                "real positive root: divergence"
            } else {
                "growing oscillation"
            }
        } else if z.is_oscillatory()
            && z.frequency_hz > maglev_env::control::stability::LEVITATION_MODE_HZ
        {
            "levitation mode"
        } else if z.is_oscillatory() {
            "car-body mode"
        } else {
            ""
        };
        println!(
            "| {} | {:.4} | {:.4} | {:.3} | {:.3} | {} |",
            i + 1,
            z.re,
            z.im,
            z.damping,
            z.frequency_hz,
            note
        );
    }
    println!(
        "\nmax real part: {:.4} 1/s; min damping {:.3}; levitation modes {:.3}; car body {:.3} \
         (passive suspension {:.3})",
        report.max_real_part,
        report.min_damping,
        report.levitation_damping,
        report.body_damping,
        report.passive_body_damping
    );
    Ok(())
}
