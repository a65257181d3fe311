"""A constant-gain episode reproduces ``maglev_env::simulate`` (what ``trainer simulate --json``
runs) on the same configuration, bit for bit."""

import numpy as np
import pytest

import maglev_gym
from maglev_gym import MaglevEnv


def run_constant(env, action):
    env.reset(seed=0)
    done = False
    while not done:
        _, _, done, _, info = env.step(action)
    return info


@pytest.mark.parametrize(
    "preset, config, speed, action",
    [
        ("resonance", None, None, (0.0, 0.0)),
        ("resonance", None, 250.0, (0.6, -0.5)),
        ("resonance", {"train.count": 6}, 500.0, (-1.0, 1.0)),
        ("tr06", None, None, (0.3, 0.3)),
    ],
)
def test_constant_gain_episode_matches_simulate(preset, config, speed, action):
    a = np.array(action, np.float32)
    env = MaglevEnv(preset=preset, config=config, speed_kmh=speed)
    info = run_constant(env, a)
    overrides = dict(config or {})
    overrides["control.ki"] = info["ki"]
    overrides["control.zeta"] = info["zeta"]
    overrides["control.kp"] = None  # derived: 2 zeta sqrt(Gamma0 Ki), as the env does
    if speed is not None:
        overrides["train.speed_kmh"] = speed
    ref = maglev_gym.simulate(preset, overrides)
    assert info["status"] == ref["status"]
    assert info["a_v_max"] == ref["a_v_max"]
    assert info["a_g_max"] == ref["a_g_max"]
    assert env.summary() == ref


def test_configured_gains_episode_matches_simulate_defaults():
    """Voltage mode with zero corrections keeps the configured gains: the resonance figures."""
    env = MaglevEnv(action_mode="voltage")
    info = run_constant(env, np.zeros(12, np.float32))
    ref = maglev_gym.simulate()
    assert (info["a_v_max"], info["a_g_max"]) == (ref["a_v_max"], ref["a_g_max"])
    assert info["ki"] == 2.28
    assert 0.05 < ref["a_v_max"] < 0.5 and 0.5 < ref["a_g_max"] < 5.0


def test_paper_law_failure_matches_simulate():
    env = MaglevEnv(law="paper", action_mode="voltage")
    info = run_constant(env, np.zeros(12, np.float32))
    ref = maglev_gym.simulate("resonance", {"control.law": "paper"})
    assert info["status"] == ref["status"] == "levitation_lost"
    assert info["a_v_max"] == ref["a_v_max"] and info["a_g_max"] == ref["a_g_max"]
    assert info["time"] == ref["t_end"]


def test_simulate_errors():
    with pytest.raises(ValueError, match="control.ki"):
        maglev_gym.simulate("resonance", {"control.ki": 0})
    with pytest.raises(ValueError, match="preset"):
        maglev_gym.simulate("nope")
