"""The knobs a feedback-model family offers a hyperparameter search, declared without Ray.

A family's search space is a tuple of :class:`Knob` s, a field of its registry row
(:attr:`feedback_models.registry.Family.search_space`; empty: the family is not tuned).
``asm-envs tune`` (:mod:`feedback_models.tune`) turns the knobs into a Ray Tune space
(:meth:`Knob.domain`) and a trial's sampled values into the ``{"model": ..., "training":
...}`` overrides that ``asm-envs benchmark --config`` reads (:func:`to_overrides`).
Declaring them here, as plain data, keeps Ray out of ``import feedback_models`` and puts
each family's space in its row, next to the architecture it varies.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from asm_envs._checks import fail

__all__ = [
    "DROPOUT",
    "FFNN_WIDTH",
    "LR",
    "N_PHASE",
    "PCA_VARIANCE",
    "PMNN_WIDTH",
    "WEIGHT_DECAY",
    "Knob",
    "one_hidden_layer",
    "to_overrides",
    "two_hidden_layers",
]

Sampler = Literal["loguniform", "uniform", "randint", "choice"]


@dataclass(frozen=True)
class Knob:
    """One searched knob: its name, its Ray Tune sampler and what a sample sets.

    Attributes
    ----------
    name : str
        The knob: a constructor parameter of the family's class (``section="model"``) or
        a :class:`~feedback_models.training.TrainingConfig` field (``"training"``).
    sampler : {"loguniform", "uniform", "randint", "choice"}
        The ``ray.tune`` function that samples it.
    args : tuple
        Its arguments: ``(low, high)``, or ``(categories,)`` for ``choice`` (a tuple here,
        passed to Ray as a list).
    section : {"model", "training"}
        Where the sampled value goes in the overrides.
    decode : callable
        Sampled value -> knob value (default ``float``; e.g. a width -> a ``hidden``
        tuple).
    """

    name: str
    sampler: Sampler
    args: tuple[Any, ...]
    section: Literal["model", "training"]
    decode: Callable[[Any], Any] = float

    def domain(self, tune: Any) -> Any:
        """The Ray Tune domain of this knob; ``tune`` is the ``ray.tune`` module."""
        return getattr(tune, self.sampler)(*(list(a) if isinstance(a, tuple) else a
                                             for a in self.args))

    def describe(self) -> str:
        """One line for ``--help``: ``"lr: loguniform(0.001, 0.03)"``."""
        args = ", ".join(str(list(a)) if isinstance(a, tuple) else str(a) for a in self.args)
        via = getattr(self.decode, "__name__", "")
        return f"{self.name}: {self.sampler}({args})" + (
            f" -> {via}" if via not in ("float", "int") else "")


def one_hidden_layer(width: Any) -> tuple[int]:
    """A sampled width as one hidden layer, ``(H,)`` (PMNN)."""
    return (int(width),)


def two_hidden_layers(width: Any) -> tuple[int, int]:
    """A sampled width as the FFNN's two layers, ``(H, H // 4)`` (at least 1 unit)."""
    h = int(width)
    return (h, max(1, h // 4))


LR = Knob("lr", "loguniform", (1e-3, 3e-2), "training")
"""RMSProp learning rate of a gradient-trained network."""
WEIGHT_DECAY = Knob("weight_decay", "loguniform", (1e-6, 1e-2), "training")
"""RMSProp's L2 penalty (the paper's default is 0, no decay)."""
DROPOUT = Knob("dropout", "uniform", (0.0, 0.6), "training")
"""Dropout of the hidden layers (nothing to drop without one)."""
PMNN_WIDTH = Knob("hidden", "choice", ((25, 50, 100, 200),), "model", one_hidden_layer)
"""PMNN's one hidden layer."""
FFNN_WIDTH = Knob("hidden", "choice", ((50, 100, 200),), "model", two_hidden_layers)
"""FFNN's two hidden layers, H and H / 4."""
PCA_VARIANCE = Knob("variance", "uniform", (0.80, 0.999), "model")
"""The share of the variance PCA keeps."""
N_PHASE = Knob("n_phase", "randint", (10, 41), "model", int)
"""The number of phase kernels (10 .. 40)."""


def to_overrides(space: Sequence[Knob], config: Mapping[str, Any]
                 ) -> dict[str, dict[str, Any]]:
    """A trial's sampled values as ``{"model": {...}, "training": {...}}`` overrides.

    Parameters
    ----------
    space : sequence of Knob
        The family's search space.
    config : mapping
        Knob name -> sampled value (a Ray Tune trial's config), in any order.

    Returns
    -------
    dict
        The decoded values by section, in the order of ``config``.

    Raises
    ------
    ConfigError
        For a name that is not a knob of ``space``.
    """
    knobs = {k.name: k for k in space}
    out: dict[str, dict[str, Any]] = {"model": {}, "training": {}}
    for name, value in config.items():
        if name not in knobs:
            raise fail("knob", name, str(tuple(knobs)), problem="is not in the search space")
        knob = knobs[name]
        out[knob.section][name] = knob.decode(value)
    return out
