"""Data containers of the feedback models: supervised sets, normalisation, training records.

Every family learns the coupling term ``C = h(dS, p, u)`` of eq.
OriDMPCouplingTermExtraction from sensor-trace deviations ``dS`` (38 electrode
deviations in the paper's setup) and the canonical-system state ``(p, u)``
(eqs. 2ndOrderCanonicalSystemP1/P2). :class:`SupervisedSet` holds such data,
:class:`Normalizer` the normalisation a model stores with its weights, and
:class:`EvalRecord` / :class:`TrainingHistory` what ``fit`` reports.

Normalisation (stored with the model)
-------------------------------------
* Inputs: ``x_n = (x - mean) / std`` per input column, from the training set.
  Centring the inputs is harmless for the phase-modulated families because
  ``u`` multiplies everything downstream (eq. CouplingTermPhaseModulator).
* Phase velocity: ``u_n = u / u_scale`` with ``u_scale = rms(u)``. A pure
  scaling keeps ``u == 0 -> G == 0``; it only brings G to order one.
* Outputs: ``C = c_offset + c_scale * y``. The phase-modulated families (PMNN,
  PCA+RBF, AE+RBF) use ``c_offset = 0`` and ``c_scale = rms(C)``: de-normalising
  by scaling only, because any offset would make ``C != 0`` at ``u == 0`` and
  break the convergence guarantee of eq. CouplingTermPhaseModulator. The FFNN,
  which has an output bias anyway, uses ``c_offset = mean(C)`` and
  ``c_scale = std(C)``.

This module uses torch only to convert the normaliser to and from plain tensors
(:meth:`Normalizer.to_state`) for the model files.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from asm_envs._checks import check_all_finite, check_shape, fail, require

__all__ = [
    "EvalRecord",
    "Normalizer",
    "SupervisedSet",
    "TrainingHistory",
]


def _as_finite(name: str, value: Any, ndim: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)  # a copy: the set must not alias caller memory
    except (TypeError, ValueError):
        raise fail(name, value, "a float array", problem="is not numeric") from None
    if arr.ndim != ndim:
        raise fail(f"{name}.shape", arr.shape, f"a {ndim}-D array")
    check_all_finite(name, arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class SupervisedSet:
    """A supervised data set for a feedback model, eq. OriDMPCouplingTermExtraction.

    Parameters
    ----------
    dS : ndarray, shape (n, D)
        Sensor-trace deviations ``S_actual - S_expected`` (D = 38 electrodes
        in the paper's setup; any D >= 1 is accepted).
    p : ndarray, shape (n,)
        Phase variable of the canonical system.
    u : ndarray, shape (n,)
        Phase velocity of the canonical system.
    C : ndarray, shape (n, M)
        Target coupling term ``C_target``.

    Raises
    ------
    ValueError
        Naming the offending field, if a shape is wrong, lengths disagree,
        the set is empty, or a value is not finite.

    Notes
    -----
    The arrays are stored as read-only float64 copies.
    """

    dS: np.ndarray
    p: np.ndarray
    u: np.ndarray
    C: np.ndarray

    def __post_init__(self) -> None:
        dS = _as_finite("dS", self.dS, 2)
        n = dS.shape[0]
        require("dS.shape", dS.shape, n > 0 and dS.shape[1] > 0,
                "(n >= 1, D >= 1): at least one sample and one input column")
        p = _as_finite("p", self.p, 1)
        u = _as_finite("u", self.u, 1)
        C = _as_finite("C", self.C, 2)
        check_shape("p", p, (n,), allowed=f"({n},) like dS")
        check_shape("u", u, (n,), allowed=f"({n},) like dS")
        require("C.shape", C.shape, C.shape[0] == n and C.shape[1] > 0,
                f"({n}, M >= 1): one row per dS row, at least one output column")
        object.__setattr__(self, "dS", dS)
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "C", C)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.dS.shape[0])

    @property
    def n_inputs(self) -> int:
        """Input dimension D."""
        return int(self.dS.shape[1])

    @property
    def n_outputs(self) -> int:
        """Output dimension M."""
        return int(self.C.shape[1])

    def __len__(self) -> int:
        return self.n

    def subset(self, index: np.ndarray | Sequence[int] | slice) -> SupervisedSet:
        """Rows ``index`` of every field, as a new set."""
        return SupervisedSet(self.dS[index], self.p[index], self.u[index], self.C[index])

    @staticmethod
    def concatenate(sets: Sequence[SupervisedSet]) -> SupervisedSet:
        """Stack several sets row-wise (e.g. several demonstrations)."""
        if len(sets) == 0:
            raise ValueError("sets: need at least one SupervisedSet to concatenate")
        return SupervisedSet(
            np.concatenate([s.dS for s in sets]),
            np.concatenate([s.p for s in sets]),
            np.concatenate([s.u for s in sets]),
            np.concatenate([s.C for s in sets]),
        )


# ---------------------------------------------------------------- normalisation


def _rms(a: np.ndarray, axis: int | None = None) -> np.ndarray:
    return np.sqrt(np.mean(np.square(a), axis=axis))


def _safe_scale(s: np.ndarray, floor: float) -> np.ndarray:
    # A constant column (e.g. a dead electrode) would divide by zero; leave it unscaled.
    s = np.asarray(s, dtype=np.float64)
    return np.where(s > floor, s, 1.0)


@dataclass(frozen=True)
class Normalizer:
    """Input / phase-velocity / output normalisation fitted on the training set.

    Attributes
    ----------
    x_mean, x_std : ndarray, shape (D,)
        ``x_n = (x - x_mean) / x_std``.
    u_scale : float
        ``u_n = u / u_scale`` (scaling only, keeps ``u = 0`` at 0).
    c_offset, c_scale : ndarray, shape (M,)
        ``C = c_offset + c_scale * y``; ``c_offset == 0`` for the
        phase-modulated families (see the module docstring).
    """

    x_mean: np.ndarray
    x_std: np.ndarray
    u_scale: float
    c_offset: np.ndarray
    c_scale: np.ndarray

    @classmethod
    def fit(
        cls,
        x: np.ndarray,
        u: np.ndarray,
        C: np.ndarray,
        *,
        center_output: bool,
        min_std: float = 1e-12,
    ) -> Normalizer:
        """Fit on training arrays.

        Parameters
        ----------
        x : ndarray, shape (n, D)
            Model inputs (``dS``, possibly with extra columns).
        u : ndarray, shape (n,)
        C : ndarray, shape (n, M)
        center_output : bool
            Subtract the output mean (FFNN) or not (phase-modulated families).
        min_std : float
            Scales at or below this are replaced by 1.
        """
        x_mean = x.mean(axis=0)
        x_std = _safe_scale(x.std(axis=0), min_std)
        u_scale = float(_safe_scale(_rms(u), min_std))
        c_offset = C.mean(axis=0) if center_output else np.zeros(C.shape[1])
        c_scale = _safe_scale(_rms(C - c_offset, axis=0), min_std)
        return cls(x_mean, x_std, u_scale, c_offset, c_scale)

    def norm_x(self, x: np.ndarray) -> np.ndarray:
        """Normalised inputs ``(x - x_mean) / x_std``."""
        return (x - self.x_mean) / self.x_std

    def norm_u(self, u: np.ndarray) -> np.ndarray:
        """Normalised phase velocity ``u / u_scale``."""
        return u / self.u_scale

    def norm_c(self, C: np.ndarray) -> np.ndarray:
        """Normalised outputs ``(C - c_offset) / c_scale``."""
        return (C - self.c_offset) / self.c_scale

    def denorm_c(self, y: np.ndarray) -> np.ndarray:
        """Coupling term ``c_offset + c_scale * y`` of normalised outputs ``y``."""
        if not np.any(self.c_offset):
            # Scale only: keeps an exact 0 at 0 (no "+ 0.0" rounding question at all).
            return y * self.c_scale
        return y * self.c_scale + self.c_offset

    def to_state(self) -> dict[str, torch.Tensor]:
        """Plain float64 tensors, for ``torch.save``."""
        return {
            "x_mean": torch.from_numpy(np.array(self.x_mean, dtype=np.float64)),
            "x_std": torch.from_numpy(np.array(self.x_std, dtype=np.float64)),
            "u_scale": torch.tensor(self.u_scale, dtype=torch.float64),
            "c_offset": torch.from_numpy(np.array(self.c_offset, dtype=np.float64)),
            "c_scale": torch.from_numpy(np.array(self.c_scale, dtype=np.float64)),
        }

    @classmethod
    def from_state(cls, state: Mapping[str, torch.Tensor]) -> Normalizer:
        """Inverse of :meth:`to_state`."""
        return cls(
            state["x_mean"].double().numpy().copy(),
            state["x_std"].double().numpy().copy(),
            float(state["u_scale"]),
            state["c_offset"].double().numpy().copy(),
            state["c_scale"].double().numpy().copy(),
        )


# ---------------------------------------------------------------------- records


@dataclass(frozen=True)
class EvalRecord:
    """One evaluation during training, passed to a ``monitor``.

    Attributes
    ----------
    step : int
        Optimiser steps done so far (0 = before training).
    train_nmse, val_nmse : ndarray, shape (M,)
        NMSE on the full training and validation sets, without dropout.
    improved : ndarray of bool, shape (M,)
        Which output dimensions reached a new best validation NMSE here.
    """

    step: int
    train_nmse: np.ndarray
    val_nmse: np.ndarray
    improved: np.ndarray


@dataclass
class TrainingHistory:
    """What ``fit`` did.

    Attributes
    ----------
    steps : list of int
        Step of each evaluation.
    train_nmse, val_nmse : list of ndarray (M,)
        NMSE at each evaluation.
    best_step : ndarray of int, shape (M,)
        Step whose weights were restored, per output dimension.
    best_val_nmse : ndarray, shape (M,)
        Validation NMSE at ``best_step``.
    stop_reason : str
        ``"max_steps"``, ``"patience"``, ``"monitor"`` or ``"closed_form"``.
    extra : dict
        Family-specific details (e.g. the ridge grid of the RBF families).
    """

    steps: list[int] = field(default_factory=list)
    train_nmse: list[np.ndarray] = field(default_factory=list)
    val_nmse: list[np.ndarray] = field(default_factory=list)
    best_step: np.ndarray | None = None
    best_val_nmse: np.ndarray | None = None
    stop_reason: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly (and ``weights_only``-loadable) plain Python structure."""

        def _plain(v: Any) -> Any:
            if isinstance(v, np.ndarray):
                return v.tolist()
            if isinstance(v, np.generic):
                return v.item()
            if isinstance(v, dict):
                return {str(k): _plain(x) for k, x in v.items()}
            if isinstance(v, list | tuple):
                return [_plain(x) for x in v]
            return v

        return {
            "steps": list(self.steps),
            "train_nmse": _plain(self.train_nmse),
            "val_nmse": _plain(self.val_nmse),
            "best_step": _plain(self.best_step),
            "best_val_nmse": _plain(self.best_val_nmse),
            "stop_reason": self.stop_reason,
            "extra": _plain(self.extra),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TrainingHistory:
        """Inverse of :meth:`as_dict`."""
        arr = lambda v: None if v is None else np.asarray(v)  # noqa: E731
        return cls(
            steps=[int(s) for s in d.get("steps", [])],
            train_nmse=[np.asarray(v) for v in d.get("train_nmse", [])],
            val_nmse=[np.asarray(v) for v in d.get("val_nmse", [])],
            best_step=arr(d.get("best_step")),
            best_val_nmse=arr(d.get("best_val_nmse")),
            stop_reason=str(d.get("stop_reason", "")),
            extra=dict(d.get("extra", {})),
        )
