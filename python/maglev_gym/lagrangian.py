"""PPO-Lagrangian on stable-baselines3: the gap band as a constraint, not a penalty.

The constrained problem (Altman's CMDP, as OmniSafe and Safety-Gymnasium pose it): maximise the
return subject to the expected episode cost J_c = E[sum_t c_t] <= d, with c_t the environment's
constraint cost ``info["cost"]`` (``docs/model.md`` 5.12: the gap margin used beyond
``gap_margin``, plus 1 on the step that leaves the band). The Lagrangian relaxation
max_pi min_{lambda >= 0} J_r - lambda (J_c - d) is solved by alternating:

* the policy step: PPO on the reward (r_t - lambda c_t) / (1 + lambda) (OmniSafe's PPOLag
  scales the combined advantage by 1 / (1 + lambda) so that the reward's scale does not
  vanish as lambda grows; for a fixed lambda within one rollout the advantage of this reward is
  that combination);
* the multiplier step, after each rollout: lambda <- max(0, lambda + lr (J_c - d)), J_c the
  mean cost of the episodes that ended during the rollout (OmniSafe's ``Lagrange``: gradient
  ascent on -lambda (J_c - d), clamped at 0).

stable-baselines3 has no Lagrangian method; this module is the wrapper
(:class:`LagrangianVecEnv`), the multiplier (:class:`Lagrange`) and the callback that updates
it (:class:`LagrangeCallback`). Requires ``stable-baselines3`` (the ``rl`` extra)::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from maglev_gym.lagrangian import Lagrange, LagrangeCallback, LagrangianVecEnv
    from maglev_gym.sb3 import MaglevSB3VecEnv

    lagrange = Lagrange(cost_limit=1.0)
    venv = LagrangianVecEnv(VecMonitor(MaglevSB3VecEnv(8, **maglev_gym.GRADED)), lagrange)
    PPO("MlpPolicy", venv).learn(100_000, callback=LagrangeCallback(venv))
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, List, Tuple

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

__all__ = ["Lagrange", "LagrangianVecEnv", "LagrangeCallback"]


@dataclass
class Lagrange:
    """The multiplier lambda >= 0 of the constraint J_c <= ``cost_limit``, updated by
    projected gradient ascent with step ``lr`` (OmniSafe's defaults: lambda_0 = 0.001,
    lr = 0.035)."""

    cost_limit: float
    lr: float = 0.035
    multiplier: float = 0.001
    #: (J_c, lambda after the update) of every update.
    history: List[Tuple[float, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        for name in ("cost_limit", "lr", "multiplier"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"Lagrange {name} = {value!r}: a finite number >= 0")

    def update(self, episode_cost: float) -> float:
        """One step on the mean episode cost ``episode_cost``: lambda <- max(0, lambda +
        lr (J_c - d)); returns the new lambda. A non-finite cost leaves lambda unchanged."""
        if np.isfinite(episode_cost):
            self.multiplier = max(0.0, self.multiplier + self.lr * (episode_cost - self.cost_limit))
        self.history.append((float(episode_cost), self.multiplier))
        return self.multiplier


class LagrangianVecEnv(VecEnvWrapper):
    """The reward (r_t - lambda c_t) / (1 + lambda) for the learner, c_t = ``info["cost"]``;
    each finished episode's total cost in ``info["episode_cost"]`` and in
    :attr:`episode_costs` (cleared by the callback after each update). Wrap it around a
    ``VecMonitor`` so that the monitor's episode returns stay the environment's own."""

    def __init__(self, venv: VecEnv, lagrange: Lagrange) -> None:
        super().__init__(venv)
        self.lagrange = lagrange
        self._running = np.zeros(self.num_envs)
        self.episode_costs: List[float] = []
        self.steps = 0
        self.total_cost = 0.0
        self.episodes = 0
        self.violations = 0

    def reset(self) -> Any:
        self._running[:] = 0.0
        return self.venv.reset()

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        costs = np.array([float(i.get("cost", 0.0)) for i in infos])
        lam = self.lagrange.multiplier
        shaped = (np.asarray(rewards, dtype=np.float64) - lam * costs) / (1.0 + lam)
        self._running += costs
        self.steps += self.num_envs
        self.total_cost += float(costs.sum())
        for i, done in enumerate(dones):
            if done:
                infos[i]["episode_cost"] = float(self._running[i])
                self.episode_costs.append(float(self._running[i]))
                self.episodes += 1
                self.violations += int(costs[i] >= 1.0 or infos[i].get("left_gap_band", 0) == 1)
                self._running[i] = 0.0
        return obs, shaped.astype(np.float32), dones, infos

    def cost_rate(self) -> float:
        """The training cost rate: total cost over the environment steps so far."""
        return self.total_cost / max(self.steps, 1)

    def violation_share(self) -> float:
        """The share of the finished episodes that left the band or lost levitation."""
        return self.violations / max(self.episodes, 1)


class LagrangeCallback(BaseCallback):
    """After each rollout, the multiplier step on the mean cost of the episodes that ended
    in it (none ended: no step), with the safe-RL figures of the training so far in
    :attr:`records`: (timesteps, J_c, lambda, cost rate, violation share)."""

    def __init__(self, venv: LagrangianVecEnv, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.lag_env = venv
        self.records: List[Tuple[int, float, float, float, float]] = []

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        costs = self.lag_env.episode_costs
        if not costs:
            return
        j_c = float(np.mean(costs))
        lam = self.lag_env.lagrange.update(j_c)
        costs.clear()
        self.records.append(
            (int(self.num_timesteps), j_c, lam, self.lag_env.cost_rate(),
             self.lag_env.violation_share())
        )
        self.logger.record("lagrangian/episode_cost", j_c)
        self.logger.record("lagrangian/multiplier", lam)
