"""One scaling run: measure the backends on real benchmark jobs, project, write results.json.

:func:`run_parallel_bench` is what ``asm-envs bench parallel`` runs: the serial time and
each job's own time, the backends at each worker count (each from an empty output
directory, their numbers checked against the serial ones), the backends' overheads, the
serial share of the full benchmark, then the projection of the full model benchmark and
of an RL preset (:mod:`.model`) from those figures only.
"""

from __future__ import annotations

import os
import shutil
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from asm_envs.atomic import atomic_write_json
from asm_envs.datasets import load_dataset
from feedback_models.bench import build_jobs, write_synthetic_dataset
from feedback_models.bench.jobs import run_benchmark_jobs
from feedback_models.registry import family_ids

from .figures import plot_scaling
from .measure import (
    full_benchmark_serial_share,
    job_numbers,
    measure_overheads,
    quantiles,
    resolve_budget,
)
from .model import project_wall_time
from .rl_units import rl_unit_times

__all__ = ["PARALLEL_BACKENDS", "measure_backends", "project", "run_parallel_bench"]

#: Backends compared against the serial run.
PARALLEL_BACKENDS = ("process", "ray")

#: The synthetic dataset's shape (as ``asm-envs benchmark --synthetic``).
SYNTHETIC = {"demos_per_setting": 15, "durations_s": (2.6, 3.7, 3.6)}


def _say(text: str) -> None:
    print(text, flush=True)


