"""The base class of the feedback-model families: the ``fit / predict / save / load`` API.

:class:`FeedbackModel` is the interface every family implements (PMNN, FFNN,
PCA+RBF, AE+RBF); :class:`~feedback_models.torch_model.TorchFeedbackModel` is the base
of the gradient-trained families (PMNN, FFNN), trained by
:func:`feedback_models.training.train_rmsprop` with a
:class:`~feedback_models.training.TrainingConfig`.

Each family class registers itself under its ``family`` id when it is defined
(:meth:`FeedbackModel.__init_subclass__`), and :meth:`FeedbackModel.load` looks the id a
file records up there; the file format itself, on plain dicts, is
:mod:`feedback_models.io`.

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
from asm_envs.errors import DataError

from .data import EvalRecord, Normalizer, SupervisedSet, TrainingHistory
from .io import (
    check_finite_tensors,
    config_from_file,
    model_dims,
    read_model_file,
    write_model_file,
)
from .metrics import nmse
from .training import TRAINING_FIELDS, TrainingConfig

__all__ = [
    "FeedbackModel",
    "Monitor",
    "load_model",
    "save_model",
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
    ``_set_state``. A class that sets ``family`` in its own body registers itself under
    that id when it is defined, which is how :meth:`load` finds it; an abstract base
    (no ``family`` of its own) or a subclass that inherits its parent's is not
    registered. The benchmark's configurations of the classes are listed in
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
    _by_family: ClassVar[dict[str, type[FeedbackModel]]] = {}
    """Every family class by its ``family`` id (filled by :meth:`__init_subclass__`)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Register a class that names its own ``family`` under that id.

        Raises
        ------
        TypeError
            If another class already registered the same id.
        """
        super().__init_subclass__(**kwargs)
        family = cls.__dict__.get("family", "")
        if not family:
            return
        known = FeedbackModel._by_family.get(family)
        # The same class defined again (a module reload) replaces its old self.
        if known is not None and (known.__module__, known.__qualname__) != (
                cls.__module__, cls.__qualname__):
            raise TypeError(f"family={family!r} of {cls.__qualname__} is already the id of "
                            f"{known.__module__}.{known.__qualname__}; allowed: a new id")
        FeedbackModel._by_family[family] = cls

    @staticmethod
    def family_classes() -> dict[str, type[FeedbackModel]]:
        """Every registered family class, by the ``family`` id its files record."""
        return dict(FeedbackModel._by_family)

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
        """Save as one versioned file, atomically; the format is :mod:`feedback_models.io`'s.

        Raises
        ------
        RuntimeError
            If the model is not fitted.
        """
        if not self.is_fitted:
            raise RuntimeError(f"{type(self).__name__}: fit() before save()")
        write_model_file(path, {
            "family": self.family,
            "config": self.config,
            "dims": dict(zip(("n_inputs", "n_outputs"), self._dims(), strict=True)),
            "normalizer": self._require_fitted().to_state(),
            "state": self._get_state(),
            "meta": {a: getattr(self, a) for a in self._meta_attrs},
            "history": None if self.history is None else self.history.as_dict(),
        })

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> FeedbackModel:
        """Load a file written by :meth:`save`.

        Called on a family class (``PMNN.load``), the file must hold that
        family; on ``FeedbackModel.load`` any registered family is accepted.

        Returns
        -------
        FeedbackModel
            A fitted model of the family recorded in the file.

        Raises
        ------
        DataError
            Naming the file (a ``ValueError``): not a regular file, unreadable / truncated /
            not a model file, damaged (checksum), unknown format version, unknown or
            unexpected family, or missing, ill-shaped or non-finite tensors.
        FileNotFoundError
            If ``path`` does not exist.
        """
        payload = read_model_file(path)
        family = payload.get("family")
        known = FeedbackModel._by_family
        if not isinstance(family, str) or family not in known:
            raise DataError(path, f"unknown model family; known: {sorted(known)}",
                            field="family", value=family)
        model_cls = known[family]
        if cls is not FeedbackModel and model_cls is not cls and not issubclass(model_cls, cls):
            raise DataError(path, f"holds family {family!r} ({model_cls.__name__}), expected "
                                  f"{cls.family!r} ({cls.__name__})", field="family")
        check_finite_tensors(path, payload)
        try:
            return model_cls._from_payload(path, payload)
        except DataError:
            raise
        except (KeyError, TypeError, ValueError, RuntimeError, AttributeError) as exc:
            raise DataError(path, f"malformed {family!r} model file: {type(exc).__name__}: "
                                  f"{exc}") from None

    @classmethod
    def _from_payload(cls, path: str | os.PathLike[str],
                      payload: Mapping[str, Any]) -> FeedbackModel:
        """A fitted model of this class from a checked file payload (see :meth:`load`)."""
        n_in, n_out = model_dims(path, payload)
        nz = Normalizer.from_state(payload["normalizer"])
        for name in ("x_std", "c_scale"):
            a = np.asarray(getattr(nz, name))
            if not np.all(a > 0):
                raise DataError(path, "must be > 0 everywhere (a scale)",
                                field=f"normalizer/{name}", value=float(a.min()))
        if not nz.u_scale > 0:
            raise DataError(path, "must be > 0 (a scale)", field="normalizer/u_scale",
                            value=nz.u_scale)
        model = cls.from_config(config_from_file(payload["config"]))
        model._n_inputs = n_in
        model._n_outputs = n_out
        model._normalizer = nz
        model._set_state(payload["state"])
        for k, v in payload.get("meta", {}).items():
            if k in cls._meta_attrs:
                setattr(model, k, v)
        hist = payload.get("history")
        model.history = None if hist is None else TrainingHistory.from_dict(hist)
        model._fast = model._build_fast()
        return model

    def phase_feature_weights(self) -> np.ndarray | None:
        """Per phase kernel, the weight of each hidden feature, shape (M, n_phase, H).

        What the benchmark's figure "nmse_and_dominant_features" ranks; None for a
        family without phase-modulated hidden features (PMNN overrides it).
        """
        return None

    def score(self, data: SupervisedSet) -> np.ndarray:
        """NMSE per output dimension of :meth:`predict` on ``data``, shape (M,)."""
        if not isinstance(data, SupervisedSet):
            raise ValueError(f"data: expected a SupervisedSet, got {type(data).__name__}")
        return nmse(self.predict(data.dS, data.p, data.u), data.C)


def save_model(model: FeedbackModel, path: str | os.PathLike[str]) -> None:
    """Write ``model`` to ``path``: :meth:`FeedbackModel.save`."""
    model.save(path)


def load_model(path: str | os.PathLike[str],
               expected: type[FeedbackModel] | None = None) -> FeedbackModel:
    """Load a model file of any family, or of ``expected``: :meth:`FeedbackModel.load`."""
    return (expected or FeedbackModel).load(path)
