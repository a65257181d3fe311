import csv
import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from maglev_gym import _core  # noqa: E402
from maglev_gym.experiments import (  # noqa: E402
    CASES,
    CSV_COLUMNS,
    EFFORT_COLUMNS,
    EVALUATION_A_RST,
    evaluation_cases,
    _merge_runs,
    main,
    parse_a_rst,
    summary_table,
)

def test_the_header_and_the_cases_are_the_cores():
    # The lists are exported by the Rust core (maglev_env::benchmark, NeuroPiRow), not copied.
    assert CSV_COLUMNS == list(_core.EXTERNAL_COLUMNS)
    assert CSV_COLUMNS + ["train_seed"] == list(_core.NEURO_PI_COLUMNS)
    # The effort columns, then the track level, the roughness index and the settings text.
    assert CSV_COLUMNS[-3:] == ["av_scale", "roughness_index", "settings"]
    assert CSV_COLUMNS[-3 - len(EFFORT_COLUMNS):-3] == EFFORT_COLUMNS == list(_core.EFFORT_COLUMNS)
    assert EVALUATION_A_RST == list(_core.EVALUATION_A_RST)
    assert _core.DEFAULT_A_RST in EVALUATION_A_RST
    cases = evaluation_cases()
    assert [(c["case"], c["condition"], c["seed"]) for c in cases] == [
        (name, name, seed) for name in _core.CONDITIONS for seed in _core.CASES[name][1]
    ]
    assert [c["seed"] for c in cases if c["case"] == "irregular"] == list(_core.PSD_SEEDS)
    for c in cases:
        assert c["speeds"] == list(_core.CASES[c["case"]][0]) == CASES[c["case"]][0]
    assert cases[0]["speeds"] == list(_core.TRAINING_SPEEDS)
    assert cases[1]["speeds"] == list(_core.UNSEEN_SPEEDS)
    assert cases[2]["speeds"] == list(_core.PSD_SPEEDS)
    assert cases[0]["config"] == {"irregularity.kind": "none"}
    assert cases[-1]["config"] == {
        "irregularity.kind": "psd", "irregularity.seed": _core.PSD_SEEDS[-1], "irregularity.av": _core.PSD_AV
    }


def test_parse_a_rst():
    assert parse_a_rst("0.10") == 0.10
    assert parse_a_rst("0.05:0.20") == (0.05, 0.20)
    for bad in ("x", "0.1:0.2:0.3", "0.1:"):
        with pytest.raises(Exception, match="--a-rst"):
            parse_a_rst(bad)


