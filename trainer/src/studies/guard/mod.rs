//! The gap-guard study (`trainer guard`, `docs/model.md` 5.16, `docs/studies.md` 4): what the
//! guard under the laws (`control.guard = band`) does to feasibility and comfort on the printed
//! Av and on poorer track.
//!
//! - **Cases**: the printed Av and twice and three times it (`irregularity.av_scale` 1, 2, 3) x
//!   100..600 km/h step 100 x the seeds of three roles: tuning (1, 2: where the guard's margin
//!   and horizon and the best constants were chosen), hold-out (1001, 1002) and confirmation
//!   (2001, 2002, looked at once).
//! - **Settings**: the graded study's gain box (42 settings of `ems` and `lqr`, from the robust
//!   to the comfortable), each without and with the guard.
//! - **The best constant** without and with the guard, each chosen feasibility first on the
//!   tuning cases ([`maglev_env::outcome::choose_constant`]), and the graded study's best
//!   constant (`lqr` q_a 1e10, q_h 1e6, lambda_c 100 m, chosen on levels <= 1) beside them.
//! - **The rough study's choices** (its families' settings, `results/rough/rough.csv`) on its
//!   hold-out cases without and with the guard, the MPC families left out (a passage costs a
//!   thousand plain ones).
//!
//! A passage is feasible when it ends ok with every gap inside (0.3, 1.7) h0
//! ([`maglev_env::GAP_BAND`]); an infeasible one is counted in every table, never averaged.

pub mod files;
pub mod report;
pub mod run;

use maglev_env::control::gains::apply_settings;
use maglev_env::outcome::Outcome;
use maglev_env::{ConfigError, Params, Summary};
use serde::{Deserialize, Serialize};

/// The track levels: the factor on the printed Av (Eq. 26).
pub const LEVELS: [f64; 3] = [1.0, 2.0, 3.0];
/// The poorer track of the goals: twice and three times the printed Av.
pub const POOR_LEVELS: [f64; 2] = [2.0, 3.0];
/// The speeds (km/h).
pub const SPEEDS: [f64; 6] = [100.0, 200.0, 300.0, 400.0, 500.0, 600.0];
/// The tuning seeds (the guard's margin and horizon were chosen on these, `docs/model.md`
/// 5.16, and the best constants are).
pub const TUNING_SEEDS: [u64; 2] = [1, 2];
/// The hold-out seeds.
pub const HOLDOUT_SEEDS: [u64; 2] = [1001, 1002];
/// The confirmation seeds.
pub const CONFIRMATION_SEEDS: [u64; 2] = [2001, 2002];
/// The graded study's best constant (chosen on its seeds 1-4, levels <= 1): `lqr` q_a 1e10,
/// q_h 1e6, lambda_c 100 m, the index of that setting in the gain box (tested).
pub const GRADED_BEST_INDEX: usize = 38;
/// The rough-study families run with the guard (the MPC families cost too much).
pub const ROUGH_FAMILIES: [&str; 3] = ["feedback", "lqr-train", "lqr-map"];

/// The role of a seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// Choices are made here.
    Tuning,
    /// Reported, never chosen on.
    Holdout,
    /// Reported once.
    Confirmation,
}

impl Role {
    /// Every role, in table order.
    pub const ALL: [Role; 3] = [Role::Tuning, Role::Holdout, Role::Confirmation];

    /// The role's seeds.
    pub fn seeds(self) -> &'static [u64] {
        match self {
            Role::Tuning => &TUNING_SEEDS,
            Role::Holdout => &HOLDOUT_SEEDS,
            Role::Confirmation => &CONFIRMATION_SEEDS,
        }
    }

    /// The name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Role::Tuning => "tuning",
            Role::Holdout => "hold-out",
            Role::Confirmation => "confirmation",
        }
    }
}

/// One case: a speed, a track level and a seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GuardCase {
    /// Speed v (km/h).
    pub speed_kmh: f64,
    /// The factor on the printed Av.
    pub av_scale: f64,
    /// Irregularity seed.
    pub seed: u64,
    /// The seed's role.
    pub role: Role,
}

impl GuardCase {
    /// Every case: roles x seeds x levels x speeds.
    pub fn all() -> Vec<GuardCase> {
        let mut out = Vec::new();
        for role in Role::ALL {
            for &seed in role.seeds() {
                for av_scale in LEVELS {
                    for speed_kmh in SPEEDS {
                        out.push(GuardCase {
                            speed_kmh,
                            av_scale,
                            seed,
                            role,
                        });
                    }
                }
            }
        }
        out
    }

