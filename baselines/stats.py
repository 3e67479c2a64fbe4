"""Normalised scores, rliable statistics, the headline table and the figures.

The score of an episode is ``1 - misalignment / nominal misalignment`` (mean roll
misalignment over primitive 3), the nominal run being the same env, tilt and seed.
A run's score on a tilt is the mean over its evaluation episodes; the rliable matrices
are runs (training seeds) x tasks (tilts). Every statistic is rliable's:
``rliable.metrics.aggregate_iqm`` and ``probability_of_improvement``,
``rliable.library.score_distributions`` (the performance profile), and their
stratified-bootstrap 95 % percentile CIs from ``rliable.library.get_interval_estimates``
(runs resampled with replacement within each task), so there is no bootstrap of our own.

Seeding: rliable 1.2's ``StratifiedBootstrap.update_indices`` draws its resampling
indices from NumPy's *global* RNG (``np.random.choice``), whatever ``random_state`` is
passed (that only seeds arch's own draws). So every call runs inside
:func:`seeded_global_rng`, which seeds the global RNG and restores its previous state
afterwards: ``results.json`` is reproducible and no caller's global RNG stream moves.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .registry import METHODS

__all__ = ["aggregate", "format_table", "plot_curves", "plot_profiles"]

FULL_ENV = "asm_envs/TiltBoardScraping-v0"
TAUS = np.linspace(-1.0, 1.0, 41)


def _nominal(docs: list[dict]) -> dict[tuple[str, float, int], float]:
    ref = {}
    for d in docs:
        if d.get("kind") == "nominal":
            for r in d["records"]:
                ref[(d["env_id"], float(r["tilt_deg"]), int(r["seed"]))] = \
                    float(r["misalignment_p3_mean_deg"])
    return ref


def score(ref: dict, env_id: str, tilt: float, seed: int, mis: float) -> float:
    """``1 - mis / nominal`` at (env, tilt, seed); NaN without a reference."""
    nom = ref.get((env_id, float(tilt), int(seed)))
    if nom is None or not math.isfinite(nom) or nom == 0:
        return math.nan
    return 1.0 - float(mis) / nom


def _matrix(runs: list[dict], ref: dict, tilts: list[float]) -> np.ndarray | None:
    """(seeds, tilts) scores of a method's runs on ``tilts`` (None if no cell)."""
    cells: dict[tuple[int, float], list[float]] = defaultdict(list)
    for d in runs:
        for r in d["records"]:
            t = float(r["tilt_deg"])
            if t in tilts:
                cells[(int(d["seed"]), t)].append(
                    score(ref, d["env_id"], t, r["seed"], r["misalignment_p3_mean_deg"]))
    if not cells:
        return None
    seeds = sorted({s for s, _ in cells})
    ts = [t for t in tilts if any((s, t) in cells for s in seeds)]
    m = np.full((len(seeds), len(ts)), np.nan)
    for i, s in enumerate(seeds):
        for j, t in enumerate(ts):
            if (s, t) in cells:
                m[i, j] = float(np.mean(cells[(s, t)]))
    return m


@contextlib.contextmanager
def seeded_global_rng(seed: int) -> Iterator[np.random.RandomState]:
    """NumPy's global RNG seeded with ``seed`` inside the block, restored afterwards.

    Also silences arch's ``FutureWarning`` about the ``random_state=`` that rliable
    passes. Yields a ``RandomState(seed)`` for rliable's ``random_state`` argument.
    """
    state = np.random.get_state()  # noqa: NPY002  (rliable draws from the global RNG)
    np.random.seed(int(seed))  # noqa: NPY002
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            yield np.random.RandomState(int(seed))
    finally:
        np.random.set_state(state)  # noqa: NPY002


