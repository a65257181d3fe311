//! The options of the environment `Maglev-v0`: one serde struct, the single list of options.
//!
//! A binding hands the caller's keyword arguments to serde as they are (`pythonize`, a TOML
//! table, ...); [`EnvOptions::default`] gives every default and [`crate::rl::Env::new`]
//! validates, so that an option is spelled here and in the caller's signature only.

use super::draws::{DrawOption, DrawSpec, EpisodeDraw, DRAWS, SPEED_KMH};
pub use super::draws::{AV_SCALE_BOUNDS, A_RST_BOUNDS};
use crate::params::{
    configure, finite_in, ConfigError, ControlLaw, IrregularityKind, Overrides, Params, PRESETS,
};
use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// What the action sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// (Ki, zeta) for the whole train, Kp = 2 zeta sqrt(Gamma0 Ki) (Eq. 10).
    Gains,
    /// One voltage correction per vehicle (V), added to the control law's output.
    Voltage,
}

/// A per-episode quantity (the train speed in km/h, a_rst in m/s^2): fixed, or a
/// `(low, high)` range sampled uniformly per episode by the caller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RangeOption {
    /// Every episode with this value.
    Fixed(f64),
    /// Each episode with a value drawn uniformly from [low, high] by the caller.
    Range(f64, f64),
}

/// The train speed of the episodes (km/h): fixed, or a `(low, high)` range sampled per episode.
pub type SpeedOption = RangeOption;
/// The prescribed car-body acceleration a_rst of the episodes (m/s^2): fixed, or a
/// `(low, high)` range sampled per episode.
pub type ARstOption = RangeOption;

impl RangeOption {
    /// The range (low, high); equal ends for a fixed value.
    pub fn range(self) -> (f64, f64) {
        match self {
            RangeOption::Fixed(v) => (v, v),
            RangeOption::Range(lo, hi) => (lo, hi),
        }
    }
}

