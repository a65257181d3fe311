"""The benchmark rows of a trained policy: one deterministic passage per case and a_rst, all
stepped together in one native vector env, written as the trainer's ``neuro_pi.csv`` rows; and
the summary table of a folder of such tables."""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .._core import DEFAULT_A_RST
from ..vector import MaglevVectorEnv
from .cases import CSV_COLUMNS, EFFORT_COLUMNS, case_env_kwargs, evaluation_cases
from .options import RLLIB_ALGOS
from .rllib import RLlibPolicy
from .sb3 import _algo_class


class ConstantPolicy:
    """A policy that always takes ``action`` (the ``predict`` of an SB3 model)."""

    def __init__(self, action: Sequence[float]) -> None:
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> Tuple[np.ndarray, None]:
        return np.broadcast_to(self.action, (obs.shape[0], self.action.size)).copy(), None


class Episodes:
    """What :func:`run_to_end` saw of each sub-environment's episode."""

    def __init__(self, n: int, sums: Sequence[str]) -> None:
        #: The return (sum of rewards).
        self.returns = np.zeros(n)
        #: ``info[key]`` at the episode's last step, per key asked for.
        self.final: List[Dict[str, Any]] = [{} for _ in range(n)]
        #: The sum over the episode's steps of ``info[key]``, per key asked for.
        self.sums: Dict[str, np.ndarray] = {k: np.zeros(n) for k in sums}
        #: The episode's steps.
        self.steps = np.zeros(n)


def run_to_end(
    venv: MaglevVectorEnv,
    model: Any,
    obs: np.ndarray,
    keys: Sequence[str],
    deterministic: bool = True,
    sums: Sequence[str] = (),
) -> Episodes:
    """Step every sub-environment of ``venv`` (autoreset disabled, just reset to ``obs``) with
    ``model.predict`` until each episode has ended."""
    n = venv.num_envs
    ep = Episodes(n, sums)
    done = np.zeros(n, dtype=bool)
    while not done.all():
        action, _ = model.predict(obs, deterministic=deterministic)
        obs, rew, term, trunc, info = venv.step(action)
        live = ~done
        ep.returns[live] += rew[live]
        for k in sums:
            ep.sums[k][live] += info[k][live]
        ep.steps[live] += 1
        for i in np.flatnonzero(live & (term | trunc)):
            ep.final[i] = {k: info[k][i] for k in keys}
        done |= term | trunc
    return ep


def evaluate_policy(
    model: Any,
    env_kwargs: Dict[str, Any],
    speeds: Sequence[float],
    a_rsts: Sequence[float],
    deterministic: bool = True,
    av_scales: Optional[Sequence[float]] = None,
) -> List[Dict[str, Any]]:
    """One passage per (a_rst, av_scale, speed) with the policy, all stepped together in one
    vector env (reset options ``speed_kmh``, ``a_rst`` and, when ``av_scales`` is given,
    ``av_scale``: the track quality of the configuration's PSD guideway); one row per passage,
    a_rst-major, then av_scale. ``kp``/``ki`` are the episode means of the gains in use (in
    ``voltage`` mode the configuration's fixed gains, read at the start). The gap band does not
    end an evaluation passage (``gap_limit`` 1): the row's gap extremes say whether it kept the
    band."""
    from gymnasium.vector import AutoresetMode

    levels = [None] if av_scales is None else [float(s) for s in av_scales]
    triples = [(float(a), s, float(v)) for a in a_rsts for s in levels for v in speeds]
    pairs = [(a, v) for a, _, v in triples]
    kwargs = dict(env_kwargs)
    kwargs["speed_kmh"] = (min(speeds), max(speeds))
    kwargs["gap_limit"] = 1.0
    n = len(pairs)
    venv = MaglevVectorEnv(n, autoreset_mode=AutoresetMode.DISABLED, **kwargs)
    voltage = venv.core.spec["action_mode"] == "voltage"
    options: Dict[str, Any] = {"speed_kmh": [v for _, v in pairs], "a_rst": [a for a, _ in pairs]}
    if av_scales is not None:
        options["av_scale"] = [s for _, s, _ in triples]
    obs, info = venv.reset(seed=0, options=options)
    start_ki, start_kp = info["ki"].copy(), info["kp"].copy()
    ep = run_to_end(venv, model, obs, ("status", "a_v_max", "a_g_max", "a_rst"), deterministic, ("ki", "kp"))
    final, sum_ki, sum_kp, steps = ep.final, ep.sums["ki"], ep.sums["kp"], ep.steps
    h0 = float(venv.core.spec["h0"])
    rows = []
    for i, (a_rst, level, v) in enumerate(triples):
        f = final[i] or {}
        assert float(f["a_rst"]) == a_rst, (f, a_rst)
        s = venv.summary(i)
        has_coil = s.get("v_max_used") is not None
        if voltage:
            ki, kp = float(start_ki[i]), float(start_kp[i])
        else:
            ki, kp = float(sum_ki[i] / max(steps[i], 1)), float(sum_kp[i] / max(steps[i], 1))
        rows.append(
            dict(
                a_rst=a_rst,
                **({} if level is None else {"av_scale": level}),
                speed_kmh=v,
                a_v_max=float(f["a_v_max"]),
                a_g_max=float(f["a_g_max"]),
                status=str(f["status"]),
                ki=ki,
                kp=kp,
                energy_j=s.get("energy_j"),
                v_rms_dev=s.get("v_rms_dev"),
                saturated_fraction=s.get("saturated_fraction") if has_coil else None,
                gap_min_ratio=s["gap_min"] / h0 if s.get("gap_min") is not None else None,
                gap_max_ratio=s["gap_max"] / h0 if s.get("gap_max") is not None else None,
                roughness_index=s.get("roughness_index"),
                sperling_wz=s.get("sperling_wz"),
                iso2631_awk_rms=s.get("iso2631_awk_rms"),
                guard_interventions=s.get("guard_interventions"),
            )
        )
    return rows


