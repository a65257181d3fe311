//! Tests of the report on small hand-made inputs.

use super::tables::value;
use super::*;
use crate::results::ModelKind;
use crate::results::ProtocolName;
use crate::studies::paper::evaluation::benchmark::same_a_rst;
use maglev_env::benchmark::Condition;
use maglev_env::benchmark::A_RST;
use std::fmt::Write as _;
use std::fs;

fn write(path: &Path, text: &str) {
    fs::create_dir_all(path.parent().unwrap()).unwrap();
    fs::write(path, text).unwrap();
}

/// 3 speeds x 3 Ki; at 360 km/h no gain gets below 0.10, so 0.05 and 0.10 are infeasible
/// there; at 200 km/h Ki = 10 is not ok and the best ok is 0.06 (infeasible for 0.05).
fn database() -> String {
    let mut s = String::from("speed_kmh,a_v_max,a_g_max,kp,ki,status,extra\n");
    for (v, avs, st10) in [
        (100.0, [0.08, 0.04, 0.02], "ok"),
        (200.0, [0.09, 0.06, 0.01], "levitation_lost"),
        (360.0, [0.50, 0.30, 0.12], "ok"),
    ] {
        for (k, ki) in [0.25_f64, 1.0, 10.0].into_iter().enumerate() {
            let st = if k == 2 { st10 } else { "ok" };
            let kp = 0.8 * (0.5 * ki).sqrt();
            let _ = writeln!(s, "{v},{},{},{kp},{ki},{st},x", avs[k], 0.1 * avs[k]);
        }
    }
    s
}

/// Two methods x two conditions x four a_rst x 4 speeds.
/// `good`: a_v = 0.5 a_rst except one run at 1.5 a_rst (training only) and one not-ok run.
/// `bad`: a_v = 2 a_rst everywhere.
fn neuro_pi() -> String {
    let mut s = String::from("method,condition,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status\n");
    for cond in ["training", "unseen"] {
        let speeds: [f64; 4] = if cond == "training" {
            [100.0, 200.0, 300.0, 360.0]
        } else {
            [105.0, 215.0, 335.0, 365.0]
        };
        for a in A_RST {
            for (i, v) in speeds.into_iter().enumerate() {
                let (ratio, status) = match (cond, i) {
                    ("training", 3) => (1.5, "ok"),
                    (_, 2) => (0.1, "levitation_lost"),
                    _ => (0.5, "ok"),
                };
                let _ = writeln!(
                    s,
                    "good,{cond},{a},{v},0.2,{},{},0.01,{status}",
                    1.0 + i as f64,
                    ratio * a
                );
                let _ = writeln!(s, "bad,{cond},{a},{v},0.1,0.5,{},0.01,ok", 2.0 * a);
            }
        }
    }
    s
}

fn history() -> String {
    let mut s = String::from("t,u_mid,a_mid,gap_1,a_v_1,flux_error_1,gap_2,a_v_2,flux_error_2\n");
    for i in 0..20 {
        let t = i as f64 * 0.01;
        let _ = writeln!(
            s,
            "{t},{},{},0.01,{},0,0.01,{},0",
            1e-3 * t.sin(),
            (10.0 * t).sin(),
            0.1 * (20.0 * t).sin(),
            0.2 * (20.0 * t).cos()
        );
    }
    s
}

fn fig13() -> String {
    let mut s =
        String::from("speed_kmh,kp_target,ki_target,kp_pred,ki_pred,a_v_target,a_v_resim,status\n");
    s += "100,0.24,2.28,0.25,2.00,0.10,0.11,ok\n";
    s += "200,0.24,2.28,0.23,2.50,0.20,0.19,ok\n";
    s += "300,0.24,2.28,0.24,2.28,0.30,9.99,levitation_lost\n";
    s
}

/// Two models x two protocols x 3 test patterns; the BPN's Ki is exact on the paper protocol.
fn fig12() -> String {
    let mut s = String::from(
        "model,protocol,speed_kmh,a_v_max,a_g_max,kp_target,ki_target,kp_pred,ki_pred\n",
    );
    for (model, off) in [("bpn", 0.0), ("mlp", 0.5)] {
        for (protocol, noise) in [("paper", 0.0), ("honest", 0.3)] {
            for (i, ki) in [1.0_f64, 2.0, 4.0].into_iter().enumerate() {
                let kp = 0.16 * ki.sqrt();
                let err = off + noise * i as f64;
                let _ = writeln!(
                    s,
                    "{model},{protocol},{},0.1,0.5,{kp},{ki},{},{}",
                    100.0 * (i + 1) as f64,
                    kp + 0.01 * err,
                    ki + err
                );
            }
        }
    }
    s
}

