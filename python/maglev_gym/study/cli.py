"""The command line ``python -m maglev_gym.study STUDY.toml --out FILE.csv``: exit 2 with the
error on bad input, 130 when interrupted (rerun to resume)."""

from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence

from .._core import ConfigError
from .run import DEFAULT_CHUNK_SIZE, run_study
from .spec import _error, load_study


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m maglev_gym.study",
        description=" ".join((sys.modules[__package__].__doc__ or "").split("\n\n")[0].split()),
        epilog="The study file's format: python -c 'import maglev_gym.study; help(maglev_gym.study)'.",
    )
    p.add_argument("study", help="study file (TOML)")
    p.add_argument("--out", required=True, help="output CSV (its progress is kept in OUT.progress)")
    p.add_argument("--ray", action="store_true", help="run the chunks as Ray tasks (a local Ray unless --ray-address)")
    p.add_argument("--ray-address", default=None, help="address of a running Ray cluster (implies --ray)")
    p.add_argument("--ray-cpus", type=int, default=None, help="CPUs of the local Ray (default: all)")
    p.add_argument("--chunk-size", type=int, default=None, help=f"passages per chunk (default {DEFAULT_CHUNK_SIZE})")
    p.add_argument("--restart", action="store_true", help="discard the output and the progress of an earlier run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    try:
        if args.chunk_size is not None and args.chunk_size < 1:
            raise _error("--chunk-size", args.chunk_size, "an integer >= 1")
        study = load_study(args.study)
        result = run_study(
            study,
            args.out,
            use_ray=args.ray,
            ray_address=args.ray_address,
            ray_cpus=args.ray_cpus,
            chunk_size=args.chunk_size,
            restart=args.restart,
            progress=not args.no_progress,
        )
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted: rerun the same command to resume ({args.out}.progress)", file=sys.stderr)
        return 130
    rate = result.passages_per_second
    print(
        f"study: {result.passages} passages in {result.chunks} chunks of {result.chunk_size} "
        f"({result.skipped_chunks} done before, {result.computed_chunks} run now, {result.mode}) "
        f"in {result.seconds:.2f} s ({rate:.1f} passages/s) -> {result.out}",
        file=sys.stderr,
    )
    return 0
