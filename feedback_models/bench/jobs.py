"""The jobs of the benchmark: one (family, primitive, fold) fit each, and the process pool.

:func:`build_jobs` cuts a dataset into picklable :class:`Job` s (the folds and
seeds of :mod:`feedback_models.bench.protocol`), :func:`run_job` fits and
scores one under both selection protocols, and :func:`run_jobs` runs them in
spawned worker processes with one torch thread and one BLAS thread each,
longest first.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from asm_envs.constants import ROLL_AXIS

from ..data import SupervisedSet
from ..model import TorchFeedbackModel
from ..pmnn import PMNN
from ..rbf import AutoencoderRBF
from ..registry import FAMILIES, FAMILY_IDS
from .protocol import (
    REFERENCE_FAMILY,
    SPLITS,
    Budget,
    GeneralizationTracker,
    fold_rows,
    job_seed,
    make_model,
    optimistic_ridge_path,
)

__all__ = ["Job", "JobResult", "build_jobs", "run_job", "run_jobs"]


@dataclass(frozen=True)
class Job:
    """One (family, primitive, fold) fit; picklable, for a worker process.

    Attributes
    ----------
    family : str
        Family id (:data:`feedback_models.registry.FAMILY_IDS`).
    prim : int
        Primitive.
    fold : int
        Fold index.
    seed : int
        Model seed (:func:`job_seed`).
    budget : Budget
        Training budget.
    sets : dict of str to SupervisedSet
        ``train``, ``val``, ``test`` and ``gen`` (roll coupling term, M = 1).
    keep_weights : bool
        Return PMNN's phase-feature weight matrix (for the figure).
    """

    family: str
    prim: int
    fold: int
    seed: int
    budget: Budget
    sets: Mapping[str, SupervisedSet]
    keep_weights: bool = False


@dataclass
class JobResult:
    """What :func:`run_job` measured.

    Attributes
    ----------
    family, prim, fold : as in :class:`Job`
    nmse : dict
        ``nmse[protocol][split]``, protocol in :data:`PROTOCOLS`.
    info : dict
        JSON-friendly details: selected steps, stop reason, ridge, PCA
        dimension, rows per split.
    wall_s : float
        Wall time of the job in its worker.
    weights : ndarray or None
        ``PMNN.phase_feature_weights()[0]`` (n_phase, hidden) if requested.
    """

    family: str
    prim: int
    fold: int
    nmse: dict[str, dict[str, float]]
    info: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0
    weights: np.ndarray | None = None



def run_job(job: Job) -> JobResult:
    """Fit one model and score it on the four splits under both protocols.

    Runs with one torch thread (the models get ``num_threads=1``).

    Parameters
    ----------
    job : Job

    Returns
    -------
    JobResult
    """
    t0 = time.perf_counter()
    model = make_model(job.family, job.budget, job.seed)
    info: dict[str, Any] = {"rows": {s: int(d.n) for s, d in job.sets.items()}}
    if isinstance(model, TorchFeedbackModel):
        tracker = GeneralizationTracker(job.sets)
        hist = model.fit(job.sets["train"], job.sets["val"], monitor=tracker)
        honest = {s: float(model.score(job.sets[s])[0]) for s in SPLITS}
        opt = dict(tracker.best) if tracker.best is not None else dict(honest)
        info.update(best_val_step=int(hist.best_step[0]), optimistic_step=tracker.best_step,
                    last_step=int(hist.steps[-1]), stop_reason=hist.stop_reason,
                    n_evals=tracker.n_evals)
    else:
        hist = model.fit(job.sets["train"], job.sets["val"])
        honest = {s: float(model.score(job.sets[s])[0]) for s in SPLITS}
        opt, ridge_opt = optimistic_ridge_path(model, job.sets)
        info.update(n_components=int(model.n_components), ridge=float(hist.extra["ridge"][0]),
                    optimistic_ridge=ridge_opt, stop_reason=hist.stop_reason)
        if isinstance(model, AutoencoderRBF):
            info.update(pca_dimension=int(model.pca_dimension),
                        ae_best_step=int(hist.extra["autoencoder"]["best_step"]))
    if opt["gen"] > honest["gen"]:
        # Only reachable through rounding when both protocols pick the same candidate.
        opt = dict(honest)
    weights = None
    if job.keep_weights and isinstance(model, PMNN):
        weights = model.phase_feature_weights()[0]
    return JobResult(job.family, job.prim, job.fold, {"honest": honest,
                                                       "paper_optimistic": opt},
                     info, time.perf_counter() - t0, weights)


def _roll_set(stacked: Any, rows: np.ndarray, roll_axis: int) -> SupervisedSet:
    """Rows ``rows`` of a primitive's stacked pairs, with the roll column of C as output."""
    return SupervisedSet(stacked.dS[rows], stacked.p[rows], stacked.u[rows],
                         stacked.C[rows, roll_axis:roll_axis + 1])


