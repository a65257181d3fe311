//! The result files' round trips and error messages.

use super::*;
use maglev_env::benchmark::{Condition, NeuroPiRow};

#[test]
fn rows_round_trip_with_typed_status_and_condition() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(NEURO_PI_FILE);
    let rows = vec![NeuroPiRow {
        method: "bpn".into(),
        condition: Condition::Unseen,
        a_rst: 0.1,
        speed_kmh: 355.0,
        kp: 0.2,
        ki: 2.5,
        a_v_max: f64::NAN,
        a_g_max: 1.0,
        status: Status::LevitationLost,
        seed: Some(1001),
        energy_j: Some(19732.5),
        v_rms_dev: Some(6.73),
        saturated_fraction: Some(0.0),
        gap_min_ratio: Some(0.76),
        gap_max_ratio: Some(1.21),
        sperling_wz: None,
        iso2631_awk_rms: None,
        guard_interventions: None,
        av_scale: 1.0,
        roughness_index: Some(2.5),
        settings: "train.speed_kmh=355 control.ki=2.5".into(),
        train_seed: None,
    }];
    write_csv(&path, &rows).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains(",unseen,") && text.contains(",levitation_lost,1001"),
        "{text}"
    );
    let back: Vec<NeuroPiRow> = read_csv(&path).unwrap();
    assert_eq!(back[0].condition, Condition::Unseen);
    assert_eq!(back[0].status, Status::LevitationLost);
    assert!(back[0].a_v_max.is_nan() && !back[0].is_ok());
    assert_eq!(
        (back[0].energy_j, back[0].gap_min_ratio, back[0].sperling_wz),
        (Some(19732.5), Some(0.76), None)
    );
    assert!(text.starts_with(
        "method,condition,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status,seed,energy_j,\
         v_rms_dev,saturated_fraction,gap_min_ratio,gap_max_ratio,sperling_wz,iso2631_awk_rms"
    ));
}

#[test]
fn a_bad_value_names_file_line_column_value_and_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("db.csv");
    std::fs::write(
        &path,
        "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,0.1,0.5,0.08,0.25,ok\n110,0.1,,0.08,0.25,fine\n",
    )
    .unwrap();
    let msg = read_csv::<DatabaseRow>(&path).unwrap_err().to_string();
    for needle in [
        "db.csv",
        "line 3",
        "column `status`",
        "fine",
        "levitation_lost",
    ] {
        assert!(msg.contains(needle), "{needle}: {msg}");
    }
    assert!(matches!(
        read_csv::<DatabaseRow>(&dir.path().join("none.csv")),
        Err(FileError::Missing { .. })
    ));
}

#[test]
fn extra_rows_ignore_other_columns_and_count_as_training() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.csv");
    std::fs::write(
        &path,
        "method,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status,mean_ki\nrl,0.1,360,0.3,3,0.08,2.1,ok,3\n",
    )
    .unwrap();
    let rows: Vec<NeuroPiRow> = read_csv(&path).unwrap();
    let row = &rows[0];
    assert_eq!((row.condition, row.seed), (Condition::Training, None));
    assert!(row.is_ok());
    assert_eq!(row.energy_j, None);
    // The RL evaluation's table: the effort columns, the comfort indices empty.
    std::fs::write(
        &path,
        "method,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status,mean_ki,energy_j,v_rms_dev,\
         saturated_fraction,gap_min_ratio,sperling_wz,iso2631_awk_rms\n\
         rl,0.1,360,0.3,3,0.08,2.1,ok,3,19732.5,6.7,0.0,0.76,,\n",
    )
    .unwrap();
    let rows: Vec<NeuroPiRow> = read_csv(&path).unwrap();
    let row = &rows[0];
    assert_eq!(
        (
            row.energy_j,
            row.v_rms_dev,
            row.gap_min_ratio,
            row.sperling_wz
        ),
        (Some(19732.5), Some(6.7), Some(0.76), None)
    );
}

#[test]
fn meta_path_is_beside_the_database() {
    assert_eq!(
        meta_path(Path::new("results/database.csv")),
        Path::new("results/database.csv.meta.json")
    );
}
