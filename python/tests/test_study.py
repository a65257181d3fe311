"""Parameter studies run locally (`python -m maglev_gym.study`): validation, determinism in any
chunking, resumption, and `trainer database`'s grid as a study (python/studies/database.toml)."""

import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import maglev_gym
from maglev_gym import ConfigError, _core
from maglev_gym.study import (
    RESULT_COLUMNS,
    Study,
    chunk_rows,
    load_study,
    main,
    parse_study,
    run_study,
)

ROOT = Path(__file__).resolve().parents[2]
STUDIES = ROOT / "python" / "studies"

#: A cheap study of 12 passages: 3 vehicles, 4 speeds x 3 gains.
SMALL = {
    "preset": "resonance",
    "overrides": {"train.count": 3},
    "sweep": {
        "train.speed_kmh": {"start": 150, "stop": 600, "step": 150},
        "control.ki": [0.5, 2.28, 10.0],
    },
}


def read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_result_columns_are_the_fields_of_the_core_row():
    (row,) = _core.simulate_batch("resonance", [{"train.count": 3}])
    assert tuple(row) == RESULT_COLUMNS == _core.STUDY_COLUMNS


def test_the_product_in_order_first_key_outermost():
    s = parse_study(SMALL)
    assert s.passages == 12
    assert s.sweep[0][1] == (150.0, 300.0, 450.0, 600.0)
    assert [s.point(i) for i in (0, 1, 3, 11)] == [
        (150.0, 0.5),
        (150.0, 2.28),
        (300.0, 0.5),
        (600.0, 10.0),
    ]
    assert s.overrides_of(4) == {"train.count": 3, "train.speed_kmh": 300.0, "control.ki": 2.28}
    assert s.columns[:4] == ["passage", "train.count", "train.speed_kmh", "control.ki"]
    # Nested tables are the same study.
    nested = parse_study({"overrides": {"train": {"count": 3}}, "sweep": {"train": {"speed_kmh": {"start": 150, "stop": 600, "step": 150}}, "control": {"ki": [0.5, 2.28, 10.0]}}})
    assert nested == s and nested.hash() == s.hash()


def test_rows_are_simulate_and_identical_in_any_chunking(tmp_path):
    s = parse_study(SMALL)
    texts = []
    for size in (1, 5, 12, 100):
        out = tmp_path / f"c{size}.csv"
        r = run_study(s, out, chunk_size=size, progress=False)
        assert r.chunks == math.ceil(12 / size) and r.computed_chunks == r.chunks
        texts.append(out.read_bytes())
    assert all(t == texts[0] for t in texts)
    # Sequential and parallel batches agree too.
    assert chunk_rows(s, 0, 12, parallel=False) == chunk_rows(s, 0, 12, parallel=True)
    rows = read(tmp_path / "c5.csv")
    assert [int(r["passage"]) for r in rows] == list(range(12))
    for i, row in enumerate(rows):
        ref = maglev_gym.simulate("resonance", s.overrides_of(i))
        assert float(row["a_v_max"]) == ref["a_v_max"] and float(row["a_g_max"]) == ref["a_g_max"]
        assert row["status"] == ref["status"] and int(row["steps"]) == ref["steps"]
        assert float(row["train.speed_kmh"]) == s.point(i)[0] and float(row["ki"]) == s.point(i)[1]
        assert float(row["gap_min"]) == ref["gap_min"]
        # repr round-trips: the text gives back the float exactly.
        assert repr(float(row["u_mid_max"])) == row["u_mid_max"]


def test_psd_passages_share_a_profile_and_give_the_rows_of_simulate(tmp_path):
    """Passages on one PSD realisation share its profile inside a batch; rows are those of
    single `simulate` calls, in any chunking."""
    s = parse_study({
        "overrides": {"train.count": 3, "irregularity.kind": "psd", "irregularity.av": 1.5e-7},
        "sweep": {"irregularity.seed": [1, 2], "train.speed_kmh": [120.0, 360.0, 600.0], "control.ki": [0.5, 10.0]},
    })
    texts = []
    for size in (1, 5, 12):
        out = tmp_path / f"psd{size}.csv"
        run_study(s, out, chunk_size=size, progress=False)
        texts.append(out.read_bytes())
    assert texts[0] == texts[1] == texts[2]
    rows = read(tmp_path / "psd12.csv")
    for i, row in enumerate(rows):
        ref = maglev_gym.simulate("resonance", s.overrides_of(i))
        assert (float(row["a_v_max"]), float(row["a_g_max"]), float(row["gap_min"])) == (
            ref["a_v_max"], ref["a_g_max"], ref["gap_min"]
        ), i
    # Different seeds, different guideways.
    assert rows[0]["a_v_max"] != rows[6]["a_v_max"]


