#!/usr/bin/env python3
"""Scaling of the Rust core: passage cost against vehicles and modes, vector-env throughput
against its size, each with a fitted log-log exponent.

    python benchmarks/scaling.py [--quick] [--out-md FILE] [--out-png FILE] [--json FILE]
                                 [--vehicles 1,2,...] [--modes 4,8,...] [--num-envs 1,4,...]
                                 [--min-time 0.3] [--env-seconds 0.6]

Three sweeps, all through the Python package (``maglev_gym``), so they measure what a user of
the package gets:

1. **Vehicles** N = 1..48 (``train.count``): one passage of the ``resonance`` preset (360 km/h,
   16 modes, d = 25 m, dt = 1 ms) by ``maglev_gym.simulate``. The passage lasts
   t_end = (L + N d) / v, so its step count grows with N too: the table gives ms per passage
   and us per Newmark step, and an exponent for each.
2. **Modes** 4..64 (``guideway.modes``), 12 vehicles: ms per passage (3300 steps).
3. **Vector env size** 1..1024: the native vector environment
   (``gym.make_vec("Maglev-v0", num_envs=n, vectorization_mode="vector_entry_point")``, default
   options, random actions from a pool of 16 batches, next-step autoreset), env-steps/s.

Each point is the best of repeated runs: ``--rounds`` passes over each sweep (a burst of load
on a shared machine then hits one pass, not one point), each point timed for at least
``--min-time / --rounds`` s and 2 runs per pass (``--env-seconds / --rounds`` for the vector
env); the best is the least disturbed. Passage costs are CPU time of the process
(``time.process_time``; ``simulate`` runs on the calling thread), which other processes on a
shared machine do not inflate, with the wall time beside it; the vector env is reported in
wall-clock env-steps/s (its rayon threads share the cores) and in env-steps per CPU-second.
The exponent b of y = a x^b is the
least-squares slope of log y on log x over the sweep. The Markdown table goes to stdout (and
``--out-md``), the three-panel log-log figure to ``--out-png`` (matplotlib). ``--quick``
(about 5 s) thins the sweeps and measures each point once, briefly; the default run takes
about 1 minute on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

DEFAULT_VEHICLES = [1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48]
DEFAULT_MODES = [4, 6, 8, 12, 16, 24, 32, 48, 64]
DEFAULT_NUM_ENVS = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024]
QUICK_VEHICLES = [1, 4, 12, 48]
QUICK_MODES = [4, 16, 64]
QUICK_NUM_ENVS = [1, 16, 256, 1024]


def fit_exponent(x: Sequence[float], y: Sequence[float]) -> Dict[str, float]:
    """Least-squares fit of log y = log a + b log x: the exponent b, the prefactor a and the
    largest relative deviation of a point from the fit."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    if len(lx) < 2:
        return dict(exponent=float("nan"), prefactor=float("nan"), max_dev=float("nan"))
    b, log_a = np.polyfit(lx, ly, 1)
    dev = np.exp(ly - (log_a + b * lx)) - 1.0
    return dict(
        exponent=float(b), prefactor=float(math.exp(log_a)), max_dev=float(np.abs(dev).max())
    )


def fit_affine(x: Sequence[float], y: Sequence[float]) -> Dict[str, float]:
    """Least-squares y = c0 + c1 x (for planning: a fixed cost plus a cost per unit)."""
    if len(x) < 2:
        return dict(c0=float("nan"), c1=float("nan"))
    c1, c0 = np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)
    return dict(c0=float(c0), c1=float(c1))


def best_time(fn, min_time: float, min_runs: int = 2, max_runs: int = 200) -> tuple:
    """Best wall time and best CPU time (s, ``time.process_time``: not inflated by other
    processes on a shared machine) of ``fn()`` over runs lasting at least ``min_time`` s in
    total, after one warm-up run; returns (best wall, best CPU, runs, last result)."""
    result = fn()
    wall: List[float] = []
    cpu: List[float] = []
    start = time.perf_counter()
    while len(wall) < max_runs and (len(wall) < min_runs or time.perf_counter() - start < min_time):
        t0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu), len(wall), result


