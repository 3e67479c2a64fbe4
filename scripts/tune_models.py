#!/usr/bin/env python
"""Tune a feedback-model family's knobs with Ray Tune and Optuna, on validation NMSE only.

For each --family, Ray Tune runs --samples trials suggested by OptunaSearch (Optuna's TPE
sampler, seeded with --seed). A trial builds the family's model with the suggested knobs
and, for each primitive and each of the first --folds leave-one-demo-out folds, fits it on
the fold's training split (early stopping on its validation split, the benchmark's own
85 / 7.5 / 7.5 split and seeds) and scores it on the validation split. The objective is
the mean validation NMSE over those (primitive, fold) pairs. The test split and the
held-out (generalization) demos are never built, so this is honest model selection. One
caveat: the validation rows of fold k come from the demos other folds hold out, so a
configuration tuned on several folds has seen (through the validation NMSE only) demos
that the benchmark later holds out; use --folds 1 to tune on fold 0 alone.

Search spaces (what the families offer): each family's row in feedback_models/registry.py
holds its knobs (Family.search_space; the list below is read from it), and a family with
none is not tunable. PMNN-100 and the FFNNs search the learning rate lr, RMSProp's L2
penalty weight_decay (the paper's default is 0, no decay), dropout and the hidden width
(PMNN: one layer; FFNN: two layers, H and H/4). pmnn_6 keeps its 6 hidden units (its width
is what defines it); pmnn_0 has no hidden layer, so no dropout either. PCA+RBF trains
nothing by gradient: it searches the PCA variance kept and the number of phase kernels
n_phase (its ridge is already chosen by validation NMSE inside every fit). AE+RBF is not
tuned (its autoencoder has its own training).

The best configuration of every family goes to OUT/best_config.json, in the format
`benchmark_models.py --config` reads ({"config_version": 1, "families": {...}} plus a
"tuning" record: objective, trials, search space, seeds); OUT/trials.json lists every
trial with its validation NMSE. Ray runs locally with --workers CPUs (trials at once), or
joins the cluster at --ray-address (started with `ray start --head`).

Examples
--------
  python scripts/tune_models.py --family pmnn_100 pca_rbf --samples 20 --out runs/tune
  python scripts/tune_models.py --family pmnn_100 --quick --samples 8 --folds 1 --out /tmp/t
  python scripts/tune_models.py --family pca_rbf --synthetic --samples 2 --out /tmp/ts
  python scripts/benchmark_models.py --out runs/bench_tuned --config runs/tune/best_config.json
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

METRIC = "val_nmse"


def tunable_families() -> tuple[str, ...]:
    """The registered families with a search space, in table order."""
    from feedback_models.registry import FAMILIES

    return tuple(fid for fid, fam in FAMILIES.items() if fam.search_space)


def describe_spaces() -> str:
    """The search space of every tunable family, one line per knob (for --help)."""
    from feedback_models.registry import get_family

    lines = ["Search spaces, from feedback_models.registry:"]
    for fid in tunable_families():
        lines.append(f"  {fid}:")
        lines += [f"    {knob.describe()}" for knob in get_family(fid).search_space]
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line (see the module docstring)."""
    tunable = tunable_families()
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1] + "\n\n"
                                + describe_spaces(),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--family", nargs="+", required=True, choices=tunable, metavar="ID",
                   help="families to tune: " + ", ".join(tunable))
    p.add_argument("--out", type=Path, default=Path("runs/tune"), metavar="DIR",
                   help="output directory (default: runs/tune)")
    p.add_argument("--dataset", type=Path, default=Path("runs/dataset/dataset.h5"),
                   metavar="PATH", help="dataset file (default: runs/dataset/dataset.h5)")
    p.add_argument("--synthetic", action="store_true",
                   help="ignore --dataset; tune on a small SYNTHETIC dataset written to "
                        "OUT/synthetic_dataset.h5 (a smoke run, not a result)")
    p.add_argument("--samples", type=int, default=20, metavar="N",
                   help="trials per family (default: 20)")
    p.add_argument("--folds", type=int, default=3, metavar="N",
                   help="validation splits of the first N folds in the objective "
                        "(default: 3)")
    p.add_argument("--primitives", nargs="+", type=int, default=[2, 3], choices=[1, 2, 3],
                   metavar="I", help="primitives (default: 2 3)")
    p.add_argument("--quick", action="store_true",
                   help="the benchmark's --quick budget (max 600 steps) instead of the "
                        "default (max 4000)")
    p.add_argument("--seed", type=int, default=0,
                   help="master seed: the folds' splits and model seeds, and Optuna's "
                        "sampler (default: 0)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="trials at once, one CPU each; the CPUs of the local Ray instance "
                        "(default: 2)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="join a running Ray cluster (`ray start --head`; HOST:6379 or auto) "
                        "instead of starting a local one")
    args = p.parse_args(argv)
    for name in ("samples", "folds", "workers"):
        if getattr(args, name) < 1:
            p.error(f"--{name}={getattr(args, name)} is out of range; allowed: integers >= 1")
    if args.ray_address is not None and not args.ray_address.strip():
        p.error("--ray-address='' is out of range; allowed: HOST:PORT, ray://HOST:PORT or auto")
    if not args.synthetic and not args.dataset.is_file():
        p.error(f"--dataset {args.dataset}: no such file (collect it with "
                "scripts/collect_demos.py, or use --synthetic)")
    return args