def test_a_divergent_passage_is_a_row_with_its_status(tmp_path):
    s = parse_study({"overrides": {"train.count": 3}, "sweep": {"control.law": ["ems", "paper"]}})
    run_study(s, tmp_path / "d.csv", progress=False)
    ems, paper = read(tmp_path / "d.csv")
    assert ems["status"] == "ok" and ems["failure_reason"] == "" and ems["failure_time"] == ""
    assert paper["status"] == "levitation_lost"
    assert float(paper["failure_time"]) > 0 and "gap" in paper["failure_reason"]


def test_a_line_study_sets_its_spans_and_settlement(tmp_path):
    """A study on a line of spans (docs/model.md 2.1): the list keys take lists of numbers in
    ``overrides``; its rows are those of ``simulate`` on the same line, and a settled line
    gives another a_v,max than the same line without settlement."""
    line = {"guideway.spans": 3, "train.count": 2}
    s = parse_study({
        "overrides": {**line, "guideway.settlement": [0.002, 0]},
        "sweep": {"train.speed_kmh": [200, 400]},
    })
    run_study(s, tmp_path / "line.csv", progress=False)
    rows = read(tmp_path / "line.csv")
    for i, row in enumerate(rows):
        ref = maglev_gym.simulate("resonance", s.overrides_of(i))
        assert row["status"] == "ok" and float(row["a_v_max"]) == ref["a_v_max"]
        flat = maglev_gym.simulate("resonance", {**line, "train.speed_kmh": s.point(i)[0]})
        assert flat["a_v_max"] != ref["a_v_max"]
    with pytest.raises(maglev_gym.ConfigError, match="guideway.settlement"):
        parse_study({"overrides": {**line, "guideway.settlement": ["a"]}, "sweep": {"train.speed_kmh": [200]}})


def test_lines_on_other_supports_run_from_python():
    """``guideway.support`` (docs/model.md 2.2) from Python: a continuous two-span beam and
    girders on bearings run ok and differ from the simple spans; a bearing without
    ``elastic`` is refused with its field named."""
    base = {"guideway.spans": 2, "train.count": 3}
    simple = maglev_gym.simulate("resonance", base)
    continuous = maglev_gym.simulate("resonance", {**base, "guideway.support": "continuous"})
    elastic = maglev_gym.simulate(
        "resonance",
        {**base, "guideway.support": "elastic", "guideway.bearing_stiffness": 2e9},
    )
    for s in (simple, continuous, elastic):
        assert s["status"] == "ok"
    assert continuous["u_mid_max"] < simple["u_mid_max"]
    assert elastic["u_mid_max"] != simple["u_mid_max"]
    with pytest.raises(maglev_gym.ConfigError, match="guideway.bearing_stiffness"):
        maglev_gym.simulate("resonance", {**base, "guideway.bearing_stiffness": 1e9})


