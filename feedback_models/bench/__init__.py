"""The paper's leave-one-demonstration-out benchmark of the feedback-model families.

Split by job:

* :mod:`.protocol` -- the training :class:`Budget`, the folds and seeds, and the
  two selection protocols (honest, paper-optimistic);
* :mod:`.jobs` -- one (family, primitive, fold) fit per :class:`Job`, and the
  process pool that runs them;
* :mod:`.report` -- the statistics over folds, the Markdown tables, the figure;
* :mod:`.run` -- :func:`run_benchmark`, the driver behind
  ``scripts/benchmark_models.py``, and :func:`ensure_dataset`;
* :mod:`.synthetic` -- a synthetic dataset for smoke runs and tests.

The families themselves are listed in :mod:`feedback_models.registry`.
"""

from .jobs import Job, JobResult, build_jobs, run_job, run_jobs
from .protocol import (
    BENCH_PRIMITIVES,
    DEFAULT_BUDGET,
    PROTOCOLS,
    QUICK_BUDGET,
    REFERENCE_FAMILY,
    SPLIT_FRACTIONS,
    SPLITS,
    Budget,
    FoldRows,
    GeneralizationTracker,
    fold_rows,
    job_seed,
    make_model,
    optimistic_ridge_path,
    split_sizes,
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
from .run import RESULTS_VERSION, ensure_dataset, run_benchmark
from .synthetic import synthetic_demos, write_synthetic_dataset

__all__ = [
    "BENCH_PRIMITIVES",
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
    "Job",
    "JobResult",
    "aggregate",
    "build_jobs",
    "dominant_feature_mask",
    "ensure_dataset",
    "fold_rows",
    "format_tables",
    "job_seed",
    "make_model",
    "optimistic_ridge_path",
    "paired_comparison",
    "paired_comparisons",
    "plot_nmse_and_dominant_features",
    "run_benchmark",
    "run_job",
    "run_jobs",
    "split_sizes",
    "synthetic_demos",
    "write_synthetic_dataset",
]
