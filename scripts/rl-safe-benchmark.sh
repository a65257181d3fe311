#!/usr/bin/env bash
# The constrained-RL benchmark on the graded track (issue 33): PPO-Lagrangian
# (maglev_gym.lagrangian: the multiplier learnt on the episode cost sum info["cost"] against the
# limit, clamped at 0) and SAC, both trained and evaluated with the gap guard under the policy
# (config control.guard = band, docs/model.md 5.16), `gains` mode on `MaglevGraded-v0`, training
# seeds 0, 1 and 2: results/rl/rl-{ppo-lag,sac}-gains-guard-seed{N}.csv beside the unguarded
# methods of scripts/rl-benchmark.sh (run that first: it makes graded_baselines.json and the
# unguarded policies), then the confirmation of every policy (graded_confirm.json) and the
# tables and goals (summarize).
# Usage: bash scripts/rl-safe-benchmark.sh [PPO_TIMESTEPS [SAC_TIMESTEPS [JOBS [COST_LIMIT]]]]
set -euo pipefail
cd "$(dirname "$0")/.."
PPO_TIMESTEPS="${1:-1000000}"
SAC_TIMESTEPS="${2:-250000}"
JOBS="${3:-2}"
COST_LIMIT="${4:-1.0}"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
if [ ! -f results/rl/graded_baselines.json ]; then
  echo "results/rl/graded_baselines.json is missing: run scripts/rl-benchmark.sh first" >&2
  exit 2
fi
RAYON_NUM_THREADS=1 nice python -m maglev_gym.experiments benchmark --task graded \
  --out results/rl --runs runs/rl --algos ppo-lag sac --action-modes gains --seeds 0 1 2 \
  --a-rst 0.05:0.20 --ppo-timesteps "$PPO_TIMESTEPS" --sac-timesteps "$SAC_TIMESTEPS" \
  --jobs "$JOBS" --guard --cost-limit "$COST_LIMIT"
bash scripts/rl-confirm.sh
python -m maglev_gym.experiments summarize results/rl --graded
