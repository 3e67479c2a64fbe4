"""Phase-modulated neural network (PMNN), Section "Phase-Modulated Neural Network Structure".

For each output dimension (one network per dimension, as in the paper):

* regular hidden layers ``h_l = tanh(W_l h_{l-1} + b_l)``, ``h_0 = dS``;
* the phase-modulated layer, eq. phase_modulation_layer,
  ``m = G(p, u) * (W_m h_L + b_m)`` with ``G`` of eq. CouplingTermPhaseModulator;
* the output ``C = w_Cm^T m``, with **no output bias**.

Because ``G`` is proportional to ``u``, ``C == 0`` exactly whenever ``u == 0``
(start and end of a primitive); the output is de-normalised by a pure scaling
(see :mod:`feedback_models.data`) so the property survives de-normalisation.

The M networks are one set of grouped tensors with a leading M axis and are
evaluated together with batched matmuls; there is no Python loop over M.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from asm_envs._checks import check_int, check_layers

from .phase import phase_kernels, resolve_kernels
from .torch_model import TorchFeedbackModel, hidden_one
from .training import TrainingConfig

__all__ = ["PMNN"]


class PMNN(TorchFeedbackModel):
    """Phase-modulated neural network, eqs. phase_modulation_layer and
    CouplingTermPhaseModulator.

    Parameters
    ----------
    hidden : tuple of int
        Widths of the regular tanh hidden layers; the paper's PMNN-100 is
        ``(100,)``, PMNN-6 is ``(6,)``. ``()`` is the "no regular hidden
        layer" variant, ``m = G * (W_m dS + b_m)``.
    n_phase : int
        Number N of phase kernels (paper: 25).
    centers, widths : array_like, shape (n_phase,), optional
        Kernel centres ``c_i`` and widths ``h_i``. Default: the DMP's own,
        ``asm_envs.dmp.CanonicalSystem(n_basis=n_phase).centers / .widths``,
        so that the phase nodes line up with the forcing-term kernels.
    training : TrainingConfig, optional
        RMSProp training knobs (default ``TrainingConfig()``: dropout 0.5 as in
        the paper, learning rate 1e-3, at most 5000 steps). Dropout acts on the
        regular hidden layers only, not on the inputs or on the phase-modulated
        layer ``m``: at a given phase only a few ``G_i`` are non-negligible, and
        dropping them would zero the output rather than regularise features.
    seed, num_threads
        See :class:`~feedback_models.model.FeedbackModel`.

    Notes
    -----
    Parameter tensors (leading axis M):
    ``W{l}`` (M, H_l, H_{l-1}), ``b{l}`` (M, H_l), ``Wm`` (M, N, H_L),
    ``bm`` (M, N), ``w`` (M, N).
    """

    family = "pmnn"
    center_output = False  # scale-only output normalisation keeps C(u=0) == 0

    def __init__(
        self,
        hidden: tuple[int, ...] = (100,),
        n_phase: int = 25,
        *,
        centers: np.ndarray | None = None,
        widths: np.ndarray | None = None,
        training: TrainingConfig | None = None,
        seed: int = 0,
        num_threads: int | None = None,
    ) -> None:
        self.hidden = check_layers("hidden", hidden)
        self.n_phase = check_int("n_phase", n_phase, 1)
        c, h = resolve_kernels(centers, widths, self.n_phase)
        self.centers, self.widths = c, h
        self._c_t = torch.from_numpy(c)
        self._h_t = torch.from_numpy(h)
        super().__init__(
            dict(hidden=self.hidden, n_phase=self.n_phase, centers=c, widths=h),
            training=training, seed=seed, num_threads=num_threads,
        )

    # ----------------------------------------------------------------- network
    def _init_params(self, n_in: int, n_out: int,
                     gen: torch.Generator) -> dict[str, torch.Tensor]:
        M, N = n_out, self.n_phase
        params: dict[str, torch.Tensor] = {}
        prev = self._init_hidden(params, n_in, M, gen)
        params["Wm"] = self._uniform((M, N, prev), prev, gen)
        params["bm"] = self._uniform((M, N), prev, gen)
        params["w"] = self._uniform((M, N), N, gen)
        return params

    def _phase(self, p: torch.Tensor, u_n: torch.Tensor) -> torch.Tensor:
        # G does not depend on the weights: computed once per data set, not per step.
        return phase_kernels(p, u_n, self._c_t.to(p.dtype), self._h_t.to(p.dtype))  # (n, N)

    def _forward(self, params: Mapping[str, torch.Tensor], x: torch.Tensor,
                 phase: torch.Tensor, gen: torch.Generator | None) -> torch.Tensor:
        dt = params["w"].dtype
        x, G = x.to(dt), phase.to(dt)
        # Layout (M, n, features): batched matmuls over the M networks. This is
        # ~20 % faster than einsum at batch 128 (fewer permutes in backward).
        h = self._hidden(params, x, gen, drop_last=True)
        a = torch.matmul(h, params["Wm"].transpose(1, 2)) + params["bm"][:, None, :]  # (M,n,N)
        m = G * a  # eq. phase_modulation_layer
        return (m * params["w"][:, None, :]).sum(dim=-1).T  # C = w^T m, no output bias; (n, M)

    # -------------------------------------------------------------- inference
    def _build_fast(self) -> dict[str, Any]:
        nz = self._require_fitted()
        P = {k: v.detach().double().numpy().copy()
             for k, v in self._fitted(self._params).items()}
        # The input normalisation goes into the first affine map: the first hidden layer,
        # or, without one, the phase-modulated layer (W (x - mu)/s + b = (W/s) x + ...).
        layers = self._fast_hidden(P)
        Wm, bm = P["Wm"], P["bm"]
        if not layers:
            W = Wm / nz.x_std
            Wm, bm = W, bm - W @ nz.x_mean
        # Fold 1/u_scale and the output scale into w (G is linear in u, C = c_scale * y).
        w = P["w"] * (nz.c_scale / nz.u_scale)[:, None]
        return {"layers": layers, "Wm": np.ascontiguousarray(Wm), "bm": bm, "w": w,
                "c": self.centers, "h": self.widths}

    def _predict_one_fast(self, fast: dict[str, Any], x: np.ndarray, p: float,
                          u: float) -> np.ndarray:
        h = hidden_one(fast["layers"], x)
        if fast["layers"]:
            a = (fast["Wm"] @ h[:, :, None])[:, :, 0] + fast["bm"]
        else:
            a = fast["Wm"] @ x + fast["bm"]
        logits = -fast["h"] * (p - fast["c"]) ** 2
        e = np.exp(logits - logits.max())
        g = e * (u / e.sum())
        return (fast["w"] * a) @ g

    # ---------------------------------------------------------------- analysis
    def phase_feature_weights(self) -> np.ndarray:
        """The weight matrices ``W_{m h_L}`` of eq. phase_modulation_layer.

        For PMNN-100 with 25 phase nodes this is the 25 x 100 matrix the
        paper's figure "nmse_and_dominant_features" (right) ranks to show the
        top-10 dominant hidden features per phase kernel.

        Returns
        -------
        ndarray, shape (M, n_phase, hidden[-1])
            (M, n_phase, D) for ``hidden=()``. Weights act on the normalised
            hidden features (or normalised ``dS`` for ``hidden=()``).
        """
        if self._params is None:
            raise RuntimeError("PMNN: call fit() or load() first")
        return self._params["Wm"].detach().double().numpy().copy()

    def phase_kernels(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """G(p, u) of eq. CouplingTermPhaseModulator with this model's kernels, (n, N)."""
        pt = torch.as_tensor(np.asarray(p, dtype=np.float64))
        ut = torch.as_tensor(np.asarray(u, dtype=np.float64))
        return phase_kernels(pt, ut, self._c_t, self._h_t).numpy()