def interval(data: tuple[np.ndarray, ...], func: Any, reps: int, seed: int = 0
             ) -> tuple[float, float, float]:
    """Point estimate and stratified-bootstrap 95 % percentile CI of ``func(*data)``.

    ``rliable.library.get_interval_estimates`` under :func:`seeded_global_rng`.

    Parameters
    ----------
    data : tuple of ndarray, each (runs, tasks)
        One matrix (an aggregate) or two (a comparison, e.g. the probability of
        improvement), bootstrapped independently.
    func : callable
        Aggregate returning a scalar (or a length-1 array).
    reps : int
        Bootstrap replications.
    seed : int

    Returns
    -------
    (point, low, high) : tuple of float
    """
    from rliable import library as rly

    arg: Any = data[0] if len(data) == 1 else list(data)
    f = (lambda x: np.atleast_1d(func(x))) if len(data) == 1 else \
        (lambda *xs: np.atleast_1d(func(*xs)))
    with seeded_global_rng(seed) as rs:
        point, ci = rly.get_interval_estimates({"k": arg}, f, reps=int(reps), random_state=rs)
    p = np.asarray(point["k"]).reshape(-1)
    c = np.asarray(ci["k"]).reshape(2, -1)
    return float(p[0]), float(c[0, 0]), float(c[1, 0])


def profile(mat: np.ndarray, reps: int, seed: int = 0) -> dict[str, list[float]]:
    """rliable's performance profile (score distribution) at :data:`TAUS`, with 95 % CIs.

    Parameters
    ----------
    mat : ndarray, shape (runs, tasks)
    reps : int
        Bootstrap replications.
    seed : int

    Returns
    -------
    dict
        ``fraction`` (of runs x tasks with score > tau), ``ci_low``, ``ci_high``.
    """
    from rliable import library as rly

    with seeded_global_rng(seed) as rs:
        point, ci = rly.get_interval_estimates(
            {"k": mat}, lambda x: rly.score_distributions(x, TAUS), reps=int(reps),
            random_state=rs)
    c = np.asarray(ci["k"]).reshape(2, -1)
    return {"fraction": np.asarray(point["k"]).reshape(-1).tolist(),
            "ci_low": c[0].tolist(), "ci_high": c[1].tolist()}


def _iqm_ci(mat: np.ndarray, reps: int) -> dict[str, float]:
    from rliable import metrics

    p, lo, hi = interval((mat,), metrics.aggregate_iqm, reps)
    return {"iqm": p, "ci_low": lo, "ci_high": hi, "runs": int(mat.shape[0]),
            "tasks": int(mat.shape[1])}


def _curve_scores(d: dict, ref: dict) -> list[dict[str, Any]]:
    out = []
    for pt in d.get("curve", []):
        s = [score(ref, d["env_id"], r["tilt_deg"], r["seed"], r["misalignment_p3_mean_deg"])
             for r in pt["records"]]
        mis = [r["misalignment_p3_mean_deg"] for r in pt["records"]]
        out.append({"episodes": pt["episodes"], "steps": pt["steps"],
                    "score": float(np.mean(s)) if s else math.nan,
                    "misalignment_deg": float(np.mean(mis)) if mis else math.nan,
                    "tilts": sorted({float(r["tilt_deg"]) for r in pt["records"]}),
                    "seeds": sorted({int(r["seed"]) for r in pt["records"]})})
    return out


def _pmnn_score(pmnn_runs: list[dict], ref: dict, tilts: list[float], seeds: list[int]
                ) -> float:
    s = [score(ref, d["env_id"], r["tilt_deg"], r["seed"], r["misalignment_p3_mean_deg"])
         for d in pmnn_runs for r in d["records"]
         if float(r["tilt_deg"]) in tilts and int(r["seed"]) in seeds]
    return float(np.mean(s)) if s else math.nan


