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
