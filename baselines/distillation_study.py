"""Which distillation option keeps PI2's gain: the PI2 + retraining loop under each option.

Issue 22, item 1: the PI2 + retraining loop loses much of what PI2 finds when the
improvement is distilled back into the PMNN. This study runs the loop
(:func:`baselines.retrain_loop.train_pi2_retrain`) under each distillation option of
:data:`OPTIONS`, for several seeds at one tilt, and reads each iteration's log: the closed
loop the iteration started from (``c``), PI2's improved open loop (``o``) and the
retrained PMNN's closed loop (``r``), as mean ``|roll misalignment|`` [deg] over the
stage primitive's steps. The share of the gain kept is ``(c - r) / (c - o)`` (1: all of
it, <= 0: none); pooled over seeds it is the ratio of the seed means, which stays
defined when one seed's PI2 gain is near zero.

The options differ only in the retraining set and its stopping rule; every other knob is
the authors' loop (:data:`baselines.retrain_loop.AUTHORS`). No option is chosen here:
the method row's default is not changed by this study.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_write_json, atomic_write_text
from asm_envs.errors import ConfigError
from asm_envs.parallel import DEFAULT_BACKEND, Job, run_jobs

from .config import get_preset
from .pmnn import resolve_demo_pmnn
from .retrain_loop import kept_share

__all__ = ["OPTIONS", "LABELS", "planned_episodes", "run_option", "run_study", "summarize",
           "format_table", "plot_kept"]

#: Distillation options: ``LoopConfig`` knobs over the authors' loop.
OPTIONS: dict[str, dict[str, Any]] = {
    "authors": {"preset": "authors"},
    "early_stop_new": {"preset": "authors", "early_stop_on": "new"},
    "weighted": {"preset": "authors", "new_share": 0.5},
    "weighted_early_stop_new": {"preset": "authors", "new_share": 0.5,
                                "early_stop_on": "new"},
    "more_improved": {"preset": "authors_more_improved"},
}
#: Table labels of :data:`OPTIONS`.
LABELS: dict[str, str] = {
    "authors": "authors (8 improved rollouts)",
    "early_stop_new": "early stopping on the new setting",
    "weighted": "new setting weighted to half the rows",
    "weighted_early_stop_new": "weighted + early stopping on new",
    "more_improved": "24 improved rollouts",
}


def planned_episodes(knobs: Mapping[str, Any]) -> int:
    """Env episodes of the whole schedule of a loop with ``knobs`` (its exact budget)."""
    from baselines.retrain_loop import LoopConfig

    cfg = LoopConfig.from_knobs(knobs)
    return sum(sum(cfg.iteration_rollouts(reused=cfg.reuse_closed_loop and k > 0).values())
               for k in range(len(cfg.schedule())))


def _slim(entry: Mapping[str, Any]) -> dict[str, Any]:
    """The fields of one iteration's log that the study reads."""
    return {"iteration": int(entry["iteration"]), "prims": list(entry["prims"]),
            "episodes": int(entry["episodes"]),
            **{g: dict(entry[g]["mean_mis_deg"])
               for g in ("closed_loop", "open_loop", "improved", "retrained")},
            "kept": dict(entry["kept"]), "retrain_rollouts": int(entry["retrain_rollouts"]),
            "eval_mis_p3_deg": entry.get("eval_mis_p3_deg")}


def run_option(*, option: str, seed: int, tilt_deg: float, stages: Sequence[Sequence[int]],
               iterations: int, out_dir: str, pmnn: str, dataset: str,
               eval_seeds: int, extra_knobs: Mapping[str, Any] | None = None
               ) -> dict[str, Any]:
    """One loop run under distillation option ``option`` (a job of ``run_jobs``).

    Parameters
    ----------
    option : str
        A key of :data:`OPTIONS`.
    seed : int
        Training seed (the loop's generator; its curve seeds are ``1000 * seed + k``).
    tilt_deg : float
        Board roll of the new setting [deg].
    stages : sequence of sequence of int
        The loop's stages (coupled primitives improved together).
    iterations : int
        Iterations per stage.
    out_dir : str
        The run's directory (iteration bundles, TensorBoard log, checkpoint).
    pmnn, dataset : str
        The demo PMNN bundle and its dataset.
    eval_seeds : int
        Env seeds of each iteration's evaluation of the retrained PMNN.
    extra_knobs : mapping, optional
        ``LoopConfig`` fields set over the option's (e.g. smaller rollout counts for a
        quick check); None: the option as it is.

    Returns
    -------
    dict
        ``option, seed, tilt_deg, knobs, episodes, pmnn_eval_mis_p3_deg`` (the demo PMNN
        on the evaluation seeds), ``history`` (per iteration: the groups' mean
        misalignment per primitive, ``kept``, ``eval_mis_p3_deg``) and ``wall_time_s``.
    """
    from baselines.common import eval_seeds_for, set_torch_threads
    from baselines.registry import get_method
    from baselines.runner import make_context

    if option not in OPTIONS:
        raise ValueError(f"option={option!r} is not a distillation option; allowed: "
                         f"{', '.join(OPTIONS)}")
    set_torch_threads(1)
    knobs = {**OPTIONS[option], **dict(extra_knobs or {}),
             "stages": [list(s) for s in stages], "iterations": int(iterations)}
    ctx = make_context("pi2_retrain", seed, out_dir, override={"method": knobs},
                       episodes=planned_episodes(knobs), tilt_deg=float(tilt_deg),
                       curve_tilts=(float(tilt_deg),),
                       curve_seeds=eval_seeds_for(seed, eval_seeds), pmnn_bundle=Path(pmnn),
                       dataset=Path(dataset), progress=False, resume=False)
    t0 = time.perf_counter()
    out = get_method("pi2_retrain").train(ctx)
    start = [r["misalignment_p3_mean_deg"] for r in out.curve[0]["records"]]
    return {"option": option, "seed": int(seed), "tilt_deg": float(tilt_deg),
            "knobs": knobs, "episodes": int(out.episodes),
            "pmnn_eval_mis_p3_deg": float(np.mean(start)),
            "history": [_slim(e) for e in out.extra["history"]],
            "wall_time_s": time.perf_counter() - t0}


