#!/usr/bin/env python3
"""Where an SB3 PPO run on the graded task spends its time: the environment's share.

    python benchmarks/rl_throughput.py [--timesteps 100000] [--num-envs 8] [--json OUT]

Trains PPO with the settings of ``python -m maglev_gym.experiments train --task graded`` on
``MaglevSB3VecEnv(num_envs, **maglev_gym.GRADED)`` and times, with ``time.perf_counter`` and
``time.process_time`` around every ``step_wait`` and ``reset`` of the vector env, the
environment's part of the run (the native core plus the adapter's conversion of its outputs to
SB3's lists of dicts); the rest is SB3 (policy forward passes, rollout buffer, the PPO update).
Prints env steps per second of the whole run and of the environment alone, and the shares.
Run it on an otherwise quiet machine with ``OMP_NUM_THREADS=1`` (as the benchmark script).
"""

from __future__ import annotations

import argparse
import json
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--timesteps", type=int, default=100_000)
    ap.add_argument("--num-envs", type=int, default=8)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    import maglev_gym
    from maglev_gym.experiments.sb3 import GRADED_GAMMA, GRADED_PPO_LOG_STD
    from maglev_gym.sb3 import MaglevSB3VecEnv
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    class Timed(MaglevSB3VecEnv):
        wall = 0.0
        cpu = 0.0

        def step_wait(self):  # type: ignore[override]
            w, c = time.perf_counter(), time.process_time()
            out = super().step_wait()
            Timed.wall += time.perf_counter() - w
            Timed.cpu += time.process_time() - c
            return out

        def reset(self):  # type: ignore[override]
            w, c = time.perf_counter(), time.process_time()
            out = super().reset()
            Timed.wall += time.perf_counter() - w
            Timed.cpu += time.process_time() - c
            return out

    venv = VecMonitor(Timed(args.num_envs, **maglev_gym.GRADED))
    venv.seed(0)
    model = PPO(
        "MlpPolicy", venv, n_steps=256, batch_size=512, n_epochs=10, learning_rate=3e-4,
        gamma=GRADED_GAMMA, policy_kwargs=dict(net_arch=[64, 64], log_std_init=GRADED_PPO_LOG_STD),
        seed=0, device="cpu", verbose=0,
    )
    w0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=args.timesteps)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    steps = model.num_timesteps
    out = dict(
        date=time.strftime("%Y-%m-%d"),
        timesteps=steps,
        num_envs=args.num_envs,
        control_period_s=maglev_gym.GRADED["control_period"],
        wall_s=round(wall, 2),
        cpu_s=round(cpu, 2),
        steps_per_s=round(steps / wall, 1),
        env_wall_s=round(Timed.wall, 2),
        env_cpu_s=round(Timed.cpu, 2),
        env_steps_per_s=round(steps / Timed.wall, 1),
        env_share_wall=round(Timed.wall / wall, 3),
        env_share_cpu=round(Timed.cpu / cpu, 3),
    )
    print(
        f"PPO {steps} env steps ({args.num_envs} envs, {out['control_period_s'] * 1e3:.0f} ms per step): "
        f"{out['steps_per_s']:.0f} steps/s overall; the env alone {out['env_steps_per_s']:.0f} steps/s; "
        f"env share {100 * out['env_share_wall']:.1f} % of wall time, {100 * out['env_share_cpu']:.1f} % of CPU time"
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
