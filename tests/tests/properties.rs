//! Property-based tests (proptest) of what a user can hand the library:
//!
//! 1. any TOML text, arbitrary or shaped like a configuration, either loads into a valid
//!    configuration or is refused with a `ConfigError` naming a field, never a panic;
//! 2. any list of `section.key = value` overrides, the same;
//! 3. a configuration that loads runs to a status (ok, levitation lost or not converged), with
//!    finite metrics (capped to a short run: at most 3 vehicles, 8 modes, 0.25 s);
//! 4. any environment options either build an environment or are a `ConfigError`, and any
//!    sequence of finite actions keeps every observation finite and inside the observation
//!    space, every reward and statistic finite;
//! 5. (slow) the TOML loader over many more cases, as a fuzz run.
//!
//! A failing case is shrunk by proptest and printed; the seed is fixed per test by proptest's
//! persistence file being off (`failure_persistence: None`) and the default deterministic RNG
//! seeding, so CI runs the same cases every time.

use maglev_env::params::{ConfigError, Override, Overrides, Params, PRESETS, SECTION_KEYS};
use maglev_env::rl::{
    ActionMode, Env, EnvOptions, EpisodeStart, RangeOption, SpeedOption, A_RST, SPEED_KMH, STATS,
};
use maglev_env::{ControlLaw, IrregularityKind, Status};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::Cell;

/// A fixed-seed runner of `cases` cases (the same cases on every run).
fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let seed = *b"maglev-gym reliability, issue 10";
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed))
}

/// Every key of the configuration, with its section.
fn all_keys() -> Vec<(&'static str, &'static str)> {
    SECTION_KEYS
        .iter()
        .flat_map(|(s, keys)| keys.iter().map(move |k| (*s, *k)))
        .collect()
}

/// A float as TOML writes it (`nan`, `inf`, `-inf`, otherwise Rust's round-trip form).
fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:?}")
    }
}

/// Any TOML value: integers and floats of every size and sign (NaN, infinities, zero,
/// subnormals), the words the configuration knows and others, booleans, arrays, tables, dates.
fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|i| i.to_string()),
        (-3i64..2000).prop_map(|i| i.to_string()),
        any::<f64>().prop_map(toml_float),
        (-1e3f64..1e4).prop_map(toml_float),
        (1e-9f64..1e9).prop_map(toml_float),
        prop::sample::select(vec![
            "true",
            "false",
            "\"maglev\"",
            "\"sprung-mass\"",
            "\"moving-force\"",
            "\"ems\"",
            "\"paper\"",
            "\"gap-feedback\"",
            "\"lqr\"",
            "\"psd\"",
            "\"none\"",
            "\"\"",
            "\"\\u00e9\\n\"",
            "[1, 2.5]",
            "[]",
            "{ a = 1 }",
            "1979-05-27T07:32:00Z",
        ])
        .prop_map(String::from),
    ]
}

/// A TOML document shaped like a configuration: sections (real and not) with keys (of that
/// section, another one, or none) and any values.
fn config_text() -> impl Strategy<Value = String> {
    let sections: Vec<&str> = SECTION_KEYS
        .iter()
        .map(|(s, _)| *s)
        .chain(["nosection", "Train"])
        .collect();
    let keys: Vec<&str> = all_keys()
        .into_iter()
        .map(|(_, k)| k)
        .chain(["nokey", "speed"])
        .collect();
    let entries = prop::collection::vec((prop::sample::select(keys), toml_value()), 0..6);
    prop::collection::vec((prop::sample::select(sections), entries), 0..5).prop_map(|doc| {
        let mut text = String::new();
        for (section, entries) in doc {
            text.push_str(&format!("[{section}]\n"));
            for (key, value) in entries {
                text.push_str(&format!("{key} = {value}\n"));
            }
        }
        text
    })
}

/// Any text at all, or text shaped like a configuration, or the latter slightly garbled.
fn any_text() -> impl Strategy<Value = String> {
    prop_oneof![
        ".*",
        config_text(),
        (config_text(), any::<prop::sample::Index>(), ".{0,3}").prop_map(|(t, i, junk)| {
            let mut cut = i.index(t.len() + 1);
            while !t.is_char_boundary(cut) {
                cut -= 1;
            }
            format!("{}{junk}{}", &t[..cut], &t[cut..])
        }),
    ]
}

