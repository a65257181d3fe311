"""The line task's benchmark (``MaglevLine-v0``, ``results/rl/README.md``, issue 34).

Trained policies and the best constant of the task's action box, all with the gap guard (the
task's ``control.guard = "band"``), on the line study's lines (``trainer line``,
``docs/studies.md`` 5): 20 spans whose quality changes at the piers, one line per seed, at
:data:`LINE_SPEEDS`. The **best constant** is chosen on the tuning lines
(:data:`LINE_TUNING_SEEDS`: among the constants of :data:`SEARCH_GRID` the fewest infeasible,
then the least mean a_v,max, ``maglev_env::outcome::choose_constant``) and measured on the
hold-out and confirmation lines, never tuned on. Beside them, from ``results/line/schedule.csv``
(the trainer, without the guard): the study's per-span schedule and its best per-passage choice
(a hindsight oracle) on the same lines. A passage that leaves the band or loses levitation is
counted as infeasible, never averaged: the mean a_v,max of two methods is over the passages both
kept in the band.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .. import LINE, _core
from .cases import case_env_kwargs
from .evaluate import ConstantPolicy, evaluate_policy, load_policy
from .graded import constants, feasible

#: The line study's speeds (km/h) and lines (``maglev_env::benchmark``).
LINE_SPEEDS: List[float] = list(_core.LINE_SPEEDS)
LINE_TUNING_SEEDS: List[int] = list(_core.LINE_TUNING_SEEDS)
LINE_HOLDOUT_SEEDS: List[int] = list(_core.LINE_HOLDOUT_SEEDS)
LINE_CONFIRMATION_SEEDS: List[int] = list(_core.LINE_CONFIRMATION_SEEDS)
#: The a_rst of the evaluation (m/s^2): the line study's.
LINE_A_RST = 0.05
#: The parts of the evaluation: name -> seeds.
PARTS: Dict[str, List[int]] = {"holdout": LINE_HOLDOUT_SEEDS, "confirmation": LINE_CONFIRMATION_SEEDS}


def line_env_kwargs(env_kwargs: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """The task's env keywords (``maglev_gym.LINE`` unless given), as the policies trained."""
    kwargs = dict(LINE if env_kwargs is None else env_kwargs)
    kwargs["config"] = dict(kwargs.get("config") or {})
    return kwargs


def line_passages(policy: Any, env_kwargs: Dict[str, Any], seeds: Sequence[int]) -> List[Dict[str, Any]]:
    """``policy`` on the line of every seed at every speed: one row per passage (seed, speed,
    status, a_v_max, gap ratios, guard_interventions). The line of seed s is the trainer's
    (``irregularity.seed`` s, the printed Av graded by the seeded Markov chain)."""
    rows = []
    for seed in seeds:
        config = {"irregularity.kind": "psd", "irregularity.seed": int(seed), "irregularity.av_scale": 1.0}
        kwargs = case_env_kwargs(env_kwargs, config)
        for r in evaluate_policy(policy, kwargs, LINE_SPEEDS, [LINE_A_RST], True):
            rows.append(dict(r, seed=int(seed)))
    return rows


def best_constant(env_kwargs: Dict[str, Any], log: Any = print) -> Dict[str, Any]:
    """The best constant of the task's box with its guard, chosen on the tuning lines."""
    from ..vector import MaglevVectorEnv

    spec = MaglevVectorEnv(1, **env_kwargs).core.spec
    cands = constants(spec)
    tuned = []
    for i, (values, action) in enumerate(cands):
        tuned.append(line_passages(ConstantPolicy(action), env_kwargs, LINE_TUNING_SEEDS))
        if (i + 1) % 10 == 0:
            log(f"line: best constant, {i + 1} of {len(cands)} constants on the tuning lines")
    choice = _core.choose_constant([[(feasible(r), r["a_v_max"]) for r in rows] for rows in tuned])
    values, action = cands[choice["index"]]
    return dict(values=values, action=[float(a) for a in action], tuning_infeasible=choice["infeasible"])


def _trainer_rows(schedule_csv: Path) -> List[Dict[str, Any]]:
    with schedule_csv.open() as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k in ("speed_kmh", "a_v_max", "gap_min_ratio", "gap_max_ratio"):
            r[k] = float(r[k])
        r["seed"] = int(r["seed"])
    return rows


def trainer_methods(schedule_csv: Path, schedule: str) -> Dict[str, Dict[str, List[Dict[str, Any]]]]:
    """The study's per-span schedule (method ``schedule``) and best per-passage choice, per part,
    from the trainer's ``schedule.csv``."""
    rows = _trainer_rows(schedule_csv)
    out: Dict[str, Dict[str, List[Dict[str, Any]]]] = {}
    for part, seeds in PARTS.items():
        sched, per_passage = [], []
        for seed in seeds:
            for v in LINE_SPEEDS:
                here = [r for r in rows if r["part"] == part and r["seed"] == seed and r["speed_kmh"] == v]
                s = [r for r in here if r["method"] == schedule]
                if not s:
                    raise ValueError(f"{schedule_csv}: no {schedule!r} row for {part} line {seed} at {v} km/h")
                sched.append(dict(s[0], seed=seed))
                consts = [r for r in here if r["method"] == "constant"]
                ok = [r for r in consts if feasible(r)]
                best = min(ok, key=lambda r: r["a_v_max"]) if ok else consts[0]
                per_passage.append(dict(best, seed=seed))
        out.setdefault(f"trainer: {schedule} (per-span schedule, no guard)", {})[part] = sched
        out.setdefault("trainer: best per-passage choice (hindsight oracle, no guard)", {})[part] = per_passage
    return out


