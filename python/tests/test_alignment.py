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


def gain_overrides(env, info):
    """The configuration overrides of the gains in force (``info``): each component of the
    gains action (``spec["action"]``) under its configuration key, whose last part is the
    ``info`` key. Under ``ems`` Kp is the configuration's (``control.kp`` when set, as in
    ``tr06``, else the paper's rule at the configured zeta), so no override; under the laws
    with a zeta component (``paper``, ``gap-feedback``) Kp is derived from the action's zeta."""
    overrides = {}
    for c in env.core.spec["action"]:
        if c["key"]:
            overrides[c["key"]] = info[c["key"].split(".")[-1]]
    if env.core.spec["law"] in ("paper", "gap-feedback"):
        overrides["control.zeta"] = info["zeta"]
        overrides["control.kp"] = None  # derived: 2 zeta sqrt(Gamma0 Ki), as the env does
    return overrides


@pytest.mark.parametrize(
    "preset, config, speed, law, action",
    [
        ("resonance", None, None, None, (0.0, 0.0, 0.0)),
        ("resonance", None, 250.0, None, (0.6, -0.5, 0.2)),
        ("resonance", {"train.count": 6}, 500.0, None, (-1.0, 1.0, -1.0)),
        ("tr06", None, None, None, (0.3, 0.3, 0.3)),
        ("resonance", {"train.count": 4}, 300.0, "lqr", (0.4, -0.3, 0.5)),
        ("resonance", {"train.count": 4}, None, "gap-feedback", (0.6, -0.5)),
    ],
)
def test_constant_gain_episode_matches_simulate(preset, config, speed, law, action):
    a = np.array(action, np.float32)
    env = MaglevEnv(preset=preset, config=config, speed_kmh=speed, law=law)
    assert env.action_space.shape == a.shape
    info = run_constant(env, a)
    overrides = dict(config or {})
    overrides.update(gain_overrides(env, info))
    if law is not None:
        overrides["control.law"] = law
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


@pytest.mark.parametrize("av_scale", [0.0, 0.03, 0.3])
def test_an_episode_at_a_track_level_matches_simulate_of_that_level(av_scale):
    """An episode on the PSD guideway at track quality av_scale (forced at reset, drawn levels
    otherwise) is maglev_gym.simulate with irregularity.av_scale and the episode's PSD seed: bit
    for bit without a hand-over (the whole run-in played by the first step, as ``simulate``
    plays it), within 1e-9 relative with the default one (the lead vehicle's run-in stops 1 s
    earlier, so the other vehicles' states come from another interpolation of the time shift:
    ``docs/model.md`` 4, Hand-over; the Rust test ``the_first_action_runs_the_train_in``)."""
    for hand_over in (0.0, 1.0):
        env = MaglevEnv(irregularity="psd", av_scale=[0.01, 1.0], config={"train.count": 3},
                        action_mode="voltage", hand_over=hand_over)
        env.reset(seed=4, options={"av_scale": av_scale})
        seed = env.episode_params()["irregularity"]["seed"]
        done = False
        while not done:
            _, _, done, _, info = env.step(np.zeros(3, np.float32))
        assert info["av_scale"] == av_scale
        ref = maglev_gym.simulate(
            "resonance",
            {"train.count": 3, "irregularity.kind": "psd", "irregularity.seed": seed,
             "irregularity.av_scale": av_scale},
        )
        assert info["status"] == ref["status"]
        if hand_over == 0.0:
            assert info["a_v_max"] == ref["a_v_max"]
            assert info["roughness_index"] == ref["roughness_index"]
            assert env.summary() == ref
        else:
            assert info["a_v_max"] == pytest.approx(ref["a_v_max"], rel=1e-9, abs=0)
            assert info["roughness_index"] == pytest.approx(ref["roughness_index"], rel=1e-9, abs=0)
