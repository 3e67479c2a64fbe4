"""Normalised scores, rliable statistics, the headline table and the figures.

The score of an episode is ``1 - misalignment / nominal misalignment`` (mean roll
misalignment over primitive 3), the nominal run being the same env, tilt and seed.
The rliable matrices are **seeds x episodes** by tasks: one row per (training seed,
evaluation env seed) pair, one column per tilt, one episode in each cell
(:func:`episode_matrix`). Every method, and the PMNN before fine-tuning (the fine-tuners'
curve start), is evaluated on the same env seeds at a training seed
(:func:`baselines.common.eval_seeds_for`), so the rows pair up across methods. Besides
the score, the misalignment itself [deg] gets an IQM with its CI at every tilt
(``per_tilt``), and so does every learning-curve point (``learning_curves``; the
figure of :func:`plot_curves`). Every statistic is rliable's:
``rliable.metrics.aggregate_iqm`` and ``probability_of_improvement``,
``rliable.library.score_distributions`` (the performance profile), and their
stratified-bootstrap 95 % percentile CIs from ``rliable.library.get_interval_estimates``
(rows resampled with replacement within each task), so there is no bootstrap of our own.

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

__all__ = ["aggregate", "curve_bands", "episode_matrix", "format_table", "iqm_interval",
           "plot_curves", "plot_profiles"]

FULL_ENV = "asm_envs/TiltBoardScraping-v2"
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


def episode_matrix(runs: list[dict], ref: dict, tilts: list[float], *,
                   value: str = "score") -> np.ndarray | None:
    """(seeds x episodes, tilts) matrix of a method's evaluation episodes on ``tilts``.

    One row per (training seed, env seed) pair, sorted, one column per tilt of
    ``tilts`` that has an episode; a cell without an episode is NaN (every run of a
    benchmark is evaluated on the same env seeds at each of its tilts, so there is none).

    Parameters
    ----------
    runs : list of dict
        Unit results of one method (``seed``, ``env_id``, ``records``).
    ref : dict
        Nominal misalignment by (env, tilt, env seed) (for ``value="score"``).
    tilts : list of float
        [deg]
    value : {"score", "misalignment"}
        The score ``1 - mis / nominal``, or the misalignment [deg].

    Returns
    -------
    ndarray or None
        None if no episode is at ``tilts``.
    """
    if value not in ("score", "misalignment"):
        raise ValueError(f"value={value!r} is not supported; allowed: ('score', "
                         "'misalignment')")
    cells: dict[tuple[int, int, float], float] = {}
    for d in runs:
        for r in d["records"]:
            t = float(r["tilt_deg"])
            if t not in tilts:
                continue
            mis = float(r["misalignment_p3_mean_deg"])
            cells[(int(d["seed"]), int(r["seed"]), t)] = (
                score(ref, d["env_id"], t, r["seed"], mis) if value == "score" else mis)
    if not cells:
        return None
    rows = sorted({(s, e) for s, e, _ in cells})
    ts = [t for t in tilts if any(k[2] == t for k in cells)]
    m = np.full((len(rows), len(ts)), np.nan)
    for i, (s, e) in enumerate(rows):
        for j, t in enumerate(ts):
            m[i, j] = cells.get((s, e, t), np.nan)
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
    p, lo, hi = iqm_interval(mat, reps)
    return {"iqm": p, "ci_low": lo, "ci_high": hi, "runs": int(mat.shape[0]),
            "tasks": int(mat.shape[1])}


def iqm_interval(mat: np.ndarray, reps: int, seed: int = 0) -> tuple[float, float, float]:
    """rliable's IQM of ``mat`` and its stratified-bootstrap 95 % CI.

    Parameters
    ----------
    mat : ndarray, shape (rows, tasks) or (rows,)
        Rows: seeds x episodes; a 1-D array is one task.
    reps : int
        Bootstrap replications.
    seed : int

    Returns
    -------
    (iqm, low, high) : tuple of float
        A single row gives its IQM as all three (no interval from one sample).
    """
    from rliable import metrics

    m = np.asarray(mat, dtype=np.float64)
    m = m.reshape(-1, 1) if m.ndim == 1 else m
    if m.shape[0] < 2:
        v = float(metrics.aggregate_iqm(m))
        return v, v, v
    return interval((m,), metrics.aggregate_iqm, reps, seed=seed)


def _per_tilt(runs: list[dict], reps: int) -> dict[str, dict[str, Any]]:
    """Per tilt, the misalignment [deg] over seeds x episodes: IQM [95 % CI], mean, n."""
    tilts = sorted({float(r["tilt_deg"]) for d in runs for r in d["records"]})
    out = {}
    for t in tilts:
        v = episode_matrix(runs, {}, [t], value="misalignment")
        if v is None:
            continue
        v = v[np.isfinite(v)]
        p, lo, hi = iqm_interval(v, reps)
        out[f"{t:g}"] = {"iqm_deg": p, "ci_low_deg": lo, "ci_high_deg": hi,
                         "mean_deg": float(np.mean(v)), "n": int(v.size)}
    return out


def curve_bands(runs: list[dict], *, reps: int = 500) -> list[dict[str, Any]]:
    """Learning curves with 95 % bands, per tilt, from the runs' logged evaluations.

    At each curve point (the i-th of every run, up to the shortest run), the episodes of
    every run at the tilt (seeds x episodes) are pooled: their IQM misalignment with
    rliable's bootstrap 95 % CI, their mean, and the mean training episodes and steps
    of the runs at that point.

    Parameters
    ----------
    runs : list of dict
        Unit results of one method (``curve``: ``[{episodes, steps, records}]``).
    reps : int
        Bootstrap replications per point.

    Returns
    -------
    list of dict
        ``{"tilt_deg", "runs", "points": [{"episodes", "steps", "n", "iqm_deg",
        "ci_low_deg", "ci_high_deg", "mean_deg"}]}``, one per tilt.
    """
    curves = [d.get("curve") or [] for d in runs]
    curves = [c for c in curves if c]
    if not curves:
        return []
    n = min(len(c) for c in curves)
    tilts = sorted({float(r["tilt_deg"]) for c in curves for pt in c for r in pt["records"]})
    out = []
    for t in tilts:
        pts = []
        for i in range(n):
            v = np.array([r["misalignment_p3_mean_deg"] for c in curves
                          for r in c[i]["records"] if float(r["tilt_deg"]) == t], float)
            v = v[np.isfinite(v)]
            if v.size == 0:
                continue
            p, lo, hi = iqm_interval(v, reps)
            pts.append({"episodes": float(np.mean([c[i]["episodes"] for c in curves])),
                        "steps": float(np.mean([c[i]["steps"] for c in curves])),
                        "n": int(v.size), "iqm_deg": p, "ci_low_deg": lo, "ci_high_deg": hi,
                        "mean_deg": float(np.mean(v))})
        if pts:
            # the runs evaluated at this tilt (a fine-tuner's runs each have their own)
            at_t = sum(any(float(r["tilt_deg"]) == t for pt in c for r in pt["records"])
                       for c in curves)
            out.append({"tilt_deg": t, "runs": at_t, "points": pts})
    return out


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
              reps: int = 2000, curve_reps: int = 500) -> dict[str, Any]:
    """The benchmark's statistics from its unit results.

    Parameters
    ----------
    docs : list of dict
        Unit results (:func:`baselines.benchmark.run_benchmark`).
    trained, unseen : list of float
        Tilt groups [deg].
    reps : int
        Bootstrap replications.
    curve_reps : int
        Bootstrap replications of each learning-curve point (at most ``reps``).

    Returns
    -------
    dict
        ``methods`` (per method: episodes, IQM score on trained / unseen tilts over seeds
        x episodes with CIs, ``per_tilt`` IQM misalignment with CIs, success rate,
        episodes to match the PMNN, wall time, curves, ``learning_curves`` with CI bands,
        scores), ``probability_of_improvement`` over the PMNN, ``performance_profile``,
        ``targets``, ``speed``.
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
            mat = episode_matrix(rs, ref, tilts)
            entry[group] = None if mat is None else {**_iqm_ci(mat, reps),
                                                     "scores": mat.tolist()}
        entry["per_tilt"] = _per_tilt(rs, reps)
        mat_all = episode_matrix(rs, ref, all_tilts)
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
        entry["learning_curves"] = curve_bands(rs, reps=min(int(reps), curve_reps))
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
        x, y = episode_matrix(runs[name], ref, tilts), episode_matrix(pmnn_runs, ref, tilts)
        if x is None or y is None or x.shape[1] != y.shape[1]:
            continue
        p, lo, hi = interval((x, y), metrics.probability_of_improvement, reps)
        out["probability_of_improvement"][name] = {"p": p, "ci_low": lo, "ci_high": hi,
                                                   "tilts": tilts}
    out["targets"] = _targets(out["methods"])
    out["bootstrap"] = ("rliable.library.get_interval_estimates (stratified, percentile; "
                        "rows: seeds x episodes; global RNG seeded 0, see baselines.stats)")
    speed = [d for d in docs if d.get("kind") == "speed"]
    out["speed"] = speed[0]["speed"] if speed else None
    return out


