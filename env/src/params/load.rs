//! Layered loading: a preset, then a TOML file, then `section.key=value` overrides (or
//! overrides given as values), then validation.

use super::{ConfigError, Params, SECTION_KEYS};

impl Params {
    /// Load a configuration: the preset, then the TOML text `file` (if any), then the
    /// `section.key=value` overrides, then validation.
    pub fn load(preset: &str, file: Option<&str>, sets: &[String]) -> Result<Params, ConfigError> {
        Params::layered(&Params::preset(preset)?, file, sets)
    }

    /// `base`, then the TOML text `file`, then the overrides, then validation.
    fn layered(base: &Params, file: Option<&str>, sets: &[String]) -> Result<Params, ConfigError> {
        let mut table = match toml::Value::try_from(base) {
            Ok(toml::Value::Table(t)) => t,
            _ => {
                return Err(ConfigError::new(
                    "params",
                    "?",
                    "a serialisable configuration",
                ))
            }
        };
        if let Some(text) = file {
            let parsed: toml::Table = text.parse().map_err(|e: toml::de::Error| {
                ConfigError::new("config file", one_line(&e.to_string()), "valid TOML")
            })?;
            for (section, value) in parsed {
                let keys = section_keys(&section)?;
                let toml::Value::Table(entries) = value else {
                    return Err(ConfigError::new(
                        section.clone(),
                        value,
                        "a [section] table",
                    ));
                };
                for (key, v) in entries {
                    set_key(&mut table, &section, keys, &key, v)?;
                }
            }
        }
        for assignment in sets {
            let (path, raw) = assignment.split_once('=').ok_or_else(|| {
                ConfigError::new(
                    "--set",
                    assignment,
                    "section.key=value, e.g. train.speed_kmh=300",
                )
            })?;
            let (section, key) = path.trim().split_once('.').ok_or_else(|| {
                ConfigError::new(
                    "--set",
                    assignment,
                    "section.key=value, e.g. train.speed_kmh=300",
                )
            })?;
            let keys = section_keys(section)?;
            let raw = raw.trim();
            let value = match format!("v = {raw}").parse::<toml::Table>() {
                Ok(mut t) => t
                    .remove("v")
                    .unwrap_or(toml::Value::String(raw.to_string())),
                Err(_) => toml::Value::String(raw.to_string()),
            };
            set_key(&mut table, section, keys, key, value)?;
        }
        let params = Params::from_table(table)?;
        params.validate()?;
        Ok(params)
    }

    /// Deserialize section by section so that type errors name the section and key.
    fn from_table(mut table: toml::Table) -> Result<Params, ConfigError> {
        fn take<T: serde::de::DeserializeOwned>(
            table: &mut toml::Table,
            section: &str,
        ) -> Result<T, ConfigError> {
            let value = table
                .remove(section)
                .unwrap_or(toml::Value::Table(toml::Table::new()));
            value.clone().try_into().map_err(|e: toml::de::Error| {
                let msg = one_line(&e.to_string());
                ConfigError::new(
                    section.to_string(),
                    msg,
                    "the documented type and values (see README)",
                )
            })
        }
        Ok(Params {
            guideway: take(&mut table, "guideway")?,
            vehicle: take(&mut table, "vehicle")?,
            train: take(&mut table, "train")?,
            control: take(&mut table, "control")?,
            irregularity: take(&mut table, "irregularity")?,
            solver: take(&mut table, "solver")?,
        })
    }

    /// Parse with the default preset `resonance` and no overrides.
    pub fn from_toml(text: &str) -> Result<Params, ConfigError> {
        Params::load("resonance", Some(text), &[])
    }

    /// Apply `section.key=value` overrides to an existing configuration, then validate.
    pub fn with_overrides(&self, sets: &[String]) -> Result<Params, ConfigError> {
        Params::layered(self, None, sets)
    }