def sweep_passages(
    key: str, values: Sequence[int], min_time: float, rounds: int
) -> List[Dict[str, Any]]:
    """One passage of ``resonance`` with ``key`` = each of ``values``: ``rounds`` passes over
    the sweep (so that a burst of load on a shared machine hits one pass, not one point), each
    point timed for ``min_time / rounds`` s per pass; the best time over all passes."""
    import maglev_gym

    best = {v: math.inf for v in values}
    best_cpu = {v: math.inf for v in values}
    runs = {v: 0 for v in values}
    summaries: Dict[int, Dict[str, Any]] = {}
    for _ in range(rounds):
        for v in values:
            overrides = {key: v}
            t, c, n, summary = best_time(
                lambda: maglev_gym.simulate("resonance", overrides), min_time / rounds
            )
            best[v], best_cpu[v] = min(best[v], t), min(best_cpu[v], c)
            runs[v], summaries[v] = runs[v] + n, summary
    rows = []
    for v in values:
        summary = summaries[v]
        if summary["status"] != "ok":
            print(f"warning: {key} = {v}: status {summary['status']}", file=sys.stderr)
        steps = summary["steps"]
        rows.append(
            dict(
                x=v,
                ms=best_cpu[v] * 1e3,
                wall_ms=best[v] * 1e3,
                us_per_step=best_cpu[v] * 1e6 / steps,
                steps=steps,
                iterations=summary["mean_iterations"],
                runs=runs[v],
                status=summary["status"],
            )
        )
        print(
            f"  {key} = {v}: CPU {best_cpu[v] * 1e3:.3f} ms, wall {best[v] * 1e3:.3f} ms ({steps} steps, {runs[v]} runs)",
            file=sys.stderr,
        )
    return rows


