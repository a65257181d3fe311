import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space

import maglev_gym
from maglev_gym import MaglevEnv, MaglevVectorEnv

SMALL = dict(config={"train.count": 2, "guideway.length": 20.0, "train.spacing": 10.0})


def make_pair(n, autoreset_mode=AutoresetMode.NEXT_STEP, **kw):
    kw = {**SMALL, **kw}
    native = MaglevVectorEnv(n, autoreset_mode=autoreset_mode, **kw)
    sync = SyncVectorEnv(
        [lambda: MaglevEnv(**kw) for _ in range(n)], autoreset_mode=autoreset_mode
    )
    return native, sync


def test_make_vec_vector_entry_point():
    envs = gym.make_vec("Maglev-v0", num_envs=64, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, MaglevVectorEnv)
    assert envs.num_envs == 64
    assert envs.observation_space.shape == (64, 90)
    assert envs.action_space.shape == (64, 3)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = envs.reset(seed=0)
    assert obs.shape == (64, 90) and obs.dtype == np.float32
    obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
    assert rew.shape == (64,) and rew.dtype == np.float64
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_
    assert info["status"].shape == (64,) and info["_status"].all()
    envs.close()
    # Default vectorization mode picks the vector entry point too.
    envs = gym.make_vec("Maglev-v0", num_envs=2, speed_kmh=(100, 600))
    assert isinstance(envs.unwrapped, MaglevVectorEnv)


