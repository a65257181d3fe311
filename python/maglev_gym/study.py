"""Parameter studies: the cartesian product of swept configuration keys, one constant-gain
passage per point, run locally (rayon in the Rust core) or as Ray tasks, streamed to one CSV.

    python -m maglev_gym.study STUDY.toml --out FILE.csv [--ray] [--ray-address ADDRESS]
        [--chunk-size N] [--ray-cpus N] [--restart] [--no-progress]

The study file (TOML)::

    preset = "resonance"                  # one of maglev_gym.PRESETS (default resonance)
    chunk_size = 128                      # optional: passages per chunk (also --chunk-size)

    [overrides]                           # applied to every passage, in order
    "irregularity.kind" = "psd"

    [sweep]                               # the study: the cartesian product, first key outermost
    "irregularity.seed" = [1, 2, 3]
    "train.speed_kmh" = { start = 100, stop = 600, step = 50 }   # inclusive, as `trainer database`
    "control.ki" = [0.5, 2.28, 10.0]

Keys are those of the configuration file (``trainer simulate --config``), quoted
(``"train.speed_kmh"``) or as nested tables. The CSV has one row per passage in study order:
``passage`` (its index), the override keys, the swept keys, then :data:`RESULT_COLUMNS` (the
gains in force and the summary of ``maglev_gym.simulate``; a passage that loses levitation is a
row with its status and failure). Floats are written with ``repr``, which round-trips, so the
same study gives the same file byte for byte however it is chunked and wherever it runs.

The study is cut into chunks of ``chunk_size`` passages. Locally each chunk is one call of
``maglev_gym._core.simulate_batch`` (the GIL released, rayon over the cores); on Ray each chunk
is one Ray task (1 CPU, one passage after the other), retried by Ray when its worker dies. Done
chunks are recorded in ``FILE.csv.progress`` (JSON lines, keyed by chunk index, with the hash
of the study): a rerun of the same command skips them, so a study can be stopped (Ctrl-C) and
resumed. Chunks that finish out of order are kept in the progress file until the rows before
them are written, so the CSV is always in study order.

Bad input (unknown preset or key, bad value, empty sweep, malformed TOML) raises
:class:`maglev_gym.ConfigError` naming the key and the value; the command exits with 2.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import itertools
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

from . import _core
from ._core import PRESETS, ConfigError

__all__ = [
    "RESULT_COLUMNS",
    "Study",
    "StudyResult",
    "load_study",
    "main",
    "parse_study",
    "run_study",
]

#: The result columns of every row, after the parameters: the fields of
#: ``maglev_env::study::StudyRow`` (the gains in force, the summary, the failure if any).
RESULT_COLUMNS: Tuple[str, ...] = (
    "kp",
    "ki",
    "status",
    "a_v_max",
    "a_g_max",
    "u_mid_max",
    "gap_min",
    "gap_max",
    "t_end",
    "steps",
    "mean_iterations",
    "a_v_max_first",
    "a_v_max_last",
    "v_max_used",
    "saturated_fraction",
    "failure_time",
    "failure_vehicle",
    "failure_reason",
)

DEFAULT_CHUNK_SIZE = 128
#: ``CHUNK:MARKER``: the Ray task of chunk CHUNK kills its worker process the first time it
#: runs (when the file MARKER does not exist yet; it is created first). Ray retries the task.
#: For the tests of the retry path; honoured by Ray tasks only.
FAIL_ONCE_ENV = "MAGLEV_STUDY_FAIL_ONCE"
_FORMAT = 1

Scalar = Any  # bool | int | float | str


def _error(field: str, value: Any, allowed: str, where: str = "") -> ConfigError:
    """A ConfigError with ``field``, ``value`` and ``allowed`` set, as the core raises them."""
    shown = value if isinstance(value, str) else repr(value)
    prefix = f"{where}: " if where else ""
    err = ConfigError(f"{prefix}invalid study: {field} = {shown}: {allowed}")
    err.field, err.value, err.allowed = field, shown, allowed
    return err


def _cell(value: Any) -> str:
    """The CSV text of a value: floats by ``repr`` (shortest round trip), None empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _round9(x: float) -> float:
    """``(x * 1e9).round() / 1e9`` with Rust's rounding (half away from zero), as
    ``trainer database`` parses its ranges, so that 0.25 * j prints as written."""
    y = x * 1e9
    r = math.floor(abs(y))
    if abs(y) - r >= 0.5:
        r += 1
    return math.copysign(r, y) / 1e9


