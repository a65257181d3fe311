#!/usr/bin/env python3
"""Speed of the Maglev-v0 Gymnasium environments, with Gymnasium's CartPole as the yardstick.

    python benchmarks/gym_speed.py [--seconds 3] [--num-envs 64] [--json OUT]

Measures, in one run on this machine:
- CartPole-v1 through ``gymnasium.make`` (steps/s);
- Maglev-v0 through ``gymnasium.make`` (the single environment with Gymnasium's default
  wrappers), zero-cost constant actions and random actions (steps/s);
- the native vector environment (``make_vec(..., vectorization_mode="vector_entry_point")``,
  64 environments, next-step autoreset), env-steps/s;
- Gymnasium's SyncVectorEnv over the single environment, for comparison.
Each environment step of Maglev-v0 is one control period (10 ms = 10 Newmark steps by default).
Targets from the issue: single >= 30,000 steps/s, vector (64) >= 60,000 env-steps/s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import gymnasium as gym
import numpy as np

import maglev_gym  # noqa: F401  (registers Maglev-v0)


def bench_single(env_id: str, seconds: float, action_fn, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    # warm-up
    for _ in range(200):
        _, _, term, trunc, _ = env.step(action_fn(env))
        if term or trunc:
            env.reset()
    steps = 0
    t0 = time.perf_counter()
    deadline = t0 + seconds
    while True:
        for _ in range(1000):
            _, _, term, trunc, _ = env.step(action_fn(env))
            if term or trunc:
                env.reset()
        steps += 1000
        now = time.perf_counter()
        if now >= deadline:
            break
    env.close()
    return steps / (now - t0)


def bench_vector(envs, seconds: float, random_actions: bool) -> float:
    envs.reset(seed=0)
    n = envs.num_envs
    shape = envs.action_space.shape
    rng = np.random.default_rng(0)
    zero = np.zeros(shape, dtype=np.float32)
    pool = [rng.uniform(-1, 1, size=shape).astype(np.float32) for _ in range(16)]
    for _ in range(20):
        envs.step(zero)
    steps = 0
    t0 = time.perf_counter()
    deadline = t0 + seconds
    i = 0
    while True:
        for _ in range(20):
            envs.step(pool[i % 16] if random_actions else zero)
            i += 1
        steps += 20 * n
        now = time.perf_counter()
        if now >= deadline:
            break
    envs.close()
    return steps / (now - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=3.0, help="duration of each measurement")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--json", default=None, help="also write the figures as JSON")
    args = p.parse_args()
    s = args.seconds
    zero2 = np.zeros(2, dtype=np.float32)
    results = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "python": platform.python_version(),
        "gymnasium": gym.__version__,
    }
    results["cartpole_make_steps_per_s"] = bench_single(
        "CartPole-v1", s, lambda e: e.action_space.sample()
    )
    results["maglev_make_steps_per_s_constant_action"] = bench_single(
        "Maglev-v0", s, lambda e: zero2
    )
    results["maglev_make_steps_per_s_random_action"] = bench_single(
        "Maglev-v0", s, lambda e: e.action_space.sample()
    )
    results["maglev_vector_env_steps_per_s_constant_action"] = bench_vector(
        gym.make_vec("Maglev-v0", num_envs=args.num_envs, vectorization_mode="vector_entry_point"),
        s,
        random_actions=False,
    )
    results["maglev_vector_env_steps_per_s_random_action"] = bench_vector(
        gym.make_vec("Maglev-v0", num_envs=args.num_envs, vectorization_mode="vector_entry_point"),
        s,
        random_actions=True,
    )
    results["maglev_sync_vector_env_steps_per_s"] = bench_vector(
        gym.make_vec("Maglev-v0", num_envs=args.num_envs, vectorization_mode="sync"),
        s,
        random_actions=True,
    )
    results["num_envs"] = args.num_envs
    width = max(len(k) for k in results)
    for k, v in results.items():
        print(f"{k:<{width}}  {v:>12,.0f}" if isinstance(v, float) else f"{k:<{width}}  {v}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
