import inspect
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import maglev_gym
from maglev_gym import MaglevEnv

from conftest import rollout


def test_make_registers_and_returns_env():
    env = gym.make("Maglev-v0")
    assert isinstance(env.unwrapped, MaglevEnv)
    assert env.observation_space.shape == (89,)
    assert env.action_space.shape == (2,)
    assert env.observation_space.dtype == np.float32
    env.close()


def test_gymnasium_check_env_warnings_as_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("Maglev-v0", render_mode="rgb_array")
        check_env(env.unwrapped)
        env = gym.make("Maglev-v0", action_mode="voltage", config={"train.count": 4})
        check_env(env.unwrapped, skip_render_check=True)
        env = gym.make("Maglev-v0", speed_kmh=(100, 600), irregularity="psd")
        check_env(env.unwrapped, skip_render_check=True)


def test_sb3_check_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(MaglevEnv(), warn=True)
        sb3_check_env(MaglevEnv(action_mode="voltage"), warn=True)


def test_episode_is_one_passage_and_info():
    env = gym.make("Maglev-v0")
    obs, info = env.reset(seed=1)
    assert info["status"] == "ok" and info["time"] == 0.0
    assert info["ki"] == 2.28 and abs(info["zeta"] - 0.4) < 1e-12
    steps, done = 0, False
    while not done:
        obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
        assert isinstance(r, float) and math.isfinite(r) and r <= 0.0
        assert trunc is False
        done = term
        steps += 1
    # 3.3 s of passage at 10 ms per step.
    assert steps == 330
    assert info["status"] == "ok"
    assert abs(info["time"] - 3.3) < 1e-9
    ki, zeta = maglev_gym.gains_from_action(0.0, 0.0)
    assert info["ki"] == ki and info["zeta"] == zeta
    assert 0.05 < info["a_v_max"] < 1.0 and 0.5 < info["a_g_max"] < 5.0
    assert obs[1] == 1.0  # the passage is complete


def test_gain_mapping():
    assert maglev_gym.gains_from_action(-1, -1) == pytest.approx((0.25, 0.2))
    assert maglev_gym.gains_from_action(1, 1) == pytest.approx((10.0, 1.0))
    assert maglev_gym.gains_from_action(5, -7) == maglev_gym.gains_from_action(1, -1)
    ki, zeta = maglev_gym.gains_from_action(0, 0)
    assert ki == pytest.approx(math.sqrt(0.25 * 10)) and zeta == pytest.approx(0.6)
    env = MaglevEnv()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1.0, -1.0], np.float32))
    gamma0 = maglev_gym.params()["vehicle"]["p0"] * 2 * (0.01 / 25.0) ** 2
    assert info["ki"] == pytest.approx(10.0)
    assert info["kp"] == pytest.approx(2 * 0.2 * math.sqrt(gamma0 * 10.0))


def test_same_seed_identical_different_seeds_differ():
    kw = dict(speed_kmh=(150, 550), irregularity="psd", config={"train.count": 4})
    a = rollout(MaglevEnv(**kw), seed=7, n=60)
    b = rollout(MaglevEnv(**kw), seed=7, n=60)
    c = rollout(MaglevEnv(**kw), seed=8, n=60)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert a[0].tobytes() == b[0].tobytes()  # bit-identical
    assert not np.array_equal(a[0], c[0])
    assert a[2][0]["speed_kmh"] != c[2][0]["speed_kmh"]


def test_psd_realisation_fresh_per_episode():
    env = MaglevEnv(irregularity="psd", config={"train.count": 2})
    env.reset(seed=3)
    s1 = env.episode_params()["irregularity"]["seed"]
    env.reset()
    s2 = env.episode_params()["irregularity"]["seed"]
    env.reset(seed=3)
    assert env.episode_params()["irregularity"]["seed"] == s1 != s2
    assert env.episode_params()["irregularity"]["kind"] == "psd"


