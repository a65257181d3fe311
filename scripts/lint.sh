#!/usr/bin/env bash
# The lint of the project, apart from the tests (CI runs it after scripts/test-all.sh):
# rustfmt and clippy with warnings as errors, on the release profile of the main build.
# Usage: bash scripts/lint.sh        (from the repository root; needs cargo)
#
# Clippy compiles every dependency once more in check mode (a separate compilation in cargo,
# about 5 minutes on 2 cores from the main build), which is why it is not part of the test
# command (benchmarks/README.md, "Build and the two commands").
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy (release profile: the build scripts and proc-macros of the main build)"
cargo clippy --release --all-targets -- -D warnings
cargo clippy --release -p maglev-gym-core --features pyo3/extension-module -- -D warnings
echo "== lint passed"
