import inspect
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import maglev_gym
from maglev_gym import MaglevEnv, _core

from conftest import rollout


def test_make_registers_and_returns_env():
    env = gym.make("Maglev-v0")
    assert isinstance(env.unwrapped, MaglevEnv)
    assert env.observation_space.shape == (90,)  # 6 + 7 * 12
    assert env.action_space.shape == (3,)  # the ems gain vector (Ki, lambda_c, beta)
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
        env = gym.make("Maglev-v0", law="lqr", av_scale=(0.0, 0.3), irregularity="psd",
                       config={"train.count": 3})
        check_env(env.unwrapped, skip_render_check=True)
        env = gym.make("MaglevGraded-v0", render_mode="rgb_array")
        check_env(env.unwrapped)


def test_sb3_check_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(MaglevEnv(), warn=True)
        sb3_check_env(gym.make("Maglev-v0", action_mode="voltage").unwrapped, warn=True)
        sb3_check_env(gym.make("MaglevGraded-v0").unwrapped, warn=True)


def test_episode_is_one_passage_and_info():
    env = gym.make("Maglev-v0")
    obs, info = env.reset(seed=1)
    assert info["status"] == "ok" and info["time"] == 0.0
    assert info["ki"] == 2.28 and abs(info["zeta"] - 0.4) < 1e-12
    assert (info["track_wavelength"], info["body_feedback"]) == (20.0, 0.02)  # configured
    steps, done = 0, False
    while not done:
        obs, r, term, trunc, info = env.step(np.zeros(3, np.float32))
        assert isinstance(r, float) and math.isfinite(r) and r <= 0.0
        assert trunc is False
        done = term
        steps += 1
    # 3.3 s of passage at 10 ms per step.
    assert steps == 330
    assert info["status"] == "ok"
    assert abs(info["time"] - 3.3) < 1e-9
    # A zero action is the middle of each range (log or linear), Kp by the paper's rule at the
    # configured zeta.
    assert info["ki"] == pytest.approx(math.sqrt(0.25 * 10.0), rel=1e-12)
    assert info["track_wavelength"] == pytest.approx(math.sqrt(10.0 * 100.0), rel=1e-12)
    assert info["body_feedback"] == pytest.approx(0.05, rel=1e-12)
    assert info["zeta"] == pytest.approx(0.4, rel=1e-12)
    assert 0.05 < info["a_v_max"] < 1.0 and 0.5 < info["a_g_max"] < 5.0
    assert obs[1] == 1.0  # the passage is complete


def test_gain_mapping():
    assert maglev_gym.gains_from_action(-1, -1) == pytest.approx((0.25, 0.2))
    assert maglev_gym.gains_from_action(1, 1) == pytest.approx((10.0, 1.0))
    assert maglev_gym.gains_from_action(5, -7) == maglev_gym.gains_from_action(1, -1)
    ki, zeta = maglev_gym.gains_from_action(0, 0)
    assert ki == pytest.approx(math.sqrt(0.25 * 10)) and zeta == pytest.approx(0.6)
    gamma0 = maglev_gym.params()["vehicle"]["p0"] * 2 * (0.01 / 25.0) ** 2
    # The laws without a gain vector take (Ki, zeta) through gains_from_action.
    for law in ("paper", "gap-feedback"):
        env = MaglevEnv(law=law)
        assert env.action_space.shape == (2,)
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([1.0, -1.0], np.float32))
        assert info["ki"] == pytest.approx(10.0)
        assert info["kp"] == pytest.approx(2 * 0.2 * math.sqrt(gamma0 * 10.0))
    # ems: Kp by the paper's rule at the configured zeta (0.4).
    env = MaglevEnv()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1.0, -1.0, 1.0], np.float32))
    assert info["ki"] == pytest.approx(10.0)
    assert info["kp"] == pytest.approx(2 * 0.4 * math.sqrt(gamma0 * 10.0))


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


