#!/usr/bin/env bash
# Every test of the project: Rust (fast and slow) and the Python package in its own venv. The
# lint (rustfmt, clippy) is scripts/lint.sh; CI (.ci/run) runs both.
# Usage: bash scripts/test-all.sh        (from the repository root; needs cargo and python3)
#
# It reuses the main command's release build: every cargo step below runs in the release profile
# and the crate `workspace-hack` gives every dependency one feature set for the main command, the
# test build and the Python wheel (checked first), so only the workspace's own crates and the
# dev-dependencies are compiled here. The Python test environment is installed in the background
# meanwhile (mostly downloads), and waited for before pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p target

echo "== every #[ignore] has a reason"
python3 scripts/check_tests.py ignores

echo "== one feature set per dependency (workspace-hack/Cargo.toml is up to date)"
python3 scripts/workspace_hack.py check

VENV=target/test-venv
pip_pid=""
if [ -f python/pyproject.toml ]; then
  echo "== Python test environment: installing in the background (log: target/pip-install.log)"
  (
    set -e
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    "$VENV/bin/python" -m pip install --quiet "./python[test,ray]"
  ) > target/pip-install.log 2>&1 &
  pip_pid=$!
fi

echo "== cargo test --release (fast and slow tests; shares the build of the main command)"
cargo test --release -- --include-ignored 2>&1 | tee target/rust-tests.log

if [ -n "$pip_pid" ]; then
  echo "== Python package maglev_gym in a fresh virtual environment"
  if ! wait "$pip_pid"; then
    cat target/pip-install.log
    echo "error: installing the Python test environment failed (above)" >&2
    exit 1
  fi
  # shellcheck disable=SC1091
  . "$VENV/bin/activate"
  # From the repository root, so that the installed package (with _core) is imported, not the
  # source folder python/maglev_gym.
  python -m pytest -q python/tests 2>&1 | tee target/pytest.log
  deactivate

  echo "== the test counts did not drop (tests/test-count-floor.txt)"
  python3 scripts/check_tests.py counts --rust target/rust-tests.log --pytest target/pytest.log
fi
echo "== all tests passed"
