//! The rough-track study (`trainer rough`, `docs/model.md` 5.13): on the paper's irregular
//! guideway (Eq. 26 as printed), how close the causal laws come to the clairvoyant bound
//! (`maglev_env::bound`), and what preview of the rail ahead buys.
//!
//! Three families of constant settings, each searched on tuning seeds and the setting chosen
//! there confirmed on hold-out seeds it never saw:
//! - `feedback`: the graded study's gain box (`ems` and `lqr` with the rail filter, 42
//!   settings) and `lqr` on the true gap (the preview designs' feedback alone, 60): the best
//!   constant feedback setting;
//! - `lqr-train`: `lqr` on the true gap with `control.preview = train` (the vehicle ahead's
//!   record), the same 60 designs;
//! - `lqr-map`: the same with `control.preview = map` (the surveyed profile);
//! - `mpc` and `mpc-map`: the MPC on top of `lqr` (`docs/model.md` 5.14), without and with the
//!   map's preview, on 8 of the softer designs.
//!
//! A setting is chosen by feasibility first (every tuning case status ok with the gap within
//! (0.3, 1.7) h0), then by the least mean a_v,max over the tuning cases. On the hold-out cases
//! a failed run is a failure in every table, never averaged.

pub mod files;
pub mod report;
pub mod run;

use crate::studies::graded::gain_box;
use maglev_env::control::gains::apply_settings;
use maglev_env::outcome::choose_constant;
use maglev_env::{ConfigError, Params, Status, Summary};
use serde::{Deserialize, Serialize};

/// The family of the best constant feedback setting.
pub const FEEDBACK: &str = "feedback";
/// The family of `lqr` with the vehicle ahead's preview.
pub const LQR_TRAIN: &str = "lqr-train";
/// The family of `lqr` with the surveyed map's preview.
pub const LQR_MAP: &str = "lqr-map";
/// The family of the MPC on `lqr` without preview.
pub const MPC: &str = "mpc";
/// The family of the MPC on `lqr` with the map's preview.
pub const MPC_MAP: &str = "mpc-map";
/// The families, in table order.
pub const FAMILIES: [&str; 5] = [FEEDBACK, LQR_TRAIN, LQR_MAP, MPC, MPC_MAP];
/// The causal references of the goals: preview and MPC.
pub const PREVIEW_FAMILIES: [&str; 4] = [LQR_TRAIN, LQR_MAP, MPC, MPC_MAP];

/// The MPC's horizon (s) and control period (s) in the study: 0.1 s of 10 ms periods, whose
/// solve stays well under 1 ms (`docs/model.md` 5.14).
pub const MPC_HORIZON: f64 = 0.1;
/// The MPC designs searched (q_a, q_h, q_I): the softer part of the preview search, where the
/// constraints matter (an MPC passage costs about a thousand plain ones).
pub const MPC_DESIGNS: [(f64, f64, f64); 8] = [
    (1e7, 1e4, 1e8),
    (1e7, 1e4, 1e7),
    (3e7, 1e4, 1e8),
    (3e7, 1e4, 1e7),
    (3e7, 1e5, 1e7),
    (1e8, 1e4, 1e8),
    (1e8, 1e4, 1e7),
    (1e8, 1e5, 1e8),
];

/// Tuning seeds of the study (the hold-out seeds are the `irregular` condition's,
/// [`maglev_env::benchmark::PSD_SEEDS`]).
pub const TUNING_SEEDS: [u64; 2] = [1, 2];

/// The `lqr` designs of the preview search: q_a x q_h x q_I.
pub const BODY_WEIGHTS: [f64; 5] = [1e6, 3e6, 1e7, 3e7, 1e8];
/// Gap weights q_h of the search.
pub const GAP_WEIGHTS: [f64; 4] = [1e4, 1e5, 1e6, 1e7];
/// Gap-integral weights q_I of the search.
pub const INTEGRAL_WEIGHTS: [f64; 3] = [1e6, 1e7, 1e8];

/// One setting of a family: its label and its `section.key=value` overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoughSetting {
    /// The family.
    pub family: String,
    /// Index within the family.
    pub index: usize,
    /// The overrides, space separated (re-simulate with `trainer simulate --set`).
    pub settings: String,
}

