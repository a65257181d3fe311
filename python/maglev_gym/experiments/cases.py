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
CONDITIONS: Tuple[str, ...] = tuple(_core.CONDITIONS)
#: The word of the CSV's condition column for each case: the trainer's ``Condition``.
CONDITION_COLUMN: Dict[str, str] = {name: name for name in CONDITIONS}


def evaluation_cases(conditions: Sequence[str] = CONDITIONS) -> List[Dict[str, Any]]:
    """The evaluation cases of the trainer's neuro-PI benchmark (``maglev_env::benchmark``,
    :data:`CASES`), one entry per guideway: ``condition`` (the CSV's word),
    ``case`` (training, unseen or irregular), ``speeds`` (km/h), ``seed`` (PSD seed or None)
    and ``config`` (the configuration overrides of that guideway)."""
    out: List[Dict[str, Any]] = []
    for name in conditions:
        if name not in CASES:
            raise ValueError(f"condition {name!r}: expected one of {list(CASES)}")
        speeds, seeds = CASES[name]
        for seed in seeds:
            config: Dict[str, Any] = {"irregularity.kind": "none"}
            if seed is not None:
                config = {
                    "irregularity.kind": "psd",
                    "irregularity.seed": int(seed),
                    "irregularity.av": PSD_AV,
                }
            out.append(
                dict(case=name, condition=CONDITION_COLUMN[name], speeds=list(speeds), seed=seed, config=config)
            )
    return out


def case_env_kwargs(env_kwargs: Dict[str, Any], config: Dict[str, Any]) -> Dict[str, Any]:
    """The training ``env_kwargs`` on the guideway of an evaluation case: the case's
    irregularity overrides on top of the training configuration, and the option
    ``irregularity`` "none" (the configuration's guideway, not a fresh realisation per
    episode), so that the passage is the one of ``maglev_gym.simulate`` with those overrides."""
    kwargs = dict(env_kwargs)
    kwargs["config"] = {**dict(env_kwargs.get("config") or {}), **config}
    kwargs["irregularity"] = "none"
    return kwargs