@pytest.mark.parametrize(
    "data, field, value",
    [
        ({"preset": "nope", "sweep": {"train.count": [1]}}, "preset", "nope"),
        ({"sweep": {}}, "sweep", "{}"),
        ({"sweep": {"train.speed_kmh": []}}, "sweep.train.speed_kmh", "[]"),
        ({"sweep": {"train.bogus": [1]}}, "train.bogus", "1"),
        ({"sweep": {"train.speed_kmh": [300, -5]}}, "train.speed_kmh", "-5"),
        ({"overrides": {"control.law": "pid"}, "sweep": {"train.count": [1]}}, "control.law", "pid"),
        ({"sweep": {"train.count": [1]}, "sweeps": {}}, "sweeps", "{}"),
        ({"overrides": {"train.count": 2}, "sweep": {"train.count": [1]}}, "sweep.train.count", "[1]"),
        ({"sweep": {"train.speed_kmh": {"start": 100, "stop": 50, "step": 10}}}, "sweep.train.speed_kmh.stop", "50"),
        ({"sweep": {"train.speed_kmh": {"start": 100, "stop": 500}}}, "sweep.train.speed_kmh", None),
        ({"sweep": {"train.speed_kmh": [[1, 2]]}}, "sweep.train.speed_kmh[0]", "[1, 2]"),
        ({"sweep": {"train.count": [1]}, "chunk_size": 0}, "chunk_size", "0"),
    ],
)
def test_bad_input_names_the_key_and_the_value(data, field, value):
    with pytest.raises(ConfigError) as e:
        parse_study(data)
    assert isinstance(e.value, ValueError)
    assert e.value.field == field, str(e.value)
    if value is not None:
        assert e.value.value == value, str(e.value)
        assert field in str(e.value) and value in str(e.value)