def search_space(family: str) -> dict[str, Any]:
    """The Ray Tune search space of ``family``: its registry row's knobs."""
    from ray import tune

    from feedback_models.registry import get_family

    return {knob.name: knob.domain(tune) for knob in get_family(family).search_space}


def to_overrides(family: str, config: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """A trial's flat config as ``{"model": {...}, "training": {...}}`` overrides."""
    from feedback_models.registry import get_family
    from feedback_models.search_space import to_overrides as decode

    return decode(get_family(family).search_space, config)


def tuning_sets(dataset: Path, prims: list[int], folds: list[int], seed: int
                ) -> list[dict[str, Any]]:
    """Per (primitive, fold): the seed and the train and validation splits only.

    The benchmark's split (:func:`feedback_models.bench.fold_rows`, seeded by
    :func:`~feedback_models.bench.job_seed`), of which only ``train`` and ``val`` are
    kept: the test rows and the held-out demos never leave this function.
    """
    from asm_envs.datasets import load_dataset
    from feedback_models.bench import fold_rows, job_seed, roll_set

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

    Reported to Ray Tune (``tune.report``) and returned.
    """
    from ray import tune

    from feedback_models.bench import make_model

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
    """Run the search for one family; the best overrides and every trial."""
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
    trials = []
    for r in grid:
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


def main(argv: list[str] | None = None) -> int:
    """Tune every --family; returns the exit status."""
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args))


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`main`, with ``args.out`` locked (one writer at a time)."""
    import ray

    from asm_envs.atomic import atomic_write_json
    from feedback_models.bench import (
        DEFAULT_BUDGET,
        QUICK_BUDGET,
        overrides_to_json,
        write_config,
        write_synthetic_dataset,
    )

    budget = QUICK_BUDGET if args.quick else DEFAULT_BUDGET
    dataset = (write_synthetic_dataset(args.out / "synthetic_dataset.h5",
                                       settings_deg=(2.5, 10.0), demos_per_setting=3,
                                       durations_s=(0.5, 1.0, 1.0))
               if args.synthetic else args.dataset)
    from asm_envs.datasets import load_dataset

    K = load_dataset(dataset).n_folds
    folds = list(range(min(args.folds, K)))
    data = tuning_sets(dataset, args.primitives, folds, args.seed)
    try:
        if args.ray_address is None:
            ray.init(address="local", num_cpus=args.workers, include_dashboard=False,
                     log_to_driver=False)
        else:
            ray.init(address=args.ray_address, log_to_driver=False)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        print(f"error: --ray-address={args.ray_address!r} could not be used "
              f"({type(exc).__name__}: {exc}); start a cluster with "
              "`ray start --head`, or leave it unset for a local instance",
              file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    found: dict[str, Any] = {}
    try:
        for fam in args.family:
            t = time.perf_counter()
            found[fam] = tune_family(fam, data=data, budget=budget,
                                     samples=args.samples, workers=args.workers,
                                     seed=args.seed, storage=args.out / "ray_results")
            found[fam]["wall_time_s"] = time.perf_counter() - t
    finally:
        ray.shutdown()
    overrides = {f: r["overrides"] for f, r in found.items()}
    record = {
        "objective": f"mean validation NMSE over primitives {args.primitives} x "
                     f"folds {folds} (train split fit, validation split score; test "
                     "and generalization rows never built)",
        "dataset": str(dataset), "synthetic": bool(args.synthetic),
        "budget": "quick" if args.quick else "default", "seed": args.seed,
        "samples": args.samples, "searcher": "ray.tune OptunaSearch (TPE)",
        "best": {f: r["best"] for f, r in found.items()},
        "wall_time_s": time.perf_counter() - t0,
    }
    path = write_config(args.out / "best_config.json", overrides, tuning=record)
    atomic_write_json(args.out / "trials.json",
                      {f: r["trials"] for f, r in found.items()})
    for fam, r in found.items():
        print(f"{fam}: best validation NMSE {r['best'][METRIC]:.4f} with "
              f"{overrides_to_json({fam: r['overrides']})[fam]} "
              f"({len(r['trials'])} trials, {r['wall_time_s']:.0f} s)")
    print(f"wrote {path} and {args.out / 'trials.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
