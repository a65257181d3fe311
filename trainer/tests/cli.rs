//! End-to-end tests of the `trainer` binary.

use std::process::{Command, Output};

fn trainer() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trainer"))
}

/// Run `trainer args` and check that it succeeded.
fn run_ok(args: &[&str]) -> Output {
    let out = trainer().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn simulate_json_has_the_documented_fields() {
    let out = run_ok(&["simulate", "--json", "--set", "train.speed_kmh=300"]);
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is one JSON object");
    for key in [
        "status",
        "a_v_max",
        "a_g_max",
        "u_mid_max",
        "roughness_index",
        "gap_min",
        "gap_max",
        "t_end",
        "steps",
        "mean_iterations",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["status"], "ok");
    assert_eq!(v["steps"], 3960);
}

#[test]
fn simulate_reports_levitation_loss_for_the_paper_law() {
    let out = trainer()
        .args(["simulate", "--json", "--set", "control.law=paper"])
        .output()
        .unwrap();
    // A completed run that lost levitation exits 3 (not 2, bad input) and still prints JSON.
    assert_eq!(out.status.code(), Some(3));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "levitation_lost");
    assert!(v["a_v_max"].as_f64().unwrap().is_finite());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("levitation_lost at t = 0.690 s (vehicle 1)"),
        "{err}"
    );
}

