"""Studies and RLlib on a real local Ray instance (`ray.init(num_cpus=2)`, no mocks). Skipped
when Ray is not installed (the `ray` extra: pip install "./python[ray]")."""

import csv
import json
from pathlib import Path

import pytest

ray = pytest.importorskip("ray", reason='Ray is not installed: pip install "./python[ray]"')

from maglev_gym.study import FAIL_ONCE_ENV, main, parse_study, run_study  # noqa: E402

#: 36 cheap passages: 3 vehicles, 6 speeds x 3 gains x 2 laws (the `paper` law loses
#: levitation: failed rows are part of the comparison).
STUDY = {
    "preset": "resonance",
    "overrides": {"train.count": 3},
    "sweep": {
        "control.law": ["ems", "paper"],
        "train.speed_kmh": {"start": 100, "stop": 600, "step": 100},
        "control.ki": [0.5, 2.28, 10.0],
    },
}


@pytest.fixture(scope="module")
def local_ray():
    if ray.is_initialized():
        ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def local_rows(tmp_path_factory):
    """The study run locally (rayon, one chunk): the reference bytes."""
    out = tmp_path_factory.mktemp("local") / "local.csv"
    run_study(parse_study(STUDY), out, chunk_size=36, progress=False)
    return out.read_bytes()


def test_ray_study_gives_the_local_rows(local_ray, local_rows, tmp_path):
    study = parse_study(STUDY)
    assert study.passages == 36
    for size in (5, 12):
        out = tmp_path / f"ray{size}.csv"
        r = run_study(study, out, use_ray=True, chunk_size=size, progress=False)
        assert r.mode == "ray" and r.computed_chunks == r.chunks
        assert out.read_bytes() == local_rows
    rows = list(csv.DictReader(open(tmp_path / "ray5.csv")))
    assert {r["status"] for r in rows} == {"ok", "levitation_lost"}


def test_a_killed_worker_is_retried_and_every_row_is_there_once(local_ray, local_rows, tmp_path, monkeypatch):
    marker = tmp_path / "killed"
    monkeypatch.setenv(FAIL_ONCE_ENV, f"3:{marker}")
    out = tmp_path / "retry.csv"
    r = run_study(parse_study(STUDY), out, use_ray=True, chunk_size=4, progress=False)
    # The task of chunk 3 really killed its worker on its first attempt ...
    assert marker.is_file() and "chunk 3 killed its worker" in marker.read_text()
    # ... and Ray ran it again: the study is complete, each passage once, in order.
    assert r.computed_chunks == r.chunks == 9
    rows = list(csv.DictReader(open(out)))
    assert [int(x["passage"]) for x in rows] == list(range(36))
    assert out.read_bytes() == local_rows
    progress = [json.loads(line) for line in Path(str(out) + ".progress").read_text().splitlines()]
    assert sorted(p["chunk"] for p in progress if "end" in p and "chunk" in p) == list(range(9))


def test_without_retries_the_killed_worker_fails_the_study(local_ray, tmp_path, monkeypatch):
    """The retry test above can fail: with no retries the same kill is an error, and the
    chunks done before it stay recorded for a rerun."""
    marker = tmp_path / "killed"
    monkeypatch.setenv(FAIL_ONCE_ENV, f"0:{marker}")
    out = tmp_path / "noretry.csv"
    with pytest.raises(ray.exceptions.RayError):
        run_study(parse_study(STUDY), out, use_ray=True, chunk_size=12, progress=False, max_retries=0)
    assert marker.is_file()
    monkeypatch.delenv(FAIL_ONCE_ENV)
    r = run_study(parse_study(STUDY), out, use_ray=True, progress=False)
    assert r.computed_chunks >= 1 and r.computed_chunks + r.skipped_chunks == 3
    assert len(list(csv.DictReader(open(out)))) == 36


def test_cli_on_ray(local_ray, local_rows, tmp_path):
    spec = tmp_path / "study.toml"
    spec.write_text(
        'preset = "resonance"\n[overrides]\n"train.count" = 3\n[sweep]\n'
        '"control.law" = ["ems", "paper"]\n'
        '"train.speed_kmh" = { start = 100, stop = 600, step = 100 }\n'
        '"control.ki" = [0.5, 2.28, 10.0]\n'
    )
    out = tmp_path / "cli.csv"
    assert main([str(spec), "--out", str(out), "--ray", "--chunk-size", "7", "--no-progress"]) == 0
    assert out.read_bytes() == local_rows


def test_rllib_ppo_trains_checkpoints_and_evaluates(local_ray, tmp_path):
    pytest.importorskip("torch", reason="RLlib needs torch (the ray extra installs it)")
    from maglev_gym.experiments import CSV_COLUMNS
    from maglev_gym.experiments import main as experiments

    out = tmp_path / "rllib"
    args = ["train", "--algo", "rllib-ppo", "--iterations", "2", "--num-env-runners", "2",
            "--num-envs", "2", "--train-batch", "400", "--out", str(out), "--no-progress",
            "--speed-min", "400", "--speed-max", "600", "--action-mode", "voltage",
            "--a-rst", "0.05:0.20"]
    assert experiments(args) == 0
    meta = json.loads((out / "experiment.json").read_text())
    assert meta["algo"] == "rllib-ppo" and meta["method"] == "rl-rllib-ppo-voltage"
    assert meta["iterations"] == 2 and meta["timesteps"] >= 800
    assert meta["num_env_runners"] == 2 and meta["vectorize_mode"] == "vector_entry_point"
    # Each of the two env runners steps the native vector env.
    assert meta["env_runner_envs"] == ["MaglevVectorEnv", "MaglevVectorEnv"]
    checkpoint = out / "checkpoint"
    assert (checkpoint / "rllib_checkpoint.json").is_file()
    assert (checkpoint / "learner_group" / "learner" / "rl_module" / "default_policy").is_dir()
    assert experiments(["evaluate", "--policy", str(out), "--conditions", "unseen",
                        "--a-rst-values", "0.1", "0.2"]) == 0
    with (out / "evaluation.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == CSV_COLUMNS
    assert [float(r["speed_kmh"]) for r in rows] == [105.0, 255.0, 355.0, 365.0, 595.0] * 2
    assert [float(r["a_rst"]) for r in rows] == [0.1] * 5 + [0.2] * 5
    for r in rows:
        assert r["method"] == "rl-rllib-ppo-voltage" and r["condition"] == "unseen"
        assert r["status"] in ("ok", "levitation_lost", "not_converged")
        assert float(r["ki"]) == 2.28 and r["seed"] == ""