/// The `lqr` designs on the true gap with `preview` (none, train, map), as overrides.
fn lqr_designs(preview: &str) -> Vec<String> {
    let mut out = Vec::new();
    for q_a in BODY_WEIGHTS {
        for q_h in GAP_WEIGHTS {
            for q_i in INTEGRAL_WEIGHTS {
                out.push(format!(
                    "control.law=lqr control.track_wavelength=0 control.preview={preview} \
                     control.lqr_body_weight={q_a} control.lqr_gap_weight={q_h} \
                     control.lqr_integral_weight={q_i}"
                ));
            }
        }
    }
    out
}

/// The MPC designs with `preview` (none, map), as overrides.
fn mpc_designs(preview: &str) -> Vec<String> {
    MPC_DESIGNS
        .iter()
        .map(|(q_a, q_h, q_i)| {
            format!(
                "control.law=lqr control.track_wavelength=0 control.preview={preview} \
                 control.lqr_body_weight={q_a} control.lqr_gap_weight={q_h} \
                 control.lqr_integral_weight={q_i} control.mpc_horizon={MPC_HORIZON}"
            )
        })
        .collect()
}

/// Every setting of every family, in the order of [`FAMILIES`].
pub fn settings() -> Result<Vec<RoughSetting>, ConfigError> {
    let mut feedback: Vec<String> = gain_box()
        .iter()
        .map(|s| s.settings())
        .collect::<Result<_, _>>()?;
    feedback.extend(lqr_designs("none"));
    let mut out = Vec::new();
    for (family, list) in [
        (FEEDBACK, feedback),
        (LQR_TRAIN, lqr_designs("train")),
        (LQR_MAP, lqr_designs("map")),
        (MPC, mpc_designs("none")),
        (MPC_MAP, mpc_designs("map")),
    ] {
        for (index, settings) in list.into_iter().enumerate() {
            out.push(RoughSetting {
                family: family.to_string(),
                index,
                settings: settings.trim().to_string(),
            });
        }
    }
    Ok(out)
}

/// One case: a speed and an irregularity seed on the printed Av.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RoughCase {
    /// Speed v (km/h).
    pub speed_kmh: f64,
    /// Irregularity seed.
    pub seed: u64,
}

impl RoughCase {
    /// The grid speeds x seeds.
    pub fn grid(speeds: &[f64], seeds: &[u64]) -> Vec<RoughCase> {
        let mut out = Vec::new();
        for &seed in seeds {
            for &speed_kmh in speeds {
                out.push(RoughCase { speed_kmh, seed });
            }
        }
        out
    }

    /// `base` at this case: the PSD guideway of `seed` at the base's Av, at the speed.
    pub fn params(&self, base: &Params) -> Params {
        let mut p = base.clone();
        p.train.speed_kmh = self.speed_kmh;
        p.irregularity.kind = maglev_env::IrregularityKind::Psd;
        p.irregularity.seed = self.seed;
        p
    }

    /// `base` at this case with `setting`.
    pub fn with_setting(
        &self,
        base: &Params,
        setting: &RoughSetting,
    ) -> Result<Params, ConfigError> {
        apply_settings(&self.params(base), &setting.settings)
    }
}

/// One passage of the study (a row of `rough_tuning.csv` and `rough.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoughRow {
    /// The family.
    pub family: String,
    /// The setting's index in its family.
    pub index: usize,
    /// Speed (km/h).
    pub speed_kmh: f64,
    /// Irregularity seed.
    pub seed: u64,
    /// How the passage ended.
    pub status: Status,
    /// Within the gap band and ok.
    pub feasible: bool,
    /// a_v,max of the train (m/s^2).
    pub a_v_max: f64,
    /// a_v,max of the lead vehicle (m/s^2), which has no `train` preview.
    pub a_v_max_lead: f64,
    /// The largest a_v,max of the other vehicles (m/s^2).
    pub a_v_max_followers: f64,
    /// Smallest and largest gap over h0.
    pub gap_min_ratio: f64,
    /// Largest gap over h0.
    pub gap_max_ratio: f64,
    /// Largest |V| used (V).
    pub v_max_used: f64,
    /// Share of vehicle steps with the amplifier at its limit.
    pub saturated_fraction: f64,
    /// The setting's overrides.
    pub settings: String,
}

