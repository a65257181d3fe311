"""What :class:`~maglev_gym.env.MaglevEnv` and :class:`~maglev_gym.vector.MaglevVectorEnv`
share: the option names, the ``info`` dict, the episode draw and the action conversion. The
options, the statistics and the status words are Rust's (``maglev_env::rl``); they are only
read here."""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core

SpeedArg = Union[None, float, int, Tuple[float, float], Sequence[float]]
#: An a_rst option (m/s^2): a number, or a ``(low, high)`` range sampled per episode.
ARstArg = Union[float, int, Tuple[float, float], Sequence[float]]
#: A track-quality option (the factor av_scale on Av of Eq. 26): ``None`` (the configuration's),
#: a number, a ``(low, high)`` tuple sampled uniformly per episode, or a list of levels of
#: which one is drawn per episode (``{"levels": [...]}`` is the same list).
AvScaleArg = Union[None, float, int, Tuple[float, float], Sequence[float], Mapping[str, Any]]

#: Every option of the environment with its default (``maglev_env::rl::EnvOptions``).
OPTIONS: Dict[str, Any] = dict(_core.OPTIONS)

#: Status words, indexed by the status code of the statistics row.
STATUS_NAMES: Tuple[str, ...] = tuple(_core.STATUS_NAMES)

#: The statistics row, column by column: the keys of ``info``.
STAT_NAMES: Tuple[str, ...] = tuple(_core.STAT_NAMES)
STAT_STATUS: int = STAT_NAMES.index("status")
STAT_STEPS: int = STAT_NAMES.index("steps")

_STATUS = np.array(STATUS_NAMES, dtype=object)


def plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays (in dicts, lists and tuples too) as Python
    numbers and lists, which is what the conversion to Rust reads."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(plain(v) for v in value)
    return value


def av_scale_option(value: Any) -> Any:
    """The ``av_scale`` option as Rust reads it: a list is levels (``{"levels": [...]}``), a
    tuple a ``(low, high)`` range, a number a fixed factor."""
    value = plain(value)
    if isinstance(value, list):
        return {"levels": value}
    if isinstance(value, tuple) and len(value) != 2:
        allowed = "a number, a (low, high) tuple, or a list of levels"
        err = _core.ConfigError(
            f"invalid configuration: av_scale = {value!r}: expected {allowed}"
        )
        err.field, err.value, err.allowed = "av_scale", repr(value), allowed
        raise err
    return value


def pick_options(arguments: Mapping[str, Any]) -> Dict[str, Any]:
    """The environment options among ``arguments`` (a signature's locals), as plain values."""
    out = {name: plain(arguments[name]) for name in OPTIONS if name in arguments}
    if "av_scale" in out:
        out["av_scale"] = av_scale_option(arguments["av_scale"])
    return out


def stats_info(stats: np.ndarray) -> dict:
    """``info`` of a statistics row (one environment: Python scalars) or of a batch of rows
    (numpy arrays, one entry per environment)."""
    if stats.ndim == 1:
        info = dict(zip(STAT_NAMES, stats.tolist()))
        info["status"] = STATUS_NAMES[int(info["status"])]
        return info
    # One copy of the batch, column by column: each entry is a row of it (its own memory).
    # A copy always: for one environment stats.T is already contiguous, and
    # np.ascontiguousarray would hand out a view of the core's buffer, which the next reset
    # overwrites (the SB3 adapter's final infos of a single environment were the new episode's).
    columns = np.array(stats.T, order="C", copy=True)
    info = dict(zip(STAT_NAMES, columns))
    info["status"] = _STATUS[stats[:, STAT_STATUS].astype(np.intp)]
    return info


