"""The protocol of the leave-one-demonstration-out benchmark: budget, folds and selection.

Protocol
--------
* **Folds.** Leave one demonstration out, ``K = dataset.n_folds`` (15 in the
  paper). In fold ``k`` the ``k``-th demo of *every* setting is the
  generalization set (:meth:`FeedbackDataset.leave_one_demo_out`). The remaining
  demos' supervised pairs are pooled, shuffled (seeded) and split 85 / 7.5 / 7.5
  into train / validation / test (:func:`fold_rows`, :func:`split_sizes`).
* **Task.** Per primitive (2 and 3; primitive 1 has no correction), the roll
  coupling term ``C[:, ROLL_AXIS]`` as a 1-D output, from ``dS`` (38
  electrodes) and the phase ``(p, u)``.
* **Seeds.** Fold ``k`` of primitive ``i`` under master seed ``s`` draws its
  shuffle and its model seed from ``numpy.random.SeedSequence([s, i, k])``
  (:func:`job_seed`). Every family sees the *same* split in a fold (the paired
  comparison needs that) and results do not depend on the number of workers or
  on which families are run.
* **Error metric.** NMSE, :func:`feedback_models.metrics.nmse`. Across folds we
  report the mean and the population standard deviation (``ddof=0``).
* **Training.** RMSProp, tanh, dropout 0.5 as in the paper, mini-batches of
  128, learning rate 1e-2 for all PMNN / FFNN families (:class:`Budget`): at
  the library default of 1e-3 the PMNNs are far from converged within the step
  budget (PMNN-6 and PMNN-0 stayed near NMSE 1 on the default dataset), while
  FFNN reaches the same NMSE at both rates.

Selection protocols
-------------------
Both are computed in every job, from the same training run
(:func:`feedback_models.bench.jobs.run_job`), by the selector of the family's registry
row (:attr:`Family.selector <feedback_models.registry.Family.selector>`, in
:mod:`feedback_models.selection`, where :class:`GeneralizationTracker` and
:func:`optimistic_ridge_path` live; they are re-exported here).

``honest`` (default)
    The model is selected by validation NMSE: the early stopping in ``fit``
    restores the weights of the best validation evaluation; the RBF families
    pick their ridge by validation NMSE. The generalization set is never looked
    at before scoring.
``paper_optimistic`` (``--paper-protocol``)
    As the paper did: "We record the training-validation-testing-generalization
    NMSE pairs corresponding to the lowest generalization NMSE across learning
    steps." For the gradient-trained families a ``monitor``
    (:class:`GeneralizationTracker`) scores all four splits at every evaluation
    of the same training run (which still stops by validation patience) and
    keeps the evaluation with the lowest generalization NMSE. The closed-form
    families (PCA+RBF, AE+RBF) have no learning steps; their only selection is
    the ridge of the phase-modulated linear layer, so this protocol picks the
    ridge from the same grid by generalization NMSE
    (:func:`optimistic_ridge_path`; the PCA, and the autoencoder, which is
    early-stopped on validation reconstruction error, are unchanged). In both
    cases the honest choice is one of the candidates, so optimistic <= honest
    for the generalization NMSE by construction. This protocol selects on the
    test data and is labelled *optimistic* wherever it is printed or saved.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs._checks import fail
from asm_envs.atomic import atomic_write_json
from asm_envs.errors import DataError
from asm_envs.safe_io import read_json_file

from ..model import FeedbackModel
from ..registry import Family, get_family
from ..selection import GeneralizationTracker, optimistic_ridge_path
from ..training import TRAINING_FIELDS, TrainingConfig

__all__ = [
    "BENCH_PRIMITIVES",
    "BUDGET_KNOBS",
    "CONFIG_VERSION",
    "DEFAULT_BUDGET",
    "PROTOCOLS",
    "QUICK_BUDGET",
    "REFERENCE_FAMILY",
    "SPLITS",
    "SPLIT_FRACTIONS",
    "Budget",
    "FoldRows",
    "GeneralizationTracker",
    "budget_for",
    "check_overrides",
    "fold_rows",
    "job_seed",
    "make_model",
    "model_knobs",
    "optimistic_ridge_path",
    "overrides_to_json",
    "read_config",
    "split_sizes",
    "write_config",
]

SPLITS: tuple[str, ...] = ("train", "val", "test", "gen")
SPLIT_FRACTIONS: tuple[float, float, float] = (0.85, 0.075, 0.075)
BENCH_PRIMITIVES: tuple[int, ...] = (2, 3)
PROTOCOLS: tuple[str, ...] = ("honest", "paper_optimistic")
REFERENCE_FAMILY = "pmnn_100"
"""The family every other one is compared with, fold by fold."""


# ---------------------------------------------------------------------- budget


@dataclass(frozen=True)
class Budget:
    """Training budget of the gradient-trained models (and of the autoencoder).

    Attributes
    ----------
    max_steps : int
        Maximum RMSProp steps of PMNN / FFNN.
    eval_every : int
        Steps between evaluations (early-stopping checks and ``monitor`` calls).
    patience : int
        Evaluations without a new best validation NMSE before stopping.
    batch_size : int
        Mini-batch size.
    ae_max_steps : int
        Maximum steps of the autoencoder of AE+RBF (its own early stopping).
    lr : float
        RMSProp learning rate of PMNN / FFNN (the autoencoder keeps its default).
    """

    max_steps: int = 4000
    eval_every: int = 100
    patience: int = 10
    batch_size: int = 128
    ae_max_steps: int = 2000
    lr: float = 1e-2

    def __post_init__(self) -> None:
        for name in ("max_steps", "eval_every", "patience", "batch_size", "ae_max_steps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
                raise ValueError(f"{name}={v!r} is out of range; allowed: integer >= 1")
        if not (isinstance(self.lr, int | float) and math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"lr={self.lr!r} is out of range; allowed: float > 0")

    def training_for(self, family: Family) -> TrainingConfig | None:
        """The :class:`~feedback_models.training.TrainingConfig` of ``family`` under this budget.

        The family's class defaults, with ``max_steps``, ``eval_every``,
        ``patience``, ``batch_size`` and ``lr`` of this budget for a trained
        coupling-term network (PMNN, FFNN), and ``ae_max_steps``,
        ``eval_every``, ``patience`` and ``batch_size`` for a trained encoder
        (the autoencoder keeps its own learning rate).

        Parameters
        ----------
        family : Family
            A :data:`feedback_models.registry.FAMILIES` entry.

        Returns
        -------
        TrainingConfig or None
            None for a family that trains nothing (PCA+RBF).
        """
        base = family.model_class.default_training
        if family.trains is None or base is None:
            return None
        return replace(base, **{knob: getattr(self, attr)
                                for knob, attr in BUDGET_KNOBS[family.trains].items()})


BUDGET_KNOBS: Mapping[str, Mapping[str, str]] = {
    "network": {"max_steps": "max_steps", "lr": "lr", "eval_every": "eval_every",
                "patience": "patience", "batch_size": "batch_size"},
    "encoder": {"max_steps": "ae_max_steps", "eval_every": "eval_every",
                "patience": "patience", "batch_size": "batch_size"},
}
"""Per :attr:`Family.trains <feedback_models.registry.Family.trains>`, the
:class:`~feedback_models.training.TrainingConfig` field each :class:`Budget` attribute
sets: a coupling-term network takes the budget's steps and learning rate, an encoder
(AE+RBF's autoencoder) its ``ae_max_steps`` and keeps its own learning rate."""

DEFAULT_BUDGET = Budget()
QUICK_BUDGET = Budget(max_steps=600, eval_every=50, patience=12, batch_size=128,
                      ae_max_steps=300, lr=1e-2)


def budget_for(quick: bool = False, **knobs: Any) -> Budget:
    """The benchmark's budget: :data:`QUICK_BUDGET` or :data:`DEFAULT_BUDGET`, with ``knobs``.

    Parameters
    ----------
    quick : bool
        Start from the smoke budget (``--quick``: max 600 steps, evaluation every 50,
        patience 12, autoencoder max 300 steps) instead of the default one.
    **knobs
        :class:`Budget` fields to replace (``max_steps``, ``eval_every``, ``patience``,
        ``ae_max_steps``, ``lr``, ``batch_size``); a None value keeps the budget's.

    Returns
    -------
    Budget
        Checked (:meth:`Budget.__post_init__`: a value out of range raises ValueError).
    """
    budget = QUICK_BUDGET if quick else DEFAULT_BUDGET
    return replace(budget, **{k: v for k, v in knobs.items() if v is not None})


CONFIG_VERSION = 1
"""Version of the knob-override file (``asm-envs benchmark --config``, written by
``asm-envs tune``, :mod:`feedback_models.tune`)."""

#: Constructor parameters that are not knobs (set by the benchmark itself).
_NOT_KNOBS = ("self", "seed", "num_threads", "training")


def model_knobs(family: str) -> tuple[str, ...]:
    """The architecture knobs ``family``'s class accepts (its constructor's parameters).

    Parameters
    ----------
    family : str
        A family id.

    Returns
    -------
    tuple of str
        E.g. ``("hidden", "n_phase", "centers", "widths")`` for PMNN.
    """
    sig = inspect.signature(get_family(family).model_class.__init__)
    return tuple(n for n in sig.parameters if n not in _NOT_KNOBS)


def check_overrides(overrides: Mapping[str, Any]) -> dict[str, dict[str, dict[str, Any]]]:
    """Validate per-family knob overrides; the ``families`` table of a ``--config`` file.

    Parameters
    ----------
    overrides : mapping
        ``{family_id: {"model": {knob: value}, "training": {knob: value}}}``. ``model``
        knobs are constructor parameters of the family's class (:func:`model_knobs`;
        lists become tuples, e.g. ``"hidden": [50]``); ``training`` knobs are
        :class:`~feedback_models.training.TrainingConfig` fields and apply after the
        :class:`Budget` (so a tuned ``lr`` replaces the budget's). Both are optional.

    Returns
    -------
    dict
        The same overrides with plain dicts and tuples for lists.

    Raises
    ------
    ConfigError
        For an unknown family, section or knob, a ``training`` section for a family that
        trains nothing (PCA+RBF), or a value the model or TrainingConfig rejects.
    """
    if not isinstance(overrides, Mapping):
        raise fail("families", overrides, "a mapping of family id to {model, training}")
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for fid, sections in overrides.items():
        try:
            fam = get_family(fid)
        except ValueError as exc:
            raise fail("families", fid, str(exc).split("allowed: ", 1)[-1],
                       problem="is not a family") from None
        if not isinstance(sections, Mapping) or set(sections) - {"model", "training"}:
            raise fail(f"families.{fid}", sections, "a mapping with keys 'model' and/or "
                                                    "'training'")
        model = {k: tuple(v) if isinstance(v, list) else v
                 for k, v in dict(sections.get("model") or {}).items()}
        training = dict(sections.get("training") or {})
        bad = sorted(set(model) - set(model_knobs(fid)))
        if bad:
            raise fail(f"families.{fid}.model", bad, str(model_knobs(fid)),
                       problem="names unknown knobs")
        if training and fam.trains is None:
            raise fail(f"families.{fid}.training", training,
                       "no training section (this family trains nothing)")
        bad = sorted(set(training) - set(TRAINING_FIELDS))
        if bad:
            raise fail(f"families.{fid}.training", bad, str(TRAINING_FIELDS),
                       problem="names unknown knobs")
        out[fid] = {"model": model, "training": training}
        # Build one model now, so a bad value fails here and not in a worker.
        make_model(fid, DEFAULT_BUDGET, 0, overrides=out[fid])
    return out


def overrides_to_json(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Overrides as JSON-ready data (tuples as lists)."""
    return {f: {sec: {k: list(v) if isinstance(v, tuple) else v for k, v in knobs.items()}
                for sec, knobs in o.items()} for f, o in overrides.items()}


def read_config(path: str | Path) -> dict[str, dict[str, dict[str, Any]]]:
    """The per-family knob overrides of an ``asm-envs benchmark --config`` file.

    The file is a JSON object ``{"config_version": 1, "families": {family_id:
    {"model": {...}, "training": {...}}}, ...}`` (other top-level keys, such as the
    ``"tuning"`` record :func:`write_config` adds, are ignored), e.g.::

        {"config_version": 1,
         "families": {"pmnn_100": {"model": {"hidden": [50]},
                                   "training": {"lr": 0.004, "dropout": 0.3}},
                      "pca_rbf": {"model": {"variance": 0.95, "n_phase": 30}}}}

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    dict
        :func:`check_overrides` of its ``families`` table.

    Raises
    ------
    DataError
        If the file is missing, not JSON, of another version, or has no ``families``.
    ConfigError
        For an unknown family or knob, or a value out of range (:func:`check_overrides`).
    """
    doc = read_json_file(path)
    if doc.get("config_version") != CONFIG_VERSION:
        raise DataError(path, f"config_version must be {CONFIG_VERSION}",
                        field="config_version", value=doc.get("config_version"))
    if not isinstance(doc.get("families"), dict):
        raise DataError(path, "needs a 'families' object of per-family overrides",
                        field="families", value=doc.get("families"))
    return check_overrides(doc["families"])


def write_config(path: str | Path, overrides: Mapping[str, Any], **record: Any) -> Path:
    """Write per-family overrides in the format :func:`read_config` reads, atomically.

    Parameters
    ----------
    path : path-like
        The file.
    overrides : mapping
        ``{family_id: {"model": {...}, "training": {...}}}`` (checked first).
    **record
        Extra JSON-ready top-level entries (e.g. ``tuning=...``, how it was found).

    Returns
    -------
    Path
    """
    checked = check_overrides(overrides)
    doc = {"config_version": CONFIG_VERSION, "families": overrides_to_json(checked), **record}
    atomic_write_json(path, doc, allow_nan=False)
    return Path(path)


def make_model(family: str, budget: Budget, seed: int, *,
               overrides: Mapping[str, Mapping[str, Any]] | None = None) -> FeedbackModel:
    """An unfitted model of benchmark family ``family`` under ``budget``, one torch thread.

    Parameters
    ----------
    family : str
        A registered family id (:data:`feedback_models.registry.FAMILIES`).
    budget : Budget
        Training budget (:meth:`Budget.training_for`).
    seed : int
        Model seed (initialisation, mini-batches, dropout).
    overrides : mapping, optional
        ``{"model": {...}, "training": {...}}`` knob overrides of this family
        (:func:`check_overrides`): model knobs replace the registry's architecture
        kwargs, training knobs replace the budget's TrainingConfig fields.

    Returns
    -------
    FeedbackModel
    """
    fam = get_family(family)
    ov = overrides or {}
    training = budget.training_for(fam)
    if ov.get("training"):
        if training is None:
            raise fail(f"overrides of {family}", dict(ov), "no training knobs (this "
                       "family trains nothing)")
        training = replace(training, **dict(ov["training"]))
    if ov.get("model"):
        fam = replace(fam, kwargs={**fam.kwargs, **dict(ov["model"])})
    return fam.make(training=training, seed=seed, num_threads=1)


# ----------------------------------------------------------------------- folds


def split_sizes(n: int, fractions: Sequence[float] = SPLIT_FRACTIONS) -> tuple[int, int, int]:
    """Sizes of the train / validation / test split of ``n`` pooled rows.

    Validation and test get ``round(n * fraction)`` rows each, training the
    rest, so every row is used and each size is within one row of its share.

    Parameters
    ----------
    n : int
        Number of rows (>= 3).
    fractions : sequence of 3 floats
        Train, validation and test fractions, summing to 1.

    Returns
    -------
    n_train, n_val, n_test : int
    """
    if len(fractions) != 3 or not math.isclose(sum(fractions), 1.0, abs_tol=1e-9) or \
            min(fractions) <= 0:
        raise ValueError(f"fractions={tuple(fractions)!r}: need 3 positive values summing to 1")
    if n < 3:
        raise ValueError(f"n={n!r} is out of range; allowed: >= 3 rows to split")
    n_val = max(1, int(round(n * fractions[1])))
    n_test = max(1, int(round(n * fractions[2])))
    return n - n_val - n_test, n_val, n_test


def job_seed(seed: int, prim: int, fold: int) -> int:
    """The seed of fold ``fold`` of primitive ``prim``: shuffle and model initialisation.

    ``SeedSequence([seed, prim, fold])``, so it is independent of which
    families or how many workers run.
    """
    return int(np.random.SeedSequence([int(seed), int(prim), int(fold)]).generate_state(1)[0])


@dataclass(frozen=True)
class FoldRows:
    """Row indices (into :class:`~asm_envs.datasets.hdf5.StackedPairs`) of one fold.

    Attributes
    ----------
    train, val, test : ndarray of int
        The shuffled pooled rows of the non-held-out demos, split 85/7.5/7.5.
    gen : ndarray of int
        Every row of the held-out demos, in stored (time) order.
    """

    train: np.ndarray
    val: np.ndarray
    test: np.ndarray
    gen: np.ndarray

    def as_dict(self) -> dict[str, np.ndarray]:
        """The four row sets by split name."""
        return {"train": self.train, "val": self.val, "test": self.test, "gen": self.gen}


def fold_rows(demo_of_row: np.ndarray, held_out_demos: np.ndarray, seed: int,
              fractions: Sequence[float] = SPLIT_FRACTIONS) -> FoldRows:
    """Split the rows of one primitive for one leave-one-demo-out fold.

    Parameters
    ----------
    demo_of_row : ndarray of int, shape (n,)
        Demo index of every row (``StackedPairs.demo``).
    held_out_demos : ndarray of int
        Demo indices of the generalization set (``leave_one_demo_out(k)[1]``).
    seed : int
        Seed of the shuffle (see :func:`job_seed`).
    fractions : sequence of 3 floats
        Train / validation / test fractions of the remaining rows.

    Returns
    -------
    FoldRows
    """
    demo_of_row = np.asarray(demo_of_row)
    held = np.isin(demo_of_row, np.asarray(held_out_demos))
    gen = np.flatnonzero(held)
    rest = np.flatnonzero(~held)
    if gen.size == 0:
        raise ValueError("held_out_demos: no row belongs to the held-out demos")
    n_tr, n_va, _ = split_sizes(rest.size, fractions)
    perm = np.random.default_rng(seed).permutation(rest)
    return FoldRows(perm[:n_tr], perm[n_tr:n_tr + n_va], perm[n_tr + n_va:], gen)
