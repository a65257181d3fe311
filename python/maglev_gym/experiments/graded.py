"""The graded-track RL benchmark's yardsticks, curves and goals (``results/rl/README.md``).

- :func:`baselines`: a search over constant actions of the action box (:data:`SEARCH_GRID`)
  on the trainer's graded cases. The **best constant** is chosen on the database seeds
  (``maglev_env::benchmark::GRADED_DATABASE_SEEDS``, 1-4): among the constants feasible on
  every database case (status ok, gap in (0.3, 1.7) h0), the one with the least mean
  a_v,max. It is then measured on the hold-out seeds (1001, 1002), where the **oracle schedule**
  (an oracle: it knows the case) takes, per case, the feasible constant with the least a_v,max.
  Both are also measured on a fixed sample of training-distribution episodes (the lines of
  the learning curves).
- :func:`learning_curves`: the PNG of mean episode return and mean a_v,max / a_rst against
  env steps per algorithm (mean and min..max over the training seeds), with both lines.
- :func:`goals`: the issue's goals on the graded hold-out rows of the policies.
"""

from __future__ import annotations

import csv
import itertools
import json
import warnings
from pathlib import Path
from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

from .. import _core
from .cases import AV_SCALE_LEVELS, CASES, PSD_AV

#: The constant actions searched, per law: each component's values (in its unit); every
#: combination is one constant. ``lqr``: q_a x q_h x lambda_c (60, the trainer's `graded` lqr
#: settings among them); ``ems``: Ki x lambda_c x beta (48).
SEARCH_GRID: Dict[str, List[List[float]]] = {
    "lqr": [[1e6, 1e7, 1e8, 1e9, 1e10], [1e5, 1e6, 1e7, 1e8], [20.0, 40.0, 100.0]],
    "ems": [[0.25, 0.56, 2.28, 10.0], [20.0, 40.0, 100.0], [0.0, 0.02, 0.05, 0.1]],
}
#: The database seeds (the best constant is chosen on them) and the hold-out seeds.
DATABASE_SEEDS: List[int] = list(_core.GRADED_DATABASE_SEEDS)
HOLDOUT_SEEDS: List[int] = list(_core.GRADED_SEEDS)
#: The gap band of feasibility (fractions of h0): ``maglev_env::GAP_BAND``, (0.3, 1.7).
GAP_BAND: Tuple[float, float] = tuple(_core.GAP_BAND)
#: Training-distribution episodes of the learning curves' lines, and their draw seed.
CURVE_EPISODES = 192
CURVE_SEED = 20261221


def constants(spec: Dict[str, Any]) -> List[Tuple[List[float], np.ndarray]]:
    """The searched constants of the env's law: (values, action) pairs."""
    grid = SEARCH_GRID[spec["law"]]
    out = []
    for values in itertools.product(*grid):
        # The env's own inverse of its action mapping (GainComponent::to_unit).
        action = np.array(_core.action_of_gains(spec["law"], list(values)), dtype=np.float32)
        out.append((list(values), action))
    return out


def feasible(row: Dict[str, Any]) -> bool:
    """Status ok and the gap inside :data:`GAP_BAND` throughout (``_core.is_feasible``)."""
    return _core.is_feasible(row["status"], row["gap_min_ratio"], row["gap_max_ratio"])


def _graded_passages(policy: Any, env_kwargs: Dict[str, Any], seeds: Sequence[int], a_rsts: Sequence[float]) -> List[Dict[str, Any]]:
    """``policy`` on every graded case of ``seeds`` at each a_rst: one row per passage with
    seed, av_scale, speed, a_rst and the outcome."""
    from .cases import case_env_kwargs
    from .evaluate import evaluate_policy

    speeds = CASES["graded"][0]
    rows = []
    for seed in seeds:
        config = {"irregularity.kind": "psd", "irregularity.seed": int(seed), "irregularity.av": PSD_AV}
        kwargs = case_env_kwargs(env_kwargs, config)
        for r in evaluate_policy(policy, kwargs, speeds, a_rsts, True, av_scales=AV_SCALE_LEVELS):
            rows.append(dict(r, seed=seed))
    return rows