/// The refusal is a real `ConfigError`: a field and what is allowed are named.
fn named(e: &ConfigError) -> Result<(), TestCaseError> {
    prop_assert!(!e.field.is_empty() && !e.allowed.is_empty(), "{e:?}");
    Ok(())
}

/// `p` capped to a short, cheap run (at most 3 vehicles, 8 modes, 0.25 s and 2000 steps,
/// 64 PSD components over wavelengths of at least 0.5 m), still valid.
fn short(p: &Params) -> Params {
    let mut q = p.clone();
    q.train.count = q.train.count.min(3);
    q.guideway.modes = q.guideway.modes.min(8);
    q.irregularity.components = q.irregularity.components.min(64);
    q.irregularity.omega_max = q.irregularity.omega_max.min(4.0 * std::f64::consts::PI);
    if q.irregularity.omega_min >= q.irregularity.omega_max {
        q.irregularity.omega_min = 0.5 * q.irregularity.omega_max;
    }
    q.solver.dt = q.solver.dt.max(1.25e-4);
    q.solver.t_end = Some(q.t_end().min(0.25));
    q
}

/// A loaded configuration runs to a status with finite metrics (or is refused as a whole).
fn runs_to_a_status(p: &Params) -> Result<(), TestCaseError> {
    let q = short(p);
    prop_assert!(q.validate().is_ok(), "capping broke {q:?}");
    match maglev_env::simulate(&q) {
        Ok(s) => {
            prop_assert!(
                matches!(
                    s.status,
                    Status::Ok | Status::LevitationLost | Status::NotConverged
                ),
                "{s:?}"
            );
            prop_assert!(s.steps <= q.steps(), "{s:?}");
            let metrics = [
                s.a_v_max,
                s.a_g_max,
                s.u_mid_max,
                s.t_end,
                s.mean_iterations,
            ];
            prop_assert!(metrics.iter().all(|x| x.is_finite()), "{s:?}");
            let gaps = [s.gap_min, s.gap_max, s.v_max_used];
            prop_assert!(gaps.iter().flatten().all(|x| x.is_finite()), "{s:?}");
            prop_assert!(s.a_v_max_per_vehicle.iter().all(|x| x.is_finite()));
            prop_assert_eq!(s.status == Status::Ok, s.failure.is_none());
        }
        Err(e) => named(&e)?,
    }
    Ok(())
}

#[test]
fn any_toml_text_loads_or_is_a_config_error_and_a_loaded_one_runs() {
    let loaded = Cell::new(0usize);
    runner(1024)
        .run(&any_text(), |text| {
            match Params::from_toml(&text) {
                Ok(p) => {
                    prop_assert!(p.validate().is_ok());
                    runs_to_a_status(&p)?;
                    loaded.set(loaded.get() + 1);
                }
                Err(e) => named(&e)?,
            }
            Ok(())
        })
        .unwrap();
    // Shaped text loads often enough for the run property to mean something.
    let loaded = loaded.get();
    eprintln!("{loaded} of 1024 texts loaded and ran");
    assert!(loaded >= 80, "only {loaded} of 1024 texts loaded");
}

/// Overrides close to the valid ranges (so that most load): each picked key gets the preset's
/// value times a factor in [1/30, 30] (an integer key: a small integer; a word: a real word or
/// not), or any TOML value at all.
fn overrides() -> impl Strategy<Value = (usize, Vec<(usize, f64, String)>)> {
    let n = all_keys().len();
    let entry = (
        0..n,
        -3.4f64..3.4,
        prop_oneof![3 => Just(String::new()), 1 => toml_value()],
    );
    (0..PRESETS.len(), prop::collection::vec(entry, 0..6))
}

