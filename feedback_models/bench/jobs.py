"""The jobs of the benchmark: one (family, primitive, fold) fit each, run by asm_envs.parallel.

:func:`build_jobs` cuts a dataset into picklable :class:`Job` s (the folds and
seeds of :mod:`feedback_models.bench.protocol`), :func:`run_job` fits and
scores one under both selection protocols, and :func:`run_benchmark_jobs` runs
them, longest first, through :func:`asm_envs.parallel.run_jobs` (serial, a
process pool or Ray; one torch thread and one BLAS thread per job), storing
each result as ``OUT/jobs/<family>_p<prim>_f<fold>.json`` so that a rerun
resumes (:class:`JobResultStore`).
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.constants import ROLL_AXIS
from asm_envs.parallel import DEFAULT_BACKEND, InvalidResult, JsonStore
from asm_envs.parallel import Job as ParallelJob
from asm_envs.parallel import run_jobs as parallel_run_jobs

from ..data import SupervisedSet
from ..registry import FAMILIES, get_family
from .protocol import REFERENCE_FAMILY, Budget, fold_rows, job_seed, make_model

__all__ = ["JOBS_DIR", "Job", "JobResult", "JobResultStore", "build_jobs", "job_key", "run_job",
           "run_benchmark_jobs"]

JOBS_DIR = "jobs"
"""Subdirectory of the benchmark's output holding one result file per job."""


