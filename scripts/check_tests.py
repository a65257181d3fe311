#!/usr/bin/env python3
"""CI checks on the test suite itself (run by scripts/test-all.sh).

    python3 scripts/check_tests.py ignores
        Every `#[ignore]` in the Rust sources carries a reason: `#[ignore = "slow: ..."]`.
    python3 scripts/check_tests.py counts --rust LOG --pytest LOG [--floor FILE] [--update]
        The number of Rust tests run (the sum of "N passed" over cargo's "test result:" lines,
        doc tests included; CI runs the ignored ones too) and of pytest tests (passed + skipped)
        did not drop below the floor recorded in tests/test-count-floor.txt. `--update` writes
        the counts of these logs as the new floor (after adding tests).

Exit status 0 when the checks hold, 1 with one line per problem otherwise.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Dict, Iterable, List

ROOT = Path(__file__).resolve().parent.parent
FLOOR = ROOT / "tests" / "test-count-floor.txt"
SKIP_DIRS = {"target", ".git", ".venv", "node_modules"}

IGNORE = re.compile(r"#\[\s*ignore\b(?P<rest>[^\]]*)\]")
REASON = re.compile(r'^\s*=\s*"(?P<reason>[^"]*)"\s*$')
RUST_RESULT = re.compile(r"test result: \w+\. (?P<passed>\d+) passed; (?P<failed>\d+) failed")
PYTEST_SUMMARY = re.compile(r"^=*\s*(?P<body>\d+ (passed|failed|skipped|error).*?)\s*=*\s*$")


def rust_sources(root: Path) -> Iterable[Path]:
    for path in sorted(root.rglob("*.rs")):
        if not SKIP_DIRS.intersection(p.name for p in path.relative_to(root).parents):
            yield path


def unreasoned_ignores(root: Path) -> List[str]:
    """`file:line: text` of every `#[ignore]` without a non-empty reason string."""
    problems = []
    for path in rust_sources(root):
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("//", 1)[0]
            for m in IGNORE.finditer(code):
                reason = REASON.match(m.group("rest"))
                if reason is None or not reason.group("reason").strip():
                    rel = path.relative_to(root)
                    problems.append(f"{rel}:{n}: {line.strip()} (needs #[ignore = \"reason\"])")
    return problems


def rust_count(log: str) -> int:
    """Tests passed over every cargo "test result:" line of `log`."""
    return sum(int(m.group("passed")) for m in RUST_RESULT.finditer(log))


def pytest_count(log: str) -> int:
    """Tests passed + skipped on pytest's last summary line of `log`."""
    count = None
    for line in log.splitlines():
        m = PYTEST_SUMMARY.match(line.strip())
        if m:
            words = dict(
                (kind, int(n)) for n, kind in re.findall(r"(\d+) (passed|skipped)", m.group("body"))
            )
            count = words.get("passed", 0) + words.get("skipped", 0)
    if count is None:
        raise ValueError("no pytest summary line (e.g. '95 passed, 3 skipped in 31.0s') in the log")
    return count


def read_floor(path: Path) -> Dict[str, int]:
    floor = {}
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 2 or parts[0] not in ("rust", "pytest") or not parts[1].isdigit():
            raise ValueError(f"{path}:{n}: expected 'rust N' or 'pytest N', got {line!r}")
        floor[parts[0]] = int(parts[1])
    missing = {"rust", "pytest"} - floor.keys()
    if missing:
        raise ValueError(f"{path}: no floor for {sorted(missing)}")
    return floor


def write_floor(path: Path, counts: Dict[str, int]) -> None:
    path.write_text(
        "# The fewest tests a full run (scripts/test-all.sh) may count; checked by\n"
        "# scripts/check_tests.py. Raise it with `--update` after adding tests; lower it only\n"
        "# with a reason in the commit message.\n"
        f"rust {counts['rust']}\npytest {counts['pytest']}\n",
        encoding="utf-8",
    )


def count_problems(counts: Dict[str, int], floor: Dict[str, int]) -> List[str]:
    return [
        f"{kind}: {counts[kind]} tests ran, fewer than the floor of {floor[kind]} "
        f"({FLOOR.relative_to(ROOT)}): a test was lost"
        for kind in ("rust", "pytest")
        if counts[kind] < floor[kind]
    ]


def main(argv: List[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("ignores")
    c = sub.add_parser("counts")
    c.add_argument("--rust", type=Path, required=True, help="output of cargo test")
    c.add_argument("--pytest", type=Path, required=True, help="output of pytest")
    c.add_argument("--floor", type=Path, default=FLOOR)
    c.add_argument("--update", action="store_true", help="record these counts as the floor")
    args = parser.parse_args(argv)
    if args.command == "ignores":
        problems = unreasoned_ignores(ROOT)
        for p in problems:
            print(p)
        if not problems:
            print("every #[ignore] has a reason")
        return 1 if problems else 0
    counts = {
        "rust": rust_count(args.rust.read_text(encoding="utf-8", errors="replace")),
        "pytest": pytest_count(args.pytest.read_text(encoding="utf-8", errors="replace")),
    }
    print(f"tests run: rust {counts['rust']}, pytest {counts['pytest']}")
    if args.update:
        write_floor(args.floor, counts)
        print(f"floor written to {args.floor}")
        return 0
    problems = count_problems(counts, read_floor(args.floor))
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
