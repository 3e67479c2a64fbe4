"""The driver of the leave-one-demonstration-out benchmark: :func:`run_benchmark`.

Section "Experiments" of Sutanto et al., ICRA 2018, made runnable; the command
``asm-envs benchmark`` is a thin command line over :func:`run_benchmark`,
which builds the jobs (:mod:`.jobs`) of the protocol (:mod:`.protocol`), runs them
and writes what :mod:`.report` makes of them. :func:`benchmark_dataset` finds the
dataset the command's options name: the synthetic one, or the default dataset, which
:func:`ensure_dataset` collects through :func:`asm_envs.datasets.collect_dataset` when
it is missing; :func:`folds_to_run` says how many folds a run covers.
"""

from __future__ import annotations

import hashlib
import json
import platform
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_write_json, atomic_write_text
from asm_envs.datasets import DATASET_FILE, collect_dataset, load_dataset
from asm_envs.parallel import DEFAULT_BACKEND
from asm_envs.skills import load_default_skill

from ..reference import tilt_phase_oracle
from ..registry import FAMILIES, family_ids
from .jobs import JOBS_DIR, JobResult, build_jobs, run_benchmark_jobs
from .protocol import (
    BENCH_PRIMITIVES,
    DEFAULT_BUDGET,
    PROTOCOLS,
    REFERENCE_FAMILY,
    SPLIT_FRACTIONS,
    Budget,
    check_overrides,
    job_seed,
    overrides_to_json,
)
from .report import (
    PAPER_PCA_DIMENSIONS,
    PAPER_TABLE_I,
    PROTOCOL_LABELS,
    aggregate,
    format_tables,
    paired_comparisons,
    plot_nmse_and_dominant_features,
)
from .synthetic import BENCHMARK_SYNTHETIC, write_synthetic_dataset

__all__ = ["RESULTS_VERSION", "benchmark_dataset", "ensure_dataset", "folds_to_run",
           "run_benchmark"]

RESULTS_VERSION = 1


def ensure_dataset(path: Path, *, collect: bool = True, progress: bool = True) -> Path:
    """Return ``path``, collecting the default dataset there first if it is missing.

    Collection uses :func:`asm_envs.datasets.collect_dataset` with its
    defaults (the paper's 4 settings x 15 demos, seed 0, corrected mode) and the
    default skill, into ``path.parent`` (which writes ``dataset.h5``).

    Parameters
    ----------
    path : Path
        Dataset file.
    collect : bool
        Collect a missing file (else raise).
    progress : bool
        Progress bar of the collection.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    FileNotFoundError
        If the file is missing and cannot be collected (``collect=False``, a
        file name other than ``dataset.h5``, or the skill / simulator is not
        available); the message says why and what to run.
    """
    path = Path(path)
    if path.exists():
        return path
    hint = ("collect it with: asm-envs collect --out " + str(path.parent))
    if not collect:
        raise FileNotFoundError(f"dataset {str(path)!r} is missing; {hint}")
    if path.name != DATASET_FILE:
        raise FileNotFoundError(f"dataset {str(path)!r} is missing and only a file named "
                                f"{DATASET_FILE} can be collected automatically; {hint}")
    try:
        skill = load_default_skill()
    except Exception as exc:  # noqa: BLE001 - any failure here means "cannot collect"
        raise FileNotFoundError(
            f"dataset {str(path)!r} is missing and cannot be collected: the default skill "
            f"or the simulator is unavailable ({type(exc).__name__}: {exc}). Build the skill "
            f"(asm-envs fit-skill), then {hint}") from exc
    print(f"dataset {path} is missing: collecting it with the defaults (this runs the "
          f"simulator; a few minutes) ...", flush=True)
    out = Path(collect_dataset(path.parent, skill=skill, progress=progress))
    if out.resolve() != path.resolve():
        raise FileNotFoundError(f"collect_dataset wrote {out}, expected {path}")
    return out


