#!/usr/bin/env python3
"""One feature set per dependency, whichever command builds it (the workspace-hack crate).

Cargo resolves the features of a dependency for the packages of one invocation. The main command
(`cargo run --release -p maglev-trainer`), the test command's `cargo test --release` (the default
members with their dev-dependencies) and maturin's wheel build (`-p maglev-gym-core` with
`pyo3/extension-module`) would each resolve some shared crates (regex, ndarray, serde, syn, ...)
with other features, and cargo then compiles those crates, and everything above them, once per
feature set. The crate `workspace-hack` depends on every such crate with the union of the features
any of the three builds enables, and the workspace's crates depend on it, so the three builds
resolve the same features and share one compiled copy of each dependency (the approach of
cargo-hakari, without the tool).

    python3 scripts/workspace_hack.py check    exit 1 with one line per crate whose features
                                               still differ between the builds
    python3 scripts/workspace_hack.py write    regenerate workspace-hack/Cargo.toml

Needs only cargo (`cargo tree`, offline once the crates are downloaded).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Set, Tuple

ROOT = Path(__file__).resolve().parent.parent
HACK = ROOT / "workspace-hack" / "Cargo.toml"
HACK_NAME = "maglev-workspace-hack"

# The builds that must share their dependencies: name -> `cargo tree` package selection.
BUILDS: Dict[str, List[str]] = {
    "main command": ["-p", "maglev-trainer", "-e", "normal,build"],
    "test command": ["-e", "normal,build,dev"],  # the default members
    "python wheel": ["-p", "maglev-gym-core", "--features", "pyo3/extension-module", "-e", "normal,build"],
}

LINE = re.compile(r"^(?P<indent>[│├└─ ]*)(?P<body>.*)$")
NODE = re.compile(r"^(?P<name>\S+) v(?P<version>\S+)(?P<extra>(?: \([^)]*\))*) \[(?P<features>[^\]]*)\]")

# A crate as a build sees it: (name, version, "host" for build scripts and proc-macros or "target").
Key = Tuple[str, str, str]


def tree(args: List[str]) -> Dict[Key, Set[str]]:
    """The features of every crate in one build's graph, host and target apart."""
    out = subprocess.run(
        ["cargo", "tree", "--quiet", "--color", "never", "-f", "{p} [{f}]", *args],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    found: Dict[Key, Set[str]] = {}
    stack: List[Tuple[int, bool]] = []  # (depth, host) of the ancestors
    build_section_depth = None
    for raw in out.splitlines():
        m = LINE.match(raw)
        if not m or not m.group("body"):
            continue
        depth = len(m.group("indent")) // 4
        body = m.group("body")
        while stack and stack[-1][0] >= depth:
            stack.pop()
        if build_section_depth is not None and depth < build_section_depth:
            build_section_depth = None
        if body.startswith("["):
            # "[build-dependencies]" or "[dev-dependencies]": its entries are one level deeper.
            build_section_depth = depth + 1 if body == "[build-dependencies]" else None
            continue
        n = NODE.match(body)
        if not n:
            continue
        parent_host = stack[-1][1] if stack else False
        host = parent_host or build_section_depth == depth or "proc-macro" in n.group("extra")
        if " (/" in n.group("extra"):
            stack.append((depth, host))
            continue  # a workspace crate
        features = set(f for f in n.group("features").split(",") if f)
        key = (n.group("name"), n.group("version"), "host" if host else "target")
        found.setdefault(key, set()).update(features)
        stack.append((depth, host))
    found.pop((HACK_NAME, "", ""), None)
    return found


def differences(builds: Dict[str, Dict[Key, Set[str]]]) -> Dict[Key, Set[str]]:
    """Crates that two builds compile with other features: the union of their features."""
    keys = set().union(*builds.values())
    union: Dict[Key, Set[str]] = {}
    for key in sorted(keys):
        sets = [b[key] for b in builds.values() if key in b]
        if len(sets) > 1 and any(s != sets[0] for s in sets):
            union[key] = set().union(*sets)
        # A crate one build compiles for the target and another only for build scripts and
        # proc-macros (whose profile differs) is compiled again: make it a target crate of all.
        name, version, kind = key
        if kind == "target" and any(
            key not in b and (name, version, "host") in b for b in builds.values()
        ):
            union[key] = set().union(*sets)
    return union


def render(union: Dict[Key, Set[str]], previous: Dict[Key, Set[str]]) -> str:
    """workspace-hack/Cargo.toml: `previous` (what it held) merged with `union`."""
    merged = {k: set(v) for k, v in previous.items()}
    for k, v in union.items():
        merged.setdefault(k, set()).update(v)
    head = [
        "# Generated by `python3 scripts/workspace_hack.py write`; checked by `... check` in",
        "# scripts/test-all.sh. Every dependency that the main command, the test command and the",
        "# Python wheel would compile with other features, with the union of those features, so",
        "# that the three builds share one compiled copy (see the script's docstring).",
        "[package]",
        f'name = "{HACK_NAME}"',
        'description = "Feature unification of the workspace\'s dependencies (no code)."',
        "version.workspace = true",
        "edition.workspace = true",
        "license.workspace = true",
        "publish = false",
        "",
    ]
    lines = list(head)
    for section, kind in (("dependencies", "target"), ("build-dependencies", "host")):
        lines.append(f"[{section}]")
        for (name, version, k), features in sorted(merged.items()):
            if k != kind:
                continue
            feats = sorted(f for f in features if f != "default")
            default = "true" if "default" in features else "false"
            alias = f"{name.replace('-', '_')}_{version.split('.')[0]}"
            lines.append(
                f'{alias} = {{ package = "{name}", version = "{version}", '
                f"default-features = {default}, features = {feats!r} }}".replace("'", '"')
            )
        lines.append("")
    return "\n".join(lines)


def previous_entries() -> Dict[Key, Set[str]]:
    if not HACK.exists():
        return {}
    entries: Dict[Key, Set[str]] = {}
    kind = None
    for line in HACK.read_text().splitlines():
        if line.startswith("["):
            kind = {"[dependencies]": "target", "[build-dependencies]": "host"}.get(line)
            continue
        m = re.match(r'\S+ = \{ package = "(\S+)", version = "(\S+)", default-features = (\w+), features = \[(.*)\] \}', line)
        if m and kind:
            feats = set(re.findall(r'"([^"]+)"', m.group(4)))
            if m.group(3) == "true":
                feats.add("default")
            entries[(m.group(1), m.group(2), kind)] = feats
    return entries


def main(argv: List[str]) -> int:
    if len(argv) != 1 or argv[0] not in ("check", "write"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    builds = {name: tree(args) for name, args in BUILDS.items()}
    union = differences(builds)
    if argv[0] == "write":
        HACK.parent.mkdir(exist_ok=True)
        HACK.write_text(render(union, previous_entries()))
        print(f"wrote {HACK.relative_to(ROOT)} ({len(union)} crates differed)")
        return 0
    if not union:
        print("workspace-hack: the main command, the test command and the wheel resolve the same features")
        return 0
    for (name, version, kind), features in union.items():
        seen = {b: sorted(t[(name, version, kind)]) for b, t in builds.items() if (name, version, kind) in t}
        print(f"workspace-hack: {name} {version} ({kind}) differs: {seen}")
    print("run `python3 scripts/workspace_hack.py write` and commit workspace-hack/Cargo.toml")
    return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
