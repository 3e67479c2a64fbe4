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

The torch-trained networks (PMNN, FFNN and the autoencoder) share one
:class:`TrainingConfig`. :mod:`feedback_models.registry` is the one registry of the
configured families (``pmnn_100``, ``ffnn``, ...; :func:`make_model`,
:func:`register_family`): each row holds what differs per family, and
:mod:`feedback_models.bench` runs the paper's leave-one-demo-out benchmark over them.

Model files: :mod:`feedback_models.io` is the file format (plain dicts of tensors);
:meth:`FeedbackModel.save` and the classmethod :meth:`FeedbackModel.load` (or
:func:`save_model` / :func:`load_model`) convert a model to and from it, finding the
class by the ``family`` id each family class registers when it is defined.

:class:`CouplingPolicy` turns fitted models (one per coupled primitive) into a policy of
``asm_envs/TiltBoardScraping-v2``.

This package imports torch; ``asm_envs`` does not. Without torch, importing it raises an
ImportError that names the extra to install.
"""

from __future__ import annotations

try:
    import torch  # noqa: F401  (every family below needs it)
except ModuleNotFoundError as exc:  # the package's users act on the extra, not the module
    raise ImportError('feedback_models needs torch, which is not installed: '
                      'pip install "asm-envs[models]"') from exc

from .data import EvalRecord, Normalizer, SupervisedSet, TrainingHistory
from .ffnn import FFNN
from .io import FORMAT_VERSION
from .metrics import mean_nmse, nmse
from .model import FeedbackModel, Monitor, load_model, save_model
from .phase import PhaseKernelLayer, default_kernels, phase_kernels, phase_kernels_np
from .pmnn import PMNN
from .policy import CouplingPolicy
from .rbf import PCARBF, AutoencoderRBF, fit_pca
from .registry import FAMILIES, Family, family_ids, make_model, register_family
from .torch_model import TorchFeedbackModel
from .training import TrainingConfig

__all__ = [
    "FAMILIES",
    "FFNN",
    "FORMAT_VERSION",
    "PCARBF",
    "PMNN",
    "AutoencoderRBF",
    "CouplingPolicy",
    "EvalRecord",
    "Family",
    "FeedbackModel",
    "Monitor",
    "Normalizer",
    "PhaseKernelLayer",
    "SupervisedSet",
    "TorchFeedbackModel",
    "TrainingConfig",
    "TrainingHistory",
    "default_kernels",
    "family_ids",
    "fit_pca",
    "load_model",
    "make_model",
    "mean_nmse",
    "nmse",
    "phase_kernels",
    "phase_kernels_np",
    "register_family",
    "save_model",
]