fn override_values(
    preset: &Params,
    entries: &[(usize, f64, String)],
) -> Vec<(String, Option<toml::Value>)> {
    let keys = all_keys();
    let table = toml::Value::try_from(preset).unwrap();
    entries
        .iter()
        .map(|(k, log_factor, raw)| {
            let (section, key) = keys[*k];
            let path = format!("{section}.{key}");
            if !raw.is_empty() {
                let value = format!("v = {raw}")
                    .parse::<toml::Table>()
                    .ok()
                    .and_then(|mut t| t.remove("v"));
                return (path, value);
            }
            let base = table.get(section).and_then(|s| s.get(key));
            let factor = log_factor.exp();
            let value = match base {
                Some(toml::Value::Float(x)) => toml::Value::Float(x * factor),
                Some(toml::Value::Integer(i)) => {
                    toml::Value::Integer(((*i as f64) * factor.min(4.0)).round() as i64)
                }
                Some(toml::Value::String(_)) => {
                    let words = [
                        "maglev",
                        "ems",
                        "paper",
                        "gap-feedback",
                        "lqr",
                        "psd",
                        "none",
                        "x",
                    ];
                    toml::Value::String(words[(factor * 7.0) as usize % words.len()].into())
                }
                // An optional key left derived: set it near a plausible value.
                _ => toml::Value::Float(factor),
            };
            (path, Some(value))
        })
        .collect()
}

#[test]
fn any_overrides_load_or_are_a_config_error_and_a_loaded_one_runs() {
    let loaded = Cell::new(0usize);
    runner(1024)
        .run(&overrides(), |(preset, entries)| {
            let base = Params::preset(PRESETS[preset]).unwrap();
            let values = override_values(&base, &entries);
            match base.with_values(&values) {
                Ok(p) => {
                    prop_assert!(p.validate().is_ok());
                    runs_to_a_status(&p)?;
                    loaded.set(loaded.get() + 1);
                }
                Err(e) => named(&e)?,
            }
            // The same assignments as `--set section.key=value` strings (the CLI's path).
            let sets: Vec<String> = values
                .iter()
                .filter_map(|(k, v)| v.as_ref().map(|v| format!("{k}={v}")))
                .collect();
            if let Err(e) = base.with_overrides(&sets) {
                named(&e)?;
            }
            Ok(())
        })
        .unwrap();
    let loaded = loaded.get();
    eprintln!("{loaded} of 1024 override lists loaded and ran");
    assert!(loaded >= 300, "only {loaded} of 1024 override lists loaded");
}

/// Environment options over their whole shape: laws, action modes, PSD, 1-3 vehicles, a fixed
/// speed or a range (some outside the valid one), control periods (some not multiples of dt),
/// voltage bounds and reward weights of any finite or non-finite value now and then.
fn env_options() -> impl Strategy<Value = EnvOptions> {
    let weird = prop_oneof![
        8 => 0.0f64..20.0,
        1 => Just(f64::NAN),
        1 => Just(-1.0),
        1 => Just(f64::INFINITY),
    ];
    (
        (
            prop::sample::select(vec![
                ControlLaw::Paper,
                ControlLaw::GapFeedback,
                ControlLaw::Ems,
            ]),
            prop::bool::ANY,
            prop::bool::ANY,
            1i64..=3,
            prop_oneof![5 => 1.0f64..700.0, 1 => -10.0f64..3000.0],
            prop_oneof![3 => Just(None), 2 => (0.0f64..300.0).prop_map(Some)],
        ),
        (
            prop_oneof![6 => (1u32..25).prop_map(|k| k as f64 * 1e-3), 1 => 0.0f64..0.05],
            prop_oneof![5 => 0.0f64..1e4, 1 => weird.clone()],
            // a_rst: the accepted [0.001, 2] m/s^2 (A_RST_BOUNDS), or beyond, or weird.
            prop_oneof![5 => 1e-3f64..2.0, 1 => 2.0f64..10.0, 1 => weird.clone()],
            prop_oneof![5 => 0.0f64..10.0, 1 => weird],
        ),
    )
        .prop_map(
            |((law, voltage, psd, count, lo, span), (period, v_limit, a_rst, w_effort))| {
                EnvOptions {
                    law: Some(law),
                    action_mode: if voltage {
                        ActionMode::Voltage
                    } else {
                        ActionMode::Gains
                    },
                    irregularity: Some(if psd {
                        IrregularityKind::Psd
                    } else {
                        IrregularityKind::None
                    }),
                    speed_kmh: Some(match span {
                        None => SpeedOption::Fixed(lo),
                        Some(d) => SpeedOption::Range(lo, lo + d),
                    }),
                    control_period: period,
                    voltage_limit: v_limit,
                    a_rst: RangeOption::Fixed(a_rst),
                    w_effort,
                    config: Some(Overrides(vec![
                        (
                            "train.count".into(),
                            Override::Value(Some(toml::Value::Integer(count))),
                        ),
                        (
                            "guideway.modes".into(),
                            Override::Value(Some(toml::Value::Integer(8))),
                        ),
                        (
                            "irregularity.components".into(),
                            Override::Value(Some(toml::Value::Integer(64))),
                        ),
                    ])),
                    ..EnvOptions::default()
                }
            },
        )
}