    /// `base` at this case with the overrides `settings`, the guard on when `guard`.
    pub fn params(
        &self,
        base: &Params,
        settings: &str,
        guard: bool,
    ) -> Result<Params, ConfigError> {
        let mut p = base.clone();
        p.train.speed_kmh = self.speed_kmh;
        p.irregularity.kind = maglev_env::IrregularityKind::Psd;
        p.irregularity.seed = self.seed;
        p.irregularity.av_scale = self.av_scale;
        let mut p = apply_settings(&p, settings)?;
        p.control.guard = if guard {
            maglev_env::GuardMode::Band
        } else {
            maglev_env::GuardMode::None
        };
        p.validate()?;
        Ok(p)
    }
}

/// One passage of the study (a row of `guard.csv` and `guard_rough.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GuardRow {
    /// The setting's label (its index in the box, or the rough family).
    pub setting: String,
    /// Speed (km/h).
    pub speed_kmh: f64,
    /// The factor on the printed Av.
    pub av_scale: f64,
    /// Irregularity seed.
    pub seed: u64,
    /// The seed's role.
    pub role: Role,
    /// Whether the guard was on.
    pub guard: bool,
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
    /// RMS deviation of the coil voltage from R0 i0 (V).
    pub v_rms_dev: f64,
    /// Roughness index of the passage (m/s^2).
    pub roughness_index: f64,
    /// Share of the window's vehicle-steps in which the guard acted (0 without it).
    pub guard_interventions: f64,
    /// Largest |V| used (V).
    pub v_max_used: f64,
    /// The setting's overrides.
    pub settings: String,
}

impl GuardRow {
    /// The row of `setting` (`label`, overrides `settings`) on `case` from its summary.
    pub fn of(
        label: &str,
        settings: &str,
        case: &GuardCase,
        guard: bool,
        s: &Summary,
        h0: f64,
    ) -> GuardRow {
        let o = Outcome::of(s, h0);
        GuardRow {
            setting: label.to_string(),
            speed_kmh: case.speed_kmh,
            av_scale: case.av_scale,
            seed: case.seed,
            role: case.role,
            guard,
            status: o.status,
            a_v_max: o.a_v_max,
            a_g_max: o.a_g_max,
            gap_min_ratio: o.gap_min_ratio,
            gap_max_ratio: o.gap_max_ratio,
            v_rms_dev: o.v_rms_dev,
            roughness_index: o.roughness_index,
            guard_interventions: s.guard_interventions.unwrap_or(0.0),
            v_max_used: s.v_max_used.unwrap_or(f64::NAN),
            settings: settings.to_string(),
        }
    }

    /// The passage's outcome.
    pub fn outcome(&self) -> Outcome {
        Outcome {
            status: self.status,
            a_v_max: self.a_v_max,
            a_g_max: self.a_g_max,
            gap_min_ratio: self.gap_min_ratio,
            gap_max_ratio: self.gap_max_ratio,
            v_rms_dev: self.v_rms_dev,
            roughness_index: self.roughness_index,
        }
    }

    /// Feasible: ok and inside the gap band.
    pub fn feasible(&self) -> bool {
        self.outcome().is_feasible()
    }

    /// The case's key (speed, level, seed bits).
    pub fn case_key(&self) -> (u64, u64, u64) {
        (self.speed_kmh.to_bits(), self.av_scale.to_bits(), self.seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::graded::gain_box;

    #[test]
    fn the_graded_best_constant_is_its_index_in_the_box() {
        let s = &gain_box()[GRADED_BEST_INDEX];
        assert_eq!(s.law, maglev_env::ControlLaw::Lqr);
        assert_eq!(s.values, vec![1e10, 1e6, 100.0]);
    }

    #[test]
    fn cases_cover_roles_levels_and_speeds_and_set_the_guard() {
        let cases = GuardCase::all();
        assert_eq!(cases.len(), 6 * LEVELS.len() * SPEEDS.len());
        let p = cases[0]
            .params(&Params::resonance(), "control.law=ems", true)
            .unwrap();
        assert_eq!(p.control.guard, maglev_env::GuardMode::Band);
        assert_eq!(p.irregularity.kind, maglev_env::IrregularityKind::Psd);
    }
}