@pytest.mark.parametrize("law", [None, "lqr"])
def test_bumpless_gain_change(law):
    """A gain change mid-run keeps the coil voltage continuous (the velocity form; the Rust test
    `gain_change_is_bumpless` checks V bit for bit across the switch). Under the `ems` law a
    change of Ki also re-derives the outer gains, so V' changes with the stiffness of the new
    loop: the voltage change over the first step after the switch must be of the size of the new
    loop's own steps that follow, not the kick a positional PI would give."""
    env = MaglevEnv(control_period=0.001, law=law)
    env.reset(seed=0)
    # ems: Ki 0.25 -> 10, lambda_c 10 -> 100 m, beta 0 -> 0.1 s; lqr: q_a 1e5 -> 1e10,
    # q_h 1e4 -> 1e8, lambda_c 10 -> 100 m.
    low = np.array([-1.0, -1.0, -1.0], np.float32)
    high = np.array([1.0, 1.0, 1.0], np.float32)
    for _ in range(400):
        env.step(low)
    v_before = env.coil_voltages()
    _, _, _, _, info = env.step(high)
    if law == "lqr":
        assert (info["lqr_body_weight"], info["lqr_gap_weight"]) == pytest.approx((1e10, 1e8))
    else:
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
        env.step(np.zeros(3, np.float32))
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
        (np.zeros(2, np.float32), "shape"),
        (np.zeros(4, np.float32), "shape"),
        (np.zeros((1, 3), np.float32), "shape"),
        (np.array([np.nan, 0.0, 0.0], np.float32), "NaN"),
        (np.array([0.0, 0.0, np.inf]), "NaN or infinity"),
        (np.array(["a", "b", "c"]), "dtype"),
        (np.array([1 + 2j, 0j, 0j]), "dtype"),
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
    env.step(np.zeros(3, np.float32))


def test_other_action_types_accepted():
    env = MaglevEnv()
    env.reset(seed=0)
    for a in ([0.1, 0.2, 0.3], (0.0, 0.0, 0.0), np.zeros(3), np.zeros(3, np.int64), np.zeros(6, np.float32)[::2]):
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
        _, r, _, _, info = env.step(np.array([0.8, -0.9, 0.5], np.float32))
        terms = info["cost_acceleration"] + info["cost_exceedance"] + info["cost_effort"]
        assert r == -info["reward_cost"] == -min(terms, 10.0)
        assert info["failure_penalty"] == 0.0 and info["steps"] == t + 1
        # w_peak = w_gap = 0 by default: the old reward.
        assert info["cost_peak"] == info["cost_gap"] == 0.0
    env = MaglevEnv(law="paper")
    env.reset(seed=0)
    done = False
    while not done:
        _, r, done, _, info = env.step(np.zeros(2, np.float32))
    assert info["status"] == "levitation_lost"
    assert r == -info["failure_penalty"] and info["reward_cost"] == 10.0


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


def test_the_new_statistics_come_last():
    """The statistics added with the graded task are appended: the old columns keep their
    indices."""
    assert maglev_gym.STAT_NAMES[:15] == (
        "a_v_max", "a_g_max", "ki", "kp", "zeta", "time", "status", "speed_kmh", "a_rst",
        "steps", "reward_cost", "cost_acceleration", "cost_exceedance", "cost_effort",
        "failure_penalty",
    )
    assert maglev_gym.STAT_NAMES[15:] == (
        "cost_peak", "cost_gap", "av_scale", "roughness_index", "gap_excursion", "left_gap_band",
        "track_wavelength", "body_feedback", "lqr_body_weight", "lqr_gap_weight", "cost",
        "guard_interventions",
    )


# ---------------------------------------------------------------------- the gains action
EMS_ACTION = [
    ("ki", "control.ki", 0.25, 10.0, "log"),
    ("track_wavelength", "control.track_wavelength", 10.0, 100.0, "log"),
    ("body_feedback", "control.body_feedback", 0.0, 0.1, "linear"),
]
LQR_ACTION = [
    ("q_a", "control.lqr_body_weight", 1e5, 1e10, "log"),
    ("q_h", "control.lqr_gap_weight", 1e4, 1e8, "log"),
    ("track_wavelength", "control.track_wavelength", 10.0, 100.0, "log"),
]