/// Any finite action component: mostly in and around [-1, 1], else any finite f32 (huge,
/// tiny, subnormal, zero of either sign).
fn action_component() -> impl Strategy<Value = f32> {
    use prop::num::f32::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    prop_oneof![3 => -1.5f32..1.5, 1 => POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO]
}

#[test]
fn any_finite_actions_keep_observations_finite_and_in_the_space() {
    let built = Cell::new(0usize);
    let terminated = Cell::new(0usize);
    let strategy = (
        env_options(),
        prop::collection::vec(action_component(), 3 * 80),
        any::<u64>(),
        0.0f64..1.0,
    );
    runner(512)
        .run(&strategy, |(options, actions, seed, u)| {
            let env = match Env::new(options) {
                Ok(env) => env,
                Err(e) => return named(&e),
            };
            built.set(built.get() + 1);
            let spec = env.spec();
            let (lo, hi) = spec.draw(&SPEED_KMH).range;
            let mut ep = env.initial();
            let (a_lo, a_hi) = spec.draw(&A_RST).range;
            let start = EpisodeStart {
                seed,
                draws: [lo + u * (hi - lo), a_lo + u * (a_hi - a_lo), u],
            };
            env.reset(&mut ep, start).unwrap();
            let (low, high) = (&spec.observation.low, &spec.observation.high);
            let mut obs = vec![0.0f32; spec.observation.len()];
            let mut stats = [0.0f64; STATS];
            let a = spec.act_dim;
            for action in actions.chunks_exact(a).take(80) {
                let step = env.step(&mut ep, action).unwrap();
                env.observation(&ep, &mut obs);
                env.stats(&ep, &mut stats);
                for (j, x) in obs.iter().enumerate() {
                    prop_assert!(
                        x.is_finite() && *x >= low[j] && *x <= high[j],
                        "observation {} = {} outside [{}, {}]",
                        j,
                        x,
                        low[j],
                        high[j]
                    );
                }
                prop_assert!(step.reward.is_finite() && step.reward <= 0.0, "{:?}", step);
                prop_assert!(stats.iter().all(|s| s.is_finite()), "{:?}", stats);
                if step.terminated {
                    terminated.set(terminated.get() + 1);
                    break;
                }
            }
            Ok(())
        })
        .unwrap();
    let (built, terminated) = (built.get(), terminated.get());
    eprintln!("{built} of 512 option sets built an environment, {terminated} episodes ended");
    assert!(
        built >= 250,
        "only {built} of 512 option sets built an environment"
    );
    assert!(terminated > 0, "no episode ended");
}

/// The TOML loader as a fuzz target: 200,000 texts (arbitrary, configuration-shaped and
/// garbled), loading only (no run).
#[test]
#[ignore = "slow: 200,000 TOML texts through the loader (about 6 s in release)"]
fn fuzz_the_toml_loader() {
    runner(200_000)
        .run(&any_text(), |text| {
            match Params::from_toml(&text) {
                Ok(p) => prop_assert!(p.validate().is_ok()),
                Err(e) => named(&e)?,
            }
            Ok(())
        })
        .unwrap();
}