def _summary(rows: List[Dict[str, Any]], ref: List[Dict[str, Any]]) -> Dict[str, Any]:
    bad = sum(not feasible(r) for r in rows)
    meets = sum(feasible(r) and r["a_v_max"] <= LINE_A_RST for r in rows)
    both = [(a["a_v_max"], b["a_v_max"]) for a, b in zip(rows, ref) if feasible(a) and feasible(b)]
    mean = sum(a for a, _ in both) / max(len(both), 1)
    mean_ref = sum(b for _, b in both) / max(len(both), 1)
    guard = [r.get("guard_interventions") for r in rows if r.get("guard_interventions") is not None]
    return dict(
        infeasible=bad,
        meets=meets,
        mean_a_v_max=mean,
        ratio=mean / mean_ref if mean_ref > 0 else float("nan"),
        guard_interventions=sum(guard) / len(guard) if guard else None,
    )


def benchmark(
    policies: Sequence[Path],
    schedule_csv: Path,
    out: Path,
    schedule: str = "window lqr",
    log: Any = print,
) -> Dict[str, Any]:
    """Every method on the hold-out and confirmation lines; writes ``out`` (JSON) and the
    Markdown beside it, returns the JSON."""
    methods: Dict[str, Dict[str, List[Dict[str, Any]]]] = {}
    base = None
    for policy in policies:
        policy = Path(policy)
        meta = json.loads((policy / "experiment.json").read_text())
        kwargs = line_env_kwargs(meta["env_kwargs"])
        base = base or kwargs
        model = load_policy(policy)
        methods[f"{policy.name} (guard)"] = {p: line_passages(model, kwargs, s) for p, s in PARTS.items()}
        log(f"line: evaluated {policy.name}")
    base = base or line_env_kwargs()
    const = best_constant(base, log)
    policy = ConstantPolicy(const["action"])
    name = "best constant of the box, guard (`lqr` " + " / ".join(f"{v:g}" for v in const["values"]) + ")"
    methods[name] = {p: line_passages(policy, base, s) for p, s in PARTS.items()}
    methods.update(trainer_methods(schedule_csv, schedule))
    sched_key = next(k for k in methods if k.startswith(f"trainer: {schedule}"))
    result: Dict[str, Any] = dict(best_constant=const, schedule=schedule, parts={})
    for part in PARTS:
        ref = methods[sched_key][part]
        result["parts"][part] = {m: dict(_summary(rows[part], ref), rows=rows[part]) for m, rows in methods.items()}
    # The goal (issue 34): a policy at or below the per-span schedule's mean a_v,max on at least
    # one quality mix (a hold-out line), zero infeasible hold-out passages with the guard.
    goals = []
    for m in methods:
        if m.startswith("trainer:") or m.startswith("best constant"):
            continue
        rows = result["parts"]["holdout"][m]["rows"]
        ref = methods[sched_key]["holdout"]
        per_line = {}
        for seed in LINE_HOLDOUT_SEEDS:
            mine = [r for r in rows if r["seed"] == seed]
            theirs = [r for r in ref if r["seed"] == seed]
            per_line[seed] = _summary(mine, theirs)["ratio"]
        bad = result["parts"]["holdout"][m]["infeasible"]
        met = bad == 0 and any(r <= 1.0 for r in per_line.values())
        goals.append(dict(method=m, per_line=per_line, infeasible=bad, met=met))
    result["goals"] = goals
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1, default=float))
    out.with_suffix(".md").write_text(line_table(result))
    return result


def line_table(result: Dict[str, Any]) -> str:
    """The Markdown of :func:`benchmark`'s result: a section of the trainer's report (its
    heading, what was run, the tables and the goal)."""
    const = result["best_constant"]
    lines = [
        "## MaglevLine-v0: RL on a line of spans",
        "",
        "Trained policies (`python -m maglev_gym.experiments train --task line`; the gap guard runs "
        "under them) and the best constant of the task's action box (the `lqr` gain vector "
        + " / ".join(f"{v:g}" for v in const["values"])
        + f", searched with the guard on the tuning lines {', '.join(map(str, LINE_TUNING_SEEDS))}) on "
        "the line study's hold-out and confirmation lines (20 spans of changing quality, "
        f"{len(LINE_SPEEDS)} speeds), beside the study's per-span schedule and its best per-passage "
        "choice (a hindsight oracle), which the trainer ran without the guard. Made by "
        "`bash scripts/rl-line-benchmark.sh` (`results/rl/line.json`).",
        "",
    ]
    for part, methods in result["parts"].items():
        n = len(next(iter(methods.values()))["rows"])
        lines += [
            f"**{part} lines** ({n} passages a method; a_rst {LINE_A_RST}; ratios against "
            f"`{result['schedule']}` on the passages both kept in the band):",
            "",
            "| method | infeasible | meeting a_rst | mean a_v,max (m/s^2) | vs the per-span schedule | guard's share of steps |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for m, s in methods.items():
            g = "" if s["guard_interventions"] is None else f"{s['guard_interventions']:.4f}"
            lines.append(
                f"| {m} | {s['infeasible']} | {s['meets']} | {s['mean_a_v_max']:.4f} | {s['ratio']:.2f}x | {g} |"
            )
        lines.append("")
    for g in result["goals"]:
        per = ", ".join(f"line {s}: {r:.2f}x" for s, r in g["per_line"].items())
        verdict = "met" if g["met"] else "not met"
        lines.append(
            f"- goal (at or below the per-span schedule on at least one hold-out line, zero infeasible): "
            f"{g['method']}: {per}; {g['infeasible']} infeasible: **{verdict}**"
        )
    return "\n".join(lines) + "\n"
