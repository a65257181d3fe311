"""Reinforcement-learning experiments on Maglev-v0 with stable-baselines3.

Train a gain-scheduling policy (speed range sampled per episode)::

    python -m maglev_gym.experiments train --algo ppo --timesteps 100000 --a-rst 0.10 --out runs/ppo

Evaluate it over 100..600 km/h (step 10), one deterministic passage per speed::

    python -m maglev_gym.experiments evaluate --policy runs/ppo

``evaluate`` writes ``evaluation.csv`` with the columns
``method,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status,mean_ki`` and the effort columns
``energy_j,v_rms_dev,saturated_fraction,gap_min_ratio,sperling_wz,iso2631_awk_rms`` of the
trainer's ``neuro_pi.csv`` (the comfort indices empty: the RL env keeps no history) (method ``rl-ppo`` / ``rl-sac``;
``kp``/``ki`` are the episode means of the scheduled gains, so the rows sit beside the
neuro-PI rows of the lead's report), ``evaluation.md`` (a Markdown table
``speed_kmh | a_v_max | a_g_max | status | mean_ki`` beside the fixed-gain PI of the
configuration) and prints a summary. TensorBoard logging only with ``--tensorboard DIR``.
Requires the ``rl`` extra (stable-baselines3; tqdm and rich for the progress bar).

RLlib PPO on Ray (the ``ray`` extra), the new API stack, with several env runners (Ray actors),
each stepping ``--num-envs`` environments of the native vector env ``MaglevVectorEnv``
(RLlib's ``gym_env_vectorize_mode="vector_entry_point"``: ``gymnasium.make_vec`` of the
registered id builds it, no Python loop over sub-environments)::

    python -m maglev_gym.experiments train --algo rllib-ppo --iterations 50 --num-env-runners 2 \
        --num-envs 8 --out runs/rllib-ppo [--ray-address ADDRESS]
    python -m maglev_gym.experiments evaluate --policy runs/rllib-ppo

It saves an RLlib checkpoint (``OUT/checkpoint``, every ``--checkpoint-every`` iterations and at
the end; ``OUT/experiment.json`` as for SB3); ``evaluate`` loads the RLModule of the checkpoint
(no Ray needed) and writes the same ``evaluation.csv`` (method ``rl-rllib-ppo``).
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

SB3_ALGOS = ("ppo", "sac")
RLLIB_ALGOS = ("rllib-ppo",)
ALGOS = SB3_ALGOS + RLLIB_ALGOS
CSV_COLUMNS = ["method", "a_rst", "speed_kmh", "kp", "ki", "a_v_max", "a_g_max", "status", "mean_ki"]
# The control effort and margins of each evaluated passage (the columns of the trainer's
# neuro_pi.csv; the comfort indices need a recorded history, which the RL env does not keep,
# so they are left empty).
EFFORT_COLUMNS = [
    "energy_j",
    "v_rms_dev",
    "saturated_fraction",
    "gap_min_ratio",
    "sperling_wz",
    "iso2631_awk_rms",
]
CSV_COLUMNS += EFFORT_COLUMNS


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


def _env_kwargs(args: argparse.Namespace) -> Dict[str, Any]:
    env_kwargs: Dict[str, Any] = dict(
        preset=args.preset,
        speed_kmh=(args.speed_min, args.speed_max),
        a_rst=args.a_rst,
        irregularity=args.irregularity,
        control_period=args.control_period,
    )
    if args.law:
        env_kwargs["law"] = args.law
    return env_kwargs


def rllib_ppo_config(
    env_kwargs: Dict[str, Any],
    num_env_runners: int = 2,
    num_envs_per_env_runner: int = 8,
    train_batch_size: int = 4096,
    minibatch_size: int = 512,
    num_epochs: int = 10,
    seed: int = 0,
) -> Any:
    """The RLlib PPO configuration for Maglev-v0 (new API stack): ``num_env_runners`` env
    runners, each with the native vector env of ``num_envs_per_env_runner`` environments
    (``vector_entry_point``), a 64x64 policy as the SB3 runs, torch, one local learner."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    return (
        PPOConfig()
        .api_stack(enable_rl_module_and_learner=True, enable_env_runner_and_connector_v2=True)
        .framework("torch")
        # "maglev_gym:Maglev-v0": each env runner imports maglev_gym, which registers the id
        # with its native vector entry point.
        .environment("maglev_gym:Maglev-v0", env_config=dict(env_kwargs))
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=num_envs_per_env_runner,
            gym_env_vectorize_mode="vector_entry_point",
            num_cpus_per_env_runner=1,
        )
        .learners(num_learners=0)
        .training(
            train_batch_size_per_learner=train_batch_size,
            minibatch_size=min(minibatch_size, train_batch_size),
            num_epochs=num_epochs,
            lr=3e-4,
            gamma=0.99,
        )
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[64, 64], vf_share_layers=False))
        .debugging(seed=seed)
    )


