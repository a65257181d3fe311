#!/usr/bin/env python3
"""Throughput of the study runner (``python -m maglev_gym.study``): local against Ray.

    python benchmarks/study_speed.py [--passages 512] [--workers 2] [--chunks 1,4,16,64] [--json OUT]

Measures, in one run on this machine, on a study of the ``resonance`` preset (12 vehicles,
``ems`` law, smooth guideway; speeds 200..600 km/h x Ki, about 3000-7000 Newmark steps each):
- one passage on one core (``_core.simulate_batch(..., parallel=False)``), ms;
- the local runner (rayon over all cores, chunk 128), passages/s;
- a local Ray with ``--workers`` CPUs, the same study in chunks of each size of ``--chunks``
  (each chunk one Ray task, 1 CPU, passages one after the other), passages/s, and the time of
  ``ray.init`` apart;
- the overhead of one Ray task: the wall time per task of no-op tasks over the same workers,
  and as seen by the runner (chunk size 1: workers x wall / tasks - one passage);
- the chunk size that amortises it: overhead < 1 % of a chunk's compute.
Every Ray run is checked to give the local CSV byte for byte.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from maglev_gym import _core
from maglev_gym.study import parse_study, run_study


def study_of(passages: int):
    kis = [0.25 * j for j in range(1, 41)]
    speeds_needed = max(1, -(-passages // len(kis)))
    step = 400.0 / max(speeds_needed - 1, 1)
    speeds = [200.0 + step * j for j in range(speeds_needed)] if speeds_needed > 1 else [360.0]
    s = parse_study({"preset": "resonance", "sweep": {"train.speed_kmh": speeds, "control.ki": kis}})
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--passages", type=int, default=512)
    ap.add_argument("--workers", type=int, default=2, help="CPUs of the local Ray")
    ap.add_argument("--chunks", default="1,4,16,64", help="chunk sizes of the Ray runs")
    ap.add_argument("--json", default=None, help="also write the figures as JSON here")
    args = ap.parse_args()
    study = study_of(args.passages)
    n = study.passages
    tmp = Path(tempfile.mkdtemp(prefix="study-speed-"))
    out: dict = dict(
        machine=f"{platform.machine()} {os.cpu_count()} cpus, {platform.python_version()}",
        passages=n,
        load_average=os.getloadavg()[0],
    )
    print(f"{out['machine']}; load average {out['load_average']:.2f} (a shared machine: compare within one run)")

    # One passage on one core.
    batch = [study.overrides_of(i) for i in range(0, n, max(1, n // 32))]
    t = time.perf_counter()
    _core.simulate_batch(study.preset, batch, False)
    one = (time.perf_counter() - t) / len(batch)
    out["passage_ms_one_core"] = round(1e3 * one, 3)
    print(f"one passage on one core: {1e3 * one:.2f} ms (mean of {len(batch)} across the study)")

    # Local runner.
    local = tmp / "local.csv"
    r = run_study(study, local, chunk_size=128, progress=False)
    out["local_passages_per_s"] = round(n / r.seconds, 1)
    print(f"local runner (rayon, {os.cpu_count()} cores, chunk 128): {n} passages in {r.seconds:.2f} s = {n / r.seconds:.1f} passages/s")
    reference = local.read_bytes()

    import ray

    t = time.perf_counter()
    ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
    init = time.perf_counter() - t
    out["ray_init_s"] = round(init, 2)
    print(f"ray.init(num_cpus={args.workers}): {init:.2f} s")
    try:
        @ray.remote(num_cpus=1)
        def noop(x):
            return x

        ray.get([noop.remote(i) for i in range(4 * args.workers)])  # start the workers
        # ... and let each import maglev_gym once (a tiny study of one passage per task).
        warm = parse_study({"preset": "resonance", "overrides": {"train.count": 1}, "sweep": {"train.speed_kmh": [600.0] * (2 * args.workers)}})
        run_study(warm, tmp / "warm.csv", use_ray=True, chunk_size=1, progress=False)
        tasks = 2000
        t = time.perf_counter()
        ray.get([noop.remote(i) for i in range(tasks)])
        per_task = (time.perf_counter() - t) / tasks
        out["ray_noop_task_ms"] = round(1e3 * per_task, 3)
        print(f"Ray no-op task: {1e3 * per_task:.3f} ms wall per task ({tasks} tasks on {args.workers} workers)")
        runs = {}
        for c in [int(x) for x in args.chunks.split(",")]:
            path = tmp / f"ray{c}.csv"
            r = run_study(study, path, use_ray=True, chunk_size=c, progress=False)
            assert path.read_bytes() == reference, f"chunk {c}: the Ray rows differ from the local rows"
            rate = n / r.seconds
            runs[c] = dict(seconds=round(r.seconds, 3), passages_per_s=round(rate, 1), tasks=r.chunks)
            print(f"Ray, {args.workers} workers, chunk {c:4d}: {r.chunks:4d} tasks in {r.seconds:.2f} s = {rate:.1f} passages/s (rows = local rows)")
        out["ray"] = runs
        lo, hi = min(runs), max(runs)
        if runs[lo]["tasks"] > runs[hi]["tasks"]:
            # The same passages in more tasks: what the extra tasks cost, per task, per worker.
            extra = runs[lo]["seconds"] - runs[hi]["seconds"]
            overhead = max(0.0, args.workers * extra / (runs[lo]["tasks"] - runs[hi]["tasks"]))
            print(
                f"per-task overhead seen by the runner (chunk {lo} against chunk {hi}): "
                f"{1e3 * overhead:.2f} ms of a worker per task"
            )
        else:
            overhead = args.workers * per_task
        out["ray_task_overhead_ms"] = round(1e3 * overhead, 3)
        amortise = max(1, int(-(-100 * max(overhead, 0.0) // one)))
        out["chunk_for_1_percent"] = amortise
        print(f"chunk size for overhead < 1 % of compute: >= {amortise} passages (one passage {1e3 * one:.2f} ms)")
    finally:
        ray.shutdown()
    # The local runner once more, after Ray: on a shared machine the load drifts.
    r = run_study(study, tmp / "local2.csv", chunk_size=128, progress=False)
    assert (tmp / "local2.csv").read_bytes() == reference
    out["local_passages_per_s_after"] = round(n / r.seconds, 1)
    print(f"local runner again, after Ray: {n / r.seconds:.1f} passages/s")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
