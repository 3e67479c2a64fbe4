"""A privileged reference for the leave-one-demo-out benchmark: the tilt-and-phase oracle.

No feedback model sees the board's tilt; this reference does. For a held-out
demonstration it predicts the roll coupling term as the mean, at the same phase ``p``,
of the training demonstrations *of the same tilt setting*:

``C_hat_h(p) = mean_{j in train, roll_j = roll_h} C_j(p)``

(each training demo's ``C_target`` linearly interpolated onto the held-out demo's
phase samples). It answers "how much of the held-out demo's coupling term is the
demonstrator's repeatable response to the tilt, and how much is its trial-to-trial
variability (lag, noise, speed)?". A model that only recovered the tilt from ``dS``
and then applied the mean correction would score this NMSE; the trial-to-trial part
is predictable from ``dS`` only through what it leaves in the held-out demo's own
tactile trace. It is a reference point for reading the families' generalization NMSE,
not a bound, and it is labelled *privileged* wherever it is printed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from asm_envs.constants import ROLL_AXIS

from .metrics import nmse


def _on_phase(p_src: np.ndarray, c_src: np.ndarray, p_dst: np.ndarray) -> np.ndarray:
    """``c_src(p_src)`` linearly interpolated at ``p_dst`` (``p`` need not be sorted)."""
    order = np.argsort(p_src, kind="stable")
    return np.interp(p_dst, p_src[order], c_src[order])


def tilt_phase_oracle_fold(dataset: Any, prim: int, fold: int, *,
                           roll_axis: int | None = None) -> float:
    """Generalization NMSE of the tilt-and-phase oracle in one fold.

    Parameters
    ----------
    dataset : FeedbackDataset
        From :func:`asm_envs.datasets.hdf5.load_dataset`.
    prim : int
        Primitive (2 or 3 in the benchmark).
    fold : int
        Fold index: the ``fold``-th demo of every setting is held out
        (:meth:`FeedbackDataset.leave_one_demo_out`).
    roll_axis : int, optional
        Column of ``C_target`` to score; default
        :data:`asm_envs.constants.ROLL_AXIS`.

    Returns
    -------
    float
        NMSE over the pooled held-out rows, as the families' ``gen`` split.

    Raises
    ------
    ValueError
        If a held-out demo's setting has no training demo.
    """
    if roll_axis is None:
        roll_axis = ROLL_AXIS
    stacked = dataset.primitive(prim)
    train, held = (np.asarray(a, dtype=np.int64) for a in dataset.leave_one_demo_out(fold))
    rolls = np.array([d.roll_deg for d in dataset.demos])
    pred, target = [], []
    for h in held:
        rows = stacked.demo == h
        peers = train[rolls[train] == rolls[h]]
        if peers.size == 0:
            raise ValueError(f"demo {dataset.demos[h].demo_id}: no training demo at "
                             f"{rolls[h]} deg in fold {fold}")
        p_h = stacked.p[rows]
        curves = []
        for j in peers:
            r = stacked.demo == j
            curves.append(_on_phase(stacked.p[r], stacked.C[r, roll_axis], p_h))
        pred.append(np.mean(curves, axis=0))
        target.append(stacked.C[rows, roll_axis])
    return float(nmse(np.concatenate(pred), np.concatenate(target))[0])


def tilt_phase_oracle(dataset: Any, prims: Sequence[int], folds: Sequence[int]
                      ) -> dict[str, dict[str, Any]]:
    """The oracle's generalization NMSE per primitive, in the benchmark's cell format.

    Parameters
    ----------
    dataset : FeedbackDataset
    prims : sequence of int
    folds : sequence of int

    Returns
    -------
    dict
        ``{prim: {"gen": {"mean", "std", "folds"}}}`` with ``prim`` as a string and
        the population standard deviation over folds, like ``results.json``.
    """
    out: dict[str, dict[str, Any]] = {}
    for prim in prims:
        v = np.array([tilt_phase_oracle_fold(dataset, int(prim), int(k)) for k in folds])
        out[str(prim)] = {"gen": {"mean": float(v.mean()), "std": float(v.std()),
                                  "folds": [float(x) for x in v]}}
    return out


__all__ = ["tilt_phase_oracle", "tilt_phase_oracle_fold"]
