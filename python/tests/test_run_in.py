"""The run-in (``run_in``): reset plays it, so an episode on an irregular guideway starts from a
train in steady motion; 0 keeps the paper's launch riding the profile; bad values are the
package's ``ValueError``."""

import numpy as np
import pytest

import maglev_gym
from maglev_gym import MaglevEnv


def first_gap_deviation(run_in):
    env = MaglevEnv(irregularity="psd", speed_kmh=360.0, run_in=run_in)
    env.reset(seed=3)
    sim_gaps = []
    for _ in range(5):
        _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
        sim_gaps.append(info["gap_excursion"])
        assert not (term or trunc)
    return sim_gaps


def test_run_in_is_an_option_with_the_configuration_default():
    assert "run_in" in maglev_gym.OPTIONS
    assert maglev_gym.OPTIONS["run_in"] is None


def test_reset_plays_the_run_in():
    # Launched riding the profile, the gaps start at h0 (excursion 0 at t = 0 and small in
    # the first steps); a train that ran in is already moving on its suspension.
    launched = first_gap_deviation(0.0)
    running = first_gap_deviation(None)
    assert launched != running
    assert max(running) > 0.0


def test_the_run_in_is_deterministic():
    assert first_gap_deviation(None) == first_gap_deviation(None)


@pytest.mark.parametrize("bad", [-1.0, float("nan"), 1e9])
def test_bad_run_in_is_a_config_error(bad):
    with pytest.raises(ValueError, match="run_in"):
        MaglevEnv(irregularity="psd", run_in=bad)


def test_the_hand_over_runs_the_last_second_of_the_run_in_under_the_policy():
    # The first step plays the run-in to t = -hand_over under the first action's design; the
    # next hand_over / control_period steps reach t = 0, where the measured window starts (its
    # a_v_max is 0 until then; afterwards the episode's a_v_max is the window's).
    assert maglev_gym.OPTIONS["hand_over"] == 1.0
    env = MaglevEnv(irregularity="psd", speed_kmh=360.0, config={"train.count": 2}, hand_over=0.5)
    env.reset(seed=3)
    act = np.zeros(env.action_space.shape, np.float32)
    _, _, term, _, info = env.step(act)
    assert not term and info["time"] == pytest.approx(-0.5, abs=1e-9)
    for _ in range(50):
        _, _, term, _, info = env.step(act)
        assert not term
    assert info["time"] == pytest.approx(0.0, abs=1e-9)
    _, _, _, _, info = env.step(act)
    assert info["time"] > 0.0


@pytest.mark.parametrize("bad", [-0.1, float("nan"), 11.0])
def test_bad_hand_over_is_a_config_error(bad):
    with pytest.raises(ValueError, match="hand_over"):
        MaglevEnv(irregularity="psd", hand_over=bad)
