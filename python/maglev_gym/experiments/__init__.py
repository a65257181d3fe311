"""Reinforcement-learning experiments on Maglev-v0 with stable-baselines3 (and RLlib).

The package: :mod:`.cases` (the benchmark's cases and the CSV header, from ``_core``),
:mod:`.options` (algorithms, action modes, a_rst and the env's keywords), :mod:`.sb3` and
:mod:`.rllib` (training), :mod:`.evaluate` (the benchmark rows of a policy and their summary),
:mod:`.cli` (the command line and the whole benchmark).

Train one policy for every a_rst of a range (a_rst is an observation channel, sampled per
episode) and every speed of 100..600 km/h, in either action mode::

    python -m maglev_gym.experiments train --algo ppo --action-mode gains --a-rst 0.05:0.20 \
        --timesteps 200000 --seed 0 --out runs/rl-ppo-gains-seed0

``--a-rst`` is a number (``0.10``) or a range ``LOW:HIGH``; the method is
``rl-{algo}-{action_mode}`` (``rl-ppo-gains``, ``rl-sac-voltage``, ``rl-rllib-ppo-gains``;
``-guard`` appended when ``--guard`` runs the gap guard under the policy: ``rl-ppo-lag-gains-guard``),
stored in ``OUT/experiment.json`` with the budget, the seed and the wall time.

Evaluate it on the cases of the trainer's neuro-PI benchmark, at a_rst = 0.05, 0.10, 0.15 and
0.20 m/s^2, one deterministic passage per case::

    python -m maglev_gym.experiments evaluate --policy runs/rl-ppo-gains-seed0 \
        --out results/rl/rl-ppo-gains-seed0.csv

The cases (``maglev_env::benchmark``, read from ``maglev_gym._core``): ``training``, 100, 110,
..., 600 km/h on the smooth
guideway; ``unseen``, 105, 255, 355, 365, 595 km/h on the smooth guideway; ``irregular``,
100, 150, ..., 600 km/h on the PSD guideway of Eq. 26 as printed (Av = 1.5e-7, the preset's
other defaults) with the irregularity seeds 1001 and 1002, i.e. the guideway of
``trainer simulate --set irregularity.kind=psd --set irregularity.seed=1001``. The CSV has
exactly the header of the trainer's ``neuro_pi.csv`` (``CSV_COLUMNS``) and its condition
names; ``seed`` is the irregularity seed (empty on the smooth guideway). ``kp``/``ki`` are the episode means of the scheduled gains (``gains`` mode) or the
configuration's fixed PI gains (``voltage`` mode); the comfort indices are empty (the RL env
keeps no history). Beside it, ``evaluation.md`` summarises the passages per case and a_rst.

The whole benchmark (PPO and SAC, both action modes, seeds 0, 1, 2), one run at a time::

    python -m maglev_gym.experiments benchmark --out results/rl --runs runs/rl \
        --ppo-timesteps 200000 --sac-timesteps 40000
    python -m maglev_gym.experiments summarize results/rl

TensorBoard logging only with ``--tensorboard DIR``. Requires the ``rl`` extra
(stable-baselines3; tqdm and rich for the progress bar).

RLlib PPO on Ray (the ``ray`` extra), the new API stack, with several env runners (Ray actors),
each stepping ``--num-envs`` environments of the native vector env ``MaglevVectorEnv``
(RLlib's ``gym_env_vectorize_mode="vector_entry_point"``: ``gymnasium.make_vec`` of the
registered id builds it, no Python loop over sub-environments)::

    python -m maglev_gym.experiments train --algo rllib-ppo --iterations 50 --num-env-runners 2 \
        --num-envs 8 --out runs/rllib-ppo [--ray-address ADDRESS]
    python -m maglev_gym.experiments evaluate --policy runs/rllib-ppo

It saves an RLlib checkpoint (``OUT/checkpoint``, every ``--checkpoint-every`` iterations and at
the end; ``OUT/experiment.json`` as for SB3); ``evaluate`` loads the RLModule of the checkpoint
(no Ray needed) and writes the same table (method ``rl-rllib-ppo-{action_mode}``).
"""

from .cases import (
    CASES,
    CONDITION_COLUMN,
    CONDITIONS,
    CSV_COLUMNS,
    EFFORT_COLUMNS,
    EVALUATION_A_RST,
    PSD_AV,
    PSD_SEEDS,
    PSD_SPEEDS,
    TRAINING_SPEEDS,
    UNSEEN_SPEEDS,
    case_env_kwargs,
    evaluation_cases,
)
from .cli import _merge_runs, benchmark, main
from .evaluate import (
    a_v_max_at,
    evaluate,
    evaluate_policy,
    load_policy,
    read_rows,
    share_meeting,
    summary_table,
)
from .options import (
    ACTION_MODES,
    ALGOS,
    REWARD_WEIGHTS,
    RL_EXTRA_HINT,
    RLLIB_ALGOS,
    SB3_ALGOS,
    parse_a_rst,
)
from .rllib import RLlibPolicy, rllib_ppo_config, train_rllib
from .sb3 import train

__all__ = [
    "ACTION_MODES",
    "ALGOS",
    "CASES",
    "CONDITIONS",
    "CONDITION_COLUMN",
    "CSV_COLUMNS",
    "EFFORT_COLUMNS",
    "EVALUATION_A_RST",
    "PSD_AV",
    "PSD_SEEDS",
    "PSD_SPEEDS",
    "REWARD_WEIGHTS",
    "RLLIB_ALGOS",
    "RL_EXTRA_HINT",
    "RLlibPolicy",
    "SB3_ALGOS",
    "TRAINING_SPEEDS",
    "UNSEEN_SPEEDS",
    "a_v_max_at",
    "benchmark",
    "case_env_kwargs",
    "evaluate",
    "evaluate_policy",
    "evaluation_cases",
    "load_policy",
    "main",
    "parse_a_rst",
    "read_rows",
    "rllib_ppo_config",
    "share_meeting",
    "summary_table",
    "train",
    "train_rllib",
]