def info_key(component):
    """The ``info`` key of a gains-action component: its configuration key's last part."""
    return component["key"].split(".")[-1]


def unit_to_value(component, a):
    """The component's value at the unit action ``a`` in [-1, 1] (log-uniform or linear)."""
    lo, hi, u = component["low"], component["high"], (float(a) + 1.0) / 2.0
    if component["scale"] == "log":
        return 10.0 ** (math.log10(lo) + u * (math.log10(hi) - math.log10(lo)))
    return lo + u * (hi - lo)


@pytest.mark.parametrize("law, components", [(None, EMS_ACTION), ("ems", EMS_ACTION), ("lqr", LQR_ACTION)])
def test_gains_action_is_the_laws_gain_vector(law, components):
    """Under ems and lqr the gains action is the law's 3-component gain vector, listed in
    spec["action"]; -1 and +1 (and beyond: clipped) are the ends of each range, 0 its middle
    (geometric for a log scale), Kp under ems by the paper's rule at the configured zeta."""
    env = MaglevEnv(law=law, config={"train.count": 3})
    spec = env.core.spec["action"]
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    assert [(c["name"], c["key"], c["low"], c["high"], c["scale"]) for c in spec] == components
    assert all(c["unit"] for c in spec)
    assert set(map(info_key, spec)) <= set(maglev_gym.STAT_NAMES)
    env.reset(seed=0)
    for a, end in ((-1.0, "low"), (1.0, "high"), (-7.0, "low"), (5.0, "high")):
        info = env.step(np.full(3, a, np.float32))[4]
        for c in spec:
            assert info[info_key(c)] == pytest.approx(c[end], rel=1e-12), (a, c["name"])
    info = env.step(np.zeros(3, np.float32))[4]
    for c in spec:
        assert info[info_key(c)] == pytest.approx(unit_to_value(c, 0.0), rel=1e-12), c["name"]
    gamma0 = maglev_gym.params()["vehicle"]["p0"] * 2 * (0.01 / 25.0) ** 2
    if law == "lqr":
        assert (info["body_feedback"], info["ki"]) == (0.0, 2.28)  # not the lqr's gains
    else:
        assert info["lqr_body_weight"] == info["lqr_gap_weight"] == 0.0
        assert info["zeta"] == 0.4
        assert info["kp"] == pytest.approx(2 * 0.4 * math.sqrt(gamma0 * info["ki"]), rel=1e-12)


def test_lqr_weights_snap_to_eight_points_per_decade():
    """The lqr weights are snapped to the nearest of 8 points per decade (each design solved
    once per environment); the wavelength is continuous."""
    env = MaglevEnv(law="lqr", config={"train.count": 2})
    spec = env.core.spec["action"]
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(40):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        info = env.step(a)[4]
        for c, x in zip(spec[:2], a[:2]):
            q = info[info_key(c)]
            grid = 8 * math.log10(q)
            assert abs(grid - round(grid)) < 1e-9 and c["low"] <= q <= c["high"]
            assert abs(grid - 8 * math.log10(unit_to_value(c, x))) <= 0.5 + 1e-9
            seen.add((c["name"], round(grid)))
        assert info["track_wavelength"] == pytest.approx(unit_to_value(spec[2], a[2]), rel=1e-6)
        if info["steps"] >= env.core.spec["max_episode_steps"]:
            env.reset()
    assert len(seen) > 20


def test_a_constant_ems_action_is_the_simulation_of_those_gains():
    """A whole episode under a constant ems action is maglev_gym.simulate with the gain vector
    it sets (read back from info), bit for bit; and that is not the configured PI."""
    env = MaglevEnv(config={"train.count": 3}, speed_kmh=250)
    a = np.array([0.3, -0.6, 0.4], np.float32)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, done, _, info = env.step(a)
    overrides = {
        "train.count": 3,
        "train.speed_kmh": 250,
        "control.ki": info["ki"],
        "control.track_wavelength": info["track_wavelength"],
        "control.body_feedback": info["body_feedback"],
    }
    ref = maglev_gym.simulate("resonance", overrides)
    assert info["status"] == ref["status"] == "ok"
    assert info["a_v_max"] == ref["a_v_max"] and info["a_g_max"] == ref["a_g_max"]
    assert env.summary() == ref
    configured = maglev_gym.simulate("resonance", {"train.count": 3, "train.speed_kmh": 250})
    assert configured["a_v_max"] != ref["a_v_max"]


