"""The paper's leave-one-demonstration-out benchmark of the feedback-model families.

Split by job:

* :mod:`.protocol` -- the training :class:`Budget`, the folds and seeds, and the
  two selection protocols (honest, paper-optimistic);
* :mod:`.jobs` -- one (family, primitive, fold) fit per :class:`Job`, run and
  resumed through :func:`asm_envs.parallel.run_jobs` (:func:`run_benchmark_jobs`);
* :mod:`.report` -- the statistics over folds, the Markdown tables, the figure;
* :mod:`.run` -- :func:`run_benchmark`, the driver behind ``asm-envs benchmark``,
  :func:`benchmark_dataset` and :func:`ensure_dataset` (which dataset a run uses) and
  :func:`folds_to_run`;
* :mod:`.synthetic` -- a synthetic dataset for smoke runs and tests.

The families themselves are listed in :mod:`feedback_models.registry`.
"""

from .jobs import (
    JOBS_DIR,
    Job,
    JobResult,
    JobResultStore,
    build_jobs,
    job_key,
    roll_set,
    run_benchmark_jobs,
    run_job,
)
from .protocol import (
    BENCH_PRIMITIVES,
    CONFIG_VERSION,
    DEFAULT_BUDGET,
    PROTOCOLS,
    QUICK_BUDGET,
    REFERENCE_FAMILY,
    SPLIT_FRACTIONS,
    SPLITS,
    Budget,
    FoldRows,
    GeneralizationTracker,
    budget_for,
    check_overrides,
    fold_rows,
    job_seed,
    make_model,
    model_knobs,
    optimistic_ridge_path,
    overrides_to_json,
    read_config,
    split_sizes,
    write_config,
)
from .report import (
    PAPER_PCA_DIMENSIONS,
    PAPER_TABLE_I,
    PROTOCOL_LABELS,
    aggregate,
    dominant_feature_mask,
    format_tables,
    paired_comparison,
    paired_comparisons,
    plot_nmse_and_dominant_features,
)
from .run import RESULTS_VERSION, benchmark_dataset, ensure_dataset, folds_to_run, run_benchmark
from .synthetic import BENCHMARK_SYNTHETIC, synthetic_demos, write_synthetic_dataset

__all__ = [
    "BENCHMARK_SYNTHETIC",
    "BENCH_PRIMITIVES",
    "CONFIG_VERSION",
    "DEFAULT_BUDGET",
    "PAPER_PCA_DIMENSIONS",
    "PAPER_TABLE_I",
    "PROTOCOLS",
    "PROTOCOL_LABELS",
    "QUICK_BUDGET",
    "REFERENCE_FAMILY",
    "RESULTS_VERSION",
    "SPLITS",
    "SPLIT_FRACTIONS",
    "Budget",
    "FoldRows",
    "GeneralizationTracker",
    "JOBS_DIR",
    "Job",
    "JobResult",
    "JobResultStore",
    "aggregate",
    "benchmark_dataset",
    "budget_for",
    "build_jobs",
    "check_overrides",
    "dominant_feature_mask",
    "ensure_dataset",
    "fold_rows",
    "folds_to_run",
    "format_tables",
    "job_key",
    "job_seed",
    "make_model",
    "model_knobs",
    "optimistic_ridge_path",
    "overrides_to_json",
    "paired_comparison",
    "paired_comparisons",
    "plot_nmse_and_dominant_features",
    "read_config",
    "run_benchmark",
    "roll_set",
    "run_benchmark_jobs",
    "run_job",
    "split_sizes",
    "synthetic_demos",
    "write_config",
    "write_synthetic_dataset",
]
