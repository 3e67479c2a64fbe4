"""Hyperparameter search of the feedback-model families on validation NMSE only (Ray Tune).

``asm-envs tune`` calls :func:`run_tuning`: for each family, Ray Tune runs trials suggested
by ``OptunaSearch`` (Optuna's TPE sampler, seeded); a trial (:func:`objective`) builds the
family's model with the suggested knobs and, for each (primitive, fold) of
:func:`tuning_sets`, fits it on the fold's training split (early stopping on its
validation split: the benchmark's own 85 / 7.5 / 7.5 split and seeds) and scores it on the
validation split. The objective is the mean validation NMSE over those pairs; the test
split and the held-out demos are never built. :func:`write_tuning` writes the best
configuration in the format ``asm-envs benchmark --config`` reads
(:func:`feedback_models.bench.write_config`) and every trial.

The search spaces are the families' registry rows (:attr:`Family.search_space
<feedback_models.registry.Family.search_space>`, :mod:`feedback_models.search_space`); a
family with none is not tunable (:func:`tunable_families`). Ray and Optuna (the ``dist``
extra) are imported inside the functions that use them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from asm_envs.atomic import atomic_write_json
from asm_envs.datasets import load_dataset

from .bench import (
    DEFAULT_BUDGET,
    QUICK_BUDGET,
    Budget,
    fold_rows,
    job_seed,
    make_model,
    overrides_to_json,
    roll_set,
    write_config,
    write_synthetic_dataset,
)
from .registry import FAMILIES, get_family
from .search_space import to_overrides as _decode

__all__ = [
    "METRIC",
    "TUNE_SYNTHETIC",
    "RayStartError",
    "describe_spaces",
    "format_tuning",
    "objective",
    "run_tuning",
    "search_space",
    "start_ray",
    "to_overrides",
    "tunable_families",
    "tune_family",
    "tuning_dataset",
    "tuning_sets",
    "write_tuning",
]

#: The metric every trial reports and the search minimises.
METRIC = "val_nmse"

#: The :func:`~feedback_models.bench.synthetic_demos` arguments of ``asm-envs tune
#: --synthetic``: 2 settings x 3 demos, short primitives (a smoke run, not a result).
TUNE_SYNTHETIC: dict[str, Any] = {"settings_deg": (2.5, 10.0), "demos_per_setting": 3,
                                  "durations_s": (0.5, 1.0, 1.0)}


class RayStartError(RuntimeError):
    """Ray could not be started locally or could not join the cluster asked for."""


def tunable_families() -> tuple[str, ...]:
    """The registered families with a search space, in table order."""
    return tuple(fid for fid, fam in FAMILIES.items() if fam.search_space)


def describe_spaces() -> str:
    """The search space of every tunable family, one line per knob (for ``--help``)."""
    lines = ["Search spaces, from feedback_models.registry:"]
    for fid in tunable_families():
        lines.append(f"  {fid}:")
        lines += [f"    {knob.describe()}" for knob in get_family(fid).search_space]
    return "\n".join(lines)


def search_space(family: str) -> dict[str, Any]:
    """The Ray Tune search space of ``family``: its registry row's knobs."""
    from ray import tune

    return {knob.name: knob.domain(tune) for knob in get_family(family).search_space}


