#!/usr/bin/env bash
# The RL benchmark on the graded track (issue 22): PPO and SAC (stable-baselines3) in the `gains`
# action mode on `MaglevGraded-v0` (maglev_gym.GRADED: a fresh PSD guideway per episode at one of
# the av_scale levels 0, 0.01, 0.03, 0.1, 0.3, 1; 100..600 km/h; a_rst 0.05..0.20; the `lqr` law
# with its gain vector (q_a, q_h, lambda_c) as the action; reward a_v,max / a_rst under the gap
# band), training seeds 0, 1 and 2, each evaluated on the trainer's cases (training, unseen,
# irregular and graded: results/rl/{method}-seed{N}.csv), with the learning curves
# (results/rl/learning/, learning_curves.png), the constant-action search that gives the best
# constant and the oracle schedule (results/rl/graded_baselines.json, made once and kept), the
# confirmation on graded seeds never used to choose anything (results/rl/graded_confirm.json) and
# the goals (results/rl/graded_goals.json, printed). Commands, budgets, seeds and wall times:
# results/rl/runs.json (entries of other methods kept); the policies: runs/rl/.
# Usage: bash scripts/rl-benchmark.sh [PPO_TIMESTEPS [SAC_TIMESTEPS [JOBS]]]
#   (from the repository root, with maglev_gym and the rl extra installed:
#   pip install "./python[rl]"; JOBS trainings at once, one core each; FORCE=1 redoes the search)
set -euo pipefail
cd "$(dirname "$0")/.."
PPO_TIMESTEPS="${1:-1000000}"
SAC_TIMESTEPS="${2:-100000}"
JOBS="${3:-2}"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
RAYON_NUM_THREADS=1 nice python -m maglev_gym.experiments benchmark --task graded \
  --out results/rl --runs runs/rl --algos ppo sac --action-modes gains --seeds 0 1 2 \
  --a-rst 0.05:0.20 --ppo-timesteps "$PPO_TIMESTEPS" --sac-timesteps "$SAC_TIMESTEPS" \
  --jobs "$JOBS"
if [ ! -f results/rl/graded_baselines.json ] || [ "${FORCE:-0}" = 1 ]; then
  nice python -m maglev_gym.experiments graded-baselines --out results/rl/graded_baselines.json
fi
bash scripts/rl-confirm.sh
python -m maglev_gym.experiments summarize results/rl --graded
