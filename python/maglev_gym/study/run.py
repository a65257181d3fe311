"""Running a study: each chunk one call of the core's batch (``_core.simulate_batch``, rayon
over the cores) locally, or one Ray task (1 CPU, retried when its worker dies); the rows are
recorded by the sink as the chunks finish."""

from __future__ import annotations

import itertools
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional

from .. import _core
from .sink import _Progress, _Sink
from .spec import RESULT_COLUMNS, Study, _cell, _error

DEFAULT_CHUNK_SIZE = 128
#: ``CHUNK:MARKER``: the Ray task of chunk CHUNK kills its worker process the first time it
#: runs (when the file MARKER does not exist yet; it is created first). Ray retries the task.
#: For the tests of the retry path; honoured by Ray tasks only.
FAIL_ONCE_ENV = "MAGLEV_STUDY_FAIL_ONCE"


def chunk_rows(
    study: Mapping[str, Any] | Study,
    chunk: int,
    chunk_size: int,
    parallel: bool = True,
) -> List[List[str]]:
    """The CSV rows of chunk ``chunk`` (passages ``chunk * chunk_size`` on) of ``study``: one
    call of the core for the whole chunk. Every runner, local or Ray, goes through here."""
    s = study if isinstance(study, Study) else Study.from_dict(study)
    lo = chunk * chunk_size
    hi = min(lo + chunk_size, s.passages)
    fixed = [_cell(v) for _, v in s.overrides]
    points = [s.point(i) for i in range(lo, hi)]
    keys = [k for k, _ in s.sweep]
    batch = [{**dict(s.overrides), **dict(zip(keys, p))} for p in points]
    results = _core.simulate_batch(s.preset, batch, parallel)
    rows = []
    for i, p, r in zip(range(lo, hi), points, results):
        rows.append([str(i), *fixed, *(_cell(v) for v in p), *(_cell(r[c]) for c in RESULT_COLUMNS)])
    return rows


def _ray_chunk(study: Mapping[str, Any], chunk: int, chunk_size: int, fail_once: Optional[str]) -> List[List[str]]:
    """The body of a Ray task: :func:`chunk_rows` of one chunk, one passage after the other (a
    task holds 1 CPU). With ``fail_once`` = ``CHUNK:MARKER`` the first attempt of that chunk
    kills its worker process (see :data:`FAIL_ONCE_ENV`)."""
    if fail_once:
        target, _, marker = fail_once.partition(":")
        if int(target) == chunk:
            try:
                with open(marker, "x") as fh:
                    fh.write(f"chunk {chunk} killed its worker (pid {os.getpid()})\n")
            except FileExistsError:
                pass
            else:
                os._exit(1)
    return chunk_rows(study, chunk, chunk_size, parallel=False)


def _init_ray(address: Optional[str], num_cpus: Optional[int]) -> Any:
    try:
        import ray
    except ImportError:
        raise SystemExit(
            'error: --ray needs Ray: pip install "./python[ray]" (or pip install "ray[default]")'
        ) from None
    if not ray.is_initialized():
        kwargs: Dict[str, Any] = {"include_dashboard": False, "log_to_driver": True}
        if address:
            kwargs["address"] = address
        elif num_cpus:
            kwargs["num_cpus"] = num_cpus
        ray.init(**kwargs)
    return ray


@dataclass
class StudyResult:
    """What :func:`run_study` did."""

    out: Path
    passages: int
    chunks: int
    chunk_size: int
    computed_chunks: int
    skipped_chunks: int
    seconds: float
    mode: str

    @property
    def passages_per_second(self) -> float:
        done = min(self.computed_chunks * self.chunk_size, self.passages)
        return done / self.seconds if self.seconds > 0 else float("nan")


def run_study(
    study: Study,
    out: "os.PathLike[str] | str",
    *,
    use_ray: bool = False,
    ray_address: Optional[str] = None,
    ray_cpus: Optional[int] = None,
    chunk_size: Optional[int] = None,
    restart: bool = False,
    progress: bool = True,
    max_retries: int = 3,
    on_chunk: Optional[Callable[[int], None]] = None,
) -> StudyResult:
    """Run ``study`` into the CSV ``out`` (resuming from ``out.progress`` when it is there).
    With ``use_ray`` (or ``ray_address``) each chunk is a Ray task on the cluster that
    ``ray.init`` finds (an existing ``ray.init`` of the caller is used as it is); else the
    chunks run here, one after the other, each in parallel over the cores. ``on_chunk`` is
    called with each chunk index as it is recorded."""
    out = Path(out)
    size = chunk_size or study.chunk_size or DEFAULT_CHUNK_SIZE
    if size < 1:
        raise _error("--chunk-size", size, "an integer >= 1")
    t0 = time.perf_counter()
    sink = _Sink(study, out, size, restart, chunk_size or study.chunk_size)
    size = sink.chunk_size
    todo = [k for k in range(sink.chunks) if k not in sink.done()]
    skipped = sink.chunks - len(todo)
    done_rows = sum(min(size, study.passages - k * size) for k in sink.done())
    mode = "ray" if (use_ray or ray_address) else "local"
    bar = _Progress(study.passages, done_rows, progress, f"study {study.hash()}")

    def record(k: int, rows: List[List[str]]) -> None:
        sink.add(k, rows)
        bar.update(len(rows))
        if on_chunk is not None:
            on_chunk(k)

    try:
        if not todo:
            pass
        elif mode == "local":
            for k in todo:
                record(k, chunk_rows(study, k, size, parallel=True))
        else:
            ray = _init_ray(ray_address, ray_cpus)
            task = ray.remote(num_cpus=1, max_retries=max_retries)(_ray_chunk)
            spec = ray.put(study.to_dict())
            fail_once = os.environ.get(FAIL_ONCE_ENV) or None
            window = max(2, 2 * int(ray.cluster_resources().get("CPU", 1)))
            queue = iter(todo)
            in_flight: Dict[Any, int] = {}
            try:
                for k in itertools.islice(queue, window):
                    in_flight[task.remote(spec, k, size, fail_once)] = k
                while in_flight:
                    ready, _ = ray.wait(list(in_flight), num_returns=1)
                    for ref in ready:
                        k = in_flight.pop(ref)
                        record(k, ray.get(ref))
                        for nxt in itertools.islice(queue, 1):
                            in_flight[task.remote(spec, nxt, size, fail_once)] = nxt
            finally:
                for ref in in_flight:
                    ray.cancel(ref, force=True)
    finally:
        bar.close()
        sink.close()
    return StudyResult(out, study.passages, sink.chunks, size, len(todo), skipped, time.perf_counter() - t0, mode)