def _reset_number(name: str, value: Any) -> float:
    """A reset option's number, or ValueError naming the option (the range is checked in
    Rust)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"reset option {name} = {value!r}: expected a number") from None


def known_names(names: Sequence[str]) -> str:
    """``names`` quoted for a message: ``'a', 'b' and 'c'``."""
    quoted = [repr(n) for n in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " and " + quoted[-1]


def draw_start(
    rng: np.random.Generator,
    draws: Sequence[Mapping[str, Any]],
    psd: bool,
    forced: Optional[Mapping[str, Any]] = None,
) -> Tuple[int, List[float]]:
    """The PSD seed and the draws of a new episode (a value per entry of ``draws``, the
    environment's ``spec["draws"]``: speed km/h, a_rst m/s^2, av_scale), drawn from ``rng`` in
    table order, then the seed (only with PSD). A draw given in ``forced`` (by name; ``None``:
    not given) is that number, checked, and draws nothing; else a draw with levels draws one
    by ``rng.integers``, a range draws uniformly, and a fixed value draws nothing (so an
    environment without, say, track grading draws as before it existed)."""
    values = []
    for d in draws:
        name, option = d["name"], None if forced is None else forced.get(d["name"])
        lo, hi = d["range"]
        levels = d["levels"]
        if option is not None:
            values.append(_reset_number(name, option))
        elif len(levels) > 0:
            values.append(float(levels[int(rng.integers(0, len(levels)))]))
        elif hi > lo:
            values.append(float(rng.uniform(lo, hi)))
        else:
            values.append(lo)
    seed = int(rng.integers(0, 2**63 - 1)) if psd else 0
    return seed, values


def draw_episode(
    rng: np.random.Generator,
    speed_range: Tuple[float, float],
    psd: bool,
    speed_option: Optional[float] = None,
    a_rst_range: Tuple[float, float] = (_core.DEFAULT_A_RST, _core.DEFAULT_A_RST),
    a_rst_option: Optional[float] = None,
    av_scale_range: Tuple[float, float] = (1.0, 1.0),
    av_scale_levels: Sequence[float] = (),
    av_scale_option: Optional[float] = None,
) -> Tuple[float, int, float, float]:
    """The speed (km/h), PSD seed, a_rst (m/s^2) and av_scale of a new episode: what
    :func:`draw_start` draws for the three draws of ``Maglev-v0`` with these ranges, levels and
    forced values (the same draws from ``rng``, in the same order)."""
    table = [
        {"name": "speed_kmh", "range": speed_range, "levels": ()},
        {"name": "a_rst", "range": a_rst_range, "levels": ()},
        {"name": "av_scale", "range": av_scale_range, "levels": av_scale_levels},
    ]
    forced = {"speed_kmh": speed_option, "a_rst": a_rst_option, "av_scale": av_scale_option}
    seed, (speed, a_rst, av_scale) = draw_start(rng, table, psd, forced)
    return speed, seed, a_rst, av_scale


def as_actions(actions: Any, shape: Tuple[int, ...]) -> np.ndarray:
    """``actions`` as a C-contiguous float32 array of exactly ``shape`` (a view when it is one
    already), or ValueError; finiteness is checked in Rust."""
    a = actions
    if (
        type(a) is np.ndarray
        and a.dtype == np.float32
        and a.shape == shape
        and a.flags.c_contiguous
    ):
        return a
    try:
        a = np.asarray(a)
    except Exception as e:  # pragma: no cover - exotic objects
        raise ValueError(f"action {actions!r} is not an array of numbers: {e}") from None
    if a.dtype.kind not in "fiu":
        raise ValueError(f"action has dtype {a.dtype}: expected real numbers (float32) of shape {shape}")
    if a.shape != shape:
        raise ValueError(f"action has shape {a.shape}: expected {shape}")
    with np.errstate(over="ignore"):
        out = np.ascontiguousarray(a, dtype=np.float32)
    if a.dtype.kind == "f" and a.dtype != np.float32:
        beyond = np.isfinite(a) & ~np.isfinite(out)
        if beyond.any():
            index = tuple(int(i) for i in np.argwhere(beyond)[0])
            raise ValueError(
                f"action{list(index)} = {float(a[index])!r} is beyond the float32 range "
                f"(|x| <= {float(np.finfo(np.float32).max):.4g}): actions are float32"
            )
    return out
