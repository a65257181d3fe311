//! `trainer bound`: the clairvoyant bound of a passage (`docs/model.md` 5.11): per vehicle the
//! least peak car-body acceleration any coil voltage could reach knowing the whole rail in
//! advance, within the gap band and the amplifier limit ([`maglev_env::bound`]).

use super::{CliError, ConfigArgs};
use clap::Args;
use maglev_env::bound::{self, Bound, BoundError, BoundOptions, BoundStart};
use serde::Serialize;

/// Arguments of `trainer bound`. Exit codes: 0 when every program was solved (an infeasible
/// program, no control keeping the gap band, is a result: printed as such), 2 for bad input,
/// 3 when the passage that supplies the rail did not finish `ok`, 1 when the solver failed.
#[derive(Debug, Args)]
pub struct BoundArgs {
    /// Preset, config file and overrides (the passage whose rail is bounded; its law supplies
    /// the span's deflection).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Print one JSON object on stdout (and nothing else).
    #[arg(long)]
    pub json: bool,
    /// Also solve the RMS program (a QP: least sum of a2^2), about doubling the time.
    #[arg(long)]
    pub rms: bool,
    /// Bound only this vehicle (1-based, repeatable); all by default.
    #[arg(long = "vehicle", value_name = "K")]
    pub vehicles: Vec<usize>,
    /// Control period in solver steps (1: the exact discretisation of the stepper; larger is
    /// faster and only approximate).
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// Leave the amplifier limit out (the relaxed program, of which every simulated run on
    /// the same rail is a feasible point).
    #[arg(long)]
    pub no_amplifier: bool,
    /// Half-width of the gap band as a fraction of h0: |h - h0| <= B h0 (0.7: the band
    /// (0.3, 1.7) h0 of every table; 0.3, 0.2, 0.1 are the narrower bands of the rough study).
    #[arg(long = "gap-band", value_name = "B", default_value_t = maglev_env::GAP_BAND.half_width())]
    pub gap_band: f64,
    /// Start from the passage's own state at t = 0 instead of a free one (the free start
    /// bounds every run whatever its run-in; `docs/model.md` 5.11).
    #[arg(long)]
    pub passage_start: bool,
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
pub struct BoundReport<'a> {
    /// The bound (per vehicle, the train's maximum, sizes and times).
    #[serde(flatten)]
    pub bound: &'a Bound,
    /// Speed (km/h).
    pub speed_kmh: f64,
    /// The law of the passage that supplied the rail.
    pub law: &'static str,
    /// That passage's a_v,max (m/s^2).
    pub a_v_max_passage: f64,
    /// Whether the amplifier limit was imposed.
    pub amplifier: bool,
    /// V_max (V).
    pub v_max: f64,
    /// The gap band's half-width (fraction of h0).
    pub gap_band: f64,
    /// The start: `free` or `passage`.
    pub start: BoundStart,
}

/// Entry point of `trainer bound`.
pub fn run(args: &BoundArgs) -> Result<(), CliError> {
    let params = args.config.load()?;
    let vehicles = if args.vehicles.is_empty() {
        None
    } else {
        let n = params.train.count;
        if let Some(bad) = args.vehicles.iter().find(|&&k| k == 0 || k > n) {
            return Err(CliError::Input(format!(
                "invalid argument: --vehicle {bad}: vehicles are numbered 1..={n}"
            )));
        }
        Some(args.vehicles.iter().map(|k| k - 1).collect())
    };
    let opt = BoundOptions {
        band: args.gap_band,
        start: if args.passage_start {
            BoundStart::Passage
        } else {
            BoundStart::Free
        },
        amplifier: !args.no_amplifier,
        stride: args.stride,
        rms: args.rms,
        vehicles,
    };
    let b = bound::bound(&params, &opt).map_err(|e| match e {
        BoundError::Config(c) => CliError::Input(c.to_string()),
        e @ BoundError::Passage { .. } => CliError::RunFailed(e.to_string()),
        e @ BoundError::Solver { .. } => CliError::Runtime(e.to_string()),
    })?;
    let report = BoundReport {
        bound: &b,
        speed_kmh: params.train.speed_kmh,
        law: params.control.law.name(),
        a_v_max_passage: b
            .vehicles
            .iter()
            .map(|v| v.a_v_max_passage)
            .fold(0.0, f64::max),
        amplifier: opt.amplifier,
        v_max: params.control.v_max,
        gap_band: opt.band,
        start: opt.start,
    };
    if args.json {
        let text = serde_json::to_string(&report).map_err(|e| CliError::Runtime(e.to_string()))?;
        println!("{text}");
    } else {
        print!("{}", markdown(&report));
    }
    Ok(())
}

fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "infeasible".into(), |v| format!("{v:.digits$}"))
}

/// The bound as a Markdown table.
pub fn markdown(r: &BoundReport) -> String {
    let b = r.bound;
    let mut out = format!(
        "Clairvoyant bound at {} km/h: rail from the `{}` passage ({} samples, control period {} ms), gap band ({}, {}) h0, start {}, amplifier {}\n\n",
        r.speed_kmh,
        r.law,
        b.samples,
        b.period_s * 1e3,
        1.0 - r.gap_band,
        1.0 + r.gap_band,
        match r.start {
            BoundStart::Free => "free",
            BoundStart::Passage => "the passage's",
        },
        if r.amplifier {
            format!("|V| <= {} V", r.v_max)
        } else {
            "unlimited".into()
        }
    );
    out.push_str("| vehicle | bound a_v,max (m/s^2) | passage a_v,max (m/s^2) | RMS bound (m/s^2) | largest \\|V\\| (V) | amplifier at its limit | solve (s) |\n|---|---|---|---|---|---|---|\n");
    for v in &b.vehicles {
        let solve: f64 = [&v.peak, &v.rms]
            .into_iter()
            .flatten()
            .map(|o| o.solve_seconds)
            .sum();
        out.push_str(&format!(
            "| {} | {} | {:.4} | {} | {} | {} | {:.2} |\n",
            v.vehicle,
            fmt_opt(v.a_v_max_bound, 4),
            v.a_v_max_passage,
            v.a_v_rms_bound
                .map_or_else(|| "-".into(), |x| format!("{x:.4}")),
            v.peak
                .as_ref()
                .filter(|o| o.v_max_used.is_finite())
                .map_or_else(|| "-".into(), |o| format!("{:.1}", o.v_max_used)),
            if v.amplifier_active { "yes" } else { "no" },
            solve
        ));
    }
    out.push_str(&format!(
        "\na_v_max_bound = {} m/s^2 (the train's largest; the passage reached {:.4})\n",
        fmt_opt(b.a_v_max_bound, 4),
        r.a_v_max_passage
    ));
    if let Some(rms) = b.a_v_rms_bound {
        out.push_str(&format!("a_v_rms_bound = {rms:.4} m/s^2\n"));
    }
    out.push_str(&format!(
        "passage {:.2} s, solves {:.2} s wall ({:.2} s summed over the programs)\n",
        b.passage_seconds, b.solve_seconds, b.solve_seconds_sum
    ));
    out
}
