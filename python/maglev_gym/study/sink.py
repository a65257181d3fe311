"""Where a study's rows go: the CSV in study order and its progress file (JSON lines keyed by
chunk, so that a rerun resumes), and the progress bar (tqdm, else a line on stderr)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional

from .spec import Study, _error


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
