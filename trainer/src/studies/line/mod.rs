//! The line study (`trainer line`, `docs/studies.md` 5, `docs/model.md` 2.1): the guideway as a
//! line of simply supported spans. Its first part is the settlement finding of Yau's follow-up
//! on lines of girders (J. Sound Vib. 324, 2009: with support settlement, a smaller air gap
//! amplifies the response at higher speeds), asked of this simulator's laws:
//!
//! - **Cases**: the `ems` law (the default) and `gap-feedback` (fixed gains in V/m, as a PI
//!   loop designed once is) x the nominal gap h0 = 8, 10, 12 mm x 100..600 km/h step 50 x the
//!   settlement draws of seeds 1-3 (`guideway.settlement_sd` 2 mm on the 9 piers of a 10-span
//!   line), on a smooth rail so that the settlement alone drives the train.
//! - **Rows**: each case settled and not (the same line without settlement), a_v,max and the
//!   gap extremes; the amplification is a_v,max settled over a_v,max unsettled. A passage that
//!   left the gap band is reported as such, never averaged.

pub mod files;
pub mod report;
pub mod run;
pub mod schedule;
pub mod schedule_report;

use maglev_env::outcome::Outcome;
use maglev_env::{ConfigError, ControlLaw, IrregularityKind, Params, Summary};
use serde::{Deserialize, Serialize};

/// The laws of the settlement part.
pub const LAWS: [ControlLaw; 2] = [ControlLaw::Ems, ControlLaw::GapFeedback];
/// The nominal gaps h0 (mm).
pub const GAPS_MM: [f64; 3] = [8.0, 10.0, 12.0];
/// The speeds (km/h).
pub const SPEEDS: [f64; 11] = [
    100.0, 150.0, 200.0, 250.0, 300.0, 350.0, 400.0, 450.0, 500.0, 550.0, 600.0,
];
/// The seeds of the settlement draws.
pub const SEEDS: [u64; 3] = [1, 2, 3];
/// The spans of the line.
pub const SPANS: usize = 10;
/// The standard deviation of the pier settlements (m).
pub const SETTLEMENT_SD: f64 = 2e-3;

/// One settlement case: a law, a gap, a speed and a seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SettlementCase {
    /// The control law.
    pub law: ControlLaw,
    /// Nominal gap h0 (mm).
    pub h0_mm: f64,
    /// Speed v (km/h).
    pub speed_kmh: f64,
    /// Seed of the settlement draw.
    pub seed: u64,
}

impl SettlementCase {
    /// Every case: laws x gaps x speeds x seeds.
    pub fn all() -> Vec<SettlementCase> {
        let mut out = Vec::new();
        for law in LAWS {
            for h0_mm in GAPS_MM {
                for speed_kmh in SPEEDS {
                    for seed in SEEDS {
                        out.push(SettlementCase {
                            law,
                            h0_mm,
                            speed_kmh,
                            seed,
                        });
                    }
                }
            }
        }
        out
    }

    /// `base` at this case on the smooth 10-span line, its piers settled when `settled`.
    pub fn params(&self, base: &Params, settled: bool) -> Result<Params, ConfigError> {
        let mut p = base.clone();
        p.control.law = self.law;
        p.vehicle.h0 = self.h0_mm * 1e-3;
        p.train.speed_kmh = self.speed_kmh;
        p.guideway.spans = SPANS;
        p.guideway.settlement = Vec::new();
        p.guideway.settlement_sd = if settled { SETTLEMENT_SD } else { 0.0 };
        p.irregularity.kind = IrregularityKind::None;
        p.irregularity.seed = self.seed;
        p.validate()?;
        Ok(p)
    }
}

/// One passage of the settlement part (a row of `settlement.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettlementRow {
    /// The law's name.
    pub law: String,
    /// Nominal gap h0 (mm).
    pub h0_mm: f64,
    /// Speed (km/h).
    pub speed_kmh: f64,
    /// Seed of the settlement draw.
    pub seed: u64,
    /// Whether the piers settled.
    pub settled: bool,
    /// How the run ended.
    pub status: maglev_env::Status,
    /// a_v,max of the train over the window (m/s^2).
    pub a_v_max: f64,
    /// a_g,max of the guideway (m/s^2).
    pub a_g_max: f64,
    /// Smallest gap over h0.
    pub gap_min_ratio: f64,
    /// Largest gap over h0.
    pub gap_max_ratio: f64,
}

impl SettlementRow {
    /// The row of `case` (settled or not) from its summary.
    pub fn of(case: &SettlementCase, settled: bool, s: &Summary) -> SettlementRow {
        let o = Outcome::of(s, case.h0_mm * 1e-3);
        SettlementRow {
            law: case.law.name().to_string(),
            h0_mm: case.h0_mm,
            speed_kmh: case.speed_kmh,
            seed: case.seed,
            settled,
            status: o.status,
            a_v_max: o.a_v_max,
            a_g_max: o.a_g_max,
            gap_min_ratio: o.gap_min_ratio,
            gap_max_ratio: o.gap_max_ratio,
        }
    }

    /// Whether the passage ended ok inside the gap band.
    pub fn feasible(&self) -> bool {
        maglev_env::outcome::is_feasible(self.status, self.gap_min_ratio, self.gap_max_ratio)
    }
}
