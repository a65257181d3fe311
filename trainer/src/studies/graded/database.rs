//! The graded database: one closed-loop passage per (speed, level, seed, setting of the gain
//! box), on the batch runner, with each case's features from the reference run.

use super::Setting;
use crate::studies::paper::database::point_params;
use crate::study::{run_batch, run_rows};
use maglev_env::benchmark::{lenient_f64, REFERENCE_GAINS};
use maglev_env::control::gains::apply_settings;
pub use maglev_env::outcome::Outcome;
use maglev_env::{ConfigError, IrregularityKind, Params, Status};
use serde::{Deserialize, Serialize};

/// One case of the study: a speed on one realisation of one track quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GradedCase {
    /// Speed v (km/h).
    pub speed_kmh: f64,
    /// Track quality: the factor `irregularity.av_scale` on Av (0: smooth).
    pub av_scale: f64,
    /// Irregularity seed of the realisation.
    pub seed: u64,
}

impl GradedCase {
    /// The case's configuration on `base`: its speed, a PSD guideway of its seed at
    /// `av_scale` x Av (exactly flat at 0).
    pub fn params(&self, base: &Params) -> Params {
        let mut p = base.clone();
        p.train.speed_kmh = self.speed_kmh;
        p.irregularity.kind = IrregularityKind::Psd;
        p.irregularity.seed = self.seed;
        p.irregularity.av_scale = self.av_scale;
        p
    }

    /// Every (seed, level, speed), seeds outermost.
    pub fn grid(speeds: &[f64], levels: &[f64], seeds: &[u64]) -> Vec<GradedCase> {
        let mut out = Vec::with_capacity(speeds.len() * levels.len() * seeds.len());
        for &seed in seeds {
            for &av_scale in levels {
                for &speed_kmh in speeds {
                    out.push(GradedCase {
                        speed_kmh,
                        av_scale,
                        seed,
                    });
                }
            }
        }
        out
    }
}

/// What the train measures on a case before the gains are chosen: the reference run's (the
/// base law at the paper's constant PI, Section 5.4) a_g,max and roughness index.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Features {
    /// a_g,max of the reference run (m/s²).
    pub a_g_max: f64,
    /// Roughness index of the reference run (m/s²).
    pub roughness_index: f64,
}

/// One row of `graded_database.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GradedRow {
    /// Speed v (km/h).
    pub speed_kmh: f64,
    /// Track quality (factor on Av).
    pub av_scale: f64,
    /// Irregularity seed.
    pub seed: u64,
    /// Index of the setting in the gain box.
    pub setting: usize,
    /// The reference run's a_g,max (m/s²): a model input.
    pub ref_a_g_max: f64,
    /// The reference run's roughness index (m/s²): a model input.
    pub ref_roughness_index: f64,
    /// How the run ended.
    pub status: Status,
    /// a_v,max (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_v_max: f64,
    /// a_g,max (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_g_max: f64,
    /// Smallest gap over h0.
    #[serde(deserialize_with = "lenient_f64")]
    pub gap_min_ratio: f64,
    /// Largest gap over h0.
    #[serde(deserialize_with = "lenient_f64")]
    pub gap_max_ratio: f64,
    /// RMS deviation of the coil voltage from R0 i0 (V).
    #[serde(deserialize_with = "lenient_f64")]
    pub v_rms_dev: f64,
    /// Roughness index of this passage (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub roughness_index: f64,
    /// The overrides that re-simulate the row from the base configuration.
    pub settings: String,
    /// Share of the window's vehicle-steps in which the gap guard acted (0 without it; absent
    /// from tables written before the guard existed).
    #[serde(default)]
    pub guard_interventions: f64,
}

impl GradedRow {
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