def test_speed_range_and_option():
    env = MaglevEnv(speed_kmh=(100, 600))
    speeds = set()
    for s in range(5):
        _, info = env.reset(seed=s)
        assert 100 <= info["speed_kmh"] <= 600
        speeds.add(info["speed_kmh"])
    assert len(speeds) == 5
    obs, info = env.reset(seed=0, options={"speed_kmh": 250.0})
    assert info["speed_kmh"] == 250.0
    assert obs[0] == np.float32(250.0 / 600.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(law="paper"),
        dict(law="paper", speed_kmh=(100, 600), irregularity="psd", config={"train.count": 5}),
        dict(speed_kmh=(100, 600), irregularity="psd", config={"irregularity.av": 1e-5}),
        dict(action_mode="voltage", voltage_limit=50.0, config={"train.count": 4}),
        dict(preset="tr06"),
        dict(preset="biggs"),
    ],
)
def test_observations_stay_in_space_over_long_random_rollouts(kwargs):
    env = gym.make("Maglev-v0", **kwargs)
    env.action_space.seed(0)
    space = env.observation_space
    statuses = set()
    obs, _ = env.reset(seed=0)
    steps = 0
    episodes = 0
    while steps < 1500:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        assert obs.dtype == np.float32
        assert not np.any(np.isnan(obs)), obs
        assert space.contains(obs), (obs, space)
        assert math.isfinite(r)
        assert all(math.isfinite(info[k]) for k in ("a_v_max", "a_g_max", "ki", "kp"))
        if term:
            statuses.add(info["status"])
            episodes += 1
            obs, _ = env.reset()
    if kwargs.get("law") == "paper":
        assert "levitation_lost" in statuses
    assert episodes >= 1


def test_paper_law_loses_levitation_with_penalty():
    env = MaglevEnv(law="paper")
    env.reset(seed=0)
    done, steps = False, 0
    while not done:
        obs, r, done, _, info = env.step(np.zeros(2, np.float32))
        steps += 1
    assert info["status"] == "levitation_lost"
    assert 0.3 < info["time"] < 1.5
    remaining = 330 - steps
    assert r == pytest.approx(-(100.0 + 10.0 * remaining), rel=0, abs=10.0 + 1e-9)
    assert r <= -100.0
    assert env.observation_space.contains(obs)
    # Stepping a finished episode is harmless.
    obs2, r2, done2, _, _ = env.step(np.zeros(2, np.float32))
    assert done2 and r2 == 0.0 and np.array_equal(obs, obs2)


def test_bumpless_gain_change():
    """A gain change mid-run keeps the coil voltage continuous (the velocity form; the Rust test
    `gain_change_is_bumpless` checks V bit for bit across the switch). Under the `ems` law a
    change of Ki also re-derives the outer gains, so V' changes with the stiffness of the new
    loop: the voltage change over the first step after the switch must be of the size of the new
    loop's own steps that follow, not the kick a positional PI would give."""
    env = MaglevEnv(control_period=0.001)
    env.reset(seed=0)
    low = np.array([-1.0, -1.0], np.float32)  # Ki = 0.25, zeta = 0.2
    high = np.array([1.0, 1.0], np.float32)  # Ki = 10, zeta = 1.0
    for _ in range(400):
        env.step(low)
    v_before = env.coil_voltages()
    _, _, _, _, info = env.step(high)
    assert info["ki"] == pytest.approx(10.0)
    volts = [env.coil_voltages()]
    jump = np.max(np.abs(volts[0] - v_before))
    for _ in range(20):
        _, _, _, _, info = env.step(high)
        volts.append(env.coil_voltages())
    following = np.max(np.abs(np.diff(np.array(volts), axis=0)))
    assert info["status"] == "ok"
    assert jump <= 3.0 * following + 1e-6, (jump, following)


def test_voltage_mode_changes_response():
    base = rollout(MaglevEnv(action_mode="voltage"), 0, actions=lambda t: np.zeros(12, np.float32))
    pushed = rollout(
        MaglevEnv(action_mode="voltage"), 0, actions=lambda t: np.full(12, 0.5, np.float32)
    )
    assert len(base[1]) == 330
    assert not np.array_equal(base[0], pushed[0])


