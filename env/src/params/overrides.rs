//! Overrides of a configuration with the keys of the TOML file: what a binding's keyword
//! arguments, an environment's `config` option or a study's passage give, applied to a preset
//! by [`configure`].

use super::{ConfigError, Params};
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::fmt;

/// One configuration override: a value, `None` (an optional key back to derived), or, under
/// a section name, a table of values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Override {
    /// `{"train": {"count": 6}}`: the keys of one section.
    Section(BTreeMap<String, Option<toml::Value>>),
    /// `{"train.count": 6}`: one value.
    Value(Option<toml::Value>),
}

/// Overrides of the configuration with the keys of the TOML file, flat (`{"train.count": 6}`)
/// or nested (`{"train": {"count": 6}}`), applied in the order given.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides(pub Vec<(String, Override)>);

impl Overrides {
    /// Overrides that set each `section.key` to a value, in order.
    pub fn from_values(pairs: &[(&str, toml::Value)]) -> Overrides {
        Overrides(
            pairs
                .iter()
                .map(|(k, v)| (k.to_string(), Override::Value(Some(v.clone()))))
                .collect(),
        )
    }

    /// The `(section.key, value)` assignments, in order ([`Params::with_values`]).
    pub fn assignments(&self) -> Result<Vec<(String, Option<toml::Value>)>, ConfigError> {
        let mut out = Vec::new();
        for (key, value) in &self.0 {
            match (key.contains('.'), value) {
                (true, Override::Value(v)) => out.push((key.clone(), v.clone())),
                (false, Override::Section(entries)) => out.extend(
                    entries
                        .iter()
                        .map(|(k, v)| (format!("{key}.{k}"), v.clone())),
                ),
                (true, Override::Section(_)) => {
                    return Err(ConfigError::new(
                        key,
                        "a table",
                        "a value: a nested table must be named by a section",
                    ))
                }
                (false, Override::Value(v)) => {
                    return Err(ConfigError::new(
                        key,
                        v.as_ref().map_or("None".to_string(), |v| v.to_string()),
                        "\"section.key\" or a section table \
                         (e.g. {\"train.count\": 6} or {\"train\": {\"count\": 6}})",
                    ))
                }
            }
        }
        Ok(out)
    }
}

impl Serialize for Overrides {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Overrides {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct OverridesVisitor;
        impl<'de> Visitor<'de> for OverridesVisitor {
            type Value = Overrides;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a mapping like {\"train.count\": 6} or {\"train\": {\"count\": 6}}")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Overrides, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    out.push(entry);
                }
                Ok(Overrides(out))
            }
        }
        d.deserialize_map(OverridesVisitor)
    }
}

/// The configuration `preset` with the overrides `config`, validated.
pub fn configure(preset: &str, config: Option<&Overrides>) -> Result<Params, ConfigError> {
    let values = match config {
        Some(o) => o.assignments()?,
        None => Vec::new(),
    };
    Params::preset(preset)?.with_values(&values)
}

impl Params {
    /// The `section.key=value` overrides, space-separated, that turn `base` into this
    /// configuration (`base.with_overrides` of them gives it back, bit for bit: floats are
    /// written in Rust's shortest round-trip form, whole numbers below 1e15 without a
    /// fraction, larger ones in exponent form). Sections and keys in file order; a key
    /// that `base` sets and this one leaves derived (`control.kp` None) is written as the
    /// value it derives to.
    pub fn settings_from(&self, base: &Params) -> String {
        let (Ok(toml::Value::Table(mine)), Ok(toml::Value::Table(theirs))) =
            (toml::Value::try_from(self), toml::Value::try_from(base))
        else {
            return String::new();
        };
        let mut out: Vec<String> = Vec::new();
        for (section, keys) in super::SECTION_KEYS.iter() {
            let (Some(toml::Value::Table(a)), Some(toml::Value::Table(b))) =
                (mine.get(*section), theirs.get(*section))
            else {
                continue;
            };
            for key in *keys {
                let value = match (a.get(*key), b.get(*key)) {
                    (Some(x), y) if Some(x) != y => x.clone(),
                    (None, Some(_)) if *section == "control" && *key == "kp" => {
                        toml::Value::Float(self.kp())
                    }
                    _ => continue,
                };
                out.push(format!("{section}.{key}={}", setting_text(&value)));
            }
        }
        out.join(" ")
    }
}

/// A value as `--set` text that parses back to the same value.
fn setting_text(value: &toml::Value) -> String {
    match value {
        toml::Value::Float(x) if x.fract() == 0.0 && x.abs() < 1e15 => format!("{x}"),
        toml::Value::Float(x) if x.is_finite() && x.abs() >= 1e15 => format!("{x:e}"),
        toml::Value::Float(x) => format!("{x}"),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod settings_tests {
    use super::*;

    /// Every difference is written, and the text configures the same bits back: speeds,
    /// seeds, strings, small and huge floats, a derived key made explicit.
    #[test]
    fn settings_re_create_the_configuration() {
        let base = Params::resonance();
        let mut p = base.clone();
        p.train.speed_kmh = 255.0;
        p.control.law = crate::ControlLaw::Lqr;
        p.control.lqr_body_weight = 1e10 * 1.000_000_1;
        p.control.kp = Some(0.1 + 0.2);
        p.irregularity.kind = crate::IrregularityKind::Psd;
        p.irregularity.seed = 1001;
        p.irregularity.av_scale = 0.03;
        p.irregularity.av = 1.5e-7 / 3.0;
        p.vehicle.kv = 3e16;
        let text = p.settings_from(&base);
        assert!(
            text.starts_with("vehicle.kv=3e16 train.speed_kmh=255 control.law=lqr"),
            "{text}"
        );
        let back = base.with_overrides(&text.split(' ').map(String::from).collect::<Vec<_>>());
        assert_eq!(back.unwrap(), p);
        assert_eq!(base.settings_from(&base), "");
        let mut q = base.clone();
        q.control.kp = Some(0.5);
        let text = base.settings_from(&q);
        assert_eq!(text, format!("control.kp={}", base.kp()));
    }
}
