#!/usr/bin/env bash
# The confirmation of every graded RL policy there is (scripts/rl-benchmark.sh's and the guarded
# ones of scripts/rl-safe-benchmark.sh) on seeds never used to choose anything:
# results/rl/graded_confirm.json, which keeps a row per method (so it is made for all at once).
# Usage: bash scripts/rl-confirm.sh   (from the repository root; both benchmark scripts call it)
set -euo pipefail
cd "$(dirname "$0")/.."
policies=()
for m in rl-ppo-gains rl-sac-gains rl-ppo-lag-gains-guard rl-sac-gains-guard; do
  for s in 0 1 2; do
    [ -d "runs/rl/$m-seed$s" ] && policies+=("runs/rl/$m-seed$s")
  done
done
nice python -m maglev_gym.experiments graded-confirm --out results/rl/graded_confirm.json \
  --policies "${policies[@]}"
