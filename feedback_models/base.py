"""Shared interface of the feedback-model families: data container, normalisation,
training loop with early stopping, and the ``fit / predict / save / load`` API.

Every family learns the coupling term ``C = h(dS, p, u)`` of eq.
OriDMPCouplingTermExtraction from sensor-trace deviations ``dS`` (38 electrode
deviations in the paper's setup) and the canonical-system state ``(p, u)``
(eqs. 2ndOrderCanonicalSystemP1/P2).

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

Training (torch families)
-------------------------
RMSProp, tanh and dropout 0.5 as in the paper's Section "Experiments".
Training runs in float32 on the CPU; the API takes and returns float64 NumPy
arrays and inference runs in float64. Randomness (initialisation, mini-batch
order, dropout masks) comes from one ``torch.Generator`` seeded by ``seed``;
no global RNG is seeded or consumed, so fitting a model does not perturb the
caller's ``torch`` random stream. ``num_threads`` sets ``torch.set_num_threads``
for the duration of ``fit``/``predict`` and restores the previous value
afterwards (torch's thread count is process-global, so this is the least
leakage torch allows).

Each output dimension is its own network (the paper: "M separate PMNNs"),
stored as grouped weights with a leading M axis. The loss is the sum of the
per-dimension MSEs, and the parameters are disjoint, so the gradients of the
networks do not interact; early stopping also keeps the best validation step
per output dimension.
"""

from __future__ import annotations

import abc
import contextlib
import math
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import torch

from .metrics import nmse

__all__ = [
    "EvalRecord",
    "FeedbackModel",
    "Monitor",
    "Normalizer",
    "SupervisedSet",
    "TorchFeedbackModel",
    "TrainingHistory",
    "thread_scope",
]


# --------------------------------------------------------------------------- data


