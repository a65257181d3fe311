"""Training with stable-baselines3 (PPO, SAC) on the SB3 vector env of Maglev-v0; RLlib's
algorithms are handed to :mod:`.rllib`."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Dict

import numpy as np

from .options import GRADED_TASKS, RLLIB_ALGOS, _a_rst_json, _env_kwargs, _require_rl, method_name, task_a_rst
from .rllib import train_rllib

#: The discount of the graded task: its objective is a passage's a_v,max (undiscounted), and a
#: passage is 40-240 steps of 50 ms, so 0.99 (a horizon of 100 steps) would discount a late
#: failure.
GRADED_GAMMA = 0.995
#: PPO's initial log standard deviation of the action on the graded task: exp(-1) = 0.37 of the
#: box's half-width. SB3's default (0: a std of the whole half-width) clips most samples to the
#: box's corners, and a policy learnt under that noise does worse deterministically than
#: sampled (measured: 96 training-distribution episodes, 30 vs 15 failures).
GRADED_PPO_LOG_STD = -1.0

#: The columns of a run's ``learning.csv``: one row per finished training episode.
LEARNING_COLUMNS = (
    "timesteps", "episode_return", "episode_steps", "a_v_max", "a_rst", "av_scale",
    "speed_kmh", "status", "left_gap_band",
)


def _learning_callback(rows: list) -> Any:
    """An SB3 callback appending one row of :data:`LEARNING_COLUMNS` per finished episode
    (VecMonitor's return and length, the env's statistics at the episode's end)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class LearningCurve(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                ep = info.get("episode")
                if ep is None:
                    continue
                rows.append(
                    (
                        int(self.num_timesteps), float(ep["r"]), int(ep["l"]),
                        float(info["a_v_max"]), float(info["a_rst"]),
                        float(info.get("av_scale", float("nan"))), float(info["speed_kmh"]),
                        str(info["status"]), int(info.get("left_gap_band", 0)),
                    )
                )
            return True

    return LearningCurve()


def _algo_class(name: str) -> Any:
    _require_rl()
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC, "ppo-lag": PPO}[name]


def _has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def train(args: argparse.Namespace) -> Dict[str, Any]:
    if args.algo in RLLIB_ALGOS:
        return train_rllib(args)
    _require_rl()
    from stable_baselines3.common.vec_env import VecMonitor

    from ..sb3 import MaglevSB3VecEnv

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = _env_kwargs(args)
    ppo = args.algo in ("ppo", "ppo-lag")
    num_envs = args.num_envs or (8 if ppo else 4)
    venv = VecMonitor(MaglevSB3VecEnv(num_envs, **env_kwargs))
    callbacks = []
    lagrange = None
    if args.algo == "ppo-lag":
        from ..lagrangian import Lagrange, LagrangeCallback, LagrangianVecEnv

        lagrange = Lagrange(cost_limit=args.cost_limit, lr=args.lagrange_lr)
        venv = LagrangianVecEnv(venv, lagrange)
        callbacks.append(LagrangeCallback(venv))
    venv.seed(args.seed)
    cls = _algo_class(args.algo)
    common = dict(seed=args.seed, device="cpu", verbose=0, tensorboard_log=args.tensorboard)
    gamma = getattr(args, "gamma", None)
    if gamma is None:
        gamma = GRADED_GAMMA if getattr(args, "task", "smooth") in GRADED_TASKS else 0.99
    if ppo:
        model = cls(
            "MlpPolicy",
            venv,
            n_steps=256,
            batch_size=512,
            n_epochs=10,
            learning_rate=3e-4,
            gamma=gamma,
            policy_kwargs=dict(net_arch=[64, 64], **(
                dict(log_std_init=GRADED_PPO_LOG_STD) if getattr(args, "task", "smooth") in GRADED_TASKS else {}
            )),
            **common,
        )
    else:
        model = cls(
            "MlpPolicy",
            venv,
            learning_starts=1000,
            batch_size=256,
            gamma=gamma,
            policy_kwargs=dict(net_arch=[64, 64]),
            **common,
        )
    progress = (not args.no_progress) and _has_progress_bar()
    curve: list = []
    t0 = time.perf_counter()
    model.learn(
        total_timesteps=args.timesteps, progress_bar=progress,
        callback=[_learning_callback(curve), *callbacks],
    )
    elapsed = time.perf_counter() - t0
    model.save(out / "model")
    import csv

    with (out / "learning.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(LEARNING_COLUMNS)
        w.writerows(curve)
    episodes = list(model.ep_info_buffer)
    meta = dict(
        algo=args.algo,
        action_mode=args.action_mode,
        method=method_name(args.algo, args.action_mode, getattr(args, "guard", False)),
        task=getattr(args, "task", "smooth"),
        budget=dict(timesteps=args.timesteps),
        gamma=gamma,
        timesteps=int(model.num_timesteps),
        seed=args.seed,
        num_envs=num_envs,
        a_rst=_a_rst_json(task_a_rst(args)),
        env_kwargs=env_kwargs,
        train_seconds=round(elapsed, 2),
        steps_per_second=round(model.num_timesteps / max(elapsed, 1e-9), 1),
        last_episodes_mean_reward=(
            float(np.mean([e["r"] for e in episodes])) if episodes else None
        ),
    )
    if lagrange is not None:
        # The safe-RL figures (OmniSafe's): the limit, the multiplier's path, the episode costs
        # it was updated on, the training cost rate and the share of episodes that violated.
        records = callbacks[0].records
        meta["lagrangian"] = dict(
            cost_limit=lagrange.cost_limit,
            lr=lagrange.lr,
            multiplier=lagrange.multiplier,
            updates=[dict(timesteps=t, episode_cost=c, multiplier=m) for t, c, m, _, _ in records],
            cost_rate=records[-1][3] if records else None,
            violation_share=records[-1][4] if records else None,
        )
    (out / "experiment.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(
        f"trained {meta['method']} for {meta['timesteps']} steps in {elapsed:.1f} s "
        f"({meta['steps_per_second']} steps/s); mean episode reward of the last "
        f"{len(episodes)} episodes: {meta['last_episodes_mean_reward']}; saved to {out}"
    )
    return meta
