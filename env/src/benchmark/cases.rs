//! The guideway conditions of the benchmark (Section 5.4) and its cases: `training` (the
//! grid's speeds on the smooth guideway), `unseen` (off-grid speeds on the smooth guideway)
//! and `irregular` (the paper's PSD guideway, Eq. 26 as printed, with seeds the database never
//! used).

use std::fmt;

use serde::{Deserialize, Serialize};

use super::{
    parse_range, AV_SCALE_LEVELS, PAPER_SPEEDS, PSD_AV, PSD_SEEDS, PSD_SPEEDS, UNSEEN_SPEEDS,
};
use crate::{IrregularityKind, Params};
use std::collections::BTreeMap;

/// The guideway condition of a neuro-PI case (a table without the column is `training`).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Condition {
    /// The database's speeds on the smooth guideway.
    #[default]
    Training,
    /// Off-grid speeds on the smooth guideway (the database never used them).
    Unseen,
    /// The paper's irregular guideway (Eq. 26 as printed) with seeds the database never used.
    Irregular,
    /// Track quality graded by `irregularity.av_scale` over [`super::AV_SCALE_LEVELS`], on
    /// hold-out seeds (the graded study, `docs/model.md` 5.10; not one of [`Condition::ALL`],
    /// the paper's conditions).
    Graded,
}

impl Condition {
    /// The paper's conditions, in report order.
    pub const ALL: [Condition; 3] = [Condition::Training, Condition::Unseen, Condition::Irregular];

    /// The word used in CSV and the report.
    pub fn as_str(self) -> &'static str {
        match self {
            Condition::Training => "training",
            Condition::Unseen => "unseen",
            Condition::Irregular => "irregular",
            Condition::Graded => "graded",
        }
    }
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One evaluation case: a guideway condition at one speed.
#[derive(Debug, Clone)]
pub struct Case {
    /// The guideway condition.
    pub condition: Condition,
    /// The configuration (irregularity included).
    pub params: Params,
    /// Speed (km/h).
    pub speed_kmh: f64,
}

/// The speeds and guideways of the three conditions.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditions {
    /// Speeds of the `training` condition (km/h).
    pub training_speeds: Vec<f64>,
    /// Speeds of the `unseen` condition (km/h).
    pub unseen_speeds: Vec<f64>,
    /// Speeds of the `irregular` condition (km/h).
    pub psd_speeds: Vec<f64>,
    /// Irregularity seeds of the `irregular` condition, one guideway each.
    pub psd_seeds: Vec<u64>,
    /// Av (m rad) of the `irregular` condition's PSD (Eq. 26).
    pub psd_av: f64,
}

impl Default for Conditions {
    /// The benchmark's: [`PAPER_SPEEDS`], [`UNSEEN_SPEEDS`], [`PSD_SPEEDS`] on the guideways of
    /// [`PSD_SEEDS`] at [`PSD_AV`].
    fn default() -> Conditions {
        let parse = |s| parse_range(s).unwrap_or_default();
        Conditions {
            training_speeds: parse(PAPER_SPEEDS),
            unseen_speeds: parse(UNSEEN_SPEEDS),
            psd_speeds: parse(PSD_SPEEDS),
            psd_seeds: PSD_SEEDS.to_vec(),
            psd_av: PSD_AV,
        }
    }
}

impl Conditions {
    /// The speeds of `condition` (km/h).
    pub fn speeds(&self, condition: Condition) -> &[f64] {
        match condition {
            Condition::Training => &self.training_speeds,
            Condition::Unseen => &self.unseen_speeds,
            Condition::Irregular | Condition::Graded => &self.psd_speeds,
        }
    }

    /// The guideways of `condition`: `None` for the smooth one, else the irregularity seeds.
    pub fn seeds(&self, condition: Condition) -> Vec<Option<u64>> {
        match condition {
            Condition::Training | Condition::Unseen => vec![None],
            Condition::Irregular => self.psd_seeds.iter().map(|&s| Some(s)).collect(),
            // The graded study's hold-out seeds (its cases are `trainer graded`'s).
            Condition::Graded => super::GRADED_SEEDS.iter().map(|&s| Some(s)).collect(),
        }
    }

    /// The cases on `base`: the training speeds, then the unseen speeds, on the smooth
    /// guideway; then, per seed, the PSD speeds on that seed's guideway at amplitude
    /// `psd_av`.
    pub fn cases(&self, base: &Params) -> Vec<Case> {
        let mut smooth = base.clone();
        smooth.irregularity.kind = IrregularityKind::None;
        let mut out: Vec<Case> = self
            .training_speeds
            .iter()
            .map(|&v| Case {
                condition: Condition::Training,
                params: smooth.clone(),
                speed_kmh: v,
            })
            .collect();
        out.extend(self.unseen_speeds.iter().map(|&v| Case {
            condition: Condition::Unseen,
            params: smooth.clone(),
            speed_kmh: v,
        }));
        for &seed in &self.psd_seeds {
            let mut p = base.clone();
            p.irregularity.kind = IrregularityKind::Psd;
            p.irregularity.seed = seed;
            p.irregularity.av = self.psd_av;
            out.extend(self.psd_speeds.iter().map(|&v| Case {
                condition: Condition::Irregular,
                params: p.clone(),
                speed_kmh: v,
            }));
        }
        out
    }
}