const METRICS: &str = r#"{"model":"bpn","database":"results/database.csv","protocols":[
    {"protocol":"paper","model":"bpn","rho_kp":0.99,"rho_ki":0.98,"rmse_kp":0.01,
     "rmse_ki":0.2,"n_train":2040,"n_test":1020,"train_seconds":1.5},
    {"protocol":"honest","model":"bpn","rho_kp":0.9,"rho_ki":0.85,"rmse_kp":0.02,
     "rmse_ki":0.3,"n_train":1500,"n_test":540,"train_seconds":1.1}]}"#;

/// Honest first: the report puts the paper protocol first.
const METRICS_MLP: &str = r#"{"model":"mlp","database":"db.csv","protocols":[
    {"protocol":"honest","model":"mlp","rho_kp":0.7,"rho_ki":0.8,"rmse_kp":0.05,
     "rmse_ki":0.5,"n_train":1500,"n_test":540,"train_seconds":2.0},
    {"protocol":"paper","model":"mlp","rho_kp":0.95,"rho_ki":0.97,"rmse_kp":0.01,
     "rmse_ki":0.1,"n_train":2040,"n_test":10,"train_seconds":2.5}]}"#;

fn full_inputs(root: &Path) -> (PathBuf, PathBuf) {
    let results = root.join("results");
    let artifacts = root.join("artifacts");
    write(&results.join("paper/database.csv"), &database());
    write(&results.join("paper/neuro_pi.csv"), &neuro_pi());
    write(&results.join("paper/fig13_check.csv"), &fig13());
    write(&results.join("paper/fig12_predictions.csv"), &fig12());
    write(
        &results.join("paper/histories/resonance_low.csv"),
        &history(),
    );
    write(
        &results.join("paper/histories/resonance_high.csv"),
        &history(),
    );
    write(&artifacts.join("bpn/evaluation.json"), METRICS);
    write(&artifacts.join("mlp/evaluation.json"), METRICS_MLP);
    (results, artifacts)
}

fn row<'a>(s: &'a ReportSummary, cond: Condition, a: f64, m: &str) -> &'a BenchmarkRow {
    s.benchmark
        .iter()
        .find(|b| b.condition == cond && same_a_rst(b.a_rst, a) && b.method == m)
        .unwrap()
}