def vector_throughput(num_envs: int, seconds: float) -> Dict[str, Any]:
    """env-steps/s of the native vector env of ``num_envs`` with random actions: the best of
    blocks of steps over ``seconds`` s (after a warm-up)."""
    import gymnasium as gym

    import maglev_gym  # noqa: F401  (registers Maglev-v0)

    t0 = time.perf_counter()
    envs = gym.make_vec("Maglev-v0", num_envs=num_envs, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    build = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    shape = envs.action_space.shape
    pool = [rng.uniform(-1, 1, size=shape).astype(np.float32) for _ in range(16)]
    # Steps per block: about 5k env-steps, at least 4 calls.
    calls = max(4, 5000 // num_envs)
    for i in range(max(2, calls // 4)):
        envs.step(pool[i % 16])
    best = math.inf
    best_cpu = math.inf
    blocks = 0
    start = time.perf_counter()
    i = 0
    while blocks < 2 or time.perf_counter() - start < seconds:
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(calls):
            envs.step(pool[i % 16])
            i += 1
        best = min(best, (time.perf_counter() - t0) / (calls * num_envs))
        best_cpu = min(best_cpu, (time.process_time() - c0) / (calls * num_envs))
        blocks += 1
    envs.close()
    return dict(
        x=num_envs,
        env_steps_per_s=1.0 / best,
        env_steps_per_cpu_s=1.0 / best_cpu,
        us_per_env_step=best * 1e6,
        cpu_us_per_env_step=best_cpu * 1e6,
        build_reset_ms=build * 1e3,
        blocks=blocks,
    )


def sweep_vector(values: Sequence[int], seconds: float, rounds: int) -> List[Dict[str, Any]]:
    """:func:`vector_throughput` for each size, ``rounds`` passes of ``seconds / rounds`` s;
    the best per size."""
    best: Dict[int, Dict[str, Any]] = {}
    for _ in range(rounds):
        for n in values:
            row = vector_throughput(n, seconds / rounds)
            if n not in best:
                best[n] = row
                continue
            b = best[n]
            for k in ("env_steps_per_s", "env_steps_per_cpu_s"):
                b[k] = max(b[k], row[k])
            for k in ("us_per_env_step", "cpu_us_per_env_step", "build_reset_ms"):
                b[k] = min(b[k], row[k])
            b["blocks"] += row["blocks"]
    rows = [best[n] for n in values]
    for r in rows:
        print(
            f"  num_envs = {r['x']}: {r['env_steps_per_s']:,.0f} env-steps/s wall, "
            f"{r['env_steps_per_cpu_s']:,.0f} per CPU-s",
            file=sys.stderr,
        )
    return rows


def sweep_vector_threads(
    values: Sequence[int], seconds: float, rounds: int, threads: int
) -> List[Dict[str, Any]]:
    """:func:`sweep_vector` in a fresh interpreter whose rayon pool has ``threads`` threads
    (``RAYON_NUM_THREADS``: the pool is sized once per process)."""
    import subprocess

    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); import scaling; "
        "rows = scaling.sweep_vector(json.loads(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])); "
        "print(json.dumps(rows))"
    )
    here = os.path.dirname(os.path.abspath(__file__))
    out = subprocess.run(
        [sys.executable, "-c", code, here, json.dumps(list(values)), str(seconds), str(rounds)],
        env=env,
        check=True,
        stdout=subprocess.PIPE,
        text=True,
    )
    rows = json.loads(out.stdout.strip().splitlines()[-1])
    for r in rows:
        r["threads"] = threads
    return rows


def markdown(results: Dict[str, Any]) -> str:
    m = results["meta"]
    out = [
        f"Scaling of the Rust core ({m['date']}, {m['machine']}, load average at start "
        f"{m['load_start']}, at end {m['load_end']}; maglev_gym {m['maglev_gym']}, "
        f"best of repeated runs in {m['rounds']} pass(es); "
        f"`python benchmarks/scaling.py{' --quick' if m['quick'] else ''}`).",
        "",
    ]
    v = results["vehicles"]
    fv, fs = results["fits"]["vehicles_passage"], results["fits"]["vehicles_step"]
    fw = results["fits"]["vehicles_wall"]
    va = results["fits"]["vehicles_step_affine"]
    out += [
        "Passage costs are CPU time of the process (`time.process_time`, best of runs), which the "
        "load of other processes does not inflate; the best wall time is given beside it.",
        "",
        "**Passage cost against the number of vehicles** (`resonance`: 360 km/h, 16 modes, "
        "d = 25 m, dt = 1 ms; t_end = (L + N d) / v grows with N):",
        "",
        "| vehicles | steps | iterations per step | CPU ms per passage | CPU us per Newmark step | wall ms per passage |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    out += [
        f"| {r['x']} | {r['steps']} | {r['iterations']:.2f} | {r['ms']:.3f} | {r['us_per_step']:.3f} | {r['wall_ms']:.3f} |"
        for r in v
    ]
    out += [
        f"| **fitted exponent** | | | **{fv['exponent']:.2f}** | **{fs['exponent']:.2f}** | {fw['exponent']:.2f} |",
        "",
        f"For planning, the cost per Newmark step is about {va['c0']:.2f} us + {va['c1']:.3f} us per vehicle "
        "(least squares), and a passage of N vehicles takes (L + N d) / (v dt) steps.",
        "",
    ]
    md, fm = results["modes"], results["fits"]["modes_passage"]
    fmw = results["fits"]["modes_wall"]
    ma = results["fits"]["modes_affine"]
    out += [
        "**Passage cost against the number of guideway modes** (12 vehicles, 3300 steps):",
        "",
        "| modes | iterations per step | CPU ms per passage | CPU us per Newmark step | wall ms per passage |",
        "|---:|---:|---:|---:|---:|",
    ]
    out += [
        f"| {r['x']} | {r['iterations']:.2f} | {r['ms']:.3f} | {r['us_per_step']:.3f} | {r['wall_ms']:.3f} |"
        for r in md
    ]
    out += [
        f"| **fitted exponent** | | **{fm['exponent']:.2f}** | **{fm['exponent']:.2f}** | {fmw['exponent']:.2f} |",
        "",
        f"For planning: about {ma['c0']:.2f} ms + {ma['c1']:.3f} ms per mode for this passage (least squares).",
        "",
    ]
    ve, fe = results["vector"], results["fits"]["vector_throughput"]
    fc = results["fits"]["vector_cpu"]
    f64 = results["fits"]["vector_throughput_from_64"]
    out += [
        "**Native vector env throughput against its size** (`Maglev-v0` defaults, random actions, "
        f"next-step autoreset, rayon over {m['cores']} cores; wall-clock env-steps/s, and env-steps "
        "per CPU-second of the process):",
        "",
        "| envs | env-steps/s (wall) | us per env-step (wall) | env-steps per CPU-s | build + reset (ms) |",
        "|---:|---:|---:|---:|---:|",
    ]
    out += [
        f"| {r['x']} | {r['env_steps_per_s']:,.0f} | {r['us_per_env_step']:.2f} | {r['env_steps_per_cpu_s']:,.0f} "
        f"| {r['build_reset_ms']:.1f} |"
        for r in ve
    ]
    out += [
        f"| **fitted exponent** | **{fe['exponent']:.2f}** | {-fe['exponent']:.2f} | **{fc['exponent']:.2f}** | |",
        f"| **fitted exponent, sizes >= 64** | **{f64['exponent']:.2f}** | | | |",
        "",
    ]
    by_threads = results.get("vector_threads") or {}
    if by_threads:
        counts = sorted(by_threads, key=int)
        one = {r["x"]: r for r in by_threads[counts[0]]}
        out += [
            "**The same against the number of rayon threads** (`RAYON_NUM_THREADS`, one process "
            "per count; wall-clock env-steps/s, and the speed-up over "
            f"{counts[0]} thread{'s' if int(counts[0]) > 1 else ''}):",
            "",
            "| envs | " + " | ".join(f"{t} thread{'s' if int(t) > 1 else ''}" for t in counts)
            + " | " + " | ".join(f"speed-up, {t}" for t in counts[1:]) + " |",
            "|---:|" + "---:|" * (2 * len(counts) - 1),
        ]
        for r0 in by_threads[counts[0]]:
            n = r0["x"]
            rows_n = [{r["x"]: r for r in by_threads[t]}[n] for t in counts]
            rates = [r["env_steps_per_s"] for r in rows_n]
            out.append(
                f"| {n} | " + " | ".join(f"{x:,.0f}" for x in rates) + " | "
                + " | ".join(f"{x / one[n]['env_steps_per_s']:.2f}x" for x in rates[1:]) + " |"
            )
        out.append("")
    out += [
        "",
        "Exponents are least-squares slopes of log y on log x over each sweep (largest deviation "
        f"of a point from the fitted line: vehicles {fv['max_dev']:.0%}, modes {fm['max_dev']:.0%}, "
        f"vector env {fe['max_dev']:.0%}).",
    ]
    return "\n".join(out) + "\n"


def figure(results: Dict[str, Any], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    panels = [
        (
            "vehicles",
            "ms",
            "vehicles_passage",
            "vehicles N",
            "CPU ms per passage",
            "passage cost vs vehicles",
        ),
        (
            "modes",
            "ms",
            "modes_passage",
            "guideway modes",
            "CPU ms per passage",
            "passage cost vs modes (12 vehicles)",
        ),
        (
            "vector",
            "env_steps_per_s",
            "vector_throughput",
            "vector env size",
            "env-steps/s (wall)",
            f"native vector env throughput ({results['meta']['cores']} cores)",
        ),
    ]
    for ax, (key, col, fit_key, xlabel, ylabel, title) in zip(axes, panels):
        rows = results[key]
        x = np.array([r["x"] for r in rows], float)
        y = np.array([r[col] for r in rows], float)
        f = results["fits"][fit_key]
        ax.loglog(x, y, "o", color="C0", label="measured (best of runs)")
        xs = np.geomspace(x.min(), x.max(), 50)
        if key == "vector":
            for j, (t, trows) in enumerate(sorted((results.get("vector_threads") or {}).items())):
                if int(t) == results["meta"]["cores"]:
                    continue
                ax.loglog(
                    [r["x"] for r in trows],
                    [r["env_steps_per_s"] for r in trows],
                    "s--",
                    color=f"C{4 + j}",
                    ms=4,
                    label=f"{t} thread{'s' if int(t) > 1 else ''} (wall)",
                )
            yc = np.array([r["env_steps_per_cpu_s"] for r in rows])
            fcpu = results["fits"]["vector_cpu"]
            ax.loglog(x, yc, "^", color="C3", ms=4, label="env-steps per CPU-second")
            ax.loglog(
                xs,
                fcpu["prefactor"] * xs ** fcpu["exponent"],
                ":",
                color="C3",
                label=f"per CPU-s fit: exponent {fcpu['exponent']:.2f}",
            )
        ax.loglog(
            xs,
            f["prefactor"] * xs ** f["exponent"],
            "-",
            color="C1",
            label=f"{'wall fit' if key == 'vector' else 'fit'}: exponent {f['exponent']:.2f}",
        )
        if key == "vehicles":
            ys = np.array([r["us_per_step"] for r in rows]) * 1e-3 * rows[0]["steps"]
            fs = results["fits"]["vehicles_step"]
            ax.loglog(
                x,
                ys,
                "s",
                color="C2",
                ms=4,
                label=f"cost per step (scaled: x {rows[0]['steps']} steps)",
            )
            ax.loglog(
                xs,
                fs["prefactor"] * xs ** fs["exponent"] * 1e-3 * rows[0]["steps"],
                "--",
                color="C2",
                label=f"per-step fit: exponent {fs['exponent']:.2f}",
            )
        ax.set_xticks(x)
        ax.set_xticklabels([f"{int(v)}" for v in x], fontsize=8)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    m = results["meta"]
    fig.suptitle(
        f"maglev_gym scaling, {m['date']}, {m['machine']}, load {m['load_start']}", fontsize=10
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def parse_list(text: Optional[str], default: List[int]) -> List[int]:
    if text is None:
        return default
    return [int(t) for t in text.split(",") if t.strip()]


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="thin sweeps, one short pass (about 5 s)")
    p.add_argument("--vehicles", default=None, help="comma-separated vehicle counts")
    p.add_argument("--modes", default=None, help="comma-separated mode counts")
    p.add_argument("--num-envs", default=None, help="comma-separated vector env sizes")
    p.add_argument(
        "--min-time",
        type=float,
        default=None,
        help="seconds of runs per passage point (default 1.2)",
    )
    p.add_argument(
        "--env-seconds", type=float, default=None, help="seconds per vector env point (default 2.4)"
    )
    p.add_argument(
        "--rounds", type=int, default=None, help="passes over each sweep, best kept (default 3)"
    )
    p.add_argument(
        "--threads",
        default=None,
        help="comma-separated rayon thread counts for the vector env sweep (default 1 and the "
        "number of cores; each in its own process)",
    )
    p.add_argument("--out-md", default=None, help="also write the Markdown table here")
    p.add_argument("--out-png", default=None, help="write the three-panel figure here")
    p.add_argument("--json", default=None, help="also write the raw figures as JSON")
    args = p.parse_args(argv)
    vehicles = parse_list(args.vehicles, QUICK_VEHICLES if args.quick else DEFAULT_VEHICLES)
    modes = parse_list(args.modes, QUICK_MODES if args.quick else DEFAULT_MODES)
    num_envs = parse_list(args.num_envs, QUICK_NUM_ENVS if args.quick else DEFAULT_NUM_ENVS)
    min_time = args.min_time if args.min_time is not None else (0.15 if args.quick else 1.2)
    env_seconds = args.env_seconds if args.env_seconds is not None else (0.3 if args.quick else 2.4)
    rounds = max(1, args.rounds if args.rounds is not None else (1 if args.quick else 3))

    import maglev_gym

    t_start = time.perf_counter()
    load = os.getloadavg()
    meta = dict(
        date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        machine=f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        cores=os.cpu_count(),
        load_start=f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
        maglev_gym=maglev_gym.__version__,
        quick=args.quick,
        rounds=rounds,
    )
    print("vehicles sweep", file=sys.stderr)
    v_rows = sweep_passages("train.count", vehicles, min_time, rounds)
    print("modes sweep", file=sys.stderr)
    m_rows = sweep_passages("guideway.modes", modes, min_time, rounds)
    cores = os.cpu_count() or 1
    threads = parse_list(args.threads, sorted({1, cores}))
    vector_threads = {}
    for t in threads:
        print(f"vector env sweep, {t} rayon thread(s)", file=sys.stderr)
        vector_threads[str(t)] = sweep_vector_threads(num_envs, env_seconds, rounds, t)
    # The main table and fits: all cores (or the most threads measured).
    e_rows = vector_threads[str(cores if cores in threads else max(threads))]
    load = os.getloadavg()
    meta["load_end"] = f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    meta["seconds"] = time.perf_counter() - t_start

    def xs(rows):
        return [r["x"] for r in rows]

    results = dict(
        meta=meta,
        vehicles=v_rows,
        modes=m_rows,
        vector=e_rows,
        vector_threads=vector_threads,
        fits=dict(
            vehicles_passage=fit_exponent(xs(v_rows), [r["ms"] for r in v_rows]),
            vehicles_step=fit_exponent(xs(v_rows), [r["us_per_step"] for r in v_rows]),
            modes_passage=fit_exponent(xs(m_rows), [r["ms"] for r in m_rows]),
            vector_throughput=fit_exponent(xs(e_rows), [r["env_steps_per_s"] for r in e_rows]),
            vehicles_step_affine=fit_affine(xs(v_rows), [r["us_per_step"] for r in v_rows]),
            modes_affine=fit_affine(xs(m_rows), [r["ms"] for r in m_rows]),
            vehicles_wall=fit_exponent(xs(v_rows), [r["wall_ms"] for r in v_rows]),
            modes_wall=fit_exponent(xs(m_rows), [r["wall_ms"] for r in m_rows]),
            vector_cpu=fit_exponent(xs(e_rows), [r["env_steps_per_cpu_s"] for r in e_rows]),
            vector_throughput_from_64=fit_exponent(
                [r["x"] for r in e_rows if r["x"] >= 64],
                [r["env_steps_per_s"] for r in e_rows if r["x"] >= 64],
            ),
        ),
    )
    md = markdown(results)
    sys.stdout.write(md)
    print(f"(measured in {meta['seconds']:.0f} s)", file=sys.stderr)
    if args.out_md:
        with open(args.out_md, "w") as fh:
            fh.write(md)
    if args.out_png:
        figure(results, args.out_png)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
