"""The native vector environment: all sub-environments step in Rust, GIL released, in parallel
over the cores (rayon)."""

from __future__ import annotations

import functools
from typing import Any, List, Optional, Sequence, Tuple, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from ._config import (
    STAT_STEPS,
    as_actions,
    av_scale_option,
    draw_start,
    known_names,
    plain,
    stats_info,
)


@functools.lru_cache(maxsize=4)
def _info_keys(names: Tuple[str, ...]) -> Tuple[str, ...]:
    """The keys of a vector info: each statistic's name, then its mask's (``_name``)."""
    return tuple(k for name in names for k in (name, f"_{name}"))
from .render import render_side_view

__all__ = ["MaglevVectorEnv"]


class MaglevVectorEnv(VectorEnv):
    """``num_envs`` independent ``Maglev-v0`` environments stepped together in Rust.

    Takes the options of :class:`maglev_gym.env.MaglevEnv` (as keywords) plus ``num_envs``,
    ``autoreset_mode`` (``NEXT_STEP`` by default, ``SAME_STEP`` or ``DISABLED``, per Gymnasium
    1.x) and ``max_episode_steps`` (truncation; ``None`` by default since a passage ends by
    itself). ``reset(seed=s)`` seeds sub-environment i with ``s + i`` (or with ``seed[i]`` for a
    list), exactly as a :class:`~gymnasium.vector.SyncVectorEnv` of ``MaglevEnv`` does, so that
    sub-environment i reproduces the single environment reset with the same seed, bit for bit.
    Each sub-environment draws its own speed (for a speed range), a_rst (for an a_rst range),
    av_scale (for a range or levels) and irregularity seed from its own generator.
    ``reset(options=...)`` accepts ``"reset_mask"`` (bool array), ``"speed_kmh"`` (a speed or
    one per sub-environment), ``"a_rst"`` (an a_rst or one per sub-environment, m/s^2) and
    ``"av_scale"`` (a track quality or one per sub-environment).

    ``infos`` hold numpy arrays (with the ``_key`` masks), one key per statistic
    (``maglev_gym.STAT_NAMES``, as the single environment's ``info``). Observations are written
    by Rust into the buffers the core owns; ``step`` returns copies.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        render_mode: Optional[str] = None,
        autoreset_mode: Union[str, AutoresetMode] = AutoresetMode.NEXT_STEP,
        max_episode_steps: Optional[int] = None,
        **options: Any,
    ) -> None:
        try:
            mode = (
                autoreset_mode
                if isinstance(autoreset_mode, AutoresetMode)
                else AutoresetMode(autoreset_mode)
            )
        except ValueError:
            raise ValueError(
                f"autoreset_mode = {autoreset_mode!r}: expected one of "
                f"{[m.value for m in AutoresetMode]}"
            ) from None
        if render_mode is not None and render_mode != "rgb_array":
            raise ValueError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps = {max_episode_steps!r}: expected None or >= 1")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise ValueError(f"num_envs = {num_envs!r}: expected an integer >= 1")
        if "av_scale" in options:
            options["av_scale"] = av_scale_option(options["av_scale"])
        self._core = _core.Core(int(num_envs), plain(options))
        core = self._core
        spec = core.spec
        n = core.num_envs
        self.num_envs = n
        self.render_mode = render_mode
        self.autoreset_mode = mode
        self.max_episode_steps = max_episode_steps
        self.metadata = dict(
            self.metadata,
            autoreset_mode=mode,
            render_fps=round(1.0 / (spec["substeps"] * spec["dt"])),
        )
        obs = spec["observation"]
        low, high = np.array(obs["low"], np.float32), np.array(obs["high"], np.float32)
        self.single_observation_space = spaces.Box(low=low, high=high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(spec["act_dim"],), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._act_shape = (n, spec["act_dim"])
        self._obs = core.obs
        self._rewards = core.rewards
        self._terminated = core.terminated
        self._stats = core.stats
        self._truncated = np.zeros(n, dtype=np.bool_)
        # Each sub-environment's start: its PSD seed and a row of draws (spec["draws"]: speed,
        # a_rst, av_scale), as the core reads them.
        self._draw_specs: List[dict] = spec["draws"]
        self._draw_names: Tuple[str, ...] = tuple(d["name"] for d in self._draw_specs)
        self._seeds = np.zeros(n, dtype=np.uint64)
        self._draws = np.zeros((n, len(self._draw_specs)), dtype=np.float64)
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._no_reset = np.zeros(n, dtype=np.bool_)
        self._all = np.ones(n, dtype=np.bool_)
        self._rngs: List[Optional[np.random.Generator]] = [None] * n
        self._psd: bool = spec["psd"]

    # ------------------------------------------------------------------ helpers
    @property
    def core(self) -> _core.Core:
        """The native core."""
        return self._core

    def _draw(self, mask: np.ndarray, forced: Optional[dict] = None) -> None:
        """Draw the starts of the masked sub-envs, each from its own generator; ``forced``
        maps a draw's name to a value or one value per sub-environment (or None)."""
        given = {k: v for k, v in (forced or {}).items() if v is not None}
        for i in np.flatnonzero(mask):
            rng = self._rngs[i]
            if rng is None:
                rng, _ = seeding.np_random(None)
                self._rngs[i] = rng
            here = {k: v if np.ndim(v) == 0 else v[i] for k, v in given.items()}
            self._seeds[i], self._draws[i] = draw_start(rng, self._draw_specs, self._psd, here)

    def _snapshot(self, mask: np.ndarray) -> list:
        """What `_draw(mask)` changes: each masked sub-env's generator state, seed and draws."""
        saved = []
        for i in np.flatnonzero(mask):
            rng = self._rngs[i]
            state = None if rng is None else rng.bit_generator.state
            saved.append((i, state, self._seeds[i], self._draws[i].copy()))
        return saved

    def _restore(self, saved: list) -> None:
        for i, state, seed, draws in saved:
            rng = self._rngs[i]
            if state is None or rng is None:
                self._rngs[i] = None
            else:
                rng.bit_generator.state = state
            self._seeds[i], self._draws[i] = seed, draws

    def _infos(self, mask: Optional[np.ndarray] = None) -> dict:
        m = self._all if mask is None else mask
        info = stats_info(self._stats)
        if mask is not None:
            for v in info.values():
                v[~m] = None if v.dtype == object else 0
        # One array of masks, a row per entry (each its own memory, as separate copies); the
        # keys name, _name, ... in the order of the statistics.
        masks = np.repeat(m[None, :], len(info), axis=0)
        values = [x for pair in zip(info.values(), masks) for x in pair]
        return dict(zip(_info_keys(tuple(info)), values))

    # ------------------------------------------------------------------ API
    def reset(
        self,
        *,
        seed: Union[int, Sequence[Optional[int]], None] = None,
        options: Optional[dict] = None,
    ) -> Tuple[np.ndarray, dict]:
        n = self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
            seeds: List[Optional[int]] = [int(seed) + i for i in range(n)]
        elif seed is None:
            seeds = [None] * n
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(
                    f"seed has {len(seeds)} entries: a list of seeds needs one per "
                    f"sub-environment ({n})"
                )
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        forced = {name: options.pop(name, None) for name in self._draw_names}
        if options:
            known = known_names(("reset_mask",) + self._draw_names)
            raise ValueError(f"reset options {sorted(options)}: only {known} are known")
        if mask is None:
            mask = self._all
        else:
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},)")
            if not mask.any():
                raise ValueError("options['reset_mask'] must contain at least one True value")
        for name, value in forced.items():
            if value is not None and np.ndim(value) not in (0, 1):
                raise ValueError(
                    f"options[{name!r}] must be a number or one number per sub-environment"
                )
            if value is not None and np.ndim(value) == 1 and len(value) != n:
                raise ValueError(f"options[{name!r}] must have {n} entries")
        for i in np.flatnonzero(mask):
            if seeds[i] is not None:
                self._rngs[i], _ = seeding.np_random(seeds[i])
        self._draw(mask, forced)
        self._core.reset(mask, self._seeds, self._draws)
        self._autoreset[mask] = False
        self._terminated[mask] = False
        self._truncated[mask] = False
        return self._obs.copy(), self._infos(None if mask is self._all else mask)

    def step(
        self, actions: np.ndarray
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = as_actions(actions, self._act_shape)
        mode = self.autoreset_mode
        saved = None
        if mode == AutoresetMode.NEXT_STEP and self._autoreset.any():
            mask = self._autoreset
            saved = self._snapshot(mask)
            self._draw(mask)
        else:
            mask = self._no_reset
        try:
            self._core.step(a, mask, self._seeds, self._draws)
        except Exception:
            # A refused step (a bad action) has no side effect: the episode draws of the
            # sub-envs due to reset are undone, so a retry draws the same speeds and seeds.
            if saved is not None:
                self._restore(saved)
            raise
        if self.max_episode_steps is not None:
            np.logical_and(
                self._stats[:, STAT_STEPS] >= self.max_episode_steps,
                ~self._terminated,
                out=self._truncated,
            )
        done = self._terminated | self._truncated
        infos = self._infos()
        if mode == AutoresetMode.SAME_STEP and done.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = self._obs[i].copy()
            final_info = self._infos(done)
            self._draw(done)
            self._core.reset(done, self._seeds, self._draws)
            infos = self._infos()
            infos["final_obs"] = final_obs
            infos["_final_obs"] = done.copy()
            infos["final_info"] = final_info
            infos["_final_info"] = done.copy()
        self._autoreset = done
        return (
            self._obs.copy(),
            self._rewards.copy(),
            self._terminated.copy(),
            self._truncated.copy(),
            infos,
        )

    def render(self) -> Optional[Tuple[np.ndarray, ...]]:
        if self.render_mode is None:
            gym.logger.warn("Calling render without specifying render_mode='rgb_array'")
            return None
        return tuple(render_side_view(self._core, i) for i in range(self.num_envs))

    def summary(self, index: int) -> dict:
        """The core's summary of sub-environment ``index``'s episode so far."""
        return self._core.summary(int(index))

    def close_extras(self, **kwargs: Any) -> None:
        pass

    # ------------------------------------------------------------------ copy and pickle
    # As MaglevEnv: the views of the core's buffers are re-taken from the copied core; the
    # generators, seeds, draws and autoreset flags are copied with the rest of the dict.
    _VIEWS = ("_obs", "_rewards", "_terminated", "_stats")

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for view in self._VIEWS:
            state.pop(view, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        core = self._core
        self._obs, self._rewards = core.obs, core.rewards
        self._terminated, self._stats = core.terminated, core.stats