@dataclass(frozen=True)
class Job:
    """One (family, primitive, fold) fit; picklable, for a worker process.

    Attributes
    ----------
    family : str
        Family id (:data:`feedback_models.registry.FAMILIES`).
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
    overrides : mapping
        Per-family knob overrides of this job's family, ``{"model": {...},
        "training": {...}}`` (:func:`~feedback_models.bench.protocol.make_model`;
        the format of ``asm-envs benchmark --config``). Empty: the registry's.
    """

    family: str
    prim: int
    fold: int
    seed: int
    budget: Budget
    sets: Mapping[str, SupervisedSet]
    keep_weights: bool = False
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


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

    The family's registry row says how (:attr:`Family.selector
    <feedback_models.registry.Family.selector>`: which candidates of the fit the
    optimistic protocol picks among, and what the job records). Runs with one torch
    thread (the models get ``num_threads=1``).

    Parameters
    ----------
    job : Job

    Returns
    -------
    JobResult
    """
    t0 = time.perf_counter()
    model = make_model(job.family, job.budget, job.seed, overrides=job.overrides)
    picked = get_family(job.family).selector(model, job.sets)
    info: dict[str, Any] = {"rows": {s: int(d.n) for s, d in job.sets.items()},
                            **picked.info}
    honest, opt = picked.honest, picked.optimistic
    if opt["gen"] > honest["gen"]:
        # Only reachable through rounding when both protocols pick the same candidate.
        opt = dict(honest)
    weights = None
    if job.keep_weights:
        w = model.phase_feature_weights()  # None for a family without phase features
        weights = None if w is None else w[0]
    return JobResult(job.family, job.prim, job.fold, {"honest": honest,
                                                       "paper_optimistic": opt},
                     info, time.perf_counter() - t0, weights)


def roll_set(stacked: Any, rows: np.ndarray, roll_axis: int = ROLL_AXIS) -> SupervisedSet:
    """Rows ``rows`` of a primitive's stacked pairs, with the roll column of C as output."""
    return SupervisedSet(stacked.dS[rows], stacked.p[rows], stacked.u[rows],
                         stacked.C[rows, roll_axis:roll_axis + 1])


def build_jobs(dataset: Any, families: Sequence[str], prims: Sequence[int],
               folds: Sequence[int], seed: int, budget: Budget, *,
               overrides: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None
               ) -> list[Job]:
    """All (family, primitive, fold) jobs, longest first.

    Parameters
    ----------
    dataset : FeedbackDataset
        From :func:`asm_envs.datasets.hdf5.load_dataset`.
    families : sequence of str
        Subset of :data:`feedback_models.registry.FAMILIES`.
    prims : sequence of int
        Primitives (2 and 3 in the paper).
    folds : sequence of int
        Fold indices, each in ``range(dataset.n_folds)``.
    seed : int
        Master seed.
    budget : Budget
    overrides : mapping, optional
        Knob overrides per family id (``{family: {"model": {...}, "training": {...}}}``,
        the ``families`` table of ``asm-envs benchmark --config``).

    Returns
    -------
    list of Job
    """
    overrides = dict(overrides or {})
    jobs = []
    for prim in prims:
        stacked = dataset.primitive(prim)
        for fold in folds:
            _, held = dataset.leave_one_demo_out(fold)
            s = job_seed(seed, prim, fold)
            rows = fold_rows(stacked.demo, held, s).as_dict()
            sets = {name: roll_set(stacked, r) for name, r in rows.items()}
            for fam in families:
                jobs.append(Job(fam, int(prim), int(fold), s, budget, sets,
                                keep_weights=(fam == REFERENCE_FAMILY and fold == folds[0]),
                                overrides=dict(overrides.get(fam, {}))))
    order = {f: i for i, f in enumerate(FAMILIES)}
    jobs.sort(key=lambda j: (-get_family(j.family).cost, j.fold, j.prim, order[j.family]))
    return jobs


def _sets_digest(sets: Mapping[str, SupervisedSet]) -> str:
    """SHA-256 of a job's input arrays (every split's dS, p, u and C), in split order."""
    h = hashlib.sha256()
    for name in sorted(sets):
        d = sets[name]
        h.update(name.encode())
        for a in (d.dS, d.p, d.u, d.C):
            a = np.ascontiguousarray(a)
            h.update(f"{a.dtype}{a.shape}".encode())
            h.update(a.tobytes())
    return h.hexdigest()


def job_key(job: Job, *, data_digest: str | None = None) -> dict[str, Any]:
    """What determines a job's result: a stored result is reused only if its key matches.

    Parameters
    ----------
    job : Job
    data_digest : str, optional
        :func:`_sets_digest` of ``job.sets`` if already computed (shared by a fold's
        families).

    Returns
    -------
    dict
        Family, primitive, fold, seed, budget, overrides, weights flag and the SHA-256
        of the job's data, JSON-ready.
    """
    return {"family": job.family, "prim": int(job.prim), "fold": int(job.fold),
            "seed": int(job.seed), "budget": asdict(job.budget),
            "overrides": _jsonable(job.overrides), "keep_weights": bool(job.keep_weights),
            "data_sha256": data_digest if data_digest is not None else _sets_digest(job.sets)}


def _jsonable(obj: Any) -> Any:
    """Tuples to lists, recursively (what a JSON round trip gives), for key comparison."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    return obj


@dataclass(frozen=True)
class JobResultStore:
    """The :class:`asm_envs.parallel.ResultStore` of the benchmark: one JSON file per job.

    The file holds the :class:`JobResult` (NMSEs, info, wall time, PMNN weights as
    nested lists: JSON floats read back bit for bit) and the job's :func:`job_key`.
    A file whose key differs (another seed, budget, overrides or dataset) is not reused.

    Parameters
    ----------
    keys : mapping of Path to dict
        The expected key of each job, by its output path.
    """

    keys: Mapping[Path, Mapping[str, Any]]

    def _json(self) -> JsonStore:
        return JsonStore(encode=None, decode=self._decode)

    def save(self, path: Path, job: ParallelJob, result: JobResult) -> None:
        """Write ``result`` with its key, atomically."""
        doc = {"key": dict(self.keys[Path(path)]), "family": result.family,
               "prim": result.prim, "fold": result.fold, "nmse": result.nmse,
               "info": result.info, "wall_s": result.wall_s,
               "weights": None if result.weights is None else result.weights.tolist()}
        self._json().save(path, job, doc)

    def load(self, path: Path, job: ParallelJob) -> JobResult:
        """The stored :class:`JobResult`; :class:`~asm_envs.parallel.InvalidResult` if stale."""
        return self._json().load(path, job)

    def _decode(self, doc: Any, job: ParallelJob) -> JobResult:
        path = Path(job.output) if job.output is not None else Path("?")
        want = _jsonable(self.keys[path])
        if doc["key"] != want:
            changed = sorted(k for k in want if doc["key"].get(k) != want[k])
            raise InvalidResult(f"{path}: computed with another {', '.join(changed)}; "
                                "running the job again")
        w = doc["weights"]
        return JobResult(str(doc["family"]), int(doc["prim"]), int(doc["fold"]),
                         {p: {s: float(v) for s, v in d.items()}
                          for p, d in doc["nmse"].items()},
                         dict(doc["info"]), float(doc["wall_s"]),
                         None if w is None else np.asarray(w, dtype=np.float64))


def _result_path(out_dir: Path, job: Job) -> Path:
    return out_dir / JOBS_DIR / f"{job.family}_p{job.prim}_f{job.fold}.json"


def run_benchmark_jobs(jobs: Sequence[Job], out_dir: str | Path, *,
                       backend: str = DEFAULT_BACKEND, workers: int = 2,
                       ray_address: str | None = None, progress: bool = True,
                       runner: Callable[[Job], JobResult] = run_job) -> list[JobResult]:
    """Run (or resume) the benchmark's jobs with :func:`asm_envs.parallel.run_jobs`.

    Each result is stored atomically as ``out_dir/jobs/<family>_p<prim>_f<fold>.json``
    when its job finishes; a rerun into the same ``out_dir`` reuses every stored result
    whose :func:`job_key` matches. Every job runs with one torch thread (the models'
    ``num_threads=1``) and one BLAS thread (the workers' environment), so the numbers
    do not depend on the backend or on ``workers``.

    Parameters
    ----------
    jobs : sequence of Job
        From :func:`build_jobs` (longest first).
    out_dir : path-like
        The benchmark's output directory.
    backend : {"serial", "process", "ray"}
        See :func:`asm_envs.parallel.run_jobs`.
    workers : int
        Jobs at once (>= 1).
    ray_address : str, optional
        A running Ray cluster to join (``backend="ray"``).
    progress : bool
        Show a tqdm bar over the jobs.
    runner : callable
        The job function (top-level, picklable).

    Returns
    -------
    list of JobResult
        Sorted by (family, primitive, fold).

    Raises
    ------
    asm_envs.parallel.JobsFailedError
        If a job raised (the others are stored).
    """
    out = Path(out_dir)
    digests: dict[int, str] = {}
    keys: dict[Path, dict[str, Any]] = {}
    pjobs = []
    for job in jobs:
        d = digests.get(id(job.sets))
        if d is None:
            d = digests[id(job.sets)] = _sets_digest(job.sets)
        path = _result_path(out, job)
        keys[path] = job_key(job, data_digest=d)
        pjobs.append(ParallelJob(runner, {"job": job}, path,
                                 name=f"{job.family} P{job.prim} fold {job.fold}"))
    results = parallel_run_jobs(pjobs, backend, workers=workers, ray_address=ray_address,
                                store=JobResultStore(keys), progress=progress,
                                desc="benchmark (family, prim, fold)")
    order = {f: i for i, f in enumerate(FAMILIES)}
    out_list: list[JobResult] = list(results)
    out_list.sort(key=lambda r: (order.get(r.family, 99), r.prim, r.fold))
    return out_list
