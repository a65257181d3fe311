"""The command line ``python -m maglev_gym.experiments`` (train, evaluate, benchmark,
summarize) and the whole benchmark: every (algo, action mode, seed) trained and evaluated, one
at a time."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .._core import DEFAULT_A_RST
from .cases import ALL_CONDITIONS, CONDITIONS, EVALUATION_A_RST
from .evaluate import evaluate, summary_table
from .options import (
    ACTION_MODES,
    GRADED_TASKS,
    ALGOS,
    REWARD_WEIGHTS,
    TASKS,
    RLLIB_ALGOS,
    SB3_ALGOS,
    _add_reward_weight_flags,
    method_name,
    parse_a_rst,
)
from .sb3 import train


def _merge_runs(old: Sequence[Dict[str, Any]], new: Sequence[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """``old`` runs.json entries with those of ``new`` replacing the same (method, seed),
    sorted by method and seed."""
    key = lambda r: (r["method"], r["seed"])  # noqa: E731
    merged = {key(r): r for r in old}
    merged.update({key(r): r for r in new})
    return [merged[k] for k in sorted(merged)]


def _train_argv(args: argparse.Namespace, algo: str, mode: str, seed: int, runs: Path) -> List[str]:
    """The ``train`` command line of one benchmark run."""
    steps = args.sac_timesteps if algo == "sac" else args.ppo_timesteps
    argv = [
        "train", "--algo", algo, "--action-mode", mode, "--a-rst", args.a_rst,
        "--timesteps", str(steps), "--seed", str(seed),
        "--out", str(runs / f"{method_name(algo, mode, getattr(args, 'guard', False))}-seed{seed}"),
        "--no-progress", "--task", args.task,
    ]
    if mode == "voltage" and args.voltage_limit is not None:
        argv += ["--voltage-limit", str(args.voltage_limit)]
    for name in REWARD_WEIGHTS:
        value = getattr(args, name)
        if (mode == "voltage" or args.task in GRADED_TASKS) and value is not None:
            argv += ["--" + name.replace("_", "-"), str(value)]
    if getattr(args, "guard", False):
        argv.append("--guard")
    if algo == "ppo-lag":
        argv += ["--cost-limit", str(args.cost_limit), "--lagrange-lr", str(args.lagrange_lr)]
    return argv


def benchmark(args: argparse.Namespace) -> List[Dict[str, Any]]:
    """Train and evaluate every (algo, action mode, seed) of the benchmark, one at a time:
    ``OUT/{method}-seed{N}.csv`` (the trainer's ``results/rl``), the policies under ``--runs``,
    and ``OUT/runs.json`` (budget, wall times, commands)."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = Path(args.runs)
    done: List[Dict[str, Any]] = []
    # runs.json keeps the entries of earlier benchmark calls (other methods or seeds).
    old_path = out / "runs.json"
    old = json.loads(old_path.read_text()) if old_path.exists() else []
    planned = [
        (algo, mode, seed) for algo in args.algos for mode in args.action_modes for seed in args.seeds
    ]
    trained: Dict[Any, float] = {}
    if args.jobs > 1:
        # Train in parallel processes (one core each), then evaluate one at a time below.
        import subprocess

        procs = []
        for algo, mode, seed in planned:
            argv = _train_argv(args, algo, mode, seed, runs)
            while len([p for p in procs if p[1].poll() is None]) >= args.jobs:
                time.sleep(1.0)
            procs.append(((algo, mode, seed), subprocess.Popen([sys.executable, "-m", __package__, *argv]), time.perf_counter()))
        for key, proc, t0 in procs:
            if proc.wait() != 0:
                raise SystemExit(f"training {key} failed (exit code {proc.returncode})")
            method = method_name(key[0], key[1], getattr(args, "guard", False))
            meta = json.loads((runs / f"{method}-seed{key[2]}" / "experiment.json").read_text())
            trained[key] = meta["train_seconds"]
    for algo in args.algos:
        for mode in args.action_modes:
            for seed in args.seeds:
                method = method_name(algo, mode, getattr(args, "guard", False))
                policy = runs / f"{method}-seed{seed}"
                csv_path = out / f"{method}-seed{seed}.csv"
                train_argv = _train_argv(args, algo, mode, seed, runs)
                eval_argv = ["evaluate", "--policy", str(policy), "--out", str(csv_path)]
                if args.task == "graded":
                    eval_argv += ["--conditions", *CONDITIONS, "graded"]
                t0 = time.perf_counter()
                if (algo, mode, seed) not in trained:
                    main(train_argv)
                t1 = time.perf_counter()
                main(eval_argv)
                t2 = time.perf_counter()
                meta = json.loads((policy / "experiment.json").read_text())
                curve = policy / "learning.csv"
                if curve.exists():
                    # Beside, not among, the evaluation tables the trainer merges.
                    (out / "learning").mkdir(exist_ok=True)
                    (out / "learning" / f"{method}-seed{seed}.csv").write_text(curve.read_text())
                done.append(
                    dict(
                        method=method,
                        seed=seed,
                        timesteps=meta["timesteps"],
                        train_seconds=meta["train_seconds"],
                        task=args.task,
                        steps_per_second=meta.get("steps_per_second"),
                        train_wall_seconds=round(t1 - t0, 1) if (algo, mode, seed) not in trained else None,
                        parallel_jobs=args.jobs,
                        evaluate_wall_seconds=round(t2 - t1, 1),
                        train="python -m maglev_gym.experiments " + " ".join(train_argv),
                        evaluate="python -m maglev_gym.experiments " + " ".join(eval_argv),
                        csv=str(csv_path),
                    )
                )
                (out / "runs.json").write_text(json.dumps(_merge_runs(old, done), indent=2) + "\n")
    print(summary_table(out))
    return done


def _parser() -> argparse.ArgumentParser:
    """The command line of ``python -m maglev_gym.experiments``."""
    doc = sys.modules[__package__].__doc__ or ""
    p = argparse.ArgumentParser(prog="python -m maglev_gym.experiments", description=doc.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train", help="train a policy with stable-baselines3 or RLlib (rllib-ppo)")
    t.add_argument("--algo", choices=ALGOS, default="ppo")
    t.add_argument("--action-mode", choices=ACTION_MODES, default="gains", help="the env option action_mode")
    t.add_argument(
        "--voltage-limit", type=float, default=None,
        help="largest voltage correction per vehicle in voltage mode (V; default the env's, 5)",
    )
    _add_reward_weight_flags(t, "")
    t.add_argument("--timesteps", type=int, default=100_000)
    t.add_argument(
        "--gamma", type=float, default=None,
        help="discount factor (default 0.99 smooth, 0.999 graded: a passage is up to 1,188 steps)",
    )
    t.add_argument(
        "--task", choices=TASKS, default="smooth",
        help="smooth: the env defaults (smooth guideway, ems); graded: maglev_gym.GRADED "
        "(graded PSD track, the lqr gain vector, the benchmark's reward); line: maglev_gym.LINE "
        "(MaglevLine-v0: the graded task on a 20-span line of changing quality, the guard on)",
    )
    t.add_argument(
        "--a-rst", type=parse_a_rst, default=None,
        help="prescribed acceleration (m/s^2): a number (0.10) or a range LOW:HIGH (0.05:0.20) "
        "sampled per episode (default: 0.10 smooth, 0.05:0.20 graded)",
    )
    t.add_argument("--out", required=True, help="output directory")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--num-envs", type=int, default=None, help="default 8 (ppo, rllib-ppo: per env runner) / 4 (sac)")
    t.add_argument("--preset", default="resonance")
    t.add_argument("--law", default=None, choices=["ems", "gap-feedback", "paper", "lqr"])
    t.add_argument("--irregularity", default="none", choices=["none", "psd"])
    t.add_argument("--speed-min", type=float, default=100.0)
    t.add_argument("--speed-max", type=float, default=600.0)
    t.add_argument(
        "--control-period", type=float, default=None,
        help="simulated seconds per env step (default 0.01 smooth, 0.05 graded)",
    )
    t.add_argument(
        "--guard", action="store_true",
        help="the gap guard under the policy (config control.guard = band, docs/model.md 5.16)",
    )
    t.add_argument(
        "--cost-limit", type=float, default=1.0,
        help="ppo-lag: the limit d of the expected episode cost J_c = E[sum info['cost']]",
    )
    t.add_argument("--lagrange-lr", type=float, default=0.035, help="ppo-lag: the multiplier's step")
    t.add_argument("--tensorboard", default=None, help="TensorBoard log directory (off by default)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    r = t.add_argument_group("rllib-ppo (the ray extra)")
    r.add_argument("--iterations", type=int, default=None, help="training iterations (default: until --timesteps)")
    r.add_argument("--num-env-runners", type=int, default=2, help="env runners (Ray actors, 1 CPU each)")
    r.add_argument("--train-batch", type=int, default=None, help="env steps per iteration (default 4096)")
    r.add_argument("--checkpoint-every", type=int, default=10, help="save a checkpoint every N iterations")
    r.add_argument("--ray-address", default=None, help="a running Ray cluster (default: start a local one)")
    e = sub.add_parser("evaluate", help="benchmark rows of a trained policy (the trainer's neuro-PI cases)")
    e.add_argument("--policy", required=True, help="directory written by train")
    e.add_argument("--out", default=None, help="CSV path (default POLICY/evaluation.csv)")
    e.add_argument(
        "--guard-off", action="store_true",
        help="a policy trained with the gap guard, evaluated without it (its method name + '-off')",
    )
    e.add_argument(
        "--conditions", nargs="+", choices=ALL_CONDITIONS, default=list(CONDITIONS),
        help="which cases (default the three of the neuro-PI benchmark: training, unseen, "
        "irregular; graded: the trainer's graded track, 6 levels x hold-out seeds)",
    )
    e.add_argument(
        "--a-rst-values", type=float, nargs="+", default=list(EVALUATION_A_RST),
        help=f"a_rst of the passages (default {' '.join(f'{a:.2f}' for a in EVALUATION_A_RST)}, the trainer's)",
    )
    b = sub.add_parser("benchmark", help="train and evaluate PPO and SAC in both action modes, seeds 0 1 2")
    b.add_argument("--out", default="results/rl", help="folder of the evaluation CSVs")
    b.add_argument("--runs", default="runs/rl", help="folder of the trained policies")
    b.add_argument("--algos", nargs="+", choices=SB3_ALGOS, default=list(SB3_ALGOS))
    b.add_argument("--action-modes", nargs="+", choices=ACTION_MODES, default=list(ACTION_MODES))
    b.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    b.add_argument("--task", choices=TASKS, default="smooth", help="the training task (see train --task)")
    b.add_argument("--jobs", type=int, default=1, help="trainings run at once (processes, one core each)")
    b.add_argument("--ppo-timesteps", type=int, default=200_000)
    b.add_argument("--sac-timesteps", type=int, default=40_000)
    b.add_argument("--a-rst", default="0.05:0.20", help="the training a_rst (number or LOW:HIGH)")
    b.add_argument(
        "--voltage-limit", type=float, default=None,
        help="largest voltage correction per vehicle of the voltage-mode runs (V; default the env's, 5)",
    )
    _add_reward_weight_flags(b, "of the voltage-mode runs ")
    b.add_argument("--guard", action="store_true", help="every training with the gap guard (see train --guard)")
    b.add_argument("--cost-limit", type=float, default=1.0, help="ppo-lag's episode cost limit")
    b.add_argument("--lagrange-lr", type=float, default=0.035, help="ppo-lag's multiplier step")
    m = sub.add_parser("summarize", help="the Markdown table of a folder of benchmark CSVs")
    m.add_argument("folder")
    m.add_argument(
        "--graded", action="store_true",
        help="also the graded-track goals and learning curves (needs FOLDER/graded_baselines.json)",
    )
    g = sub.add_parser(
        "graded-baselines",
        help="search the constant actions of the graded task's box: best constant, oracle schedule",
    )
    g.add_argument("--out", default="results/rl/graded_baselines.json")
    g.add_argument("--law", default=None, choices=["ems", "lqr"], help="default the task's (lqr)")
    g.add_argument(
        "--guard", action="store_true",
        help="the gap guard under every constant (config control.guard = band), as under a guarded policy",
    )
    _add_reward_weight_flags(g, "of the learning curves' returns ")
    c = sub.add_parser(
        "graded-confirm",
        help="trained policies, the best constant and the oracle on graded seeds never used (2001, 2002)",
    )
    c.add_argument("--policies", nargs="+", required=True, help="folders written by train")
    c.add_argument("--baselines", default="results/rl/graded_baselines.json")
    c.add_argument("--out", default="results/rl/graded_confirm.json")
    n = sub.add_parser(
        "line",
        help="MaglevLine-v0: trained policies and the best constant with the guard on the line "
        "study's hold-out and confirmation lines, beside its per-span schedule",
    )
    n.add_argument("--policies", nargs="*", default=[], help="folders written by train --task line")
    n.add_argument("--schedule-csv", default="results/line/schedule.csv", help="trainer line's passages")
    n.add_argument("--schedule", default="window lqr", help="the study's per-span schedule (its method)")
    n.add_argument("--out", default="results/rl/line.json")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = _parser()
    args = p.parse_args(argv)
    if args.command == "train":
        if args.timesteps < 1:
            p.error("--timesteps must be >= 1")
        if args.algo in RLLIB_ALGOS:
            for name in ("iterations", "num_env_runners", "train_batch", "num_envs"):
                value = getattr(args, name)
                if value is not None and value < (0 if name == "num_env_runners" else 1):
                    p.error(f"--{name.replace('_', '-')} {value}: must be >= {0 if name == 'num_env_runners' else 1}")
        train(args)
    elif args.command == "evaluate":
        try:
            evaluate(args)
        except ValueError as err:
            p.error(str(err))
    elif args.command == "benchmark":
        parse_a_rst(args.a_rst)
        benchmark(args)
    elif args.command == "graded-confirm":
        from .graded import confirm, confirm_table

        base = json.loads(Path(args.baselines).read_text())
        print(confirm_table(confirm([Path(p) for p in args.policies], base, Path(args.out))), end="")
    elif args.command == "line":
        from .line import benchmark as line_benchmark, line_table

        schedule_csv = Path(args.schedule_csv)
        if not schedule_csv.is_file():
            p.error(f"--schedule-csv {schedule_csv}: not a file (run `trainer line` first)")
        for policy in args.policies:
            if not (Path(policy) / "experiment.json").is_file():
                p.error(f"--policies {policy}: no experiment.json (a folder written by train --task line)")
        try:
            result = line_benchmark([Path(x) for x in args.policies], schedule_csv, Path(args.out), args.schedule)
        except ValueError as err:
            p.error(str(err))
        print(line_table(result), end="")
    elif args.command == "graded-baselines":
        from .. import GRADED
        from .graded import baselines

        env_kwargs = dict(GRADED)
        if args.law:
            env_kwargs["law"] = args.law
        for name in REWARD_WEIGHTS:
            if getattr(args, name, None) is not None:
                env_kwargs[name] = getattr(args, name)
        if args.guard:
            env_kwargs["config"] = {"control.guard": "band"}
        baselines(env_kwargs, Path(args.out))
    else:
        print(summary_table(Path(args.folder)), end="")
        if args.graded:
            from .graded import graded_summary

            print(graded_summary(Path(args.folder)), end="")
    return 0
