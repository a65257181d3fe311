"""A study as data: the TOML file's preset, overrides and sweep, validated against the core
(each value once on its base configuration), the passages of the cartesian product (first key
outermost), the CSV header and the hash that identifies the study's rows."""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple

from .. import _core
from .._core import PRESETS, ConfigError

#: The result columns of every row, after the parameters: the columns of
#: ``maglev_env::study::StudyRow`` as the core exports them (the gains in force, the summary,
#: the failure if any).
RESULT_COLUMNS: Tuple[str, ...] = tuple(_core.STUDY_COLUMNS)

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


def _is_number_list(v: Any) -> bool:
    """A list of numbers: the value of a list key (``guideway.settlement``,
    ``irregularity.span_scale``)."""
    return isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)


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
        if not (_is_scalar(value) or _is_number_list(value)):
            raise _error(
                f"overrides.{key}", value, "a number, a string, a boolean or a list of numbers", where
            )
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
