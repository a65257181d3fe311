"""a_rst as an observation channel: a number or a (low, high) range sampled per episode,
overridable at reset; the single and the vector env agree bit for bit."""

import pickle

import numpy as np
import pytest

import maglev_gym
from maglev_gym import MaglevEnv, MaglevVectorEnv

SMALL = {"config": {"train.count": 3}}
A_RST = 4  # the a_rst channel
BODY_1 = 7  # car_body_acceleration_1 (after the 6 train channels and gap_deviation_1)


def test_channel_layout_and_bounds():
    env = MaglevEnv(**SMALL)
    names = env.observation_names
    assert len(names) == 6 + 7 * 3
    assert names[:6] == [
        "speed", "position", "mid_span_deflection", "mid_span_acceleration", "a_rst", "roughness_index"
    ]
    assert names[BODY_1] == "car_body_acceleration_1"
    assert (env.observation_space.low[A_RST], env.observation_space.high[A_RST]) == (0.0, 10.0)
    assert maglev_gym.OPTIONS["a_rst"] == maglev_gym._core.DEFAULT_A_RST == 0.1
    assert tuple(env.core.spec["a_rst_range"]) == (0.1, 0.1)


def test_the_default_a_rst_is_the_cores():
    # One constant (maglev_env::benchmark::DEFAULT_A_RST): the env's option default, the
    # keyword's default and the episode draw's.
    import inspect

    from maglev_gym._config import draw_episode

    default = maglev_gym._core.DEFAULT_A_RST
    assert inspect.signature(MaglevEnv).parameters["a_rst"].default == default
    assert inspect.signature(draw_episode).parameters["a_rst_range"].default == (default, default)
    assert maglev_gym.OPTIONS["a_rst"] == default


def test_a_rst_is_sampled_within_the_range_and_deterministic_per_seed():
    env = MaglevEnv(a_rst=(0.05, 0.20), **SMALL)
    assert tuple(env.core.spec["a_rst_range"]) == (0.05, 0.2)
    drawn = []
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        a = info["a_rst"]
        assert 0.05 <= a <= 0.20
        assert obs[A_RST] == np.float32(a / 0.2)
        again, info2 = MaglevEnv(a_rst=(0.05, 0.20), **SMALL).reset(seed=seed)
        assert info2["a_rst"] == a and again.tobytes() == obs.tobytes()
        drawn.append(a)
    assert len(set(drawn)) == 20 and max(drawn) - min(drawn) > 0.07
    # The draw is np_random's: speed first (fixed here: nothing drawn), then a_rst.
    rng = np.random.Generator(np.random.PCG64(3))
    assert MaglevEnv(a_rst=(0.05, 0.20), **SMALL).reset(seed=3)[1]["a_rst"] == rng.uniform(0.05, 0.20)
    # A fixed a_rst draws nothing: the speed draw of a speed range is unchanged by a_rst.
    fixed = MaglevEnv(speed_kmh=(100, 600), a_rst=0.15, **SMALL).reset(seed=4)[1]
    default = MaglevEnv(speed_kmh=(100, 600), **SMALL).reset(seed=4)[1]
    assert fixed["speed_kmh"] == default["speed_kmh"] and fixed["a_rst"] == 0.15


def test_reset_option_overrides_the_draw():
    env = MaglevEnv(a_rst=(0.05, 0.20), **SMALL)
    obs, info = env.reset(seed=0, options={"a_rst": 0.15})
    assert info["a_rst"] == 0.15 and obs[A_RST] == np.float32(0.15 / 0.2)
    # Outside the training range but within the accepted bounds.
    obs, info = env.reset(options={"a_rst": 0.5, "speed_kmh": 300.0})
    assert (info["a_rst"], info["speed_kmh"]) == (0.5, 300.0) and obs[A_RST] == np.float32(2.5)
    envs = MaglevVectorEnv(3, a_rst=(0.05, 0.20), **SMALL)
    obs, info = envs.reset(seed=1, options={"a_rst": [0.05, 0.1, 0.2]})
    assert list(info["a_rst"]) == [0.05, 0.1, 0.2]
    assert list(obs[:, A_RST]) == [np.float32(0.25), np.float32(0.5), np.float32(1.0)]
    obs, info = envs.reset(options={"a_rst": 0.12})
    assert list(info["a_rst"]) == [0.12] * 3
    with pytest.raises(ValueError, match="3 entries"):
        envs.reset(options={"a_rst": [0.1, 0.2]})