def aggregate(docs: list[dict], *, trained: list[float], unseen: list[float],
              reps: int = 2000) -> dict[str, Any]:
    """The benchmark's statistics from its unit results.

    Parameters
    ----------
    docs : list of dict
        Unit results (:func:`baselines.benchmark.run_benchmark`).
    trained, unseen : list of float
        Tilt groups [deg].
    reps : int
        Bootstrap replications.

    Returns
    -------
    dict
        ``methods`` (per method: episodes, IQM on trained / unseen with CIs, success
        rate, episodes to match the PMNN, wall time, curves, scores), ``probability_of_
        improvement`` over the PMNN, ``performance_profile``, ``targets``, ``speed``.
    """
    from rliable import metrics

    ref = _nominal(docs)
    runs: dict[str, list[dict]] = defaultdict(list)
    for d in docs:
        if d.get("kind") == "run":
            runs[d["method"]].append(d)
    pmnn_runs = runs.get("pmnn", [])
    out: dict[str, Any] = {"methods": {}, "probability_of_improvement": {},
                           "performance_profile": {"taus": TAUS.tolist()}}
    all_tilts = [*trained, *unseen]
    for name in [m for m in METHODS if m in runs]:
        rs = sorted(runs[name], key=lambda d: (d["seed"], d["tilt_deg"] or 0.0))
        entry: dict[str, Any] = {"kind": METHODS[name].kind, "env_id": rs[0]["env_id"],
                                 "runs": len(rs)}
        entry["episodes_per_run"] = float(np.mean([d["episodes"] for d in rs]))
        entry["steps_per_run"] = float(np.mean([d["steps"] for d in rs]))
        entry["episodes_total"] = int(sum(d["episodes"] for d in rs))
        recs = [r for d in rs for r in d["records"]]
        entry["success_rate"] = float(np.mean([r["success"] for r in recs]))
        entry["misalignment_mean_deg"] = float(np.mean(
            [r["misalignment_p3_mean_deg"] for r in recs]))
        entry["wall_time_s"] = float(sum(d["wall_time_s"] for d in rs))
        for group, tilts in (("trained", trained), ("unseen", unseen)):
            mat = _matrix(rs, ref, tilts)
            entry[group] = None if mat is None else {**_iqm_ci(mat, reps),
                                                     "scores": mat.tolist()}
        mat_all = _matrix(rs, ref, all_tilts)
        if mat_all is not None:
            out["performance_profile"][name] = profile(mat_all, reps)
        # learning curves and episodes to match the PMNN on the same tilts and seeds
        curves, reached = [], []
        for d in rs:
            cs = _curve_scores(d, ref)
            if not cs:
                continue
            target = _pmnn_score(pmnn_runs, ref, cs[0]["tilts"], cs[0]["seeds"])
            hit = next((c["episodes"] for c in cs if c["score"] >= target), None)
            reached.append(hit)
            curves.append({"seed": d["seed"], "tilt_deg": d["tilt_deg"], "points": cs,
                           "pmnn_score": target})
        entry["curves"] = curves
        if reached:
            ok = [h for h in reached if h is not None]
            entry["episodes_to_match_pmnn"] = {
                "reached": len(ok), "runs": len(reached),
                "median": float(np.median(ok)) if ok else None}
        out["methods"][name] = entry
    # probability of improvement over the PMNN on the tilts both were evaluated at
    for name in out["methods"]:
        if name == "pmnn" or not pmnn_runs:
            continue
        tilts = sorted({float(r["tilt_deg"]) for d in runs[name] for r in d["records"]})
        x, y = _matrix(runs[name], ref, tilts), _matrix(pmnn_runs, ref, tilts)
        if x is None or y is None or x.shape[1] != y.shape[1]:
            continue
        p, lo, hi = interval((x, y), metrics.probability_of_improvement, reps)
        out["probability_of_improvement"][name] = {"p": p, "ci_low": lo, "ci_high": hi,
                                                   "tilts": tilts}
    out["targets"] = _targets(out["methods"])
    out["bootstrap"] = ("rliable.library.get_interval_estimates (stratified, percentile; "
                        "global RNG seeded 0, see baselines.stats)")
    speed = [d for d in docs if d.get("kind") == "speed"]
    out["speed"] = speed[0]["speed"] if speed else None
    return out