def test_cli_exit_2_on_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('preset = "resonance"\n[sweep]\n"train.speed_kmh" = [100, 0]\n')
    assert main([str(bad), "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert "train.speed_kmh" in err and "= 0" in err
    assert not (tmp_path / "o.csv").exists()
    broken = tmp_path / "broken.toml"
    broken.write_text("preset = \n")
    assert main([str(broken), "--out", str(tmp_path / "o.csv")]) == 2
    assert "valid TOML" in capsys.readouterr().err
    assert main([str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o.csv")]) == 2
    good = tmp_path / "good.toml"
    good.write_text('[sweep]\n"train.count" = [1]\n')
    assert main([str(good), "--out", str(tmp_path / "o.csv"), "--chunk-size", "0"]) == 2
    # Through the interpreter, as a user runs it.
    p = subprocess.run([sys.executable, "-m", "maglev_gym.study", str(bad), "--out", str(tmp_path / "o.csv")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "train.speed_kmh" in p.stderr and "Traceback" not in p.stderr


def test_stop_and_resume_skips_done_chunks(tmp_path):
    s = parse_study(SMALL)
    whole = tmp_path / "whole.csv"
    run_study(s, whole, chunk_size=2, progress=False)
    out = tmp_path / "o.csv"

    def stop_after_two(k):
        if k == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(s, out, chunk_size=2, progress=False, on_chunk=stop_after_two)
    assert len(read(out)) == 6
    again = run_study(s, out, progress=False)  # the chunk size of the first run is kept
    assert (again.skipped_chunks, again.computed_chunks, again.chunk_size) == (3, 3, 2)
    assert out.read_bytes() == whole.read_bytes()
    done = run_study(s, out, progress=False)
    assert (done.skipped_chunks, done.computed_chunks) == (6, 0)
    assert out.read_bytes() == whole.read_bytes()


def test_out_of_order_chunks_and_a_cut_progress_line(tmp_path):
    """Chunks that finish early wait in the progress file; a crash that cuts its last line
    loses only that line; the resumed CSV has every row once, in order."""
    from maglev_gym.study.sink import _Sink

    s = parse_study(SMALL)
    whole = tmp_path / "whole.csv"
    run_study(s, whole, chunk_size=3, progress=False)
    out = tmp_path / "o.csv"
    sink = _Sink(s, out, 3, restart=False, requested=3)
    sink.add(2, chunk_rows(s, 2, 3))
    sink.add(0, chunk_rows(s, 0, 3))
    sink.add(0, chunk_rows(s, 0, 3))  # a duplicate is not written twice
    sink.close()
    assert len(read(out)) == 3
    progress = Path(str(out) + ".progress")
    progress.write_text(progress.read_text() + '{"chunk":3,"ro')  # cut by a crash
    r = run_study(s, out, progress=False)
    assert (r.skipped_chunks, r.computed_chunks) == (2, 2)
    assert out.read_bytes() == whole.read_bytes()


def test_another_study_or_a_foreign_file_is_refused(tmp_path):
    s = parse_study(SMALL)
    out = tmp_path / "o.csv"
    run_study(s, out, progress=False)
    other = parse_study({**SMALL, "overrides": {"train.count": 2}})
    with pytest.raises(ConfigError, match="another study"):
        run_study(other, out, progress=False)
    r = run_study(other, out, progress=False, restart=True)
    assert r.computed_chunks == r.chunks and read(out)[0]["train.count"] == "2"
    foreign = tmp_path / "foreign.csv"
    foreign.write_text("a,b\n1,2\n")
    with pytest.raises(ConfigError, match="exists without a progress file"):
        run_study(s, foreign, progress=False)
    assert foreign.read_text() == "a,b\n1,2\n"


def test_the_shipped_studies_parse():
    names = sorted(p.name for p in STUDIES.glob("*.toml"))
    assert "database.toml" in names
    for p in STUDIES.glob("*.toml"):
        assert load_study(p).passages > 0
    assert load_study(STUDIES / "psd-10k.toml").passages == 5 * 51 * 40


# --- trainer database's grid as a study --------------------------------------------------------


@pytest.fixture(scope="module")
def database_study(tmp_path_factory):
    study = load_study(STUDIES / "database.toml")
    out = tmp_path_factory.mktemp("db") / "database.csv"
    run_study(study, out, progress=False)
    return study, read(out)


def test_database_study_is_the_trainer_grid(database_study):
    study, rows = database_study
    assert study.passages == len(rows) == 2040
    speeds, kis = (vals for _, vals in study.sweep)
    assert speeds == tuple(float(v) for v in range(100, 601, 10))
    assert kis == tuple(0.25 * j for j in range(1, 41))
    assert all(r["status"] == "ok" for r in rows)
    # A sample against single passages as the trainer configures them (Kp given explicitly,
    # Kp = 2 zeta sqrt(Gamma0 Ki)) through the existing `simulate`.
    gamma0 = (float(rows[0]["kp"]) / (2 * 0.4)) ** 2 / float(rows[0]["ki"])
    for i in range(0, 2040, 97):
        v, ki = study.point(i)
        kp = 2 * 0.4 * math.sqrt(gamma0 * ki)
        assert math.isclose(float(rows[i]["kp"]), kp, rel_tol=1e-12)
        ref = maglev_gym.simulate("resonance", {"train.speed_kmh": v, "control.ki": ki, "control.kp": float(rows[i]["kp"])})
        assert (float(rows[i]["a_v_max"]), float(rows[i]["a_g_max"]), rows[i]["status"]) == (
            ref["a_v_max"], ref["a_g_max"], ref["status"]
        )


def _trainer():
    """The release trainer binary: $MAGLEV_TRAINER, $CARGO_TARGET_DIR/release/trainer or
    target/release/trainer (built by scripts/test-all.sh's `cargo test --release`)."""
    candidates = [os.environ.get("MAGLEV_TRAINER")]
    if os.environ.get("CARGO_TARGET_DIR"):
        candidates.append(os.path.join(os.environ["CARGO_TARGET_DIR"], "release", "trainer"))
    candidates += [str(ROOT / "target" / "release" / "trainer"), shutil.which("trainer")]
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    return None


def test_database_study_agrees_with_trainer_database_row_for_row(database_study, tmp_path):
    trainer = _trainer()
    if trainer is None:
        pytest.skip("no trainer binary (cargo build --release -p maglev-trainer, or set MAGLEV_TRAINER)")
    out = tmp_path / "database.csv"
    subprocess.run([trainer, "database", "--out", str(out)], check=True, capture_output=True)
    theirs = read(out)
    _, ours = database_study
    assert len(theirs) == len(ours) == 2040
    for a, b in zip(ours, theirs):
        assert float(a["train.speed_kmh"]) == float(b["speed_kmh"])
        for k in ("a_v_max", "a_g_max", "kp", "ki"):
            assert float(a[k]) == float(b[k]), (k, a, b)
        assert a["status"] == b["status"]
    meta = json.loads(Path(str(out) + ".meta.json").read_text())
    assert meta["grid"]["zeta"] == 0.4 and meta["seeds"] == [None]


def test_study_is_a_plain_value():
    s = parse_study(SMALL)
    assert Study.from_dict(s.to_dict()) == s


def test_progress_is_a_plain_line_without_tqdm(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm raises ImportError
    s = parse_study(SMALL)
    run_study(s, tmp_path / "p.csv", chunk_size=6, progress=True)
    err = capsys.readouterr().err
    assert "12/12 passages (100.0 %)" in err, err