def _range(key: str, spec: Mapping[str, Any]) -> List[float]:
    """The values of ``{start, stop, step}`` (inclusive), exactly as ``trainer database``."""
    if set(spec) != {"start", "stop", "step"}:
        raise _error(f"sweep.{key}", dict(spec), "a list of values or a table {start, stop, step}")
    nums = {}
    for name in ("start", "stop", "step"):
        v = spec[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise _error(f"sweep.{key}.{name}", v, "a finite number")
        nums[name] = float(v)
    a, b, h = nums["start"], nums["stop"], nums["step"]
    if h <= 0:
        raise _error(f"sweep.{key}.step", spec["step"], "a number > 0")
    if b < a:
        raise _error(f"sweep.{key}.stop", spec["stop"], f"a number >= start ({spec['start']!r})")
    n = math.floor((b - a) / h + 1e-9)
    if n > 10_000_000:
        raise _error(f"sweep.{key}", dict(spec), "at most 10^7 values")
    return [_round9(a + j * h) for j in range(n + 1)]


def _flatten(table: Mapping[str, Any], what: str) -> List[Tuple[str, Any]]:
    """``{"a.b": v}`` and ``{"a": {"b": v}}`` as ``[("a.b", v)]``, in file order."""
    out: List[Tuple[str, Any]] = []
    for key, value in table.items():
        if "." not in key and isinstance(value, Mapping):
            if not value:
                raise _error(f"{what}.{key}", {}, 'keys of a section, e.g. "train.speed_kmh"')
            for k, v in value.items():
                if isinstance(v, Mapping) and not (what == "sweep" and set(v) <= {"start", "stop", "step"}):
                    raise _error(f"{what}.{key}.{k}", v, "a value (keys are section.key)")
                out.append((f"{key}.{k}", v))
        else:
            out.append((key, value))
    return out


def _is_scalar(v: Any) -> bool:
    return isinstance(v, (bool, int, float, str))


@dataclass(frozen=True)
class Study:
    """A parsed, validated study: ``preset``, ``overrides`` (key, value) applied to every
    passage, and ``sweep`` (key, values) whose cartesian product (first key outermost) is the
    list of passages."""

    preset: str
    overrides: Tuple[Tuple[str, Scalar], ...]
    sweep: Tuple[Tuple[str, Tuple[Scalar, ...]], ...]
    chunk_size: Optional[int] = None
    source: str = field(default="", compare=False)

    @property
    def passages(self) -> int:
        return math.prod(len(values) for _, values in self.sweep)

    @property
    def columns(self) -> List[str]:
        """The CSV header."""
        return ["passage", *(k for k, _ in self.overrides), *(k for k, _ in self.sweep), *RESULT_COLUMNS]

    def point(self, index: int) -> Tuple[Scalar, ...]:
        """The swept values of passage ``index``."""
        values = []
        for _, vals in reversed(self.sweep):
            index, j = divmod(index, len(vals))
            values.append(vals[j])
        return tuple(reversed(values))

    def overrides_of(self, index: int) -> Dict[str, Scalar]:
        """The overrides of passage ``index``: the study's, then its swept values."""
        out = dict(self.overrides)
        out.update(zip((k for k, _ in self.sweep), self.point(index)))
        return out

    def hash(self) -> str:
        """What identifies the study's rows: preset, overrides and swept values (with their
        types), and the row format."""
        canon = json.dumps(
            {
                "format": _FORMAT,
                "preset": self.preset,
                "overrides": [[k, _typed(v)] for k, v in self.overrides],
                "sweep": [[k, [_typed(v) for v in vals]] for k, vals in self.sweep],
                "columns": list(RESULT_COLUMNS),
            },
            separators=(",", ":"),
        )
        return hashlib.sha256(canon.encode()).hexdigest()[:16]

    def to_dict(self) -> Dict[str, Any]:
        """The study as plain data (what a Ray task receives)."""
        return {
            "preset": self.preset,
            "overrides": [list(kv) for kv in self.overrides],
            "sweep": [[k, list(vals)] for k, vals in self.sweep],
        }

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> "Study":
        return Study(
            preset=d["preset"],
            overrides=tuple((k, v) for k, v in d["overrides"]),
            sweep=tuple((k, tuple(vals)) for k, vals in d["sweep"]),
        )


def _typed(v: Scalar) -> List[str]:
    return [type(v).__name__, _cell(v)]


def parse_study(data: Mapping[str, Any], where: str = "study") -> Study:
    """Validate a study given as a mapping (the parsed TOML); raises ConfigError naming the key
    and the value."""
    allowed_top = {"preset", "overrides", "sweep", "chunk_size", "description"}
    for key in data:
        if key not in allowed_top:
            raise _error(key, data[key], "a key of a study: " + ", ".join(sorted(allowed_top)), where)
    preset = data.get("preset", "resonance")
    if preset not in PRESETS:
        raise _error("preset", preset, "one of " + ", ".join(PRESETS), where)
    chunk_size = data.get("chunk_size")
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1):
        raise _error("chunk_size", chunk_size, "an integer >= 1", where)
    for name in ("overrides", "sweep"):
        if name in data and not isinstance(data[name], Mapping):
            raise _error(name, data[name], "a table of \"section.key\" = ...", where)
    overrides = _flatten(data.get("overrides", {}), "overrides")
    sweep_items = _flatten(data.get("sweep", {}), "sweep")
    if not sweep_items:
        raise _error("sweep", {}, 'at least one swept key, e.g. "train.speed_kmh" = [100, 200]', where)
    seen: Dict[str, str] = {}
    for key, value in overrides:
        if key in seen:
            raise _error(f"overrides.{key}", value, "each key once", where)
        seen[key] = "overrides"
        if not _is_scalar(value):
            raise _error(f"overrides.{key}", value, "a number, a string or a boolean", where)
    base: Dict[str, Scalar] = {}
    for key, value in overrides:
        base[key] = value
        try:
            _core.params(preset, base)
        except ConfigError as e:
            raise _wrap(e, key, value, f"overrides.{key}", where) from None
    sweep: List[Tuple[str, Tuple[Scalar, ...]]] = []
    for key, values in sweep_items:
        if key in seen:
            raise _error(f"sweep.{key}", values, f"a key not already in [{seen[key]}]", where)
        seen[key] = "sweep"
        if isinstance(values, Mapping):
            values = _range(key, values)
        if not isinstance(values, list):
            raise _error(f"sweep.{key}", values, "a list of values or a table {start, stop, step}", where)
        if not values:
            raise _error(f"sweep.{key}", values, "a non-empty list of values", where)
        for j, v in enumerate(values):
            if not _is_scalar(v):
                raise _error(f"sweep.{key}[{j}]", v, "a number, a string or a boolean", where)
        # Each value once on the base configuration: names the key and the value.
        for j, v in enumerate(values):
            try:
                _core.params(preset, {**base, key: v})
            except ConfigError as e:
                raise _wrap(e, key, v, f"sweep.{key}[{j}]", where) from None
        sweep.append((key, tuple(values)))
    study = Study(preset, tuple(overrides), tuple(sweep), chunk_size, where)
    if study.passages > 10**9:
        raise _error("sweep", f"{study.passages} passages", "at most 10^9 passages", where)
    return study


