"""The base classes of the feedback-model families: the ``fit / predict / save / load`` API.

:class:`FeedbackModel` is the interface every family implements (PMNN, FFNN,
PCA+RBF, AE+RBF); :class:`TorchFeedbackModel` is the base of the gradient-trained
families (PMNN, FFNN), trained by :func:`feedback_models.training.train_rmsprop`
with a :class:`~feedback_models.training.TrainingConfig`.

Training runs in float32 on the CPU; the API takes and returns float64 NumPy
arrays and inference runs in float64. ``num_threads`` sets
``torch.set_num_threads`` for the duration of ``fit``/``predict`` and restores the
previous value afterwards (torch's thread count is process-global, so this is the
least leakage torch allows).

Each output dimension is its own network (the paper: "M separate PMNNs"),
stored as grouped weights with a leading M axis. The loss is the sum of the
per-dimension MSEs, and the parameters are disjoint, so the gradients of the
networks do not interact; early stopping also keeps the best validation step
per output dimension.

Normalisation and the data containers are in :mod:`feedback_models.data`.
"""

from __future__ import annotations

import abc
import contextlib
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import replace
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch

from asm_envs._checks import check_all_finite, check_finite, check_int, check_shape

from .data import EvalRecord, Normalizer, SupervisedSet, TrainingHistory
from .metrics import nmse
from .training import (
    TRAINING_FIELDS,
    TrainingConfig,
    dropout,
    resolve_training,
    train_rmsprop,
    uniform_init,
)

__all__ = [
    "FeedbackModel",
    "Monitor",
    "TorchFeedbackModel",
    "thread_scope",
]

_T = TypeVar("_T")

Monitor = Callable[["FeedbackModel", EvalRecord], "bool | None"]
"""``monitor(model, record) -> stop?``. Called after every evaluation, with the
model holding the *current* weights, so ``model.predict`` may be called on
other data (e.g. the generalization set, for the paper's optimistic protocol
that records the step of lowest generalization NMSE). Return ``True`` to stop
training early. Closed-form families call it once, after fitting."""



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


def _seed_of(value: Any) -> int:
    return check_int("seed", value, 0, 2**63 - 1)


def _threads_of(value: Any) -> int | None:
    return None if value is None else check_int("num_threads", value, 1)


# ------------------------------------------------------------------- interface


