import csv
import json

import pytest

pytest.importorskip("stable_baselines3")

from maglev_gym.experiments import CSV_COLUMNS, main  # noqa: E402


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_train_and_evaluate_cli(tmp_path, algo):
    out = tmp_path / algo
    steps = "1024" if algo == "ppo" else "300"
    assert main(["train", "--algo", algo, "--timesteps", steps, "--a-rst", "0.10",
                 "--out", str(out), "--num-envs", "2", "--no-progress"]) == 0
    meta = json.loads((out / "experiment.json").read_text())
    assert meta["method"] == f"rl-{algo}" and meta["timesteps"] >= int(steps)
    assert (out / "model.zip").is_file()
    assert main(["evaluate", "--policy", str(out), "--speeds", "100", "600", "250"]) == 0
    with (out / "evaluation.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == CSV_COLUMNS
    assert [float(r["speed_kmh"]) for r in rows] == [100.0, 350.0, 600.0]
    for r in rows:
        assert r["method"] == f"rl-{algo}" and float(r["a_rst"]) == 0.10
        assert r["status"] in ("ok", "levitation_lost", "not_converged")
        assert 0.25 <= float(r["mean_ki"]) <= 10.0
        # The effort columns of the passage (the comfort indices need a history: empty).
        energy, v_dev = float(r["energy_j"]), float(r["v_rms_dev"])
        assert energy > 0.0 and v_dev >= 0.0, r
        if r["status"] == "ok":
            assert 0.0 < float(r["gap_min_ratio"]) < 2.0, r
        assert 0.0 <= float(r["saturated_fraction"]) <= 1.0, r
        assert r["sperling_wz"] == "" and r["iso2631_awk_rms"] == "", r
    md = (out / "evaluation.md").read_text()
    assert "| speed_kmh | a_v_max | a_g_max | status | mean_ki |" in md
