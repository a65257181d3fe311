"""RLlib PPO on Ray (the ``ray`` extra): the configuration for Maglev-v0 with the native vector
env on every env runner, the training loop with its checkpoints, and the RLModule of a
checkpoint as a policy."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Dict

import numpy as np

from .options import _a_rst_json, _env_kwargs, method_name, task_a_rst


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
        method=method_name(args.algo, args.action_mode, getattr(args, "guard", False)),
        timesteps=steps,
        budget=dict(iterations=args.iterations, timesteps=None if args.iterations else args.timesteps),
        iterations=iterations,
        seed=args.seed,
        num_env_runners=runners,
        num_envs=num_envs,
        vectorize_mode="vector_entry_point",
        env_runner_envs=list(env_classes),
        train_batch_size=batch,
        a_rst=_a_rst_json(task_a_rst(args)),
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