def test_a_constant_lqr_action_is_the_simulation_of_those_weights():
    env = MaglevEnv(law="lqr", config={"train.count": 3}, speed_kmh=300)
    a = np.array([0.55, -0.2, -0.4], np.float32)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, done, _, info = env.step(a)
    ref = maglev_gym.simulate(
        "resonance",
        {
            "train.count": 3,
            "train.speed_kmh": 300,
            "control.law": "lqr",
            "control.lqr_body_weight": info["lqr_body_weight"],
            "control.lqr_gap_weight": info["lqr_gap_weight"],
            "control.track_wavelength": info["track_wavelength"],
        },
    )
    assert info["status"] == ref["status"] == "ok"
    assert info["a_v_max"] == ref["a_v_max"] and env.summary() == ref


# ---------------------------------------------------------------------- track quality (av_scale)
SMALL_PSD = dict(irregularity="psd", config={"train.count": 2})


def test_av_scale_levels_draw_only_those_levels():
    levels = [0.0, 0.03, 1.0]
    env = MaglevEnv(av_scale=levels, **SMALL_PSD)
    assert env.core.options["av_scale"] == {"levels": levels}  # a list is levels
    assert env.core.spec["av_scale_levels"] == levels
    assert tuple(env.core.spec["av_scale_range"]) == (0.0, 1.0)
    drawn = []
    for seed in range(30):
        _, info = env.reset(seed=seed)
        drawn.append(info["av_scale"])
        assert env.episode_params()["irregularity"]["av_scale"] == info["av_scale"]
    assert set(drawn) == set(levels)
    # The dict form and a numpy array are the same levels, drawn alike.
    for same in ({"levels": levels}, np.array(levels)):
        other = MaglevEnv(av_scale=same, **SMALL_PSD)
        assert [other.reset(seed=s)[1]["av_scale"] for s in range(30)] == drawn


def test_av_scale_range_fixed_value_and_draw_order():
    env = MaglevEnv(av_scale=(0.05, 0.5), **SMALL_PSD)
    assert tuple(env.core.spec["av_scale_range"]) == (0.05, 0.5)
    assert env.core.spec["av_scale_levels"] == []
    drawn = [env.reset(seed=s)[1]["av_scale"] for s in range(20)]
    assert all(0.05 <= s <= 0.5 for s in drawn) and len(set(drawn)) == 20
    # Draw order per episode: speed, a_rst, av_scale, then the PSD seed (np_random).
    levels = [0.0, 0.1, 0.3, 1.0]
    for av_scale in (levels, (0.05, 0.5)):
        env = MaglevEnv(speed_kmh=(100, 600), a_rst=(0.05, 0.2), av_scale=av_scale, **SMALL_PSD)
        _, info = env.reset(seed=7)
        rng = np.random.Generator(np.random.PCG64(7))
        speed, a_rst = rng.uniform(100, 600), rng.uniform(0.05, 0.2)
        if isinstance(av_scale, list):
            level = levels[int(rng.integers(0, len(levels)))]
        else:
            level = rng.uniform(0.05, 0.5)
        seed = int(rng.integers(0, 2**63 - 1))
        assert (info["speed_kmh"], info["a_rst"], info["av_scale"]) == (speed, a_rst, level)
        assert env.episode_params()["irregularity"]["seed"] == seed
    # A fixed av_scale draws nothing: the same PSD seed as without one.
    fixed = MaglevEnv(av_scale=0.3, **SMALL_PSD)
    default = MaglevEnv(**SMALL_PSD)
    assert fixed.reset(seed=4)[1]["av_scale"] == 0.3 and default.reset(seed=4)[1]["av_scale"] == 1.0
    assert fixed.episode_params()["irregularity"]["seed"] == default.episode_params()["irregularity"]["seed"]


