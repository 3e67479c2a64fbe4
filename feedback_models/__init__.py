"""Feedback-model families for learning ``C = h(dS)`` from demonstrations (torch).

Sutanto et al., ICRA 2018, "Learning Sensor Feedback Models from Demonstrations
via Phase-Modulated Neural Networks". Families, all with the same interface
(``fit(train, val) -> history``, ``predict(dS, p, u) -> C``,
``predict_one(dS, p, u)``, ``save(path)``, ``load(path)``):

* :class:`PMNN` -- phase-modulated neural network (eqs. phase_modulation_layer,
  CouplingTermPhaseModulator);
* :class:`FFNN` -- feed-forward baseline, optionally with ``p, u`` inputs;
* :class:`PCARBF` -- PCA features + phase-modulated linear layer (closed form);
* :class:`AutoencoderRBF` -- autoencoder features + the same layer.

:class:`CouplingPolicy` turns fitted models (one per coupled primitive) into a policy of
``asm_envs/TiltBoardScraping-v0``.

This package imports torch; ``asm_envs`` does not.
"""

from __future__ import annotations

from .base import (
    EvalRecord,
    FeedbackModel,
    Monitor,
    Normalizer,
    SupervisedSet,
    TrainingHistory,
)
from .ffnn import FFNN
from .io import FORMAT_VERSION, load_model, save_model
from .metrics import mean_nmse, nmse
from .phase import PhaseKernelLayer, default_kernels, phase_kernels, phase_kernels_np
from .pmnn import PMNN
from .policy import CouplingPolicy
from .rbf import PCARBF, AutoencoderRBF, fit_pca

__all__ = [
    "FFNN",
    "FORMAT_VERSION",
    "PCARBF",
    "PMNN",
    "AutoencoderRBF",
    "CouplingPolicy",
    "EvalRecord",
    "FeedbackModel",
    "Monitor",
    "Normalizer",
    "PhaseKernelLayer",
    "SupervisedSet",
    "TrainingHistory",
    "default_kernels",
    "fit_pca",
    "load_model",
    "mean_nmse",
    "nmse",
    "phase_kernels",
    "phase_kernels_np",
    "save_model",
]
