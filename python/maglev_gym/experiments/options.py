"""The experiments' options: the algorithms and action modes, ``--a-rst`` (a number or a range),
the env's reward weights that the command line sets, and the env keywords of a run."""

from __future__ import annotations

import argparse
from typing import Any, Dict, List, Tuple, Union

SB3_ALGOS = ("ppo", "sac", "ppo-lag")
RLLIB_ALGOS = ("rllib-ppo",)
ALGOS = SB3_ALGOS + RLLIB_ALGOS
ACTION_MODES = ("gains", "voltage")
#: The training tasks: ``smooth`` (the env defaults: the smooth guideway, the ``ems`` law),
#: ``graded`` (``maglev_gym.GRADED``: graded PSD track, the ``lqr`` gain vector, the
#: benchmark's reward) and ``line`` (``maglev_gym.LINE``, ``MaglevLine-v0``: the graded task on
#: 20 spans whose quality changes at the piers, the windowed index, the gap guard).
TASKS = ("smooth", "graded", "line")
#: The tasks on graded track (the graded task's reward, discount and defaults).
GRADED_TASKS = ("graded", "line")

RL_EXTRA_HINT = (
    "the experiments need the rl extra (stable-baselines3, tqdm, rich): "
    "pip install 'maglev_gym[rl]' (from a clone of the repository: pip install './python[rl]')"
)


def _require_rl() -> None:
    """Exit with the install command when stable-baselines3 (the ``rl`` extra) is missing."""
    try:
        import stable_baselines3  # noqa: F401
    except ImportError as err:
        raise SystemExit(f"error: {RL_EXTRA_HINT}; missing: {err.name or err}") from None


def parse_a_rst(text: str) -> Union[float, Tuple[float, float]]:
    """``--a-rst``: a number (``0.10``) or a range ``LOW:HIGH`` (``0.05:0.20``), m/s^2."""
    parts = str(text).split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--a-rst {text!r}: expected a number (0.10) or a range LOW:HIGH (0.05:0.20)"
        ) from None
    if len(values) == 1:
        return values[0]
    if len(values) == 2:
        return (values[0], values[1])
    raise argparse.ArgumentTypeError(
        f"--a-rst {text!r}: expected a number (0.10) or a range LOW:HIGH (0.05:0.20)"
    )


def _a_rst_json(a_rst: Union[float, Tuple[float, float]]) -> Union[float, List[float]]:
    return list(a_rst) if isinstance(a_rst, tuple) else float(a_rst)


# The env's reward weights that train (and benchmark, for its voltage-mode runs) can set.
REWARD_WEIGHTS = (
    "w_acc", "w_exceed", "w_effort", "w_peak", "w_gap", "gap_margin", "cost_cap", "loss_penalty",
)


def _add_reward_weight_flags(parser: argparse.ArgumentParser, which: str) -> None:
    for name in REWARD_WEIGHTS:
        parser.add_argument(
            "--" + name.replace("_", "-"), type=float, default=None,
            help=f"the env's reward weight {name} {which}(default the task's: smooth w_acc 1, "
            "w_exceed 1, w_effort 0.1, w_peak 0, w_gap 0; graded maglev_gym.GRADED)",
        )


def task_a_rst(args: argparse.Namespace) -> Union[float, Tuple[float, float]]:
    """``--a-rst``, or the task's default: 0.10 (smooth) or (0.05, 0.20) (graded)."""
    from .. import GRADED
    from .._core import DEFAULT_A_RST

    if getattr(args, "a_rst", None) is not None:
        return args.a_rst
    return tuple(GRADED["a_rst"]) if getattr(args, "task", "smooth") in GRADED_TASKS else DEFAULT_A_RST


def method_name(algo: str, action_mode: str, guard: bool = False) -> str:
    """The benchmark's method of a training: ``rl-{algo}-{action_mode}``, with ``-guard`` when
    the gap guard runs under the policy (``--guard``), so that a guarded policy's table rows and
    files stand beside, not over, the unguarded ones."""
    return f"rl-{algo}-{action_mode}" + ("-guard" if guard else "")


def _env_kwargs(args: argparse.Namespace) -> Dict[str, Any]:
    from .. import GRADED, LINE

    env_kwargs: Dict[str, Any] = {}
    task = getattr(args, "task", "smooth")
    if task == "graded":
        env_kwargs.update(GRADED)
        env_kwargs["av_scale"] = list(GRADED["av_scale"])
    elif task == "line":
        env_kwargs.update(LINE)
        env_kwargs["config"] = dict(LINE["config"])
    else:
        env_kwargs["irregularity"] = args.irregularity
    env_kwargs.update(
        preset=args.preset,
        speed_kmh=(args.speed_min, args.speed_max),
        a_rst=_a_rst_json(task_a_rst(args)),
        action_mode=args.action_mode,
    )
    if args.control_period is not None:
        env_kwargs["control_period"] = args.control_period
    elif task not in GRADED_TASKS:
        env_kwargs["control_period"] = 0.01
    if args.voltage_limit is not None:
        env_kwargs["voltage_limit"] = args.voltage_limit
    for name in REWARD_WEIGHTS:
        value = getattr(args, name, None)
        if value is not None:
            env_kwargs[name] = value
    if args.law:
        env_kwargs["law"] = args.law
    if getattr(args, "guard", False):
        config = dict(env_kwargs.get("config") or {})
        config["control.guard"] = "band"
        env_kwargs["config"] = config
    return env_kwargs
