"""Separated feature learning + phase-modulated linear layer: PCA+RBF and autoencoder+RBF.

Section "Comparison between Separated versus Embedded Feature Representation
and Phase-Dependent Learning": a fixed feature map ``z = phi(dS)`` (PCA
retaining 99 % of the variance, or an autoencoder with as many latent units),
followed by the phase-modulated linear layer of eq. phase_modulation_layer
without regular hidden layers,

    C = sum_i G_i(p, u) (W_i z + b_i)        (per output dimension),

with ``G`` of eq. CouplingTermPhaseModulator. This layer is linear in
``(W, b)``: with features ``F = G (x) [z, 1]`` (row-wise Kronecker product,
``N (k + 1)`` columns) it is ``C = F beta``, so we fit ``beta`` in closed form
by ridge regression. One SVD of the training features gives the solution for
every ridge value at once (``beta(l) = V diag(s / (s^2 + l)) U^T y``); the ridge
is chosen per output dimension by validation NMSE over a small grid. Ridge
values are relative to the mean squared singular value of ``F``, so the grid
does not depend on the number of samples or the feature scale.

As for PMNN, outputs are de-normalised by scaling only, so ``u == 0`` gives
``G == 0`` and ``C == 0`` exactly.

The autoencoder is trained first, on ``dS`` alone (reconstruction MSE,
RMSProp, early stopping on validation reconstruction MSE), then frozen; the
linear layer is then fitted in closed form on its latent code. The two stages
are separate on purpose: that separation is what the paper's comparison is
about.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from asm_envs._checks import check_finite, check_int, check_layers, fail

from .data import EvalRecord, SupervisedSet, TrainingHistory
from .metrics import nmse
from .model import FeedbackModel, Monitor
from .phase import phase_kernels_np, resolve_kernels
from .training import TrainingConfig, dropout, resolve_training, train_rmsprop, uniform_init

__all__ = [
    "DEFAULT_RIDGE",
    "AutoencoderRBF",
    "PCARBF",
    "fit_pca",
    "fit_phase_linear_ridge",
    "phase_linear_features",
]

DEFAULT_RIDGE: tuple[float, ...] = (1e-10, 1e-8, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
"""Default relative ridge grid (fraction of the mean squared singular value of F)."""


# ------------------------------------------------------------------ closed form


def fit_pca(x: np.ndarray, variance: float = 0.99,
            n_components: int | None = None) -> dict[str, np.ndarray]:
    """PCA of ``x`` keeping the fewest components that explain ``variance``.

    Parameters
    ----------
    x : ndarray, shape (n, D)
        Data (here: normalised ``dS``).
    variance : float
        Fraction of the total variance to retain (paper: 0.99).
    n_components : int, optional
        Override the variance rule with a fixed number of components.

    Returns
    -------
    dict
        ``mean`` (D,), ``components`` (k, D) with orthonormal rows,
        ``scales`` (k,) = component standard deviations (floored),
        ``explained_variance_ratio`` (min(n, D),).
    """
    mean = x.mean(axis=0)
    _, s, vt = np.linalg.svd(x - mean, full_matrices=False)
    ev = s**2 / x.shape[0]
    total = ev.sum()
    ratio = ev / total if total > 0 else np.zeros_like(ev)
    if n_components is None:
        # Smallest k with cumulative ratio >= variance.
        k = int(np.searchsorted(np.cumsum(ratio), variance, side="left")) + 1
    else:
        k = n_components
    k = max(1, min(k, vt.shape[0]))
    scales = np.sqrt(ev[:k])
    floor = 1e-12 * max(float(np.sqrt(ev[0])) if ev.size else 0.0, 1.0)
    scales = np.where(scales > floor, scales, 1.0)
    return {"mean": mean, "components": vt[:k].copy(), "scales": scales,
            "explained_variance_ratio": ratio}


def phase_linear_features(G: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Design matrix of the phase-modulated linear layer: ``F = G (x) [z, 1]``.

    Parameters
    ----------
    G : ndarray, shape (n, N)
    z : ndarray, shape (n, k)

    Returns
    -------
    ndarray, shape (n, N * (k + 1))
        Column ``i * (k + 1) + j`` is ``G_i z_j`` (``j = k`` is the bias).
    """
    n = z.shape[0]
    zt = np.concatenate([z, np.ones((n, 1))], axis=1)
    return (G[:, :, None] * zt[:, None, :]).reshape(n, -1)


