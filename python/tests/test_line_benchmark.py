"""The line task's benchmark (``python -m maglev_gym.experiments line``, ``experiments/line.py``):
its passages are the trainer's lines with the task's guard, the study's baselines are read from
its CSV by the study's rules, and infeasible passages are counted, never averaged."""

import csv

import pytest

pytest.importorskip("stable_baselines3")

from maglev_gym import _core  # noqa: E402
from maglev_gym.experiments.evaluate import ConstantPolicy  # noqa: E402
from maglev_gym.experiments.line import (  # noqa: E402
    LINE_SPEEDS,
    _summary,
    line_env_kwargs,
    line_passages,
    trainer_methods,
)


def test_line_passages_ride_the_seeded_line_with_the_guard():
    """A constant policy on one line: one row per speed, the line's seed, the guard's share of
    steps reported (the task runs it), and the same line as ``maglev_gym.simulate`` draws: the
    windowed roughness index of the passage is the configuration's (same rail, same levels)."""
    kwargs = line_env_kwargs()
    action = _core.action_of_gains("lqr", [1e10, 1e6, 100.0])
    rows = line_passages(ConstantPolicy(action), kwargs, [1001])
    assert [r["speed_kmh"] for r in rows] == LINE_SPEEDS
    assert all(r["seed"] == 1001 and r["guard_interventions"] is not None for r in rows)
    assert all(r["status"] == "ok" for r in rows)
    other = line_passages(ConstantPolicy(action), kwargs, [1002])
    assert [r["roughness_index"] for r in rows] != [r["roughness_index"] for r in other]


def _row(part, method, setting, seed, speed, a_v_max, gap_min=0.8, status="ok"):
    return dict(
        part=part, method=method, setting=setting, speed_kmh=speed, seed=seed, level="NaN",
        status=status, a_v_max=a_v_max, gap_min_ratio=gap_min, gap_max_ratio=1.2,
        roughness_index=0.1, changes=0,
    )


def test_the_study_baselines_are_read_by_its_rules(tmp_path):
    """From the trainer's CSV: the per-span schedule's own rows, and per passage the feasible
    constant of least a_v,max (an infeasible constant of lower a_v,max is never chosen); a
    missing schedule row is an error naming it. An infeasible passage counts and stays out of
    the mean."""
    rows = []
    for part, seeds in (("holdout", _core.LINE_HOLDOUT_SEEDS), ("confirmation", _core.LINE_CONFIRMATION_SEEDS)):
        for seed in seeds:
            for v in LINE_SPEEDS:
                rows.append(_row(part, "constant", "a", seed, v, 0.02))
                rows.append(_row(part, "constant", "b", seed, v, 0.01, gap_min=0.2))
                rows.append(_row(part, "constant", "c", seed, v, 0.03))
                rows.append(_row(part, "window lqr", "lqr", seed, v, 0.04))
    path = tmp_path / "schedule.csv"
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    m = trainer_methods(path, "window lqr")
    per = m["trainer: best per-passage choice (hindsight oracle, no guard)"]["holdout"]
    assert all(r["setting"] == "a" and r["a_v_max"] == 0.02 for r in per)
    sched = m["trainer: window lqr (per-span schedule, no guard)"]["holdout"]
    assert len(sched) == len(_core.LINE_HOLDOUT_SEEDS) * len(LINE_SPEEDS)
    s = _summary(per, sched)
    assert s["infeasible"] == 0 and s["meets"] == len(per) and s["ratio"] == pytest.approx(0.5)
    bad = [dict(r, gap_min_ratio=0.1) if i == 0 else r for i, r in enumerate(per)]
    s = _summary(bad, sched)
    assert s["infeasible"] == 1 and s["meets"] == len(per) - 1 and s["ratio"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="window ems"):
        trainer_methods(path, "window ems")


def test_the_line_command_refuses_bad_input(tmp_path, capsys):
    """``experiments line`` exits 2 with the bad value named: a missing schedule CSV and a
    folder that is no trained policy."""
    from pathlib import Path

    from maglev_gym.experiments.cli import main

    study = Path(__file__).resolve().parents[2] / "results" / "line" / "schedule.csv"
    for argv, word in (
        (["line", "--schedule-csv", str(tmp_path / "none.csv")], "none.csv"),
        (["line", "--schedule-csv", str(study), "--policies", str(tmp_path)], "experiment.json"),
    ):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2
        assert word in capsys.readouterr().err