def _wrap(e: ConfigError, key: str, value: Scalar, what: str, where: str) -> ConfigError:
    """The core's error about ``key = value`` (at ``what`` of the study), naming both."""
    shown = value if isinstance(value, str) else repr(value)
    allowed = getattr(e, "allowed", str(e))
    if getattr(e, "field", key) != key:
        allowed = f"{e.field} = {e.value}: {allowed}"
    err = ConfigError(f"{where}: {what}: invalid configuration: {key} = {shown}: {allowed}")
    err.field, err.value, err.allowed = key, shown, allowed
    return err


def load_study(path: "os.PathLike[str] | str") -> Study:
    """Read and validate a study file (TOML)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise _error("study", str(path), f"a readable TOML file ({e.strerror})") from None
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - exercised on Python < 3.11 only
        import tomli as tomllib
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _error("study", str(path), f"valid TOML ({e})") from None
    return parse_study(data, where=str(path))


# --- running -------------------------------------------------------------------------------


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


class _Progress:
    """tqdm when it is installed, else a line on stderr every few seconds."""

    def __init__(self, total: int, initial: int, enabled: bool, what: str) -> None:
        self.total, self.n, self.enabled, self.what = total, initial, enabled, what
        self.t0 = time.perf_counter()
        self.start_n = initial
        self.last = 0.0
        self.bar: Any = None
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=initial, unit="passage", desc=what, smoothing=0.1)
            except ImportError:
                self.bar = None

    def update(self, n: int) -> None:
        self.n += n
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(n)
            return
        now = time.perf_counter()
        if now - self.last >= 2.0 or self.n >= self.total:
            self.last = now
            rate = (self.n - self.start_n) / max(now - self.t0, 1e-9)
            eta = (self.total - self.n) / rate if rate > 0 else float("nan")
            print(
                f"{self.what}: {self.n}/{self.total} passages ({100 * self.n / max(self.total, 1):.1f} %), "
                f"{rate:.1f}/s, eta {eta:.0f} s",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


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


class _Sink:
    """The CSV and its progress file: chunks are committed in study order; a chunk that
    finishes early waits (in memory and in the progress file) for those before it."""

    def __init__(self, study: Study, out: Path, chunk_size: int, restart: bool, requested: Optional[int]) -> None:
        self.out = out
        self.requested = requested
        self.progress_path = Path(str(out) + ".progress")
        self.study = study
        self.hash = study.hash()
        self.chunks = math.ceil(study.passages / chunk_size)
        self.pending: Dict[int, List[List[str]]] = {}
        self.next = 0
        self.complete = False
        header = {
            "study": self.hash,
            "chunk_size": chunk_size,
            "passages": study.passages,
            "chunks": self.chunks,
            "columns": study.columns,
        }
        if restart:
            for p in (out, self.progress_path):
                if p.exists():
                    p.unlink()
        if self.progress_path.exists():
            self._resume(header)
        else:
            if out.exists():
                raise _error(
                    "--out", str(out), "a new file: it exists without a progress file (use --restart to overwrite)"
                )
            out.parent.mkdir(parents=True, exist_ok=True)
            self.chunk_size = chunk_size
            buf = io.StringIO()
            csv.writer(buf, lineterminator="\n").writerow(study.columns)
            self.csv: Any = open(out, "wb")
            self.csv.write(buf.getvalue().encode())
            self._sync(self.csv)
            self.log = open(self.progress_path, "w")
            self._log({**header, "end": self.csv.tell()})

    def _resume(self, header: Dict[str, Any]) -> None:
        lines = self.progress_path.read_text().split("\n")
        records, good = [], 0
        for line in lines:
            try:
                records.append(json.loads(line))
            except ValueError:
                break  # a line cut by a crash: it and what follows are dropped
            good += len(line) + 1
        if not records or "study" not in records[0]:
            raise _error("--out", str(self.progress_path), "a progress file of this command (use --restart)")
        first = records[0]
        if first["study"] != self.hash or first["passages"] != header["passages"]:
            raise _error(
                "--out",
                str(self.out),
                f"the output of this study: {self.progress_path.name} is of another study "
                f"(hash {first['study']}, this one {self.hash}); use --restart or another --out",
            )
        self.chunk_size = int(first["chunk_size"])
        if self.requested is not None and self.chunk_size != self.requested:
            print(
                f"resuming with the chunk size of the first run, {self.chunk_size} (not {self.requested})",
                file=sys.stderr,
            )
        self.chunks = math.ceil(self.study.passages / self.chunk_size)
        end = int(first["end"])
        if not self.out.exists():
            raise _error("--out", str(self.out), f"the CSV of {self.progress_path.name}: it is missing (use --restart)")
        for r in records[1:]:
            if r.get("complete"):
                self.complete = True
            elif "end" in r:
                if r["chunk"] != self.next:
                    raise _error("--out", str(self.progress_path), "a consistent progress file (use --restart)")
                self.next += 1
                end = int(r["end"])
                self.pending.pop(r["chunk"], None)
            elif "rows" in r:
                self.pending[int(r["chunk"])] = r["rows"]
        with open(self.progress_path, "r+") as fh:
            fh.truncate(min(good, len(self.progress_path.read_text())))
        if self.out.stat().st_size < end:
            raise _error("--out", str(self.out), f"at least the {end} bytes {self.progress_path.name} records (use --restart)")
        self.csv = open(self.out, "r+b")
        self.csv.truncate(end)
        self.csv.seek(end)
        self.log = open(self.progress_path, "a")
        if not self.progress_path.read_text().endswith("\n"):
            self.log.write("\n")
        self._flush_ready()

    @staticmethod
    def _sync(fh: Any) -> None:
        fh.flush()
        os.fsync(fh.fileno())

    def _log(self, record: Mapping[str, Any]) -> None:
        self.log.write(json.dumps(record, separators=(",", ":")) + "\n")
        self._sync(self.log)

    def done(self) -> set:
        return set(range(self.next)) | set(self.pending)

    def add(self, chunk: int, rows: List[List[str]]) -> None:
        if chunk < self.next or chunk in self.pending:
            return  # already recorded (a duplicate result never writes a row twice)
        if chunk != self.next:
            self.pending[chunk] = rows
            self._log({"chunk": chunk, "rows": rows})
        else:
            self._write(chunk, rows)
        self._flush_ready()

    def _write(self, chunk: int, rows: List[List[str]]) -> None:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(rows)
        self.csv.write(buf.getvalue().encode())
        self._sync(self.csv)
        self._log({"chunk": chunk, "end": self.csv.tell()})
        self.next = chunk + 1

    def _flush_ready(self) -> None:
        while self.next in self.pending:
            self._write(self.next, self.pending.pop(self.next))
        if self.next == self.chunks and not self.complete:
            self._log({"complete": True, "passages": self.study.passages})
            self.complete = True

    def close(self) -> None:
        self.csv.close()
        self.log.close()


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


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m maglev_gym.study",
        description=" ".join((__doc__ or "").split("\n\n")[0].split()),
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


if __name__ == "__main__":
    sys.exit(main())