def test_av_scale_reset_option_forces_the_episodes_level():
    env = MaglevEnv(av_scale=[0.01, 0.1], **SMALL_PSD)
    _, info = env.reset(seed=0, options={"av_scale": 0.1})
    assert info["av_scale"] == 0.1
    _, info = env.reset(options={"av_scale": 7.0, "speed_kmh": 300.0})  # outside the levels
    assert (info["av_scale"], info["speed_kmh"]) == (7.0, 300.0)
    assert env.episode_params()["irregularity"]["av_scale"] == 7.0
    _, info = env.reset()  # drawn again
    assert info["av_scale"] in (0.01, 0.1)
    with pytest.raises(maglev_gym.ConfigError) as e:
        env.reset(options={"av_scale": -1.0})
    assert e.value.field == "av_scale" and "[0, 1000]" in e.value.allowed
    with pytest.raises(ValueError, match="av_scale"):
        env.reset(options={"av_scale": "smooth"})


@pytest.mark.parametrize(
    "av_scale, field",
    [
        (-1.0, "av_scale"),
        (2000.0, "av_scale"),
        (float("nan"), "av_scale"),
        ("rough", "av_scale"),
        ((0.5, 0.1), "av_scale"),
        ((-0.1, 0.5), "av_scale (low)"),
        ((0.1, 5000.0), "av_scale (high)"),
        ([], "av_scale"),
        ([0.1, -1.0], "av_scale (level)"),
        ({"lvls": [0.1]}, "av_scale"),
        # A tuple is a (low, high) range: three values are refused, not read as levels.
        ((0.1, 0.2, 0.3), "av_scale"),
        ((0.1,), "av_scale"),
    ],
)
def test_bad_av_scale_raises_config_error_naming_the_field(av_scale, field):
    with pytest.raises(maglev_gym.ConfigError) as e:
        MaglevEnv(av_scale=av_scale, **SMALL_PSD)
    assert isinstance(e.value, ValueError)
    assert e.value.field == field and e.value.allowed
    assert "av_scale" in str(e.value)


def test_roughness_index_channel_follows_the_track_quality():
    """obs[5] is ln(1 + RI / 0.1 m/s^2) of info["roughness_index"] (float32), inside its
    bounds [0, 10], and the index grows with av_scale on the same profile."""
    levels = list(maglev_gym._core.AV_SCALE_LEVELS)
    env = MaglevEnv(av_scale=levels, speed_kmh=350.0, irregularity="psd", config={"train.count": 3})
    assert env.observation_names[5] == "roughness_index"
    assert (env.observation_space.low[5], env.observation_space.high[5]) == (0.0, 10.0)
    final = []
    for level in levels:
        obs, info = env.reset(seed=1, options={"av_scale": level})
        assert obs[5] == np.float32(math.log(1.0 + info["roughness_index"] / 0.1))
        done = False
        while not done:  # the hand-over (index 0: the window starts at t = 0), then the window
            obs, _, term, trunc, info = env.step(np.zeros(3, np.float32))
            assert obs[5] == np.float32(math.log(1.0 + info["roughness_index"] / 0.1))
            assert env.observation_space.contains(obs)
            done = term or trunc
        assert info["av_scale"] == level
        final.append(info["roughness_index"])
    assert final[0] > 0.0 and all(a < b for a, b in zip(final, final[1:])), final


def test_constraint_cost_and_the_gap_guard():
    """info["cost"] is the band's constraint cost (Safety-Gymnasium's convention, not in the
    reward): 0 while the gap stays within gap_margin h0 of h0, the margin used beyond it
    (at most 1) otherwise, 2 on the step that leaves the band. With the gap guard in the
    configuration the comfort lqr design, held constant on twice the printed Av at 100 km/h,
    keeps the band it leaves without it, and info reports the guard's share of vehicle-steps."""
    design = {"control.lqr_body_weight": 1e10, "control.lqr_gap_weight": 1e7,
              "control.track_wavelength": 100.0}
    action = np.array(_core.action_of_gains("lqr", [1e10, 1e7, 100.0]), np.float32)

    def episode(guard):
        env = MaglevEnv(law="lqr", speed_kmh=100.0, av_scale=2.0, gap_limit=0.7,
                        gap_margin=0.3, w_gap=10.0,
                        config={**design, "control.guard": guard, "irregularity.kind": "psd",
                                "irregularity.seed": 2})
        env.reset(seed=0)
        done, costs = False, []
        while not done:
            _, _, done, _, info = env.step(action)
            costs.append(info["cost"])
        return costs, info

    costs, info = episode("none")
    assert info["left_gap_band"] == 1.0 and costs[-1] == 2.0
    assert all(0.0 <= c <= 1.0 for c in costs[:-1]) and info["guard_interventions"] == 0.0
    costs, info = episode("band")
    assert info["left_gap_band"] == 0.0 and info["status"] == "ok" and max(costs) < 2.0
    assert 0.0 < info["guard_interventions"] < 0.05