def fit_phase_linear_ridge(
    F_tr: np.ndarray, y_tr: np.ndarray, F_va: np.ndarray, y_va: np.ndarray,
    ridge: Sequence[float],
) -> dict[str, np.ndarray]:
    """Ridge regression ``y = F beta`` for a grid of ridges, chosen per output by val NMSE.

    Parameters
    ----------
    F_tr, F_va : ndarray, shape (n, P)
        Training / validation design matrices.
    y_tr, y_va : ndarray, shape (n, M)
        Targets.
    ridge : sequence of float
        Relative ridge values ``r``; the penalty is ``lambda = r * mean(s^2)``
        on ``||F beta - y||^2``, where ``s`` are the singular values of
        ``F_tr``.

    Returns
    -------
    dict
        ``beta`` (P, M), ``ridge`` (M,) chosen values, ``grid_train_nmse`` and
        ``grid_val_nmse`` (R, M).
    """
    grid = np.asarray(ridge, dtype=np.float64)
    U, s, Vt = np.linalg.svd(F_tr, full_matrices=False)
    energy = float(np.mean(s**2)) if s.size else 0.0
    lam = grid * (energy if energy > 0 else 1.0)
    Uy = U.T @ y_tr  # (P', M)
    with np.errstate(divide="ignore", invalid="ignore"):
        filt = np.where(s > 0, s / (s**2 + lam[:, None]), 0.0)  # (R, P')
    B = np.einsum("qp,rq,qm->rpm", Vt, filt, Uy)  # (R, P, M), all ridges at once
    pred_tr = np.einsum("np,rpm->rnm", F_tr, B)
    pred_va = np.einsum("np,rpm->rnm", F_va, B)
    g_tr = np.stack([nmse(pred_tr[r], y_tr) for r in range(grid.size)])
    g_va = np.stack([nmse(pred_va[r], y_va) for r in range(grid.size)])
    best = np.argmin(g_va, axis=0)  # (M,), first (smallest ridge) on ties
    M = y_tr.shape[1]
    beta = B[best, :, np.arange(M)].T  # (P, M)
    return {"beta": beta, "ridge": grid[best], "grid_train_nmse": g_tr, "grid_val_nmse": g_va,
            "best_index": best}


def _check_ridge(ridge: Any) -> tuple[float, ...]:
    allowed = "a float >= 0 or a non-empty sequence of them"
    try:
        vals = (ridge,) if isinstance(ridge, int | float | np.floating) else tuple(ridge)
    except TypeError:
        raise fail("ridge", ridge, allowed) from None
    if len(vals) == 0:
        raise fail("ridge", ridge, allowed)
    return tuple(check_finite("ridge", v, low=0.0) for v in vals)


# ------------------------------------------------------------------ base class


