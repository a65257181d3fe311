"""How a passage is judged comes from Rust (maglev_env::outcome): the gap band, feasibility and
the feasibility-first chooser of constants; Python computes none of them."""

import numpy as np
import pytest

import maglev_gym
from maglev_gym import GRADED, _core
from maglev_gym.experiments import graded


def test_the_band_is_declared_once():
    assert _core.GAP_BAND == (0.3, 1.7)
    assert graded.GAP_BAND == _core.GAP_BAND
    # The graded task's gap_limit is the band's half-width, exactly.
    assert GRADED["gap_limit"] == 0.7


def test_feasibility_of_a_simulated_passage():
    s = _core.simulate("resonance", {"train.speed_kmh": 200.0})
    h0 = _core.params("resonance")["vehicle"]["h0"]
    lo, hi = s["gap_min"] / h0, s["gap_max"] / h0
    assert _core.is_feasible(s["status"], lo, hi) is True
    assert graded.feasible(dict(status=s["status"], gap_min_ratio=lo, gap_max_ratio=hi))
    # Out of the band, lost, or without gaps: not feasible.
    assert not _core.is_feasible("ok", 0.3, hi)
    assert not _core.is_feasible("ok", lo, 1.7)
    assert not _core.is_feasible("levitation_lost", lo, hi)
    assert not _core.is_feasible("ok", None, None)


def test_the_chooser_puts_feasibility_first():
    c = _core.choose_constant([[(True, 0.3), (True, 0.3)], [(False, 0.01), (True, 0.01)], [(True, 0.2), (True, 0.2)]])
    assert c == dict(index=2, infeasible=0, mean_a_v_max=0.2, feasible_settings=2)
    c = _core.choose_constant([[(False, 0.1)], [(False, 0.05)]])
    assert (c["index"], c["infeasible"], c["feasible_settings"]) == (1, 1, 0)
    assert _core.choose_constant([]) is None


def test_bad_input_raises_the_packages_error():
    with pytest.raises(maglev_gym.ConfigError, match="status"):
        _core.is_feasible("lost", 0.5, 1.0)
    with pytest.raises(maglev_gym.ConfigError):
        _core.choose_constant([[("yes", "no")]])


def test_the_action_of_a_gain_vector_is_the_envs_inverse():
    from maglev_gym.vector import MaglevVectorEnv

    spec = MaglevVectorEnv(1, **GRADED).core.spec
    comps = spec["action"]
    assert _core.action_of_gains("lqr", [c["low"] for c in comps]) == [-1.0] * len(comps)
    assert _core.action_of_gains("lqr", [c["high"] * 10 for c in comps]) == [1.0] * len(comps)
    mid = _core.action_of_gains("lqr", [1e7, 1e6, 40.0])
    assert all(-1.0 < u < 1.0 for u in mid)
    with pytest.raises(maglev_gym.ConfigError, match="3 finite numbers"):
        _core.action_of_gains("lqr", [1.0])
    with pytest.raises(maglev_gym.ConfigError, match="values"):
        _core.action_of_gains("ems", [1.0, float("nan"), 0.0])
    # The PI laws' gain vector is (Ki, zeta).
    assert _core.action_of_gains("paper", [0.25, 1.0]) == [-1.0, 1.0]
    with pytest.raises(maglev_gym.ConfigError):
        _core.action_of_gains("nope", [1.0, 2.0, 3.0])


def test_the_evaluation_cases_come_from_rust():
    from maglev_gym.experiments.cases import CASES, evaluation_cases

    cases = evaluation_cases(("training", "irregular", "graded"))
    assert [c["case"] for c in cases[:2]] == ["training", "irregular"]
    assert len(cases) == 1 + len(CASES["irregular"][1]) + len(CASES["graded"][1]) * len(_core.AV_SCALE_LEVELS)
    assert cases[0]["config"] == {"irregularity.kind": "none"} and cases[0]["av_scale"] == 0.0
    g = cases[-1]
    assert g["config"]["irregularity.av_scale"] == g["av_scale"] == 1.0
    assert isinstance(g["config"]["irregularity.seed"], int)
    with pytest.raises(ValueError, match="condition"):
        evaluation_cases(("nope",))


def test_the_graded_action_space_contains_the_best_constant():
    """MaglevGraded-v0 acts on the lqr gain vector, and the trainer's best constant on graded
    track with the run-in (lqr q_a 1e10, q_h 1e6, lambda_c 100 m: findings.md 8, the graded
    study's `best-constant`) lies in its box and on its grid: a constant action of that
    setting's unit values runs exactly that design (docs/model.md 5.12)."""
    from maglev_gym.vector import MaglevVectorEnv

    assert GRADED["law"] == "lqr"
    spec = MaglevVectorEnv(1, **GRADED).core.spec
    best = [1e10, 1e6, 100.0]
    for c, x in zip(spec["action"], best):
        assert c["low"] <= x <= c["high"], (c, x)
    unit = _core.action_of_gains("lqr", best)
    assert all(-1.0 <= u <= 1.0 for u in unit)
    env = MaglevVectorEnv(1, **{**GRADED, "av_scale": 1.0})
    env.reset(seed=0)
    env.step(np.array([unit], np.float32))
    info = env._infos()
    assert info["lqr_body_weight"][0] == pytest.approx(1e10, rel=1e-12)
    assert info["lqr_gap_weight"][0] == pytest.approx(1e6, rel=1e-12)
    assert info["track_wavelength"][0] == pytest.approx(100.0, rel=1e-12)