def _targets(methods: dict[str, Any], budget: int = 100, cut_target: float = 0.5,
             worse_target: float = 0.1) -> dict[str, Any]:
    """Fine-tuning targets per fine-tuner and tilt, from the learning curves.

    Per run: the start (episode 0, the PMNN), the best curve point within ``budget``
    episodes (``cut``: a selection over the curve's evaluations, so optimistic), the
    last curve point within ``budget`` (``final_cut``: the policy the run ends with),
    and the worst point relative to the start (``worst_vs_start``, the collapse check).
    Per tilt: the means of the per-run cuts, the cuts of the mean misalignments
    (``cut_of_mean``, ``final_cut_of_mean``: the issue's "cuts the mean misalignment"),
    the largest ``worst_vs_start``, the largest ``final / start - 1`` over the runs
    (``max_final_vs_start``: the seed that ends worst), and whether the final policies
    meet the targets: ``final_cut_of_mean >= cut_target`` (``meets_cut_target``) and
    ``max_final_vs_start <= worse_target`` (``meets_no_worse_target``).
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
        out[name] = {t: _tilt_targets(v, cut_target, worse_target)
                     for t, v in per_tilt.items()}
    return out


def _tilt_targets(runs: list[dict], cut_target: float, worse_target: float
                  ) -> dict[str, Any]:
    """One tilt's summary of :func:`_targets` from its per-run entries."""
    def mean(key: str) -> float:
        return float(np.mean([x[key] for x in runs]))

    final_cut_of_mean = 1.0 - mean("final_misalignment_deg") / mean("pmnn_misalignment_deg")
    max_final_vs_start = float(max(-x["final_cut"] for x in runs))
    return {"runs": runs, "mean_cut": mean("cut"), "mean_final_cut": mean("final_cut"),
            "cut_of_mean": 1.0 - mean("best_misalignment_deg") / mean("pmnn_misalignment_deg"),
            "final_cut_of_mean": final_cut_of_mean,
            "max_worst_vs_start": float(max(x["worst_vs_start"] for x in runs)),
            "max_final_vs_start": max_final_vs_start,
            # issue 22's targets, on the policy each run ends with: the mean misalignment
            # cut by >= 50 %, and no seed ending more than 10 % worse than its start
            "meets_cut_target": bool(final_cut_of_mean >= cut_target),
            "meets_no_worse_target": bool(max_final_vs_start <= worse_target)}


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
    lines += ["", "| method | tilt [deg] | IQM misalignment [deg] [95% CI] | mean [deg] "
              "| seeds x episodes |", "|---|---|---|---|---|"]
    for name, e in stats["methods"].items():
        for t, v in e.get("per_tilt", {}).items():
            lines.append(f"| {name} | {t} | {v['iqm_deg']:.2f} [{v['ci_low_deg']:.2f}, "
                         f"{v['ci_high_deg']:.2f}] | {v['mean_deg']:.2f} | {v['n']} |")
    lines += ["", "| method | P(method > PMNN) [95% CI] | tilts |", "|---|---|---|"]
    for name, p in stats["probability_of_improvement"].items():
        lines.append(f"| {name} | {p['p']:.2f} [{p['ci_low']:.2f}, {p['ci_high']:.2f}] "
                     f"| {', '.join(f'{t:g}' for t in p['tilts'])} |")
    lines += ["", "| fine-tuner | tilt [deg] | PMNN mis. [deg] | final mis. [deg] (cut) "
              "| best curve point within 100 ep. [deg] (cut) | worst eval vs PMNN "
              "| worst seed's end vs PMNN | targets (cut >= 50 %, no seed > +10 %) |",
              "|---|---|---|---|---|---|---|---|"]
    for name, by_tilt in stats["targets"].items():
        for t, v in by_tilt.items():
            pm = np.mean([x["pmnn_misalignment_deg"] for x in v["runs"]])
            fin = np.mean([x["final_misalignment_deg"] for x in v["runs"]])
            best = np.mean([x["best_misalignment_deg"] for x in v["runs"]])
            lines.append(f"| {name} | {t} | {pm:.2f} | {fin:.2f} "
                         f"({v['final_cut_of_mean']:.0%}) | {best:.2f} "
                         f"({v['cut_of_mean']:.0%}) | {v['max_worst_vs_start']:+.0%} "
                         f"| {v['max_final_vs_start']:+.0%} "
                         f"| {'met' if v['meets_cut_target'] else 'not met'}, "
                         f"{'met' if v['meets_no_worse_target'] else 'not met'} |")
    sp = stats.get("speed")
    if sp:
        lines += ["", f"| algo | steps/s on {sp['env_id'].replace('asm_envs/', '')} "
                  "| steps/s on Pendulum-v1 | ratio |", "|---|---|---|---|"]
        for algo in ("ppo", "sac"):
            s = sp[algo]
            lines.append(f"| {algo} | {s['ours_steps_per_s']:.0f} "
                         f"| {s['pendulum_steps_per_s']:.0f} | {s['ratio']:.2f} |")
    return "\n".join(lines)


