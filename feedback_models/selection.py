"""How a benchmark job fits a family, and picks among the candidates of that one fit.

Both selection protocols of the benchmark (:mod:`feedback_models.bench.protocol`) come
from the same training run. *Honest*: the model the fit keeps, chosen on the validation
split. *Paper-optimistic*: among the same fit's candidates, the one of lowest NMSE on the
held-out ``"gen"`` split. What the candidates are depends on the family, so each
:class:`~feedback_models.registry.Family` row names its :data:`Selector`:

* :func:`select_over_steps`, the default: the evaluations along training, which a
  ``monitor`` (:class:`GeneralizationTracker`) scores on every split. The
  gradient-trained families (PMNN, FFNN) use it, and so can any new family: one whose
  ``fit`` never calls its monitor reports its honest model under both protocols.
* :func:`select_over_ridge`: the ridge grid of the closed-form phase-modulated linear
  head (PCA+RBF, AE+RBF), solved again on the kept encoder
  (:func:`optimistic_ridge_path`).

A selector returns a :class:`Selection`: the NMSE per split under both protocols and the
JSON-friendly details the job records.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .data import EvalRecord, SupervisedSet, TrainingHistory
from .metrics import nmse
from .model import FeedbackModel
from .rbf import _PhaseLinearModel

__all__ = [
    "GeneralizationTracker",
    "Selection",
    "Selector",
    "optimistic_ridge_path",
    "select_over_ridge",
    "select_over_steps",
    "split_scores",
]

#: The split whose NMSE the paper-optimistic protocol minimises.
GEN = "gen"


@dataclass(frozen=True)
class Selection:
    """What a :data:`Selector` measured on one job's splits.

    Attributes
    ----------
    honest : dict of str to float
        NMSE per split of the model the fit kept (selected on ``val``).
    optimistic : dict of str to float
        NMSE per split of the fit's candidate of lowest ``gen`` NMSE.
    info : dict
        JSON-friendly details (selected steps or ridges, stop reason, dimensions).
    """

    honest: dict[str, float]
    optimistic: dict[str, float]
    info: dict[str, Any] = field(default_factory=dict)


Selector = Callable[[FeedbackModel, Mapping[str, SupervisedSet]], Selection]
"""``selector(model, sets) -> Selection``: fit the unfitted ``model`` on ``sets["train"]``
(early stopping on ``sets["val"]``) and score it on every split of ``sets`` under both
protocols."""


def split_scores(model: FeedbackModel, sets: Mapping[str, SupervisedSet]) -> dict[str, float]:
    """NMSE of the first output of ``model`` on every split of ``sets``, in their order."""
    return {s: float(model.score(d)[0]) for s, d in sets.items()}


class GeneralizationTracker:
    """``monitor`` that scores every split at each evaluation and keeps the lowest-gen one.

    Parameters
    ----------
    sets : mapping of str to SupervisedSet
        The splits to score, ``"gen"`` among them.

    Attributes
    ----------
    best : dict of str to float or None
        NMSE per split at the evaluation of lowest generalization NMSE so far.
    best_step : int
        Its step (-1 before the first evaluation).
    n_evals : int
        Evaluations seen.
    """

    def __init__(self, sets: Mapping[str, SupervisedSet]) -> None:
        self.sets = sets
        self.best: dict[str, float] | None = None
        self.best_step = -1
        self.n_evals = 0

    def __call__(self, model: FeedbackModel, record: EvalRecord) -> None:
        """Score ``model`` on every split; never asks to stop."""
        vals = split_scores(model, self.sets)
        self.n_evals += 1
        if self.best is None or vals[GEN] < self.best[GEN]:
            self.best, self.best_step = vals, record.step
        return None


def _best_step(model: FeedbackModel, hist: TrainingHistory) -> int:
    """The step whose weights the fit restored (first output)."""
    return int(model._fitted(hist.best_step)[0])


def select_over_steps(model: FeedbackModel, sets: Mapping[str, SupervisedSet]) -> Selection:
    """The candidates are the evaluations along training, seen by a monitor.

    Parameters
    ----------
    model : FeedbackModel
        Unfitted.
    sets : mapping of str to SupervisedSet
        ``train``, ``val`` and the other splits to score (``gen`` among them).

    Returns
    -------
    Selection
        ``info``: ``best_val_step``, ``optimistic_step`` (-1 if the fit never called
        the monitor), ``last_step``, ``stop_reason``, ``n_evals``.
    """
    tracker = GeneralizationTracker(sets)
    hist = model.fit(sets["train"], sets["val"], monitor=tracker)
    honest = split_scores(model, sets)
    opt = dict(tracker.best) if tracker.best is not None else dict(honest)
    return Selection(honest, opt, {
        "best_val_step": _best_step(model, hist), "optimistic_step": tracker.best_step,
        "last_step": int(hist.steps[-1]), "stop_reason": hist.stop_reason,
        "n_evals": tracker.n_evals})


def select_over_ridge(model: FeedbackModel, sets: Mapping[str, SupervisedSet]) -> Selection:
    """The candidates are the ridge values of the closed-form phase-modulated linear head.

    Parameters
    ----------
    model : PCARBF or AutoencoderRBF
        Unfitted; any model with the phase-linear head of :mod:`feedback_models.rbf`.
    sets : mapping of str to SupervisedSet
        ``train``, ``val`` and the other splits to score (``gen`` among them).

    Returns
    -------
    Selection
        ``info``: ``n_components``, ``ridge`` (chosen on ``val``), ``optimistic_ridge``,
        ``stop_reason``, then the encoder's own details (``encoder_info``).

    Raises
    ------
    TypeError
        If ``model`` has no phase-linear head (a registry row pairing this selector with
        another kind of family).
    """
    if not isinstance(model, _PhaseLinearModel):
        raise TypeError(f"select_over_ridge needs a phase-linear (RBF) model; got "
                        f"{type(model).__name__} (give its registry row another selector)")
    hist = model.fit(sets["train"], sets["val"])
    honest = split_scores(model, sets)
    opt, ridge_opt = optimistic_ridge_path(model, sets)
    return Selection(honest, opt, {
        "n_components": int(model._fitted(model.n_components)),
        "ridge": float(hist.extra["ridge"][0]), "optimistic_ridge": ridge_opt,
        "stop_reason": hist.stop_reason, **model.encoder_info()})


def optimistic_ridge_path(model: _PhaseLinearModel, sets: Mapping[str, SupervisedSet]
                          ) -> tuple[dict[str, float], float]:
    """Refit the phase-modulated linear head with the ridge picked by generalization NMSE.

    The encoder (PCA, or the trained autoencoder) of the fitted ``model`` is
    kept, and so is the model's ridge grid and its scaling (relative to the
    mean squared singular value of the training design matrix, see
    :func:`feedback_models.rbf.fit_phase_linear_ridge`). The ridge path is
    solved through one eigendecomposition of the Gram matrix ``F^T F``, about
    ten times cheaper than the SVD for the ~20 000 x 900 design matrices of
    the default dataset. NMSE is computed in the normalised output space,
    which equals the de-normalised NMSE because the output normalisation is a
    pure scaling.

    Parameters
    ----------
    model : PCARBF or AutoencoderRBF
        A fitted model.
    sets : mapping of str to SupervisedSet
        ``train``, ``gen`` and the other splits to score.

    Returns
    -------
    nmse : dict of str to float
        Per split (in the order of ``sets``), at the selected ridge.
    ridge : float
        The selected relative ridge.
    """
    nz = model._require_fitted()
    F = {s: model.design_matrix(d.dS, d.p, d.u) for s, d in sets.items()}
    y = {s: nz.norm_c(d.C) for s, d in sets.items()}
    Ftr = F["train"]
    ev, V = np.linalg.eigh(Ftr.T @ Ftr)
    ev = np.clip(ev, 0.0, None)  # s^2 of the SVD, up to rounding
    energy = float(ev.sum()) / min(Ftr.shape)  # mean of s^2 over the singular values
    scale = energy if energy > 0 else 1.0
    proj = V.T @ (Ftr.T @ y["train"])  # (P, M)
    best: tuple[float, float, np.ndarray] | None = None
    for r in model.ridge:  # a handful of grid values, not a loop over samples
        denom = ev + r * scale
        inv = np.divide(1.0, denom, out=np.zeros_like(denom), where=denom > 0)
        beta = V @ (proj * inv[:, None])
        g = float(nmse(F[GEN] @ beta, y[GEN])[0])
        if best is None or g < best[0]:
            best = (g, float(r), beta)
    assert best is not None
    _, ridge, beta = best
    return {s: float(nmse(F[s] @ beta, y[s])[0]) for s in sets}, ridge