class FeedbackModel(abc.ABC):
    """Base class of the feedback-model families (PMNN, FFNN, PCA+RBF, AE+RBF).

    Subclasses set ``family`` (the id stored in saved files), ``center_output``
    and, if they train a network, ``default_training``, and implement ``_fit``,
    ``_predict_raw``, ``_build_fast``, ``_predict_one_fast``, ``_get_state`` and
    ``_set_state``. Which id maps to which class is listed once, in
    :mod:`feedback_models.registry`.

    Parameters
    ----------
    config : dict
        The constructor kwargs of the subclass (plain values, or arrays which
        are stored as tensors), with the :class:`TrainingConfig` knobs, if any,
        flattened in, so that :meth:`from_config` can rebuild the object.
    seed : int
        Seed of all randomness in ``fit``.
    num_threads : int or None
        ``torch.set_num_threads`` during ``fit``/``predict``; None leaves it.
    """

    family: ClassVar[str] = ""
    center_output: ClassVar[bool] = False
    _meta_attrs: ClassVar[tuple[str, ...]] = ()  # plain attributes saved alongside the state
    default_training: ClassVar[TrainingConfig | None] = None
    """The family's training knobs when none are given; None if it trains no network."""
    supports_warm_start: ClassVar[bool] = False
    """Whether ``fit(..., warm_start=True)`` can continue from the current weights."""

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
        """Constructor kwargs (training knobs flattened in), enough to rebuild an unfitted copy.

        This flat dict of plain values is what a model file stores; see
        :meth:`from_config`.
        """
        return dict(self._config)

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> FeedbackModel:
        """An unfitted model of this class from a :attr:`config` dict.

        Parameters
        ----------
        config : mapping
            As returned by :attr:`config`: constructor kwargs, with the
            :class:`TrainingConfig` knobs as top-level keys (missing knobs take
            the family's :attr:`default_training`).

        Returns
        -------
        FeedbackModel
        """
        kwargs = dict(config)
        if cls.default_training is not None:
            knobs = {k: kwargs.pop(k) for k in TRAINING_FIELDS if k in kwargs}
            kwargs["training"] = replace(cls.default_training, **knobs)
        return cls(**kwargs)

    @property
    def is_fitted(self) -> bool:
        """Whether the model has weights (after ``fit`` or ``load``)."""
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
        """The normalisation fitted on the training set (None before fitting)."""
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
            monitor: Monitor | None = None, warm_start: bool = False) -> TrainingHistory:
        """Fit on ``train``, selecting by validation NMSE on ``val``.

        Parameters
        ----------
        train, val : SupervisedSet
            Training and validation data with the same D and M.
        monitor : callable, optional
            ``monitor(model, EvalRecord) -> bool | None``, see :data:`Monitor`.
        warm_start : bool
            Continue from the model's current weights and keep its normaliser
            (fitted on the data of the earlier ``fit``, or taken over by
            :meth:`TorchFeedbackModel.init_from`), instead of a fresh
            initialisation and a normaliser fitted on ``train``. The model
            then computes the same function at step 0, so early stopping can
            only keep or improve its validation error. Needs a fitted model of
            a family with :attr:`supports_warm_start` and data of the fitted
            D and M. If training raises, the earlier weights are restored.

        Returns
        -------
        TrainingHistory
            Also kept as ``self.history``.

        Raises
        ------
        ValueError
            If ``warm_start`` is set on an unfitted model, a family without
            warm starts, or data of another D or M.
        """
        for name, s in (("train", train), ("val", val)):
            if not isinstance(s, SupervisedSet):
                raise ValueError(f"{name}: expected a SupervisedSet, got {type(s).__name__}")
        check_shape("val.dS", val.dS, (None, train.n_inputs),
                    allowed=f"(n, {train.n_inputs}) like train.dS")
        check_shape("val.C", val.C, (None, train.n_outputs),
                    allowed=f"(n, {train.n_outputs}) like train.C")
        if warm_start:
            self._check_warm_start(train)
            with thread_scope(self.num_threads):
                hist = self._fit_warm(train, val, monitor)
            self.history = hist
            return hist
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

    def _check_warm_start(self, train: SupervisedSet) -> None:
        """Raise the ``ValueError`` of :meth:`fit` if a warm start is not possible."""
        if not self.supports_warm_start:
            raise ValueError(f"{type(self).__name__}: warm_start=True is not supported by "
                             f"family {self.family!r}; allowed for the torch-trained "
                             "families (pmnn, ffnn)")
        if not self.is_fitted:
            raise ValueError(f"{type(self).__name__}: warm_start=True needs a fitted model "
                             "(fit(), load() or init_from() first)")
        if (train.n_inputs, train.n_outputs) != (self._n_inputs, self._n_outputs):
            raise ValueError(f"warm_start=True: train has D={train.n_inputs}, "
                             f"M={train.n_outputs}; allowed: the fitted D={self._n_inputs}, "
                             f"M={self._n_outputs}")

    def _fit_warm(self, train: SupervisedSet, val: SupervisedSet,
                  monitor: Monitor | None) -> TrainingHistory:
        """Family-specific warm-start fitting (families with :attr:`supports_warm_start`)."""
        raise NotImplementedError(f"{type(self).__name__} has no warm start")

    @abc.abstractmethod
    def _fit(self, train: SupervisedSet, val: SupervisedSet,
             monitor: Monitor | None) -> TrainingHistory:
        """Family-specific fitting; the normaliser is already set."""

    # --------------------------------------------------------------- prediction
    def _require_fitted(self) -> Normalizer:
        return self._fitted(self._normalizer)

    def _fitted(self, value: _T | None) -> _T:
        """``value``, a piece of fitted state, or a clear error if the model has none yet."""
        if value is None:
            raise RuntimeError(f"{type(self).__name__}: call fit() or load() before predicting")
        return value

    def _dims(self) -> tuple[int, int]:
        """``(D, M)``: the fitted input width and number of outputs."""
        return self._fitted(self._n_inputs), self._fitted(self._n_outputs)

    def _check_inputs(self, dS: Any, p: Any, u: Any) -> tuple[np.ndarray, ...]:
        D = self._n_inputs
        dS = np.asarray(dS, dtype=np.float64)
        check_shape("dS", dS, (None, D))
        n = dS.shape[0]
        p = np.asarray(p, dtype=np.float64)
        u = np.asarray(u, dtype=np.float64)
        check_shape("p", p, (n,), allowed=f"({n},) like dS")
        check_shape("u", u, (n,), allowed=f"({n},) like dS")
        for name, a in (("dS", dS), ("p", p), ("u", u)):
            check_all_finite(name, a)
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
        check_shape("dS", x, (self._n_inputs,))
        p = check_finite("p", p)
        u = check_finite("u", u)
        check_all_finite("dS", x)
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