def _targets(methods: dict[str, Any], budget: int = 100) -> dict[str, Any]:
    """Fine-tuning targets per fine-tuner and tilt, from the learning curves.

    Per run: the start (episode 0, the PMNN), the best curve point within ``budget``
    episodes (``cut``: a selection over the curve's evaluations, so optimistic), the
    last curve point within ``budget`` (``final_cut``: the policy the run ends with),
    and the worst point relative to the start (``worst_vs_start``, the collapse check).
    Per tilt: the means of the per-run cuts, the cuts of the mean misalignments
    (``cut_of_mean``, ``final_cut_of_mean``: the issue's "cuts the mean misalignment")
    and the largest ``worst_vs_start``.
    """
    out: dict[str, Any] = {}
    for name, e in methods.items():
        if e["kind"] != "finetune":
            continue
        per_tilt: dict[str, list] = defaultdict(list)
        for c in e["curves"]:
            pts = c["points"]
            if not pts or pts[0]["episodes"] != 0:
                continue
            start = pts[0]["misalignment_deg"]
            within = [p for p in pts if p["episodes"] <= budget]
            best = min(p["misalignment_deg"] for p in within)
            worst = max(p["misalignment_deg"] for p in pts)
            final = within[-1]
            per_tilt[f"{c['tilt_deg']:g}"].append({
                "seed": c["seed"], "pmnn_misalignment_deg": start,
                "best_misalignment_deg": best, "cut": 1.0 - best / start,
                "final_episodes": final["episodes"],
                "final_misalignment_deg": final["misalignment_deg"],
                "final_cut": 1.0 - final["misalignment_deg"] / start,
                "worst_vs_start": worst / start - 1.0})
        out[name] = {t: {"runs": v, "mean_cut": float(np.mean([x["cut"] for x in v])),
                         "mean_final_cut": float(np.mean([x["final_cut"] for x in v])),
                         "cut_of_mean": 1.0 - float(np.mean([x["best_misalignment_deg"]
                                                             for x in v]))
                         / float(np.mean([x["pmnn_misalignment_deg"] for x in v])),
                         "final_cut_of_mean": 1.0 - float(np.mean(
                             [x["final_misalignment_deg"] for x in v]))
                         / float(np.mean([x["pmnn_misalignment_deg"] for x in v])),
                         "max_worst_vs_start": float(max(x["worst_vs_start"] for x in v))}
                     for t, v in per_tilt.items()}
    return out


def _ci(g: dict | None) -> str:
    if not g:
        return "—"
    return f"{g['iqm']:.2f} [{g['ci_low']:.2f}, {g['ci_high']:.2f}]"


def format_table(stats: dict[str, Any], *, budgets: dict[str, Any] | None = None) -> str:
    """The headline table, the probability of improvement and the targets, as Markdown."""
    lines = ["| method | env | env episodes / run | IQM score, trained tilts [95% CI] "
             "| IQM score, unseen tilts [95% CI] | success | episodes to match PMNN "
             "| wall time [s] |", "|---|---|---|---|---|---|---|---|"]
    for name, e in stats["methods"].items():
        m = e.get("episodes_to_match_pmnn")
        if name == "pmnn":
            match = "0 (itself)"
        elif e["kind"] == "finetune":
            match = "0 (starts from it)"
        elif not m:
            match = "n/a (no curve)"
        elif m["reached"] == 0:
            b = (budgets or {}).get(name, {}).get("episodes")
            match = f"> budget ({b})" if b is not None else "> budget"
        else:
            match = f"{m['median']:g} ({m['reached']}/{m['runs']} runs)"
        env = e["env_id"].replace("asm_envs/", "")
        lines.append(f"| {name} | {env} | {e['episodes_per_run']:g} | {_ci(e['trained'])} "
                     f"| {_ci(e['unseen'])} | {e['success_rate']:.0%} | {match} "
                     f"| {e['wall_time_s']:.0f} |")
    lines += ["", "| method | P(method > PMNN) [95% CI] | tilts |", "|---|---|---|"]
    for name, p in stats["probability_of_improvement"].items():
        lines.append(f"| {name} | {p['p']:.2f} [{p['ci_low']:.2f}, {p['ci_high']:.2f}] "
                     f"| {', '.join(f'{t:g}' for t in p['tilts'])} |")
    lines += ["", "| fine-tuner | tilt [deg] | PMNN mis. [deg] | final mis. [deg] (cut) "
              "| best curve point within 100 ep. [deg] (cut) | worst eval vs PMNN |",
              "|---|---|---|---|---|---|"]
    for name, by_tilt in stats["targets"].items():
        for t, v in by_tilt.items():
            pm = np.mean([x["pmnn_misalignment_deg"] for x in v["runs"]])
            fin = np.mean([x["final_misalignment_deg"] for x in v["runs"]])
            best = np.mean([x["best_misalignment_deg"] for x in v["runs"]])
            lines.append(f"| {name} | {t} | {pm:.2f} | {fin:.2f} "
                         f"({v['final_cut_of_mean']:.0%}) | {best:.2f} "
                         f"({v['cut_of_mean']:.0%}) | {v['max_worst_vs_start']:+.0%} |")
    sp = stats.get("speed")
    if sp:
        lines += ["", f"| algo | steps/s on {sp['env_id'].replace('asm_envs/', '')} "
                  "| steps/s on Pendulum-v1 | ratio |", "|---|---|---|---|"]
        for algo in ("ppo", "sac"):
            s = sp[algo]
            lines.append(f"| {algo} | {s['ours_steps_per_s']:.0f} "
                         f"| {s['pendulum_steps_per_s']:.0f} | {s['ratio']:.2f} |")
    return "\n".join(lines)


