"""maglev_gym: the Gymnasium environment ``Maglev-v0`` on the Rust simulator ``maglev_env``.

Importing the package registers ``Maglev-v0`` (with a native ``vector_entry_point``),
``MaglevGraded-v0`` and ``MaglevLine-v0``::

    import gymnasium as gym
    import maglev_gym

    env = gym.make("Maglev-v0")
    envs = gym.make_vec("Maglev-v0", num_envs=64, vectorization_mode="vector_entry_point")

``gym.make("maglev_gym:Maglev-v0")`` works without the import. ``MaglevGraded-v0`` is the
same environment with the options :data:`GRADED`: the graded-track task on which a constant
action is not optimal (``results/rl/README.md``).
"""

from __future__ import annotations

import operator
from pathlib import Path as _Path
from typing import Any, Mapping, Optional

try:
    from . import _core
except ImportError as _err:
    # Without the compiled extension beside this file, this is the source folder python/ (which
    # shadows the installed package when Python runs from inside python/), not an install.
    _here = _Path(__file__).resolve().parent
    if any(_here.glob("_core*.so")) or any(_here.glob("_core*.pyd")):
        raise
    raise ImportError(
        f"maglev_gym: the compiled core maglev_gym._core is not in {_here}, so this is the "
        "source folder, not the installed package (the folder shadows the install when "
        "Python runs from inside python/). Run Python from another folder, for example the "
        "repository root, or install the package first: pip install ./python"
    ) from _err

import gymnasium
from ._config import OPTIONS, STAT_NAMES, STATUS_NAMES, plain
from ._core import (
    KI_RANGE,
    PRESETS,
    ZETA_RANGE,
    ConfigError,
    MemoryLimitError,
    gains_from_action,
)
from .env import MaglevEnv
from .vector import MaglevVectorEnv

__version__: str = _core.__version__

ENV_ID = "Maglev-v0"
GRADED_ENV_ID = "MaglevGraded-v0"

#: The options of the graded-track task (``MaglevGraded-v0``): a fresh PSD guideway per
#: episode at one of the trainer's track-quality levels (``av_scale`` 0 .. 1, the printed Av at
#: 1), speeds 100 .. 600 km/h and a_rst 0.05 .. 0.20 m/s^2 drawn per episode, the ``lqr`` law
#: with its gain vector (q_a, q_h, lambda_c) as the action every 50 ms (a gain schedule, not a
#: servo: 40-240 steps per passage), and the reward of the benchmark's question: a_v,max / a_rst
#: (w_peak 1) under the gap band (0.3, 1.7) h0 (gap_limit 0.7: leaving it fails the episode;
#: w_gap 10 from 0.3 h0, a warning before the edge), with small RMS (w_acc 0.002) and effort
#: (w_effort 0.001) terms; cost_cap 2 and loss_penalty 100 keep a failure worse than any
#: passage. Why these weights: ``results/rl/README.md``.
GRADED: dict = dict(
    irregularity="psd",
    av_scale=list(_core.AV_SCALE_LEVELS),
    speed_kmh=(100.0, 600.0),
    a_rst=(0.05, 0.20),
    law="lqr",
    action_mode="gains",
    control_period=0.05,
    w_acc=0.002,
    w_exceed=0.0,
    w_effort=0.001,
    w_peak=1.0,
    w_gap=10.0,
    gap_margin=0.3,
    gap_limit=_core.GAP_BAND[1] - 1.0,
    cost_cap=2.0,
    loss_penalty=100.0,
)

LINE_ENV_ID = "MaglevLine-v0"

#: The options of the line task (``MaglevLine-v0``, ``docs/model.md`` 2.1 and 6.1): the graded
#: task of :data:`GRADED` on a line of 20 spans (600 m of the preset's 30 m spans) whose track
#: quality changes from span to span, a fresh line per episode (the episode's seed draws the
#: rail and the seeded Markov chain of the graded levels, ``irregularity.quality_change`` 0.5:
#: every second pier changes the level on average). The train measures the track over the
#: last span it ran (``control.roughness_window`` 30 m: observation channel 5 and
#: ``info["roughness_index"]``), and the gap guard (``control.guard = "band"``) runs under the
#: policy. ``av_scale`` 1: the levels come from the line, not from an episode draw. 1024
#: components make the spectral rail's period 1034 m, so the 600 m line does not repeat it
#: (512 components: 517 m, ``docs/model.md`` 6.1).
LINE: dict = dict(
    GRADED,
    av_scale=1.0,
    config={
        "guideway.spans": _core.LINE_SPANS,
        "irregularity.quality_change": _core.LINE_QUALITY_CHANGE,
        "control.roughness_window": _core.LINE_WINDOW_M,
        "control.guard": "band",
        "irregularity.components": _core.LINE_COMPONENTS,
    },
)

__all__ = [
    "ENV_ID",
    "GRADED",
    "GRADED_ENV_ID",
    "LINE",
    "LINE_ENV_ID",
    "KI_RANGE",
    "OPTIONS",
    "PRESETS",
    "STAT_NAMES",
    "STATUS_NAMES",
    "ConfigError",
    "MemoryLimitError",
    "ZETA_RANGE",
    "MaglevEnv",
    "MaglevVectorEnv",
    "gains_from_action",
    "memory_estimate",
    "params",
    "simulate",
    "__version__",
]


def simulate(preset: str = "resonance", overrides: Optional[Mapping[str, Any]] = None) -> dict:
    """Run one passage with constant gains (``maglev_env::simulate``, as ``trainer simulate
    --json``): returns the summary dict (status, a_v_max, a_g_max, u_mid_max, gap_min, ...)."""
    return _core.simulate(preset, plain(overrides))


def params(preset: str = "resonance", overrides: Optional[Mapping[str, Any]] = None) -> dict:
    """The resolved configuration (preset + overrides) as a nested dict."""
    return _core.params(preset, plain(overrides))


def memory_estimate(num_envs: int = 1, **options: Any) -> dict:
    """The memory (bytes) that ``num_envs`` environments with ``options`` (the keywords of
    :class:`MaglevEnv`) need, estimated before anything is allocated: ``episode`` and
    ``buffers`` per environment, ``shared``, ``total``, and ``limit``, the bound beyond which
    the constructors raise :class:`MemoryLimitError` (``MAGLEV_GYM_MAX_MEMORY``, default
    8 GiB)."""
    try:
        n = None if isinstance(num_envs, bool) else operator.index(num_envs)
    except TypeError:
        n = None
    if n is None or n < 1:
        raise ValueError(f"num_envs = {num_envs!r}: expected an integer >= 1")
    return _core.Core.memory_estimate(n, plain(options))


def _register() -> None:
    # Every id is MaglevEnv (and its native vector env) with its own options.
    for env_id, options in ((ENV_ID, {}), (GRADED_ENV_ID, GRADED), (LINE_ENV_ID, LINE)):
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="maglev_gym.env:MaglevEnv",
                vector_entry_point="maglev_gym.vector:MaglevVectorEnv",
                kwargs=dict(options),
            )


_register()