def test_vector_api_checks():
    """Gymnasium's vector API: spaces, batched returns inside the spaces, infos with masks,
    and compatibility with Gymnasium's vector wrappers."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        envs = MaglevVectorEnv(4, speed_kmh=(100, 600), **SMALL)
        assert isinstance(envs, gym.vector.VectorEnv)
        assert envs.single_observation_space.shape == (20,)  # 6 + 7 * 2
        assert envs.observation_space == batch_space(envs.single_observation_space, 4)
        assert envs.action_space == batch_space(envs.single_action_space, 4)
        assert isinstance(envs.metadata["autoreset_mode"], AutoresetMode)
        obs, info = envs.reset(seed=1)
        assert obs in envs.observation_space
        assert isinstance(info, dict)
        for k in ("status", "a_v_max", "a_g_max", "ki", "kp", "zeta"):
            assert info[k].shape == (4,) and info[f"_{k}"].all()
        envs.action_space.seed(0)
        for _ in range(200):
            obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
            assert obs in envs.observation_space
            assert not np.isnan(obs).any()
            assert rew.shape == term.shape == trunc.shape == (4,)
        # Data is not reused between calls.
        o1, *_ = envs.step(envs.action_space.sample())
        o2, *_ = envs.step(envs.action_space.sample())
        assert o1 is not o2 and not np.shares_memory(o1, o2)
        # Gymnasium vector wrappers work on it.
        wrapped = gym.wrappers.vector.RecordEpisodeStatistics(envs)
        wrapped = gym.wrappers.vector.NormalizeObservation(wrapped)
        wrapped.reset(seed=0)
        episodes = 0
        for _ in range(300):
            _, _, term, trunc, info = wrapped.step(envs.action_space.sample())
            if "episode" in info:
                episodes += int(info["_episode"].sum())
        assert episodes > 0
        envs.close()
        envs.close()  # closing twice is allowed


@pytest.mark.parametrize(
    "mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]
)
def test_native_matches_sync_vector_env_of_single_envs(mode):
    """Identical to Gymnasium's SyncVectorEnv over MaglevEnv: observations, rewards,
    terminations, truncations, infos, autoreset (several episodes per sub-env), with a track
    quality drawn per episode from levels."""
    kw = dict(speed_kmh=(200, 600), irregularity="psd", av_scale=[0.01, 0.1, 1.0])
    native, sync = make_pair(3, mode, **kw)
    o1, i1 = native.reset(seed=11)
    o2, i2 = sync.reset(seed=11)
    assert np.array_equal(o1, o2)
    assert np.array_equal(i1["speed_kmh"], i2["speed_kmh"])
    assert np.array_equal(i1["av_scale"], i2["av_scale"])
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(400):
        a = rng.uniform(-1, 1, size=(3, 3)).astype(np.float32)
        r1 = native.step(a)
        r2 = sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            assert np.array_equal(x, y), t
        for k in ("status", "a_v_max", "a_g_max", "ki", "kp", "zeta", "speed_kmh", "av_scale",
                  "roughness_index", "track_wavelength", "body_feedback"):
            assert np.array_equal(r1[4][k][r2[4][f"_{k}"]], r2[4][k][r2[4][f"_{k}"]]), (t, k)
        if mode == AutoresetMode.SAME_STEP and "final_obs" in r2[4]:
            assert np.array_equal(r1[4]["_final_obs"], r2[4]["_final_obs"])
            for i in np.flatnonzero(r2[4]["_final_obs"]):
                assert np.array_equal(r1[4]["final_obs"][i], r2[4]["final_obs"][i])
                assert r1[4]["final_info"]["a_v_max"][i] == r2[4]["final_info"]["a_v_max"][i]
        ends += int(r1[2].sum())
        if mode == AutoresetMode.DISABLED and r1[2].any():
            mask = r1[2].copy()
            o1, _ = native.reset(options={"reset_mask": mask})
            o2, _ = sync.reset(options={"reset_mask": mask.copy()})
            assert np.array_equal(o1, o2)
    assert ends >= 3


def test_vector_sub_env_matches_single_env():
    kw = dict(speed_kmh=(150, 500), irregularity="psd", config={"train.count": 3})
    envs = MaglevVectorEnv(4, **kw)
    obs, info = envs.reset(seed=100)
    singles = [MaglevEnv(**kw) for _ in range(4)]
    sobs = [e.reset(seed=100 + i)[0] for i, e in enumerate(singles)]
    assert np.array_equal(obs, np.array(sobs))
    assert len(set(info["speed_kmh"])) == 4  # per-environment speeds
    rng = np.random.default_rng(5)
    done = [False] * 4
    resets = 0
    for _ in range(300):
        a = rng.uniform(-1, 1, (4, 3)).astype(np.float32)
        obs, rew, term, *_ = envs.step(a)
        for i, e in enumerate(singles):
            if done[i]:  # next-step autoreset
                o, r, t = e.reset()[0], 0.0, False
                resets += 1
            else:
                o, r, t, *_ = e.step(a[i])
            done[i] = t
            assert obs[i].tobytes() == o.tobytes()
            assert rew[i] == r and term[i] == t
    assert resets >= 4


def test_vector_same_seed_identical_different_seed_differs():
    def run(seed):
        envs = MaglevVectorEnv(3, speed_kmh=(100, 600), **SMALL)
        envs.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(150):
            out.append(envs.step(rng.uniform(-1, 1, (3, 3)).astype(np.float32))[0])
        return np.array(out)

    a, b, c = run(3), run(3), run(4)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)


def test_seed_list_and_speed_options():
    envs = MaglevVectorEnv(3, speed_kmh=(100, 600), **SMALL)
    obs, info = envs.reset(seed=[5, None, 7], options={"speed_kmh": [120.0, 240.0, 360.0]})
    assert list(info["speed_kmh"]) == [120.0, 240.0, 360.0]
    single = MaglevEnv(speed_kmh=(100, 600), **SMALL)
    assert np.array_equal(obs[2], single.reset(seed=7, options={"speed_kmh": 360.0})[0])
    with pytest.raises(ValueError, match="one per"):
        envs.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.zeros(3, bool)})
    with pytest.raises(ValueError, match="only"):
        envs.reset(options={"bogus": 1})


def test_next_step_autoreset_semantics():
    envs = MaglevVectorEnv(2, law="paper", config={"train.count": 6})
    envs.reset(seed=0)
    zero = np.zeros((2, 2), np.float32)
    for _ in range(1000):
        obs, rew, term, trunc, info = envs.step(zero)
        if term.any():
            break
    assert term.all()  # identical sub-envs fail together
    assert (info["status"] == "levitation_lost").all()
    obs, rew, term, trunc, info = envs.step(np.full((2, 2), np.nan, np.float32))  # ignored: reset step
    assert (rew == 0).all() and not term.any()
    assert (info["time"] == 0).all() and (info["status"] == "ok").all()


def test_truncation_with_max_episode_steps():
    envs = MaglevVectorEnv(2, max_episode_steps=5, **SMALL)
    envs.reset(seed=0)
    for t in range(5):
        _, _, term, trunc, _ = envs.step(np.zeros((2, 3), np.float32))
    assert trunc.all() and not term.any()
    _, _, _, trunc, info = envs.step(np.zeros((2, 3), np.float32))
    assert not trunc.any() and (info["time"] == 0).all()


def test_vector_bad_actions():
    envs = MaglevVectorEnv(2, **SMALL)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        envs.step(np.zeros((3, 3), np.float32))
    with pytest.raises(ValueError, match="shape"):
        envs.step(np.zeros((2, 2), np.float32))  # the (Ki, zeta) action of the paper law
    with pytest.raises(ValueError, match="not finite"):
        envs.step(np.array([[0, 0, 0], [np.nan, 0, 0]], np.float32))
    with pytest.raises(ValueError, match="dtype"):
        envs.step(np.array([["a", "b", "c"], ["d", "e", "f"]]))
    with pytest.raises(ValueError, match="num_envs"):
        MaglevVectorEnv(0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        MaglevVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="count"):
        MaglevVectorEnv(2, config={"train.count": -1})
    envs.step(np.zeros((2, 3), np.float64))  # still usable, float64 accepted


def test_vector_render():
    envs = MaglevVectorEnv(2, render_mode="rgb_array", **SMALL)
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == (240, 640, 3)


def test_vector_options_are_the_single_env_options():
    envs = MaglevVectorEnv(2, speed_kmh=250.0, **SMALL)
    single = MaglevEnv(speed_kmh=250.0, **SMALL)
    assert envs.core.options == single.core.options
    assert envs.core.spec == single.core.spec
    with pytest.raises(maglev_gym.ConfigError, match="unknown field"):
        MaglevVectorEnv(2, speed=250.0)
    _, info = envs.reset(seed=0)
    assert set(k for k in info if not k.startswith("_")) == set(maglev_gym.STAT_NAMES)


def test_refused_step_has_no_side_effect():
    """A step refused for one sub-env's bad action leaves no trace: a sub-env due to autoreset
    draws the same speed and seed on the retry as it would have without the refusal."""
    kw = dict(law="paper", speed_kmh=(100, 600), config={"train.count": 2})
    a, b = MaglevVectorEnv(2, **kw), MaglevVectorEnv(2, **kw)
    a.reset(seed=3)
    b.reset(seed=3)
    zero = np.zeros((2, 2), np.float32)
    for _ in range(2000):
        _, _, term_a, _, _ = a.step(zero)
        b.step(zero)
        if term_a.any() and not term_a.all():
            break
    assert term_a.any() and not term_a.all(), "one sub-env must be due to reset, not both"
    bad = zero.copy()
    bad[np.flatnonzero(~term_a)[0]] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        a.step(bad)
    obs_a, rew_a, _, _, info_a = a.step(zero)
    obs_b, rew_b, _, _, info_b = b.step(zero)
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
    assert np.array_equal(info_a["speed_kmh"], info_b["speed_kmh"])


# ---------------------------------------------------------------------- track quality (av_scale)
@pytest.mark.parametrize("av_scale", [[0.0, 0.03, 0.3, 1.0], (0.01, 0.5)])
def test_vector_with_av_scale_is_the_single_env_bit_for_bit(av_scale):
    """With av_scale levels (or a range) each sub-env draws its episode's track quality from its
    own generator as the single env does (speed, a_rst, av_scale, seed), through next-step
    autoresets: observations, rewards, terminations and the drawn levels agree bit for bit."""
    kw = dict(speed_kmh=(300, 600), a_rst=(0.05, 0.2), av_scale=av_scale, irregularity="psd",
              law="lqr", **SMALL)
    envs = MaglevVectorEnv(4, **kw)
    assert envs.single_action_space.shape == (3,)
    singles = [MaglevEnv(**kw) for _ in range(4)]
    obs, info = envs.reset(seed=20)
    for i, env in enumerate(singles):
        o, inf = env.reset(seed=20 + i)
        assert o.tobytes() == obs[i].tobytes()
        assert inf["av_scale"] == info["av_scale"][i] and inf["speed_kmh"] == info["speed_kmh"][i]
    drawn = set(info["av_scale"])
    rng = np.random.default_rng(2)
    done = [False] * 4
    resets = 0
    for t in range(250):
        a = rng.uniform(-1, 1, (4, 3)).astype(np.float32)
        obs, rew, term, _, info = envs.step(a)
        for i, env in enumerate(singles):
            if done[i]:  # next-step autoreset: the single env draws the next episode alike
                o, inf = env.reset()
                r, te = 0.0, False
                resets += 1
            else:
                o, r, te, _, inf = env.step(a[i])
            done[i] = te
            assert obs[i].tobytes() == o.tobytes(), (t, i)
            assert rew[i] == r and term[i] == te
            assert info["av_scale"][i] == inf["av_scale"] and info["roughness_index"][i] == inf["roughness_index"]
            drawn.add(inf["av_scale"])
    assert resets >= 4
    if isinstance(av_scale, list):
        assert drawn <= set(av_scale) and len(drawn) >= 2
    else:
        assert all(0.01 <= s <= 0.5 for s in drawn)


def test_vector_av_scale_reset_options():
    envs = MaglevVectorEnv(3, av_scale=[0.01, 0.1], irregularity="psd", **SMALL)
    _, info = envs.reset(seed=0, options={"av_scale": [0.0, 0.3, 7.0]})
    assert list(info["av_scale"]) == [0.0, 0.3, 7.0]
    single = MaglevEnv(av_scale=[0.01, 0.1], irregularity="psd", **SMALL)
    obs, info = envs.reset(seed=5, options={"av_scale": 0.3})
    assert list(info["av_scale"]) == [0.3] * 3 and obs.shape == (3, 20)
    assert obs[1].tobytes() == single.reset(seed=6, options={"av_scale": 0.3})[0].tobytes()
    _, info = envs.reset(options={"av_scale": [None, 0.5, None]})  # None: drawn
    assert info["av_scale"][1] == 0.5 and set(info["av_scale"][[0, 2]]) <= {0.01, 0.1}
    with pytest.raises(ValueError, match="3 entries"):
        envs.reset(options={"av_scale": [0.1, 0.2]})
    with pytest.raises(maglev_gym.ConfigError) as e:
        envs.reset(options={"av_scale": -1.0})
    assert e.value.field == "av_scale"
    with pytest.raises(maglev_gym.ConfigError) as e:
        MaglevVectorEnv(2, av_scale=[0.1, -1.0], **SMALL)
    assert e.value.field == "av_scale (level)"


def test_make_vec_graded():
    envs = gym.make_vec("MaglevGraded-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, MaglevVectorEnv)
    assert envs.unwrapped.core.options == MaglevEnv(**maglev_gym.GRADED).core.options
    assert envs.action_space.shape == (3, 3) and envs.observation_space.shape == (3, 90)
    _, info = envs.reset(seed=0)
    assert set(info["av_scale"]) <= set(maglev_gym.GRADED["av_scale"])


def test_the_spec_lists_the_draws_and_the_core_takes_a_row_per_env():
    envs = MaglevVectorEnv(2, config={"train.count": 2}, a_rst=(0.05, 0.2), av_scale=[0.0, 0.1])
    draws = envs.core.spec["draws"]
    assert [d["name"] for d in draws] == ["speed_kmh", "a_rst", "av_scale"]
    assert [d["unit"] for d in draws] == ["km/h", "m/s^2", ""]
    assert tuple(draws[1]["range"]) == (0.05, 0.2) and tuple(draws[1]["bounds"]) == (0.001, 2.0)
    assert draws[2]["levels"] == [0.0, 0.1] and draws[0]["levels"] == []
    # The former keys are the table's: <stem>_range, <stem>_levels.
    assert tuple(envs.core.spec["speed_range"]) == tuple(draws[0]["range"])
    with pytest.raises(ValueError, match=r"draws have shape \[2, 2\], expected \[2, 3\]"):
        envs.core.reset(np.ones(2, bool), np.zeros(2, np.uint64), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="draws has 2 values, expected 3"):
        envs.core.reset1(0, [300.0, 0.1])
    with pytest.raises(maglev_gym.ConfigError) as e:
        envs.core.reset(np.ones(2, bool), np.zeros(2, np.uint64), np.array([[300.0, 0.1, 0.0], [0.0, 0.1, 0.0]]))
    assert e.value.field == "speed_kmh" and "[1, 2000] km/h" in e.value.allowed


def test_final_info_of_a_single_environment_is_its_own_memory():
    """SAME_STEP autoreset of one sub-environment: the final info is the finished episode's
    statistics (its steps, its left_gap_band), not the next episode's reset (a regression: a
    single environment's info columns were views of the core's buffer)."""
    from maglev_gym import _core

    design = {"irregularity.kind": "psd", "irregularity.seed": 2,
              "control.lqr_body_weight": 1e10, "control.lqr_gap_weight": 1e7,
              "control.track_wavelength": 100.0}
    action = np.array([_core.action_of_gains("lqr", [1e10, 1e7, 100.0])], np.float32)
    env = MaglevVectorEnv(1, autoreset_mode=AutoresetMode.SAME_STEP, law="lqr", speed_kmh=100.0,
                          av_scale=2.0, gap_limit=0.7, gap_margin=0.3, w_gap=10.0,
                          control_period=0.05, config=design)
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, term, trunc, info = env.step(action)
        steps += 1
        if term[0] or trunc[0]:
            break
    final = info["final_info"]
    assert final["steps"][0] == steps and info["steps"][0] == 0
    assert final["left_gap_band"][0] == 1.0 and final["cost"][0] == 2.0
