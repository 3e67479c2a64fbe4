"""The base of the gradient-trained families (PMNN, FFNN): :class:`TorchFeedbackModel`.

Training runs in float32 on the CPU through :func:`feedback_models.training.train_rmsprop`
with a :class:`~feedback_models.training.TrainingConfig`; inference runs in float64 (see
:mod:`feedback_models.model` for the API both share with the closed-form families).

Each output dimension is its own network, stored as grouped weights with a leading M
axis. The regular tanh hidden layers are built, run and folded into the fast inference
path by one set of helpers here (:meth:`TorchFeedbackModel._init_hidden`,
:meth:`TorchFeedbackModel._hidden`, :func:`hidden_one`), which PMNN and FFNN share; the
families add their own output layers.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import torch

from .data import EvalRecord, SupervisedSet, TrainingHistory
from .model import FeedbackModel, Monitor
from .training import (
    TRAINING_FIELDS,
    TrainingConfig,
    dropout,
    resolve_training,
    train_rmsprop,
    uniform_init,
)

__all__ = ["TorchFeedbackModel", "hidden_one"]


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
    hidden: tuple[int, ...]
    """Widths of the regular tanh hidden layers (set by the family before ``__init__``)."""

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

    # ------------------------------------------------------- regular hidden layers
    def _init_hidden(self, params: dict[str, torch.Tensor], n_in: int, n_out: int,
                     gen: torch.Generator) -> int:
        """Add the initial regular hidden layers to ``params``; return the last width.

        ``W{l}`` (M, H_l, H_{l-1}) and ``b{l}`` (M, H_l) for each width H_l of
        :attr:`hidden`, drawn from ``gen`` in that order (``W0, b0, W1, ...``), with
        ``H_{-1} = n_in``. The family draws its output layers after these.

        Returns
        -------
        int
            Width of the last hidden layer, ``n_in`` if there is none.
        """
        prev = n_in
        for i, width in enumerate(self.hidden):
            params[f"W{i}"] = self._uniform((n_out, width, prev), prev, gen)
            params[f"b{i}"] = self._uniform((n_out, width), prev, gen)
            prev = width
        return prev

    def _hidden(self, params: Mapping[str, torch.Tensor], x: torch.Tensor,
                gen: torch.Generator | None, *, drop_last: bool) -> torch.Tensor:
        """Run the regular hidden layers ``h_l = tanh(W_l h_{l-1} + b_l)`` on ``x`` (n, D).

        Dropout (:meth:`_dropout`) follows every layer, or every layer but the last when
        ``drop_last`` is false. Returns (M, n, H_L), or ``x`` itself without hidden layers.
        """
        h = x  # (n, D), shared by all M networks
        last = len(self.hidden) - 1
        for i in range(len(self.hidden)):
            W, b = params[f"W{i}"], params[f"b{i}"]
            # (n, D) @ (M, D, H) broadcasts to (M, n, H); later (M, n, K) @ (M, K, H).
            h = torch.tanh(torch.matmul(h, W.transpose(1, 2)) + b[:, None, :])
            if drop_last or i < last:
                h = self._dropout(h, gen)
        return h

    def _fast_hidden(self, P: Mapping[str, np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
        """float64 hidden layers for :func:`hidden_one`, the input normalisation folded
        into the first: ``W (x - mu) / s + b = (W / s) x + (b - (W / s) mu)``."""
        nz = self._require_fitted()
        layers = [(P[f"W{i}"], P[f"b{i}"]) for i in range(len(self.hidden))]
        if layers:
            W = layers[0][0] / nz.x_std
            layers[0] = (W, layers[0][1] - W @ nz.x_mean)
        return [(np.ascontiguousarray(W), np.ascontiguousarray(b)) for W, b in layers]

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


def hidden_one(layers: list[tuple[np.ndarray, np.ndarray]], x: np.ndarray) -> np.ndarray:
    """The hidden layers of :meth:`TorchFeedbackModel._fast_hidden` on one sample ``x`` (D,).

    Returns (M, H_L), or ``x`` itself without hidden layers.
    """
    h = x
    for i, (W, b) in enumerate(layers):
        # First layer: (M,H,D) @ (D,) -> (M,H); later: batched (M,H,K) @ (M,K,1).
        z = W @ h if i == 0 else (W @ h[:, :, None])[:, :, 0]
        h = np.tanh(z + b)
    return h
