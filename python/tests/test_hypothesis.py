"""Property-based tests (hypothesis) of what a Python user can hand the package: any ``make()``
arguments either build an environment that then steps inside its spaces, or raise a
``ValueError`` (``ConfigError`` for the options) naming the problem, never another exception;
any action either steps (finite, right shape: observation finite and in the space) or raises a
``ValueError`` and changes nothing (a twin that never saw it stays bit-identical).

Runs are derandomized (the same examples in every run, CI included)."""

import math

import gymnasium as gym
import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

import maglev_gym  # noqa: E402
from maglev_gym import MaglevEnv, MaglevVectorEnv  # noqa: E402

SETTINGS = dict(
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)

any_float = st.floats(allow_nan=True, allow_infinity=True)
near = st.floats(-5.0, 2000.0)
junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    any_float,
    st.text(max_size=8),
    st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.just(object()),
    st.just(np.float32(1.5)),
    st.just(np.array([1.0, 2.0])),
)
# Configuration overrides kept cheap to run (at most 4 vehicles, few modes): the point is the
# shape and type of what is handed over, not the size of the run (the memory guard has its own
# tests).
config_value = st.one_of(st.integers(-2, 4), st.floats(-1.0, 50.0), any_float, junk)
config = st.one_of(
    st.none(),
    junk,
    st.dictionaries(
        st.sampled_from(
            ["train.count", "guideway.modes", "control.ki", "control.kp", "train.spacing",
             "vehicle.p0", "solver.tolerance", "train.cout", "nosection.x", "train"]
        ),
        config_value,
        max_size=3,
    ).map(lambda d: {**d, "guideway.modes": 4} if "guideway.modes" not in d else d),
    st.just({"train": {"count": 2}}),
)
kwargs = st.fixed_dictionaries(
    {},
    optional={
        "preset": st.one_of(st.sampled_from(maglev_gym.PRESETS), junk),
        "config": config,
        "speed_kmh": st.one_of(
            st.none(), near, any_float, st.tuples(near, near), st.lists(near, max_size=3), junk
        ),
        "irregularity": st.one_of(st.sampled_from(["none", "psd", None]), junk),
        "law": st.one_of(st.sampled_from(["ems", "paper", "gap-feedback", "lqr", None]), junk),
        "av_scale": st.one_of(
            st.none(),
            st.floats(-1.0, 2000.0),
            any_float,
            st.tuples(st.floats(-0.5, 2.0), st.floats(-0.5, 2.0)),
            st.lists(st.floats(-0.5, 2.0), max_size=4),
            st.dictionaries(st.sampled_from(["levels", "lvls"]), st.lists(st.floats(0, 1), max_size=3), max_size=1),
            junk,
        ),
        "a_rst": st.one_of(
            st.floats(1e-7, 1e4), any_float, st.tuples(st.floats(1e-4, 3), st.floats(1e-4, 3)), junk
        ),
        "control_period": st.one_of(st.sampled_from([0.001, 0.01, 0.02, 0.0105]), any_float, junk),
        "action_mode": st.one_of(st.sampled_from(["gains", "voltage"]), junk),
        "voltage_limit": st.one_of(st.floats(0, 1e7), any_float, junk),
        "w_acc": st.one_of(st.floats(0, 1e10), any_float, junk),
        "w_peak": st.one_of(st.floats(0, 1e10), any_float, junk),
        "w_gap": st.one_of(st.floats(0, 1e10), any_float, junk),
        "gap_margin": st.one_of(st.floats(-0.5, 1.5), any_float, junk),
        "gap_limit": st.one_of(st.floats(-0.5, 1.5), any_float, junk),
        "cost_cap": st.one_of(st.floats(0, 1e10), any_float, junk),
        "loss_penalty": st.one_of(st.floats(0, 1e13), any_float, junk),
        "render_mode": st.one_of(st.sampled_from([None, "rgb_array", "human"]), junk),
    },
)


def in_space(space, obs):
    return obs.dtype == np.float32 and np.isfinite(obs).all() and space.contains(obs)


# gymnasium.make warns about a render_mode it does not know before the env refuses it.
@pytest.mark.filterwarnings("ignore:.*render_mode:UserWarning")
@pytest.mark.filterwarnings("ignore:.*rendering:UserWarning")
@settings(max_examples=300, **SETTINGS)
@given(kwargs)
def test_any_make_arguments_build_an_env_or_raise_value_error(kw):
    # gymnasium.make inspects render_mode itself (and fails on a non-string); the package's
    # own checks are those of the entry point.
    try:
        if isinstance(kw.get("render_mode"), (str, type(None))):
            env = gym.make("Maglev-v0", disable_env_checker=True, **kw)
        else:
            env = MaglevEnv(**kw)
    except ValueError as e:
        assert str(e)
        if isinstance(e, maglev_gym.ConfigError):
            assert e.field and e.allowed
        return
    obs, info = env.reset(seed=0)
    assert in_space(env.observation_space, obs)
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert in_space(env.observation_space, obs)
        assert math.isfinite(reward) and reward <= 0.0
        assert all(math.isfinite(v) for k, v in info.items() if k != "status")
        if terminated:
            break