def measure_backends(jobs: Sequence[Any], work: Path, *, backends: Sequence[str],
                     workers_list: Sequence[int], ray_address: str | None = None,
                     progress: bool = True) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run ``jobs`` serially, then on every backend at every worker count.

    Parameters
    ----------
    jobs : sequence of feedback_models.bench.BenchJob
        The measured jobs.
    work : Path
        Scratch directory; each configuration stores its results in its own empty
        subdirectory ``{backend}_{workers}``, so nothing is resumed.
    backends : sequence of {"process", "ray"}
        Backends compared with serial.
    workers_list : sequence of int
        Worker counts measured on each backend.
    ray_address : str, optional
        A running Ray cluster for the ``ray`` backend (default: a local instance).
    progress : bool

    Returns
    -------
    (runs, job_times) : list of dict, list of dict
        ``runs``: per configuration (serial first) ``backend``, ``workers``, ``wall_s``,
        ``speedup`` (over the serial wall time), ``job_s_median`` [s] and ``identical``
        (its numbers equal the serial ones bit for bit). ``job_times``: per job of the
        serial run ``family``, ``prim``, ``fold`` and ``job_s`` [s].
    """
    def timed(backend: str, workers: int) -> tuple[float, list[Any]]:
        t0 = time.perf_counter()
        res = run_benchmark_jobs(jobs, work / f"{backend}_{workers}", backend=backend,
                                 workers=workers, ray_address=ray_address
                                 if backend == "ray" else None, progress=progress)
        return time.perf_counter() - t0, res

    serial_s, serial_res = timed("serial", 1)
    job_times = [{"family": r.family, "prim": r.prim, "fold": r.fold, "job_s": r.wall_s}
                 for r in serial_res]
    runs = [{"backend": "serial", "workers": 1, "wall_s": serial_s, "speedup": 1.0,
             "job_s_median": statistics.median(r.wall_s for r in serial_res),
             "identical": True}]
    ref = job_numbers(serial_res)
    for backend in backends:
        for w in workers_list:
            wall, res = timed(backend, w)
            runs.append({"backend": backend, "workers": w, "wall_s": wall,
                         "speedup": serial_s / wall,
                         "job_s_median": statistics.median(r.wall_s for r in res),
                         "identical": job_numbers(res) == ref})
    return runs, job_times


def project(job_times: Sequence[dict[str, Any]], share: dict[str, Any],
            overheads: dict[str, dict[str, Any]], *, workers: Sequence[int],
            rl_runs: Sequence[Path], rl_preset: str) -> dict[str, Any]:
    """The projected wall times of the full model benchmark and of an RL preset.

    Parameters
    ----------
    job_times : sequence of dict
        The serial run's ``family``, ``prim`` and ``job_s`` [s] per job.
    share : dict
        :func:`~.measure.full_benchmark_serial_share`'s result.
    overheads : dict
        Backend -> :func:`~.measure.measure_overheads`'s result; the model takes Ray's
        (else the first backend's; none: no overheads).
    workers : sequence of int
        Worker counts projected to.
    rl_runs : sequence of Path
        ``asm-envs rl benchmark`` output directories (read only).
    rl_preset : str
        The RL preset projected.

    Returns
    -------
    dict
        ``model`` (the formula, the backend and its ``startup_s`` c and ``per_job_s`` o)
        and ``projection``: ``benchmark`` and ``rl``
        (:func:`~.model.project_wall_time`'s results, with their job counts).
    """
    by_fp: dict[tuple[str, int], list[float]] = {}
    for t in job_times:
        by_fp.setdefault((t["family"], t["prim"]), []).append(t["job_s"])
    fam_mean = {f: statistics.fmean(v for (g, _), vs in by_fp.items() if g == f for v in vs)
                for f in {f for f, _ in by_fp}}
    durations: list[float] = []
    unmeasured = sorted({f for f, _ in share["job_keys"] if f not in fam_mean})
    for fam, prim in share["job_keys"]:
        if fam in fam_mean:
            ts = by_fp.get((fam, prim))
            durations.append(statistics.fmean(ts) if ts else fam_mean[fam])
    model_backend = "ray" if "ray" in overheads else next(iter(overheads), None)
    c = overheads[model_backend]["fixed_s"] if model_backend else 0.0
    o = overheads[model_backend]["per_job_s"] if model_backend else 0.0
    bench_proj = project_wall_time(durations, workers, serial_s=share["serial_s"],
                                   startup_s=c, per_job_s=o)
    bench_proj.update(full_jobs=share["jobs"], folds=share["folds"],
                      families_not_measured=unmeasured)
    rl = rl_unit_times(rl_runs, rl_preset)
    rl_proj = project_wall_time(rl["durations_s"], workers, serial_s=0.0,
                                startup_s=c, per_job_s=o)
    rl_proj.update({k: v for k, v in rl.items() if k != "durations_s"})
    return {"model": {"formula": "T(N) = s + c + makespan_LPT({t_j + o}, N); "
                                 "T_serial = s + sum_j t_j",
                      "backend": model_backend, "startup_s": c, "per_job_s": max(0.0, o)},
            "projection": {"benchmark": bench_proj, "rl": rl_proj}}


def run_parallel_bench(out: Path, *, dataset: Path | None = None,
                       families: Sequence[str] | None = None,
                       primitives: Sequence[int] = (2,), folds: int = 1,
                       budget: str = "quick", max_steps: int | None = None, seed: int = 0,
                       backends: Sequence[str] = PARALLEL_BACKENDS,
                       workers_list: Sequence[int] = (1, 2), probe_jobs: int = 20,
                       workers: Sequence[int] = (16, 64, 256),
                       rl_runs: Sequence[Path] = (Path("runs/rl"),), rl_preset: str = "full",
                       ray_address: str | None = None, figures: bool = True,
                       progress: bool = True, command: str = "",
                       log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Measure, project and write ``out/results.json`` (and ``out/scaling.png``).

    Parameters
    ----------
    out : Path
        Output directory. Its ``work/`` subdirectory (the configurations' job stores) is
        emptied at the start and removed at the end.
    dataset : Path, optional
        The demo dataset; None: a synthetic one written to ``out/synthetic_dataset.h5``
        (4 settings x 15 demos).
    families : sequence of str, optional
        Families of the measured jobs (default: every registered family).
    primitives : sequence of int
        Primitives of the measured jobs.
    folds : int
        Folds of the measured jobs (at most the dataset's).
    budget : {"quick", "default"}
        Training budget of the measured jobs; ``max_steps`` overrides its max steps.
    max_steps : int, optional
    seed : int
        Master seed.
    backends : sequence of {"process", "ray"}
        Backends compared with serial (none: serial only, and no overheads in the
        projection).
    workers_list : sequence of int
        Worker counts measured.
    probe_jobs : int
        No-op jobs of the overhead probe (>= 2).
    workers : sequence of int
        Worker counts projected to.
    rl_runs : sequence of Path
        ``asm-envs rl benchmark`` output directories whose finished units give the RL
        per-unit times (read only).
    rl_preset : str
        RL preset projected.
    ray_address : str, optional
        Measure Ray on this running cluster instead of a local instance.
    figures : bool
        Write ``scaling.png``.
    progress : bool
    command : str
        The command line, recorded in results.json.
    log : callable, optional
        Where the one-line summary of the measured jobs goes (default: printed, flushed).

    Returns
    -------
    dict
        The results.json document: ``command``, ``machine`` (cores, load averages),
        ``dataset``, ``budget``, ``max_steps``, ``measured``, ``model``, ``projection``
        and ``files``. Its ``measured.runs[*].identical`` says whether every
        configuration's numbers equal the serial ones.
    """
    families = list(family_ids()) if families is None else list(families)
    work = out / "work"
    if work.exists():
        shutil.rmtree(work)  # a fresh start: nothing may be resumed
    work.mkdir(parents=True)
    load_start = os.getloadavg()
    fit_budget = resolve_budget(budget, max_steps)
    if dataset is None:
        dataset = write_synthetic_dataset(out / "synthetic_dataset.h5", **SYNTHETIC)

    # The serial share of the full benchmark, and its job list.
    share = full_benchmark_serial_share(dataset, family_ids(), (2, 3), seed, fit_budget)
    ds = load_dataset(dataset)
    fold_ids = list(range(min(folds, ds.n_folds)))
    jobs = build_jobs(ds, families, list(primitives), fold_ids, seed, fit_budget)
    (log or _say)(f"{len(jobs)} measured jobs ({len(families)} families x primitives "
                  f"{list(primitives)} x {len(fold_ids)} folds, budget {budget}"
                  f"{'' if max_steps is None else f', max {max_steps} steps'}); the full "
                  f"benchmark has {share['jobs']} jobs")

    runs, job_times = measure_backends(jobs, work, backends=backends,
                                       workers_list=workers_list, ray_address=ray_address,
                                       progress=progress)
    overheads = {b: measure_overheads(b, jobs=probe_jobs,
                                      ray_address=ray_address if b == "ray" else None)
                 for b in backends}
    for b, o in overheads.items():
        one = next((r for r in runs if r["backend"] == b and r["workers"] == 1), None)
        if one is not None:  # the same overhead seen in the real 1-worker run
            o["per_job_s_from_run"] = ((one["wall_s"] - o["fixed_s"]
                                        - sum(t["job_s"] for t in job_times)) / len(jobs))
    projected = project(job_times, share, overheads, workers=workers, rl_runs=rl_runs,
                        rl_preset=rl_preset)

    doc: dict[str, Any] = {
        "command": command,
        "machine": {"cpus": os.cpu_count(), "loadavg_start": list(load_start),
                    "loadavg_end": list(os.getloadavg())},
        "dataset": str(dataset), "budget": budget, "max_steps": fit_budget.max_steps,
        "measured": {"jobs": len(jobs), "runs": runs, "overheads": overheads,
                     "job_times": job_times,
                     "job_time_quantiles_s": quantiles([t["job_s"] for t in job_times]),
                     "full_benchmark_serial_share_s": share["serial_s"]},
        **projected,
    }
    files = {"results": str(out / "results.json")}
    if figures:
        files["figure"] = str(plot_scaling(doc, out / "scaling.png"))
    doc["files"] = files
    atomic_write_json(out / "results.json", doc)
    shutil.rmtree(work)
    return doc