class _PhaseLinearModel(FeedbackModel):
    """A fixed encoder ``z = phi(x_n)`` followed by the closed-form phase-modulated linear layer.

    Subclasses implement the encoder: ``_fit_encoder``, ``_encode``, ``_fast_encoder``,
    ``_encode_one``, ``_encoder_state``, ``_set_encoder_state``.
    """

    center_output = False  # scale-only output normalisation keeps C(u=0) == 0

    def __init__(self, config: dict[str, Any], *, variance: float, ridge: Any, n_phase: int,
                 centers: np.ndarray | None, widths: np.ndarray | None, seed: int,
                 num_threads: int | None) -> None:
        self.variance = check_finite("variance", variance, low=0.0, high=1.0, low_open=True)
        self.ridge = _check_ridge(ridge)
        self.n_phase = check_int("n_phase", n_phase, 1)
        c, h = resolve_kernels(centers, widths, self.n_phase)
        self.centers, self.widths = c, h
        super().__init__(dict(config, variance=self.variance, ridge=self.ridge,
                              n_phase=self.n_phase, centers=c, widths=h),
                         seed=seed, num_threads=num_threads)
        self._W: np.ndarray | None = None  # (M, N, k)
        self._b: np.ndarray | None = None  # (M, N)
        self._z_mean: np.ndarray | None = None
        self._z_std: np.ndarray | None = None
        self.n_components: int | None = None  # latent / PCA dimension k after fit
        self.explained_variance_ratio: np.ndarray | None = None

    # ------------------------------------------------------------ encoder API
    @abc.abstractmethod
    def _fit_encoder(self, x_tr: np.ndarray, x_va: np.ndarray) -> dict[str, Any]:
        """Fit the encoder on normalised inputs; return history extras."""

    @abc.abstractmethod
    def _encode(self, x_n: np.ndarray) -> np.ndarray:
        """Latent code (n, k) of normalised inputs, float64."""

    @abc.abstractmethod
    def _fast_encoder(self) -> dict[str, Any]:
        """float64 encoder weights acting on *raw* dS (normalisation folded in)."""

    @abc.abstractmethod
    def _encode_one(self, fast: dict[str, Any], x: np.ndarray) -> np.ndarray:
        """Latent code (k,) of one raw dS."""

    @abc.abstractmethod
    def _encoder_state(self) -> dict[str, torch.Tensor]: ...

    @abc.abstractmethod
    def _set_encoder_state(self, state: Mapping[str, torch.Tensor]) -> None: ...

    # --------------------------------------------------------------- helpers
    def _G(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        nz = self._require_fitted()
        return phase_kernels_np(p, nz.norm_u(u), self.centers, self.widths)

    def _latent(self, dS: np.ndarray) -> np.ndarray:
        z = self._encode(self._require_fitted().norm_x(dS))
        return (z - self._fitted(self._z_mean)) / self._fitted(self._z_std)

    # ---------------------------------------------------------------- fitting
    def _fit(self, train: SupervisedSet, val: SupervisedSet,
             monitor: Monitor | None) -> TrainingHistory:
        nz = self._require_fitted()
        extra = self._fit_encoder(nz.norm_x(train.dS), nz.norm_x(val.dS))
        z_tr = self._encode(nz.norm_x(train.dS))
        # Standardise the code so one relative ridge grid suits every encoder.
        self._z_mean = z_tr.mean(axis=0)
        sd = z_tr.std(axis=0)
        self._z_std = np.where(sd > 1e-12, sd, 1.0)
        z_tr = (z_tr - self._z_mean) / self._z_std
        z_va = self._latent(val.dS)
        F_tr = phase_linear_features(self._G(train.p, train.u), z_tr)
        F_va = phase_linear_features(self._G(val.p, val.u), z_va)
        sol = fit_phase_linear_ridge(F_tr, nz.norm_c(train.C), F_va, nz.norm_c(val.C),
                                     self.ridge)
        k, N, M = z_tr.shape[1], self.n_phase, train.n_outputs
        beta = sol["beta"].reshape(N, k + 1, M)
        self._W = np.ascontiguousarray(beta[:, :k, :].transpose(2, 0, 1))  # (M, N, k)
        self._b = np.ascontiguousarray(beta[:, k, :].T)  # (M, N)
        best = sol["best_index"]
        tr = sol["grid_train_nmse"][best, np.arange(M)]
        va = sol["grid_val_nmse"][best, np.arange(M)]
        extra.update(ridge_grid=list(self.ridge), ridge=sol["ridge"],
                     grid_train_nmse=sol["grid_train_nmse"],
                     grid_val_nmse=sol["grid_val_nmse"], n_components=int(k))
        hist = TrainingHistory(steps=[0], train_nmse=[tr], val_nmse=[va],
                               best_step=np.zeros(M, dtype=np.int64), best_val_nmse=va,
                               stop_reason="closed_form", extra=extra)
        if monitor is not None:
            monitor(self, EvalRecord(0, tr, va, np.ones(M, dtype=bool)))
        return hist

    # ------------------------------------------------------------- inference
    def _predict_raw(self, dS: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        nz = self._require_fitted()
        z = self._latent(dS)
        G = self._G(p, u)
        a = (np.einsum("mjk,nk->nmj", self._fitted(self._W), z)
             + self._fitted(self._b))  # (n, M, N)
        return nz.denorm_c(np.einsum("nj,nmj->nm", G, a))

    def _build_fast(self) -> dict[str, Any]:
        nz = self._require_fitted()
        # Fold the code standardisation and the output / u scales into the head.
        W = self._fitted(self._W) / self._fitted(self._z_std)
        b = self._fitted(self._b) - W @ self._fitted(self._z_mean)
        k = (nz.c_scale / nz.u_scale)
        return {"enc": self._fast_encoder(), "W": np.ascontiguousarray(W * k[:, None, None]),
                "b": b * k[:, None], "c": self.centers, "h": self.widths}

    def _predict_one_fast(self, fast: dict[str, Any], x: np.ndarray, p: float,
                          u: float) -> np.ndarray:
        z = self._encode_one(fast["enc"], x)
        a = fast["W"] @ z + fast["b"]  # (M, N)
        logits = -fast["h"] * (p - fast["c"]) ** 2
        e = np.exp(logits - logits.max())
        return a @ (e * (u / e.sum()))

    def design_matrix(self, dS: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The design matrix ``F`` of the fitted head: ``C_n = F beta`` (normalised output).

        Parameters
        ----------
        dS : ndarray, shape (n, D)
        p, u : ndarray, shape (n,)

        Returns
        -------
        ndarray, shape (n, N * (k + 1))
            :func:`phase_linear_features` of the phase kernels and the
            standardised latent code.
        """
        self._require_fitted()
        return phase_linear_features(self._G(p, u), self._latent(dS))

    def encoder_info(self) -> dict[str, Any]:
        """JSON-friendly details of the fitted encoder, recorded per benchmark job.

        Empty for PCA (its dimension is ``n_components``); the autoencoder adds its own.
        """
        return {}

    def phase_linear_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """``W`` (M, N, k) and ``b`` (M, N) of the phase-modulated linear layer
        (acting on the standardised latent code)."""
        return self._fitted(self._W).copy(), self._fitted(self._b).copy()

    # ----------------------------------------------------------------- state
    def _get_state(self) -> dict[str, torch.Tensor]:
        t = lambda a: torch.from_numpy(np.array(a, dtype=np.float64))  # noqa: E731
        st = {"W": t(self._W), "b": t(self._b), "z_mean": t(self._z_mean),
              "z_std": t(self._z_std)}
        if self.explained_variance_ratio is not None:
            st["explained_variance_ratio"] = t(self.explained_variance_ratio)
        st.update({f"enc.{k}": v for k, v in self._encoder_state().items()})
        return st

    def _set_state(self, state: Mapping[str, torch.Tensor]) -> None:
        for key in ("W", "b", "z_mean", "z_std"):
            if key not in state:
                raise ValueError(f"missing tensor {key!r}")
        W = state["W"].double().numpy().copy()
        b = state["b"].double().numpy().copy()
        M, N = self._n_outputs, self.n_phase
        if W.ndim != 3 or W.shape[:2] != (M, N) or b.shape != (M, N):
            raise ValueError(f"tensor 'W'/'b': expected shapes (M={M}, N={N}, k) / ({M}, {N}), "
                             f"got {tuple(W.shape)} / {tuple(b.shape)}")
        self._W, self._b = W, b
        self._z_mean = state["z_mean"].double().numpy().copy()
        self._z_std = state["z_std"].double().numpy().copy()
        self.n_components = int(W.shape[2])
        evr = state.get("explained_variance_ratio")
        self.explained_variance_ratio = None if evr is None else evr.double().numpy().copy()
        self._set_encoder_state({k[4:]: v for k, v in state.items() if k.startswith("enc.")})


# ---------------------------------------------------------------------- PCA+RBF


class PCARBF(_PhaseLinearModel):
    """PCA features + phase-modulated linear layer, fitted in closed form.

    Parameters
    ----------
    variance : float
        Fraction of the (normalised) ``dS`` variance the PCA retains (paper:
        0.99, which gave 7 and 6 of 38 dimensions for primitives 2 and 3).
    ridge : float or sequence of float
        Relative ridge value(s); with several, the best per output dimension
        by validation NMSE is kept (see :func:`fit_phase_linear_ridge`).
    n_phase : int
        Number of phase kernels N (paper: 25).
    components : int, optional
        Fixed number of PCA components, overriding ``variance``.
    centers, widths : array_like, optional
        Phase kernels; default the DMP's own (as in PMNN).
    seed, num_threads
        See :class:`~feedback_models.model.FeedbackModel` (the fit is
        deterministic; ``seed`` is unused but kept for a uniform interface).

    Attributes
    ----------
    n_components : int
        PCA dimension k picked by ``fit``.
    explained_variance_ratio : ndarray
        Variance ratio of every principal component of the training ``dS``.
    """

    family = "pca_rbf"

    def __init__(
        self,
        variance: float = 0.99,
        ridge: float | Sequence[float] = DEFAULT_RIDGE,
        n_phase: int = 25,
        *,
        components: int | None = None,
        centers: np.ndarray | None = None,
        widths: np.ndarray | None = None,
        seed: int = 0,
        num_threads: int | None = None,
    ) -> None:
        self.components = None if components is None else check_int("components", components, 1)
        super().__init__(dict(components=self.components), variance=variance, ridge=ridge,
                         n_phase=n_phase, centers=centers, widths=widths, seed=seed,
                         num_threads=num_threads)
        self._pca: dict[str, np.ndarray] | None = None

    def _fit_encoder(self, x_tr: np.ndarray, x_va: np.ndarray) -> dict[str, Any]:
        self._pca = fit_pca(x_tr, self.variance, self.components)
        self.n_components = int(self._pca["components"].shape[0])
        self.explained_variance_ratio = self._pca["explained_variance_ratio"]
        return {"explained_variance_ratio": self.explained_variance_ratio}

    def _encode(self, x_n: np.ndarray) -> np.ndarray:
        pca = self._fitted(self._pca)
        # Whitened scores: unit variance per component, so the ridge is isotropic.
        return (x_n - pca["mean"]) @ pca["components"].T / pca["scales"]

    def _fast_encoder(self) -> dict[str, Any]:
        nz, pca = self._require_fitted(), self._fitted(self._pca)
        A = pca["components"] / nz.x_std / pca["scales"][:, None]  # (k, D) on raw dS
        a0 = -A @ nz.x_mean - pca["components"] @ pca["mean"] / pca["scales"]
        return {"A": np.ascontiguousarray(A), "a0": a0}

    def _encode_one(self, fast: dict[str, Any], x: np.ndarray) -> np.ndarray:
        return fast["A"] @ x + fast["a0"]

    def _encoder_state(self) -> dict[str, torch.Tensor]:
        pca = self._fitted(self._pca)
        return {k: torch.from_numpy(np.array(pca[k], dtype=np.float64))
                for k in ("mean", "components", "scales")}

    def _set_encoder_state(self, state: Mapping[str, torch.Tensor]) -> None:
        for key in ("mean", "components", "scales"):
            if key not in state:
                raise ValueError(f"missing tensor 'enc.{key}'")
        self._pca = {k: state[k].double().numpy().copy() for k in ("mean", "components",
                                                                     "scales")}
        if self._pca["components"].shape != (self.n_components, self._n_inputs):
            raise ValueError(f"tensor 'enc.components': expected shape "
                             f"({self.n_components}, {self._n_inputs}), got "
                             f"{self._pca['components'].shape}")


# ---------------------------------------------------------------------- AE+RBF


class AutoencoderRBF(_PhaseLinearModel):
    """Autoencoder features + phase-modulated linear layer (closed form).

    The encoder is ``D -> hidden... -> latent`` with tanh on every layer
    (including the code); the decoder mirrors it, ``latent -> reversed(hidden)
    -> D``, tanh on its hidden layers and a linear output. It is trained on
    normalised ``dS`` to minimise the reconstruction MSE with RMSProp and
    mini-batches, keeping the weights of the best validation reconstruction
    MSE. The coupling-term layer is then fitted in closed form on the frozen
    code (see the module docstring).

    Parameters
    ----------
    latent : int, optional
        Code size. Default: the PCA dimension that :class:`PCARBF` with the
        same ``variance`` would pick on the training ``dS`` (the paper: "the
        dimensions of the latent space of the autoencoders were 7 and 6").
    hidden : tuple of int
        Encoder hidden widths between input and code (mirrored in the decoder).
    variance, ridge, n_phase, centers, widths
        As in :class:`PCARBF`.
    training : TrainingConfig, optional
        Training knobs of the autoencoder, as for PMNN but on the
        reconstruction MSE; default :attr:`default_training` (dropout 0 on the
        encoder/decoder hidden layers, since the autoencoder is not the paper's
        regularised regressor; at most 3000 steps).
    seed, num_threads
        See :class:`~feedback_models.model.FeedbackModel`.
    """

    family = "ae_rbf"
    default_training = TrainingConfig(dropout=0.0, max_steps=3000)
    _meta_attrs = ("pca_dimension",)

    def __init__(
        self,
        latent: int | None = None,
        hidden: tuple[int, ...] = (32,),
        variance: float = 0.99,
        ridge: float | Sequence[float] = DEFAULT_RIDGE,
        n_phase: int = 25,
        *,
        centers: np.ndarray | None = None,
        widths: np.ndarray | None = None,
        training: TrainingConfig | None = None,
        seed: int = 0,
        num_threads: int | None = None,
    ) -> None:
        self.latent = None if latent is None else check_int("latent", latent, 1)
        self.hidden = check_layers("hidden", hidden)
        self.training = resolve_training(training, self.default_training)
        super().__init__(
            dict(latent=self.latent, hidden=self.hidden, **self.training.as_dict()),
            variance=variance, ridge=ridge, n_phase=n_phase, centers=centers, widths=widths,
            seed=seed, num_threads=num_threads,
        )
        self._ae: dict[str, torch.Tensor] | None = None
        self.pca_dimension: int | None = None

    # ------------------------------------------------------------- network
    def _enc_sizes(self, D: int, k: int) -> list[int]:
        return [D, *self.hidden, k]

    def _init_ae(self, D: int, k: int, gen: torch.Generator) -> dict[str, torch.Tensor]:
        enc = self._enc_sizes(D, k)
        dec = enc[::-1]
        P: dict[str, torch.Tensor] = {}
        for tag, sizes in (("e", enc), ("d", dec)):
            for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
                P[f"{tag}W{i}"] = uniform_init((b, a), a, gen)
                P[f"{tag}b{i}"] = uniform_init((b,), a, gen)
        return P

    def _n_layers(self) -> int:
        return len(self.hidden) + 1

    def _drop(self, h: torch.Tensor, gen: torch.Generator | None) -> torch.Tensor:
        return dropout(h, self.training.dropout, gen)

    def _enc_t(self, P: Mapping[str, torch.Tensor], x: torch.Tensor,
               gen: torch.Generator | None = None) -> torch.Tensor:
        L = self._n_layers()
        h = x
        for i in range(L):
            h = torch.tanh(h @ P[f"eW{i}"].T + P[f"eb{i}"])
            if i < L - 1:
                h = self._drop(h, gen)
        return h

    def _dec_t(self, P: Mapping[str, torch.Tensor], z: torch.Tensor,
               gen: torch.Generator | None = None) -> torch.Tensor:
        L = self._n_layers()
        h = z
        for i in range(L):
            h = h @ P[f"dW{i}"].T + P[f"db{i}"]
            if i < L - 1:
                h = self._drop(torch.tanh(h), gen)
        return h

    def _fit_encoder(self, x_tr: np.ndarray, x_va: np.ndarray) -> dict[str, Any]:
        D = x_tr.shape[1]
        pca = fit_pca(x_tr, self.variance)
        self.pca_dimension = int(pca["components"].shape[0])
        self.explained_variance_ratio = pca["explained_variance_ratio"]
        k = self.latent if self.latent is not None else self.pca_dimension
        self.n_components = k
        gen = torch.Generator().manual_seed(self.seed)
        P = {n: v.requires_grad_(True) for n, v in self._init_ae(D, k, gen).items()}
        xt = torch.from_numpy(x_tr.astype(np.float32))
        xv = torch.from_numpy(x_va.astype(np.float32))

        def recon(x: torch.Tensor) -> float:
            with torch.no_grad():
                return float(((self._dec_t(P, self._enc_t(P, x)) - x) ** 2).mean())

        best: dict[str, torch.Tensor] = {}
        best_val, best_step = math.inf, 0
        steps: list[int] = []
        tr_hist: list[float] = []
        va_hist: list[float] = []
        min_delta = self.training.min_delta

        def evaluate(step: int) -> tuple[bool, bool]:
            nonlocal best, best_val, best_step
            va = recon(xv)
            steps.append(step)
            tr_hist.append(recon(xt))
            va_hist.append(va)
            # Step 0 sets the reference; later steps must beat it by more than min_delta.
            if step == 0 or va < best_val - min_delta:
                best = {n_: v.detach().clone() for n_, v in P.items()}
                best_val, best_step = va, step
                return True, False
            return False, False

        def batch_loss(rows: torch.Tensor) -> torch.Tensor:
            xb = xt[rows]
            return ((self._dec_t(P, self._enc_t(P, xb, gen), gen) - xb) ** 2).mean()

        reason = train_rmsprop(P, self.training, n=xt.shape[0], gen=gen,
                               batch_loss=batch_loss, evaluate=evaluate)
        self._ae = best
        return {"pca_dimension": self.pca_dimension,
                "autoencoder": {"steps": steps, "train_mse": tr_hist, "val_mse": va_hist,
                                "best_step": best_step, "stop_reason": reason}}

    def encoder_info(self) -> dict[str, Any]:
        """The PCA dimension the latent size follows, and the autoencoder's restored step."""
        hist = self._fitted(self.history)
        return {"pca_dimension": int(self._fitted(self.pca_dimension)),
                "ae_best_step": int(hist.extra["autoencoder"]["best_step"])}

    def _encode(self, x_n: np.ndarray) -> np.ndarray:
        P = {k: v.double() for k, v in self._fitted(self._ae).items()}
        with torch.no_grad():
            return self._enc_t(P, torch.from_numpy(np.ascontiguousarray(x_n))).numpy()

    def reconstruct(self, dS: np.ndarray) -> np.ndarray:
        """Autoencoder reconstruction of ``dS`` (n, D), in the original units."""
        nz = self._require_fitted()
        P = {k: v.double() for k, v in self._fitted(self._ae).items()}
        x = torch.from_numpy(np.ascontiguousarray(nz.norm_x(np.asarray(dS, dtype=np.float64))))
        with torch.no_grad():
            y = self._dec_t(P, self._enc_t(P, x)).numpy()
        return y * nz.x_std + nz.x_mean

    def _fast_encoder(self) -> dict[str, Any]:
        nz = self._require_fitted()
        layers = []
        ae = self._fitted(self._ae)
        for i in range(self._n_layers()):
            W = ae[f"eW{i}"].double().numpy().copy()
            b = ae[f"eb{i}"].double().numpy().copy()
            if i == 0:
                W = W / nz.x_std
                b = b - W @ nz.x_mean
            layers.append((np.ascontiguousarray(W), b))
        return {"layers": layers}

    def _encode_one(self, fast: dict[str, Any], x: np.ndarray) -> np.ndarray:
        h = x
        for W, b in fast["layers"]:
            h = np.tanh(W @ h + b)
        return h

    def _encoder_state(self) -> dict[str, torch.Tensor]:
        return {k: v.detach().clone() for k, v in self._fitted(self._ae).items()}

    def _set_encoder_state(self, state: Mapping[str, torch.Tensor]) -> None:
        ref = self._init_ae(self._dims()[0], self._fitted(self.n_components),
                            torch.Generator().manual_seed(0))
        ae = {}
        for k, v in ref.items():
            if k not in state:
                raise ValueError(f"missing tensor 'enc.{k}'")
            if tuple(state[k].shape) != tuple(v.shape):
                raise ValueError(f"tensor 'enc.{k}': expected shape {tuple(v.shape)}, got "
                                 f"{tuple(state[k].shape)}")
            ae[k] = state[k].detach().to(torch.float32).clone()
        self._ae = ae
