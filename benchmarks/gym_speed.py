#!/usr/bin/env python3
"""Speed of the Maglev-v0 Gymnasium environments and the Rust core, each beside its yardstick
measured in the same run, in one table with issue 9's targets.

    python benchmarks/gym_speed.py [--seconds 3] [--num-envs 64] [--json OUT]
                                   [--quick] [--no-numpy] [--no-reset] [--criterion DIR]

Measures, in one run on this machine:
- CartPole-v1 through ``gymnasium.make`` with random actions (steps/s): the yardstick of the
  environment rows;
- Maglev-v0 through ``gymnasium.make`` (the single environment with Gymnasium's default
  wrappers), a constant action and random actions (each random action changes the gains);
- the native vector environment (``make_vec(..., vectorization_mode="vector_entry_point")``,
  ``--num-envs`` environments, next-step autoreset), constant and random actions, env-steps/s;
- Gymnasium's SyncVectorEnv over the single environment, for comparison;
- one Section 5.2 passage through ``maglev_gym.simulate`` beside the NumPy implementation of
  the same scheme (``benchmarks/numpy_reference.py``: interleaved rounds of one NumPy passage
  and a Rust batch as long, best round, agreement checked; ``--no-numpy`` times Rust alone);
- ``env.reset`` with ``irregularity="psd"`` (a new profile per episode: distinct seeds) beside
  the reset on the smooth guideway (``--no-reset`` skips both);
- the criterion figures of the last ``cargo bench -p maglev-benchmarks`` run, when its
  ``criterion/`` folder is found (``--criterion DIR``; default ``$CARGO_TARGET_DIR/criterion`` or
  ``target/criterion``), with the date of that run: they are not measured by this script.
Each environment step of Maglev-v0 is one control period (10 ms = 10 Newmark steps by default).
Every figure is taken in wall-clock time and in CPU time of the process (``time.process_time``);
the ratios are given for both: on a shared machine the load of other processes inflates wall
time but hardly CPU time (the vector env's rayon threads count in CPU time, so its CPU rate is
per core-second). The ``--json`` keys of earlier versions keep their (wall-clock) meaning; the
CPU figures have the same keys with ``_cpu``.

Targets (issue 9): Maglev-v0 random >= 60k steps/s and >= 0.4x CartPole-v1; the native vector
env of 64, random actions, >= 200k env-steps/s on 2 cores and >= 1.3x CartPole-v1; a passage
<= 2.0 ms on one core (criterion) and >= 400x the NumPy speed; a psd reset < 1 ms. The
2040-run database (<= 3 s) is timed by ``bash benchmarks/trainer_speed.sh``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import gymnasium as gym
import numpy as np

import maglev_gym  # noqa: F401  (registers Maglev-v0)

HERE = Path(__file__).resolve().parent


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
    t0, c0 = time.perf_counter(), time.process_time()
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
    cpu = time.process_time() - c0
    env.close()
    return steps / (now - t0), steps / cpu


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
    t0, c0 = time.perf_counter(), time.process_time()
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
    cpu = time.process_time() - c0
    envs.close()
    return steps / (now - t0), steps / cpu


def bench_reset(seconds: float, irregularity: str) -> Dict[str, float]:
    """ms per ``env.reset(seed=i)`` with a new seed each time (a new profile for ``psd``):
    best and mean over at least 5 resets and ``seconds`` s."""
    env = gym.make("Maglev-v0", irregularity=irregularity)
    env.reset(seed=10_000)  # warm-up
    times: List[float] = []
    start = time.perf_counter()
    c0 = time.process_time()
    seed = 0
    while len(times) < 5 or time.perf_counter() - start < seconds:
        t0 = time.perf_counter()
        env.reset(seed=seed)
        times.append(time.perf_counter() - t0)
        seed += 1
    cpu = time.process_time() - c0
    env.close()
    return dict(
        best_ms=min(times) * 1e3,
        mean_ms=float(np.mean(times)) * 1e3,
        cpu_mean_ms=cpu / len(times) * 1e3,
        resets=len(times),
    )


def bench_passage(numpy_repeat: int) -> Dict[str, Any]:
    """The Section 5.2 passage by ``maglev_gym.simulate`` beside the NumPy implementation of the
    same scheme (``numpy_reference.py``): ``numpy_repeat`` rounds of one NumPy passage and a
    Rust batch as long, best round of each; agreement checked."""
    sys.path.insert(0, str(HERE))
    import numpy_reference as ref

    config = maglev_gym.params("resonance", {})
    t = ref.time_both("resonance", {}, config, numpy_repeat, 10)
    cmp = ref.compare(t["numpy_summary"], t["rust_summary"], 1e-6)
    return dict(
        rust_ms=min(t["rust_times"]) * 1e3,
        numpy_ms=min(t["numpy_times"]) * 1e3,
        rust_cpu_ms=min(t["rust_cpu"]) * 1e3,
        numpy_cpu_ms=min(t["numpy_cpu"]) * 1e3,
        rust_runs=sum(t["rust_batches"]),
        numpy_runs=len(t["numpy_times"]),
        agree=cmp["agree"],
        worst_rel_diff=cmp["worst_rel_diff"],
    )


def rust_passage_only(seconds: float) -> tuple:
    """Best wall and best CPU ms of one ``resonance`` passage through ``maglev_gym.simulate``."""
    maglev_gym.simulate("resonance")
    best, best_cpu = float("inf"), float("inf")
    start = time.perf_counter()
    runs = 0
    while runs < 10 or time.perf_counter() - start < seconds:
        t0, c0 = time.perf_counter(), time.process_time()
        maglev_gym.simulate("resonance")
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
        runs += 1
    return best * 1e3, best_cpu * 1e3


def read_criterion(folder: Optional[str]) -> List[Dict[str, Any]]:
    """The criterion estimates of the passage benchmarks under ``folder`` (if any)."""
    candidates = [folder] if folder else []
    if not folder:
        if os.environ.get("CARGO_TARGET_DIR"):
            candidates.append(os.path.join(os.environ["CARGO_TARGET_DIR"], "criterion"))
        candidates.append(str(HERE.parent / "target" / "criterion"))
    rows = []
    for c in candidates:
        base = Path(c)
        if not base.is_dir():
            continue
        for est in sorted(base.glob("*/new/estimates.json")):
            data = json.loads(est.read_text())
            rows.append(
                dict(
                    name=est.parent.parent.name,
                    median_ms=data["median"]["point_estimate"] / 1e6,
                    date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(est.stat().st_mtime)),
                    path=str(est),
                )
            )
        if rows:
            break
    return rows


def fmt_rate(x: float) -> str:
    return f"{x / 1e3:,.1f}k"


def table(results: Dict[str, Any], num_envs: int) -> str:
    """One Markdown table: every figure beside its yardstick of the same run, the ratio in wall
    time and in CPU time of the process (``time.process_time``), and issue 9's targets. "met"
    is judged on wall-clock figures, as the targets are stated (for an idle machine)."""
    cp, cp_cpu = results["cartpole_make_steps_per_s"], results["cartpole_make_steps_per_s_cpu"]
    rows = []

    def env_row(name, key, target_abs=None, target_ratio=None, unit="steps/s"):
        x, x_cpu = results[key], results[key + "_cpu"]
        ratio = x / cp
        met = []
        if target_abs is not None:
            met.append(x >= target_abs)
        if target_ratio is not None:
            met.append(ratio >= target_ratio)
        rows.append(
            [
                name,
                f"{fmt_rate(x)} {unit} ({fmt_rate(x_cpu)} per CPU-s)",
                f"CartPole-v1 {fmt_rate(cp)} steps/s ({fmt_rate(cp_cpu)} per CPU-s)",
                f"{ratio:.2f}x",
                f"{x_cpu / cp_cpu:.2f}x",
                f">= {target_ratio}x" if target_ratio is not None else "-",
                f">= {fmt_rate(target_abs)}" if target_abs is not None else "-",
                ("yes" if all(met) else "no") if met else "-",
            ]
        )

    rows.append(
        [
            "CartPole-v1, gymnasium.make, random actions",
            f"{fmt_rate(cp)} steps/s ({fmt_rate(cp_cpu)} per CPU-s)",
            "(yardstick)",
            "1x",
            "1x",
            "-",
            "-",
            "-",
        ]
    )
    env_row("Maglev-v0, gymnasium.make, constant action", "maglev_make_steps_per_s_constant_action")
    env_row(
        "Maglev-v0, gymnasium.make, random actions",
        "maglev_make_steps_per_s_random_action",
        60e3,
        0.4,
    )
    is64 = num_envs == 64
    env_row(
        f"native vector env ({num_envs}), constant action",
        "maglev_vector_env_steps_per_s_constant_action",
        unit="env-steps/s",
    )
    env_row(
        f"native vector env ({num_envs}), random actions",
        "maglev_vector_env_steps_per_s_random_action",
        200e3 if is64 else None,
        1.3 if is64 else None,
        unit="env-steps/s",
    )
    env_row(
        f"SyncVectorEnv ({num_envs}), random actions",
        "maglev_sync_vector_env_steps_per_s",
        unit="env-steps/s",
    )
    if "passage_numpy_ms" in results:
        rs, rs_c = results["passage_rust_ms"], results["passage_rust_cpu_ms"]
        npm, np_c = results["passage_numpy_ms"], results["passage_numpy_cpu_ms"]
        agree = "agree" if results["passage_agree"] else "DISAGREE"
        rows.append(
            [
                "Section 5.2 passage, maglev_gym.simulate (best round)",
                f"{rs:.2f} ms (CPU {rs_c:.2f} ms)",
                f"NumPy, same scheme, {npm:.0f} ms (CPU {np_c:.0f} ms; {agree}, {results['passage_worst_rel_diff']:.0e})",
                f"{npm / rs:.0f}x",
                f"{np_c / rs_c:.0f}x",
                ">= 400x",
                "<= 2.0 ms (criterion)",
                "yes" if (npm / rs >= 400 and rs <= 2.0) else "no",
            ]
        )
    elif "passage_rust_ms" in results:
        rs = results["passage_rust_ms"]
        rows.append(
            [
                "Section 5.2 passage, maglev_gym.simulate (best)",
                f"{rs:.2f} ms (CPU {results['passage_rust_cpu_ms']:.2f} ms)",
                "-",
                "-",
                "-",
                "-",
                "<= 2.0 ms (criterion)",
                "yes" if rs <= 2.0 else "no",
            ]
        )
    if "reset_psd_best_ms" in results:
        psd, smooth = results["reset_psd_mean_ms"], results["reset_smooth_mean_ms"]
        rows.append(
            [
                'env.reset, irregularity="psd", new seed each (mean; best)',
                f"{psd:.3f} ms (CPU {results['reset_psd_cpu_mean_ms']:.3f}; best {results['reset_psd_best_ms']:.3f})",
                f"smooth reset {smooth:.3f} ms (CPU {results['reset_smooth_cpu_mean_ms']:.3f})",
                f"{psd / smooth:.0f}x",
                f"{results['reset_psd_cpu_mean_ms'] / results['reset_smooth_cpu_mean_ms']:.0f}x",
                "-",
                "< 1 ms",
                "yes" if psd < 1.0 else "no",
            ]
        )
    for c in results.get("criterion", []):
        target = "<= 2.0 ms" if c["name"] == "section_5_2_passage_ems" else "-"
        met = ("yes" if c["median_ms"] <= 2.0 else "no") if target != "-" else "-"
        rows.append(
            [
                f"criterion {c['name']} (median, its run of {c['date']})",
                f"{c['median_ms']:.3f} ms",
                "-",
                "-",
                "-",
                "-",
                target,
                met,
            ]
        )
    head = [
        "figure",
        "measured",
        "yardstick (same run)",
        "ratio",
        "ratio (CPU time)",
        "target ratio",
        "target",
        "met",
    ]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=3.0, help="duration of each measurement")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--json", default=None, help="also write the figures as JSON")
    p.add_argument("--quick", action="store_true", help="1 s per measurement, one NumPy passage")
    p.add_argument(
        "--no-numpy", action="store_true", help="skip the NumPy yardstick of the passage"
    )
    p.add_argument("--no-reset", action="store_true", help="skip the reset timings")
    p.add_argument(
        "--criterion", default=None, help="criterion folder of a cargo bench run to include"
    )
    args = p.parse_args()
    s = 1.0 if args.quick and args.seconds == 3.0 else args.seconds
    zero_action = np.zeros(gym.make("Maglev-v0").action_space.shape, dtype=np.float32)
    load = os.getloadavg()
    results: Dict[str, Any] = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "python": platform.python_version(),
        "gymnasium": gym.__version__,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "load_average_start": [round(x, 2) for x in load],
    }

    def put(key: str, rates: tuple) -> None:
        results[key], results[key + "_cpu"] = rates

    # Random actions come from a pool drawn beforehand with action_space.sample() (cycled), for
    # CartPole and Maglev-v0 alike: gymnasium's Box.sample() alone costs about 18 us per call
    # on this machine (Discrete.sample() 1.5 us), more than a Maglev-v0 step, so sampling in the
    # loop would time the sampler, not the environment. Every action still differs from the
    # last, so every Maglev-v0 step changes the gains.
    def pooled(env_id: str):
        space = gym.make(env_id).action_space
        space.seed(0)
        pool = [space.sample() for _ in range(1021)]
        counter = iter(range(1 << 62))
        return lambda e: pool[next(counter) % len(pool)]

    put(
        "cartpole_make_steps_per_s",
        bench_single("CartPole-v1", s, pooled("CartPole-v1")),
    )
    put("maglev_make_steps_per_s_constant_action", bench_single("Maglev-v0", s, lambda e: zero_action))
    put(
        "maglev_make_steps_per_s_random_action",
        bench_single("Maglev-v0", s, pooled("Maglev-v0")),
    )

    def vec(mode: str):
        return gym.make_vec("Maglev-v0", num_envs=args.num_envs, vectorization_mode=mode)

    put(
        "maglev_vector_env_steps_per_s_constant_action",
        bench_vector(vec("vector_entry_point"), s, False),
    )
    put(
        "maglev_vector_env_steps_per_s_random_action",
        bench_vector(vec("vector_entry_point"), s, True),
    )
    put("maglev_sync_vector_env_steps_per_s", bench_vector(vec("sync"), s, True))
    results["num_envs"] = args.num_envs
    if args.no_numpy:
        results["passage_rust_ms"], results["passage_rust_cpu_ms"] = rust_passage_only(s)
    else:
        passage = bench_passage(1 if args.quick else 3)
        results.update({f"passage_{k}": v for k, v in passage.items()})
    if not args.no_reset:
        for kind in ("psd", "smooth"):
            r = bench_reset(min(s, 2.0), "psd" if kind == "psd" else "none")
            results.update({f"reset_{kind}_{k}": v for k, v in r.items()})
    results["criterion"] = read_criterion(args.criterion)
    load = os.getloadavg()
    results["load_average_end"] = [round(x, 2) for x in load]
    print(
        f"# Speed, {results['date']}, {results['machine']}, Python {results['python']}, gymnasium "
        f"{results['gymnasium']}, load average {results['load_average_start']} -> {results['load_average_end']}"
    )
    print(table(results, args.num_envs))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