@pytest.mark.parametrize("algo, mode", [("ppo", "gains"), ("sac", "voltage")])
def test_train_and_evaluate_cli(tmp_path, algo, mode):
    out = tmp_path / algo
    steps = "1024" if algo == "ppo" else "300"
    extra = ["--voltage-limit", "40", "--w-effort", "0.01"] if mode == "voltage" else []
    assert main(["train", "--algo", algo, "--action-mode", mode, "--timesteps", steps,
                 "--a-rst", "0.05:0.20", "--seed", "3", "--out", str(out), "--num-envs", "2",
                 "--no-progress", *extra]) == 0
    meta = json.loads((out / "experiment.json").read_text())
    if mode == "voltage":
        assert (meta["env_kwargs"]["voltage_limit"], meta["env_kwargs"]["w_effort"]) == (40.0, 0.01)
        assert "w_acc" not in meta["env_kwargs"]
    else:
        assert "voltage_limit" not in meta["env_kwargs"] and "w_effort" not in meta["env_kwargs"]
    method = f"rl-{algo}-{mode}"
    assert meta["method"] == method and meta["action_mode"] == mode and meta["seed"] == 3
    assert meta["timesteps"] >= int(steps) and meta["budget"] == {"timesteps": int(steps)}
    assert meta["a_rst"] == [0.05, 0.20] and meta["env_kwargs"]["a_rst"] == [0.05, 0.20]
    assert meta["env_kwargs"]["action_mode"] == mode and meta["train_seconds"] > 0
    assert (out / "model.zip").is_file()
    csv_path = tmp_path / "rows.csv"
    argv = ["evaluate", "--policy", str(out), "--out", str(csv_path)]
    if algo == "sac":  # a subset, to stay fast (the full set runs for ppo)
        argv += ["--conditions", "unseen", "irregular", "--a-rst-values", "0.1", "0.2"]
    assert main(argv) == 0
    assert csv_path.read_text().splitlines()[0] == ",".join(_core.EXTERNAL_COLUMNS)
    with pytest.raises(SystemExit) as err:  # no guard to take off: a clear error, exit 2
        main(["evaluate", "--policy", str(out), "--out", str(tmp_path / "off.csv"), "--guard-off"])
    assert err.value.code == 2
    with csv_path.open() as fh:
        rows = list(csv.DictReader(fh))
    if algo == "ppo":
        assert len(rows) == 4 * (51 + 5 + 2 * 11)
        assert sorted({float(r["a_rst"]) for r in rows}) == [0.05, 0.10, 0.15, 0.20]
    else:
        assert len(rows) == 2 * (5 + 2 * 11)
    assert {r["condition"] for r in rows} <= {"training", "unseen", "irregular"}
    smooth = [r for r in rows if r["seed"] == ""]
    psd = [r for r in rows if r["seed"] != ""]
    assert {r["seed"] for r in psd} == {"1001", "1002"} and len(smooth) + len(psd) == len(rows)
    assert all(r["condition"] == "irregular" for r in psd)
    assert all(r["condition"] != "irregular" for r in smooth)
    for r in rows:
        assert r["method"] == method
        assert r["status"] in ("ok", "levitation_lost", "not_converged")
        ki, kp = float(r["ki"]), float(r["kp"])
        if mode == "voltage":  # the configuration's fixed PI
            assert ki == 2.28 and abs(kp - 0.2444766) < 1e-6, r
        else:
            assert 0.25 <= ki <= 10.0 and kp > 0.0, r
        energy, v_dev = float(r["energy_j"]), float(r["v_rms_dev"])
        assert energy > 0.0 and v_dev >= 0.0, r
        if r["status"] == "ok":
            assert 0.0 < float(r["gap_min_ratio"]) < 2.0, r
        assert 0.0 <= float(r["saturated_fraction"]) <= 1.0, r
        assert r["sperling_wz"] == "" and r["iso2631_awk_rms"] == "", r
    md = csv_path.with_suffix(".md").read_text()
    assert "| case | a_rst | passages | ok | a_v_max <= a_rst |" in md
    if algo == "ppo":
        folder = tmp_path / "bench"
        folder.mkdir()
        (folder / f"{method}-seed3.csv").write_text(csv_path.read_text())
        table = summary_table(folder)
        share = sum(
            r["status"] == "ok" and float(r["a_v_max"]) <= 0.10
            for r in rows if r["condition"] == "training" and float(r["a_rst"]) == 0.10
        ) / 51
        peak = [float(r["a_v_max"]) for r in rows
                if r["condition"] == "training" and r["speed_kmh"] == "360" and r["a_rst"] == "0.1"]
        assert len(peak) == 1
        assert f"| {method} | 3 | {share:.3f} ({share:.3f}..{share:.3f}) " in table, table
        assert f"| {peak[0]:.4f} ({peak[0]:.4f}..{peak[0]:.4f}) |" in table, table


def test_benchmark_runs_json_keeps_the_other_entries():
    old = [dict(method="rl-ppo-gains", seed=0, x=1), dict(method="rl-ppo-voltage", seed=0, x=1)]
    new = [dict(method="rl-ppo-voltage", seed=0, x=2), dict(method="rl-ppo-voltage", seed=1, x=2)]
    assert _merge_runs(old, new) == [
        dict(method="rl-ppo-gains", seed=0, x=1),
        dict(method="rl-ppo-voltage", seed=0, x=2),
        dict(method="rl-ppo-voltage", seed=1, x=2),
    ]