def test_render_rgb_array():
    env = gym.make("Maglev-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(120):
        env.step(np.zeros(2, np.float32))
    img = env.render()
    assert img.shape == (240, 640, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) >= 4
    with pytest.warns(UserWarning, match="render_mode"):
        assert MaglevEnv().render() is None


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(config={"train.cout": 6}), "train.cout"),
        (dict(config={"train": {"count": 0}}), "train.count"),
        (dict(config={"guideway.length": -1.0}), "guideway.length"),
        (dict(config={"nosection.x": 1}), "section"),
        (dict(config={"count": 3}), "section.key"),
        (dict(config={"train.count": "many"}), "train"),
        (dict(config={"train.count": [1, 2]}), "train.count"),
        (dict(config=[("train.count", 3)]), "config"),
        (dict(preset="nope"), "preset"),
        (dict(speed_kmh=(600, 100)), "speed_kmh"),
        (dict(speed_kmh=5000.0), "speed_kmh"),
        (dict(speed_kmh="fast"), "speed_kmh"),
        (dict(control_period=0.0105), "control_period"),
        (dict(control_period=float("nan")), "control_period"),
        (dict(action_mode="torque"), "action_mode"),
        (dict(law="pid"), "law"),
        (dict(irregularity="rough"), "irregularity"),
        (dict(a_rst=-1.0), "a_rst"),
        (dict(w_acc=float("inf")), "w_acc"),
        (dict(render_mode="human"), "render_mode"),
    ],
)
def test_bad_arguments_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MaglevEnv(**kwargs)


def test_config_forms_are_equivalent():
    flat = MaglevEnv(config={"train.count": 6, "control.ki": 5})
    nested = MaglevEnv(config={"train": {"count": 6}, "control": {"ki": 5.0}})
    assert flat.num_vehicles == nested.num_vehicles == 6
    assert flat.observation_space == nested.observation_space
    a = rollout(flat, 0, n=20)
    b = rollout(nested, 0, n=20)
    assert np.array_equal(a[0], b[0])
    assert MaglevEnv(config={"control.kp": None}).episode_params()["control"].get("kp") is None


@pytest.mark.parametrize(
    "action, match",
    [
        (np.zeros(3, np.float32), "shape"),
        (np.zeros((1, 2), np.float32), "shape"),
        (np.array([np.nan, 0.0], np.float32), "NaN"),
        (np.array([0.0, np.inf]), "NaN or infinity"),
        (np.array(["a", "b"]), "dtype"),
        (np.array([1 + 2j, 0j]), "dtype"),
        ("hello", "dtype"),
        (None, "dtype"),
    ],
)
def test_bad_actions_raise_value_error(action, match):
    env = MaglevEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)
    # The environment is still usable afterwards.
    env.step(np.zeros(2, np.float32))


def test_other_action_types_accepted():
    env = MaglevEnv()
    env.reset(seed=0)
    for a in ([0.1, 0.2], (0.0, 0.0), np.zeros(2), np.zeros(2, np.int64), np.zeros(4, np.float32)[::2]):
        obs, *_ = env.step(a)
        assert env.observation_space.contains(obs)


def test_bad_reset_options():
    env = MaglevEnv()
    with pytest.raises(ValueError, match="speed_kmh"):
        env.reset(options={"speed_kmh": float("nan")})
    with pytest.raises(ValueError, match="only 'speed_kmh'"):
        env.reset(options={"sped": 3})


def test_config_error_carries_field_value_allowed():
    with pytest.raises(maglev_gym.ConfigError) as e:
        MaglevEnv(a_rst=-1.0)
    assert isinstance(e.value, ValueError)
    assert (e.value.field, e.value.value) == ("a_rst", "-1")
    assert "finite number" in e.value.allowed and "a_rst" in str(e.value)
    with pytest.raises(maglev_gym.ConfigError) as e:
        MaglevEnv(action_mode="torque")
    assert e.value.field == "action_mode" and e.value.value == "'torque'"
    assert "gains" in e.value.allowed and "voltage" in e.value.allowed
    with pytest.raises(maglev_gym.ConfigError) as e:
        maglev_gym.simulate("resonance", {"train": {"count": 0}})
    assert e.value.field == "train.count"