def _mean(values: Sequence[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None and math.isfinite(x)]
    return float(np.mean(v)) if v else None


def summarize(runs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (option, iteration, stage primitive): the seed means and the gain kept.

    Returns
    -------
    list of dict
        ``option, iteration, prim, seeds, closed_loop, improved, retrained`` (means over
        the seeds [deg]), ``kept_pooled`` (``(c - r) / (c - o)`` of those means; None if
        PI2 found no gain), ``kept_per_seed``, ``eval_mis_p3_deg`` (the retrained PMNN on
        the evaluation seeds, mean over seeds) and ``pmnn_eval_mis_p3_deg``.
    """
    rows: list[dict[str, Any]] = []
    by_option: dict[str, list[Mapping[str, Any]]] = {}
    for run in runs:
        by_option.setdefault(run["option"], []).append(run)
    for option in [o for o in OPTIONS if o in by_option] + \
            sorted(set(by_option) - set(OPTIONS)):
        group = sorted(by_option[option], key=lambda r: r["seed"])
        n_iter = min(len(r["history"]) for r in group)
        for k in range(n_iter):
            entries = [r["history"][k] for r in group]
            for p in entries[0]["prims"]:
                key = str(p)
                c, o, r = (_mean([e[g][key] for e in entries])
                           for g in ("closed_loop", "improved", "retrained"))
                pooled = kept_share(c, o, r)
                rows.append({"option": option, "iteration": k + 1, "prim": int(p),
                             "seeds": [int(x["seed"]) for x in group],
                             "closed_loop": c, "improved": o, "retrained": r,
                             "kept_pooled": pooled,
                             "kept_per_seed": [e["kept"].get(key) for e in entries],
                             "eval_mis_p3_deg": _mean([e["eval_mis_p3_deg"]
                                                       for e in entries]),
                             "pmnn_eval_mis_p3_deg": _mean([x["pmnn_eval_mis_p3_deg"]
                                                            for x in group])})
    return rows


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{x:.0%}"


def format_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """:func:`summarize`'s rows as a Markdown table."""
    lines = ["| option | iteration | primitive | closed loop [deg] | improved, open loop "
             "[deg] | retrained, closed loop [deg] | kept, pooled | kept per seed "
             "| retrained on the eval seeds, p3 [deg] (PMNN) |",
             "|---|---|---|---|---|---|---|---|---|"]

    def deg(x: float | None) -> str:
        return "—" if x is None else f"{x:.2f}"

    for r in rows:
        per_seed = ", ".join(_pct(k) for k in r["kept_per_seed"])
        lines.append(f"| {LABELS.get(r['option'], r['option'])} | {r['iteration']} "
                     f"| {r['prim']} | {deg(r['closed_loop'])} | {deg(r['improved'])} "
                     f"| {deg(r['retrained'])} | {_pct(r['kept_pooled'])} | {per_seed} "
                     f"| {deg(r['eval_mis_p3_deg'])} ({deg(r['pmnn_eval_mis_p3_deg'])}) |")
    return "\n".join(lines)


def plot_kept(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """The gain kept per iteration, one panel per stage primitive, one line per option
    (pooled over seeds), each seed a dot; written atomically to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from asm_envs.atomic import atomic_path

    prims = sorted({int(r["prim"]) for r in rows}) or [2]
    fig, axes = plt.subplots(1, len(prims), figsize=(5.0 * len(prims), 3.8), squeeze=False)
    options = list(dict.fromkeys(r["option"] for r in rows))
    colours = {o: f"C{i}" for i, o in enumerate(options)}
    for ax, p in zip(axes[0], prims, strict=True):
        for j, o in enumerate(options):
            sel = [r for r in rows if r["option"] == o and r["prim"] == p]
            it = [r["iteration"] + 0.06 * (j - (len(options) - 1) / 2) for r in sel]
            ax.plot(it, [np.nan if r["kept_pooled"] is None else r["kept_pooled"]
                         for r in sel], "-o", color=colours[o], label=LABELS.get(o, o))
            for x, r in zip(it, sel, strict=True):
                ks = [k for k in r["kept_per_seed"] if k is not None]
                ax.scatter([x] * len(ks), ks, s=10, color=colours[o], alpha=0.5)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel("iteration")
        ax.set_ylabel("share of PI2's gain kept by the retrained PMNN")
        ax.set_title(f"primitive {p}")
        ax.set_xticks(sorted({int(r['iteration']) for r in rows}))
    axes[0][-1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path


def run_study(out: Path, *, options: Sequence[str] | None = None,
              seeds: Sequence[int] = (0, 1, 2), tilt_deg: float = 12.0,
              stages: Sequence[Sequence[int]] = ((2, 3),), iterations: int = 2,
              eval_seeds: int = 10, pmnn: Path | None = None, dataset: Path | None = None,
              cache: Path = Path("runs/baselines_cache"), backend: str = DEFAULT_BACKEND,
              workers: int = 2, ray_address: str | None = None, progress: bool = True
              ) -> dict[str, Any]:
    """Run (or resume) the study and write ``results.json``, ``table.md`` and ``kept.png``.

    Each (option, seed) loop run is a job of :func:`asm_envs.parallel.run_jobs`
    (:func:`run_option`) that writes ``out/units/<option>/seed<k>/result.json``
    atomically when it finishes; a rerun skips finished runs.

    Parameters
    ----------
    out : Path
        Output directory.
    options : sequence of str, optional
        Keys of :data:`OPTIONS` (default: all, in their order).
    seeds : sequence of int
        Training seeds (distinct, >= 0).
    tilt_deg : float
        Board roll of the new setting [deg].
    stages : sequence of sequence of int
        The loop's stages, each a set of coupled primitives (2, 3) improved together.
    iterations : int
        Iterations per stage.
    eval_seeds : int
        Env seeds of each retrained PMNN's evaluation.
    pmnn, dataset : Path, optional
        The demo PMNN bundle and its dataset (default: the ``standard`` RL benchmark's,
        :func:`baselines.pmnn.resolve_demo_pmnn`, trained into ``cache`` if needed).
    cache : Path
        Cache of the demo dataset and PMNN.
    backend : {"serial", "process", "ray"}
    workers : int
        Loop runs at once.
    ray_address : str, optional
    progress : bool

    Returns
    -------
    dict
        The ``results.json`` document: the settings, the bundle and dataset used,
        ``rows`` (:func:`summarize`), ``runs`` (option, seed, episodes, wall time [s]),
        ``table``, ``figure``, ``backend``, ``workers`` and ``wall_time_s`` [s].

    Raises
    ------
    asm_envs.errors.ConfigError
        If no dataset is given or found (the loop retrains on the demos).
    asm_envs.parallel.JobsFailedError
        If some runs raised; the finished ones are stored.
    """
    names = list(OPTIONS) if options is None else list(options)
    seeds = list(seeds)
    stages = [list(s) for s in stages]
    t0 = time.perf_counter()
    bundle, data = resolve_demo_pmnn(get_preset("standard"), cache=cache, pmnn=pmnn,
                                     dataset=dataset, progress=progress)
    if data is None:
        raise ConfigError("the loop retrains on the demos: pass --dataset PATH")
    jobs = [Job(run_option, {"option": o, "seed": k, "tilt_deg": tilt_deg,
                             "stages": stages, "iterations": iterations,
                             "out_dir": str(out / "units" / o / f"seed{k}"),
                             "pmnn": str(bundle), "dataset": str(data),
                             "eval_seeds": eval_seeds},
                out / "units" / o / f"seed{k}" / "result.json", name=f"{o} seed {k}")
            for o in names for k in seeds]
    runs = run_jobs(jobs, backend, workers=workers, ray_address=ray_address,
                    progress=progress, desc="distillation study")
    rows = summarize(runs)
    table = format_table(rows)
    figure = plot_kept(rows, out / "kept.png")
    doc = {"tilt_deg": tilt_deg, "seeds": seeds, "stages": stages,
           "iterations": iterations, "eval_seeds": eval_seeds,
           "pmnn_bundle": str(bundle), "dataset": str(data), "rows": rows,
           "runs": [{k: r[k] for k in ("option", "seed", "episodes", "wall_time_s")}
                    for r in runs],
           "table": table, "figure": str(figure), "backend": backend,
           "workers": workers, "wall_time_s": time.perf_counter() - t0}
    atomic_write_json(out / "results.json", doc)
    atomic_write_text(out / "table.md", table + "\n")
    return doc
