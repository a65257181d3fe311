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
                // The parser's message points at the line with a caret: keep its lines.
                let msg = e.to_string();
                let at = msg
                    .lines()
                    .next()
                    .and_then(|l| l.split_once(" at "))
                    .map_or("?".to_string(), |(_, at)| at.trim().to_string());
                ConfigError::new(
                    "config file",
                    at,
                    format!("valid TOML:\n{}", msg.trim_end()),
                )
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
            value
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| type_error(section, &value, &e))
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
    /// `solver.t_end`) to derived; a list is taken for the list keys (`guideway.settlement`,
    /// `irregularity.span_scale`) when it holds numbers only, tables are refused.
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
                // The list keys (`guideway.settlement`, `irregularity.span_scale`) take a list
                // of numbers.
                Some(toml::Value::Array(list))
                    if list
                        .iter()
                        .all(|x| matches!(x, toml::Value::Float(_) | toml::Value::Integer(_))) =>
                {
                    let floats = list
                        .iter()
                        .map(|x| match x {
                            toml::Value::Integer(i) => toml::Value::Float(*i as f64),
                            other => other.clone(),
                        })
                        .collect();
                    set_key(&mut table, section, keys, key, toml::Value::Array(floats))?
                }
                Some(v @ (toml::Value::Table(_) | toml::Value::Array(_))) => {
                    return Err(ConfigError::new(
                        path,
                        v,
                        "a number, a string, a bool or a list of numbers",
                    ))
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
                    "modes" | "spans" | "count" | "components" | "seed" | "max_iterations"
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

/// A section that does not deserialize: name `section.key` and its value when serde says
/// which key (`... in `key``), and say what type is expected in words.
fn type_error(section: &str, value: &toml::Value, e: &toml::de::Error) -> ConfigError {
    let msg = one_line(&e.to_string());
    let key = msg
        .rsplit_once(" in `")
        .and_then(|(_, k)| k.strip_suffix('`'))
        .map(str::to_string);
    let given = key
        .as_deref()
        .and_then(|k| value.get(k))
        .map_or_else(|| "?".to_string(), |v| v.to_string());
    let allowed = match msg.split_once("expected ") {
        Some((_, want)) => {
            let want = want.split(" in `").next().unwrap_or(want).trim();
            let words = match want {
                "f64" | "f32" => "a number".to_string(),
                "usize" | "u64" | "u32" | "u16" | "u8" => "a non-negative integer".to_string(),
                "a boolean" | "bool" => "true or false".to_string(),
                other => other.to_string(),
            };
            match msg
                .strip_prefix("invalid type: ")
                .and_then(|m| m.split_once(", expected"))
            {
                Some((found, _)) => format!("{words}, not {found}"),
                None => words,
            }
        }
        None => format!("the documented type and values (see docs/cli.md): {msg}"),
    };
    match key {
        Some(k) => ConfigError::new(format!("{section}.{k}"), given, allowed),
        None => ConfigError::new(section.to_string(), msg, allowed),
    }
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

    /// A line from the command line and from values: the integer key `guideway.spans`, the
    /// list keys as lists of numbers (integers taken as floats); a list of strings is refused.
    #[test]
    fn a_line_is_set_by_keys_and_lists() {
        let sets = [
            "guideway.spans=3".to_string(),
            "guideway.settlement=[0.001, 0]".to_string(),
            "irregularity.span_scale=[1, 0.1, 0.3]".to_string(),
        ];
        let p = Params::load("resonance", None, &sets).unwrap();
        assert_eq!(p.guideway.spans, 3);
        assert_eq!(p.guideway.settlement, vec![0.001, 0.0]);
        assert_eq!(p.irregularity.span_scale, vec![1.0, 0.1, 0.3]);
        let list = |xs: Vec<toml::Value>| Some(toml::Value::Array(xs));
        let q = Params::resonance()
            .with_values(&[
                ("guideway.spans".into(), Some(toml::Value::Integer(2))),
                (
                    "guideway.settlement".into(),
                    list(vec![toml::Value::Integer(0)]),
                ),
            ])
            .unwrap();
        assert_eq!((q.guideway.spans, q.guideway.settlement), (2, vec![0.0]));
        let e = Params::resonance()
            .with_values(&[(
                "guideway.settlement".into(),
                list(vec![toml::Value::String("a".into())]),
            )])
            .unwrap_err();
        assert_eq!(e.field, "guideway.settlement");
        let e = Params::load("resonance", None, &["guideway.spans=2".into()])
            .and_then(|p| p.with_overrides(&["guideway.settlement=[0.001, 0.002]".into()]))
            .unwrap_err();
        assert_eq!(e.field, "guideway.settlement");
    }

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
        assert_eq!(e.field, "guideway.length");
        assert_eq!(e.value, "\"abc\"");
        assert_eq!(e.allowed, "a number, not string \"abc\"");
        let e = Params::load("resonance", None, &["guideway.modes=2.5".into()]).unwrap_err();
        assert_eq!(e.field, "guideway.modes");
        assert!(e.allowed.starts_with("a non-negative integer"), "{e}");
        let e = Params::load("resonance", Some("[train]\nspeed_kmh = \n"), &[]).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.value.as_str()),
            ("config file", "line 2, column 13")
        );
        let lines: Vec<&str> = e.allowed.lines().collect();
        assert!(lines.len() >= 4, "{e}");
        assert!(
            lines
                .iter()
                .any(|l| l.trim_start().starts_with("2 | speed_kmh =")),
            "{e}"
        );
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
