#!/usr/bin/env python
"""Benchmark the feedback-model families with the paper's leave-one-demo-out test.

Reproduces Section "Experiments" of Sutanto et al. (ICRA 2018): Table I (PMNN-100) and
the figure "nmse_and_dominant_features" (PMNN vs FFNN, separated vs embedded features,
dominant hidden features per phase kernel), on the default simulated dataset.

Protocol. K = the dataset's demos per setting (15). In fold k the k-th demo of every
setting is the generalization set; the other demos' pairs are shuffled (seeded) and split
85 / 7.5 / 7.5 into train / validation / test. Per primitive (2 and 3), the roll coupling
term C[:, ROLL_AXIS] is learnt as a 1-D output from dS (38 electrodes) and the phase.
Families: pmnn_100 PMNN(hidden=(100,)), pmnn_6 PMNN(hidden=(6,)), pmnn_0 PMNN(hidden=()),
ffnn FFNN((100, 25)), ffnn_phase FFNN((100, 25), phase_inputs=True), pca_rbf PCA (99 %
variance) + phase-modulated linear layer, ae_rbf autoencoder (latent = PCA dimension) +
the same layer.

Selection. By default models are selected by validation NMSE (honest): early stopping
restores the best-validation weights, the RBF families pick their ridge by validation
NMSE. --paper-protocol reports instead, as the paper did, the train/val/test/gen NMSE at
the evaluation step with the lowest *generalization* NMSE (RBF families: the ridge with
the lowest generalization NMSE); it selects on held-out data and is labelled OPTIMISTIC
everywhere. Both protocols come from the same training runs and both are saved in
results.json under results_by_protocol; "results" holds the chosen one.

Outputs in --out: results.json (results[family][prim][split] = {mean, std, folds}, split
in train/val/test/gen; paired PMNN-100 comparisons: wins out of K and a two-sided
Wilcoxon signed-rank p-value on the per-fold generalization NMSE; PCA dimensions per
primitive; dataset path and metadata digest, K, seeds, budget, wall times), table.md
(Table I with the paper's numbers beside ours, all families' generalization NMSE, the
paired comparisons) and nmse_and_dominant_features.png. Tables are also printed.

Training. RMSProp, tanh, dropout 0.5 (the paper's), mini-batches of 128, learning rate
1e-2 for every PMNN/FFNN family: at the library default 1e-3 the PMNNs are far from
converged within the step budget (PMNN-6 and PMNN-0 stay near NMSE 1), while FFNN gives
the same NMSE at both rates. The dominant-features panel uses PMNN-100 of the first fold
run (fold 0), with its best-validation weights.

Runtime. Jobs (family, primitive, fold) run through asm_envs.parallel.run_jobs on
--backend: serial (this process), process (--workers spawned processes, the default) or
ray (Ray tasks on a local instance of --workers CPUs, or on the cluster at --ray-address),
one torch and one BLAS thread each, longest first, with a progress bar. Each job's result
is written atomically to OUT/jobs/ when it finishes; rerunning the same command into the
same --out resumes (finished jobs are not redone; a job whose stored result came from
another seed, budget, --config or dataset is). A job that raises is reported with its
arguments and traceback and the others still finish (exit status 1). The default budget
(max 4000 steps, evaluation every 100, patience 10 evaluations) keeps the full benchmark
within about 15 minutes on 2 cores; --quick (3 folds, max 600 steps) runs in under 2
minutes. Results are deterministic for a given --seed and independent of --backend and
--workers (bit for bit).

Knob overrides. --config FILE reads per-family overrides of the model and training knobs,
e.g. the best configuration scripts/tune_models.py writes:
  {"config_version": 1,
   "families": {"pmnn_100": {"model": {"hidden": [50]},
                             "training": {"lr": 0.004, "dropout": 0.3}},
                "pca_rbf": {"model": {"variance": 0.95, "n_phase": 30}}}}
"model" knobs are the family class's constructor arguments (PMNN: hidden, n_phase; FFNN:
hidden, phase_inputs; PCA+RBF: variance, ridge, n_phase, components; ...), "training"
knobs are TrainingConfig fields (dropout, lr, batch_size, ...) and replace the budget's.
The overrides are recorded in results.json (metadata.overrides).

Examples
--------
  python scripts/benchmark_models.py --out runs/benchmark
  python scripts/benchmark_models.py --out runs/benchmark_paper --paper-protocol
  python scripts/benchmark_models.py --out /tmp/bq --quick --families pmnn_100 ffnn
  python scripts/benchmark_models.py --out /tmp/bs --synthetic --quick   # no simulator
  python scripts/benchmark_models.py --out runs/benchmark --backend ray --workers 2
  python scripts/benchmark_models.py --out runs/benchmark --backend ray --ray-address auto
  python scripts/benchmark_models.py --out runs/bench_tuned --config runs/tune/best_config.json
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line (see the module docstring)."""
    from asm_envs.parallel import add_backend_arguments, check_backend_arguments
    from feedback_models.registry import family_ids

    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("runs/benchmark"), metavar="DIR",
                   help="output directory (default: runs/benchmark)")
    p.add_argument("--dataset", type=Path, default=Path("runs/dataset/dataset.h5"),
                   metavar="PATH",
                   help="dataset file (default: runs/dataset/dataset.h5); if it is missing it "
                        "is collected with scripts/collect_demos.py's defaults (needs the "
                        "default skill and the simulator), unless --no-collect")
    p.add_argument("--no-collect", action="store_true",
                   help="fail instead of collecting a missing dataset")
    p.add_argument("--synthetic", action="store_true",
                   help="ignore --dataset; write and use a SYNTHETIC dataset (4 settings x 15 "
                        "demos, phase-dependent ground truth) in OUT/synthetic_dataset.h5: a "
                        "smoke run without the simulator, not a result")
    p.add_argument("--families", nargs="+", default=list(family_ids()), choices=family_ids(),
                   metavar="ID", help="families to run (default: all): " + ", ".join(family_ids()))
    p.add_argument("--primitives", nargs="+", type=int, default=[2, 3], choices=[1, 2, 3],
                   metavar="I", help="primitives (default: 2 3)")
    p.add_argument("--folds", type=int, default=None, metavar="N",
                   help="run only the first N folds (default: all K; --quick: 3)")
    p.add_argument("--paper-protocol", action="store_true",
                   help="report the NMSEs at the step with the lowest generalization NMSE, as "
                        "the paper did (OPTIMISTIC); default: selection by validation NMSE")
    p.add_argument("--quick", action="store_true",
                   help="CI smoke budget: 3 folds, max 600 steps, evaluation every 50, "
                        "patience 12, autoencoder max 300 steps")
    p.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    add_backend_arguments(p, workers_help="jobs at once, one torch and BLAS thread each")
    p.add_argument("--config", type=Path, default=None, metavar="JSON",
                   help="per-family knob overrides (see 'Knob overrides' below; "
                        "scripts/tune_models.py writes one)")
    p.add_argument("--max-steps", type=int, default=None,
                   help="max RMSProp steps of PMNN/FFNN (default 4000; --quick 600)")
    p.add_argument("--eval-every", type=int, default=None,
                   help="steps between evaluations (default 100; --quick 50)")
    p.add_argument("--patience", type=int, default=None,
                   help="evaluations without a better validation NMSE before stopping "
                        "(default 10; --quick 12)")
    p.add_argument("--lr", type=float, default=None,
                   help="RMSProp learning rate of PMNN/FFNN (default 1e-2)")
    p.add_argument("--ae-max-steps", type=int, default=None,
                   help="max steps of the AE+RBF autoencoder (default 2000; --quick 300)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figure")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = p.parse_args(argv)
    check_backend_arguments(p, args)
    if args.config is not None:
        from asm_envs.errors import AsmEnvsError
        from feedback_models.bench import read_config

        try:
            args.overrides = read_config(args.config)
        except AsmEnvsError as exc:
            p.error(f"--config {args.config}: {exc}")
        missing = sorted(set(args.overrides) - set(args.families))
        if missing:
            p.error(f"--config {args.config} overrides {missing}, which are not among "
                    f"--families {' '.join(args.families)}")
    else:
        args.overrides = {}
    if args.lr is not None and not args.lr > 0:
        p.error(f"--lr={args.lr} must be > 0")
    if args.folds is not None and args.folds < 1:
        p.error(f"--folds={args.folds} must be >= 1")
    for name in ("max_steps", "eval_every", "patience", "ae_max_steps"):
        v = getattr(args, name)
        if v is not None and v < 1:
            p.error(f"--{name.replace('_', '-')}={v} must be >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns the exit status."""
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked
    from asm_envs.parallel import JobsFailedError

    return run_locked(args.out, lambda: _run(args, argv), failures={JobsFailedError: 1})


def _run(args: argparse.Namespace, argv: list[str] | None) -> int:
    """The work of :func:`main`, with ``args.out`` locked."""
    from dataclasses import replace

    from asm_envs.datasets import load_dataset
    from feedback_models.bench import (
        DEFAULT_BUDGET,
        QUICK_BUDGET,
        ensure_dataset,
        format_tables,
        run_benchmark,
        write_synthetic_dataset,
    )

    budget = QUICK_BUDGET if args.quick else DEFAULT_BUDGET
    overrides = {k: getattr(args, k) for k in ("max_steps", "eval_every", "patience",
                                               "ae_max_steps", "lr")
                 if getattr(args, k) is not None}
    budget = replace(budget, **overrides)
    n_folds = args.folds if args.folds is not None else (3 if args.quick else None)
    if args.synthetic:
        dataset = write_synthetic_dataset(args.out / "synthetic_dataset.h5",
                                          demos_per_setting=15, durations_s=(2.6, 3.7, 3.6))
    else:
        try:
            dataset = ensure_dataset(args.dataset, collect=not args.no_collect,
                                     progress=not args.no_progress)
        except FileNotFoundError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    K = load_dataset(dataset).n_folds
    if n_folds is not None and n_folds > K:
        n_folds = K
    doc = run_benchmark(
        dataset, args.out, families=args.families, prims=args.primitives, n_folds=n_folds,
        seed=args.seed, budget=budget, workers=args.workers, backend=args.backend,
        ray_address=args.ray_address, overrides=args.overrides,
        paper_protocol=args.paper_protocol, progress=not args.no_progress,
        figures=not args.no_figures,
        command=shlex.join([Path(sys.argv[0]).name, *(argv if argv is not None
                                                      else sys.argv[1:])]),
    )
    print(format_tables(doc))
    md = doc["metadata"]
    print(f"wall time {md['wall_time_s']:.1f} s ({len(doc['jobs'])} jobs, backend "
          f"{args.backend}, {args.workers} workers); wrote", *doc["files"].values(),
          sep="\n  ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