/// One guideway of a condition: the speeds run on it, its irregularity seed and track quality,
/// and the configuration overrides that make it from the base configuration (what Python's
/// evaluation reads, `_core.evaluation_cases`, so that it rebuilds none of it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseGuideway {
    /// The condition (the `condition` column of `neuro_pi.csv`).
    pub condition: Condition,
    /// Speeds run on this guideway (km/h).
    pub speeds: Vec<f64>,
    /// Irregularity seed (None: the smooth guideway).
    pub seed: Option<u64>,
    /// Track quality: the factor `irregularity.av_scale` on Av (0 on the smooth guideway, 1 on
    /// `irregular`, each of [`AV_SCALE_LEVELS`] on `graded`).
    pub av_scale: f64,
    /// The overrides (`section.key` -> value) of this guideway.
    pub config: BTreeMap<String, toml::Value>,
}

impl Conditions {
    /// The guideways of `condition`, seeds outer and (on `graded`) levels inner: one entry per
    /// guideway, as [`Conditions::cases`] builds them (and the graded study's hold-out cases).
    pub fn guideways(&self, condition: Condition) -> Vec<CaseGuideway> {
        let levels: &[f64] = if condition == Condition::Graded {
            &AV_SCALE_LEVELS
        } else {
            &[1.0]
        };
        let mut out = Vec::new();
        for seed in self.seeds(condition) {
            for &level in levels {
                let mut config = BTreeMap::new();
                let kind = if seed.is_some() { "psd" } else { "none" };
                config.insert("irregularity.kind".into(), toml::Value::from(kind));
                if let Some(seed) = seed {
                    let seed = i64::try_from(seed).unwrap_or(i64::MAX);
                    config.insert("irregularity.seed".into(), toml::Value::from(seed));
                    config.insert("irregularity.av".into(), toml::Value::from(self.psd_av));
                    if condition == Condition::Graded {
                        config.insert("irregularity.av_scale".into(), toml::Value::from(level));
                    }
                }
                out.push(CaseGuideway {
                    condition,
                    speeds: self.speeds(condition).to_vec(),
                    seed,
                    av_scale: if seed.is_some() { level } else { 0.0 },
                    config,
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_guideways_make_the_cases() {
        let base = Params::preset("resonance").unwrap();
        let c = Conditions::default();
        let cases = c.cases(&base);
        let mut from_guideways = Vec::new();
        for condition in Condition::ALL {
            for g in c.guideways(condition) {
                let pairs: Vec<(&str, toml::Value)> = g
                    .config
                    .iter()
                    .map(|(k, v)| (k.as_str(), v.clone()))
                    .collect();
                let o = crate::params::Overrides::from_values(&pairs);
                let p = crate::params::configure("resonance", Some(&o)).unwrap();
                for &v in &g.speeds {
                    from_guideways.push((condition, v, p.irregularity.clone()));
                }
            }
        }
        assert_eq!(from_guideways.len(), cases.len());
        for (case, (condition, v, irregularity)) in cases.iter().zip(&from_guideways) {
            assert_eq!((case.condition, case.speed_kmh), (*condition, *v));
            assert_eq!(case.params.irregularity, *irregularity);
        }
        // graded: every level of every hold-out seed.
        let graded = c.guideways(Condition::Graded);
        assert_eq!(
            graded.len(),
            super::super::GRADED_SEEDS.len() * AV_SCALE_LEVELS.len()
        );
        assert_eq!(graded[1].av_scale, AV_SCALE_LEVELS[1]);
        assert_eq!(
            graded[1].config["irregularity.av_scale"],
            toml::Value::from(AV_SCALE_LEVELS[1])
        );
    }

    #[test]
    fn the_default_cases_are_the_benchmarks() {
        let c = Conditions::default();
        assert_eq!(c.training_speeds.len(), 51);
        assert_eq!(c.unseen_speeds, [105.0, 255.0, 355.0, 365.0, 595.0]);
        assert_eq!(c.psd_speeds.len(), 11);
        assert_eq!(c.seeds(Condition::Unseen), [None]);
        assert_eq!(c.seeds(Condition::Irregular), [Some(1001), Some(1002)]);
        let cases = c.cases(&Params::resonance());
        assert_eq!(cases.len(), 51 + 5 + 2 * 11);
        let last = &cases[cases.len() - 1];
        assert_eq!(last.condition, Condition::Irregular);
        assert_eq!(last.params.irregularity.kind, IrregularityKind::Psd);
        assert_eq!(
            (last.params.irregularity.seed, last.params.irregularity.av),
            (1002, PSD_AV)
        );
        assert_eq!(cases[0].params.irregularity.kind, IrregularityKind::None);
    }
}