def _curve_episodes(env_kwargs: Dict[str, Any], policy: Any) -> List[Dict[str, Any]]:
    """``policy`` on :data:`CURVE_EPISODES` training-distribution episodes (the env's own
    draws from :data:`CURVE_SEED`), with the training env's reward: return, a_v,max / a_rst
    and feasibility per episode, in draw order."""
    from gymnasium.vector import AutoresetMode

    from ..vector import MaglevVectorEnv
    from .evaluate import run_to_end

    n = CURVE_EPISODES
    venv = MaglevVectorEnv(n, autoreset_mode=AutoresetMode.DISABLED, **env_kwargs)
    obs, _ = venv.reset(seed=CURVE_SEED)
    keys = ("status", "a_v_max", "a_rst", "left_gap_band", "gap_excursion")
    ep = run_to_end(venv, policy, obs, keys)
    ret = ep.returns
    out = []
    for i in range(n):
        f = ep.final[i]
        e = f["gap_excursion"]  # the largest |h / h0 - 1| of the episode
        ok = not f["left_gap_band"] and _core.is_feasible(f["status"], 1.0 - e, 1.0 + e)
        out.append(dict(ret=float(ret[i]), ratio=float(f["a_v_max"] / f["a_rst"]), feasible=bool(ok)))
    return out