SMALL = dict(config={"train.count": 2, "guideway.length": 20.0, "train.spacing": 10.0})
# The default (ems) gains action has 3 components.
shape3 = st.sampled_from([(3,), (2,), (1,), (4,), (), (3, 1), (1, 3), (0,)])
action = st.one_of(
    hnp.arrays(np.float32, (3,), elements=st.floats(width=32)),
    hnp.arrays(np.float32, (3,), elements=st.floats(-1.5, 1.5, width=32)),
    hnp.arrays(hnp.floating_dtypes() | hnp.integer_dtypes() | hnp.boolean_dtypes(), shape3),
    hnp.arrays(hnp.complex_number_dtypes(), (3,)),
    st.lists(st.one_of(any_float, st.integers(-(2**40), 2**40)), max_size=4),
    st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2)),
    st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
    junk,
)


def valid(a):
    """Whether `a` is an action the env must take: three finite real numbers."""
    try:
        arr = np.asarray(a)
    except Exception:
        return False
    if arr.dtype.kind not in "fiu" or arr.shape != (3,):
        return False
    with np.errstate(over="ignore", invalid="ignore"):
        return bool(np.isfinite(arr.astype(np.float32)).all())


@settings(max_examples=400, **SETTINGS)
@given(st.lists(action, min_size=1, max_size=12))
def test_any_actions_step_in_the_space_or_raise_value_error_without_effect(actions):
    env, twin = MaglevEnv(**SMALL), MaglevEnv(**SMALL)
    env.reset(seed=3)
    twin.reset(seed=3)
    for a in actions:
        if valid(a):
            out, ref = env.step(a), twin.step(np.asarray(a, dtype=np.float32))
            obs = out[0]
            assert in_space(env.observation_space, obs)
            assert obs.tobytes() == ref[0].tobytes() and out[1] == ref[1]
            assert math.isfinite(out[1])
            if out[2]:
                env.reset(seed=4)
                twin.reset(seed=4)
        else:
            with pytest.raises(ValueError):
                env.step(a)
    # Nothing refused left a trace.
    assert env.summary() == twin.summary()


@settings(max_examples=150, **SETTINGS)
@given(
    st.one_of(
        hnp.arrays(np.float32, (3, 3), elements=st.floats(width=32)),
        hnp.arrays(np.float64, st.sampled_from([(3, 3), (3, 2), (2, 3), (3,), (9,)])),
        junk,
    ),
    st.integers(0, 5),
)
def test_any_vector_actions_step_or_raise_without_effect(actions, warmup):
    envs, twin = MaglevVectorEnv(3, **SMALL), MaglevVectorEnv(3, **SMALL)
    envs.reset(seed=0)
    twin.reset(seed=0)
    good = np.zeros((3, 3), np.float32)
    for _ in range(warmup):
        envs.step(good)
        twin.step(good)
    with np.errstate(over="ignore", invalid="ignore"):
        ok = (
            isinstance(actions, np.ndarray)
            and actions.shape == (3, 3)
            and np.isfinite(actions.astype(np.float32)).all()
        )
    if ok:
        obs = envs.step(actions)[0]
        assert np.isfinite(obs).all() and envs.observation_space.contains(obs)
    else:
        with pytest.raises(ValueError):
            envs.step(actions)
        a, b = envs.step(good), twin.step(good)
        for x, y in zip(a[:4], b[:4]):
            assert x.tobytes() == y.tobytes()


def test_an_action_beyond_float32_is_named_not_warned():
    env = MaglevEnv(**SMALL)
    env.reset(seed=0)
    with np.errstate(all="raise"):
        with pytest.raises(ValueError, match=r"action\[1\] = -1e\+300 is beyond the float32 range"):
            env.step(np.array([0.0, -1e300, 0.0]))


level = st.floats(0.0, 1000.0)


@settings(max_examples=120, **SETTINGS)
@given(
    st.one_of(
        level,
        st.tuples(level, level),
        st.lists(level, min_size=1, max_size=5),
        st.floats(-10.0, 2000.0),
        st.tuples(st.floats(-1.0, 1e4), st.floats(-1.0, 1e4)),
        st.lists(st.one_of(st.floats(-1.0, 1e4), any_float), max_size=4),
    ),
    st.integers(0, 2**32 - 1),
)
def test_any_av_scale_draws_inside_what_was_given_or_raises_config_error(av_scale, seed):
    try:
        env = MaglevEnv(av_scale=av_scale, irregularity="psd", **SMALL)
    except maglev_gym.ConfigError as e:
        assert e.field.startswith("av_scale") and e.allowed
        return
    for k in range(3):
        drawn = env.reset(seed=seed + k)[1]["av_scale"]
        if isinstance(av_scale, list):
            assert drawn in av_scale
        elif isinstance(av_scale, tuple):
            assert av_scale[0] <= drawn <= av_scale[1]
        else:
            assert drawn == av_scale