    /// Apply `(section.key, value)` overrides given as values, in order, then validate. A
    /// value `None` resets one of the optional keys (`control.kp`, `vehicle.p0`,
    /// `solver.t_end`) to derived; tables and arrays are refused.
    pub fn with_values(
        &self,
        values: &[(String, Option<toml::Value>)],
    ) -> Result<Params, ConfigError> {
        let Ok(toml::Value::Table(mut table)) = toml::Value::try_from(self) else {
            return Err(ConfigError::new(
                "params",
                "?",
                "a serialisable configuration",
            ));
        };
        for (path, value) in values {
            let (section, key) = path
                .split_once('.')
                .ok_or_else(|| ConfigError::new(path, "?", "section.key, e.g. train.speed_kmh"))?;
            let keys = section_keys(section)?;
            match value {
                None if DERIVED_KEYS.contains(&path.as_str()) => {
                    if let Some(toml::Value::Table(t)) = table.get_mut(section) {
                        t.remove(key);
                    }
                }
                None => {
                    return Err(ConfigError::new(
                        path,
                        "None",
                        format!(
                            "a value; only {} may be None (derived)",
                            DERIVED_KEYS.join(", ")
                        ),
                    ))
                }
                Some(v @ (toml::Value::Table(_) | toml::Value::Array(_))) => {
                    return Err(ConfigError::new(path, v, "a number, a string or a bool"))
                }
                Some(v) => set_key(&mut table, section, keys, key, v.clone())?,
            }
        }
        let params = Params::from_table(table)?;
        params.validate()?;
        Ok(params)
    }
}

fn section_keys(section: &str) -> Result<&'static [&'static str], ConfigError> {
    SECTION_KEYS
        .iter()
        .find(|(s, _)| *s == section)
        .map(|(_, k)| *k)
        .ok_or_else(|| {
            let names: Vec<&str> = SECTION_KEYS.iter().map(|(s, _)| *s).collect();
            ConfigError::new(
                "section",
                section,
                format!("one of [{}]", names.join("], [")),
            )
        })
}

fn set_key(
    table: &mut toml::Table,
    section: &str,
    keys: &[&str],
    key: &str,
    value: toml::Value,
) -> Result<(), ConfigError> {
    if !keys.contains(&key) {
        return Err(ConfigError::new(
            format!("{section}.{key}"),
            value,
            format!("an existing key of [{section}]: {}", keys.join(", ")),
        ));
    }
    let entry = table
        .entry(section.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(t) = entry {
        // Integers are accepted where a float is expected.
        let value = match (t.get(key), value) {
            (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
            (None, toml::Value::Integer(i))
                if !matches!(
                    key,
                    "modes" | "count" | "components" | "seed" | "max_iterations"
                ) =>
            {
                toml::Value::Float(i as f64)
            }
            (_, v) => v,
        };
        t.insert(key.to_string(), value);
    }
    Ok(())
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Optional keys that an override may reset to "derived" (`None`).
const DERIVED_KEYS: &[&str] = &["control.kp", "vehicle.p0", "solver.t_end"];

#[cfg(test)]
mod tests {
    use super::super::ControlLaw;
    use super::*;

    #[test]
    fn layered_loading_and_errors() {
        let p = Params::load(
            "resonance",
            Some("[train]\nspeed_kmh = 300\n"),
            &["control.ki=5".into()],
        )
        .unwrap();
        assert_eq!(p.train.speed_kmh, 300.0);
        assert_eq!(p.control.ki, 5.0);
        let p = Params::load("resonance", None, &["control.law=paper".into()]).unwrap();
        assert_eq!(p.control.law, ControlLaw::Paper);
        let e = Params::load("resonance", None, &["guideway.length=-1".into()]).unwrap_err();
        assert_eq!(e.field, "guideway.length");
        let e = Params::load("resonance", Some("[guideway]\nlenght = 3\n"), &[]).unwrap_err();
        assert_eq!(e.field, "guideway.lenght");
        let e = Params::load("resonance", Some("[gideway]\nlength = 3\n"), &[]).unwrap_err();
        assert_eq!(e.field, "section");
        let e = Params::load("resonance", None, &["guideway.length=\"abc\"".into()]).unwrap_err();
        assert_eq!(e.field, "guideway");
        let e = Params::load("nope", None, &[]).unwrap_err();
        assert_eq!(e.field, "preset");
        let e = Params::load("resonance", None, &["control.ki=0".into()]).unwrap_err();
        assert_eq!(e.field, "control.ki");
        let e = Params::load("resonance", None, &["guideway.modes=0".into()]).unwrap_err();
        assert_eq!(e.field, "guideway.modes");
        let e = Params::load("resonance", None, &["solver.dt=nan".into()]).unwrap_err();
        assert_eq!(e.field, "solver.dt");
    }

    #[test]
    fn overrides_keep_derived_options() {
        let p = Params::resonance();
        let q = p.with_overrides(&["control.ki=10".into()]).unwrap();
        assert_eq!(q.control.kp, None);
        assert!((q.kp() - 0.512).abs() < 2e-3);
        assert_eq!(q.vehicle.p0, Some(1.28e5));
        let t = Params::tr06().with_overrides(&[]).unwrap();
        assert_eq!(t, Params::tr06());
    }
}
