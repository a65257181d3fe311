"""A stable-baselines3 ``VecEnv`` over the native vector environment.

SB3 resets finished sub-environments in the same step and hands the last observation of the
episode over in ``infos[i]["terminal_observation"]``: this adapter runs
:class:`~maglev_gym.vector.MaglevVectorEnv` in Gymnasium's ``SAME_STEP`` autoreset mode and
converts its outputs. It is a drop-in replacement for ``DummyVecEnv([MaglevEnv] * n)`` and
produces the same data (tested), only faster::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from maglev_gym.sb3 import MaglevSB3VecEnv

    venv = VecMonitor(MaglevSB3VecEnv(8, speed_kmh=(100, 600)))
    PPO("MlpPolicy", venv).learn(10_000)

Requires ``stable-baselines3`` (the ``rl`` extra).
"""

from __future__ import annotations

from typing import Any, Iterable, List, Optional, Sequence, Type

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from ._config import STAT_NAMES
from .vector import MaglevVectorEnv

__all__ = ["MaglevSB3VecEnv"]


def _info_dicts(infos: dict, n: int) -> List[dict]:
    """One ``info`` dict per environment (as the single environment's) from batched infos."""
    cols = [(k, infos[k].tolist()) for k in STAT_NAMES]
    return [{k: v[i] for k, v in cols} for i in range(n)]


class MaglevSB3VecEnv(VecEnv):
    """``num_envs`` Maglev-v0 environments as one SB3 ``VecEnv``; keyword arguments are those
    of :class:`~maglev_gym.env.MaglevEnv` (plus ``max_episode_steps``)."""

    def __init__(self, num_envs: int = 1, **env_kwargs: Any) -> None:
        env_kwargs.pop("autoreset_mode", None)
        self.venv = MaglevVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs)
        self.render_mode = self.venv.render_mode
        super().__init__(
            num_envs,
            self.venv.single_observation_space,
            self.venv.single_action_space,
        )
        self._actions: Optional[np.ndarray] = None

    def reset(self) -> VecEnvObs:
        seeds = list(self._seeds)
        options = None
        if any(self._options):
            known = ("speed_kmh", "a_rst", "av_scale")
            unknown = {k for o in self._options for k in o} - set(known)
            if unknown:
                raise ValueError(
                    f"reset options {sorted(unknown)}: only 'speed_kmh', 'a_rst' and "
                    "'av_scale' are known"
                )
            options = {
                k: [o.get(k) for o in self._options]
                for k in known
                if any(k in o for o in self._options)
            }
        if all(s is None for s in seeds):
            obs, infos = self.venv.reset(options=options)
        else:
            obs, infos = self.venv.reset(seed=seeds, options=options)
        self.reset_infos = _info_dicts(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        out = _info_dicts(infos, self.num_envs)
        if dones.any():
            final = _info_dicts(infos["final_info"], self.num_envs)
            for i in np.flatnonzero(dones):
                self.reset_infos[i] = out[i]
                out[i] = final[i]
                out[i]["terminal_observation"] = infos["final_obs"][i]
        for i in range(self.num_envs):
            out[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[Optional[np.ndarray]]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> List[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> List[Any]:
        if method_name == "summary":
            return [self.venv.summary(i) for i in self._get_indices(indices)]
        raise AttributeError(
            f"MaglevSB3VecEnv.env_method({method_name!r}): the sub-environments live in Rust; "
            "only 'summary' is available"
        )

    def env_is_wrapped(
        self, wrapper_class: Type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> List[bool]:
        return [False for _ in self._get_indices(indices)]

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