def plot_curves(stats: dict[str, Any], path: Path) -> Path:
    """Learning curves: misalignment [deg] vs env episodes, one panel per tilt.

    Each line is a method's IQM misalignment over seeds x episodes at its logged
    evaluations (``stats["methods"][m]["learning_curves"]``), with the 95 % CI band;
    the PMNN before fine-tuning is the dashed line and grey band (its ``per_tilt``
    IQM and CI at that tilt), where it was evaluated.

    Parameters
    ----------
    stats : dict
        :func:`aggregate`'s output (or any dict with ``methods`` shaped like it).
    path : Path
        The PNG to write (atomically).

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from asm_envs.atomic import atomic_path

    by_tilt: dict[float, list[tuple[str, dict]]] = defaultdict(list)
    for name, e in stats["methods"].items():
        for c in e.get("learning_curves", []):
            by_tilt[float(c["tilt_deg"])].append((name, c))
    tilts: list[float | None] = [*sorted(by_tilt)] or [None]
    # one colour per method in every panel
    color = {name: f"C{k % 10}" for k, name in enumerate(stats["methods"])}
    cols = min(len(tilts), 3)
    rows = math.ceil(len(tilts) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.9 * rows), squeeze=False,
                             constrained_layout=True)
    for ax, tilt in zip(axes.flat, tilts, strict=False):
        if tilt is None:
            ax.text(0.5, 0.5, "no learning curves", ha="center", va="center",
                    transform=ax.transAxes)
            continue
        ref = stats["methods"].get("pmnn", {}).get("per_tilt", {}).get(f"{tilt:g}")
        if ref:
            ax.axhline(ref["iqm_deg"], color="k", ls="--", lw=1,
                       label=f"PMNN before fine-tuning (n={ref['n']})")
            ax.axhspan(ref["ci_low_deg"], ref["ci_high_deg"], color="k", alpha=0.08)
        for name, c in by_tilt[tilt]:
            pts = c["points"]
            x = [p["episodes"] for p in pts]
            line = ax.plot(x, [p["iqm_deg"] for p in pts], marker="o", ms=3,
                           color=color[name],
                           label=f"{name} ({c['runs']} seed{'' if c['runs'] == 1 else 's'})")[0]
            ax.fill_between(x, [p["ci_low_deg"] for p in pts],
                            [p["ci_high_deg"] for p in pts], color=line.get_color(),
                            alpha=0.2)
        ax.set_title(f"tilt {tilt:g} deg")
        ax.set_xlabel("env episodes (training)")
        ax.set_ylabel("misalignment, IQM over seeds x episodes [deg]")
        ax.set_ylim(bottom=0.0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(tilts):]:
        ax.set_visible(False)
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