def _cell(x: Any) -> str:
    return "" if x is None else repr(float(x))


def _cells(method: str, r: Dict[str, Any]) -> Dict[str, str]:
    """The CSV text of each column of row ``r`` of ``method``: a_rst and the speed as ``%g``,
    floats by ``repr`` (shortest round trip), missing values empty."""
    cells = {
        "method": method,
        "condition": r["condition"],
        "a_rst": f"{r['a_rst']:g}",
        "speed_kmh": f"{r['speed_kmh']:g}",
        "kp": repr(r["kp"]),
        "ki": repr(r["ki"]),
        "a_v_max": repr(r["a_v_max"]),
        "a_g_max": repr(r["a_g_max"]),
        "status": r["status"],
        "seed": "" if r["seed"] is None else str(r["seed"]),
    }
    cells.update((c, _cell(r[c])) for c in EFFORT_COLUMNS)
    # The track quality (0 smooth, else the factor on Av); the roughness index is the
    # trainer's (a passage summary), and a policy's row needs the policy: no settings.
    cells["av_scale"] = f"{float(r.get('av_scale', 0.0 if r['seed'] is None else 1.0)):g}"
    cells["roughness_index"] = _cell(r.get("roughness_index"))
    cells["settings"] = ""
    return cells


def load_policy(policy: Path) -> Any:
    """The model saved by ``train`` in ``policy`` (SB3 or an RLlib checkpoint)."""
    meta = json.loads((policy / "experiment.json").read_text())
    if meta["algo"] in RLLIB_ALGOS:
        checkpoint = policy / "checkpoint"
        if not checkpoint.is_dir() and meta.get("checkpoint"):
            checkpoint = Path(meta["checkpoint"])
        return RLlibPolicy.load(checkpoint)
    return _algo_class(meta["algo"]).load(policy / "model", device="cpu")