# ---------------------------------------------------------------------- peak and gap terms
def test_peak_terms_add_up_to_the_objective():
    env = MaglevEnv(w_peak=2.0, config={"train.count": 3})
    env.reset(seed=0)
    done, peak, costs = False, 0.0, []
    while not done:
        _, r, done, _, info = env.step(np.zeros(3, np.float32))
        peak += info["cost_peak"]
        terms = sum(info[k] for k in ("cost_acceleration", "cost_exceedance", "cost_effort",
                                      "cost_peak", "cost_gap"))
        assert info["cost_peak"] >= 0.0 and r == -info["reward_cost"]
        assert info["reward_cost"] == pytest.approx(min(terms, 10.0), rel=1e-12, abs=1e-15)
        costs.append(info["cost_peak"])
    assert info["status"] == "ok" and info["cost_gap"] == 0.0
    assert peak == pytest.approx(2.0 * info["a_v_max"] / info["a_rst"], rel=1e-9)
    assert sum(c > 0 for c in costs) > 1  # spread over the steps where the peak grows


def test_gap_term_and_leaving_the_gap_band():
    """w_gap charges the gap excursion beyond gap_margin, linearly up to gap_limit; leaving the
    band (1 -/+ gap_limit) h0 ends the episode with the failure penalty and left_gap_band = 1,
    where the default (gap_limit 1: only a lost levitation fails) goes on."""
    # The paper's launch (run_in 0): the gaps start at h0 and the band is left mid-episode.
    kw = dict(irregularity="psd", speed_kmh=500.0, config={"train.count": 3}, run_in=0.0)
    push = np.ones(3, np.float32)
    margin, limit = 0.1, 0.2
    env = MaglevEnv(w_gap=1.0, gap_margin=margin, gap_limit=limit, **kw)
    assert env.core.spec["gap_limit"] == limit
    env.reset(seed=0)
    done, steps, previous, charged = False, 0, 0.0, 0
    while not done:
        _, r, done, _, info = env.step(push)
        steps += 1
        if not done:
            assert info["left_gap_band"] == 0.0 and info["gap_excursion"] <= limit
            if info["gap_excursion"] <= margin:
                assert info["cost_gap"] == 0.0
            elif info["gap_excursion"] > previous:  # this period set the running maximum
                expected = (info["gap_excursion"] - margin) / (limit - margin)
                assert info["cost_gap"] == pytest.approx(expected, rel=1e-9)
                charged += 1
        previous = info["gap_excursion"]
    assert charged >= 1
    assert info["left_gap_band"] == 1.0 and info["gap_excursion"] > limit
    assert info["cost"] == 2.0  # the constraint cost of the step that left the band
    remaining = env.core.spec["max_episode_steps"] - steps
    assert r == -info["failure_penalty"] and info["reward_cost"] == 10.0
    assert 100.0 + 10.0 * remaining <= info["failure_penalty"] <= 100.0 + 10.0 * (remaining + 1)
    # The default band: the same passage is not failed at that step.
    default = MaglevEnv(**kw)
    default.reset(seed=0)
    for _ in range(steps):
        _, _, done, _, info = default.step(push)
    assert not done and info["left_gap_band"] == 0.0 and info["cost_gap"] == 0.0
    with pytest.raises(maglev_gym.ConfigError, match="gap_margin"):
        MaglevEnv(gap_limit=0.2, **kw)  # the default gap_margin 0.5 is beyond the band