def test_channel_and_cost_follow_the_episode_a_rst():
    env = MaglevEnv(a_rst=(0.05, 0.20), **SMALL)
    out = {}
    for a in (0.05, 0.2):
        env.reset(seed=0, options={"a_rst": a, "speed_kmh": 360.0})
        for _ in range(60):
            obs, reward, _, _, info = env.step(np.array([0.3, -0.2, 0.1], np.float32))
        out[a] = (obs, info)
    (o1, i1), (o2, i2) = out[0.05], out[0.2]
    # Same passage: a_rst only scales the body channel and the acceleration cost.
    assert i1["a_v_max"] == i2["a_v_max"]
    assert (o1[A_RST], o2[A_RST]) == (np.float32(0.25), np.float32(1.0))
    assert o1[BODY_1] != 0.0 and abs(o1[BODY_1] / o2[BODY_1] - 4.0) < 1e-5
    assert abs(i1["cost_acceleration"] / i2["cost_acceleration"] - 16.0) < 1e-9


def test_vector_env_equals_single_env_bit_for_bit_with_an_a_rst_range():
    kw = dict(speed_kmh=(200, 500), a_rst=(0.05, 0.20), irregularity="psd", **SMALL)
    envs = MaglevVectorEnv(3, **kw)
    singles = [MaglevEnv(**kw) for _ in range(3)]
    obs, info = envs.reset(seed=10)
    for i, env in enumerate(singles):
        o, inf = env.reset(seed=10 + i)
        assert o.tobytes() == obs[i].tobytes() and inf["a_rst"] == info["a_rst"][i]
    rng = np.random.default_rng(0)
    for t in range(80):
        a = rng.uniform(-1, 1, envs.action_space.shape).astype(np.float32)
        obs, rew, term, _, info = envs.step(a)
        for i, env in enumerate(singles):
            o, r, te, _, inf = env.step(a[i])
            assert o.tobytes() == obs[i].tobytes(), (t, i)
            assert r == rew[i] and te == term[i] and inf["a_rst"] == info["a_rst"][i]
        if term.any():  # the vector env resets on the next step, the single ones do not
            break
    assert t > 40