def benchmark_dataset(out_dir: Path, dataset: Path, *, synthetic: bool = False,
                      collect: bool = True, progress: bool = True) -> Path:
    """The dataset file a benchmark run uses (``asm-envs benchmark``'s ``--dataset``).

    Parameters
    ----------
    out_dir : Path
        The run's output directory.
    dataset : Path
        The dataset file (ignored with ``synthetic``); collected by
        :func:`ensure_dataset` if it is missing and ``collect``.
    synthetic : bool
        Write and use the SYNTHETIC dataset of :data:`~.synthetic.BENCHMARK_SYNTHETIC`
        (4 settings x 15 demos) as ``out_dir/synthetic_dataset.h5``: a smoke run without
        the simulator, not a result.
    collect : bool
        Collect a missing ``dataset`` (else raise).
    progress : bool
        Progress bar of a collection.

    Returns
    -------
    Path

    Raises
    ------
    FileNotFoundError
        See :func:`ensure_dataset`.
    """
    if synthetic:
        return write_synthetic_dataset(Path(out_dir) / "synthetic_dataset.h5",
                                       **BENCHMARK_SYNTHETIC)
    return ensure_dataset(dataset, collect=collect, progress=progress)


def folds_to_run(dataset_path: Path, folds: int | None = None, *,
                 quick: bool = False) -> int | None:
    """How many folds a run covers (``--folds``, ``--quick``), at most the dataset's ``K``.

    Parameters
    ----------
    dataset_path : Path
        The dataset file (its ``K`` is read).
    folds : int, optional
        Run only the first ``folds`` folds (>= 1); default all of them, or 3 with
        ``quick``.
    quick : bool
        The smoke run's default of 3 folds.

    Returns
    -------
    int or None
        None for all ``K`` folds (:func:`run_benchmark`'s default).
    """
    n_folds = folds if folds is not None else (3 if quick else None)
    K = load_dataset(dataset_path).n_folds
    if n_folds is not None and n_folds > K:
        n_folds = K
    return n_folds


def _mode(values: Sequence[int]) -> int:
    """The most common value (the smallest one on ties)."""
    c = Counter(values)
    top = max(c.values())
    return min(v for v, n in c.items() if n == top)


def _latent_dimensions(results: Sequence[JobResult], family: str) -> dict[str, list[int]]:
    """Per primitive, the latent dimension (``info["n_components"]``) of each fold of
    ``family``, in result order (empty if it did not run)."""
    out: dict[str, list[int]] = {}
    for r in results:
        if r.family == family:
            out.setdefault(str(r.prim), []).append(int(r.info["n_components"]))
    return out