    /// A row holding `o`, its case and setting empty (filled by the caller).
    fn with_outcome(o: &Outcome) -> GradedRow {
        GradedRow {
            speed_kmh: f64::NAN,
            av_scale: f64::NAN,
            seed: 0,
            setting: 0,
            ref_a_g_max: f64::NAN,
            ref_roughness_index: f64::NAN,
            status: o.status,
            a_v_max: o.a_v_max,
            a_g_max: o.a_g_max,
            gap_min_ratio: o.gap_min_ratio,
            gap_max_ratio: o.gap_max_ratio,
            v_rms_dev: o.v_rms_dev,
            roughness_index: o.roughness_index,
            settings: String::new(),
            guard_interventions: 0.0,
        }
    }
}

/// The reference runs of `cases` on `base` (Section 5.4's constant PI at
/// [`REFERENCE_GAINS`]): the features of each case.
pub fn features(base: &Params, cases: &[GradedCase]) -> Result<Vec<Features>, ConfigError> {
    let (kp, ki) = REFERENCE_GAINS;
    let params: Vec<Params> = cases
        .iter()
        .map(|c| point_params(&c.params(base), c.speed_kmh, kp, ki))
        .collect();
    run_batch(&params, "graded: reference runs")
        .into_iter()
        .map(|s| {
            s.map(|s| Features {
                a_g_max: s.a_g_max,
                roughness_index: s.roughness_index,
            })
        })
        .collect()
}

/// The configuration of `case` on `base` with `setting`.
pub fn setting_params(
    base: &Params,
    case: &GradedCase,
    setting: &Setting,
) -> Result<Params, ConfigError> {
    apply_settings(&case.params(base), &setting.settings()?)
}

/// Every setting of `settings` on every case (in parallel), with the features of each case:
/// rows in the order (case, setting).
pub fn run(
    base: &Params,
    cases: &[GradedCase],
    settings: &[Setting],
    what: &str,
) -> Result<Vec<GradedRow>, ConfigError> {
    base.validate()?;
    let feats = features(base, cases)?;
    let h0 = base.vehicle.h0;
    let cases: Vec<(usize, &GradedCase)> = cases.iter().enumerate().collect();
    let settings: Vec<(usize, &Setting)> = settings.iter().enumerate().collect();
    run_rows(
        &cases,
        &settings,
        |(_, case), (_, s)| setting_params(base, case, s),
        what,
        |&(c, case), &(k, _), p, s| GradedRow {
            speed_kmh: case.speed_kmh,
            av_scale: case.av_scale,
            seed: case.seed,
            setting: k,
            ref_a_g_max: feats[c].a_g_max,
            ref_roughness_index: feats[c].roughness_index,
            settings: p.settings_from(base),
            guard_interventions: s.guard_interventions.unwrap_or(0.0),
            ..GradedRow::with_outcome(&Outcome::of(&s, h0))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::graded::gain_box;

    /// Two settings on two cases: rows in order, the features shared per case, and every
    /// row's `settings` re-simulate it bit for bit (as `trainer simulate --set` would).
    #[test]
    fn rows_come_in_order_and_re_simulate_from_their_settings() {
        let base = Params::resonance();
        let b = gain_box();
        let settings = [b[0].clone(), b[41].clone()];
        let cases = [
            GradedCase {
                speed_kmh: 500.0,
                av_scale: 0.0,
                seed: 1,
            },
            GradedCase {
                speed_kmh: 400.0,
                av_scale: 0.1,
                seed: 2,
            },
        ];
        let rows = run(&base, &cases, &settings, "test").unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!((rows[1].setting, rows[2].speed_kmh), (1, 400.0));
        assert_eq!(rows[2].ref_roughness_index, rows[3].ref_roughness_index);
        assert!(rows[2].ref_roughness_index > rows[0].ref_roughness_index);
        for r in &rows {
            let sets: Vec<String> = r.settings.split(' ').map(String::from).collect();
            let p = base.with_overrides(&sets).unwrap();
            let s = maglev_env::Simulation::from_params(&p)
                .unwrap()
                .run_to_end();
            assert_eq!(s.a_v_max.to_bits(), r.a_v_max.to_bits(), "{}", r.settings);
            assert_eq!(s.roughness_index.to_bits(), r.roughness_index.to_bits());
        }
    }
}