def _band(values: np.ndarray, reps: int) -> tuple[float, float, float]:
    """Mean over runs and its bootstrap 95 % CI (rliable, seeded)."""
    v = np.asarray(values, dtype=np.float64).reshape(-1, 1)
    if v.shape[0] < 2:
        return float(v.mean()), float(v.mean()), float(v.mean())
    return interval((v,), np.mean, reps)


def plot_curves(stats: dict[str, Any], path: Path, *, reps: int = 500) -> Path:
    """Learning curves: score vs env episodes (left) and env steps (right), 95 % bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from asm_envs.atomic import atomic_path

    groups = defaultdict(list)
    for name, e in stats["methods"].items():
        for c in e["curves"]:
            key = (name, None if e["kind"] == "scratch" else c["tilt_deg"])
            groups[key].append(c["points"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for (name, tilt), curves in sorted(groups.items(), key=lambda kv: str(kv[0])):
        n = min(len(c) for c in curves)
        if n == 0:
            continue
        label = name if tilt is None else f"{name} @ {tilt:g} deg"
        for ax, x_key in zip(axes, ("episodes", "steps"), strict=True):
            xs = np.array([np.mean([c[i][x_key] for c in curves]) for i in range(n)])
            band = [_band(np.array([c[i]["score"] for c in curves]), reps) for i in range(n)]
            mean = np.array([b[0] for b in band])
            line = ax.plot(xs, mean, marker="o", ms=3, label=label)[0]
            ax.fill_between(xs, [b[1] for b in band], [b[2] for b in band],
                            color=line.get_color(), alpha=0.2)
    for ax, xl in zip(axes, ("env episodes", "env steps"), strict=True):
        ax.set_xlabel(xl)
        ax.set_ylabel("score 1 - mis. / nominal mis.")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def plot_profiles(stats: dict[str, Any], path: Path) -> Path:
    """rliable performance profiles: fraction of runs x tilts with score > tau, 95 % CIs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from asm_envs.atomic import atomic_path

    prof = stats["performance_profile"]
    fig, ax = plt.subplots(figsize=(6, 4.2), constrained_layout=True)
    for name, p in prof.items():
        if name == "taus":
            continue
        line = ax.plot(prof["taus"], p["fraction"], label=name)[0]
        ax.fill_between(prof["taus"], p["ci_low"], p["ci_high"], color=line.get_color(),
                        alpha=0.15)
    ax.set_xlabel("score threshold tau")
    ax.set_ylabel("fraction of runs x tilts with score > tau")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path
