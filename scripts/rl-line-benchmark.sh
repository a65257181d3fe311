#!/usr/bin/env bash
# The RL benchmark of the line task (issue 34): PPO-Lagrangian (episode cost limit 2) and SAC
# trained on MaglevLine-v0 (maglev_gym.LINE: 20 spans whose quality changes at the piers, the
# windowed roughness index, the gap guard under the policy), training seed 0 each, two at a time,
# then both and the best constant of the task's action box (with the guard, chosen on the tuning
# lines) on the line study's hold-out and confirmation lines beside its per-span schedule
# (results/line/schedule.csv: run `cargo run --release -p maglev-trainer -- line` first).
# Writes results/rl/line.json and results/rl/line.md.
# Usage: bash scripts/rl-line-benchmark.sh [PPO_TIMESTEPS [SAC_TIMESTEPS]]
set -euo pipefail
cd "$(dirname "$0")/.."
PPO_TIMESTEPS="${1:-1000000}"
SAC_TIMESTEPS="${2:-250000}"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
if [ ! -f results/line/schedule.csv ]; then
  echo "results/line/schedule.csv is missing: run the trainer's line study first" >&2
  exit 2
fi
mkdir -p runs/line
RAYON_NUM_THREADS=1 nice python -m maglev_gym.experiments train --task line --algo ppo-lag \
  --timesteps "$PPO_TIMESTEPS" --seed 0 --cost-limit 2 \
  --out runs/line/rl-ppo-lag-gains-guard-seed0 --no-progress &
RAYON_NUM_THREADS=1 nice python -m maglev_gym.experiments train --task line --algo sac \
  --timesteps "$SAC_TIMESTEPS" --seed 0 --out runs/line/rl-sac-gains-guard-seed0 --no-progress &
wait
python -m maglev_gym.experiments line --out results/rl/line.json \
  --policies runs/line/rl-ppo-lag-gains-guard-seed0 runs/line/rl-sac-gains-guard-seed0
