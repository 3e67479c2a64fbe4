"""The paper's leave-one-demo-out NMSE benchmark of the feedback-model families.

Reproduces Section "Experiments" of Sutanto et al. (ICRA 2018): Table I (PMNN-100) and
the figure "nmse_and_dominant_features" (PMNN vs FFNN, separated vs embedded features,
dominant hidden features per phase kernel), on the default simulated dataset. The logic
is feedback_models.bench (run_benchmark).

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
e.g. the best configuration `asm-envs tune` writes:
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
  asm-envs benchmark --out runs/benchmark
  asm-envs benchmark --out runs/benchmark_paper --paper-protocol
  asm-envs benchmark --out /tmp/bq --quick --families pmnn_100 ffnn
  asm-envs benchmark --out /tmp/bs --synthetic --quick   # no simulator
  asm-envs benchmark --out runs/benchmark --backend ray --workers 2
  asm-envs benchmark --out runs/benchmark --backend ray --ray-address auto
  asm-envs benchmark --out runs/bench_tuned --config runs/tune/best_config.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from asm_envs.cli._command import command_line, family_choices
from asm_envs.parallel.cli import add_backend_arguments, check_backend_arguments

#: The budget options (None: the budget's value), as ``Budget`` field names.
BUDGET_OPTIONS = ("max_steps", "eval_every", "patience", "ae_max_steps", "lr")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs benchmark``."""
    p = parser
    families = family_choices()
    p.add_argument("--out", type=Path, default=Path("runs/benchmark"), metavar="DIR",
                   help="output directory (default: runs/benchmark)")
    p.add_argument("--dataset", type=Path, default=Path("runs/dataset/dataset.h5"),
                   metavar="PATH",
                   help="dataset file (default: runs/dataset/dataset.h5); if it is missing it "
                        "is collected with asm-envs collect's defaults (needs the default "
                        "skill and the simulator), unless --no-collect")
    p.add_argument("--no-collect", action="store_true",
                   help="fail instead of collecting a missing dataset")
    p.add_argument("--synthetic", action="store_true",
                   help="ignore --dataset; write and use a SYNTHETIC dataset (4 settings x 15 "
                        "demos, phase-dependent ground truth) in OUT/synthetic_dataset.h5: a "
                        "smoke run without the simulator, not a result")
    # default None: every registered family (feedback_models.registry), resolved in run
    p.add_argument("--families", nargs="+", default=None, choices=families, metavar="ID",
                   help="families to run (default: all): " + (
                       ", ".join(families) if families is not None
                       else "those of feedback_models.registry (needs the models extra)"))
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
                        "asm-envs tune writes one)")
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


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``parser.error`` (exit status 2) for bad values; sets ``args.families`` (all
    families by default) and ``args.overrides`` (the --config file's, checked)."""
    from asm_envs.errors import AsmEnvsError
    from feedback_models.bench import read_config
    from feedback_models.registry import family_ids

    check_backend_arguments(parser, args)
    if args.families is None:
        args.families = list(family_ids())
    if args.config is not None:
        try:
            args.overrides = read_config(args.config)
        except AsmEnvsError as exc:
            parser.error(f"--config {args.config}: {exc}")
        missing = sorted(set(args.overrides) - set(args.families))
        if missing:
            parser.error(f"--config {args.config} overrides {missing}, which are not among "
                         f"--families {' '.join(args.families)}")
    else:
        args.overrides = {}
    if args.lr is not None and not args.lr > 0:
        parser.error(f"--lr={args.lr} must be > 0")
    if args.folds is not None and args.folds < 1:
        parser.error(f"--folds={args.folds} must be >= 1")
    for name in BUDGET_OPTIONS[:-1]:
        v = getattr(args, name)
        if v is not None and v < 1:
            parser.error(f"--{name.replace('_', '-')}={v} must be >= 1")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, then run the benchmark into --out (locked while it runs)."""
    command = command_line(parser, args)
    check_arguments(parser, args)
    from asm_envs.output_lock import run_locked
    from asm_envs.parallel import JobsFailedError

    return run_locked(args.out, lambda: _benchmark(args, command),
                      failures={JobsFailedError: 1})


def _benchmark(args: argparse.Namespace, command: str) -> int:
    """The work of :func:`run`, with ``args.out`` locked."""
    from feedback_models.bench import (
        benchmark_dataset,
        budget_for,
        folds_to_run,
        format_tables,
        run_benchmark,
    )

    budget = budget_for(args.quick, **{k: getattr(args, k) for k in BUDGET_OPTIONS})
    try:
        dataset = benchmark_dataset(args.out, args.dataset, synthetic=args.synthetic,
                                    collect=not args.no_collect,
                                    progress=not args.no_progress)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    doc = run_benchmark(
        dataset, args.out, families=args.families, prims=args.primitives,
        n_folds=folds_to_run(dataset, args.folds, quick=args.quick),
        seed=args.seed, budget=budget, workers=args.workers, backend=args.backend,
        ray_address=args.ray_address, overrides=args.overrides,
        paper_protocol=args.paper_protocol, progress=not args.no_progress,
        figures=not args.no_figures, command=command,
    )
    print(format_tables(doc))
    md = doc["metadata"]
    print(f"wall time {md['wall_time_s']:.1f} s ({len(doc['jobs'])} jobs, backend "
          f"{args.backend}, {args.workers} workers); wrote", *doc["files"].values(),
          sep="\n  ")
    return 0
