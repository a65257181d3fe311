#!/usr/bin/env bash
# The constrained-RL benchmark on the graded track with the reward's gap term at the band's
# edge (issue 33): as scripts/rl-safe-benchmark.sh (PPO-Lagrangian and SAC trained and
# evaluated with the gap guard, `gains` mode on MaglevGraded-v0, seeds 0 1 2), but the gap term
# and the constraint cost start at gap_margin 0.6 h0, where the guard starts (its margin 0.1 h0
# inside the band's 0.7), instead of 0.3 h0, where the best constant itself already pays.
# Then: the constant actions searched with the guard and this reward (graded_baselines.json),
# every policy also evaluated without its guard (rl-*-guard-off-seed*.csv), the confirmation
# on seeds 2001-2002 (graded_confirm.json) and the tables and goals (summarize).
# Writes results/rl/edge/ (policies in runs/rl-edge/).
# Usage: bash scripts/rl-edge-benchmark.sh [PPO_TIMESTEPS [SAC_TIMESTEPS [JOBS]]]   (about 50 min)
set -euo pipefail
cd "$(dirname "$0")/.."
PPO_TIMESTEPS="${1:-1000000}"
SAC_TIMESTEPS="${2:-250000}"
JOBS="${3:-2}"
GAP_MARGIN=0.6
OUT=results/rl/edge
RUNS=runs/rl-edge
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 RAYON_NUM_THREADS=1
nice python -m maglev_gym.experiments benchmark --task graded --out "$OUT" --runs "$RUNS" \
  --algos ppo-lag sac --action-modes gains --seeds 0 1 2 --a-rst 0.05:0.20 \
  --ppo-timesteps "$PPO_TIMESTEPS" --sac-timesteps "$SAC_TIMESTEPS" --jobs "$JOBS" \
  --guard --cost-limit 1.0 --gap-margin "$GAP_MARGIN"
nice python -m maglev_gym.experiments graded-baselines --guard --gap-margin "$GAP_MARGIN" \
  --out "$OUT/graded_baselines.json"
policies=()
for m in rl-ppo-lag-gains-guard rl-sac-gains-guard; do
  for s in 0 1 2; do
    policies+=("$RUNS/$m-seed$s")
    nice python -m maglev_gym.experiments evaluate --guard-off --policy "$RUNS/$m-seed$s" \
      --out "$OUT/$m-off-seed$s.csv" --conditions graded
  done
done
nice python -m maglev_gym.experiments graded-confirm --baselines "$OUT/graded_baselines.json" \
  --out "$OUT/graded_confirm.json" --policies "${policies[@]}"
python -m maglev_gym.experiments summarize "$OUT" --graded