class TorchFeedbackModel(FeedbackModel):
    """Base of the gradient-trained families (PMNN, FFNN).

    Subclasses implement ``_init_params`` (every tensor with a leading M
    axis, one slice per output network) and a functional ``_forward``.

    Parameters
    ----------
    config : dict
        The subclass's architecture kwargs (see :class:`FeedbackModel`).
    training : TrainingConfig, optional
        RMSProp training knobs; default :attr:`default_training`. The
        validation NMSE of every output dimension drives early stopping and
        ``patience`` counts evaluations without a new best in any of them.
    seed, num_threads
        See :class:`FeedbackModel`.
    """

    default_training: ClassVar[TrainingConfig | None] = TrainingConfig()
    supports_warm_start: ClassVar[bool] = True

    def __init__(self, config: dict[str, Any], *, training: TrainingConfig | None,
                 seed: int, num_threads: int | None) -> None:
        self.training = resolve_training(training, self.default_training)
        super().__init__(dict(config, **self.training.as_dict()), seed=seed,
                         num_threads=num_threads)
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
        return self._dims()[0]

    def _dropout(self, h: torch.Tensor, gen: torch.Generator | None) -> torch.Tensor:
        """Inverted dropout at the training rate (:func:`feedback_models.training.dropout`)."""
        return dropout(h, self.training.dropout, gen)

    @staticmethod
    def _uniform(shape: tuple[int, ...], fan_in: int, gen: torch.Generator) -> torch.Tensor:
        """torch.nn.Linear's initial scale (:func:`feedback_models.training.uniform_init`)."""
        return uniform_init(shape, fan_in, gen)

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
        return self._train(train, val, monitor, init=None)

    def _fit_warm(self, train: SupervisedSet, val: SupervisedSet,
                  monitor: Monitor | None) -> TrainingHistory:
        prev_params, prev_fast = self._get_state(), self._fast
        self._fast = None
        try:
            hist = self._train(train, val, monitor, init=prev_params)
        except BaseException:
            self._params, self._fast = prev_params, prev_fast
            raise
        self._fast = self._build_fast()
        return hist

    def _train(self, train: SupervisedSet, val: SupervisedSet, monitor: Monitor | None, *,
               init: Mapping[str, torch.Tensor] | None) -> TrainingHistory:
        """The RMSProp fit from ``init`` (a warm start) or from :meth:`_init_params`.

        The generator is seeded with ``self.seed`` either way; a warm start draws
        no initialisation from it.
        """
        gen = torch.Generator().manual_seed(self.seed)
        xt, gt, yt = self._tensors(train)
        xv, gv, yv = self._tensors(val)
        var_t = yt.double().var(dim=0, unbiased=False).numpy()
        var_v = yv.double().var(dim=0, unbiased=False).numpy()
        M = train.n_outputs
        start = init if init is not None else self._init_params(xt.shape[1], M, gen)
        params = {k: v.detach().to(torch.float32).clone().requires_grad_(True)
                  for k, v in start.items()}
        for k, v in params.items():
            if v.shape[0] != M:
                raise RuntimeError(f"parameter {k}: leading axis must be M={M}, got {v.shape}")
        self._params = params
        hist = TrainingHistory()
        best = {k: v.detach().clone() for k, v in params.items()}
        best_val = np.full(M, np.inf)
        best_step = np.zeros(M, dtype=np.int64)
        min_delta = self.training.min_delta

        def evaluate(step: int) -> tuple[bool, bool]:
            nonlocal best_val
            with torch.no_grad():
                tr = _nmse_torch(self._forward(params, xt, gt, None), yt, var_t)
                va = _nmse_torch(self._forward(params, xv, gv, None), yv, var_v)
            improved = va < best_val - min_delta
            if improved.any():
                idx = torch.from_numpy(improved)
                with torch.no_grad():
                    for k, v in params.items():
                        best[k][idx] = v.detach()[idx]
                best_val = np.where(improved, va, best_val)
                best_step[improved] = step
            hist.steps.append(step)
            hist.train_nmse.append(tr)
            hist.val_nmse.append(va)
            stop = monitor is not None and bool(monitor(self, EvalRecord(step, tr, va, improved)))
            return bool(improved.any()), stop

        def batch_loss(rows: torch.Tensor) -> torch.Tensor:
            y = self._forward(params, xt[rows], gt[rows], gen)
            return ((y - yt[rows]) ** 2).mean(dim=0).sum()

        stop_reason = train_rmsprop(params, self.training, n=xt.shape[0], gen=gen,
                                    batch_loss=batch_loss, evaluate=evaluate)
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
        y = torch.cat(out).numpy() if out else np.zeros((0, self._dims()[1]))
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

    def init_from(self, other: TorchFeedbackModel) -> TorchFeedbackModel:
        """Take over the weights, normaliser and dimensions of a fitted model.

        For a warm start with other training knobs or another seed:
        ``PMNN(hidden=..., training=cfg, seed=s).init_from(base)`` followed by
        ``fit(train, val, warm_start=True)``. ``other`` is left unchanged.

        Parameters
        ----------
        other : TorchFeedbackModel
            A fitted model of the same class and architecture (every
            :attr:`config` entry except the training knobs, ``seed`` and
            ``num_threads`` equal).

        Returns
        -------
        TorchFeedbackModel
            ``self``, now fitted (it predicts exactly what ``other`` predicts).

        Raises
        ------
        ValueError
            If ``other`` is of another class or architecture, or unfitted.
        """
        if type(other) is not type(self):
            raise ValueError(f"init_from: got {type(other).__name__}; allowed: "
                             f"{type(self).__name__}")
        if not other.is_fitted or other._params is None:
            raise ValueError("init_from: the source model is not fitted")
        free = {*TRAINING_FIELDS, "seed", "num_threads"}
        mine = {k: v for k, v in self._config.items() if k not in free}
        theirs = {k: v for k, v in other._config.items() if k not in free}
        differ = sorted(k for k in mine.keys() | theirs.keys()
                        if k not in mine or k not in theirs
                        or not np.array_equal(np.asarray(mine[k]), np.asarray(theirs[k])))
        if differ:
            raise ValueError(f"init_from: the architectures differ in {differ}")
        self._n_inputs, self._n_outputs = other._n_inputs, other._n_outputs
        self._normalizer = other._normalizer
        self._set_state(other._get_state())
        self._fast = self._build_fast()
        self.history = None
        return self

    # ----------------------------------------------------------------- state
    def _get_state(self) -> dict[str, torch.Tensor]:
        assert self._params is not None
        return {k: v.detach().clone().contiguous() for k, v in self._params.items()}

    def _set_state(self, state: Mapping[str, torch.Tensor]) -> None:
        ref = self._init_params(self._net_inputs(), self._dims()[1],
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