def test_options_are_spelled_once():
    """The signature's options are Rust's, with Rust's defaults."""
    sig = inspect.signature(MaglevEnv.__init__).parameters
    options = {k: p.default for k, p in sig.items() if k not in ("self", "render_mode")}
    assert options == maglev_gym.OPTIONS
    env = MaglevEnv(speed_kmh=300, config={"train.count": 2})
    assert env.core.options["speed_kmh"] == 300.0
    assert env.core.options["config"] == {"train.count": 2}


def test_info_carries_the_reward_terms():
    env = MaglevEnv()
    _, info = env.reset(seed=0)
    assert set(info) == set(maglev_gym.STAT_NAMES)
    for t in range(60):
        _, r, _, _, info = env.step(np.array([0.8, -0.9], np.float32))
        terms = info["cost_acceleration"] + info["cost_exceedance"] + info["cost_effort"]
        assert r == -info["cost"] == -min(terms, 10.0)
        assert info["failure_penalty"] == 0.0 and info["steps"] == t + 1
    env = MaglevEnv(law="paper")
    env.reset(seed=0)
    done = False
    while not done:
        _, r, done, _, info = env.step(np.zeros(2, np.float32))
    assert info["status"] == "levitation_lost"
    assert r == -info["failure_penalty"] and info["cost"] == 10.0


def test_numpy_values_are_accepted():
    a = MaglevEnv(speed_kmh=np.array([200.0, 300.0]), config={"train.count": np.int64(3)})
    b = MaglevEnv(speed_kmh=(200.0, 300.0), config={"train.count": 3})
    assert a.core.options == b.core.options
    ref = maglev_gym.simulate("resonance", {"train.count": 3, "control.ki": 4.0})
    assert maglev_gym.simulate("resonance", {"train.count": np.int64(3), "control.ki": np.float32(4.0)}) == ref


def test_small_argument_errors_are_clear():
    """gains_from_action refuses non-finite input; reset options must be a dict of known keys;
    numpy integer seeds are accepted and equal their int."""
    with pytest.raises(ValueError, match="not finite"):
        maglev_gym.gains_from_action(float("nan"), 0.0)
    env = MaglevEnv()
    with pytest.raises(ValueError, match="a dict"):
        env.reset(options=[1, "a"])
    with pytest.raises(ValueError, match="only 'speed_kmh'"):
        env.reset(options={1: 2, "a": 3})
    a, _ = env.reset(seed=np.int64(3))
    b, _ = MaglevEnv().reset(seed=3)
    assert np.array_equal(a, b)


def test_track_quality_and_the_roughness_index_reach_python():
    """``irregularity.av_scale`` is a configuration key like any other, the summary reports the
    roughness index, it grows with the level, and a level of 0 is the smooth rail; a negative
    level is refused with the field and the range."""
    psd = {"train.count": 3, "irregularity.kind": "psd", "irregularity.seed": 2}
    index = [maglev_gym.simulate("resonance", {**psd, "irregularity.av_scale": s})["roughness_index"] for s in (0.0, 0.01, 1.0)]
    assert 0.0 < index[0] < index[1] < index[2]
    smooth = maglev_gym.simulate("resonance", {"train.count": 3})
    assert smooth["roughness_index"] == pytest.approx(index[0], rel=1e-12)
    assert maglev_gym.params("resonance", {"irregularity.av_scale": 0.3})["irregularity"]["av_scale"] == 0.3
    with pytest.raises(maglev_gym.ConfigError, match="irregularity.av_scale"):
        maglev_gym.simulate("resonance", {"irregularity.av_scale": -1.0})