/// The table of a failed run does not contradict its failure row: the gap row covers the
/// steps before the failing one and says so.
#[test]
fn a_failed_run_labels_its_gap_row() {
    let out = trainer()
        .args(["simulate", "--set", "control.law=paper"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("| failure | t = 0.690 s (vehicle 1): gap -0.00002 m left"),
        "{table}"
    );
    assert!(
        table.contains("| gap min / max before the failing step (m) | 0.000028 /"),
        "{table}"
    );
    let ok = run_ok(&["simulate"]);
    assert!(String::from_utf8_lossy(&ok.stdout).contains("| gap min / max (m) | 0.007640 /"));
}

#[test]
fn bad_input_exits_2_with_one_line() {
    for args in [
        vec!["simulate", "--set", "guideway.length=-1"],
        vec!["simulate", "--set", "guideway.modes=0"],
        vec!["simulate", "--set", "control.ki=0"],
        vec!["simulate", "--set", "train.speed_kmh=nan"],
        vec!["simulate", "--set", "nosuch.key=1"],
        vec!["simulate", "--set", "guideway.nosuch=1"],
        vec!["simulate", "--set", "guideway.ei=\"stiff\""],
        vec!["simulate", "--preset", "nope"],
        vec!["simulate", "--config", "/nonexistent.toml"],
        vec!["bpn", "--database", "/nonexistent.csv"],
        vec!["bpn", "--epochs", "0"],
        vec!["neuro-pi", "--a-rst", "-0.1"],
    ] {
        let out = trainer().args(&args).output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
}

#[test]
fn a_bad_database_value_exits_2_naming_column_value_and_allowed() {
    let tmp = tempfile::tempdir().unwrap();
    let db = tmp.path().join("db.csv");
    std::fs::write(
        &db,
        "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,0.1,0.5,0.08,0.25,fine\n",
    )
    .unwrap();
    let out = trainer()
        .args(["bpn", "--database", db.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    for needle in [
        "db.csv",
        "line 2",
        "`status`",
        "`fine`",
        "`levitation_lost`",
    ] {
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

#[test]
fn config_file_and_history() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let cfg = dir.join("run.toml");
    std::fs::write(
        &cfg,
        "[train]\ncount = 3\nspeed_kmh = 250\n[control]\nki = 4.0\n",
    )
    .unwrap();
    let hist = dir.join("h.csv");
    run_ok(&[
        "simulate",
        "--json",
        "--config",
        cfg.to_str().unwrap(),
        "--history",
        hist.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&hist).unwrap();
    let header = text.lines().next().unwrap();
    // t, u_mid, a_mid, roughness_index, then (gap, a_v, flux_error) per vehicle.
    assert_eq!(header.split(',').count(), 4 + 3 * 3);
    assert!(
        header.starts_with("t,u_mid,a_mid,roughness_index,gap_1"),
        "{header}"
    );
}

/// The main job end to end on a tiny grid: database, three models, neuro-PI, report.
#[test]
#[ignore = "slow: trains three networks (run by CI with --include-ignored)"]
fn reproduce_runs_end_to_end_on_a_tiny_grid() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let (results, artifacts) = (dir.join("results"), dir.join("artifacts"));
    let reproduce = || {
        trainer()
            .args([
                "reproduce",
                "--speeds",
                "300,360,420",
                "--kis",
                "0.5:5:1.5",
                "--epochs",
                "20",
                "--graded-speeds",
                "500",
                "--graded-levels",
                "0,0.1",
            ])
            .args([
                "--results",
                results.to_str().unwrap(),
                "--artifacts",
                artifacts.to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    let out = reproduce();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "paper/database.csv",
        "paper/neuro_pi.csv",
        "paper/fig13_check.csv",
        "paper/histories/resonance_low.csv",
        "REPORT.md",
        "paper/fig16_a_v_vs_speed.png",
        "graded/graded.csv",
        "graded/graded.md",
    ] {
        assert!(results.join(f).exists(), "missing {f}");
    }
    for m in ["bpn", "mlp", "surrogate"] {
        assert!(artifacts.join(m).join("config.json").exists());
    }
    let db = std::fs::read_to_string(results.join("paper/database.csv")).unwrap();
    assert_eq!(db.lines().count(), 1 + 3 * 4);
    // A second run reuses the database and puts an external (RL) table beside the methods.
    std::fs::create_dir_all(results.join("rl")).unwrap();
    std::fs::write(
        results.join("rl/policy.csv"),
        "method,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status,mean_ki\nrl-test,0.1,360,0.3,3.0,0.08,2.1,ok,3.0\n",
    )
    .unwrap();
    let again = reproduce();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert!(String::from_utf8_lossy(&again.stderr).contains("reusing"));
    assert!(std::fs::read_to_string(results.join("paper/neuro_pi.csv"))
        .unwrap()
        .contains("rl-test,training,0.1,360"));
    let report = std::fs::read_to_string(results.join("REPORT.md")).unwrap();
    assert!(report.contains("rl-test"));
    // The report stays at the top and links to the paper's figures in their folder.
    assert!(report.contains("![paper/fig16_a_v_vs_speed.png](paper/fig16_a_v_vs_speed.png)"));
    for f in [
        "database.csv",
        "neuro_pi.csv",
        "fig16_a_v_vs_speed.png",
        "histories",
    ] {
        assert!(!results.join(f).exists(), "{f} at the top of results/");
    }
    // A malformed external table is bad input.
    std::fs::write(results.join("rl/policy.csv"), "method,a_rst\nrl-test,abc\n").unwrap();
    assert_eq!(reproduce().status.code(), Some(2));
}

/// In an empty folder every step that lacks its input says which command makes it, exits 2,
/// and writes nothing (`trainer report` used to write `results/paper/histories/` first).
#[test]
fn missing_inputs_name_the_command_that_makes_them_and_nothing_is_written() {
    for (args, needle) in [
        (vec!["bpn"], "make it with `trainer database`"),
        (vec!["mlp"], "make it with `trainer database`"),
        (vec!["neuro-pi"], "make it with `trainer database`"),
        (vec!["report"], "make it with `trainer neuro-pi`"),
    ] {
        let tmp = tempfile::tempdir().unwrap();
        let out = trainer()
            .args(&args)
            .current_dir(tmp.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(err.contains("trainer reproduce"), "{args:?}: {err}");
        let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
        assert!(left.is_empty(), "{args:?} wrote {left:?}");
    }
}

/// Configuration errors: a type error names `section.key`, ranges are in plain notation, and
/// a TOML syntax error keeps the parser's lines (with the caret under the fault).
#[test]
fn configuration_errors_name_the_key_in_plain_numbers_and_keep_toml_lines() {
    let err = |args: &[&str]| {
        let out = trainer().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = err(&["simulate", "--set", "train.speed_kmh=\"abc\""]);
    assert!(
        e.contains("train.speed_kmh = \"abc\": a number, not string \"abc\""),
        "{e}"
    );
    let e = err(&["simulate", "--set", "train.speed_kmh=1e6"]);
    assert!(
        e.contains("train.speed_kmh = 1000000: a finite number in [1, 2000]"),
        "{e}"
    );
    let e = err(&["simulate", "--set", "solver.dt=5"]);
    assert!(e.contains("[0.0000001, 0.1]") && !e.contains("e-7"), "{e}");
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("bad.toml");
    std::fs::write(&file, "[train]\nspeed_kmh = \n").unwrap();
    let e = err(&["simulate", "--config", file.to_str().unwrap()]);
    assert!(e.contains("config file = line 2, column 13"), "{e}");
    assert!(e.lines().count() >= 4, "{e}");
    assert!(
        e.lines()
            .any(|l| l.trim_start().starts_with("2 | speed_kmh =")),
        "{e}"
    );
}

/// Every benchmark number re-simulates with `trainer simulate` and the gains printed in
/// `neuro_pi.csv` (shortest round-trip decimals), bit for bit: a constant pair on the smooth
/// and the irregular guideway, and the model-based reference.
#[test]
fn benchmark_rows_re_simulate_with_trainer_simulate_and_the_printed_gains() {
    use maglev_env::benchmark::Conditions;
    use maglev_trainer::studies::paper::evaluation::neuro_pi::{evaluate, Method};
    use maglev_trainer::studies::paper::neuro_pi::lqr_method;
    let base = maglev_env::Params::resonance();
    let cases = Conditions {
        training_speeds: vec![360.0],
        unseen_speeds: vec![],
        psd_speeds: vec![300.0],
        psd_seeds: vec![1001],
        psd_av: 1.5e-7,
    }
    .cases(&base);
    let methods = vec![
        ("pair".to_string(), Method::Constant(0.2562, 10.0)),
        lqr_method(1e6),
    ];
    let rows = evaluate(&base, &cases, &methods, &[0.1]).unwrap();
    assert_eq!(rows.len(), 4);
    for r in &rows {
        // The row's own `settings` column (the overrides of the base) re-simulates it.
        assert!(r.settings.contains("control."), "{}", r.settings);
        let mut args = vec!["simulate".to_string(), "--json".into()];
        for s in r.settings.split_whitespace() {
            args.extend(["--set".to_string(), s.to_string()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let v: serde_json::Value = serde_json::from_slice(&run_ok(&args).stdout).unwrap();
        assert_eq!(v["status"], "ok", "{r:?}");
        assert_eq!(v["a_v_max"].as_f64(), Some(r.a_v_max), "{args:?}");
        assert_eq!(v["energy_j"].as_f64(), r.energy_j, "{args:?}");
    }
}

/// `trainer graded` end to end on a small grid (one speed, two levels, one database and one
/// hold-out seed, few learning cycles): it writes the rows, the section and the figures, and
/// every method's row re-simulates from its `settings` with `trainer simulate`, bit for bit.
#[test]
fn graded_rows_re_simulate_from_their_settings() {
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("results");
    let artifacts = dir.path().join("artifacts");
    let (r, a) = (results.to_str().unwrap(), artifacts.to_str().unwrap());
    let common = [
        "graded",
        "--results",
        r,
        "--artifacts",
        a,
        "--speeds",
        "500",
        "--levels",
        "0,0.1",
        "--database-seeds",
        "1",
        "--seeds",
        "1001",
        "--epochs",
        "3",
        "--a-rst",
        "0.05,0.2",
    ];
    run_ok(&common);
    for f in [
        "graded.csv",
        "graded.md",
        "graded_levels.csv",
        "graded_goals.csv",
        "graded_risk.csv",
        "graded_margins.json",
        "graded_risk_pairs.csv",
        "fig20_graded_levels.png",
        "fig21_graded_frontier.png",
    ] {
        assert!(results.join("graded").join(f).is_file(), "{f}");
    }
    let text = std::fs::read_to_string(results.join("graded/graded.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (method, settings, a_v, ri) = (
        col("method"),
        col("settings"),
        col("a_v_max"),
        col("roughness_index"),
    );
    let mut seen = std::collections::BTreeSet::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if !seen.insert(cells[method].to_string()) {
            continue;
        }
        let mut args = vec!["simulate".to_string(), "--json".into()];
        for s in cells[settings].split_whitespace() {
            args.extend(["--set".to_string(), s.to_string()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let v: serde_json::Value = serde_json::from_slice(&run_ok(&args).stdout).unwrap();
        let bits = |x: &str| x.parse::<f64>().unwrap().to_bits();
        assert_eq!(
            v["a_v_max"].as_f64().unwrap().to_bits(),
            bits(cells[a_v]),
            "{line}"
        );
        assert_eq!(
            v["roughness_index"].as_f64().unwrap().to_bits(),
            bits(cells[ri]),
            "{line}"
        );
    }
    assert!(
        seen.contains("graded-bpn") && seen.contains("oracle-schedule"),
        "{seen:?}"
    );
    // The tables are reused on a second run with the same configuration.
    let again = run_ok(&common);
    assert!(String::from_utf8_lossy(&again.stderr).contains("reusing"));
}

/// `trainer bound --json`: the documented fields, a positive bound per vehicle no larger than
/// what the passage's own law reached, the train's maximum; bad input exits 2 with one line, a
/// passage that fails exits 3.
#[test]
fn bound_json_has_the_documented_fields_and_exit_codes() {
    let case = [
        "--set",
        "train.count=2",
        "--set",
        "train.speed_kmh=500",
        "--set",
        "irregularity.kind=psd",
        "--set",
        "irregularity.seed=1",
    ];
    let mut args = vec!["bound", "--json", "--rms"];
    args.extend(case);
    let out = run_ok(&args);
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is one JSON object");
    for key in [
        "a_v_max_bound",
        "a_v_rms_bound",
        "vehicles",
        "samples",
        "period_s",
        "solve_seconds",
        "passage_seconds",
        "a_v_max_passage",
        "law",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let vehicles = v["vehicles"].as_array().unwrap();
    assert_eq!(vehicles.len(), 2);
    let mut train = 0.0f64;
    for w in vehicles {
        let b = w["a_v_max_bound"].as_f64().unwrap();
        assert!(
            b >= 0.0 && b <= w["a_v_max_passage"].as_f64().unwrap(),
            "{w}"
        );
        // The free start makes both bounds zero on the (0.3, 1.7) h0 band, to the solvers'
        // tolerances (the QP's is 1e-6 m/s^2 here).
        assert!(w["a_v_rms_bound"].as_f64().unwrap() <= b + 1e-6, "{w}");
        train = train.max(b);
    }
    assert_eq!(v["a_v_max_bound"].as_f64().unwrap(), train);
    // A narrow band (0.1 h0, narrower than the rail's excursions) makes it positive, and
    // still below the passage.
    let mut args = vec!["bound", "--json", "--gap-band", "0.1"];
    args.extend(case);
    let narrow: serde_json::Value =
        serde_json::from_slice(&run_ok(&args).stdout).expect("stdout is one JSON object");
    assert_eq!(narrow["gap_band"].as_f64(), Some(0.1));
    for w in narrow["vehicles"].as_array().unwrap() {
        let b = w["a_v_max_bound"].as_f64().unwrap();
        assert!(
            b > 1e-3 && b <= w["a_v_max_passage"].as_f64().unwrap(),
            "{w}"
        );
    }
    for bad in [
        vec!["bound", "--vehicle", "3"],
        vec!["bound", "--stride", "0"],
        vec!["bound", "--preset", "biggs"],
    ] {
        let mut a = bad.clone();
        a.extend(case);
        let out = trainer().args(&a).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{a:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
    let mut a = vec!["bound", "--set", "control.v_max=21"];
    a.extend(case);
    let out = trainer().args(&a).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("levitation_lost"));
}

/// `trainer rough` on a tiny grid (2 vehicles, one speed, one tuning and one hold-out seed):
/// the tables, the goals and the figure are written, every family has its hold-out row, and
/// the hold-out rows re-simulate from their settings with `trainer simulate`; seeds shared
/// between tuning and hold-out are bad input (exit 2, one line). `simulate --json` with MPC
/// reports its solves and fallbacks.
#[test]
fn rough_runs_on_a_tiny_grid_and_refuses_shared_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("rough");
    let out = out_dir.to_str().unwrap();
    let common = [
        "--set",
        "train.count=2",
        "--speeds",
        "300",
        "--tuning-seeds",
        "1",
        "--seeds",
        "1001",
        "--out",
        out,
    ];
    let mut args = vec!["rough"];
    args.extend(common);
    run_ok(&args);
    for f in [
        "rough.md",
        "rough.csv",
        "rough_tuning.csv",
        "rough_goals.json",
        "rough.png",
    ] {
        assert!(out_dir.join(f).is_file(), "{f}");
    }
    let goals: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("rough_goals.json")).unwrap())
            .unwrap();
    for key in [
        "least_ratio_to_bound",
        "best_causal",
        "ratio_to_feedback",
        "causal_goal_met",
        "mpc_median_solve_us",
        "real_time_goal_met",
    ] {
        assert!(goals.get(key).is_some(), "missing {key}");
    }
    let text = std::fs::read_to_string(out_dir.join("rough.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(text.as_bytes());
    let headers = rows.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let mut families = Vec::new();
    for r in rows.records() {
        let r = r.unwrap();
        families.push(r[col("family")].to_string());
        let mut a = vec![
            "simulate".to_string(),
            "--json".into(),
            "--set".into(),
            "train.count=2".into(),
            "--set".into(),
            "train.speed_kmh=300".into(),
            "--set".into(),
            "irregularity.kind=psd".into(),
            "--set".into(),
            "irregularity.seed=1001".into(),
        ];
        for s in r[col("settings")].split_whitespace() {
            a.push("--set".into());
            a.push(s.into());
        }
        let o = trainer().args(&a).output().unwrap();
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let want: f64 = r[col("a_v_max")].parse().unwrap();
        assert_eq!(
            v["a_v_max"].as_f64().unwrap(),
            want,
            "{}",
            &r[col("settings")]
        );
        assert_eq!(
            v.get("mpc_fallbacks").is_some(),
            r[col("settings")].contains("mpc_horizon"),
            "{v}"
        );
    }
    assert_eq!(
        families,
        ["feedback", "lqr-train", "lqr-map", "mpc", "mpc-map"]
    );
    let bad = trainer()
        .args([
            "rough",
            "--tuning-seeds",
            "1,2",
            "--seeds",
            "2",
            "--out",
            out,
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("--seeds"), "{err}");
}
