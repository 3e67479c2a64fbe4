"""The one registry of the feedback-model families: family id -> class and architecture.

:data:`FAMILIES` lists the configurations the benchmark and the deployable policy
use (``pmnn_100``, ``ffnn``, ...), each a model class with fixed architecture
kwargs; :func:`make_model` builds one with a given
:class:`~feedback_models.training.TrainingConfig` and seed. The model files name
a *class* (``family`` attribute: ``pmnn``, ``ffnn``, ``pca_rbf``, ``ae_rbf``); each
class registers itself under that name when it is defined, and the loader
(:meth:`FeedbackModel.load <feedback_models.model.FeedbackModel.load>`) looks it up
there (:meth:`FeedbackModel.family_classes`). :func:`model_class` resolves a name
among the classes this table uses.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

from .ffnn import FFNN
from .model import FeedbackModel
from .pmnn import PMNN
from .rbf import PCARBF, AutoencoderRBF
from .training import TrainingConfig

__all__ = [
    "FAMILIES",
    "FAMILY_IDS",
    "Family",
    "get_family",
    "make_model",
    "model_class",
    "model_classes",
]


@dataclass(frozen=True)
class Family:
    """One model configuration of the benchmark.

    Attributes
    ----------
    id : str
        Family id, e.g. ``"pmnn_100"``.
    label : str
        Name in tables and figures, e.g. ``"PMNN-100"``.
    model_class : type of FeedbackModel
        The class to build.
    kwargs : mapping
        Architecture kwargs of ``model_class`` (not the training knobs or seed).
    trains : {"network", "encoder"} or None
        What a :class:`~feedback_models.training.TrainingConfig` trains: the
        coupling-term network (PMNN, FFNN), only the feature encoder (the
        autoencoder of AE+RBF, whose head is closed-form), or nothing (PCA+RBF).
    cost : int
        Rough relative cost of one fit, used to start the longest jobs first.
    """

    id: str
    label: str
    model_class: type[FeedbackModel]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    trains: Literal["network", "encoder"] | None = "network"
    cost: int = 1

    def make(self, *, training: TrainingConfig | None = None, seed: int = 0,
             num_threads: int | None = None) -> FeedbackModel:
        """An unfitted model of this family.

        Parameters
        ----------
        training : TrainingConfig, optional
            Training knobs; default the class's ``default_training``. Must be
            None for a family that trains nothing.
        seed : int
            Model seed (initialisation, mini-batches, dropout).
        num_threads : int, optional
            ``torch.set_num_threads`` during ``fit`` / ``predict``.

        Returns
        -------
        FeedbackModel
        """
        kwargs = dict(self.kwargs, seed=seed, num_threads=num_threads)
        if self.trains is not None:
            kwargs["training"] = training
        elif training is not None:
            raise ValueError(f"training={training!r} is not supported; allowed: None "
                             f"(family {self.id!r} has no trained network)")
        return self.model_class(**kwargs)


def _families(*fams: Family) -> Mapping[str, Family]:
    return MappingProxyType({f.id: f for f in fams})


FAMILIES: Mapping[str, Family] = _families(
    Family("pmnn_100", "PMNN-100", PMNN, {"hidden": (100,)}, cost=10),
    Family("pmnn_6", "PMNN-6", PMNN, {"hidden": (6,)}, cost=4),
    Family("pmnn_0", "PMNN (no hidden layer)", PMNN, {"hidden": ()}, cost=3),
    Family("ffnn", "FFNN 100-25", FFNN, {"hidden": (100, 25), "phase_inputs": False}, cost=6),
    Family("ffnn_phase", "FFNN 100-25 + (p, u)", FFNN,
           {"hidden": (100, 25), "phase_inputs": True}, cost=6),
    Family("pca_rbf", "PCA+RBF", PCARBF, {"variance": 0.99}, trains=None, cost=1),
    Family("ae_rbf", "AE+RBF", AutoencoderRBF, {}, trains="encoder", cost=5),
)
"""Every family, in table order."""

FAMILY_IDS: tuple[str, ...] = tuple(FAMILIES)


def get_family(family: str) -> Family:
    """The :class:`Family` of id ``family``; ValueError naming the allowed ids."""
    try:
        return FAMILIES[family]
    except (KeyError, TypeError):
        raise ValueError(f"family={family!r} is not supported; allowed: {FAMILY_IDS}") from None


def make_model(family: str, *, training: TrainingConfig | None = None, seed: int = 0,
               num_threads: int | None = None) -> FeedbackModel:
    """An unfitted model of family ``family`` (:meth:`Family.make`)."""
    return get_family(family).make(training=training, seed=seed, num_threads=num_threads)


def model_classes() -> dict[str, type[FeedbackModel]]:
    """The classes of :data:`FAMILIES`, by the ``family`` name their files record."""
    return {f.model_class.family: f.model_class for f in FAMILIES.values()}


def model_class(name: str) -> type[FeedbackModel]:
    """The class whose files record ``family == name`` (``"pmnn"``, ``"pca_rbf"``, ...).

    Raises
    ------
    KeyError
        If no family uses a class of that name.
    """
    return model_classes()[name]