def evaluate(args: argparse.Namespace) -> List[Dict[str, Any]]:
    """The benchmark rows of one trained policy: every case of ``--conditions`` at every a_rst
    of ``--a-rst-values``, written as the trainer's ``neuro_pi.csv`` rows."""
    policy = Path(args.policy)
    meta = json.loads((policy / "experiment.json").read_text())
    model = load_policy(policy)
    env_kwargs = dict(meta["env_kwargs"])
    method = meta.get("method", f"rl-{meta['algo']}")
    if getattr(args, "guard_off", False):
        # A policy trained with the guard under it, evaluated without: what the guard does for it.
        config = dict(env_kwargs.get("config") or {})
        if config.get("control.guard", "none") == "none":
            raise ValueError(f"--guard-off: {policy} was not trained with the guard (its config has no control.guard)")
        config["control.guard"] = "none"
        env_kwargs["config"] = config
        method += "-off"
    a_rsts = [float(a) for a in args.a_rst_values]
    t0 = time.perf_counter()
    rows: List[Dict[str, Any]] = []
    for case in graded_groups(evaluation_cases(args.conditions)):
        kwargs = case_env_kwargs(env_kwargs, case["config"])
        levels = case.get("levels")
        for r in evaluate_policy(
            model, kwargs, case["speeds"], a_rsts, deterministic=True, av_scales=levels
        ):
            rows.append(
                dict(
                    {"av_scale": case["av_scale"]},
                    **r,
                    method=method,
                    condition=case["condition"],
                    case=case["case"],
                    seed=case["seed"],
                )
            )
    elapsed = time.perf_counter() - t0
    out_csv = Path(args.out) if args.out else policy / "evaluation.csv"
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    with out_csv.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for r in rows:
            cells = _cells(method, r)
            w.writerow([cells[c] for c in CSV_COLUMNS])
    md = out_csv.with_suffix(".md")
    lines = [
        f"# {method}: {meta['timesteps']} training steps, seed {meta.get('seed')}, "
        f"trained on a_rst = {meta.get('a_rst')} m/s^2",
        "",
        "| case | a_rst | passages | ok | a_v_max <= a_rst | max a_v_max (ok) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name in args.conditions:
        for a in a_rsts:
            sel = [r for r in rows if r["case"] == name and r["a_rst"] == a]
            ok = [r for r in sel if r["status"] == "ok"]
            within = [r for r in ok if r["a_v_max"] <= a]
            top = max((r["a_v_max"] for r in ok), default=float("nan"))
            lines.append(f"| {name} | {a:g} | {len(sel)} | {len(ok)} | {len(within)} | {top:.4f} |")
    summary = (
        f"{method}: {len(rows)} passages in {elapsed:.1f} s, "
        f"{sum(r['status'] == 'ok' for r in rows)} ok, "
        f"{sum(r['status'] == 'ok' and r['a_v_max'] <= r['a_rst'] for r in rows)} within their a_rst"
    )
    lines += ["", summary, ""]
    md.write_text("\n".join(lines))
    print(summary)
    print(f"wrote {out_csv} and {md}")
    return rows


def graded_groups(cases: Sequence[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """``cases`` with the ``graded`` ones of one seed merged into one entry whose ``levels``
    are stepped in one vector env (the av_scale reset option) on the seed's configuration."""
    out: List[Dict[str, Any]] = []
    merged: Dict[Any, Dict[str, Any]] = {}
    for c in cases:
        if c["case"] != "graded":
            out.append(c)
            continue
        key = c["seed"]
        if key not in merged:
            config = {k: v for k, v in c["config"].items() if k != "irregularity.av_scale"}
            merged[key] = dict(c, config=config, levels=[])
            out.append(merged[key])
        merged[key]["levels"].append(c["av_scale"])
    return out


def read_rows(path: Path) -> List[Dict[str, str]]:
    with Path(path).open() as fh:
        return list(csv.DictReader(fh))


def share_meeting(rows: Sequence[Dict[str, str]], a_rst: float = DEFAULT_A_RST) -> float:
    """Share of the training speeds whose passage at ``a_rst`` is ok with a_v_max <= a_rst."""
    sel = [r for r in rows if r["condition"] == "training" and float(r["a_rst"]) == a_rst]
    good = [r for r in sel if r["status"] == "ok" and float(r["a_v_max"]) <= a_rst]
    return len(good) / len(sel) if sel else float("nan")


def a_v_max_at(rows: Sequence[Dict[str, str]], speed: float = 360.0, a_rst: float = DEFAULT_A_RST) -> float:
    """a_v_max of the smooth training passage at ``speed`` with ``a_rst``."""
    for r in rows:
        if (
            r["condition"] == "training"
            and float(r["speed_kmh"]) == speed
            and float(r["a_rst"]) == a_rst
        ):
            return float(r["a_v_max"])
    return float("nan")


def summary_table(folder: Path) -> str:
    """The Markdown table of ``folder/*-seed*.csv`` per method: mean and spread (min..max over
    seeds) of the share of training speeds meeting the default a_rst (0.10) and of a_v_max at
    360 km/h (smooth, the default a_rst)."""
    by_method: Dict[str, List[Tuple[int, List[Dict[str, str]]]]] = {}
    for path in sorted(Path(folder).glob("*-seed*.csv")):
        method, _, seed = path.stem.rpartition("-seed")
        by_method.setdefault(method, []).append((int(seed), read_rows(path)))
    lines = [
        f"| method | seeds | share of training speeds with a_v_max <= {DEFAULT_A_RST:.2f}: mean (min..max) "
        f"| a_v_max at 360 km/h, a_rst {DEFAULT_A_RST:.2f} (m/s^2): mean (min..max) |",
        "|---|---|---:|---:|",
    ]
    for method, runs in sorted(by_method.items()):
        runs.sort()
        shares = [share_meeting(rows) for _, rows in runs]
        peaks = [a_v_max_at(rows) for _, rows in runs]
        seeds = ",".join(str(s) for s, _ in runs)
        lines.append(
            f"| {method} | {seeds} | {np.mean(shares):.3f} ({min(shares):.3f}..{max(shares):.3f}) "
            f"| {np.mean(peaks):.4f} ({min(peaks):.4f}..{max(peaks):.4f}) |"
        )
    return "\n".join(lines) + "\n"