#[test]
fn full_report_writes_markdown_figures_and_right_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let (results, artifacts) = full_inputs(tmp.path());
    let s = write_report(&results, &artifacts).unwrap();

    let md = fs::read_to_string(results.join(REPORT_FILE)).unwrap();
    assert!(md.starts_with("# "));
    assert!(md.contains("for a_rst = 0.05, 0.10, 0.15 and 0.20 m/s^2: 64 simulation runs"));
    let names = [
        "fig08_mid_span_acceleration.png",
        "fig09_vehicle_acceleration.png",
        "fig10_database_a_g.png",
        "fig11_database_a_v.png",
        "fig12_predicted_vs_target.png",
        "fig13_gains_vs_speed.png",
        "fig14_a_v_check.png",
        "fig15_gains_vs_speed.png",
        "fig16_a_v_vs_speed.png",
        "fig17_a_v_vs_a_rst.png",
    ];
    assert_eq!(s.figures.len(), names.len());
    for n in names {
        let p = results.join("paper").join(n);
        assert!(s.figures.contains(&p), "{n} not in summary");
        let bytes = fs::read(&p).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{n} is not a PNG");
        assert!(
            md.contains(&format!("![paper/{n}](paper/{n})")),
            "{n} not embedded"
        );
    }
    // Fig. 12 has its caption, with the Eq. 27 rho and RMSE of each model and protocol,
    // right under it; nothing is skipped for it.
    let fig12 = "![paper/fig12_predicted_vs_target.png](paper/fig12_predicted_vs_target.png)\n\n\
                 *Fig. 12: predicted against target Kp and Ki on the test patterns";
    assert!(md.contains(fig12), "{md}");
    assert!(
        md.contains("; honest protocol (held-out speeds and gains) 3 patterns: bpn rho "),
        "{md}"
    );
    // bpn's Ki on the paper protocol is exact: rho 1, RMSE 0.
    assert!(md.contains(
        "table: paper protocol (test patterns seen in training) 3 patterns: \
         bpn rho 1.000 / 1.000, RMSE 0.000 / 0.000; mlp"
    ));
    assert!(
        !s.skipped.iter().any(|k| k.contains("fig12")),
        "{:?}",
        s.skipped
    );
    // No temp files left behind.
    for e in fs::read_dir(&results).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "leftover {n}");
    }

    // 2 methods x 2 conditions x 4 a_rst.
    assert_eq!(s.benchmark.len(), 16);
    // training, good: ratios 0.5, 0.5, (not ok), 1.5 -> met 2/4, worst 1.5, mean 2.5/3.
    let g = row(&s, Condition::Training, 0.10, "good");
    assert_eq!((g.n_runs, g.n_met, g.non_ok), (4, 2, 1));
    assert!((g.share_met - 0.5).abs() < 1e-12);
    assert!((g.worst_ratio.unwrap() - 1.5).abs() < 1e-9);
    assert!((g.mean_ratio.unwrap() - 2.5 / 3.0).abs() < 1e-9);
    assert!((g.mean_ki.unwrap() - 2.5).abs() < 1e-12);
    // unseen, good: 0.5, 0.5, (not ok), 0.5 -> 3/4.
    let u = row(&s, Condition::Unseen, 0.05, "good");
    assert_eq!((u.n_met, u.non_ok), (3, 1));
    assert!((u.share_met - 0.75).abs() < 1e-12);
    assert!((u.worst_ratio.unwrap() - 0.5).abs() < 1e-9);
    // bad: never meets, worst 2.
    let b = row(&s, Condition::Training, 0.20, "bad");
    assert_eq!((b.n_met, b.non_ok), (0, 0));
    assert!((b.worst_ratio.unwrap() - 2.0).abs() < 1e-9);
    assert!(
        md.contains("| good | 4 | 2/4 (50%) | 0% | 0.83 | 1.50 | — | — | — | — | — | 2.50 | 1 |"),
        "{md}"
    );

    // The summary serialises.
    serde_json::to_string(&s).unwrap();
}

#[test]
fn full_report_tabulates_infeasibility_metrics_and_the_check() {
    let tmp = tempfile::tempdir().unwrap();
    let (results, artifacts) = full_inputs(tmp.path());
    let s = write_report(&results, &artifacts).unwrap();
    let md = fs::read_to_string(results.join(REPORT_FILE)).unwrap();

    // Infeasible: 0.05 -> 200 (best ok 0.06) and 360 (0.12); 0.10 -> 360; 0.15 -> none.
    let inf = |a: f64| {
        s.infeasible
            .iter()
            .find(|i| same_a_rst(i.a_rst, a))
            .unwrap()
    };
    assert_eq!(inf(0.05).speeds_kmh, vec![200.0, 360.0]);
    assert_eq!(inf(0.05).best_a_v_max, vec![Some(0.06), Some(0.12)]);
    assert_eq!(inf(0.10).speeds_kmh, vec![360.0]);
    assert!(inf(0.15).speeds_kmh.is_empty());
    assert!(
        md.contains("no gain in the trained range can meet a_rst at these speeds: 200, 360 km/h")
    );

    // Metrics: bpn and mlp, each paper then honest; surrogate missing.
    let order: Vec<(ModelKind, ProtocolName)> = s
        .metrics
        .iter()
        .map(|m| (m.model, m.scores.protocol))
        .collect();
    assert_eq!(
        order,
        [
            (ModelKind::Bpn, ProtocolName::Paper),
            (ModelKind::Bpn, ProtocolName::Honest),
            (ModelKind::Mlp, ProtocolName::Paper),
            (ModelKind::Mlp, ProtocolName::Honest)
        ]
    );
    assert_eq!(s.metrics[0].scores.n_test, 1020);
    assert!(md.contains(
        "| model | protocol | rho_kp | rho_ki | rmse_kp | rmse_ki | n_train | n_test | train_seconds |"
    ));
    assert!(
        md.contains("| mlp | honest | 0.7 | 0.8 | 0.05 | 0.5 | 1500 | 540 | 2 |"),
        "{md}"
    );
    assert!(md.contains("surrogate/evaluation.json"));

    // Fig. 13 check: max |dKi| = 0.28; relative a_v error over ok rows: 0.1, 0.05.
    let f = s.fig13.as_ref().unwrap();
    assert_eq!((f.n_rows, f.n_ok), (3, 2));
    assert!((f.max_abs_ki_error.unwrap() - 0.28).abs() < 1e-9);
    assert!((f.max_rel_a_v_error.unwrap() - 0.1).abs() < 1e-9);
    assert!((f.mean_rel_a_v_error.unwrap() - 0.075).abs() < 1e-9);
}

