"""Copies of the environments: ``copy.deepcopy`` and ``pickle`` of a ``MaglevEnv`` and of a
``MaglevVectorEnv`` made mid-episode continue bit for bit like the original (Rust state, numpy
generators, episode counters, autoreset flags), and the memory guard of the constructors."""

import copy
import pickle
import resource
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import maglev_gym
from maglev_gym import ConfigError, MaglevEnv, MaglevVectorEnv, _core

# Short passages (2 vehicles over a 20 m span) on the paper's irregular guideway with a speed
# drawn per episode: every copy must carry the generator that draws them. A hand-over of 0.2 s
# (the first step plays the run-in, 20 steps of hand-over, then the window): copies are made in
# the hand-over and in the window, and episodes cross both.
OPTIONS = dict(
    config={"train.count": 2, "guideway.length": 20.0, "train.spacing": 10.0},
    speed_kmh=(200.0, 450.0),
    irregularity="psd",
    hand_over=0.2,
)
COPIES = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
}


def same(a, b):
    """Bit-identical arrays (dtype, shape and every bit, NaN included)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype == object:
        return all(same(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(a, b))
    return a.tobytes() == b.tobytes()


def same_info(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], dict):
            same_info(a[k], b[k])
        elif isinstance(a[k], np.ndarray):
            assert same(a[k], b[k]), k
        else:
            assert type(a[k]) is type(b[k]) and (a[k] == b[k] or a[k] != a[k]), k


def step_both(a, b, actions):
    out_a, out_b = a.step(actions), b.step(actions)
    for x, y in zip(out_a[:4], out_b[:4]):
        assert same(x, y)
    same_info(out_a[4], out_b[4])
    return out_a


@pytest.mark.parametrize("how", COPIES)
@pytest.mark.parametrize("action_mode", ["gains", "voltage"])
def test_single_env_copy_continues_bit_for_bit(how, action_mode):
    env = MaglevEnv(action_mode=action_mode, **OPTIONS)
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    draw = lambda: rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)  # noqa: E731
    for _ in range(17):
        env.step(draw())
    clone = COPIES[how](env)
    assert clone.core is not env.core
    assert same(clone._obs, env._obs) and clone._obs.base is not env._obs.base
    episodes = 0
    for _ in range(400):
        out = step_both(env, clone, draw())
        if out[2]:
            episodes += 1
            # No seed: the next episode's speed and PSD seed come from the copied generator.
            (o1, i1), (o2, i2) = env.reset(), clone.reset()
            assert same(o1, o2)
            same_info(i1, i2)
            assert env.episode_params() == clone.episode_params()
    assert episodes >= 3
    # The copy is independent: stepping one leaves the other where it was.
    before = env._obs.copy()
    clone.step(draw())
    assert same(env._obs, before)


def test_wrapped_env_from_make_pickles_and_summaries_agree():
    env = gym.make("Maglev-v0", **OPTIONS)
    env.reset(seed=2)
    for _ in range(9):
        env.step(np.array([0.3, -0.4, 0.2], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    assert clone.unwrapped.summary() == env.unwrapped.summary()
    for _ in range(5):
        step_both(env, clone, np.array([-0.7, 0.9, -0.1], np.float32))
    assert clone.unwrapped.summary() == env.unwrapped.summary()


def test_a_fresh_env_copies_and_steps_without_reset():
    env = MaglevEnv(**OPTIONS)
    for how in COPIES.values():
        clone = how(env)
        assert same(clone.core.obs, env.core.obs)


@pytest.mark.parametrize("how", COPIES)
@pytest.mark.parametrize(
    "mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]
)
def test_vector_env_copy_continues_bit_for_bit(how, mode):
    envs = MaglevVectorEnv(5, autoreset_mode=mode, max_episode_steps=60, **OPTIONS)
    envs.reset(seed=11)
    rng = np.random.default_rng(4)
    draw = lambda: rng.uniform(-1, 1, envs.action_space.shape).astype(np.float32)  # noqa: E731
    # Step until a sub-env is due to reset (next-step) / was just reset (same-step), so that
    # the copy carries pending autoreset flags and mid-episode states side by side.
    for _ in range(200):
        _, _, term, trunc, _ = envs.step(draw())
        if (term | trunc).any() and not (term | trunc).all():
            break
    assert (term | trunc).any()
    clone = COPIES[how](envs)
    assert same(clone._autoreset, envs._autoreset)
    for _ in range(150):
        _, _, term, trunc, _ = step_both(envs, clone, draw())
        if mode == AutoresetMode.DISABLED and (term | trunc).any():
            mask = term | trunc
            (o1, i1) = envs.reset(options={"reset_mask": mask})
            (o2, i2) = clone.reset(options={"reset_mask": mask})
            assert same(o1, o2)
            same_info(i1, i2)
    for i in range(5):
        assert envs.summary(i) == clone.summary(i)


def test_a_corrupt_or_foreign_state_is_refused():
    core = _core.Core(2, {"config": OPTIONS["config"]})
    # The draws of each start, a column per spec["draws"] entry (speed_kmh, a_rst, av_scale).
    assert [d["name"] for d in core.spec["draws"]] == ["speed_kmh", "a_rst", "av_scale"]
    core.reset(np.ones(2, bool), np.zeros(2, np.uint64), np.array([[300.0, 0.1, 1.0], [350.0, 0.1, 0.3]]))
    for _ in range(5):
        core.step(
            np.full((2, 3), 0.5, np.float32), np.zeros(2, bool), np.zeros(2, np.uint64), np.zeros((2, 3)),
        )
    state = core.__getstate__()
    assert state["format"] == 3
    # A record is the episode's start (speed, seed, a_rst, av_scale) and its actions.
    assert [r[0] for r in state["records"]] == [(300.0, 0, 0.1, 1.0), (350.0, 0, 0.1, 0.3)]
    args = core.__getnewargs__()
    tampered = dict(state)
    start, actions = state["records"][1]
    actions = actions.copy()
    actions[3] = -0.5
    tampered["records"] = [state["records"][0], (start, actions)]
    fresh = _core.Core(*args)
    with pytest.raises(ValueError, match="environment 1: the replayed episode does not reproduce"):
        fresh.__setstate__(tampered)
    for key, value, match in [
        ("format", 99, "format 99"),
        ("format", 2, "format 2"),  # the records before av_scale
        ("records", state["records"][:1], "1 records for 2 environments"),
        ("obs", np.zeros((2, 3), np.float32), "buffer shapes"),
    ]:
        with pytest.raises(ValueError, match=match):
            _core.Core(*args).__setstate__({**state, key: value})
    with pytest.raises(ValueError, match="whole number of actions"):
        _core.Core(*args).__setstate__(
            {**state, "records": [(start, np.zeros(4, np.float32))] * 2}
        )
    good = _core.Core(*args)
    good.__setstate__(state)
    assert same(good.obs, core.obs) and same(good.stats, core.stats)


# ---------------------------------------------------------------------- memory guard
def test_too_large_a_batch_raises_quickly_without_allocating():
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB
    t = time.perf_counter()
    with pytest.raises(maglev_gym.MemoryLimitError) as e:
        MaglevVectorEnv(65536, config={"train.count": 1000})
    assert time.perf_counter() - t < 2.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss < 200 * 1024
    err = e.value
    assert isinstance(err, ConfigError) and isinstance(err, MemoryError)
    assert isinstance(err, ValueError)
    assert err.field == "memory"
    assert "num_envs = 65536" in err.value and "GiB" in err.value
    assert "at most 8.0 GiB" in err.allowed and "MAGLEV_GYM_MAX_MEMORY" in err.allowed
    with pytest.raises(MemoryError):
        gym.make_vec("Maglev-v0", num_envs=65536, config={"train.count": 1000})
    estimate = maglev_gym.memory_estimate(num_envs=65536, config={"train.count": 1000})
    assert 40e9 < estimate["total"] < 70e9 and estimate["limit"] == 8 << 30


def test_memory_bound_follows_the_environment_variable(monkeypatch):
    one = maglev_gym.memory_estimate()["total"]
    many = maglev_gym.memory_estimate(num_envs=1000)["total"]
    assert one < 1 << 20 < many
    monkeypatch.setenv("MAGLEV_GYM_MAX_MEMORY", "1M")
    MaglevEnv()
    with pytest.raises(maglev_gym.MemoryLimitError, match="set by MAGLEV_GYM_MAX_MEMORY"):
        MaglevVectorEnv(1000)
    monkeypatch.setenv("MAGLEV_GYM_MAX_MEMORY", "lots")
    with pytest.raises(ConfigError) as e:
        MaglevEnv()
    assert e.value.field == "MAGLEV_GYM_MAX_MEMORY" and "'lots'" not in e.value.allowed
    monkeypatch.setenv("MAGLEV_GYM_MAX_MEMORY", "64G")
    assert maglev_gym.memory_estimate()["limit"] == 64 << 30


def test_memory_estimate_arguments():
    assert maglev_gym.memory_estimate(np.int64(2))["num_envs"] == 2
    for bad in (0, -1, True, 2.5, "3"):
        with pytest.raises(ValueError, match="num_envs"):
            maglev_gym.memory_estimate(bad)
    with pytest.raises(ConfigError) as e:
        maglev_gym.memory_estimate(2, a_rst=-1.0)
    assert e.value.field == "a_rst"