def _as_finite(name: str, value: Any, ndim: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)  # a copy: the set must not alias caller memory
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not convertible to a float array ({exc})") from None
    if arr.ndim != ndim:
        raise ValueError(f"{name}: expected a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValueError(f"{name}: contains {bad} non-finite value(s) (NaN or inf)")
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
        if n == 0:
            raise ValueError("dS: the set needs at least one sample, got n=0")
        if dS.shape[1] == 0:
            raise ValueError("dS: needs at least one input column, got shape (n, 0)")
        p = _as_finite("p", self.p, 1)
        u = _as_finite("u", self.u, 1)
        C = _as_finite("C", self.C, 2)
        for name, arr in (("p", p), ("u", u), ("C", C)):
            if arr.shape[0] != n:
                raise ValueError(f"{name}: expected {n} rows like dS, got {arr.shape[0]}")
        if C.shape[1] == 0:
            raise ValueError("C: needs at least one output column, got shape (n, 0)")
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
        return (x - self.x_mean) / self.x_std

    def norm_u(self, u: np.ndarray) -> np.ndarray:
        return u / self.u_scale

    def norm_c(self, C: np.ndarray) -> np.ndarray:
        return (C - self.c_offset) / self.c_scale

    def denorm_c(self, y: np.ndarray) -> np.ndarray:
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
        return cls(
            state["x_mean"].double().numpy().copy(),
            state["x_std"].double().numpy().copy(),
            float(state["u_scale"]),
            state["c_offset"].double().numpy().copy(),
            state["c_scale"].double().numpy().copy(),
        )


# ---------------------------------------------------------------------- history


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


Monitor = Callable[["FeedbackModel", EvalRecord], "bool | None"]
"""``monitor(model, record) -> stop?``. Called after every evaluation, with the
model holding the *current* weights, so ``model.predict`` may be called on
other data (e.g. the generalization set, for the paper's optimistic protocol
that records the step of lowest generalization NMSE). Return ``True`` to stop
training early. Closed-form families call it once, after fitting."""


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


# ------------------------------------------------------------------- utilities


@contextlib.contextmanager
def thread_scope(num_threads: int | None) -> Iterator[None]:
    """Set ``torch.set_num_threads(num_threads)`` inside the block; ``None`` leaves it."""
    if num_threads is None:
        yield
        return
    prev = torch.get_num_threads()
    torch.set_num_threads(num_threads)
    try:
        yield
    finally:
        torch.set_num_threads(prev)


def check_int(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """Validate an integer knob; ValueError names the parameter, value and range."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name}: expected an int, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name}: must be {rng}, got {value!r}")
    return int(value)


def check_float(
    name: str, value: Any, lo: float, hi: float | None = None, *, lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Validate a float knob; ValueError names the parameter, value and range."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo)
    if hi is not None:
        ok = ok and (v < hi if hi_open else v <= hi)
    if not ok:
        lb = "(" if lo_open else "["
        ub = ")" if hi_open else "]"
        raise ValueError(f"{name}: must be in {lb}{lo}, {'inf' if hi is None else hi}{ub}, "
                         f"got {value!r}")
    return v


def check_layers(name: str, value: Any, allow_empty: bool = True) -> tuple[int, ...]:
    """Validate a tuple of layer widths."""
    try:
        t = tuple(value)
    except TypeError:
        raise ValueError(f"{name}: expected a tuple of positive ints, got {value!r}") from None
    if not allow_empty and len(t) == 0:
        raise ValueError(f"{name}: needs at least one layer, got ()")
    for w in t:
        if isinstance(w, bool) or not isinstance(w, int | np.integer) or w < 1:
            raise ValueError(f"{name}: expected a tuple of positive ints, got {value!r}")
    return tuple(int(w) for w in t)


def _seed_of(value: Any) -> int:
    return check_int("seed", value, 0, 2**63 - 1)


def _threads_of(value: Any) -> int | None:
    return None if value is None else check_int("num_threads", value, 1)


# ------------------------------------------------------------------- interface


class FeedbackModel(abc.ABC):
    """Base class of the feedback-model families (PMNN, FFNN, PCA+RBF, AE+RBF).

    Subclasses set ``family`` (the id stored in saved files) and
    ``center_output`` and implement ``_fit``, ``_predict_raw``,
    ``_build_fast``, ``_predict_one_fast``, ``_get_state`` and ``_set_state``.

    Parameters
    ----------
    config : dict
        The constructor kwargs of the subclass (plain values, or arrays which
        are stored as tensors), so that ``load`` can rebuild the object.
    seed : int
        Seed of all randomness in ``fit``.
    num_threads : int or None
        ``torch.set_num_threads`` during ``fit``/``predict``; None leaves it.
    """

    family: ClassVar[str] = ""
    center_output: ClassVar[bool] = False
    _meta_attrs: ClassVar[tuple[str, ...]] = ()  # plain attributes saved alongside the state
    _registry: ClassVar[dict[str, type[FeedbackModel]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        fam = cls.__dict__.get("family")
        if fam:
            FeedbackModel._registry[fam] = cls

    def __init__(self, config: dict[str, Any], *, seed: int = 0,
                 num_threads: int | None = None) -> None:
        self.seed = _seed_of(seed)
        self.num_threads = _threads_of(num_threads)
        self._config = dict(config, seed=self.seed, num_threads=self.num_threads)
        self._normalizer: Normalizer | None = None
        self._n_inputs: int | None = None
        self._n_outputs: int | None = None
        self._fast: dict[str, Any] | None = None
        self.history: TrainingHistory | None = None

    # ---------------------------------------------------------------- properties
    @property
    def config(self) -> dict[str, Any]:
        """Constructor kwargs, enough to rebuild an unfitted copy."""
        return dict(self._config)

    @property
    def is_fitted(self) -> bool:
        return self._normalizer is not None and self._fast is not None

    @property
    def n_inputs(self) -> int | None:
        """Width D of ``dS`` the model was fitted on (None before fitting)."""
        return self._n_inputs

    @property
    def n_outputs(self) -> int | None:
        """Number M of coupling-term dimensions (None before fitting)."""
        return self._n_outputs

    @property
    def normalizer(self) -> Normalizer | None:
        return self._normalizer

    def __repr__(self) -> str:
        cfg = ", ".join(f"{k}={v!r}" for k, v in self._config.items()
                        if not isinstance(v, np.ndarray))
        return f"{type(self).__name__}({cfg})"

    # ------------------------------------------------------------------ fitting
    def _inputs(self, dS: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Raw input matrix of the network (``dS``; FFNN may append ``p, u``)."""
        return dS

    def fit(self, train: SupervisedSet, val: SupervisedSet, *,
            monitor: Monitor | None = None) -> TrainingHistory:
        """Fit on ``train``, selecting by validation NMSE on ``val``.

        Parameters
        ----------
        train, val : SupervisedSet
            Training and validation data with the same D and M.
        monitor : callable, optional
            ``monitor(model, EvalRecord) -> bool | None``, see :data:`Monitor`.

        Returns
        -------
        TrainingHistory
            Also kept as ``self.history``.
        """
        for name, s in (("train", train), ("val", val)):
            if not isinstance(s, SupervisedSet):
                raise ValueError(f"{name}: expected a SupervisedSet, got {type(s).__name__}")
        if val.n_inputs != train.n_inputs:
            raise ValueError(f"val.dS: expected {train.n_inputs} columns like train.dS, "
                             f"got {val.n_inputs}")
        if val.n_outputs != train.n_outputs:
            raise ValueError(f"val.C: expected {train.n_outputs} columns like train.C, "
                             f"got {val.n_outputs}")
        with thread_scope(self.num_threads):
            self._fast = None
            self._n_inputs, self._n_outputs = train.n_inputs, train.n_outputs
            self._normalizer = Normalizer.fit(
                self._inputs(train.dS, train.p, train.u), train.u, train.C,
                center_output=self.center_output,
            )
            hist = self._fit(train, val, monitor)
            self._fast = self._build_fast()
        self.history = hist
        return hist

    @abc.abstractmethod
    def _fit(self, train: SupervisedSet, val: SupervisedSet,
             monitor: Monitor | None) -> TrainingHistory:
        """Family-specific fitting; the normaliser is already set."""

    # --------------------------------------------------------------- prediction
    def _require_fitted(self) -> Normalizer:
        if self._normalizer is None:
            raise RuntimeError(f"{type(self).__name__}: call fit() or load() before predicting")
        return self._normalizer

    def _check_inputs(self, dS: Any, p: Any, u: Any) -> tuple[np.ndarray, ...]:
        D = self._n_inputs
        dS = np.asarray(dS, dtype=np.float64)
        if dS.ndim != 2 or dS.shape[1] != D:
            raise ValueError(f"dS: expected shape (n, {D}), got {dS.shape}")
        n = dS.shape[0]
        p = np.asarray(p, dtype=np.float64)
        u = np.asarray(u, dtype=np.float64)
        for name, a in (("p", p), ("u", u)):
            if a.shape != (n,):
                raise ValueError(f"{name}: expected shape ({n},) matching dS, got {a.shape}")
        for name, a in (("dS", dS), ("p", p), ("u", u)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: contains non-finite values (NaN or inf)")
        return dS, p, u

    def predict(self, dS: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Predict the coupling term.

        Parameters
        ----------
        dS : ndarray, shape (n, D)
        p, u : ndarray, shape (n,)

        Returns
        -------
        ndarray, float64, shape (n, M)
        """
        self._require_fitted()
        dS, p, u = self._check_inputs(dS, p, u)
        with thread_scope(self.num_threads):
            return self._predict_raw(dS, p, u)

    @abc.abstractmethod
    def _predict_raw(self, dS: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """De-normalised prediction (n, M) from validated float64 inputs."""

    def predict_one(self, dS: np.ndarray, p: float, u: float) -> np.ndarray:
        """Predict one control step, with minimal per-call overhead.

        A NumPy float64 forward pass on weights cached (with the normalisation
        folded in) after ``fit``/``load``; no torch call. Agrees with
        :meth:`predict` to floating-point rounding.

        Parameters
        ----------
        dS : ndarray, shape (D,)
        p, u : float

        Returns
        -------
        ndarray, float64, shape (M,)
        """
        fast = self._fast
        if fast is None:
            # Mid-training (a monitor) or unfitted: build a throw-away cache.
            self._require_fitted()
            fast = self._build_fast()
        x = np.asarray(dS, dtype=np.float64)
        if x.shape != (self._n_inputs,):
            raise ValueError(f"dS: expected shape ({self._n_inputs},), got {x.shape}")
        p = float(p)
        u = float(u)
        if not (math.isfinite(p) and math.isfinite(u) and np.isfinite(x).all()):
            raise ValueError(f"dS, p, u: must be finite, got p={p!r}, u={u!r}, "
                             f"finite dS={bool(np.isfinite(x).all())}")
        return self._predict_one_fast(fast, x, p, u)

    @abc.abstractmethod
    def _build_fast(self) -> dict[str, Any]:
        """float64 NumPy weights for :meth:`predict_one` (normalisation folded in)."""

    @abc.abstractmethod
    def _predict_one_fast(self, fast: dict[str, Any], x: np.ndarray, p: float,
                          u: float) -> np.ndarray:
        """Single-sample forward pass on the cache."""

    # ---------------------------------------------------------------- persistence
    @abc.abstractmethod
    def _get_state(self) -> dict[str, torch.Tensor]:
        """Learned tensors of the family (plain tensors only)."""

    @abc.abstractmethod
    def _set_state(self, state: Mapping[str, torch.Tensor]) -> None:
        """Inverse of ``_get_state``; called after the normaliser and dims are set."""

    def save(self, path: str | os.PathLike[str]) -> None:
        """Save as one versioned file, atomically; see :mod:`feedback_models.io`."""
        from .io import save_model

        save_model(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> FeedbackModel:
        """Load a file written by :meth:`save`.

        Called on a family class (``PMNN.load``), the file must hold that
        family; on ``FeedbackModel.load`` any family is accepted.

        Raises
        ------
        ValueError
            Naming the file, for an unreadable/truncated file, an unknown
            format version, or the wrong family.
        """
        from .io import load_model

        return load_model(path, expected=None if cls is FeedbackModel else cls)

    def score(self, data: SupervisedSet) -> np.ndarray:
        """NMSE per output dimension of :meth:`predict` on ``data``, shape (M,)."""
        if not isinstance(data, SupervisedSet):
            raise ValueError(f"data: expected a SupervisedSet, got {type(data).__name__}")
        return nmse(self.predict(data.dS, data.p, data.u), data.C)


# ------------------------------------------------------------ torch-trained base


def _nmse_torch(y: torch.Tensor, t: torch.Tensor, var: np.ndarray) -> np.ndarray:
    """NMSE per column in normalised space (equals the de-normalised NMSE: affine-invariant)."""
    mse = ((y.double() - t.double()) ** 2).mean(dim=0).numpy()
    out = np.empty_like(mse)
    pos = var > 0
    out[pos] = mse[pos] / var[pos]
    out[~pos] = np.where(mse[~pos] == 0.0, 0.0, np.inf)
    return out


def set_training_knobs(model: Any, *, dropout: float, lr: float, batch_size: int,
                       max_steps: int, eval_every: int, patience: int, min_delta: float,
                       rms_alpha: float, rms_eps: float) -> dict[str, Any]:
    """Validate the RMSProp training knobs, set them as attributes of ``model``, return them.

    Shared by every gradient-trained family (and the autoencoder of AE+RBF), so all of
    them accept and reject the same values with the same messages.
    """
    knobs = {
        "dropout": check_float("dropout", dropout, 0.0, 1.0, hi_open=True),
        "lr": check_float("lr", lr, 0.0, lo_open=True),
        "batch_size": check_int("batch_size", batch_size, 1),
        "max_steps": check_int("max_steps", max_steps, 0),
        "eval_every": check_int("eval_every", eval_every, 1),
        "patience": check_int("patience", patience, 1),
        "min_delta": check_float("min_delta", min_delta, 0.0),
        "rms_alpha": check_float("rms_alpha", rms_alpha, 0.0, 1.0, hi_open=True),
        "rms_eps": check_float("rms_eps", rms_eps, 0.0, lo_open=True),
    }
    for name, value in knobs.items():
        setattr(model, name, value)
    return knobs


class TorchFeedbackModel(FeedbackModel):
    """Base of the gradient-trained families (PMNN, FFNN).

    Subclasses implement ``_init_params`` (every tensor with a leading M
    axis, one slice per output network) and a functional ``_forward``.

    Parameters
    ----------
    dropout : float
        Dropout rate on the regular hidden layers during training (paper: 0.5).
    lr : float
        RMSProp learning rate.
    batch_size : int
        Mini-batch size (capped at the training-set size).
    max_steps : int
        Maximum optimiser steps.
    eval_every : int
        Steps between evaluations of train/val NMSE (and ``monitor`` calls).
    patience : int
        Stop after this many consecutive evaluations without a new best
        validation NMSE in any output dimension.
    min_delta : float
        A new best must beat the old one by more than this (absolute NMSE).
    rms_alpha, rms_eps : float
        RMSProp smoothing constant and epsilon. ``rms_alpha=0.9`` is the
        decay of TensorFlow's RMSProp, which the paper used.
    seed, num_threads
        See :class:`FeedbackModel`.
    """

    def __init__(self, config: dict[str, Any], *, dropout: float, lr: float, batch_size: int,
                 max_steps: int, eval_every: int, patience: int, min_delta: float,
                 rms_alpha: float, rms_eps: float, seed: int, num_threads: int | None) -> None:
        knobs = set_training_knobs(self, dropout=dropout, lr=lr, batch_size=batch_size,
                                   max_steps=max_steps, eval_every=eval_every,
                                   patience=patience, min_delta=min_delta,
                                   rms_alpha=rms_alpha, rms_eps=rms_eps)
        super().__init__(dict(config, **knobs), seed=seed, num_threads=num_threads)
        self._params: dict[str, torch.Tensor] | None = None

    # ------------------------------------------------------------- subclass API
    @abc.abstractmethod
    def _init_params(self, n_in: int, n_out: int,
                     gen: torch.Generator) -> dict[str, torch.Tensor]:
        """float32 initial parameters, each with leading axis M = n_out."""

    @abc.abstractmethod
    def _forward(self, params: Mapping[str, torch.Tensor], x: torch.Tensor,
                 phase: torch.Tensor, gen: torch.Generator | None) -> torch.Tensor:
        """Normalised output (n, M) from normalised inputs ``x`` (n, D_in) and the
        phase features ``phase`` of :meth:`_phase` (in the dtype of ``params``).

        ``gen`` is None at inference (no dropout) and the training generator
        otherwise.
        """

    def _phase(self, p: torch.Tensor, u_n: torch.Tensor) -> torch.Tensor:
        """Per-sample phase features, computed once per data set (they do not depend on
        the weights): G for PMNN (eq. CouplingTermPhaseModulator), none (n, 0) here."""
        return p.new_zeros((p.shape[0], 0))

    def _net_inputs(self) -> int:
        """Width of the network input (``D``, or more when extra columns are appended)."""
        return int(self._n_inputs)

    def _dropout(self, h: torch.Tensor, gen: torch.Generator | None) -> torch.Tensor:
        """Inverted dropout with masks from ``gen`` (not the global RNG)."""
        if gen is None or self.dropout == 0.0:
            return h
        keep = 1.0 - self.dropout
        mask = torch.rand(h.shape, generator=gen, dtype=h.dtype) < keep
        return h * mask.to(h.dtype) / keep

    @staticmethod
    def _uniform(shape: tuple[int, ...], fan_in: int, gen: torch.Generator) -> torch.Tensor:
        # torch.nn.Linear's default scale, U(-1/sqrt(fan_in), 1/sqrt(fan_in)), drawn from gen.
        bound = 1.0 / math.sqrt(max(fan_in, 1))
        return (torch.rand(shape, generator=gen, dtype=torch.float32) * 2.0 - 1.0) * bound

    # ----------------------------------------------------------------- training
    def _tensors(self, data: SupervisedSet) -> tuple[torch.Tensor, ...]:
        nz = self._normalizer
        assert nz is not None
        x = nz.norm_x(self._inputs(data.dS, data.p, data.u))
        f64 = lambda a: torch.from_numpy(np.array(a, dtype=np.float64))  # noqa: E731
        # Phase features in float64, then float32 like everything the optimiser sees.
        g = self._phase(f64(data.p), f64(nz.norm_u(data.u))).to(torch.float32).contiguous()
        return f64(x).to(torch.float32), g, f64(nz.norm_c(data.C)).to(torch.float32)

    def _fit(self, train: SupervisedSet, val: SupervisedSet,
             monitor: Monitor | None) -> TrainingHistory:
        gen = torch.Generator().manual_seed(self.seed)
        xt, gt, yt = self._tensors(train)
        xv, gv, yv = self._tensors(val)
        var_t = yt.double().var(dim=0, unbiased=False).numpy()
        var_v = yv.double().var(dim=0, unbiased=False).numpy()
        M = train.n_outputs
        params = {k: v.detach().clone().requires_grad_(True)
                  for k, v in self._init_params(xt.shape[1], M, gen).items()}
        for k, v in params.items():
            if v.shape[0] != M:
                raise RuntimeError(f"parameter {k}: leading axis must be M={M}, got {v.shape}")
        self._params = params
        opt = torch.optim.RMSprop(list(params.values()), lr=self.lr, alpha=self.rms_alpha,
                                  eps=self.rms_eps)
        hist = TrainingHistory()
        best = {k: v.detach().clone() for k, v in params.items()}
        best_val = np.full(M, np.inf)
        best_step = np.zeros(M, dtype=np.int64)
        n = xt.shape[0]
        bs = min(self.batch_size, n)
        perm = torch.empty(0, dtype=torch.long)
        pos = n  # forces a fresh permutation at the first step
        stale = 0
        stop_reason = "max_steps"

        def evaluate(step: int) -> bool:
            nonlocal best_val, stale
            with torch.no_grad():
                tr = _nmse_torch(self._forward(params, xt, gt, None), yt, var_t)
                va = _nmse_torch(self._forward(params, xv, gv, None), yv, var_v)
            improved = va < best_val - self.min_delta
            if improved.any():
                idx = torch.from_numpy(improved)
                with torch.no_grad():
                    for k, v in params.items():
                        best[k][idx] = v.detach()[idx]
                best_val = np.where(improved, va, best_val)
                best_step[improved] = step
                stale = 0
            else:
                stale += 1
            hist.steps.append(step)
            hist.train_nmse.append(tr)
            hist.val_nmse.append(va)
            if monitor is not None and monitor(self, EvalRecord(step, tr, va, improved)):
                return True
            return False

        stop = evaluate(0)
        if stop:
            stop_reason = "monitor"
        for step in range(1, self.max_steps + 1):
            if stop:
                break
            if pos + bs > n:
                # Epoch-wise reshuffle; index tensors only, no loop over samples.
                perm = torch.randperm(n, generator=gen)
                pos = 0
            idx = perm[pos:pos + bs]
            pos += bs
            y = self._forward(params, xt[idx], gt[idx], gen)
            loss = ((y - yt[idx]) ** 2).mean(dim=0).sum()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if step % self.eval_every == 0 or step == self.max_steps:
                if evaluate(step):
                    stop_reason = "monitor"
                    break
                if stale >= self.patience:
                    stop_reason = "patience"
                    break
        # Restore the best weights (per output network).
        self._params = {k: v.detach().clone() for k, v in best.items()}
        hist.best_step = best_step
        hist.best_val_nmse = best_val
        hist.stop_reason = stop_reason
        return hist

    # --------------------------------------------------------------- prediction
    def _params64(self) -> dict[str, torch.Tensor]:
        assert self._params is not None
        return {k: v.detach().to(torch.float64) for k, v in self._params.items()}

    def _predict_raw(self, dS: np.ndarray, p: np.ndarray, u: np.ndarray,
                     chunk: int = 65536) -> np.ndarray:
        nz = self._require_fitted()
        if self._params is None:
            raise RuntimeError(f"{type(self).__name__}: no weights; call fit() or load()")
        params = self._params64()
        # np.array copies: inputs may be read-only views (torch warns on those).
        x = torch.from_numpy(np.array(nz.norm_x(self._inputs(dS, p, u)), dtype=np.float64))
        g = self._phase(torch.from_numpy(np.array(p, dtype=np.float64)),
                        torch.from_numpy(np.array(nz.norm_u(u), dtype=np.float64)))
        out = []
        with torch.no_grad():
            for s in range(0, max(x.shape[0], 1), chunk):
                out.append(self._forward(params, x[s:s + chunk], g[s:s + chunk], None))
        y = torch.cat(out).numpy() if out else np.zeros((0, self._n_outputs))
        return nz.denorm_c(y)

    # ------------------------------------------------------------- weights API
    def get_weights(self) -> dict[str, np.ndarray]:
        """float64 copies of the learned parameters (names and shapes: class docstring).

        Every array has a leading axis M: slice ``[m]`` is output network m.
        """
        if self._params is None:
            raise RuntimeError(f"{type(self).__name__}: call fit() or load() first")
        return {k: v.detach().double().numpy().copy() for k, v in self._params.items()}

    def set_weights(self, weights: Mapping[str, np.ndarray]) -> None:
        """Replace the learned parameters (same names and shapes as :meth:`get_weights`).

        Stored as float32, like trained weights; the fast inference cache is
        rebuilt. Meant for analysis and tests (e.g. random weights).
        """
        self._require_fitted()
        self._set_state({k: torch.as_tensor(np.asarray(v)) for k, v in weights.items()})
        self._fast = self._build_fast()

    # ----------------------------------------------------------------- state
    def _get_state(self) -> dict[str, torch.Tensor]:
        assert self._params is not None
        return {k: v.detach().clone().contiguous() for k, v in self._params.items()}

    def _set_state(self, state: Mapping[str, torch.Tensor]) -> None:
        ref = self._init_params(self._net_inputs(), self._n_outputs,
                                torch.Generator().manual_seed(0))
        params = {}
        for k, v in ref.items():
            if k not in state:
                raise ValueError(f"missing tensor {k!r}")
            t = state[k]
            if not isinstance(t, torch.Tensor) or tuple(t.shape) != tuple(v.shape):
                raise ValueError(f"tensor {k!r}: expected shape {tuple(v.shape)}, got "
                                 f"{getattr(t, 'shape', type(t).__name__)}")
            params[k] = t.detach().to(torch.float32).clone()
        self._params = params