def run_benchmark(dataset_path: Path, out_dir: Path, *,
                  families: Sequence[str] | None = None,
                  prims: Sequence[int] = BENCH_PRIMITIVES,
                  n_folds: int | None = None, seed: int = 0,
                  budget: Budget = DEFAULT_BUDGET, workers: int = 2,
                  backend: str = DEFAULT_BACKEND, ray_address: str | None = None,
                  overrides: Mapping[str, Any] | None = None,
                  paper_protocol: bool = False, progress: bool = True,
                  figures: bool = True, command: str | None = None) -> dict[str, Any]:
    """Run the leave-one-demo-out benchmark and write ``results.json``, ``table.md`` and figures.

    Parameters
    ----------
    dataset_path : Path
        Dataset file (:func:`asm_envs.datasets.load_dataset`).
    out_dir : Path
        Output directory.
    families : sequence of str, optional
        Subset of the registered families (:data:`feedback_models.registry.FAMILIES`);
        default all of them.
    prims : sequence of int
        Primitives to benchmark (default 2 and 3).
    n_folds : int, optional
        Run only the first ``n_folds`` folds (default: all ``K``).
    seed : int
        Master seed (:func:`~feedback_models.bench.protocol.job_seed`).
    budget : Budget
        Training budget.
    workers : int
        Jobs at once (>= 1), one torch and one BLAS thread each.
    backend : {"serial", "process", "ray"}
        Where the jobs run (:func:`asm_envs.parallel.run_jobs`); the numbers do not
        depend on it. Each job's result is stored in ``out_dir/jobs/`` as it finishes,
        and a rerun into the same ``out_dir`` reuses the stored results (resume).
    ray_address : str, optional
        A running Ray cluster to join (``backend="ray"``); default a local instance.
    overrides : mapping, optional
        Per-family knob overrides, ``{family: {"model": {...}, "training": {...}}}``
        (:func:`~feedback_models.bench.protocol.check_overrides`; the ``families``
        table of ``asm-envs benchmark --config``). Recorded in the metadata.
    paper_protocol : bool
        Report the optimistic paper protocol under ``results`` (both protocols
        are always in ``results_by_protocol``).
    progress : bool
        tqdm progress bar.
    figures : bool
        Write the PNG figure.
    command : str, optional
        Command line, stored in the metadata.

    Returns
    -------
    dict
        The ``results.json`` document.
    """
    t0 = time.perf_counter()
    families = list(dict.fromkeys(family_ids() if families is None else families))
    bad = [f for f in families if f not in FAMILIES]
    if bad or not families:
        raise ValueError(f"families={families!r}: allowed ids are {family_ids()}")
    prims = [int(p) for p in dict.fromkeys(prims)]
    for p in prims:
        if p not in (1, 2, 3):
            raise ValueError(f"prims contains {p!r}; allowed: 1, 2, 3")
    ds = load_dataset(dataset_path)
    K = ds.n_folds
    if n_folds is None:
        n_folds = K
    if not 1 <= n_folds <= K:
        raise ValueError(f"n_folds={n_folds!r} is out of range; allowed: 1..{K} (the dataset's K)")
    folds = list(range(n_folds))
    checked = check_overrides(overrides or {})
    unused = sorted(set(checked) - set(families))
    if unused:
        raise ValueError(f"overrides for {unused}, which are not among families={families}")
    t_load = time.perf_counter() - t0
    jobs = build_jobs(ds, families, prims, folds, seed, budget, overrides=checked)
    t_jobs = time.perf_counter()
    out_dir = Path(out_dir)
    results = run_benchmark_jobs(jobs, out_dir, backend=backend, workers=workers,
                                 ray_address=ray_address, progress=progress)
    t_run = time.perf_counter() - t_jobs

    by_proto = {p: aggregate(results, p) for p in PROTOCOLS}
    oracle = tilt_phase_oracle(ds, prims, folds)
    protocol = "paper_optimistic" if paper_protocol else "honest"
    table = by_proto[protocol]
    # The paper reports the PCA dimension; the autoencoder's latent size follows it.
    pca = _latent_dimensions(results, "pca_rbf")
    ae = _latent_dimensions(results, "ae_rbf")
    n_in = int(ds.primitive(prims[0]).dS.shape[1])
    meta_json = json.dumps(ds.metadata, sort_keys=True)
    job_wall = [r.wall_s for r in results]
    doc: dict[str, Any] = {
        "results_version": RESULTS_VERSION,
        "protocol": protocol,
        "optimistic": protocol != "honest",
        "protocol_description": PROTOCOL_LABELS[protocol],
        "results": table,
        "results_by_protocol": {p: by_proto[p] for p in PROTOCOLS},
        "protocol_labels": dict(PROTOCOL_LABELS),
        "paired": {"reference": REFERENCE_FAMILY, "split": "gen", "protocol": protocol,
                   "optimistic": protocol != "honest",
                   "test": "scipy.stats.wilcoxon, two-sided, zero differences dropped",
                   "comparisons": paired_comparisons(table)},
        "reference": {"tilt_phase_oracle": {
            "privileged": True,
            "description": "predicts a held-out demo's C as the mean, at the same phase, of "
                           "the training demos of its own tilt setting (knows the tilt)",
            "results": oracle}},
        "pca_dimensions": {p: {"per_fold": v, "mode": _mode(v), "of": n_in}
                           for p, v in sorted(pca.items())},
        "ae_latent_dimensions": {p: {"per_fold": v, "mode": _mode(v)}
                                 for p, v in sorted(ae.items())},
        "paper": {"table_i": {p: {s: {"mean": m, "std": sd} for s, (m, sd) in c.items()}
                              for p, c in PAPER_TABLE_I.items()},
                  "pca_dimensions": PAPER_PCA_DIMENSIONS,
                  "note": "real robot, 15 folds, selected by lowest generalization NMSE"},
        "metadata": {
            "dataset": {
                "path": str(dataset_path),
                "metadata_digest": hashlib.sha256(meta_json.encode()).hexdigest(),
                "synthetic": bool(ds.metadata.get("synthetic", False)),
                "n_demos": len(ds), "settings_deg": ds.settings_deg,
                "rows": {str(p): int(ds.primitive(p).dS.shape[0]) for p in prims},
                "n_inputs": n_in,
            },
            "K": K, "n_folds_run": n_folds, "folds": folds,
            "families": families, "primitives": prims,
            "output": "C[:, ROLL_AXIS] (roll coupling term), 1-D",
            "split_fractions": list(SPLIT_FRACTIONS),
            "seed": seed,
            "seeds": {"rule": "SeedSequence([seed, prim, fold]) -> split shuffle and model "
                              "seed, shared by all families of a fold",
                      "per_prim_fold": {f"{p}/{k}": job_seed(seed, p, k)
                                        for p in prims for k in folds}},
            "budget": asdict(budget),
            "overrides": overrides_to_json(checked),
            "backend": backend, "ray_address": ray_address,
            "workers": workers, "torch_threads_per_worker": 1,
            "job_results": str(out_dir / JOBS_DIR),
            "std": "population standard deviation over folds (ddof=0)",
            "dominant_features": f"PMNN-100, fold {folds[0]}, honest (best-validation) weights",
            "wall_time_s": time.perf_counter() - t0,
            "load_time_s": t_load, "jobs_time_s": t_run,
            "job_wall_time_s": {"sum": float(np.sum(job_wall)),
                                "max": float(np.max(job_wall)),
                                "per_family": {f: float(np.sum([r.wall_s for r in results
                                                                if r.family == f]))
                                               for f in families}},
            "versions": _versions(), "platform": platform.platform(),
            "command": command,
        },
        "jobs": [{"family": r.family, "prim": r.prim, "fold": r.fold, "wall_s": r.wall_s,
                  **r.info} for r in results],
    }
    weights = {str(r.prim): r.weights for r in results if r.weights is not None}
    doc["dominant_features"] = {
        p: {"top10_per_phase_kernel": np.argsort(-np.abs(W), axis=1, kind="stable")[:, :10]
            .tolist(), "shape": list(W.shape)} for p, W in sorted(weights.items())}
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {"results": str(out_dir / "results.json"), "table": str(out_dir / "table.md")}
    if figures:
        fig = plot_nmse_and_dominant_features(doc, weights,
                                              out_dir / "nmse_and_dominant_features.png")
        files["figure"] = str(fig)
    doc["files"] = files
    doc["metadata"]["wall_time_s"] = time.perf_counter() - t0
    atomic_write_text(out_dir / "table.md", format_tables(doc) + "\n")
    atomic_write_json(out_dir / "results.json", doc, allow_nan=False)
    return doc


def _versions() -> dict[str, str]:
    """Versions of the numerical libraries, for the metadata."""
    import scipy
    import torch

    return {"numpy": np.__version__, "scipy": scipy.__version__, "torch": torch.__version__,
            "python": platform.python_version()}