#[test]
fn missing_optional_inputs_are_reported_not_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let results = root.join("results");
    write(&results.join("paper/neuro_pi.csv"), &neuro_pi());
    write(
        &results.join("paper/histories/resonance_high.csv"),
        &history(),
    );
    let s = write_report(&results, &root.join("no-artifacts")).unwrap();
    let md = fs::read_to_string(&s.report).unwrap();
    assert!(s.infeasible.is_empty() && s.metrics.is_empty() && s.fig13.is_none());
    let written: Vec<String> = s
        .figures
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        written,
        [
            "fig08_mid_span_acceleration.png",
            "fig09_vehicle_acceleration.png",
            "fig15_gains_vs_speed.png",
            "fig16_a_v_vs_speed.png",
            "fig17_a_v_vs_a_rst.png"
        ]
    );
    for needle in [
        "fig10_database_a_g.png: missing database.csv",
        "fig12_predicted_vs_target.png: missing fig12_predictions.csv",
        "fig13_gains_vs_speed.png: missing fig13_check.csv",
        "histories/resonance_low.csv",
        "Skipped: database.csv is missing.",
        "Skipped: fig13_check.csv is missing.",
        "artifacts/bpn/evaluation.json",
    ] {
        assert!(md.contains(needle), "report lacks {needle:?}");
        assert!(
            s.skipped.iter().any(|k| k.contains(needle)) || needle.starts_with("Skipped"),
            "summary lacks {needle:?}"
        );
    }
    assert!(!results.join("paper/fig10_database_a_g.png").exists());
}

#[test]
fn metric_values_are_formatted_compactly() {
    assert_eq!(value(1020.0), "1020");
    assert_eq!(value(0.98), "0.98");
    assert_eq!(value(12.3456), "12.35");
    assert_eq!(value(0.000_12), "1.200e-4");
    assert_eq!(value(f64::NAN), "—");
}

#[test]
fn missing_neuro_pi_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let err = write_report(tmp.path(), tmp.path()).unwrap_err();
    assert!(matches!(err, ReportError::MissingInput { .. }));
    assert!(err.is_input());
    assert!(err.to_string().contains("neuro_pi.csv"));
}

#[test]
fn malformed_csv_error_names_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let (results, artifacts) = full_inputs(tmp.path());
    write(
        &results.join("paper/database.csv"),
        "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,abc,0.1,0.2,1,ok\n",
    );
    let err = write_report(&results, &artifacts).unwrap_err();
    assert!(
        matches!(err, ReportError::File(FileError::Csv { .. })),
        "{err:?}"
    );
    assert!(err.to_string().contains("database.csv"), "{err}");

    write(&results.join("paper/database.csv"), &database());
    write(
        &results.join("paper/histories/resonance_low.csv"),
        "t,u_mid,a_mid,a_v_1\n0,0,x,0\n",
    );
    let err = write_report(&results, &artifacts).unwrap_err();
    assert!(err.to_string().contains("resonance_low.csv"), "{err}");

    write(
        &results.join("paper/histories/resonance_low.csv"),
        &history(),
    );
    write(&artifacts.join("bpn/evaluation.json"), "{not json");
    let err = write_report(&results, &artifacts).unwrap_err();
    assert!(matches!(err, ReportError::File(FileError::Json { .. })));
    assert!(err.to_string().contains("evaluation.json"), "{err}");

    write(&artifacts.join("bpn/evaluation.json"), METRICS);
    write(
        &results.join("paper/neuro_pi.csv"),
        "method,condition\nx,training\n",
    );
    let err = write_report(&results, &artifacts).unwrap_err();
    assert!(err.to_string().contains("neuro_pi.csv"), "{err}");
    assert!(err.is_input());
}

