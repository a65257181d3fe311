"""Reinforcement-learning experiments on Maglev-v0 with stable-baselines3.

Train a gain-scheduling policy (speed range sampled per episode)::

    python -m maglev_gym.experiments train --algo ppo --timesteps 100000 --a-rst 0.10 --out runs/ppo

Evaluate it over 100..600 km/h (step 10), one deterministic passage per speed::

    python -m maglev_gym.experiments evaluate --policy runs/ppo

``evaluate`` writes ``evaluation.csv`` with the columns
``method,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status,mean_ki`` (method ``rl-ppo`` / ``rl-sac``;
``kp``/``ki`` are the episode means of the scheduled gains, so the rows sit beside the
neuro-PI rows of the lead's report), ``evaluation.md`` (a Markdown table
``speed_kmh | a_v_max | a_g_max | status | mean_ki`` beside the fixed-gain PI of the
configuration) and prints a summary. TensorBoard logging only with ``--tensorboard DIR``.
Requires the ``rl`` extra (stable-baselines3; tqdm and rich for the progress bar).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from . import simulate
from .vector import MaglevVectorEnv

ALGOS = ("ppo", "sac")
CSV_COLUMNS = ["method", "a_rst", "speed_kmh", "kp", "ki", "a_v_max", "a_g_max", "status", "mean_ki"]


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


def _algo_class(name: str) -> Any:
    _require_rl()
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[name]


def _has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def train(args: argparse.Namespace) -> Dict[str, Any]:
    _require_rl()
    from stable_baselines3.common.vec_env import VecMonitor

    from .sb3 import MaglevSB3VecEnv

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs: Dict[str, Any] = dict(
        preset=args.preset,
        speed_kmh=(args.speed_min, args.speed_max),
        a_rst=args.a_rst,
        irregularity=args.irregularity,
        control_period=args.control_period,
    )
    if args.law:
        env_kwargs["law"] = args.law
    num_envs = args.num_envs or (8 if args.algo == "ppo" else 4)
    venv = VecMonitor(MaglevSB3VecEnv(num_envs, **env_kwargs))
    venv.seed(args.seed)
    cls = _algo_class(args.algo)
    common = dict(seed=args.seed, device="cpu", verbose=0, tensorboard_log=args.tensorboard)
    if args.algo == "ppo":
        model = cls(
            "MlpPolicy",
            venv,
            n_steps=256,
            batch_size=512,
            n_epochs=10,
            learning_rate=3e-4,
            gamma=0.99,
            policy_kwargs=dict(net_arch=[64, 64]),
            **common,
        )
    else:
        model = cls(
            "MlpPolicy",
            venv,
            learning_starts=1000,
            batch_size=256,
            gamma=0.99,
            policy_kwargs=dict(net_arch=[64, 64]),
            **common,
        )
    progress = (not args.no_progress) and _has_progress_bar()
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, progress_bar=progress)
    elapsed = time.perf_counter() - t0
    model.save(out / "model")
    episodes = list(model.ep_info_buffer)
    meta = dict(
        algo=args.algo,
        method=f"rl-{args.algo}",
        timesteps=int(model.num_timesteps),
        seed=args.seed,
        num_envs=num_envs,
        a_rst=args.a_rst,
        env_kwargs=env_kwargs,
        train_seconds=round(elapsed, 2),
        steps_per_second=round(model.num_timesteps / max(elapsed, 1e-9), 1),
        last_episodes_mean_reward=(
            float(np.mean([e["r"] for e in episodes])) if episodes else None
        ),
    )
    (out / "experiment.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(
        f"trained {args.algo} for {meta['timesteps']} steps in {elapsed:.1f} s "
        f"({meta['steps_per_second']} steps/s); mean episode reward of the last "
        f"{len(episodes)} episodes: {meta['last_episodes_mean_reward']}; saved to {out}"
    )
    return meta


def evaluate_policy_over_speeds(
    model: Any, env_kwargs: Dict[str, Any], speeds: Sequence[float], deterministic: bool = True
) -> List[Dict[str, Any]]:
    """One passage per speed with the policy; returns one row per speed."""
    from gymnasium.vector import AutoresetMode

    kwargs = dict(env_kwargs)
    kwargs["speed_kmh"] = (min(speeds), max(speeds))
    n = len(speeds)
    venv = MaglevVectorEnv(n, autoreset_mode=AutoresetMode.DISABLED, **kwargs)
    obs, info = venv.reset(seed=0, options={"speed_kmh": list(speeds)})
    done = np.zeros(n, dtype=bool)
    sum_ki = np.zeros(n)
    sum_kp = np.zeros(n)
    steps = np.zeros(n)
    final: List[Optional[Dict[str, Any]]] = [None] * n
    while not done.all():
        action, _ = model.predict(obs, deterministic=deterministic)
        obs, _, term, trunc, info = venv.step(action)
        live = ~done
        sum_ki[live] += info["ki"][live]
        sum_kp[live] += info["kp"][live]
        steps[live] += 1
        for i in np.flatnonzero(live & (term | trunc)):
            final[i] = {k: info[k][i] for k in ("status", "a_v_max", "a_g_max")}
        done |= term | trunc
    rows = []
    for i, v in enumerate(speeds):
        f = final[i] or {}
        rows.append(
            dict(
                speed_kmh=float(v),
                a_v_max=float(f["a_v_max"]),
                a_g_max=float(f["a_g_max"]),
                status=str(f["status"]),
                mean_ki=float(sum_ki[i] / max(steps[i], 1)),
                mean_kp=float(sum_kp[i] / max(steps[i], 1)),
            )
        )
    return rows


def evaluate(args: argparse.Namespace) -> List[Dict[str, Any]]:
    policy = Path(args.policy)
    meta = json.loads((policy / "experiment.json").read_text())
    model = _algo_class(meta["algo"]).load(policy / "model", device="cpu")
    lo, hi, step = args.speeds
    speeds = list(np.arange(lo, hi + 0.5 * step, step, dtype=float))
    env_kwargs = dict(meta["env_kwargs"])
    a_rst = float(meta["a_rst"])
    rows = evaluate_policy_over_speeds(model, env_kwargs, speeds, deterministic=True)
    method = meta.get("method", f"rl-{meta['algo']}")
    out_csv = Path(args.out) if args.out else policy / "evaluation.csv"
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    with out_csv.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for r in rows:
            w.writerow(
                [
                    method,
                    a_rst,
                    f"{r['speed_kmh']:g}",
                    f"{r['mean_kp']:.6g}",
                    f"{r['mean_ki']:.6g}",
                    f"{r['a_v_max']:.6g}",
                    f"{r['a_g_max']:.6g}",
                    r["status"],
                    f"{r['mean_ki']:.6g}",
                ]
            )
    # The configuration's fixed-gain PI at the same speeds, for comparison.
    overrides: Dict[str, Any] = {}
    if env_kwargs.get("law"):
        overrides["control.law"] = env_kwargs["law"]
    fixed = [
        simulate(env_kwargs.get("preset", "resonance"), {**overrides, "train.speed_kmh": v})
        for v in speeds
    ]
    md = out_csv.with_suffix(".md")
    lines = [
        f"# {method}: {meta['timesteps']} training steps, a_rst = {a_rst} m/s^2",
        "",
        "| speed_kmh | a_v_max | a_g_max | status | mean_ki | fixed-PI a_v_max | fixed-PI status |",
        "|---:|---:|---:|---|---:|---:|---|",
    ]
    for r, f in zip(rows, fixed):
        lines.append(
            f"| {r['speed_kmh']:g} | {r['a_v_max']:.4f} | {r['a_g_max']:.4f} | {r['status']} "
            f"| {r['mean_ki']:.3f} | {f['a_v_max']:.4f} | {f['status']} |"
        )
    ok = [r for r in rows if r["status"] == "ok"]
    within = [r for r in ok if r["a_v_max"] <= a_rst]
    fixed_ok = [f for f in fixed if f["status"] == "ok"]
    fixed_within = [f for f in fixed_ok if f["a_v_max"] <= a_rst]
    summary = (
        f"{method}: {len(ok)}/{len(rows)} passages ok, {len(within)} with a_v_max <= a_rst; "
        f"max a_v_max over ok passages {max((r['a_v_max'] for r in ok), default=float('nan')):.4f}; "
        f"fixed PI: {len(fixed_ok)} ok, {len(fixed_within)} within a_rst"
    )
    lines += ["", summary, ""]
    md.write_text("\n".join(lines))
    print(summary)
    print(f"wrote {out_csv} and {md}")
    return rows


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m maglev_gym.experiments", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train", help="train a policy with stable-baselines3")
    t.add_argument("--algo", choices=ALGOS, default="ppo")
    t.add_argument("--timesteps", type=int, default=100_000)
    t.add_argument("--a-rst", type=float, default=0.10, help="prescribed acceleration (m/s^2)")
    t.add_argument("--out", required=True, help="output directory")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--num-envs", type=int, default=None, help="default 8 (ppo) / 4 (sac)")
    t.add_argument("--preset", default="resonance")
    t.add_argument("--law", default=None, choices=["ems", "gap-feedback", "paper"])
    t.add_argument("--irregularity", default="none", choices=["none", "psd"])
    t.add_argument("--speed-min", type=float, default=100.0)
    t.add_argument("--speed-max", type=float, default=600.0)
    t.add_argument("--control-period", type=float, default=0.01)
    t.add_argument("--tensorboard", default=None, help="TensorBoard log directory (off by default)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    e = sub.add_parser("evaluate", help="evaluate a trained policy over speeds")
    e.add_argument("--policy", required=True, help="directory written by train")
    e.add_argument("--out", default=None, help="CSV path (default POLICY/evaluation.csv)")
    e.add_argument(
        "--speeds", type=float, nargs=3, default=(100.0, 600.0, 10.0), metavar=("LOW", "HIGH", "STEP")
    )
    args = p.parse_args(argv)
    if args.command == "train":
        if args.timesteps < 1:
            p.error("--timesteps must be >= 1")
        train(args)
    else:
        evaluate(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
