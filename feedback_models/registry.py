"""The one registry of the feedback-model families: family id -> everything that differs.

A *family* is a configured model: a class with fixed architecture kwargs (``pmnn_100`` is
:class:`~feedback_models.pmnn.PMNN` with ``hidden=(100,)``). Its :class:`Family` row holds
whatever the benchmark (:mod:`feedback_models.bench`), the tuning (:mod:`feedback_models.tune`),
``asm-envs sim-to-real`` and the deployable policy need to know about it -- the class,
what a training budget trains (:attr:`Family.trains`), how the benchmark picks among the
candidates of a fit (:attr:`Family.selector`), its hyperparameter search space
(:attr:`Family.search_space`) -- so they dispatch through the row and never on the
family's type or id.

Adding a family is one module (the class; it registers itself under its ``family`` file
id when it is defined, :meth:`FeedbackModel.__init_subclass__
<feedback_models.model.FeedbackModel.__init_subclass__>`, which is how model files load)
and one row: a line in :data:`_BUILTIN` here, or ``register_family(Family(...))`` from
the code that defines it (``docs/architecture.md``, "How to add...").
:data:`FAMILIES` is the live view of every registered row.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

from asm_envs._checks import fail

from .ffnn import FFNN
from .model import FeedbackModel
from .pmnn import PMNN
from .rbf import PCARBF, AutoencoderRBF
from .search_space import (
    DROPOUT,
    FFNN_WIDTH,
    LR,
    N_PHASE,
    PCA_VARIANCE,
    PMNN_WIDTH,
    WEIGHT_DECAY,
    Knob,
)
from .selection import Selector, select_over_ridge, select_over_steps
from .training import TrainingConfig

__all__ = [
    "FAMILIES",
    "Family",
    "family_ids",
    "get_family",
    "make_model",
    "register_family",
]


@dataclass(frozen=True)
class Family:
    """One model configuration: its class, its kwargs and what differs per family.

    Attributes
    ----------
    id : str
        Family id, e.g. ``"pmnn_100"``.
    label : str
        Name in tables and figures, e.g. ``"PMNN-100"``.
    model_class : type of FeedbackModel
        The class to build (registered under its ``family`` file id).
    kwargs : mapping
        Architecture kwargs of ``model_class`` (not the training knobs or seed).
    trains : {"network", "encoder"} or None
        What a :class:`~feedback_models.training.TrainingConfig` trains, hence which
        knobs of a benchmark budget apply (:meth:`Budget.training_for
        <feedback_models.bench.protocol.Budget.training_for>`): the coupling-term network
        (PMNN, FFNN: steps and learning rate), only the feature encoder (the autoencoder
        of AE+RBF, whose head is closed-form: its own steps, its own learning rate), or
        nothing (PCA+RBF; the class is built without ``training``).
    cost : int
        Rough relative cost of one fit, used to start the longest jobs first.
    selector : Selector
        How a benchmark job fits it and picks among the fit's candidates under both
        protocols (:mod:`feedback_models.selection`; default: over the evaluations a
        monitor sees, which suits any family).
    search_space : tuple of Knob
        The knobs ``asm-envs tune`` searches (:mod:`feedback_models.search_space`);
        empty: the family is not tuned.
    """

    id: str
    label: str
    model_class: type[FeedbackModel]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    trains: Literal["network", "encoder"] | None = "network"
    cost: int = 1
    selector: Selector = select_over_steps
    search_space: tuple[Knob, ...] = ()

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
        kwargs: dict[str, Any] = {**self.kwargs, "seed": seed, "num_threads": num_threads}
        if self.trains is not None:
            kwargs["training"] = training
        elif training is not None:
            raise ValueError(f"training={training!r} is not supported; allowed: None "
                             f"(family {self.id!r} has no trained network)")
        return self.model_class(**kwargs)


_FAMILIES: dict[str, Family] = {}
FAMILIES: Mapping[str, Family] = MappingProxyType(_FAMILIES)
"""Every registered family, in registration (table) order; a read-only live view."""


def register_family(family: Family) -> Family:
    """Register ``family`` under its id: the one line that adds a family.

    Parameters
    ----------
    family : Family
        Its ``model_class`` must be a registered family class, so that the models it
        saves load again (:meth:`FeedbackModel.load`).

    Returns
    -------
    Family
        ``family``, registered.

    Raises
    ------
    ConfigError
        If the id is taken by another row, or the class is not registered.
    """
    cls = family.model_class
    known = FeedbackModel.family_classes().get(getattr(cls, "family", ""))
    if known is not cls:
        raise fail(f"Family({family.id!r}).model_class", getattr(cls, "__name__", cls),
                   "a FeedbackModel subclass that sets its own `family` id",
                   problem="is not a registered family class")
    if _FAMILIES.get(family.id, family) != family:
        raise fail("Family.id", family.id, "an id no other row uses",
                   problem="is already registered")
    _FAMILIES[family.id] = family
    return family


def family_ids() -> tuple[str, ...]:
    """The ids of every registered family, in table order."""
    return tuple(_FAMILIES)


def get_family(family: str) -> Family:
    """The :class:`Family` of id ``family``; ValueError naming the allowed ids."""
    try:
        return _FAMILIES[family]
    except (KeyError, TypeError):
        raise ValueError(f"family={family!r} is not supported; allowed: "
                         f"{family_ids()}") from None


def make_model(family: str, *, training: TrainingConfig | None = None, seed: int = 0,
               num_threads: int | None = None) -> FeedbackModel:
    """An unfitted model of family ``family`` (:meth:`Family.make`)."""
    return get_family(family).make(training=training, seed=seed, num_threads=num_threads)


# The built-in families, in table order. Search spaces: a gradient-trained network
# searches its learning rate and weight decay, its dropout if it has a hidden layer to
# drop, and its width unless the width is what defines it (pmnn_6). PCA+RBF trains
# nothing by gradient, so it searches the PCA variance and the phase kernels (its ridge
# is already chosen by validation NMSE inside every fit). AE+RBF is not tuned (its
# autoencoder has its own training).
_TORCH = (LR, WEIGHT_DECAY)
_BUILTIN = (
    Family("pmnn_100", "PMNN-100", PMNN, {"hidden": (100,)}, cost=10,
           search_space=(*_TORCH, DROPOUT, PMNN_WIDTH)),
    Family("pmnn_6", "PMNN-6", PMNN, {"hidden": (6,)}, cost=4,
           search_space=(*_TORCH, DROPOUT)),
    Family("pmnn_0", "PMNN (no hidden layer)", PMNN, {"hidden": ()}, cost=3,
           search_space=_TORCH),
    Family("ffnn", "FFNN 100-25", FFNN, {"hidden": (100, 25), "phase_inputs": False}, cost=6,
           search_space=(*_TORCH, DROPOUT, FFNN_WIDTH)),
    Family("ffnn_phase", "FFNN 100-25 + (p, u)", FFNN,
           {"hidden": (100, 25), "phase_inputs": True}, cost=6,
           search_space=(*_TORCH, DROPOUT, FFNN_WIDTH)),
    Family("pca_rbf", "PCA+RBF", PCARBF, {"variance": 0.99}, trains=None, cost=1,
           selector=select_over_ridge, search_space=(PCA_VARIANCE, N_PHASE)),
    Family("ae_rbf", "AE+RBF", AutoencoderRBF, {}, trains="encoder", cost=5,
           selector=select_over_ridge),
)
for _family in _BUILTIN:
    register_family(_family)