/// Every figure drawn from the full inputs draws all its series: no empty panel, no series
/// without a drawable point, no two identical series in a panel (identical ones are merged
/// and the legend says `a = b`). The fixture's two histories are identical, so Fig. 8 shows
/// their difference (all zero) rather than one curve hidden under the other.
#[test]
fn every_figure_draws_all_its_series() {
    let tmp = tempfile::tempdir().unwrap();
    let (results, artifacts) = full_inputs(tmp.path());
    fs::write(results.join("paper/gain_lever.csv"), gain_lever_csv()).unwrap();
    let inputs = Inputs::read(&results, &artifacts).unwrap();
    let mut names = Vec::new();
    for group in figures::FIGURES {
        for (name, fig) in group(&inputs).figures {
            plots::check_series_drawn(&fig).unwrap_or_else(|e| panic!("{name}: {e}"));
            names.push(name);
        }
    }
    for want in [
        "fig08_mid_span_acceleration.png",
        "fig10_database_a_g.png",
        "fig12_predicted_vs_target.png",
        "fig16_a_v_vs_speed.png",
        "fig17_a_v_vs_a_rst.png",
        "fig_gain_lever.png",
    ] {
        assert!(names.contains(&want), "{want} not drawn: {names:?}");
    }
}

/// Two methods with the same a_v,max at every speed are drawn once, labelled `a = b`.
#[test]
fn identical_methods_are_merged_and_labelled() {
    let mut csv = neuro_pi();
    for line in neuro_pi()
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("good,"))
    {
        csv.push_str(&line.replacen("good,", "twin,", 1));
        csv.push('\n');
    }
    let tmp = tempfile::tempdir().unwrap();
    let results = tmp.path().join("results");
    write(&results.join("paper/neuro_pi.csv"), &csv);
    let inputs = Inputs::read(&results, &tmp.path().join("artifacts")).unwrap();
    let fig16 = figures::FIGURES
        .iter()
        .flat_map(|g| g(&inputs).figures)
        .find(|(n, _)| *n == "fig16_a_v_vs_speed.png")
        .unwrap()
        .1;
    plots::check_series_drawn(&fig16).unwrap();
    let labels: Vec<&str> = fig16.panels[0]
        .series
        .iter()
        .map(|s| s.label.as_str())
        .collect();
    assert!(labels.contains(&"good = twin"), "{labels:?}");
}

fn gain_lever_csv() -> String {
    let mut s = String::from(
        "guideway,seed,speed_kmh,kp,ki,status,a_v_max,gap_min_ratio,gap_max_ratio,\
         v_max_used,saturated_fraction,sperling_wz,iso2631_awk_rms\n",
    );
    for (i, ki) in [0.25, 2.28, 10.0].into_iter().enumerate() {
        let a = 0.1 - 0.01 * i as f64;
        let _ = writeln!(s, "smooth,0,360,0.2,{ki},ok,{a},0.8,1.2,50,0,1,0.01");
        let _ = writeln!(
            s,
            "irregular,1,360,0.2,{ki},ok,{},0.6,1.4,80,0,2,0.02",
            2.0 * a
        );
    }
    s
}

/// Every study's section (`results/<study>/<section>`, written by `trainer graded` and
/// `trainer rough`) is in the report the same way, in order, its figure links rebased into
/// its folder; without it the report says which command makes it.
#[test]
fn study_sections_are_included_with_their_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let (results, artifacts) = full_inputs(tmp.path());
    write_report(&results, &artifacts).unwrap();
    let md = fs::read_to_string(results.join(REPORT_FILE)).unwrap();
    assert!(
        md.contains("No `rough/rough.md`: run `trainer rough --bound`"),
        "{md}"
    );
    assert!(md.contains("No `graded/graded.md`: run `trainer graded`"));
    assert!(md.contains("- graded section: missing graded/graded.md"));
    fs::create_dir_all(results.join("rough")).unwrap();
    fs::write(
        results.join("rough").join("rough.md"),
        "## The rough track: test\n\n| speed | bound |\n|---|---|\n| 100 | 0.03 |\n\n![a_v,max](rough.png)\n",
    )
    .unwrap();
    fs::create_dir_all(results.join("graded")).unwrap();
    fs::write(
        results.join("graded").join("graded.md"),
        "## Graded: test\n\n![graded levels](fig20_graded_levels.png)\n",
    )
    .unwrap();
    write_report(&results, &artifacts).unwrap();
    let md = fs::read_to_string(results.join(REPORT_FILE)).unwrap();
    assert!(md.contains("## The rough track: test"), "{md}");
    assert!(md.contains("| 100 | 0.03 |"));
    assert!(md.contains("![a_v,max](rough/rough.png)"));
    assert!(md.contains("![graded levels](graded/fig20_graded_levels.png)"));
    assert!(md.find("## Graded: test") < md.find("## The rough track: test"));
    assert!(!md.contains("graded section: missing"));
}