def test_a_rst_survives_pickle_and_copy():
    env = MaglevEnv(a_rst=(0.05, 0.20), **SMALL)
    env.reset(seed=5)
    for _ in range(20):
        env.step(np.array([0.1, 0.4, -0.2], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = np.array([-0.3, 0.2, 0.6], np.float32)
    o1, r1, *_, i1 = env.step(a)
    o2, r2, *_, i2 = clone.step(a)
    assert o1.tobytes() == o2.tobytes() and r1 == r2 and i1 == i2
    assert 0.05 <= i1["a_rst"] <= 0.2


@pytest.mark.parametrize(
    "a_rst, field, value",
    [
        (-1.0, "a_rst", "-1"),
        (5.0, "a_rst", "5"),
        ((0.0, 0.1), "a_rst (low)", "0"),
        ((0.05, 3.0), "a_rst (high)", "3"),
        ((0.2, 0.05), "a_rst", "(0.2, 0.05)"),
    ],
)
def test_bad_a_rst_options_name_field_value_and_range(a_rst, field, value):
    with pytest.raises(maglev_gym.ConfigError) as e:
        MaglevEnv(a_rst=a_rst)
    assert (e.value.field, e.value.value) == (field, value)
    assert "[0.001, 2]" in e.value.allowed or "low <= high" in e.value.allowed


def test_bad_a_rst_reset_options():
    env = MaglevEnv(a_rst=(0.05, 0.2))
    with pytest.raises(maglev_gym.ConfigError) as e:
        env.reset(options={"a_rst": 3.0})
    assert e.value.field == "a_rst" and "configured range [0.05, 0.2]" in e.value.allowed
    with pytest.raises(maglev_gym.ConfigError):
        env.reset(options={"a_rst": float("nan")})
    with pytest.raises(ValueError, match="a_rst"):
        env.reset(options={"a_rst": "much"})
    with pytest.raises(ValueError, match="only 'speed_kmh', 'a_rst' and 'av_scale'"):
        env.reset(options={"a_rts": 0.1})


@pytest.mark.parametrize("seed", [1001, 1002])
def test_zero_voltage_correction_on_the_psd_guideway_is_simulate(seed):
    """The evaluation's irregular guideway is the one of
    ``trainer simulate --set irregularity.kind=psd --set irregularity.seed=SEED``: with a zero
    voltage correction the RL passage is maglev_gym.simulate's, bit for bit (without a
    hand-over, as ``simulate`` runs the train in; within 1e-9 with one: test_alignment)."""
    from maglev_gym.experiments import case_env_kwargs, evaluate_policy, evaluation_cases

    class Zero:
        def predict(self, obs, deterministic=True):
            return np.zeros((obs.shape[0], 12), np.float32), None

    case = [c for c in evaluation_cases(["irregular"]) if c["seed"] == seed][0]
    assert case["condition"] == "irregular" and case["speeds"] == [float(v) for v in range(100, 601, 50)]
    kw = dict(preset="resonance", speed_kmh=[100, 600], a_rst=[0.05, 0.2], action_mode="voltage", hand_over=0.0)
    speeds = [150.0, 450.0, 600.0]
    rows = evaluate_policy(Zero(), case_env_kwargs(kw, case["config"]), speeds, [0.1])
    for r in rows:
        ref = maglev_gym.simulate(
            "resonance",
            {"irregularity.kind": "psd", "irregularity.seed": seed, "train.speed_kmh": r["speed_kmh"]},
        )
        smooth = maglev_gym.simulate("resonance", {"train.speed_kmh": r["speed_kmh"]})
        assert r["a_v_max"] == ref["a_v_max"] and r["a_g_max"] == ref["a_g_max"]
        assert r["energy_j"] == ref["energy_j"] and r["status"] == ref["status"]
        assert r["a_v_max"] != smooth["a_v_max"]
        # voltage mode: the configuration's fixed gains.
        start = MaglevEnv(action_mode="voltage").reset(seed=0)[1]
        assert (r["ki"], r["kp"]) == (start["ki"], start["kp"]) == (2.28, start["kp"])


def test_velocity_and_stroke_channels():
    """Channels 10-12 + 7k: car_body_velocity (y2' / 0.01 m/s), suspension_stroke
    ((y2 - y1) / 1 mm), magnet_velocity (y1' / 0.01 m/s); they move during a passage, stay
    inside their bounds and respond to a voltage correction (the Rust test
    `velocity_and_stroke_channels_are_the_simulations_dofs_scaled` checks them against the
    simulation's dofs)."""
    env = MaglevEnv(action_mode="voltage", voltage_limit=40.0, speed_kmh=360.0, **SMALL)
    names = env.observation_names
    for k in range(3):
        base = 6 + 7 * k
        assert names[base + 4 : base + 7] == [
            f"car_body_velocity_{k + 1}",
            f"suspension_stroke_{k + 1}",
            f"magnet_velocity_{k + 1}",
        ]
        for j in range(base + 4, base + 7):
            assert (env.observation_space.low[j], env.observation_space.high[j]) == (-20.0, 20.0)
    new = [j for j, n in enumerate(names) if n.startswith(("car_body_velocity", "suspension_stroke", "magnet_velocity"))]
    traces = {}
    for push in (0.0, 0.5):
        obs, _ = env.reset(seed=0)
        rows = []
        for _ in range(60):
            obs, _, terminated, _, _ = env.step(np.full(3, push, dtype=np.float32))
            assert env.observation_space.contains(obs)
            rows.append(obs[new])
            if terminated:
                break
        traces[push] = np.array(rows)
    assert np.abs(traces[0.0]).max() > 0.01
    assert not np.array_equal(traces[0.0], traces[0.5])
