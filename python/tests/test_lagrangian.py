"""PPO-Lagrangian (maglev_gym.lagrangian): the multiplier's update, the shaped reward, the
episode costs and a PPO run whose multiplier moves the way the constraint says."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

from maglev_gym import _core  # noqa: E402
from maglev_gym.lagrangian import Lagrange, LagrangeCallback, LagrangianVecEnv  # noqa: E402
from maglev_gym.sb3 import MaglevSB3VecEnv  # noqa: E402

# A comfort lqr design held on twice the printed Av at 100 km/h leaves the band (the Rust test
# rl::tests::the_guard_keeps_a_policy_in_the_band): an episode with cost.
POOR = dict(
    law="lqr", speed_kmh=100.0, av_scale=2.0, gap_limit=0.7, gap_margin=0.3, w_gap=10.0,
    control_period=0.05,
    config={"irregularity.kind": "psd", "irregularity.seed": 2,
            "control.lqr_body_weight": 1e10, "control.lqr_gap_weight": 1e7,
            "control.track_wavelength": 100.0},
)


def test_multiplier_is_projected_gradient_ascent():
    lag = Lagrange(cost_limit=1.0, lr=0.5, multiplier=0.0)
    assert lag.update(3.0) == 1.0  # 0 + 0.5 (3 - 1)
    assert lag.update(2.0) == 1.5
    assert lag.update(0.0) == 1.0
    assert lag.update(-10.0) == 0.0  # clamped at 0
    assert lag.update(float("nan")) == 0.0  # no step on a non-finite cost
    assert [m for _, m in lag.history] == [1.0, 1.5, 1.0, 0.0, 0.0]
    for bad in (dict(cost_limit=-1.0), dict(cost_limit=1.0, lr=float("inf"))):
        with pytest.raises(ValueError, match="finite number >= 0"):
            Lagrange(**bad)


def test_shaped_reward_and_episode_cost():
    """The learner's reward is (r - lambda c) / (1 + lambda) step by step, and the finished
    episode's cost is the sum of its info["cost"]."""
    base = VecMonitor(MaglevSB3VecEnv(1, **POOR))
    plain = VecMonitor(MaglevSB3VecEnv(1, **POOR))
    lag = Lagrange(cost_limit=0.0, multiplier=2.0)
    venv = LagrangianVecEnv(base, lag)
    for v in (venv, plain):
        v.seed(0)
        v.reset()
    action = np.array([_core.action_of_gains("lqr", [1e10, 1e7, 100.0])], np.float32)
    total, done = 0.0, False
    while not done:
        _, shaped, dones, infos = venv.step(action)
        _, r, _, pinfos = plain.step(action)
        c = pinfos[0]["cost"]
        assert shaped[0] == pytest.approx((r[0] - 2.0 * c) / 3.0, rel=1e-6, abs=1e-6)
        total += c
        done = bool(dones[0])
    assert infos[0]["episode_cost"] == pytest.approx(total, rel=1e-12)
    assert venv.episode_costs == [infos[0]["episode_cost"]] and venv.episodes == 1
    assert total >= 2.0 and venv.violation_share() == 1.0  # it left the band
    assert venv.cost_rate() == pytest.approx(total / venv.steps)


def test_ppo_lagrangian_raises_the_multiplier_while_the_constraint_is_violated():
    """Two short PPO rollouts on the violating task: the mean episode cost is above the limit 0,
    so the multiplier grows from its start; the callback records the safe-RL figures."""
    lag = Lagrange(cost_limit=0.0, lr=0.1, multiplier=0.0)
    venv = LagrangianVecEnv(VecMonitor(MaglevSB3VecEnv(2, **POOR)), lag)
    venv.seed(0)
    callback = LagrangeCallback(venv)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=128, n_epochs=1, seed=0,
                device="cpu", policy_kwargs=dict(net_arch=[16, 16]))
    model.learn(total_timesteps=1024, callback=callback)
    assert callback.records, "no episode ended within the rollouts"
    steps, j_c, lam, rate, share = callback.records[-1]
    assert j_c > 0.0 and lam > 0.0 and lam == lag.multiplier
    assert 0.0 < rate and 0.0 <= share <= 1.0 and steps <= 1024
