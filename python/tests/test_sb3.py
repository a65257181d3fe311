import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor  # noqa: E402

from maglev_gym import MaglevEnv  # noqa: E402
from maglev_gym.sb3 import MaglevSB3VecEnv  # noqa: E402

KW = dict(config={"train.count": 3}, speed_kmh=(300, 600))


def test_adapter_matches_dummy_vec_env():
    ours = MaglevSB3VecEnv(3, **KW)
    ref = DummyVecEnv([lambda: MaglevEnv(**KW) for _ in range(3)])
    ours.seed(42)
    ref.seed(42)
    assert np.array_equal(ours.reset(), ref.reset())
    assert ours.reset_infos[1]["speed_kmh"] == ref.reset_infos[1]["speed_kmh"]
    rng = np.random.default_rng(1)
    dones_seen = 0
    for t in range(250):
        a = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = ref.step(a)
        assert np.array_equal(o1, o2), t
        assert np.array_equal(r1, r2) and r1.dtype == r2.dtype
        assert np.array_equal(d1, d2)
        for x, y in zip(i1, i2):
            assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
            assert x["a_v_max"] == y["a_v_max"] and x["status"] == y["status"]
            if "terminal_observation" in y:
                dones_seen += 1
                assert np.array_equal(x["terminal_observation"], y["terminal_observation"])
    assert dones_seen >= 3
    assert ours.env_method("summary", indices=[0])[0]["steps"] >= 0
    assert ours.get_attr("render_mode") == [None] * 3
    assert ours.env_is_wrapped(object) == [False] * 3


def test_ppo_smoke_run_trains_and_saves(tmp_path):
    venv = VecMonitor(MaglevSB3VecEnv(4, **KW))
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=256,
        batch_size=256,
        n_epochs=2,
        seed=0,
        device="cpu",
        policy_kwargs=dict(net_arch=[32, 32]),
        verbose=0,
    )
    model.learn(total_timesteps=3072)
    assert model.num_timesteps >= 3072
    path = tmp_path / "ppo_maglev"
    model.save(path)
    loaded = PPO.load(path, device="cpu")
    obs = venv.reset()
    action, _ = loaded.predict(obs, deterministic=True)
    assert action.shape == (4, 3)
    assert len(model.ep_info_buffer) > 0  # whole passages were completed


def test_adapter_matches_dummy_vec_env_on_the_graded_task():
    """MaglevGraded-v0's options (lqr gains, av_scale levels, a_rst and speed ranges, gap band)
    through the adapter: the same data as DummyVecEnv of the single env, av_scale reset options
    included."""
    import maglev_gym

    kw = dict(maglev_gym.GRADED, config={"train.count": 2})
    ours = MaglevSB3VecEnv(3, **kw)
    ref = DummyVecEnv([lambda: MaglevEnv(**kw) for _ in range(3)])
    ours.seed(7)
    ref.seed(7)
    ours.set_options([{"av_scale": 0.3}, {}, {"av_scale": 1.0}])
    ref.set_options([{"av_scale": 0.3}, {}, {"av_scale": 1.0}])
    assert np.array_equal(ours.reset(), ref.reset())
    assert [i["av_scale"] for i in ours.reset_infos] == [i["av_scale"] for i in ref.reset_infos]
    assert ours.reset_infos[0]["av_scale"] == 0.3 and ours.reset_infos[2]["av_scale"] == 1.0
    rng = np.random.default_rng(3)
    dones_seen = 0
    for t in range(200):
        a = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = ref.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2), t
        for x, y in zip(i1, i2):
            assert x["av_scale"] == y["av_scale"] and x["left_gap_band"] == y["left_gap_band"]
            if "terminal_observation" in y:
                dones_seen += 1
                assert np.array_equal(x["terminal_observation"], y["terminal_observation"])
    assert dones_seen >= 3