def build_jobs(dataset: Any, families: Sequence[str], prims: Sequence[int],
               folds: Sequence[int], seed: int, budget: Budget) -> list[Job]:
    """All (family, primitive, fold) jobs, longest first.

    Parameters
    ----------
    dataset : FeedbackDataset
        From :func:`asm_envs.datasets.hdf5.load_dataset`.
    families : sequence of str
        Subset of :data:`feedback_models.registry.FAMILY_IDS`.
    prims : sequence of int
        Primitives (2 and 3 in the paper).
    folds : sequence of int
        Fold indices, each in ``range(dataset.n_folds)``.
    seed : int
        Master seed.
    budget : Budget

    Returns
    -------
    list of Job
    """
    jobs = []
    for prim in prims:
        stacked = dataset.primitive(prim)
        for fold in folds:
            _, held = dataset.leave_one_demo_out(fold)
            s = job_seed(seed, prim, fold)
            rows = fold_rows(stacked.demo, held, s).as_dict()
            sets = {name: _roll_set(stacked, r, ROLL_AXIS) for name, r in rows.items()}
            for fam in families:
                jobs.append(Job(fam, int(prim), int(fold), s, budget, sets,
                                keep_weights=(fam == REFERENCE_FAMILY and fold == folds[0])))
    order = {f: i for i, f in enumerate(FAMILY_IDS)}
    jobs.sort(key=lambda j: (-FAMILIES[j.family].cost, j.fold, j.prim, order[j.family]))
    return jobs


_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
               "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")


@contextlib.contextmanager
def _single_thread_env() -> Iterator[None]:
    """Set the BLAS/OpenMP thread variables to 1 while worker processes are spawned.

    Spawned children read them when they import numpy/torch. Multi-threaded
    OpenBLAS in every worker oversubscribes the cores: the ridge SVD of the RBF
    families was measured 25x slower with 2 OpenBLAS threads than with one. The
    parent's environment is restored afterwards.
    """
    saved = {k: os.environ.get(k) for k in _THREAD_ENV}
    os.environ.update({k: "1" for k in _THREAD_ENV})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _worker_init() -> None:
    """Pool initializer: one torch thread per worker."""
    import torch

    torch.set_num_threads(1)


def run_jobs(jobs: Sequence[Job], *, workers: int = 2, progress: bool = True,
             runner: Callable[[Job], JobResult] = run_job) -> list[JobResult]:
    """Run jobs in ``workers`` spawned processes, one BLAS and one torch thread each.

    Parameters
    ----------
    jobs : sequence of Job
    workers : int
        Worker processes (>= 1); 0 runs the jobs in this process (debugging;
        torch uses one thread, BLAS whatever this process was started with).
    progress : bool
        Show a tqdm bar over the jobs.
    runner : callable
        The job function (top-level, picklable).

    Returns
    -------
    list of JobResult
        Sorted by (family, primitive, fold).
    """
    from tqdm.auto import tqdm

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise ValueError(f"workers={workers!r} is out of range; allowed: integer >= 0")
    out: list[JobResult] = []
    bar = tqdm(total=len(jobs), desc="benchmark (family, prim, fold)", disable=not progress,
               unit="job")

    def done(r: JobResult) -> None:
        out.append(r)
        bar.set_postfix_str(f"{r.family} P{r.prim} fold {r.fold}")
        bar.update()

    try:
        if workers == 0:
            import torch

            prev = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                for job in jobs:
                    done(runner(job))
            finally:
                torch.set_num_threads(prev)
        else:
            ctx = mp.get_context("spawn")
            with _single_thread_env(), cf.ProcessPoolExecutor(
                    max_workers=workers, mp_context=ctx, initializer=_worker_init) as ex:
                futs = [ex.submit(runner, job) for job in jobs]
                for fut in cf.as_completed(futs):
                    done(fut.result())
    finally:
        bar.close()
    order = {f: i for i, f in enumerate(FAMILY_IDS)}
    out.sort(key=lambda r: (order.get(r.family, 99), r.prim, r.fold))
    return out