impl Serialize for RangeOption {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            RangeOption::Fixed(v) => s.serialize_f64(v),
            RangeOption::Range(lo, hi) => (lo, hi).serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for RangeOption {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct RangeVisitor;
        impl<'de> Visitor<'de> for RangeVisitor {
            type Value = RangeOption;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or a (low, high) range")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RangeOption, E> {
                Ok(RangeOption::Fixed(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RangeOption, E> {
                Ok(RangeOption::Fixed(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RangeOption, E> {
                Ok(RangeOption::Fixed(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RangeOption, A::Error> {
                let lo: f64 = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(0, &self))?;
                let hi: f64 = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(1, &self))?;
                if seq.next_element::<de::IgnoredAny>()?.is_some() {
                    return Err(de::Error::invalid_length(3, &self));
                }
                Ok(RangeOption::Range(lo, hi))
            }
        }
        d.deserialize_any(RangeVisitor)
    }
}

/// The track quality of the episodes, `irregularity.av_scale` (the factor on Av of Eq. 26):
/// fixed, a `(low, high)` range sampled uniformly per episode, or levels of which one is drawn
/// per episode (each value in [`AV_SCALE_BOUNDS`]). Written as a number, a two-element list
/// (a range), or `{levels = [...]}` (any list of another length is also read as levels).
#[derive(Debug, Clone, PartialEq)]
pub enum AvScaleOption {
    /// Every episode with this factor.
    Fixed(f64),
    /// Each episode with a factor drawn uniformly from [low, high] by the caller.
    Range(f64, f64),
    /// Each episode with one of these factors, drawn with equal probability by the caller.
    Levels(Vec<f64>),
}

impl Serialize for AvScaleOption {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match self {
            AvScaleOption::Fixed(v) => s.serialize_f64(*v),
            AvScaleOption::Range(lo, hi) => (lo, hi).serialize(s),
            AvScaleOption::Levels(levels) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("levels", levels)?;
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for AvScaleOption {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct AvVisitor;
        impl<'de> Visitor<'de> for AvVisitor {
            type Value = AvScaleOption;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, a (low, high) range or {levels = [...]}")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<AvScaleOption, E> {
                Ok(AvScaleOption::Fixed(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<AvScaleOption, E> {
                Ok(AvScaleOption::Fixed(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<AvScaleOption, E> {
                Ok(AvScaleOption::Fixed(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<AvScaleOption, A::Error> {
                let mut values = Vec::new();
                while let Some(v) = seq.next_element::<f64>()? {
                    values.push(v);
                }
                Ok(match values[..] {
                    [lo, hi] => AvScaleOption::Range(lo, hi),
                    _ => AvScaleOption::Levels(values),
                })
            }
            fn visit_map<M: de::MapAccess<'de>>(
                self,
                mut map: M,
            ) -> Result<AvScaleOption, M::Error> {
                let mut levels = None;
                while let Some(key) = map.next_key::<String>()? {
                    if key != "levels" {
                        return Err(de::Error::unknown_field(&key, &["levels"]));
                    }
                    levels = Some(map.next_value::<Vec<f64>>()?);
                }
                levels
                    .map(AvScaleOption::Levels)
                    .ok_or_else(|| de::Error::missing_field("levels"))
            }
        }
        d.deserialize_any(AvVisitor)
    }
}

/// The default hand-over (s, [`EnvOptions::hand_over`]).
pub const DEFAULT_HAND_OVER: f64 = 1.0;

/// Every option of `Maglev-v0`, with its default (see the environment's documentation in
/// `python/maglev_gym/env.py` for the formulas).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvOptions {
    /// Preset name: one of [`PRESETS`].
    pub preset: String,
    /// Overrides of the preset (`None`: none).
    pub config: Option<Overrides>,
    /// Train speed v (km/h), fixed or a range; `None`: the configuration's.
    pub speed_kmh: Option<SpeedOption>,
    /// `psd`: a fresh irregularity realisation (Eq. 26) per episode; `none` or `None`: the
    /// configuration's irregularity (smooth in every preset).
    pub irregularity: Option<IrregularityKind>,
    /// Track quality `irregularity.av_scale` (the factor on Av, Eq. 26), fixed, a range or
    /// levels drawn per episode; `None`: the configuration's. It matters on a PSD guideway
    /// only (`irregularity = psd`, or a PSD configuration).
    pub av_scale: Option<AvScaleOption>,
    /// Control law; `None`: the configuration's.
    pub law: Option<ControlLaw>,
    /// Run-in R (m) before each episode's window on an irregular guideway (`train.run_in`:
    /// reset plays it, so the first observation is a train that has been running); `None`:
    /// the configuration's (600 m in every preset); 0: the paper's launch riding the profile.
    pub run_in: Option<f64>,
    /// The hand-over H (s): the policy acts over the last H of the run-in, so that a design
    /// it puts in force has settled by the time the lead vehicle reaches the span (t = 0, where
    /// the measured window starts). Rounded to whole control periods, at most the run-in;
    /// in [0, 10]. Its steps are steps of the episode whose reward counts only the gap (the
    /// w_gap term and a failure: the band or levitation lost); the window's terms start at
    /// t = 0. Nothing to hand over without a run-in (a smooth guideway, `run_in = 0`).
    pub hand_over: f64,
    /// Prescribed car-body acceleration a_rst (m/s^2), fixed or a range sampled per episode
    /// (each value in [`A_RST_BOUNDS`]).
    pub a_rst: ARstOption,
    /// Simulated time per environment step (s), a whole multiple of the Newmark dt.
    pub control_period: f64,
    /// What the action sets.
    pub action_mode: ActionMode,
    /// Bound of the voltage correction of the `voltage` action (V).
    pub voltage_limit: f64,
    /// Weight w_acc of (A_t / a_rst)^2 in the cost.
    pub w_acc: f64,
    /// Weight w_exceed of max(0, A_t / a_rst - 1) in the cost.
    pub w_exceed: f64,
    /// Weight w_effort of the control effort E_t in the cost.
    pub w_effort: f64,
    /// Weight w_peak of the rise of the running peak, (P_t - P_{t-1}) / a_rst with
    /// P_t = max over steps so far of A_t: summed over a passage it is w_peak a_v,max / a_rst.
    pub w_peak: f64,
    /// Weight w_gap of the gap margin used, max(0, (G_t - gap_margin) / (gap_limit -
    /// gap_margin)), G_t the largest |h - h0| / h0 over vehicles and the period's steps.
    pub w_gap: f64,
    /// Where the gap term starts, as a fraction of h0 (in [0, gap_limit)).
    pub gap_margin: f64,
    /// The gap band as a fraction of h0: an episode whose gap leaves (1 - gap_limit,
    /// 1 + gap_limit) h0 fails (the failure penalty, terminated), as a lost levitation does.
    /// 1 (the default): only a lost levitation (the gap leaving (0, 2 h0)); 0.7 is the band
    /// (0.3, 1.7) h0 of the benchmark's feasibility.
    pub gap_limit: f64,
    /// Cap of the cost of one step.
    pub cost_cap: f64,
    /// Penalty of losing levitation (added to cost_cap times the remaining steps).
    pub loss_penalty: f64,
}

impl Default for EnvOptions {
    fn default() -> Self {
        EnvOptions {
            preset: PRESETS[0].to_string(),
            config: None,
            speed_kmh: None,
            irregularity: Some(IrregularityKind::None),
            av_scale: None,
            law: None,
            run_in: None,
            hand_over: DEFAULT_HAND_OVER,
            a_rst: RangeOption::Fixed(crate::benchmark::DEFAULT_A_RST),
            control_period: 0.01,
            action_mode: ActionMode::Gains,
            voltage_limit: 5.0,
            w_acc: 1.0,
            w_exceed: 1.0,
            w_effort: 0.1,
            w_peak: 0.0,
            w_gap: 0.0,
            gap_margin: 0.5,
            gap_limit: 1.0,
            cost_cap: 10.0,
            loss_penalty: 100.0,
        }
    }
}

impl EnvOptions {
    /// The episode configuration: preset, overrides, law and irregularity, validated.
    pub fn params(&self) -> Result<Params, ConfigError> {
        let mut p = configure(&self.preset, self.config.as_ref())?;
        if let Some(law) = self.law {
            p.control.law = law;
        }
        if let Some(run_in) = self.run_in {
            p.train.run_in = run_in;
        }
        if self.irregularity == Some(IrregularityKind::Psd) {
            p.irregularity.kind = IrregularityKind::Psd;
        }
        p.validate()?;
        Ok(p)
    }

    /// What the options ask of `draw`; `base`'s value when not set.
    pub fn draw_option(&self, draw: &EpisodeDraw, base: &Params) -> DrawOption<'_> {
        let range = |r: RangeOption| match r {
            RangeOption::Fixed(v) => DrawOption::Fixed(v),
            RangeOption::Range(lo, hi) => DrawOption::Range(lo, hi),
        };
        match draw.name {
            "speed_kmh" => self
                .speed_kmh
                .map_or(DrawOption::Fixed(base.train.speed_kmh), range),
            "a_rst" => range(self.a_rst),
            "av_scale" => match &self.av_scale {
                None => DrawOption::Fixed(base.irregularity.av_scale),
                Some(AvScaleOption::Fixed(v)) => DrawOption::Fixed(*v),
                Some(AvScaleOption::Range(lo, hi)) => DrawOption::Range(*lo, *hi),
                Some(AvScaleOption::Levels(levels)) => DrawOption::Levels(levels),
            },
            _ => DrawOption::Fixed(f64::NAN),
        }
    }

    /// The draw `draw` of the episodes, checked ([`EpisodeDraw::resolve`]; each end of a
    /// speed range also a valid `train.speed_kmh` of `base`).
    pub fn draw(&self, draw: &EpisodeDraw, base: &Params) -> Result<DrawSpec, ConfigError> {
        let spec = draw.resolve(self.draw_option(draw, base))?;
        if draw.index == SPEED_KMH.index {
            for (name, v) in [
                ("speed_kmh (low)", spec.range.0),
                ("speed_kmh (high)", spec.range.1),
            ] {
                let mut p = base.clone();
                p.train.speed_kmh = v;
                p.validate().map_err(|e| {
                    ConfigError::new(name, v, format!("a valid train.speed_kmh ({})", e.allowed))
                })?;
            }
        }
        Ok(spec)
    }

    /// Every draw of the episodes, in [`DRAWS`] order, checked.
    pub fn draws(&self, base: &Params) -> Result<Vec<DrawSpec>, ConfigError> {
        DRAWS.iter().map(|d| self.draw(d, base)).collect()
    }

    /// The speed range (low, high) in km/h, each end a valid `train.speed_kmh` of `base`.
    pub fn speed_range(&self, base: &Params) -> Result<(f64, f64), ConfigError> {
        Ok(self.draw(&SPEED_KMH, base)?.range)
    }

    /// Environment steps of the hand-over: hand_over / control_period, rounded (checked).
    pub fn hand_over_steps(&self) -> Result<usize, ConfigError> {
        finite_in("hand_over", self.hand_over, 0.0, 10.0)?;
        Ok((self.hand_over / self.control_period).round() as usize)
    }

    /// Newmark steps per environment step: control_period / dt, a whole number.
    pub fn substeps(&self, dt: f64) -> Result<usize, ConfigError> {
        let period = self.control_period;
        finite_in("control_period", period, dt * 0.5, 10.0)?;
        let substeps = (period / dt).round().max(1.0) as usize;
        if ((substeps as f64) * dt - period).abs() > 1e-6 * period.max(dt) {
            return Err(ConfigError::new(
                "control_period",
                period,
                format!("a whole multiple of solver.dt = {dt} s"),
            ));
        }
        Ok(substeps)
    }

    /// Check the reward options and the voltage bound (a_rst: with the draws, [`Self::draws`]).
    pub fn validate_reward(&self) -> Result<(), ConfigError> {
        finite_in("voltage_limit", self.voltage_limit, 0.0, 1e6)?;
        finite_in("w_acc", self.w_acc, 0.0, 1e9)?;
        finite_in("w_exceed", self.w_exceed, 0.0, 1e9)?;
        finite_in("w_effort", self.w_effort, 0.0, 1e9)?;
        finite_in("w_peak", self.w_peak, 0.0, 1e9)?;
        finite_in("w_gap", self.w_gap, 0.0, 1e9)?;
        finite_in("gap_limit", self.gap_limit, 0.05, 1.0)?;
        if !(self.gap_margin.is_finite()
            && self.gap_margin >= 0.0
            && self.gap_margin < self.gap_limit)
        {
            return Err(ConfigError::new(
                "gap_margin",
                self.gap_margin,
                format!(
                    "a number in [0, gap_limit = {}) (a fraction of h0)",
                    self.gap_limit
                ),
            ));
        }
        finite_in("cost_cap", self.cost_cap, 0.0, 1e9)?;
        finite_in("loss_penalty", self.loss_penalty, 0.0, 1e12)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::draws::A_RST;

    fn toml_options(text: &str) -> EnvOptions {
        toml::from_str(text).unwrap()
    }

    impl EnvOptions {
        fn a_rst_range(&self) -> Result<(f64, f64), ConfigError> {
            Ok(self.draw(&A_RST, &Params::resonance())?.range)
        }
    }

    #[test]
    fn defaults_and_toml_form() {
        let o = toml_options("");
        assert_eq!(o, EnvOptions::default());
        let o = toml_options(
            "speed_kmh = [100, 600]\naction_mode = \"voltage\"\nlaw = \"paper\"\n\
             [config]\n\"train.count\" = 3\ncontrol = { ki = 5 }\n",
        );
        assert_eq!(o.speed_kmh, Some(SpeedOption::Range(100.0, 600.0)));
        assert_eq!(o.action_mode, ActionMode::Voltage);
        assert_eq!(o.a_rst, RangeOption::Fixed(0.1));
        let a = toml_options("a_rst = [0.05, 0.2]");
        assert_eq!(a.a_rst, RangeOption::Range(0.05, 0.2));
        assert_eq!(a.a_rst_range().unwrap(), (0.05, 0.2));
        assert_eq!(
            toml_options("a_rst = 0.15").a_rst_range().unwrap(),
            (0.15, 0.15)
        );
        assert!(toml::from_str::<EnvOptions>("a_rst = [0.1]").is_err());
        assert!(toml::from_str::<EnvOptions>("a_rst = [0.1, 0.2, 0.3]").is_err());
        let p = o.params().unwrap();
        assert_eq!((p.train.count, p.control.ki), (3, 5.0));
        assert_eq!(p.control.law, ControlLaw::Paper);
        assert!(toml::from_str::<EnvOptions>("w_acc = \"much\"").is_err());
        assert!(toml::from_str::<EnvOptions>("speed = 3").is_err());
    }

    #[test]
    fn bad_overrides_name_the_field() {
        let bad = |text: &str| toml_options(text).params().unwrap_err().field;
        assert_eq!(bad("[config]\n\"train.cout\" = 6"), "train.cout");
        assert_eq!(bad("[config]\ncount = 6"), "count");
        assert_eq!(bad("[config]\n\"train.count\" = [1, 2]"), "train.count");
        assert_eq!(bad("[config]\ntrain = { count = 0 }"), "train.count");
        assert_eq!(bad("[config]\n\"nosection.x\" = 1"), "section");
        assert_eq!(bad("preset = \"nope\""), "preset");
    }

    #[test]
    fn speed_and_period_checks() {
        let o = EnvOptions {
            speed_kmh: Some(SpeedOption::Range(600.0, 100.0)),
            ..EnvOptions::default()
        };
        let p = o.params().unwrap();
        assert_eq!(o.speed_range(&p).unwrap_err().field, "speed_kmh");
        let o = EnvOptions {
            control_period: 0.0105,
            ..EnvOptions::default()
        };
        assert_eq!(o.substeps(1e-3).unwrap_err().field, "control_period");
        assert_eq!(EnvOptions::default().substeps(1e-3).unwrap(), 10);
    }

    #[test]
    fn a_rst_checks_name_the_field_value_and_range() {
        let bad = |a: RangeOption| {
            EnvOptions {
                a_rst: a,
                ..EnvOptions::default()
            }
            .a_rst_range()
            .unwrap_err()
        };
        let e = bad(RangeOption::Fixed(-1.0));
        assert_eq!((e.field.as_str(), e.value.as_str()), ("a_rst", "-1"));
        assert!(e.allowed.contains("[0.001, 2]"), "{}", e.allowed);
        let e = bad(RangeOption::Range(0.0, 0.2));
        assert_eq!((e.field.as_str(), e.value.as_str()), ("a_rst (low)", "0"));
        let e = bad(RangeOption::Range(0.05, f64::NAN));
        assert_eq!(e.field, "a_rst (high)");
        let e = bad(RangeOption::Range(0.2, 0.05));
        assert_eq!(
            (e.field.as_str(), e.value.as_str()),
            ("a_rst", "(0.2, 0.05)")
        );
        assert!(e.allowed.contains("low <= high"));
        assert_eq!(bad(RangeOption::Fixed(2.5)).field, "a_rst");
    }
}
