#!/usr/bin/env bash
# Every test of the project: Rust (fast and slow), lint, and the Python package in its own venv.
# Usage: bash scripts/test-all.sh        (from the repository root; needs cargo and python3)
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== every #[ignore] has a reason"
python3 scripts/check_tests.py ignores

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy (workspace default members, all targets)"
cargo clippy --all-targets -- -D warnings

echo "== cargo test --release (fast and slow tests; shares the build of the main command)"
mkdir -p target
cargo test --release --workspace -- --include-ignored 2>&1 | tee target/rust-tests.log

if [ -f python/pyproject.toml ]; then
  echo "== Python package maglev_gym in a fresh virtual environment"
  VENV=target/test-venv
  python3 -m venv "$VENV"
  # shellcheck disable=SC1091
  . "$VENV/bin/activate"
  python -m pip install --quiet --upgrade pip
  python -m pip install --quiet "./python[test,ray]"
  # From the repository root, so that the installed package (with _core) is imported, not the
  # source folder python/maglev_gym.
  python -m pytest -q python/tests 2>&1 | tee target/pytest.log
  deactivate

  echo "== the test counts did not drop (tests/test-count-floor.txt)"
  python3 scripts/check_tests.py counts --rust target/rust-tests.log --pytest target/pytest.log
fi
echo "== all tests passed"
