"""Argument handling shared by :class:`~maglev_gym.env.MaglevEnv` and
:class:`~maglev_gym.vector.MaglevVectorEnv`."""

from __future__ import annotations

import math
from typing import Any, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core

SpeedArg = Union[None, float, int, Tuple[float, float], Sequence[float]]

#: Status words, indexed by the status code the core writes.
STATUS_NAMES: Tuple[str, ...] = ("ok", "levitation_lost", "not_converged")

#: Layout of the statistics row the core writes after each reset/step.
STAT_A_V_MAX, STAT_A_G_MAX, STAT_KI, STAT_KP, STAT_ZETA = 0, 1, 2, 3, 4
STAT_TIME, STAT_STATUS, STAT_SPEED, STAT_STEPS, STAT_COST = 5, 6, 7, 8, 9
N_STATS: int = _core.STATS

_ACTION_MODES = ("gains", "voltage")
_IRREGULARITY = ("none", "psd")
_LAWS = ("gap-feedback", "paper")


def _number(name: str, x: Any) -> float:
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} = {x!r}: expected a number")
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"{name} = {x!r}: expected a finite number")
    return v


def speed_range(speed_kmh: SpeedArg) -> Optional[Tuple[float, float]]:
    """``None`` (the configuration's speed), a fixed speed, or a ``(low, high)`` range (km/h)."""
    if speed_kmh is None:
        return None
    if isinstance(speed_kmh, (int, float, np.integer, np.floating)) and not isinstance(
        speed_kmh, (bool, np.bool_)
    ):
        v = _number("speed_kmh", speed_kmh)
        return (v, v)
    if isinstance(speed_kmh, (tuple, list, np.ndarray)) and len(speed_kmh) == 2:
        lo = _number("speed_kmh[0]", speed_kmh[0])
        hi = _number("speed_kmh[1]", speed_kmh[1])
        if hi < lo:
            raise ValueError(f"speed_kmh = {tuple(speed_kmh)!r}: expected (low, high) with low <= high")
        return (lo, hi)
    raise ValueError(
        f"speed_kmh = {speed_kmh!r}: expected None, a speed in km/h or a (low, high) range"
    )


def core_kwargs(
    *,
    preset: str,
    config: Optional[Mapping[str, Any]],
    speed_kmh: SpeedArg,
    irregularity: Optional[str],
    law: Optional[str],
    a_rst: float,
    control_period: float,
    action_mode: str,
    voltage_limit: float,
    w_acc: float,
    w_exceed: float,
    w_effort: float,
    cost_cap: float,
    loss_penalty: float,
) -> dict:
    """Check the environment arguments and turn them into ``_core.Core`` keyword arguments."""
    if not isinstance(preset, str):
        raise ValueError(f"preset = {preset!r}: expected one of {', '.join(_core.PRESETS)}")
    if preset not in _core.PRESETS:
        raise ValueError(f"preset = {preset!r}: expected one of {', '.join(_core.PRESETS)}")
    if config is None:
        overrides: dict = {}
    elif isinstance(config, Mapping):
        overrides = dict(config)
    else:
        raise ValueError(
            f"config = {config!r}: expected a dict like {{'train.count': 6}} or {{'train': {{'count': 6}}}}"
        )
    if law is not None:
        if law not in _LAWS:
            raise ValueError(f"law = {law!r}: expected one of {', '.join(_LAWS)}")
        overrides["control.law"] = law
    if irregularity is None or irregularity is False:
        irregularity = "none"
    if irregularity not in _IRREGULARITY:
        raise ValueError(f"irregularity = {irregularity!r}: expected one of {', '.join(_IRREGULARITY)}")
    if action_mode not in _ACTION_MODES:
        raise ValueError(f"action_mode = {action_mode!r}: expected one of {', '.join(_ACTION_MODES)}")
    return dict(
        preset=preset,
        overrides=overrides or None,
        speed_range=speed_range(speed_kmh),
        psd=irregularity == "psd",
        control_period=_number("control_period", control_period),
        action_mode=action_mode,
        voltage_limit=_number("voltage_limit", voltage_limit),
        a_rst=_number("a_rst", a_rst),
        w_acc=_number("w_acc", w_acc),
        w_exceed=_number("w_exceed", w_exceed),
        w_effort=_number("w_effort", w_effort),
        cost_cap=_number("cost_cap", cost_cap),
        loss_penalty=_number("loss_penalty", loss_penalty),
    )


def draw_episode(
    rng: np.random.Generator,
    speed_range: Tuple[float, float],
    psd: bool,
    speed_option: Optional[float] = None,
) -> Tuple[float, int]:
    """The speed (km/h) and PSD seed of a new episode, drawn from ``rng`` in a fixed order:
    the speed (only for a range, and only when not given), then the seed (only with PSD)."""
    lo, hi = speed_range
    if speed_option is not None:
        speed = _number("options['speed_kmh']", speed_option)
    elif hi > lo:
        speed = float(rng.uniform(lo, hi))
    else:
        speed = lo
    seed = int(rng.integers(0, 2**63 - 1)) if psd else 0
    return speed, seed


def check_action_array(action: Any, shape: Tuple[int, ...]) -> np.ndarray:
    """A float32 C-contiguous copy-or-view of ``action`` with exactly ``shape``, or ValueError."""
    try:
        a = np.asarray(action)
    except Exception as e:  # pragma: no cover - exotic objects
        raise ValueError(f"action {action!r} is not an array of numbers: {e}") from None
    if a.dtype.kind not in "fiu":
        raise ValueError(
            f"action has dtype {a.dtype}: expected real numbers (float32) of shape {shape}"
        )
    if a.shape != shape:
        raise ValueError(f"action has shape {a.shape}: expected {shape}")
    a = np.ascontiguousarray(a, dtype=np.float32)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action {a!r} contains NaN or infinity: actions must be finite")
    return a
