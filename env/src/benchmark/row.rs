//! The row of `results/paper/neuro_pi.csv` ([`NeuroPiRow`]): a method's gains for one case and
//! a_rst and the response of the closed-loop passage with them; the lenient float reading of
//! the tables; a row type's CSV header is its serde field names ([`field_names`]).

use serde::de::{self, Deserializer};
use serde::{Deserialize, Serialize};

use super::Condition;
use crate::params::field_names;
use crate::{Status, Summary};

/// A float field read leniently: empty means NaN; `NaN`/`inf` parse; anything else is an
/// error naming the text.
pub fn lenient_f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let s = String::deserialize(d)?;
    let s = s.trim();
    if s.is_empty() {
        return Ok(f64::NAN);
    }
    s.parse::<f64>()
        .map_err(|_| de::Error::custom(format!("not a number: {s:?}")))
}

/// NaN, the `#[serde(default)]` of a float column that older files lack.
pub fn nan() -> f64 {
    f64::NAN
}

/// One row of `results/paper/neuro_pi.csv`: a method's gains for one case and `a_rst`, and the
/// response of the closed-loop passage with them. The CSV header is the field names, in
/// order ([`NeuroPiRow::columns`]).
///
/// External tables (the trainer's `--extra`, `results/rl/*.csv`, e.g. from
/// `python -m maglev_gym.experiments evaluate`) are read as these rows too: a missing
/// `condition` column is `training`, a missing `seed` empty, other columns are ignored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NeuroPiRow {
    /// Method name.
    pub method: String,
    /// Guideway condition.
    #[serde(default)]
    pub condition: Condition,
    /// Prescribed (restricted) acceleration a_rst (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_rst: f64,
    /// Speed v (km/h).
    #[serde(deserialize_with = "lenient_f64")]
    pub speed_kmh: f64,
    /// Proportional gain applied (V m/A).
    #[serde(deserialize_with = "lenient_f64")]
    pub kp: f64,
    /// Integral gain applied (V m/A/s).
    #[serde(deserialize_with = "lenient_f64")]
    pub ki: f64,
    /// Achieved a_v,max (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_v_max: f64,
    /// Achieved a_g,max (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_g_max: f64,
    /// Run status.
    pub status: Status,
    /// Irregularity seed (empty for the smooth guideway).
    pub seed: Option<u64>,
    /// The magnets' electrical energy over the passage, sum of int V i dt (J); empty when not
    /// measured (tables from elsewhere) or without a coil.
    #[serde(default)]
    pub energy_j: Option<f64>,
    /// RMS deviation of the coil voltage from R0 i0 (V).
    #[serde(default)]
    pub v_rms_dev: Option<f64>,
    /// Share of vehicle-steps with the amplifier at its voltage limit.
    #[serde(default)]
    pub saturated_fraction: Option<f64>,
    /// Smallest gap over h0 (-).
    #[serde(default)]
    pub gap_min_ratio: Option<f64>,
    /// Largest gap over h0 (-); empty in older tables. With `gap_min_ratio` it tells whether
    /// the passage kept the gap band (0.3, 1.7) h0.
    #[serde(default)]
    pub gap_max_ratio: Option<f64>,
    /// Sperling ride index Wz of the worst car body (-).
    #[serde(default)]
    pub sperling_wz: Option<f64>,
    /// ISO 2631-1 W_k-weighted RMS acceleration of the worst car body (m/s²).
    #[serde(default)]
    pub iso2631_awk_rms: Option<f64>,
    /// Share of the window's vehicle-steps in which the gap guard acted
    /// ([`crate::Summary::guard_interventions`]); empty without the guard and in older tables.
    #[serde(default)]
    pub guard_interventions: Option<f64>,
    /// Track quality of the case: the factor `irregularity.av_scale` on Av (Eq. 26), 0 for the
    /// smooth guideway; NaN in older tables.
    #[serde(default = "nan", deserialize_with = "lenient_f64")]
    pub av_scale: f64,
    /// Roughness index of the passage (m/s², [`crate::Summary::roughness_index`]); empty when
    /// not measured.
    #[serde(default)]
    pub roughness_index: Option<f64>,
    /// The `section.key=value` overrides, space-separated, that re-simulate this row from the
    /// run's base configuration with `trainer simulate --set` (the resonance preset unless
    /// `--preset`/`--config` say otherwise), bit for bit; empty where a policy is needed.
    #[serde(default)]
    pub settings: String,
    /// Training seed of a learned policy evaluated several times (RL tables named
    /// `<method>-seed<N>.csv`); empty for the methods with one instance.
    #[serde(default)]
    pub train_seed: Option<u64>,
}

/// The effort, margin and comfort columns of a [`NeuroPiRow`], from a run's summary; the
/// field names are the columns' ([`Effort::columns`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
pub struct Effort {
    /// `energy_j`.
    pub energy_j: Option<f64>,
    /// `v_rms_dev`.
    pub v_rms_dev: Option<f64>,
    /// `saturated_fraction`.
    pub saturated_fraction: Option<f64>,
    /// `gap_min_ratio`.
    pub gap_min_ratio: Option<f64>,
    /// `gap_max_ratio`.
    pub gap_max_ratio: Option<f64>,
    /// `sperling_wz`.
    pub sperling_wz: Option<f64>,
    /// `iso2631_awk_rms`.
    pub iso2631_awk_rms: Option<f64>,
    /// `guard_interventions`.
    pub guard_interventions: Option<f64>,
}