# ---------------------------------------------------------------------- MaglevGraded-v0
def test_graded_env_is_maglev_with_the_graded_options():
    spec = gym.spec("MaglevGraded-v0")
    assert spec.entry_point == gym.spec("Maglev-v0").entry_point
    assert spec.vector_entry_point == gym.spec("Maglev-v0").vector_entry_point
    assert spec.kwargs == maglev_gym.GRADED
    graded = maglev_gym.GRADED
    assert graded["av_scale"] == [0.0, 0.01, 0.03, 0.1, 0.3, 1.0] == list(maglev_gym._core.AV_SCALE_LEVELS)
    assert (graded["irregularity"], graded["law"], graded["action_mode"]) == ("psd", "lqr", "gains")
    assert graded["speed_kmh"] == (100.0, 600.0) and graded["a_rst"] == (0.05, 0.20)
    assert graded["gap_limit"] == 0.7
    env = gym.make("MaglevGraded-v0")
    core = env.unwrapped.core
    assert core.options == MaglevEnv(**graded).core.options
    assert env.observation_space.shape == (90,) and env.action_space.shape == (3,)
    assert [c["name"] for c in core.spec["action"]] == ["q_a", "q_h", "track_wavelength"]
    assert core.spec["av_scale_levels"] == graded["av_scale"] and core.spec["psd"]
    seen = set()
    for seed in range(12):
        _, info = env.reset(seed=seed)
        assert info["av_scale"] in graded["av_scale"]
        assert 100.0 <= info["speed_kmh"] <= 600.0 and 0.05 <= info["a_rst"] <= 0.2
        seen.add(info["av_scale"])
    assert len(seen) >= 3


# ---------------------------------------------------------------------- MaglevLine-v0
def _line_episode(env, seed, action):
    obs, info = env.reset(seed=seed)
    observed, roughness = [obs], [info["roughness_index"]]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(action)
        observed.append(obs)
        roughness.append(info["roughness_index"])
        done = terminated or truncated
    return np.array(observed), np.array(roughness), info


def test_line_env_runs_a_fresh_mixed_line_per_episode():
    """``MaglevLine-v0``: the graded task on 20 spans of changing quality with the guard. An
    episode runs to the train's exit from the line ((20 L + N d) / v, within a control
    period), bit for bit again from the same seed; the windowed roughness index the
    observation carries rises and falls along the line (a passage-long RMS could only settle),
    and two seeds draw different lines."""
    spec = gym.spec("MaglevLine-v0")
    assert spec.kwargs == maglev_gym.LINE
    line = maglev_gym.LINE
    assert line["config"]["guideway.spans"] == 20 and line["config"]["control.guard"] == "band"
    env = gym.make("MaglevLine-v0")
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    obs, roughness, info = _line_episode(env, 7, action)
    assert info["status"] == "ok", info
    window = (20 * 30.0 + 12 * 25.0) / (info["speed_kmh"] / 3.6)
    assert window <= info["time"] < window + 0.05, (info["time"], window)
    again, roughness_again, _ = _line_episode(env, 7, action)
    assert np.array_equal(obs, again) and np.array_equal(roughness, roughness_again)
    # The windowed index falls somewhere by a factor 1.5 from an earlier peak (a change of
    # level: neighbouring levels differ by 1.5x or more, docs/model.md 5.10).
    peaks = np.maximum.accumulate(roughness)
    assert (roughness[10:] < peaks[10:] / 1.5).any(), roughness[::20]
    other, _, _ = _line_episode(env, 8, action)
    assert not np.array_equal(obs[:50], other[:50])
    # The side view draws the line's 21 supports (abutments and piers).
    view = gym.make("MaglevLine-v0", render_mode="rgb_array")
    view.reset(seed=7)
    img = view.render()
    from maglev_gym import render
    row = img[int(render.HEIGHT * 0.8)]
    pier = np.all(row == render._PIER, axis=1)
    assert np.count_nonzero(np.diff(pier.astype(int)) == 1) + int(pier[0]) == 21
