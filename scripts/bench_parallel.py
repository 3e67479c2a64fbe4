#!/usr/bin/env python
"""Scaling of the execution layer (asm_envs.parallel), measured and projected.

Measured, in one run, on real jobs of the feedback-model benchmark (feedback_models.bench:
one (family, primitive, fold) fit each, by default the 7 families x primitive 2 x fold 0 at
the --quick budget):

* the serial time (backend serial, in this process) and each job's own time (the
  per-job time distribution);
* the process pool and Ray at 1 and 2 workers (--workers-list), as a speedup over that
  serial time; every configuration starts from an empty output directory, so nothing is
  resumed, and its results must equal the serial ones bit for bit;
* the fixed start-up and the per-job overhead of each backend, from a probe run of
  --probe-jobs no-op jobs on 1 worker (each job imports the benchmark's job module, so
  the first one pays the worker's imports): start-up = time to the first job's end
  (for Ray: ray.init, worker start and imports; for the pool: spawn and imports),
  per-job overhead = median gap between the ends of consecutive jobs, shut-down = from
  the last job's end to run_jobs returning (counted with the start-up);
* the serial share of the full benchmark: loading the dataset, building all its jobs
  (7 families x 2 primitives x K folds) and hashing their data, in this process.

Projected, from those figures only: the wall time of the full model benchmark (210 jobs
for K = 15) and of the RL benchmark's `full` preset (baselines.benchmark.plan_units) on
16, 64 and 256 workers (--project). Model: Amdahl's law with the measured serial share s,
the backend's fixed start-up c and per-job overhead o, the parallel part scheduled
longest first on N workers (what run_jobs does with the benchmark's job order), so it
cannot beat the longest job:

    T(N) = s + c + makespan_LPT({t_j + o}, N),   T_serial = s + sum_j t_j.

The full benchmark's t_j: each (family, primitive) job time measured here, repeated for
every fold (a primitive that was not measured takes the family's mean over the measured
ones), at the measured budget. The RL units' t_j: the wall time of a finished unit of the
same method in --rl-runs (read only; the one with the most env episodes), scaled linearly
by its env episodes (training + learning-curve + evaluation episodes; the nominal
references by their episodes; the speed probe by its steps). Methods without a measured
unit are listed and left out. The RL serial share is not measured (taken as 0).

Outputs in --out: results.json (every measurement and the projection), scaling.png
(per-job times, measured speedups, projected wall times) and, printed, the tables.
The machine (cores, load average) is recorded: on a shared, loaded machine the speedups
are lower than on an idle one.

Examples
--------
  python scripts/bench_parallel.py --out runs/bench_parallel
  python scripts/bench_parallel.py --out /tmp/bp --synthetic --families pmnn_0 pca_rbf
  python scripts/bench_parallel.py --out runs/bench_parallel --folds 2 --primitives 2 3 \\
      --rl-runs runs/rl runs/rl_smoke
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import shlex
import shutil
import statistics
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

#: Backends compared against the serial run.
PARALLEL_BACKENDS = ("process", "ray")


# ------------------------------------------------------------------------ the model


def lpt_makespan(durations: Sequence[float], workers: int) -> float:
    """Wall time [s] of jobs of the given durations on ``workers`` workers, longest first.

    Each job goes to the worker that frees up first (list scheduling of the jobs sorted
    by decreasing duration, LPT), as a pool or Ray does with the benchmark's job order.

    Parameters
    ----------
    durations : sequence of float
        Job durations [s], each >= 0.
    workers : int
        Workers (>= 1).

    Returns
    -------
    float
        The time [s] at which the last job ends (0 for no jobs).
    """
    if workers < 1:
        raise ValueError(f"workers={workers!r} is out of range; allowed: integers >= 1")
    if any(d < 0 for d in durations):
        raise ValueError("durations must be >= 0 [s]")
    free = [0.0] * min(workers, max(1, len(durations)))
    heapq.heapify(free)
    end = 0.0
    for d in sorted(durations, reverse=True):
        t = heapq.heappop(free) + d
        end = max(end, t)
        heapq.heappush(free, t)
    return end


def project_wall_time(durations: Sequence[float], workers: Sequence[int], *,
                      serial_s: float = 0.0, startup_s: float = 0.0,
                      per_job_s: float = 0.0) -> dict[str, Any]:
    """Projected wall time [s] of a job list on N workers (module docstring's model).

    Parameters
    ----------
    durations : sequence of float
        Each job's own time [s].
    workers : sequence of int
        Worker counts N to project to.
    serial_s : float
        Serial share s [s]: work of the driver that does not parallelise.
    startup_s : float
        Fixed start-up (and shut-down) c of the backend [s].
    per_job_s : float
        Per-job overhead o [s], added to every job (negative values count as 0).

    Returns
    -------
    dict
        ``serial_s`` (T_serial = s + sum t_j), ``work_s`` (sum t_j), ``serial_fraction``
        (s / T_serial, Amdahl's f), ``longest_job_s``, ``jobs`` and ``wall_s``:
        ``{str(N): T(N)}``, with ``speedup``: ``{str(N): T_serial / T(N)}``.
    """
    o = max(0.0, float(per_job_s))
    work = float(sum(durations))
    t_serial = float(serial_s) + work
    wall = {str(n): float(serial_s) + float(startup_s)
            + lpt_makespan([d + o for d in durations], int(n)) for n in workers}
    return {"jobs": len(durations), "work_s": work, "serial_s": t_serial,
            "serial_fraction": float(serial_s) / t_serial if t_serial > 0 else 0.0,
            "longest_job_s": max(durations, default=0.0), "wall_s": wall,
            "speedup": {n: t_serial / w if w > 0 else float("nan") for n, w in wall.items()}}


# ------------------------------------------------------------------ measurements


def probe_job(*, index: int) -> dict[str, Any]:
    """A no-op job that imports the benchmark's job module: its end time and worker.

    Parameters
    ----------
    index : int
        The job's position (returned, so results can be checked for order).

    Returns
    -------
    dict
        ``index``, ``end_unix`` (wall-clock time at its end [s since the epoch]; the
        workers of a local run share the driver's clock) and ``pid``.
    """
    import feedback_models.bench.jobs  # noqa: F401 - the imports a real job pays

    return {"index": int(index), "end_unix": time.time(), "pid": os.getpid()}


def measure_overheads(backend: str, *, jobs: int = 20, ray_address: str | None = None,
                      ) -> dict[str, Any]:
    """Fixed start-up and per-job overhead of ``backend`` on 1 worker (no-op jobs).

    Parameters
    ----------
    backend : {"serial", "process", "ray"}
        The backend, started from scratch by :func:`asm_envs.parallel.run_jobs` (a local
        Ray instance of 1 CPU unless ``ray_address``).
    jobs : int
        Probe jobs (>= 2).
    ray_address : str, optional
        A running Ray cluster to measure instead of a local instance.

    Returns
    -------
    dict
        ``startup_s`` (to the first job's end), ``per_job_s`` (median gap between
        consecutive job ends), ``per_job_s_p90``, ``shutdown_s`` (last job's end to the
        return), ``fixed_s`` (start-up + shut-down) and ``wall_s`` [s].
    """
    from asm_envs.parallel import Job, run_jobs

    t0 = time.time()
    res = run_jobs([Job(probe_job, {"index": i}, name=f"probe {i}") for i in range(jobs)],
                   backend, workers=1, ray_address=ray_address, progress=False)
    t1 = time.time()
    if [r["index"] for r in res] != list(range(jobs)):
        raise RuntimeError("probe results came back out of order")
    ends = sorted(r["end_unix"] for r in res)
    gaps = [b - a for a, b in zip(ends, ends[1:], strict=False)]
    startup, shutdown = ends[0] - t0, t1 - ends[-1]
    return {"backend": backend, "jobs": jobs, "startup_s": startup,
            "per_job_s": statistics.median(gaps),
            "per_job_s_p90": sorted(gaps)[int(0.9 * (len(gaps) - 1))],
            "shutdown_s": shutdown, "fixed_s": startup + shutdown, "wall_s": t1 - t0}


def _numbers(results: Sequence[Any]) -> list[Any]:
    """The numbers of a run's job results (what must not depend on the backend)."""
    return [(r.family, r.prim, r.fold, r.nmse, r.info,
             None if r.weights is None else r.weights.tolist()) for r in results]


def _quantiles(values: Sequence[float]) -> dict[str, float]:
    v = sorted(values)

    def q(p: float) -> float:
        return v[min(len(v) - 1, int(round(p * (len(v) - 1))))]

    return {"min": v[0], "p10": q(0.1), "median": statistics.median(v), "p90": q(0.9),
            "max": v[-1], "mean": statistics.fmean(v)}


def full_benchmark_serial_share(dataset: Path, families: Sequence[str],
                                prims: Sequence[int], seed: int, budget: Any,
                                ) -> dict[str, Any]:
    """Driver time [s] of the full benchmark before its jobs run: load, build, hash.

    Parameters
    ----------
    dataset : Path
    families, prims : sequence
        Of the full benchmark (all families, primitives 2 and 3).
    seed : int
    budget : Budget

    Returns
    -------
    dict
        ``serial_s``, ``jobs`` (the full benchmark's job count), ``folds`` (K) and the
        measured job durations' keys ``(family, prim)`` of every job (``job_keys``).
    """
    from asm_envs.datasets import load_dataset
    from feedback_models.bench import build_jobs
    from feedback_models.bench.jobs import job_key

    t0 = time.perf_counter()
    ds = load_dataset(dataset)
    jobs = build_jobs(ds, families, prims, list(range(ds.n_folds)), seed, budget)
    seen: set[int] = set()
    for j in jobs:  # the data digests run_benchmark_jobs computes, once per fold
        if id(j.sets) not in seen:
            seen.add(id(j.sets))
            job_key(j)
    return {"serial_s": time.perf_counter() - t0, "jobs": len(jobs), "folds": ds.n_folds,
            "job_keys": [(j.family, j.prim) for j in jobs]}


# ---------------------------------------------------------------------- RL preset


def _unit_episodes(doc: Mapping[str, Any]) -> int:
    """Env episodes a finished RL unit ran: training + learning curve + evaluation."""
    if doc.get("kind") == "nominal":
        return len(doc.get("records", []))
    curve = sum(len(p.get("records", [])) for p in doc.get("curve", []))
    return int(doc.get("episodes", 0)) + curve + len(doc.get("records", []))


def _full_unit_episodes(unit: Any, preset: Any) -> int:
    """Env episodes of a unit of ``preset`` (the same count as :func:`_unit_episodes`)."""
    from baselines.benchmark import all_tilts, eval_tilts
    from baselines.common import eval_seeds_for

    if unit.kind == "nominal":
        seeds = {s for k in range(preset.seeds)
                 for s in eval_seeds_for(k, max(preset.eval_seeds, preset.curve_seeds))}
        return len(all_tilts(preset)) * len(seeds)
    per_tilt = unit.tilt_deg is not None
    n_curve = 1 if per_tilt else len(preset.curve_tilts)
    n_eval = 1 if per_tilt else len(eval_tilts(preset))
    return (int(preset.budgets.get(unit.method, 0))
            + preset.curve_points * n_curve * preset.curve_seeds
            + n_eval * preset.eval_seeds)


def rl_unit_times(run_dirs: Sequence[Path], preset_name: str = "full") -> dict[str, Any]:
    """Estimated wall time [s] of every unit of an RL preset, from finished units.

    Parameters
    ----------
    run_dirs : sequence of Path
        Output directories of ``benchmark_rl.py`` runs (their ``units/**/result.json``
        are read, nothing is written).
    preset_name : str
        The preset to project.

    Returns
    -------
    dict
        ``units`` (the preset's unit count), ``durations_s`` (of the estimated units),
        ``per_method``: method -> {``units``, ``unit_s``, ``measured_s``,
        ``measured_episodes``, ``episodes``, ``source``}, and ``missing`` (methods
        without a measured unit, left out).
    """
    from baselines.benchmark import plan_units
    from baselines.config import get_preset
    from baselines.registry import METHODS

    preset = get_preset(preset_name)
    units = plan_units(preset, list(METHODS))
    best: dict[str, tuple[int, float, str, dict[str, Any]]] = {}
    for d in run_dirs:
        for f in sorted(Path(d).glob("units/**/result.json")):
            try:
                doc = json.loads(f.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            kind = doc.get("kind")
            key = ("nominal:" + str(doc.get("env_id")) if kind == "nominal" else
                   "speed" if kind == "speed" else str(doc.get("method")))
            size = (int(doc["speed"]["steps"]) if kind == "speed" else _unit_episodes(doc))
            if "wall_time_s" in doc and size > 0 and size > best.get(key, (0,))[0]:
                best[key] = (size, float(doc["wall_time_s"]), str(f), doc)
    per: dict[str, dict[str, Any]] = {}
    durations: list[float] = []
    missing: list[str] = []
    for u in units:
        key = ("nominal:" + u.method if u.kind == "nominal" else
               "speed" if u.kind == "speed" else u.method)
        if key not in best:
            if key not in missing:
                missing.append(key)
            continue
        size, wall, src, _ = best[key]
        full = preset.speed_steps if u.kind == "speed" else _full_unit_episodes(u, preset)
        t = wall * full / size
        durations.append(t)
        row = per.setdefault(key, {"units": 0, "unit_s": [], "measured_s": wall,
                                   "measured_size": size, "size": [], "source": src})
        row["units"] += 1
        row["unit_s"].append(t)
        row["size"].append(full)
    for row in per.values():
        row["unit_s"] = statistics.fmean(row["unit_s"])
        row["size"] = statistics.fmean(row["size"])
    return {"preset": preset_name, "units": len(units), "estimated_units": len(durations),
            "durations_s": durations, "per_method": per, "missing": missing}


# -------------------------------------------------------------------------- main


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line (see the module docstring)."""
    from feedback_models.registry import family_ids

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("runs/bench_parallel"), metavar="DIR",
                   help="output directory (default: runs/bench_parallel); its work/ "
                        "subdirectory is emptied at the start")
    p.add_argument("--dataset", type=Path, default=Path("runs/dataset/dataset.h5"),
                   metavar="PATH", help="dataset (default: runs/dataset/dataset.h5)")
    p.add_argument("--synthetic", action="store_true",
                   help="use a SYNTHETIC dataset written to OUT (4 settings x 15 demos, "
                        "as benchmark_models.py --synthetic) instead of --dataset")
    p.add_argument("--families", nargs="+", default=list(family_ids()), choices=family_ids(),
                   metavar="ID", help="families of the measured jobs (default: all)")
    p.add_argument("--primitives", nargs="+", type=int, default=[2], choices=[2, 3],
                   metavar="I", help="primitives of the measured jobs (default: 2)")
    p.add_argument("--folds", type=int, default=1, metavar="N",
                   help="folds of the measured jobs (default: 1)")
    p.add_argument("--budget", choices=("quick", "default"), default="quick",
                   help="training budget of the measured jobs (default: quick, as "
                        "benchmark_models.py --quick)")
    p.add_argument("--max-steps", type=int, default=None,
                   help="override the budget's max steps (and the autoencoder's)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    p.add_argument("--backends", nargs="*", default=list(PARALLEL_BACKENDS),
                   choices=PARALLEL_BACKENDS,
                   help="backends compared with serial (default: process ray; none: "
                        "serial only, and no overheads in the projection)")
    p.add_argument("--workers-list", nargs="+", type=int, default=[1, 2], metavar="N",
                   help="worker counts measured (default: 1 2)")
    p.add_argument("--probe-jobs", type=int, default=20, metavar="N",
                   help="no-op jobs of the overhead probe (default: 20)")
    p.add_argument("--project", nargs="+", type=int, default=[16, 64, 256], metavar="N",
                   help="worker counts projected to (default: 16 64 256)")
    p.add_argument("--rl-runs", nargs="*", type=Path, default=[Path("runs/rl")],
                   metavar="DIR", help="benchmark_rl.py output directories whose finished "
                   "units give the RL per-unit times (read only; default: runs/rl)")
    p.add_argument("--rl-preset", default="full", help="RL preset projected (default: full)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="measure Ray on this running cluster instead of a local instance")
    p.add_argument("--no-figures", action="store_true", help="skip scaling.png")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    args = p.parse_args(argv)
    for name in ("folds", "probe_jobs"):
        if getattr(args, name) < (2 if name == "probe_jobs" else 1):
            p.error(f"--{name.replace('_', '-')}={getattr(args, name)} is out of range")
    if any(n < 1 for n in [*args.workers_list, *args.project]):
        p.error("worker counts must be >= 1")
    if args.max_steps is not None and args.max_steps < 1:
        p.error(f"--max-steps={args.max_steps} must be >= 1")
    if args.ray_address is not None and "ray" not in args.backends:
        p.error("--ray-address needs ray among --backends")
    return args


def main(argv: list[str] | None = None) -> int:
    """Measure, project, write; returns the exit status."""
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args, argv))


def _run(args: argparse.Namespace, argv: list[str] | None) -> int:
    from dataclasses import replace

    from asm_envs.atomic import atomic_write_json
    from asm_envs.datasets import load_dataset
    from feedback_models.bench import (
        DEFAULT_BUDGET,
        QUICK_BUDGET,
        build_jobs,
        write_synthetic_dataset,
    )
    from feedback_models.bench.jobs import run_benchmark_jobs
    from feedback_models.registry import family_ids

    out: Path = args.out
    work = out / "work"
    if work.exists():
        shutil.rmtree(work)  # a fresh start: nothing may be resumed
    work.mkdir(parents=True)
    load_start = os.getloadavg()
    budget = QUICK_BUDGET if args.budget == "quick" else DEFAULT_BUDGET
    if args.max_steps is not None:
        budget = replace(budget, max_steps=args.max_steps,
                         ae_max_steps=min(budget.ae_max_steps, args.max_steps))
    if args.synthetic:
        dataset = write_synthetic_dataset(out / "synthetic_dataset.h5",
                                          demos_per_setting=15, durations_s=(2.6, 3.7, 3.6))
    elif not args.dataset.is_file():
        print(f"error: {args.dataset} is missing (collect it with scripts/collect_demos.py, "
              "or pass --synthetic)", file=sys.stderr)
        return 2
    else:
        dataset = args.dataset
    progress = not args.no_progress

    # The serial share of the full benchmark, and its job list.
    share = full_benchmark_serial_share(dataset, family_ids(), (2, 3), args.seed, budget)
    ds = load_dataset(dataset)
    folds = list(range(min(args.folds, ds.n_folds)))
    jobs = build_jobs(ds, args.families, args.primitives, folds, args.seed, budget)
    print(f"{len(jobs)} measured jobs ({len(args.families)} families x primitives "
          f"{args.primitives} x {len(folds)} folds, budget {args.budget}"
          f"{'' if args.max_steps is None else f', max {args.max_steps} steps'}); the full "
          f"benchmark has {share['jobs']} jobs", flush=True)

    def timed(backend: str, workers: int) -> tuple[float, list[Any]]:
        t0 = time.perf_counter()
        res = run_benchmark_jobs(jobs, work / f"{backend}_{workers}", backend=backend,
                                 workers=workers, ray_address=args.ray_address
                                 if backend == "ray" else None, progress=progress)
        return time.perf_counter() - t0, res

    serial_s, serial_res = timed("serial", 1)
    job_times = [{"family": r.family, "prim": r.prim, "fold": r.fold, "job_s": r.wall_s}
                 for r in serial_res]
    runs = [{"backend": "serial", "workers": 1, "wall_s": serial_s, "speedup": 1.0,
             "job_s_median": statistics.median(r.wall_s for r in serial_res),
             "identical": True}]
    ref = _numbers(serial_res)
    for backend in args.backends:
        for w in args.workers_list:
            wall, res = timed(backend, w)
            runs.append({"backend": backend, "workers": w, "wall_s": wall,
                         "speedup": serial_s / wall,
                         "job_s_median": statistics.median(r.wall_s for r in res),
                         "identical": _numbers(res) == ref})
    overheads = {b: measure_overheads(b, jobs=args.probe_jobs,
                                      ray_address=args.ray_address if b == "ray" else None)
                 for b in args.backends}
    for b, o in overheads.items():
        one = next((r for r in runs if r["backend"] == b and r["workers"] == 1), None)
        if one is not None:  # the same overhead seen in the real 1-worker run
            o["per_job_s_from_run"] = ((one["wall_s"] - o["fixed_s"]
                                        - sum(t["job_s"] for t in job_times)) / len(jobs))

    # Projection: the full benchmark from the measured (family, prim) times; the RL preset.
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
    bench_proj = project_wall_time(durations, args.project, serial_s=share["serial_s"],
                                   startup_s=c, per_job_s=o)
    bench_proj.update(full_jobs=share["jobs"], folds=share["folds"],
                      families_not_measured=unmeasured)
    rl = rl_unit_times(args.rl_runs, args.rl_preset)
    rl_proj = project_wall_time(rl["durations_s"], args.project, serial_s=0.0,
                                startup_s=c, per_job_s=o)
    rl_proj.update({k: v for k, v in rl.items() if k != "durations_s"})

    doc = {
        "command": shlex.join([Path(sys.argv[0]).name,
                               *(argv if argv is not None else sys.argv[1:])]),
        "machine": {"cpus": os.cpu_count(), "loadavg_start": list(load_start),
                    "loadavg_end": list(os.getloadavg())},
        "dataset": str(dataset), "budget": args.budget, "max_steps": budget.max_steps,
        "measured": {"jobs": len(jobs), "runs": runs, "overheads": overheads,
                     "job_times": job_times,
                     "job_time_quantiles_s": _quantiles([t["job_s"] for t in job_times]),
                     "full_benchmark_serial_share_s": share["serial_s"]},
        "model": {"formula": "T(N) = s + c + makespan_LPT({t_j + o}, N); "
                             "T_serial = s + sum_j t_j",
                  "backend": model_backend, "startup_s": c, "per_job_s": max(0.0, o)},
        "projection": {"benchmark": bench_proj, "rl": rl_proj},
    }
    tables = format_tables(doc)
    files = {"results": str(out / "results.json")}
    if not args.no_figures:
        files["figure"] = str(plot(doc, out / "scaling.png"))
    doc["files"] = files
    atomic_write_json(out / "results.json", doc)
    shutil.rmtree(work)
    print(tables)
    print("wrote", *files.values(), sep="\n  ")
    return 0 if all(r["identical"] for r in runs) else 1


def format_tables(doc: Mapping[str, Any]) -> str:
    """The measured and projected figures of a results.json document, as Markdown."""
    m = doc["measured"]
    lines = [f"Measured ({m['jobs']} jobs; {doc['machine']['cpus']} CPUs, load average "
             f"{doc['machine']['loadavg_start'][0]:.1f} at the start):", "",
             "| backend | workers | wall [s] | speedup vs serial | median job [s] | "
             "same numbers |", "|---|---|---|---|---|---|"]
    for r in m["runs"]:
        lines.append(f"| {r['backend']} | {r['workers']} | {r['wall_s']:.1f} | "
                     f"{r['speedup']:.2f} | {r['job_s_median']:.2f} | "
                     f"{'yes' if r['identical'] else 'NO'} |")
    lines += ["", "| backend | start-up + shut-down [s] | per-job overhead, median [s] | "
              "per-job overhead, p90 [s] | per-job overhead from the 1-worker run [s] |",
              "|---|---|---|---|---|"]
    for b, o in m["overheads"].items():
        run = o.get("per_job_s_from_run")
        lines.append(f"| {b} | {o['fixed_s']:.2f} | {o['per_job_s']:.4f} | "
                     f"{o['per_job_s_p90']:.4f} | "
                     f"{'' if run is None else f'{run:.2f}'} |")
    q = m["job_time_quantiles_s"]
    lines += ["", "Per-job time (serial) [s]: " + ", ".join(f"{k} {v:.2f}"
                                                             for k, v in q.items()),
              f"Serial share of the full benchmark (load, build, hash its jobs): "
              f"{m['full_benchmark_serial_share_s']:.2f} s", ""]
    md = doc["model"]
    lines += [f"Projected ({md['formula']}; c = {md['startup_s']:.2f} s and o = "
              f"{md['per_job_s']:.4f} s of {md['backend']}):", ""]
    proj = doc["projection"]
    ns = list(proj["benchmark"]["wall_s"])
    lines += ["| work | jobs | serial [s] | " + " | ".join(f"{n} workers [s] (speedup)"
                                                            for n in ns) + " |",
              "|---|---|---|" + "---|" * len(ns)]
    for name, p in (("model benchmark", proj["benchmark"]),
                    (f"RL `{proj['rl']['preset']}` preset", proj["rl"])):
        lines.append(f"| {name} | {p['jobs']} | {p['serial_s']:.0f} | " + " | ".join(
            f"{p['wall_s'][n]:.0f} ({p['speedup'][n]:.1f}x)" for n in ns) + " |")
    rl = proj["rl"]
    lines.append("")
    lines.append(f"RL: {rl['estimated_units']} of the preset's {rl['units']} units "
                 f"estimated; longest {rl['longest_job_s']:.0f} s"
                 + (f"; no measured unit for {', '.join(rl['missing'])} (left out)"
                    if rl["missing"] else ""))
    b = proj["benchmark"]
    if b["families_not_measured"]:
        lines.append(f"Benchmark: families not measured, left out: "
                     f"{', '.join(b['families_not_measured'])}")
    return "\n".join(lines)


def plot(doc: Mapping[str, Any], path: Path) -> Path:
    """Per-job times, measured speedups and projected wall times, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = doc["measured"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    fams: dict[str, list[float]] = {}
    for t in m["job_times"]:
        fams.setdefault(t["family"], []).append(t["job_s"])
    for i, v in enumerate(fams.values()):
        ax[0].scatter([i] * len(v), v, color="C0")
    ax[0].set_xticks(range(len(fams)), list(fams), rotation=30, ha="right")
    ax[0].set_ylabel("job time, serial [s]")
    ax[0].set_title("per-job time")
    runs = [r for r in m["runs"] if r["backend"] != "serial"]
    ax[1].bar(range(len(runs)), [r["speedup"] for r in runs],
              color=["C1" if r["backend"] == "process" else "C2" for r in runs])
    ax[1].set_xticks(range(len(runs)), [f"{r['backend']}\n{r['workers']} w" for r in runs])
    ax[1].axhline(1.0, color="k", lw=0.8)
    ax[1].set_ylabel("speedup vs serial (same run)")
    ax[1].set_title(f"measured, {doc['machine']['cpus']} CPUs, load "
                    f"{doc['machine']['loadavg_start'][0]:.1f}")
    for name, p in (("model benchmark", doc["projection"]["benchmark"]),
                    ("RL " + doc["projection"]["rl"]["preset"], doc["projection"]["rl"])):
        ns = [int(n) for n in p["wall_s"]]
        ax[2].plot([1, *ns], [p["serial_s"], *p["wall_s"].values()], "o-", label=name)
    ax[2].set_xscale("log")
    ax[2].set_yscale("log")
    ax[2].set_xlabel("workers")
    ax[2].set_ylabel("projected wall time [s]")
    ax[2].set_title("projected (Amdahl + overheads, LPT)")
    ax[2].legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    sys.exit(main())