def train_rllib(args: argparse.Namespace) -> Dict[str, Any]:
    """Train RLlib PPO on a local Ray (or ``--ray-address``); saves checkpoints and
    ``experiment.json``."""
    import ray
    from ray.rllib.utils.metrics import (
        ENV_RUNNER_RESULTS,
        EPISODE_RETURN_MEAN,
        NUM_ENV_STEPS_SAMPLED_LIFETIME,
    )

    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = _env_kwargs(args)
    runners = args.num_env_runners
    num_envs = args.num_envs or 8
    batch = args.train_batch or 4096
    started_ray = False
    if not ray.is_initialized():
        # One rayon thread per vector env: the env runners hold 1 CPU each.
        ray.init(
            address=args.ray_address,
            include_dashboard=False,
            runtime_env={"env_vars": {"RAYON_NUM_THREADS": "1"}},
        )
        started_ray = True
    config = rllib_ppo_config(env_kwargs, runners, num_envs, batch, seed=args.seed)
    algo = config.build_algo() if hasattr(config, "build_algo") else config.build()
    # What each remote env runner steps (the native vector env, not a Python loop).
    env_classes = algo.env_runner_group.foreach_env_runner(
        lambda runner: type(runner.env.unwrapped).__name__, local_env_runner=False
    )
    checkpoint = out / "checkpoint"
    t0 = time.perf_counter()
    iterations, steps, ret = 0, 0, None
    try:
        while True:
            result = algo.train()
            iterations += 1
            env_results = result.get(ENV_RUNNER_RESULTS, {})
            steps = int(env_results.get(NUM_ENV_STEPS_SAMPLED_LIFETIME, result.get(NUM_ENV_STEPS_SAMPLED_LIFETIME, 0)))
            r = env_results.get(EPISODE_RETURN_MEAN)
            ret = float(r) if r is not None and np.isfinite(r) else ret
            if not args.no_progress:
                print(
                    f"iteration {iterations}: {steps} env steps, {time.perf_counter() - t0:.1f} s, "
                    f"mean episode return {ret}",
                    file=sys.stderr,
                    flush=True,
                )
            done = (args.iterations and iterations >= args.iterations) or (
                not args.iterations and steps >= args.timesteps
            )
            if done or (args.checkpoint_every and iterations % args.checkpoint_every == 0):
                algo.save_to_path(str(checkpoint))
            if done:
                break
    finally:
        algo.stop()
        if started_ray:
            ray.shutdown()
    elapsed = time.perf_counter() - t0
    meta = dict(
        algo=args.algo,
        method=f"rl-{args.algo}",
        timesteps=steps,
        iterations=iterations,
        seed=args.seed,
        num_env_runners=runners,
        num_envs=num_envs,
        vectorize_mode="vector_entry_point",
        env_runner_envs=list(env_classes),
        train_batch_size=batch,
        a_rst=args.a_rst,
        env_kwargs=env_kwargs,
        checkpoint=str(checkpoint),
        train_seconds=round(elapsed, 2),
        steps_per_second=round(steps / max(elapsed, 1e-9), 1),
        last_episodes_mean_reward=ret,
    )
    (out / "experiment.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(
        f"trained {args.algo} for {iterations} iterations, {steps} steps in {elapsed:.1f} s "
        f"({meta['steps_per_second']} steps/s, {runners} env runners x {num_envs} envs); mean "
        f"episode return {ret}; checkpoint {checkpoint}"
    )
    return meta


class RLlibPolicy:
    """The RLModule of an RLlib checkpoint with SB3's ``predict(obs, deterministic)``, so
    that :func:`evaluate_policy_over_speeds` runs it as it runs SB3 models. Needs torch, not a
    running Ray."""

    def __init__(self, module: Any) -> None:
        self.module = module

    @classmethod
    def load(cls, checkpoint: Path) -> "RLlibPolicy":
        from ray.rllib.core import (
            COMPONENT_LEARNER,
            COMPONENT_LEARNER_GROUP,
            COMPONENT_RL_MODULE,
            DEFAULT_MODULE_ID,
        )
        from ray.rllib.core.rl_module.rl_module import RLModule

        path = Path(checkpoint) / COMPONENT_LEARNER_GROUP / COMPONENT_LEARNER / COMPONENT_RL_MODULE / DEFAULT_MODULE_ID
        return cls(RLModule.from_checkpoint(str(path)))

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> Any:
        import torch

        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.as_tensor(np.asarray(obs, dtype=np.float32))})
            dist = self.module.get_inference_action_dist_cls().from_logits(out["action_dist_inputs"])
            if deterministic:
                dist = dist.to_deterministic()
            action = dist.sample().cpu().numpy()
        return np.clip(action, -1.0, 1.0).astype(np.float32), None


