"""The cases of the trainer's neuro-PI benchmark and the header of its table, as the Rust core
exports them (``maglev_env::benchmark``, read from ``maglev_gym._core``): nothing here is a
copy."""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

from .. import _core

#: The header of an evaluation table: the columns of the trainer's ``neuro_pi.csv``
#: (``NeuroPiRow``) but ``train_seed``, which the file name ``<method>-seed<N>.csv`` gives.
CSV_COLUMNS: List[str] = list(_core.EXTERNAL_COLUMNS)
#: The control effort and margins of each evaluated passage (the comfort indices need a
#: recorded history, which the RL env does not keep, so they are left empty).
EFFORT_COLUMNS: List[str] = list(_core.EFFORT_COLUMNS)

#: Speeds of the ``training`` condition (km/h, smooth guideway).
TRAINING_SPEEDS: List[float] = list(_core.TRAINING_SPEEDS)
#: Off-grid speeds of the ``unseen`` condition (km/h, smooth guideway).
UNSEEN_SPEEDS: List[float] = list(_core.UNSEEN_SPEEDS)
#: Speeds of the ``irregular`` condition (km/h, PSD guideways).
PSD_SPEEDS: List[float] = list(_core.PSD_SPEEDS)
#: Irregularity seeds of the ``irregular`` condition, one guideway each.
PSD_SEEDS: List[int] = list(_core.PSD_SEEDS)
#: Av (m rad) of the ``irregular`` condition (Eq. 26 as printed).
PSD_AV: float = _core.PSD_AV
#: The a_rst of the benchmark (m/s^2).
EVALUATION_A_RST: List[float] = list(_core.EVALUATION_A_RST)
#: Case -> (speeds km/h, irregularity seeds, None for the smooth guideway).
CASES: Dict[str, Tuple[List[float], List[Optional[int]]]] = {
    name: (list(speeds), list(seeds)) for name, (speeds, seeds) in _core.CASES.items()
}
#: The track-quality levels of the ``graded`` condition (the factor on Av).
AV_SCALE_LEVELS: List[float] = list(_core.AV_SCALE_LEVELS)
#: The default conditions of an evaluation (``graded`` is asked for by name).
CONDITIONS: Tuple[str, ...] = tuple(_core.CONDITIONS)
#: Every condition an evaluation can run.
ALL_CONDITIONS: Tuple[str, ...] = tuple(CASES)
#: The word of the CSV's condition column for each case: the trainer's ``Condition``.
CONDITION_COLUMN: Dict[str, str] = {name: name for name in ALL_CONDITIONS}


def evaluation_cases(conditions: Sequence[str] = CONDITIONS) -> List[Dict[str, Any]]:
    """The evaluation cases of the trainer's neuro-PI benchmark, built by the Rust core
    (``maglev_env::benchmark::Conditions::guideways`` through ``_core.evaluation_cases``), one
    entry per guideway: ``condition`` (the CSV's word), ``case`` (training, unseen, irregular
    or graded), ``speeds`` (km/h), ``seed`` (PSD seed or None), ``av_scale`` (the track
    quality: 0 on the smooth guideway, 1 on ``irregular``, each of :data:`AV_SCALE_LEVELS` on
    ``graded``) and ``config`` (the configuration overrides of that guideway)."""
    for name in conditions:
        if name not in CASES:
            raise ValueError(f"condition {name!r}: expected one of {list(CASES)}")
    out = _core.evaluation_cases(list(conditions))
    for g in out:
        g["case"] = g["condition"]
        g["condition"] = CONDITION_COLUMN[g["case"]]
    return out


def case_env_kwargs(env_kwargs: Dict[str, Any], config: Dict[str, Any]) -> Dict[str, Any]:
    """The training ``env_kwargs`` on the guideway of an evaluation case: the case's
    irregularity overrides on top of the training configuration, and the option
    ``irregularity`` "none" (the configuration's guideway, not a fresh realisation per
    episode), so that the passage is the one of ``maglev_gym.simulate`` with those overrides."""
    kwargs = dict(env_kwargs)
    kwargs["config"] = {**dict(env_kwargs.get("config") or {}), **config}
    kwargs["irregularity"] = "none"
    # The case's track quality is its configuration's, not a level drawn per episode.
    kwargs.pop("av_scale", None)
    return kwargs