impl RoughRow {
    /// The row of `setting` on `case` from its summary (`h0` in m).
    pub fn of(setting: &RoughSetting, case: &RoughCase, s: &Summary, h0: f64) -> RoughRow {
        let outcome = maglev_env::Outcome::of(s, h0);
        let (gap_min_ratio, gap_max_ratio) = (outcome.gap_min_ratio, outcome.gap_max_ratio);
        let followers = s
            .a_v_max_per_vehicle
            .iter()
            .skip(1)
            .copied()
            .fold(0.0, f64::max);
        RoughRow {
            family: setting.family.clone(),
            index: setting.index,
            speed_kmh: case.speed_kmh,
            seed: case.seed,
            status: s.status,
            feasible: outcome.is_feasible(),
            a_v_max: s.a_v_max,
            a_v_max_lead: s.a_v_max_first,
            a_v_max_followers: followers,
            gap_min_ratio,
            gap_max_ratio,
            v_max_used: s.v_max_used.unwrap_or(f64::NAN),
            saturated_fraction: s.saturated_fraction,
            settings: setting.settings.clone(),
        }
    }
}

/// The choice of a family on the tuning rows: the setting with the fewest infeasible cases,
/// then the least mean a_v,max; with the counts it was chosen on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Choice {
    /// The family.
    pub family: String,
    /// The chosen setting's index.
    pub index: usize,
    /// Its overrides.
    pub settings: String,
    /// Tuning cases it failed (0 unless no setting of the family kept every case).
    pub tuning_infeasible: usize,
    /// Its mean a_v,max over the tuning cases (m/s^2).
    pub tuning_mean: f64,
    /// Settings of the family feasible on every tuning case.
    pub feasible_settings: usize,
    /// Settings searched.
    pub searched: usize,
}

/// The choice of `family` on `rows` (the tuning rows of every family); `None` when the family
/// has no rows.
pub fn choose(rows: &[RoughRow], family: &str) -> Option<Choice> {
    use std::collections::BTreeMap;
    let mut by: BTreeMap<usize, (Vec<&RoughRow>, &str)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.family == family) {
        by.entry(r.index)
            .or_insert((Vec::new(), &r.settings))
            .0
            .push(r);
    }
    let c = choose_constant(
        by.iter()
            .map(|(&i, (rows, _))| (i, rows.iter().map(|r| (r.feasible, r.a_v_max)))),
    )?;
    Some(Choice {
        family: family.to_string(),
        index: c.index,
        settings: by[&c.index].1.to_string(),
        tuning_infeasible: c.infeasible,
        tuning_mean: c.mean_a_v_max,
        feasible_settings: c.feasible_settings,
        searched: by.len(),
    })
}

/// The gap bands the bound is computed for (half-widths as fractions of h0): the (0.3, 1.7) h0
/// band of every table first, then narrower ones (`docs/model.md` 5.11).
pub const BOUND_BANDS: [f64; 4] = [maglev_env::GAP_BAND.half_width(), 0.3, 0.2, 0.1];

/// A bound below this (m/s^2) is zero to the solver's tolerance: never shown as a ratio.
pub const ZERO_BOUND: f64 = 1e-6;

/// The band of [`BOUND_BANDS`] a run with the largest gap excursion `excursion` (|h - h0| / h0)
/// kept: the narrowest listed band that holds it (the widest when none does).
pub fn band_of(excursion: f64) -> f64 {
    BOUND_BANDS
        .iter()
        .rev()
        .copied()
        .find(|&b| excursion <= b)
        .unwrap_or(BOUND_BANDS[0])
}

impl RoughRow {
    /// The largest gap excursion |h - h0| / h0 of the run.
    pub fn gap_excursion(&self) -> f64 {
        (1.0 - self.gap_min_ratio).max(self.gap_max_ratio - 1.0)
    }
}