def to_overrides(family: str, config: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """A trial's flat config as ``{"model": {...}, "training": {...}}`` overrides."""
    return _decode(get_family(family).search_space, config)


def tuning_dataset(out_dir: Path, dataset: Path, *, synthetic: bool = False) -> Path:
    """``dataset``, or with ``synthetic`` the :data:`TUNE_SYNTHETIC` dataset written to
    ``out_dir/synthetic_dataset.h5``."""
    if synthetic:
        return write_synthetic_dataset(Path(out_dir) / "synthetic_dataset.h5",
                                       **TUNE_SYNTHETIC)
    return Path(dataset)


def tuning_sets(dataset: Path, prims: Sequence[int], folds: Sequence[int], seed: int
                ) -> list[dict[str, Any]]:
    """Per (primitive, fold): the seed and the train and validation splits only.

    The benchmark's split (:func:`feedback_models.bench.fold_rows`, seeded by
    :func:`~feedback_models.bench.job_seed`), of which only ``train`` and ``val`` are
    kept: the test rows and the held-out demos never leave this function.

    Parameters
    ----------
    dataset : Path
        The dataset file.
    prims : sequence of int
        Primitives (2 and 3 in the paper).
    folds : sequence of int
        Leave-one-demo-out fold indices.
    seed : int
        Master seed.

    Returns
    -------
    list of dict
        ``{"prim", "fold", "seed", "sets": {"train": SupervisedSet, "val": ...}}``.
    """
    ds = load_dataset(dataset)
    out = []
    for prim in prims:
        st = ds.primitive(prim)
        for fold in folds:
            _, held = ds.leave_one_demo_out(fold)
            s = job_seed(seed, prim, fold)
            rows = fold_rows(st.demo, held, s)
            sets = {"train": roll_set(st, rows.train), "val": roll_set(st, rows.val)}
            out.append({"prim": prim, "fold": fold, "seed": s, "sets": sets})
    return out


def objective(config: dict[str, Any], *, family: str, budget: Any,
              data: list[dict[str, Any]]) -> dict[str, float]:
    """One trial: the mean validation NMSE of ``family`` with ``config`` over ``data``.

    Reported to Ray Tune (``tune.report``) and returned: ``val_nmse`` (the mean) and
    ``val_nmse_max`` over the (primitive, fold) pairs.
    """
    from ray import tune

    overrides = to_overrides(family, config)
    vals = []
    for item in data:
        model = make_model(family, budget, item["seed"], overrides=overrides)
        model.fit(item["sets"]["train"], item["sets"]["val"])
        vals.append(float(model.score(item["sets"]["val"])[0]))
    metrics = {METRIC: float(sum(vals) / len(vals)), "val_nmse_max": float(max(vals))}
    tune.report(metrics)
    return metrics


def tune_family(family: str, *, data: list[dict[str, Any]], budget: Any, samples: int,
                workers: int, seed: int, storage: Path) -> dict[str, Any]:
    """Run the search for one family (Ray must be initialised: :func:`start_ray`).

    Parameters
    ----------
    family : str
        A tunable family id.
    data : list of dict
        :func:`tuning_sets`.
    budget : Budget
        Training budget.
    samples : int
        Trials.
    workers : int
        Trials at once (one CPU each).
    seed : int
        Seed of Optuna's sampler.
    storage : Path
        Ray Tune's storage directory.

    Returns
    -------
    dict
        ``best`` (config and validation NMSE), ``overrides`` (the best config as
        overrides) and ``trials`` (each with its config and NMSE, or its error).

    Raises
    ------
    RuntimeError
        If no trial finished.
    """
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    trainable = tune.with_resources(
        tune.with_parameters(objective, family=family, budget=budget, data=data),
        {"cpu": 1})
    tuner = tune.Tuner(
        trainable, param_space=search_space(family),
        tune_config=tune.TuneConfig(
            search_alg=OptunaSearch(metric=METRIC, mode="min", seed=seed),
            num_samples=samples, max_concurrent_trials=workers),
        run_config=tune.RunConfig(name=f"tune_{family}", storage_path=str(storage.resolve()),
                                  verbose=0))
    grid = tuner.fit()
    trials: list[dict[str, Any]] = []
    for r in grid:  # type: ignore[attr-defined]  # ResultGrid iterates by __getitem__
        if r.error is not None or not r.metrics or METRIC not in r.metrics:
            trials.append({"config": dict(r.config or {}), "error": str(r.error)})
            continue
        trials.append({"config": {k: _plain(v) for k, v in r.config.items()},
                       METRIC: float(r.metrics[METRIC])})
    ok = [t for t in trials if METRIC in t and math.isfinite(t[METRIC])]
    if not ok:
        raise RuntimeError(f"{family}: no trial finished; see {storage}")
    best = min(ok, key=lambda t: t[METRIC])
    return {"best": best, "overrides": to_overrides(family, best["config"]),
            "trials": trials}


def _plain(v: Any) -> Any:
    """NumPy scalars (Tune's samples) as Python numbers."""
    return v.item() if hasattr(v, "item") else v


def start_ray(workers: int, ray_address: str | None = None) -> None:
    """Start a local Ray instance of ``workers`` CPUs, or join the cluster at ``ray_address``.

    Raises
    ------
    RayStartError
        If Ray cannot start or join (the message says what to do).
    """
    import ray

    try:
        if ray_address is None:
            ray.init(address="local", num_cpus=workers, include_dashboard=False,
                     log_to_driver=False)
        else:
            ray.init(address=ray_address, log_to_driver=False)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise RayStartError(f"--ray-address={ray_address!r} could not be used "
                            f"({type(exc).__name__}: {exc}); start a cluster with "
                            "`ray start --head`, or leave it unset for a local instance"
                            ) from exc


def run_tuning(families: Sequence[str], dataset: Path, out_dir: Path, *,
               synthetic: bool = False, prims: Sequence[int] = (2, 3), folds: int = 3,
               quick: bool = False, seed: int = 0, samples: int = 20, workers: int = 2,
               ray_address: str | None = None) -> dict[str, Any]:
    """Tune every family of ``families`` and write the best configuration and the trials.

    Parameters
    ----------
    families : sequence of str
        Tunable family ids (:func:`tunable_families`).
    dataset : Path
        The dataset file (ignored with ``synthetic``).
    out_dir : Path
        Output directory: ``best_config.json``, ``trials.json`` and Ray's
        ``ray_results/``.
    synthetic : bool
        Tune on the small SYNTHETIC dataset of :func:`tuning_dataset` (a smoke run).
    prims : sequence of int
        Primitives.
    folds : int
        The validation splits of the first ``folds`` folds (at most ``K``) enter the
        objective.
    quick : bool
        The benchmark's ``--quick`` budget instead of the default one.
    seed : int
        Master seed: the folds' splits and model seeds, and Optuna's sampler.
    samples : int
        Trials per family.
    workers : int
        Trials at once; the CPUs of a local Ray instance.
    ray_address : str, optional
        Join this running Ray cluster instead of starting a local instance.

    Returns
    -------
    dict
        ``found`` (per family: :func:`tune_family`'s result and ``wall_time_s``),
        ``overrides`` (per family), ``record`` (what ``best_config.json`` says of the
        search) and ``files`` (``config`` and ``trials`` paths).

    Raises
    ------
    RayStartError
        If Ray cannot start or join (nothing is written but the synthetic dataset).
    """
    out_dir = Path(out_dir)
    budget: Budget = QUICK_BUDGET if quick else DEFAULT_BUDGET
    data_path = tuning_dataset(out_dir, dataset, synthetic=synthetic)
    K = load_dataset(data_path).n_folds
    fold_ids = list(range(min(folds, K)))
    data = tuning_sets(data_path, list(prims), fold_ids, seed)
    start_ray(workers, ray_address)
    import ray

    t0 = time.perf_counter()
    found: dict[str, Any] = {}
    try:
        for fam in families:
            t = time.perf_counter()
            found[fam] = tune_family(fam, data=data, budget=budget, samples=samples,
                                     workers=workers, seed=seed,
                                     storage=out_dir / "ray_results")
            found[fam]["wall_time_s"] = time.perf_counter() - t
    finally:
        ray.shutdown()
    overrides = {f: r["overrides"] for f, r in found.items()}
    record = {
        "objective": f"mean validation NMSE over primitives {list(prims)} x "
                     f"folds {fold_ids} (train split fit, validation split score; test "
                     "and generalization rows never built)",
        "dataset": str(data_path), "synthetic": bool(synthetic),
        "budget": "quick" if quick else "default", "seed": seed,
        "samples": samples, "searcher": "ray.tune OptunaSearch (TPE)",
        "best": {f: r["best"] for f, r in found.items()},
        "wall_time_s": time.perf_counter() - t0,
    }
    files = write_tuning(out_dir, found, record)
    return {"found": found, "overrides": overrides, "record": record, "files": files}


def write_tuning(out_dir: Path, found: Mapping[str, Mapping[str, Any]],
                 record: Mapping[str, Any]) -> dict[str, Path]:
    """Write ``best_config.json`` (the best overrides, with ``record`` as its ``tuning``
    entry) and ``trials.json`` (every family's trials) into ``out_dir``; their paths."""
    overrides = {f: r["overrides"] for f, r in found.items()}
    config = write_config(Path(out_dir) / "best_config.json", overrides, tuning=dict(record))
    trials = Path(out_dir) / "trials.json"
    atomic_write_json(trials, {f: r["trials"] for f, r in found.items()})
    return {"config": config, "trials": trials}


def format_tuning(result: Mapping[str, Any]) -> str:
    """One line per family (best validation NMSE, its knobs, trials, time) and the files."""
    lines = []
    overrides = result["overrides"]
    for fam, r in result["found"].items():
        lines.append(f"{fam}: best validation NMSE {r['best'][METRIC]:.4f} with "
                     f"{overrides_to_json({fam: overrides[fam]})[fam]} "
                     f"({len(r['trials'])} trials, {r['wall_time_s']:.0f} s)")
    lines.append(f"wrote {result['files']['config']} and {result['files']['trials']}")
    return "\n".join(lines)