def train(args: argparse.Namespace) -> Dict[str, Any]:
    if args.algo in RLLIB_ALGOS:
        return train_rllib(args)
    _require_rl()
    from stable_baselines3.common.vec_env import VecMonitor

    from .sb3 import MaglevSB3VecEnv

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = _env_kwargs(args)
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
    h0 = float(venv._core.spec["h0"])
    rows = []
    for i, v in enumerate(speeds):
        f = final[i] or {}
        s = venv.summary(i)
        has_coil = s.get("v_max_used") is not None
        rows.append(
            dict(
                speed_kmh=float(v),
                a_v_max=float(f["a_v_max"]),
                a_g_max=float(f["a_g_max"]),
                status=str(f["status"]),
                mean_ki=float(sum_ki[i] / max(steps[i], 1)),
                mean_kp=float(sum_kp[i] / max(steps[i], 1)),
                energy_j=s.get("energy_j"),
                v_rms_dev=s.get("v_rms_dev"),
                saturated_fraction=s.get("saturated_fraction") if has_coil else None,
                gap_min_ratio=s["gap_min"] / h0 if s.get("gap_min") is not None else None,
                sperling_wz=s.get("sperling_wz"),
                iso2631_awk_rms=s.get("iso2631_awk_rms"),
            )
        )
    return rows


def evaluate(args: argparse.Namespace) -> List[Dict[str, Any]]:
    policy = Path(args.policy)
    meta = json.loads((policy / "experiment.json").read_text())
    if meta["algo"] in RLLIB_ALGOS:
        checkpoint = policy / "checkpoint"
        if not checkpoint.is_dir() and meta.get("checkpoint"):
            checkpoint = Path(meta["checkpoint"])
        model: Any = RLlibPolicy.load(checkpoint)
    else:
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
                + ["" if r[c] is None else repr(float(r[c])) for c in EFFORT_COLUMNS]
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
    t = sub.add_parser("train", help="train a policy with stable-baselines3 or RLlib (rllib-ppo)")
    t.add_argument("--algo", choices=ALGOS, default="ppo")
    t.add_argument("--timesteps", type=int, default=100_000)
    t.add_argument("--a-rst", type=float, default=0.10, help="prescribed acceleration (m/s^2)")
    t.add_argument("--out", required=True, help="output directory")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--num-envs", type=int, default=None, help="default 8 (ppo, rllib-ppo: per env runner) / 4 (sac)")
    t.add_argument("--preset", default="resonance")
    t.add_argument("--law", default=None, choices=["ems", "gap-feedback", "paper", "lqr"])
    t.add_argument("--irregularity", default="none", choices=["none", "psd"])
    t.add_argument("--speed-min", type=float, default=100.0)
    t.add_argument("--speed-max", type=float, default=600.0)
    t.add_argument("--control-period", type=float, default=0.01)
    t.add_argument("--tensorboard", default=None, help="TensorBoard log directory (off by default)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    r = t.add_argument_group("rllib-ppo (the ray extra)")
    r.add_argument("--iterations", type=int, default=None, help="training iterations (default: until --timesteps)")
    r.add_argument("--num-env-runners", type=int, default=2, help="env runners (Ray actors, 1 CPU each)")
    r.add_argument("--train-batch", type=int, default=None, help="env steps per iteration (default 4096)")
    r.add_argument("--checkpoint-every", type=int, default=10, help="save a checkpoint every N iterations")
    r.add_argument("--ray-address", default=None, help="a running Ray cluster (default: start a local one)")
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
        if args.algo in RLLIB_ALGOS:
            for name in ("iterations", "num_env_runners", "train_batch", "num_envs"):
                value = getattr(args, name)
                if value is not None and value < (0 if name == "num_env_runners" else 1):
                    p.error(f"--{name.replace('_', '-')} {value}: must be >= {0 if name == 'num_env_runners' else 1}")
        train(args)
    else:
        evaluate(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
