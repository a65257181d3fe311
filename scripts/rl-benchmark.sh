#!/usr/bin/env bash
# The RL benchmark rows (issue 11, item 6): PPO and SAC, each in the gains and the voltage
# action mode, trained on a_rst in [0.05, 0.20] and 100..600 km/h (smooth guideway, the default
# ems law) with the seeds 0, 1 and 2 (12 runs, one at a time, on one core), each evaluated on the
# trainer's neuro-PI cases: results/rl/{method}-seed{N}.csv, results/rl/runs.json (commands,
# budgets, wall times); the policies go to runs/rl/.
# Usage: bash scripts/rl-benchmark.sh [PPO_TIMESTEPS [SAC_TIMESTEPS]]   (from the repository
# root, with maglev_gym and the rl extra installed)
set -euo pipefail
cd "$(dirname "$0")/.."
PPO_TIMESTEPS="${1:-400000}"
SAC_TIMESTEPS="${2:-60000}"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 RAYON_NUM_THREADS=1
nice python -m maglev_gym.experiments benchmark --out results/rl --runs runs/rl \
  --algos ppo sac --action-modes gains voltage --seeds 0 1 2 --a-rst 0.05:0.20 \
  --ppo-timesteps "$PPO_TIMESTEPS" --sac-timesteps "$SAC_TIMESTEPS"
python -m maglev_gym.experiments summarize results/rl
