"""Reinforcement-learning experiments on Maglev-v0 with stable-baselines3 (and RLlib).

Train one policy for every a_rst of a range (a_rst is an observation channel, sampled per
episode) and every speed of 100..600 km/h, in either action mode::

    python -m maglev_gym.experiments train --algo ppo --action-mode gains --a-rst 0.05:0.20 \
        --timesteps 200000 --seed 0 --out runs/rl-ppo-gains-seed0

``--a-rst`` is a number (``0.10``) or a range ``LOW:HIGH``; the method is
``rl-{algo}-{action_mode}`` (``rl-ppo-gains``, ``rl-sac-voltage``, ``rl-rllib-ppo-gains``),
stored in ``OUT/experiment.json`` with the budget, the seed and the wall time.

Evaluate it on the cases of the trainer's neuro-PI benchmark, at a_rst = 0.05, 0.10, 0.15 and
0.20 m/s^2, one deterministic passage per case::

    python -m maglev_gym.experiments evaluate --policy runs/rl-ppo-gains-seed0 \
        --out results/rl/rl-ppo-gains-seed0.csv

The cases (``trainer/src/defaults.rs``): ``training``, 100, 110, ..., 600 km/h on the smooth
guideway; ``unseen``, 105, 255, 355, 365, 595 km/h on the smooth guideway; ``irregular``,
100, 150, ..., 600 km/h on the PSD guideway of Eq. 26 as printed (Av = 1.5e-7, the preset's
other defaults) with the irregularity seeds 1001 and 1002, i.e. the guideway of
``trainer simulate --set irregularity.kind=psd --set irregularity.seed=1001``. The CSV has
exactly the header of the trainer's ``neuro_pi.csv`` (``CSV_COLUMNS``) and its condition
names; ``seed`` is the irregularity seed (empty on the smooth guideway). ``kp``/``ki`` are the episode means of the scheduled gains (``gains`` mode) or the
configuration's fixed PI gains (``voltage`` mode); the comfort indices are empty (the RL env
keeps no history). Beside it, ``evaluation.md`` summarises the passages per case and a_rst.

The whole benchmark (PPO and SAC, both action modes, seeds 0, 1, 2), one run at a time::

    python -m maglev_gym.experiments benchmark --out results/rl --runs runs/rl \
        --ppo-timesteps 200000 --sac-timesteps 40000
    python -m maglev_gym.experiments summarize results/rl

TensorBoard logging only with ``--tensorboard DIR``. Requires the ``rl`` extra
(stable-baselines3; tqdm and rich for the progress bar).

RLlib PPO on Ray (the ``ray`` extra), the new API stack, with several env runners (Ray actors),
each stepping ``--num-envs`` environments of the native vector env ``MaglevVectorEnv``
(RLlib's ``gym_env_vectorize_mode="vector_entry_point"``: ``gymnasium.make_vec`` of the
registered id builds it, no Python loop over sub-environments)::

    python -m maglev_gym.experiments train --algo rllib-ppo --iterations 50 --num-env-runners 2 \
        --num-envs 8 --out runs/rllib-ppo [--ray-address ADDRESS]
    python -m maglev_gym.experiments evaluate --policy runs/rllib-ppo

It saves an RLlib checkpoint (``OUT/checkpoint``, every ``--checkpoint-every`` iterations and at
the end; ``OUT/experiment.json`` as for SB3); ``evaluate`` loads the RLModule of the checkpoint
(no Ray needed) and writes the same table (method ``rl-rllib-ppo-{action_mode}``).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .vector import MaglevVectorEnv

SB3_ALGOS = ("ppo", "sac")
RLLIB_ALGOS = ("rllib-ppo",)
ALGOS = SB3_ALGOS + RLLIB_ALGOS
ACTION_MODES = ("gains", "voltage")
# The header of the trainer's neuro_pi.csv (trainer/src/results.rs, NeuroPiRow), then the
# control effort and margins of each evaluated passage (the comfort indices need a recorded
# history, which the RL env does not keep, so they are left empty).
CSV_COLUMNS = [
    "method",
    "condition",
    "a_rst",
    "speed_kmh",
    "kp",
    "ki",
    "a_v_max",
    "a_g_max",
    "status",
    "seed",
]
EFFORT_COLUMNS = [
    "energy_j",
    "v_rms_dev",
    "saturated_fraction",
    "gap_min_ratio",
    "sperling_wz",
    "iso2631_awk_rms",
]
CSV_COLUMNS += EFFORT_COLUMNS

# The evaluation cases of the trainer (trainer/src/defaults.rs: PAPER_SPEEDS, UNSEEN_SPEEDS,
# PSD_SPEEDS, PSD_SEEDS, PSD_AV; A_RST): case -> (speeds km/h, irregularity seeds, None for
# the smooth guideway).
TRAINING_SPEEDS = [float(v) for v in range(100, 601, 10)]
UNSEEN_SPEEDS = [105.0, 255.0, 355.0, 365.0, 595.0]
PSD_SPEEDS = [float(v) for v in range(100, 601, 50)]
PSD_SEEDS = [1001, 1002]
PSD_AV = 1.5e-7
EVALUATION_A_RST = [0.05, 0.10, 0.15, 0.20]
CASES: Dict[str, Tuple[List[float], List[Optional[int]]]] = {
    "training": (TRAINING_SPEEDS, [None]),
    "unseen": (UNSEEN_SPEEDS, [None]),
    "irregular": (PSD_SPEEDS, list(PSD_SEEDS)),
}
CONDITIONS = tuple(CASES)
# The word of the CSV's condition column: the trainer's `Condition` (trainer/src/results.rs).
CONDITION_COLUMN = {"training": "training", "unseen": "unseen", "irregular": "irregular"}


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
REWARD_WEIGHTS = ("w_acc", "w_exceed", "w_effort")


def _add_reward_weight_flags(parser: argparse.ArgumentParser, which: str) -> None:
    for name in REWARD_WEIGHTS:
        parser.add_argument(
            "--" + name.replace("_", "-"), type=float, default=None,
            help=f"the env's reward weight {name} {which}(default the env's: w_acc 1, w_exceed 1, w_effort 0.1)",
        )


def _merge_runs(old: Sequence[Dict[str, Any]], new: Sequence[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """``old`` runs.json entries with those of ``new`` replacing the same (method, seed),
    sorted by method and seed."""
    key = lambda r: (r["method"], r["seed"])  # noqa: E731
    merged = {key(r): r for r in old}
    merged.update({key(r): r for r in new})
    return [merged[k] for k in sorted(merged)]


def _env_kwargs(args: argparse.Namespace) -> Dict[str, Any]:
    env_kwargs: Dict[str, Any] = dict(
        preset=args.preset,
        speed_kmh=(args.speed_min, args.speed_max),
        a_rst=_a_rst_json(args.a_rst),
        irregularity=args.irregularity,
        control_period=args.control_period,
        action_mode=args.action_mode,
    )
    if args.voltage_limit is not None:
        env_kwargs["voltage_limit"] = args.voltage_limit
    for name in REWARD_WEIGHTS:
        value = getattr(args, name, None)
        if value is not None:
            env_kwargs[name] = value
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
        action_mode=args.action_mode,
        method=f"rl-{args.algo}-{args.action_mode}",
        timesteps=steps,
        budget=dict(iterations=args.iterations, timesteps=None if args.iterations else args.timesteps),
        iterations=iterations,
        seed=args.seed,
        num_env_runners=runners,
        num_envs=num_envs,
        vectorize_mode="vector_entry_point",
        env_runner_envs=list(env_classes),
        train_batch_size=batch,
        a_rst=_a_rst_json(args.a_rst),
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
        action_mode=args.action_mode,
        method=f"rl-{args.algo}-{args.action_mode}",
        budget=dict(timesteps=args.timesteps),
        timesteps=int(model.num_timesteps),
        seed=args.seed,
        num_envs=num_envs,
        a_rst=_a_rst_json(args.a_rst),
        env_kwargs=env_kwargs,
        train_seconds=round(elapsed, 2),
        steps_per_second=round(model.num_timesteps / max(elapsed, 1e-9), 1),
        last_episodes_mean_reward=(
            float(np.mean([e["r"] for e in episodes])) if episodes else None
        ),
    )
    (out / "experiment.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(
        f"trained {meta['method']} for {meta['timesteps']} steps in {elapsed:.1f} s "
        f"({meta['steps_per_second']} steps/s); mean episode reward of the last "
        f"{len(episodes)} episodes: {meta['last_episodes_mean_reward']}; saved to {out}"
    )
    return meta


def evaluation_cases(conditions: Sequence[str] = CONDITIONS) -> List[Dict[str, Any]]:
    """The evaluation cases of the trainer's neuro-PI benchmark (``trainer/src/neuro_pi.rs``,
    ``trainer/src/defaults.rs``), one entry per guideway: ``condition`` (the CSV's word),
    ``case`` (training, unseen or irregular), ``speeds`` (km/h), ``seed`` (PSD seed or None)
    and ``config`` (the configuration overrides of that guideway)."""
    out: List[Dict[str, Any]] = []
    for name in conditions:
        if name not in CASES:
            raise ValueError(f"condition {name!r}: expected one of {list(CASES)}")
        speeds, seeds = CASES[name]
        for seed in seeds:
            config: Dict[str, Any] = {"irregularity.kind": "none"}
            if seed is not None:
                config = {
                    "irregularity.kind": "psd",
                    "irregularity.seed": int(seed),
                    "irregularity.av": PSD_AV,
                }
            out.append(
                dict(case=name, condition=CONDITION_COLUMN[name], speeds=list(speeds), seed=seed, config=config)
            )
    return out


def case_env_kwargs(env_kwargs: Dict[str, Any], config: Dict[str, Any]) -> Dict[str, Any]:
    """The training ``env_kwargs`` on the guideway of an evaluation case: the case's
    irregularity overrides on top of the training configuration, and the option
    ``irregularity`` "none" (the configuration's guideway, not a fresh realisation per
    episode), so that the passage is the one of ``maglev_gym.simulate`` with those overrides."""
    kwargs = dict(env_kwargs)
    kwargs["config"] = {**dict(env_kwargs.get("config") or {}), **config}
    kwargs["irregularity"] = "none"
    return kwargs


def evaluate_policy(
    model: Any,
    env_kwargs: Dict[str, Any],
    speeds: Sequence[float],
    a_rsts: Sequence[float],
    deterministic: bool = True,
) -> List[Dict[str, Any]]:
    """One passage per (a_rst, speed) with the policy, all stepped together in one vector env
    (reset options ``speed_kmh`` and ``a_rst``); one row per passage, a_rst-major. ``kp``/``ki``
    are the episode means of the gains in use (in ``voltage`` mode the configuration's fixed
    gains, read at the start)."""
    from gymnasium.vector import AutoresetMode

    pairs = [(float(a), float(v)) for a in a_rsts for v in speeds]
    kwargs = dict(env_kwargs)
    kwargs["speed_kmh"] = (min(speeds), max(speeds))
    n = len(pairs)
    venv = MaglevVectorEnv(n, autoreset_mode=AutoresetMode.DISABLED, **kwargs)
    voltage = venv.core.spec["action_mode"] == "voltage"
    obs, info = venv.reset(
        seed=0, options={"speed_kmh": [v for _, v in pairs], "a_rst": [a for a, _ in pairs]}
    )
    start_ki, start_kp = info["ki"].copy(), info["kp"].copy()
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
            final[i] = {k: info[k][i] for k in ("status", "a_v_max", "a_g_max", "a_rst")}
        done |= term | trunc
    h0 = float(venv.core.spec["h0"])
    rows = []
    for i, (a_rst, v) in enumerate(pairs):
        f = final[i] or {}
        assert float(f["a_rst"]) == a_rst, (f, a_rst)
        s = venv.summary(i)
        has_coil = s.get("v_max_used") is not None
        if voltage:
            ki, kp = float(start_ki[i]), float(start_kp[i])
        else:
            ki, kp = float(sum_ki[i] / max(steps[i], 1)), float(sum_kp[i] / max(steps[i], 1))
        rows.append(
            dict(
                a_rst=a_rst,
                speed_kmh=v,
                a_v_max=float(f["a_v_max"]),
                a_g_max=float(f["a_g_max"]),
                status=str(f["status"]),
                ki=ki,
                kp=kp,
                energy_j=s.get("energy_j"),
                v_rms_dev=s.get("v_rms_dev"),
                saturated_fraction=s.get("saturated_fraction") if has_coil else None,
                gap_min_ratio=s["gap_min"] / h0 if s.get("gap_min") is not None else None,
                sperling_wz=s.get("sperling_wz"),
                iso2631_awk_rms=s.get("iso2631_awk_rms"),
            )
        )
    return rows


def _cell(x: Any) -> str:
    return "" if x is None else repr(float(x))


def load_policy(policy: Path) -> Any:
    """The model saved by ``train`` in ``policy`` (SB3 or an RLlib checkpoint)."""
    meta = json.loads((policy / "experiment.json").read_text())
    if meta["algo"] in RLLIB_ALGOS:
        checkpoint = policy / "checkpoint"
        if not checkpoint.is_dir() and meta.get("checkpoint"):
            checkpoint = Path(meta["checkpoint"])
        return RLlibPolicy.load(checkpoint)
    return _algo_class(meta["algo"]).load(policy / "model", device="cpu")


def evaluate(args: argparse.Namespace) -> List[Dict[str, Any]]:
    """The benchmark rows of one trained policy: every case of ``--conditions`` at every a_rst
    of ``--a-rst-values``, written as the trainer's ``neuro_pi.csv`` rows."""
    policy = Path(args.policy)
    meta = json.loads((policy / "experiment.json").read_text())
    model = load_policy(policy)
    env_kwargs = dict(meta["env_kwargs"])
    method = meta.get("method", f"rl-{meta['algo']}")
    a_rsts = [float(a) for a in args.a_rst_values]
    t0 = time.perf_counter()
    rows: List[Dict[str, Any]] = []
    for case in evaluation_cases(args.conditions):
        kwargs = case_env_kwargs(env_kwargs, case["config"])
        for r in evaluate_policy(model, kwargs, case["speeds"], a_rsts, deterministic=True):
            rows.append(dict(r, method=method, condition=case["condition"], case=case["case"], seed=case["seed"]))
    elapsed = time.perf_counter() - t0
    out_csv = Path(args.out) if args.out else policy / "evaluation.csv"
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    with out_csv.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for r in rows:
            w.writerow(
                [
                    method,
                    r["condition"],
                    f"{r['a_rst']:g}",
                    f"{r['speed_kmh']:g}",
                    repr(r["kp"]),
                    repr(r["ki"]),
                    repr(r["a_v_max"]),
                    repr(r["a_g_max"]),
                    r["status"],
                    "" if r["seed"] is None else str(r["seed"]),
                ]
                + [_cell(r[c]) for c in EFFORT_COLUMNS]
            )
    md = out_csv.with_suffix(".md")
    lines = [
        f"# {method}: {meta['timesteps']} training steps, seed {meta.get('seed')}, "
        f"trained on a_rst = {meta.get('a_rst')} m/s^2",
        "",
        "| case | a_rst | passages | ok | a_v_max <= a_rst | max a_v_max (ok) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name in args.conditions:
        for a in a_rsts:
            sel = [r for r in rows if r["case"] == name and r["a_rst"] == a]
            ok = [r for r in sel if r["status"] == "ok"]
            within = [r for r in ok if r["a_v_max"] <= a]
            top = max((r["a_v_max"] for r in ok), default=float("nan"))
            lines.append(f"| {name} | {a:g} | {len(sel)} | {len(ok)} | {len(within)} | {top:.4f} |")
    summary = (
        f"{method}: {len(rows)} passages in {elapsed:.1f} s, "
        f"{sum(r['status'] == 'ok' for r in rows)} ok, "
        f"{sum(r['status'] == 'ok' and r['a_v_max'] <= r['a_rst'] for r in rows)} within their a_rst"
    )
    lines += ["", summary, ""]
    md.write_text("\n".join(lines))
    print(summary)
    print(f"wrote {out_csv} and {md}")
    return rows


def read_rows(path: Path) -> List[Dict[str, str]]:
    with Path(path).open() as fh:
        return list(csv.DictReader(fh))


def share_meeting(rows: Sequence[Dict[str, str]], a_rst: float = 0.10) -> float:
    """Share of the training speeds whose passage at ``a_rst`` is ok with a_v_max <= a_rst."""
    sel = [r for r in rows if r["condition"] == "training" and float(r["a_rst"]) == a_rst]
    good = [r for r in sel if r["status"] == "ok" and float(r["a_v_max"]) <= a_rst]
    return len(good) / len(sel) if sel else float("nan")


def a_v_max_at(rows: Sequence[Dict[str, str]], speed: float = 360.0, a_rst: float = 0.10) -> float:
    """a_v_max of the smooth training passage at ``speed`` with ``a_rst``."""
    for r in rows:
        if (
            r["condition"] == "training"
            and float(r["speed_kmh"]) == speed
            and float(r["a_rst"]) == a_rst
        ):
            return float(r["a_v_max"])
    return float("nan")


def summary_table(folder: Path) -> str:
    """The Markdown table of ``folder/*-seed*.csv`` per method: mean and spread (min..max over
    seeds) of the share of training speeds meeting a_rst = 0.10 and of a_v_max at 360 km/h
    (smooth, a_rst = 0.10)."""
    by_method: Dict[str, List[Tuple[int, List[Dict[str, str]]]]] = {}
    for path in sorted(Path(folder).glob("*-seed*.csv")):
        method, _, seed = path.stem.rpartition("-seed")
        by_method.setdefault(method, []).append((int(seed), read_rows(path)))
    lines = [
        "| method | seeds | share of training speeds with a_v_max <= 0.10: mean (min..max) "
        "| a_v_max at 360 km/h, a_rst 0.10 (m/s^2): mean (min..max) |",
        "|---|---|---:|---:|",
    ]
    for method, runs in sorted(by_method.items()):
        runs.sort()
        shares = [share_meeting(rows) for _, rows in runs]
        peaks = [a_v_max_at(rows) for _, rows in runs]
        seeds = ",".join(str(s) for s, _ in runs)
        lines.append(
            f"| {method} | {seeds} | {np.mean(shares):.3f} ({min(shares):.3f}..{max(shares):.3f}) "
            f"| {np.mean(peaks):.4f} ({min(peaks):.4f}..{max(peaks):.4f}) |"
        )
    return "\n".join(lines) + "\n"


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
    for algo in args.algos:
        steps = args.ppo_timesteps if algo == "ppo" else args.sac_timesteps
        for mode in args.action_modes:
            for seed in args.seeds:
                method = f"rl-{algo}-{mode}"
                policy = runs / f"{method}-seed{seed}"
                csv_path = out / f"{method}-seed{seed}.csv"
                train_argv = [
                    "train", "--algo", algo, "--action-mode", mode, "--a-rst", args.a_rst,
                    "--timesteps", str(steps), "--seed", str(seed), "--out", str(policy),
                    "--no-progress",
                ]
                if mode == "voltage" and args.voltage_limit is not None:
                    train_argv += ["--voltage-limit", str(args.voltage_limit)]
                for name in REWARD_WEIGHTS:
                    value = getattr(args, name)
                    if mode == "voltage" and value is not None:
                        train_argv += ["--" + name.replace("_", "-"), str(value)]
                eval_argv = ["evaluate", "--policy", str(policy), "--out", str(csv_path)]
                t0 = time.perf_counter()
                main(train_argv)
                t1 = time.perf_counter()
                main(eval_argv)
                t2 = time.perf_counter()
                meta = json.loads((policy / "experiment.json").read_text())
                done.append(
                    dict(
                        method=method,
                        seed=seed,
                        timesteps=meta["timesteps"],
                        train_seconds=meta["train_seconds"],
                        train_wall_seconds=round(t1 - t0, 1),
                        evaluate_wall_seconds=round(t2 - t1, 1),
                        train="python -m maglev_gym.experiments " + " ".join(train_argv),
                        evaluate="python -m maglev_gym.experiments " + " ".join(eval_argv),
                        csv=str(csv_path),
                    )
                )
                (out / "runs.json").write_text(json.dumps(_merge_runs(old, done), indent=2) + "\n")
    print(summary_table(out))
    return done


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m maglev_gym.experiments", description=__doc__.split("\n")[0])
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
        "--a-rst", type=parse_a_rst, default=0.10,
        help="prescribed acceleration (m/s^2): a number (0.10) or a range LOW:HIGH (0.05:0.20) sampled per episode",
    )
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
    e = sub.add_parser("evaluate", help="benchmark rows of a trained policy (the trainer's neuro-PI cases)")
    e.add_argument("--policy", required=True, help="directory written by train")
    e.add_argument("--out", default=None, help="CSV path (default POLICY/evaluation.csv)")
    e.add_argument(
        "--conditions", nargs="+", choices=CONDITIONS, default=list(CONDITIONS),
        help="which cases (default all three: training, unseen, irregular)",
    )
    e.add_argument(
        "--a-rst-values", type=float, nargs="+", default=list(EVALUATION_A_RST),
        help="a_rst of the passages (default 0.05 0.10 0.15 0.20, the trainer's)",
    )
    b = sub.add_parser("benchmark", help="train and evaluate PPO and SAC in both action modes, seeds 0 1 2")
    b.add_argument("--out", default="results/rl", help="folder of the evaluation CSVs")
    b.add_argument("--runs", default="runs/rl", help="folder of the trained policies")
    b.add_argument("--algos", nargs="+", choices=SB3_ALGOS, default=list(SB3_ALGOS))
    b.add_argument("--action-modes", nargs="+", choices=ACTION_MODES, default=list(ACTION_MODES))
    b.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    b.add_argument("--ppo-timesteps", type=int, default=200_000)
    b.add_argument("--sac-timesteps", type=int, default=40_000)
    b.add_argument("--a-rst", default="0.05:0.20", help="the training a_rst (number or LOW:HIGH)")
    b.add_argument(
        "--voltage-limit", type=float, default=None,
        help="largest voltage correction per vehicle of the voltage-mode runs (V; default the env's, 5)",
    )
    _add_reward_weight_flags(b, "of the voltage-mode runs ")
    m = sub.add_parser("summarize", help="the Markdown table of a folder of benchmark CSVs")
    m.add_argument("folder")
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
        evaluate(args)
    elif args.command == "benchmark":
        parse_a_rst(args.a_rst)
        benchmark(args)
    else:
        print(summary_table(Path(args.folder)), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