def test_train_ppo_lagrangian_with_the_guard(tmp_path):
    """`train --algo ppo-lag --guard` on the graded task: the env runs with control.guard =
    band, and experiment.json carries the safe-RL figures (the limit, the multiplier's path on
    the episode costs, the cost rate, the violation share)."""
    out = tmp_path / "lag"
    assert main(["train", "--algo", "ppo-lag", "--task", "graded", "--guard", "--timesteps",
                 "1024", "--seed", "1", "--out", str(out), "--num-envs", "2", "--no-progress",
                 "--cost-limit", "0.5", "--lagrange-lr", "0.1"]) == 0
    meta = json.loads((out / "experiment.json").read_text())
    # Guarded policies are methods of their own: their rows stand beside the unguarded ones.
    assert meta["method"] == "rl-ppo-lag-gains-guard"
    assert meta["env_kwargs"]["config"]["control.guard"] == "band"
    lag = meta["lagrangian"]
    assert (lag["cost_limit"], lag["lr"]) == (0.5, 0.1) and lag["multiplier"] >= 0.0
    for u in lag["updates"]:
        assert u["multiplier"] >= 0.0 and u["episode_cost"] >= 0.0
    if lag["updates"]:
        assert lag["cost_rate"] >= 0.0 and 0.0 <= lag["violation_share"] <= 1.0
    # Evaluated with and without its guard: the same passages, the unguarded rows under the
    # method name + "-off", the guard's share recorded with it and not without (no guard).
    rows = {}
    for flag in ([], ["--guard-off"]):
        path = tmp_path / f"rows{len(flag)}.csv"
        assert main(["evaluate", "--policy", str(out), "--out", str(path), "--conditions", "unseen",
                     "--a-rst-values", "0.1", *flag]) == 0
        with path.open() as fh:
            rows[len(flag)] = list(csv.DictReader(fh))
    on, off = rows[0], rows[1]
    assert len(on) == len(off) > 0
    assert {r["method"] for r in on} == {"rl-ppo-lag-gains-guard"}
    assert {r["method"] for r in off} == {"rl-ppo-lag-gains-guard-off"}
    assert all(float(r["guard_interventions"]) >= 0.0 for r in on)
    assert all(r["guard_interventions"] == "" for r in off)


def test_the_benchmark_passes_the_guard_and_the_lagrangian_on():
    """`benchmark --guard --algos ppo-lag` hands each training the guard and ppo-lag's limit."""
    from maglev_gym.experiments.cli import _parser, _train_argv

    args = _parser().parse_args(["benchmark", "--task", "graded", "--guard", "--algos", "ppo-lag",
                                 "sac", "--cost-limit", "2.5", "--ppo-timesteps", "7"])
    lag = _train_argv(args, "ppo-lag", "gains", 0, Path("runs"))
    assert "--guard" in lag and lag[lag.index("--cost-limit") + 1] == "2.5"
    assert lag[lag.index("--timesteps") + 1] == "7"
    sac = _train_argv(args, "sac", "gains", 0, Path("runs"))
    assert "--guard" in sac and "--cost-limit" not in sac
    assert lag[lag.index("--out") + 1] == str(Path("runs") / "rl-ppo-lag-gains-guard-seed0")
    assert sac[sac.index("--out") + 1] == str(Path("runs") / "rl-sac-gains-guard-seed0")
    plain = _train_argv(_parser().parse_args(["benchmark", "--task", "graded"]), "sac", "gains", 1, Path("r"))
    assert plain[plain.index("--out") + 1] == str(Path("r") / "rl-sac-gains-seed1") and "--guard" not in plain


def test_graded_baselines_take_the_guard_and_the_reward_weights(tmp_path, monkeypatch):
    """`graded-baselines --guard --gap-margin 0.6` searches the constants with the guard under
    them and scores the curve returns with that reward (the yardstick of a guarded training);
    without the flags, the task's own options."""
    from maglev_gym import GRADED
    from maglev_gym.experiments import graded

    seen = []
    monkeypatch.setattr(graded, "baselines", lambda kwargs, out: seen.append((kwargs, out)))
    out = tmp_path / "b.json"
    assert main(["graded-baselines", "--guard", "--gap-margin", "0.6", "--out", str(out)]) == 0
    assert main(["graded-baselines", "--out", str(out)]) == 0
    guarded, plain = seen[0][0], seen[1][0]
    assert guarded["gap_margin"] == 0.6 and guarded["config"] == {"control.guard": "band"}
    assert plain["gap_margin"] == GRADED["gap_margin"] and "config" not in plain
    assert seen[0][1] == out