def baselines(env_kwargs: Dict[str, Any], out: Path, log: Any = print) -> Dict[str, Any]:
    """The search of constant actions (module doc); writes ``out`` (JSON) and returns it."""
    from .evaluate import ConstantPolicy
    from ..vector import MaglevVectorEnv

    spec = MaglevVectorEnv(1, **env_kwargs).core.spec
    cands = constants(spec)
    a_rst = [0.1]
    per: List[Dict[str, Any]] = []
    for j, (values, action) in enumerate(cands):
        policy = ConstantPolicy(action)
        db = _graded_passages(policy, env_kwargs, DATABASE_SEEDS, a_rst)
        ho = _graded_passages(policy, env_kwargs, HOLDOUT_SEEDS, a_rst)
        curve = _curve_episodes(env_kwargs, policy)
        per.append(dict(values=values, action=action.tolist(), database=db, holdout=ho, curve=curve))
        log(f"constant {j + 1}/{len(cands)} {values}: database feasible "
            f"{sum(map(feasible, db))}/{len(db)}, mean a_v_max {np.mean([r['a_v_max'] for r in db]):.4f}")
    ok = [c for c in per if all(map(feasible, c["database"]))]
    # The one feasibility-first chooser of constants (maglev_env::outcome::choose_constant):
    # the best constant only if some constant kept every database case.
    choice = _core.choose_constant([[(feasible(r), r["a_v_max"]) for r in c["database"]] for c in per])
    best = per[choice["index"]] if choice is not None and choice["infeasible"] == 0 else None
    key = lambda r: (r["seed"], r["av_scale"], r["speed_kmh"])  # noqa: E731
    cases = [key(r) for r in per[0]["holdout"]]
    oracle = []
    for i, k in enumerate(cases):
        options = [(c["holdout"][i]["a_v_max"], j) for j, c in enumerate(per) if feasible(c["holdout"][i])]
        a, j = min(options) if options else (float("nan"), -1)
        oracle.append(dict(seed=k[0], av_scale=k[1], speed_kmh=k[2], a_v_max=a, constant=j))
    curve_oracle = []
    for i in range(CURVE_EPISODES):
        options = [c["curve"][i] for c in per if c["curve"][i]["feasible"]]
        curve_oracle.append(
            dict(ret=max(o["ret"] for o in options), ratio=min(o["ratio"] for o in options))
            if options else dict(ret=float("nan"), ratio=float("nan"))
        )
    result = dict(
        law=spec["law"],
        search_grid=SEARCH_GRID[spec["law"]],
        constants=len(per),
        database_seeds=DATABASE_SEEDS,
        holdout_seeds=HOLDOUT_SEEDS,
        feasible_on_database=len(ok),
        best_constant=None if best is None else dict(
            values=best["values"], action=best["action"],
            database_mean_a_v_max=float(np.mean([r["a_v_max"] for r in best["database"]])),
            holdout=[dict(seed=r["seed"], av_scale=r["av_scale"], speed_kmh=r["speed_kmh"],
                          a_v_max=r["a_v_max"], feasible=feasible(r)) for r in best["holdout"]],
            curve_mean_return=float(np.mean([e["ret"] for e in best["curve"]])),
            curve_mean_ratio=float(np.mean([e["ratio"] for e in best["curve"]])),
        ),
        oracle_schedule=oracle,
        oracle_curve_mean_return=float(np.nanmean([e["ret"] for e in curve_oracle])),
        oracle_curve_mean_ratio=float(np.nanmean([e["ratio"] for e in curve_oracle])),
        constants_table=[
            dict(values=c["values"],
                 database_feasible=sum(map(feasible, c["database"])),
                 database_mean_a_v_max=float(np.mean([r["a_v_max"] for r in c["database"]])),
                 holdout_feasible=sum(map(feasible, c["holdout"])),
                 holdout_mean_a_v_max=float(np.mean([r["a_v_max"] for r in c["holdout"]])),
                 curve_mean_return=float(np.mean([e["ret"] for e in c["curve"]])))
            for c in per
        ],
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    return result


def _read_learning(path: Path) -> Dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return dict(
        t=np.array([float(r["timesteps"]) for r in rows]),
        ret=np.array([float(r["episode_return"]) for r in rows]),
        ratio=np.array([float(r["a_v_max"]) / float(r["a_rst"]) for r in rows]),
    )


def learning_curves(folder: Path, base: Dict[str, Any], png: Path, bins: int = 16) -> Dict[str, Any]:
    """The learning-curve PNG of ``folder/learning/<method>-seed<N>.csv``: per method, the mean
    episode return and the mean a_v,max / a_rst of the episodes finished in each of ``bins``
    spans of env steps (equal on a log axis), mean over seeds and min..max band; the best constant and the
    oracle schedule of ``base`` (:func:`baselines`) as horizontal lines. Returns the binned
    data (also written beside the PNG as JSON)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs: Dict[str, List[Dict[str, np.ndarray]]] = {}
    for path in sorted((folder / "learning").glob("*-seed*.csv")):
        method = path.stem.rpartition("-seed")[0]
        runs.setdefault(method, []).append(_read_learning(path))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    data: Dict[str, Any] = {}
    for method, seeds in sorted(runs.items()):
        top = max(s["t"].max() for s in seeds)
        # 2.5 decades: the first span also holds the first few episodes (mostly early failures).
        low = top / 300.0
        edges = np.geomspace(low, top * (1 + 1e-9), bins + 1)
        mids = np.sqrt(edges[1:] * edges[:-1])
        panel = {}
        for ax, key, name in ((axes[0], "ret", "mean episode return"), (axes[1], "ratio", "mean a_v,max / a_rst")):
            per_seed = []
            for s in seeds:
                idx = np.clip(np.digitize(s["t"], edges[1:-1]), 0, bins - 1)
                per_seed.append([float(np.mean(s[key][idx == b])) if np.any(idx == b) else np.nan for b in range(bins)])
            m = np.array(per_seed)
            with warnings.catch_warnings():
                # A span where no seed finished an episode stays empty (NaN), not drawn.
                warnings.simplefilter("ignore", RuntimeWarning)
                mean, lo, hi = np.nanmean(m, 0), np.nanmin(m, 0), np.nanmax(m, 0)
            line, = ax.plot(mids, mean, label=f"{method} ({len(seeds)} seeds)")
            ax.fill_between(mids, lo, hi, color=line.get_color(), alpha=0.2)
            ax.set_xlabel("env steps")
            ax.set_ylabel(name)
            panel[key] = dict(steps=mids.tolist(), mean=mean.tolist(), low=lo.tolist(), high=hi.tolist())
        data[method] = panel
    b = base.get("best_constant")
    for ax, key, okey in ((axes[0], "curve_mean_return", "oracle_curve_mean_return"), (axes[1], "curve_mean_ratio", "oracle_curve_mean_ratio")):
        if b is not None:
            ax.axhline(b[key], color="k", ls="--", label="best constant action")
        ax.axhline(base[okey], color="k", ls=":", label="oracle schedule (per episode)")
    axes[1].set_yscale("log")
    for ax in axes:
        # PPO and SAC budgets differ by 10x: both readable on a log axis of env steps.
        ax.set_xscale("log")
    axes[0].legend(fontsize=8)
    axes[0].set_title("Maglev graded track: return")
    axes[1].set_title("a_v,max / a_rst (every episode, failures included)")
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    png.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n")
    return data


def _policy_rows(folder: Path) -> Dict[str, List[Tuple[int, List[Dict[str, Any]]]]]:
    """The ``graded`` rows of every ``folder/<method>-seed<N>.csv``, per method and seed."""
    out: Dict[str, List[Tuple[int, List[Dict[str, Any]]]]] = {}
    for path in sorted(folder.glob("*-seed*.csv")):
        method, _, seed = path.stem.rpartition("-seed")
        with path.open() as fh:
            rows = [r for r in csv.DictReader(fh) if r.get("condition") == "graded"]
        if not rows:
            continue
        parsed = []
        for r in rows:
            num = lambda k: float(r[k]) if r.get(k) not in (None, "") else None  # noqa: E731
            parsed.append(dict(
                seed=int(r["seed"]), av_scale=num("av_scale"), speed_kmh=num("speed_kmh"),
                a_rst=num("a_rst"), status=r["status"], a_v_max=num("a_v_max"),
                gap_min_ratio=num("gap_min_ratio"), gap_max_ratio=num("gap_max_ratio"),
                guard_interventions=num("guard_interventions"),
            ))
        out.setdefault(method, []).append((int(seed), parsed))
    return out


def goals(folder: Path, base: Dict[str, Any]) -> Dict[str, Any]:
    """The issue's goals per policy method (every training seed pooled) on the graded hold-out
    rows, against the best constant action of the same box and the oracle schedule of
    ``base`` (:func:`baselines`)."""
    best = base.get("best_constant")
    levels = sorted({r["av_scale"] for r in base["oracle_schedule"]})
    oracle = {s: float(np.mean([r["a_v_max"] for r in base["oracle_schedule"] if r["av_scale"] == s])) for s in levels}
    const = None
    if best is not None:
        const = {s: float(np.mean([r["a_v_max"] for r in best["holdout"] if r["av_scale"] == s])) for s in levels}
    out: Dict[str, Any] = dict(levels=levels, oracle=oracle, best_constant=const, methods={})
    for method, seeds in _policy_rows(folder).items():
        rows = [r for _, rs in seeds for r in rs]
        bad = [r for r in rows if not feasible(r)]
        per_level = {s: float(np.mean([r["a_v_max"] for r in rows if r["av_scale"] == s])) for s in levels}
        bad_level = {s: sum(not feasible(r) for r in rows if r["av_scale"] == s) for s in levels}
        per_seed = {seed: float(np.mean([r["a_v_max"] for r in rs])) for seed, rs in seeds}
        m: Dict[str, Any] = dict(
            seeds=sorted(per_seed), passages=len(rows), infeasible=len(bad),
            infeasible_cases=[(r["seed"], r["av_scale"], r["speed_kmh"], r["a_rst"], r["status"]) for r in bad][:20],
            per_level=per_level, infeasible_per_level=bad_level, per_seed_mean=per_seed,
        )
        guard = [r["guard_interventions"] for r in rows if r["guard_interventions"] is not None]
        # The guard's mean share of the vehicle-steps (None where the rows do not record it).
        m["guard_interventions"] = float(np.mean(guard)) if guard else None
        if const is not None:
            good = [s for s in levels if s <= 0.03]
            m["ratio_to_best_constant"] = {s: per_level[s] / const[s] for s in levels}
            m["ratio_good_track"] = float(np.mean([per_level[s] for s in good]) / np.mean([const[s] for s in good]))
        m["at_or_below_oracle"] = [s for s in levels if per_level[s] <= oracle[s]]
        m["goal_feasible"] = len(bad) == 0
        m["goal_good_track"] = const is not None and m["ratio_good_track"] <= 0.6 and all(
            m["ratio_to_best_constant"][s] <= 1.0 for s in levels
        )
        m["goal_oracle"] = bool(m["at_or_below_oracle"])
        out["methods"][method] = m
    return out


def graded_summary(folder: Path) -> str:
    """The graded-track tables and goals of ``folder`` (Markdown), and its learning-curve PNG
    (``folder/learning_curves.png``)."""
    base = json.loads((folder / "graded_baselines.json").read_text())
    curves = learning_curves(folder, base, folder / "learning_curves.png") if (folder / "learning").is_dir() else {}
    g = goals(folder, base)
    (folder / "graded_goals.json").write_text(json.dumps(g, indent=1) + "\n")
    levels = g["levels"]
    head = "| method | " + " | ".join(f"av_scale {s:g}" for s in levels) + " | infeasible | guard's share of steps |"
    lines = ["", "Graded track, hold-out seeds " + ", ".join(map(str, base["holdout_seeds"]))
             + ": mean a_v,max (m/s^2) per level over every passage (11 speeds x 2 seeds; the policies also "
             "x 4 a_rst and x their 3 training seeds), and in brackets the passages that lost levitation "
             "or left the band (0.3, 1.7) h0: a level with any is failed, whatever its mean",
             "", head, "|---|" + "---:|" * (len(levels) + 2)]
    b = base.get("best_constant")
    if g["best_constant"] is not None:
        nb = sum(not r["feasible"] for r in b["holdout"])
        nbl = {s: sum(not r["feasible"] for r in b["holdout"] if r["av_scale"] == s) for s in levels}
        lines.append(f"| best constant action (q_a, q_h, lambda_c) = {tuple(b['values'])} (chosen on seeds "
                     f"{', '.join(map(str, base['database_seeds']))}) | "
                     + " | ".join(f"{g['best_constant'][s]:.4f} ({nbl[s]})" for s in levels) + f" | {nb} of {len(b['holdout'])} | |")
    lines.append(f"| oracle schedule (per case the best feasible of the {base['constants']} constants; an oracle) | "
                 + " | ".join(f"{g['oracle'][s]:.4f} (0)" for s in levels) + " | 0 | |")
    for method, m in sorted(g["methods"].items()):
        lines.append(f"| {method} (seeds {','.join(map(str, m['seeds']))}) | "
                     + " | ".join(f"{m['per_level'][s]:.4f} ({m['infeasible_per_level'][s]})" for s in levels)
                     + f" | {m['infeasible']} of {m['passages']} | "
                     + ("" if m["guard_interventions"] is None else f"{m['guard_interventions']:.5f}") + " |")
    lines += ["", "Goals (each policy method pooled over its training seeds):", ""]
    for method, m in sorted(g["methods"].items()):
        spread = ", ".join(f"seed {k}: {v:.4f}" for k, v in sorted(m["per_seed_mean"].items()))
        ratio = m.get("ratio_good_track")
        worst = max(m.get("ratio_to_best_constant", {0: float("nan")}).values())
        lines += [
            f"- {method}: zero infeasible: {'met' if m['goal_feasible'] else 'not met'} ({m['infeasible']} of {m['passages']});"
            f" a_v,max on levels <= 0.03 at most 0.6x the best constant and never above it: "
            f"{'met' if m['goal_good_track'] else 'not met'} ({ratio if ratio is None else round(ratio, 3)}x; worst level {worst:.3f}x);"
            f" at or below the oracle schedule on a level: {'met' if m['goal_oracle'] else 'not met'} ({m['at_or_below_oracle'] or 'none'});"
            f" spread over training seeds (mean a_v,max): {spread}.",
        ]
    if curves:
        lines += ["", "Learning curves: `learning_curves.png` (binned data in `learning_curves.json`)."]
    text = "\n".join(lines) + "\n"
    if (folder / "graded_confirm.json").exists():
        text += confirm_table(json.loads((folder / "graded_confirm.json").read_text()))
    return text


#: Seeds of the confirmation (never used for choosing anything: not the database's, not the
#: hold-out's on which the reward and the budgets were looked at).
CONFIRM_SEEDS: List[int] = [2001, 2002]


def confirm(policies: Sequence[Path], base: Dict[str, Any], out: Path, log: Any = print) -> Dict[str, Any]:
    """The trained ``policies`` (folders written by ``train``), the best constant of ``base``
    and the oracle schedule over :data:`SEARCH_GRID`, on the graded cases of
    :data:`CONFIRM_SEEDS` (at the benchmark's four a_rst for the policies): per level the mean
    a_v,max and the infeasible passages. Writes ``out`` (JSON) and returns it."""
    from .. import GRADED
    from .cases import EVALUATION_A_RST
    from .evaluate import ConstantPolicy, load_policy
    from ..vector import MaglevVectorEnv

    kwargs = dict(GRADED, law=base["law"])
    spec = MaglevVectorEnv(1, **kwargs).core.spec
    levels = list(AV_SCALE_LEVELS)

    def per_level(rows: List[Dict[str, Any]]) -> Dict[str, Any]:
        return dict(
            mean=[float(np.mean([r["a_v_max"] for r in rows if r["av_scale"] == s])) for s in levels],
            infeasible=[sum(not feasible(r) for r in rows if r["av_scale"] == s) for s in levels],
            passages=len(rows),
        )

    grid = []
    for values, action in constants(spec):
        grid.append(_graded_passages(ConstantPolicy(action), kwargs, CONFIRM_SEEDS, [0.1]))
    result: Dict[str, Any] = dict(seeds=CONFIRM_SEEDS, levels=levels, methods={})
    b = base.get("best_constant")
    if b is not None:
        rows = _graded_passages(ConstantPolicy(b["action"]), kwargs, CONFIRM_SEEDS, [0.1])
        result["best_constant"] = per_level(rows)
    oracle = []
    for i, r in enumerate(grid[0]):
        options = [g[i]["a_v_max"] for g in grid if feasible(g[i])]
        oracle.append(dict(r, a_v_max=min(options) if options else float("nan"), status="ok" if options else "none"))
    result["oracle_schedule"] = dict(
        mean=[float(np.nanmean([r["a_v_max"] for r in oracle if r["av_scale"] == s])) for s in levels],
        cases_without_a_feasible_constant=sum(r["status"] == "none" for r in oracle),
    )
    for policy in policies:
        meta = json.loads((Path(policy) / "experiment.json").read_text())
        model = load_policy(Path(policy))
        rows = _graded_passages(model, dict(meta["env_kwargs"]), CONFIRM_SEEDS, EVALUATION_A_RST)
        result["methods"].setdefault(meta["method"], {})[str(meta["seed"])] = per_level(rows)
        log(f"confirmed {policy}")
    out.write_text(json.dumps(result, indent=1) + "\n")
    return result


def confirm_table(c: Dict[str, Any]) -> str:
    """The Markdown table of :func:`confirm`'s result."""
    levels = c["levels"]
    lines = ["", f"Confirmation on seeds {', '.join(map(str, c['seeds']))} (never used to choose anything): "
             "mean a_v,max (m/s^2) per level, infeasible passages in brackets", "",
             "| method | " + " | ".join(f"av_scale {s:g}" for s in levels) + " |",
             "|---|" + "---:|" * len(levels)]
    cell = lambda m, j: f"{m['mean'][j]:.4f} ({m['infeasible'][j]})"  # noqa: E731
    if "best_constant" in c:
        lines.append("| best constant action | " + " | ".join(cell(c["best_constant"], j) for j in range(len(levels))) + " |")
    o = c["oracle_schedule"]
    lines.append("| oracle schedule (an oracle) | " + " | ".join(f"{o['mean'][j]:.4f}" for j in range(len(levels))) + " |")
    for method, seeds in sorted(c["methods"].items()):
        pooled = dict(
            mean=[float(np.mean([s["mean"][j] for s in seeds.values()])) for j in range(len(levels))],
            infeasible=[sum(s["infeasible"][j] for s in seeds.values()) for j in range(len(levels))],
        )
        lines.append(f"| {method} (seeds {','.join(sorted(seeds))}) | " + " | ".join(cell(pooled, j) for j in range(len(levels))) + " |")
    return "\n".join(lines) + "\n"
