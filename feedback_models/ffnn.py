"""Feed-forward network baseline (FFNN), Section "Performance Comparison between FFNN and PMNN".

The paper compares PMNN-100 with "two hidden layers with 100 and 25 nodes
each, which is equivalent to PMNN with one regular hidden layer of 100 nodes
but de-activating the phase modulation". As a normal FFNN it has an output
bias and all-tanh hidden layers, so nothing forces ``C = 0`` at ``u = 0``.
``phase_inputs=True`` is the alternative the paper discusses: append ``p``
and ``u`` to the inputs (phase-aware, still without a convergence guarantee).

As with PMNN there is one network per output dimension, batched over M (no loop).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from asm_envs._checks import check_layers

from .torch_model import TorchFeedbackModel, hidden_one
from .training import TrainingConfig

__all__ = ["FFNN"]


class FFNN(TorchFeedbackModel):
    """Fully connected tanh network per output dimension.

    Parameters
    ----------
    hidden : tuple of int
        Hidden widths; the paper's comparison network is ``(100, 25)``.
    phase_inputs : bool
        If True the inputs are ``[dS, p, u]`` instead of ``dS``.
    training : TrainingConfig, optional
        RMSProp training knobs (default ``TrainingConfig()``, as for PMNN).
        Dropout acts on every hidden layer except the last, mirroring PMNN,
        whose dropout is on the regular layers but not on the 25-node phase
        layer that FFNN's last hidden layer stands in for; so the two differ
        only in the phase modulation.
    seed, num_threads
        See :class:`~feedback_models.model.FeedbackModel`.

    Notes
    -----
    Output normalisation is ``C = mean(C) + std(C) * y`` (with offset), as
    usual for an unconstrained regressor. Parameter tensors (leading axis M):
    ``W{l}`` (M, H_l, H_{l-1}), ``b{l}`` (M, H_l), ``w`` (M, H_L), ``b`` (M,).
    """

    family = "ffnn"
    center_output = True

    def __init__(
        self,
        hidden: tuple[int, ...] = (100, 25),
        phase_inputs: bool = False,
        *,
        training: TrainingConfig | None = None,
        seed: int = 0,
        num_threads: int | None = None,
    ) -> None:
        self.hidden = check_layers("hidden", hidden, allow_empty=False)
        if not isinstance(phase_inputs, bool | np.bool_):
            raise ValueError(f"phase_inputs: expected a bool, got {phase_inputs!r}")
        self.phase_inputs = bool(phase_inputs)
        super().__init__(
            dict(hidden=self.hidden, phase_inputs=self.phase_inputs),
            training=training, seed=seed, num_threads=num_threads,
        )

    def _inputs(self, dS: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        if not self.phase_inputs:
            return dS
        return np.concatenate([dS, p[:, None], u[:, None]], axis=1)

    def _net_inputs(self) -> int:
        return self._dims()[0] + (2 if self.phase_inputs else 0)

    def _init_params(self, n_in: int, n_out: int,
                     gen: torch.Generator) -> dict[str, torch.Tensor]:
        M = n_out
        params: dict[str, torch.Tensor] = {}
        prev = self._init_hidden(params, n_in, M, gen)
        params["w"] = self._uniform((M, prev), prev, gen)
        params["b"] = self._uniform((M,), prev, gen)
        return params

    def _forward(self, params: Mapping[str, torch.Tensor], x: torch.Tensor,
                 phase: torch.Tensor, gen: torch.Generator | None) -> torch.Tensor:
        # ``phase`` is empty: p and u enter, if at all, as input columns of x.
        dt = params["w"].dtype
        # No dropout on the last hidden layer, which stands in for PMNN's phase layer.
        h = self._hidden(params, x.to(dt), gen, drop_last=False)
        return ((h * params["w"][:, None, :]).sum(dim=-1) + params["b"][:, None]).T  # (n, M)

    def _build_fast(self) -> dict[str, Any]:
        nz = self._require_fitted()
        P = {k: v.detach().double().numpy().copy()
             for k, v in self._fitted(self._params).items()}
        return {
            "layers": self._fast_hidden(P),  # the input normalisation folded into layer 0
            "w": P["w"] * nz.c_scale[:, None],  # fold the output de-normalisation
            "b": P["b"] * nz.c_scale + nz.c_offset,
        }

    def _predict_one_fast(self, fast: dict[str, Any], x: np.ndarray, p: float,
                          u: float) -> np.ndarray:
        h = hidden_one(fast["layers"], np.concatenate([x, (p, u)]) if self.phase_inputs else x)
        return np.einsum("mk,mk->m", fast["w"], h) + fast["b"]