impl Effort {
    /// The columns of summary `s` of a run with nominal gap `h0` (m).
    pub fn of(s: &Summary, h0: f64) -> Effort {
        Effort {
            energy_j: s.energy_j,
            v_rms_dev: s.v_rms_dev,
            saturated_fraction: s.v_max_used.map(|_| s.saturated_fraction),
            gap_min_ratio: s.gap_min.map(|g| g / h0),
            gap_max_ratio: s.gap_max.map(|g| g / h0),
            sperling_wz: s.comfort.map(|c| c.sperling_wz),
            iso2631_awk_rms: s.comfort.map(|c| c.iso2631_awk_rms),
            guard_interventions: s.guard_interventions,
        }
    }

    /// The effort columns, in the order of [`NeuroPiRow`].
    pub fn columns() -> &'static [&'static str] {
        field_names::<Effort>()
    }
}

impl NeuroPiRow {
    /// The header of `neuro_pi.csv`: the field names in order.
    pub fn columns() -> &'static [&'static str] {
        field_names::<NeuroPiRow>()
    }

    /// The header of an external table (one trained policy's evaluation,
    /// `<method>-seed<N>.csv`): every column but `train_seed`, which the file name gives.
    pub fn external_columns() -> Vec<&'static str> {
        NeuroPiRow::columns()
            .iter()
            .copied()
            .filter(|&c| c != "train_seed")
            .collect()
    }

    /// Whether the run finished normally (status `ok`).
    pub fn is_ok(&self) -> bool {
        self.status == Status::Ok
    }

    /// Feasible: status ok and every gap inside [`crate::GAP_BAND`]. A row without its gap
    /// columns (an older table: the voltage-mode RL rows of `results/rl/`) cannot be checked
    /// against the band and is judged by its status alone.
    pub fn is_feasible(&self) -> bool {
        match (self.gap_min_ratio, self.gap_max_ratio) {
            (Some(lo), Some(hi)) => crate::outcome::is_feasible(self.status, lo, hi),
            _ => self.is_ok(),
        }
    }

    /// Meets `a_rst` (m/s²): feasible and a_v,max <= a_rst ([`crate::outcome::Outcome::meets`]).
    pub fn meets(&self, a_rst: f64) -> bool {
        self.is_feasible() && self.a_v_max <= a_rst
    }

    /// This row with the effort columns set to `e`.
    pub fn with_effort(self, e: Effort) -> NeuroPiRow {
        NeuroPiRow {
            energy_j: e.energy_j,
            v_rms_dev: e.v_rms_dev,
            saturated_fraction: e.saturated_fraction,
            gap_min_ratio: e.gap_min_ratio,
            gap_max_ratio: e.gap_max_ratio,
            sperling_wz: e.sperling_wz,
            iso2631_awk_rms: e.iso2631_awk_rms,
            guard_interventions: e.guard_interventions,
            ..self
        }
    }

    /// A row for tests: `method` meeting nothing in particular, on the training condition
    /// at 300 km/h, Kp 0.2, Ki 1, a_g,max 1, status ok, the gap at h0 throughout (feasible),
    /// every other optional column empty.
    pub fn example(method: &str, a_rst: f64, a_v_max: f64) -> NeuroPiRow {
        NeuroPiRow {
            method: method.into(),
            condition: Condition::Training,
            a_rst,
            speed_kmh: 300.0,
            kp: 0.2,
            ki: 1.0,
            a_v_max,
            a_g_max: 1.0,
            status: Status::Ok,
            seed: None,
            energy_j: None,
            v_rms_dev: None,
            saturated_fraction: None,
            gap_min_ratio: Some(1.0),
            gap_max_ratio: Some(1.0),
            sperling_wz: None,
            iso2631_awk_rms: None,
            guard_interventions: None,
            av_scale: 0.0,
            roughness_index: None,
            settings: String::new(),
            train_seed: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meeting_a_rst_needs_the_gap_band() {
        let r = NeuroPiRow::example("m", 0.1, 0.05);
        assert!(r.is_feasible() && r.meets(0.1) && !r.meets(0.04));
        let out = NeuroPiRow {
            gap_min_ratio: Some(0.25),
            ..r.clone()
        };
        assert!(!out.is_feasible() && !out.meets(0.1));
        let lost = NeuroPiRow {
            status: Status::LevitationLost,
            ..r.clone()
        };
        assert!(!lost.meets(0.1));
        // Without gap columns only the status can be judged.
        let old = NeuroPiRow {
            gap_min_ratio: None,
            gap_max_ratio: None,
            ..r
        };
        assert!(old.meets(0.1));
    }

    #[test]
    fn the_header_is_the_field_order() {
        assert_eq!(
            NeuroPiRow::columns().join(","),
            "method,condition,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status,seed,energy_j,\
             v_rms_dev,saturated_fraction,gap_min_ratio,gap_max_ratio,sperling_wz,iso2631_awk_rms,\
             guard_interventions,av_scale,roughness_index,settings,train_seed"
        );
        let effort = Effort::columns();
        assert_eq!(effort.len(), 8);
        let all = NeuroPiRow::columns();
        assert_eq!(&all[10..18], effort);
        assert_eq!(NeuroPiRow::external_columns(), all[..21].to_vec());
        assert!(field_names::<f64>().is_empty());
    }
}