/// The clairvoyant bound of one hold-out case and band (a row of `rough_bound.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundRow {
    /// Speed (km/h).
    pub speed_kmh: f64,
    /// Irregularity seed.
    pub seed: u64,
    /// The gap band's half-width (fraction of h0).
    pub band: f64,
    /// The train's bound (m/s^2; NaN when a program was infeasible).
    pub a_v_max_bound: f64,
    /// The lead vehicle's bound (m/s^2).
    pub a_v_max_bound_lead: f64,
    /// The largest bound of the other vehicles (m/s^2).
    pub a_v_max_bound_followers: f64,
    /// Whether the amplifier limit is active in some vehicle's optimum.
    pub amplifier_active: bool,
    /// Wall time of the solves (s).
    pub solve_seconds: f64,
}

/// The mean of `xs`, NaN when empty (a table cell; [`crate::studies::paper::evaluation::benchmark::mean`]).
pub fn mean(xs: &[f64]) -> f64 {
    crate::studies::paper::evaluation::benchmark::mean(xs).unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run is set beside the narrowest listed band that holds its largest excursion (the
    /// widest when none does), and the excursion is the larger of the two sides.
    #[test]
    fn a_run_is_set_beside_the_band_it_kept() {
        for (x, band) in [
            (0.05, 0.1),
            (0.1, 0.1),
            (0.15, 0.2),
            (0.25, 0.3),
            (0.31, 0.7),
            (0.9, 0.7),
        ] {
            assert_eq!(band_of(x), band, "{x}");
        }
        let mut r = row("feedback", 0, true, 0.1);
        (r.gap_min_ratio, r.gap_max_ratio) = (0.8, 1.25);
        assert!((r.gap_excursion() - 0.25).abs() < 1e-12);
        assert_eq!(band_of(r.gap_excursion()), 0.3);
    }

    fn row(family: &str, index: usize, feasible: bool, a: f64) -> RoughRow {
        RoughRow {
            family: family.into(),
            index,
            speed_kmh: 100.0,
            seed: 1,
            status: Status::Ok,
            feasible,
            a_v_max: a,
            a_v_max_lead: a,
            a_v_max_followers: a,
            gap_min_ratio: 0.5,
            gap_max_ratio: 1.5,
            v_max_used: 100.0,
            saturated_fraction: 0.0,
            settings: format!("s{index}"),
        }
    }

    /// Feasibility first: the setting with the lowest mean that fails one case loses to a
    /// worse one that keeps every case; among equals the lower mean wins; the counts say what
    /// the choice was made on.
    #[test]
    fn choose_puts_feasibility_first() {
        let rows = vec![
            row(LQR_MAP, 0, true, 0.35),
            row(LQR_MAP, 0, true, 0.35),
            row(LQR_MAP, 1, false, 0.05),
            row(LQR_MAP, 1, true, 0.05),
            row(LQR_MAP, 2, true, 0.2),
            row(LQR_MAP, 2, true, 0.4),
            row(FEEDBACK, 0, true, 0.01),
        ];
        let c = choose(&rows, LQR_MAP).unwrap();
        assert_eq!((c.index, c.tuning_infeasible), (2, 0));
        assert!((c.tuning_mean - 0.3).abs() < 1e-12);
        assert_eq!((c.feasible_settings, c.searched), (2, 3));
        assert!(choose(&rows, LQR_TRAIN).is_none());
    }

    /// Every setting of every family configures a valid passage on a case; the preview
    /// families differ from the true-gap feedback designs only by `control.preview`.
    #[test]
    fn settings_are_valid_and_paired() {
        let all = settings().unwrap();
        let base = Params::resonance();
        let case = RoughCase {
            speed_kmh: 300.0,
            seed: 1,
        };
        for s in &all {
            let p = case.with_setting(&base, s).unwrap();
            maglev_env::Model::new(&p).unwrap();
        }
        let count = |f: &str| all.iter().filter(|s| s.family == f).count();
        assert_eq!(count(FEEDBACK), 42 + 60);
        assert_eq!((count(LQR_TRAIN), count(LQR_MAP)), (60, 60));
        assert_eq!((count(MPC), count(MPC_MAP)), (8, 8));
        let train: Vec<&RoughSetting> = all.iter().filter(|s| s.family == LQR_TRAIN).collect();
        let feedback: Vec<&RoughSetting> = all.iter().filter(|s| s.family == FEEDBACK).collect();
        for (t, f) in train.iter().zip(&feedback[42..]) {
            assert_eq!(
                t.settings.replace("preview=train", "preview=none"),
                f.settings
            );
        }
    }
}
