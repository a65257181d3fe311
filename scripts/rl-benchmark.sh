#!/usr/bin/env bash
# The RL benchmark rows (issue 11, item 6): PPO and SAC, each in the gains and the voltage
# action mode, trained on a_rst in [0.05, 0.20] and 100..600 km/h (smooth guideway, the default
# ems law) with the seeds 0, 1 and 2 (12 runs, one at a time, on one core), each evaluated on the
# trainer's neuro-PI cases: results/rl/{method}-seed{N}.csv, results/rl/runs.json (commands,
# budgets, wall times; entries of other methods already there are kept); the policies go to
# runs/rl/. The voltage-mode runs use a voltage correction of at most VOLTAGE_LIMIT (40 V) per
# vehicle and the env's default reward weights (w_acc 1, w_exceed 1, w_effort 0.1).
# Note: the observation has 5 + 7 N channels since the car_body_velocity, suspension_stroke and
# magnet_velocity channels were added; the committed gains-mode rows were trained with the
# earlier 5 + 4 N observation, so re-running the gains mode here gives new (different) rows.
# Usage: bash scripts/rl-benchmark.sh [PPO_TIMESTEPS [SAC_TIMESTEPS [VOLTAGE_LIMIT [MODES]]]]
#   (from the repository root, with maglev_gym and the rl extra installed; MODES defaults to
#   "gains voltage"; the committed voltage rows: bash scripts/rl-benchmark.sh 400000 60000 40 voltage)
set -euo pipefail
cd "$(dirname "$0")/.."
PPO_TIMESTEPS="${1:-400000}"
SAC_TIMESTEPS="${2:-60000}"
VOLTAGE_LIMIT="${3:-40}"
MODES="${4:-gains voltage}"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 RAYON_NUM_THREADS=1
# shellcheck disable=SC2086  # MODES is a list
nice python -m maglev_gym.experiments benchmark --out results/rl --runs runs/rl \
  --algos ppo sac --action-modes $MODES --seeds 0 1 2 --a-rst 0.05:0.20 \
  --ppo-timesteps "$PPO_TIMESTEPS" --sac-timesteps "$SAC_TIMESTEPS" \
  --voltage-limit "$VOLTAGE_LIMIT"
python -m maglev_gym.experiments summarize results/rl
