"""Gradient training shared by every torch-trained network: :class:`TrainingConfig` and the loop.

RMSProp, tanh and dropout 0.5 as in the paper's Section "Experiments". The same
:class:`TrainingConfig` (one frozen dataclass, validated once) configures PMNN,
FFNN and the autoencoder of AE+RBF, and the same loop, :func:`train_rmsprop`,
trains them: mini-batches from an epoch-wise reshuffle, an evaluation every
``eval_every`` steps (and at step 0 and at the last step), and early stopping
after ``patience`` evaluations without a better validation score.

Randomness (initialisation, mini-batch order, dropout masks) comes from one
``torch.Generator`` that the caller seeds; no global RNG is seeded or consumed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from typing import Any

import torch

from asm_envs._checks import check_finite, check_int, fail

__all__ = [
    "TRAINING_FIELDS",
    "TrainingConfig",
    "dropout",
    "resolve_training",
    "train_rmsprop",
    "uniform_init",
]


@dataclass(frozen=True)
class TrainingConfig:
    """The RMSProp training knobs of a torch-trained network.

    Parameters
    ----------
    dropout : float
        Dropout rate on the hidden layers during training, in [0, 1) (paper:
        0.5; which layers is up to the family).
    lr : float
        RMSProp learning rate, > 0.
    batch_size : int
        Mini-batch size (capped at the training-set size).
    max_steps : int
        Maximum optimiser steps (0: evaluate the initial weights only).
    eval_every : int
        Steps between evaluations (early-stopping checks and ``monitor`` calls).
    patience : int
        Stop after this many consecutive evaluations without a new best
        validation score.
    min_delta : float
        A new best must beat the old one by more than this (absolute).
    rms_alpha, rms_eps : float
        RMSProp smoothing constant and epsilon. ``rms_alpha=0.9`` is the decay
        of TensorFlow's RMSProp, which the paper used.
    weight_decay : float
        L2 penalty coefficient of RMSProp (``torch.optim.RMSprop``'s ``weight_decay``),
        >= 0. The paper uses none (0, the default); a knob for model selection.

    Raises
    ------
    ValueError
        Naming the knob, its value and the allowed range.
    """

    dropout: float = 0.5
    lr: float = 1e-3
    batch_size: int = 128
    max_steps: int = 5000
    eval_every: int = 100
    patience: int = 10
    min_delta: float = 0.0
    rms_alpha: float = 0.9
    rms_eps: float = 1e-8
    weight_decay: float = 0.0

    def __post_init__(self) -> None:
        checked = {
            "dropout": check_finite("dropout", self.dropout, low=0.0, high=1.0, high_open=True),
            "lr": check_finite("lr", self.lr, low=0.0, low_open=True),
            "batch_size": check_int("batch_size", self.batch_size, 1),
            "max_steps": check_int("max_steps", self.max_steps, 0),
            "eval_every": check_int("eval_every", self.eval_every, 1),
            "patience": check_int("patience", self.patience, 1),
            "min_delta": check_finite("min_delta", self.min_delta, low=0.0),
            "rms_alpha": check_finite("rms_alpha", self.rms_alpha, low=0.0, high=1.0,
                                      high_open=True),
            "rms_eps": check_finite("rms_eps", self.rms_eps, low=0.0, low_open=True),
            "weight_decay": check_finite("weight_decay", self.weight_decay, low=0.0),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)  # plain int / float, not NumPy scalars

    def as_dict(self) -> dict[str, Any]:
        """The knobs as a plain dict (the flat layout of a model's ``config``)."""
        return asdict(self)


TRAINING_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(TrainingConfig))
"""Names of the :class:`TrainingConfig` knobs."""


def resolve_training(training: TrainingConfig | None,
                     default: TrainingConfig | None) -> TrainingConfig:
    """``training``, or ``default`` if it is None; a constructor's ``training=`` check.

    Parameters
    ----------
    training : TrainingConfig or None
        What the caller passed.
    default : TrainingConfig or None
        The family's ``default_training``.

    Returns
    -------
    TrainingConfig

    Raises
    ------
    ValueError
        If ``training`` is neither None nor a :class:`TrainingConfig`.
    """
    if training is None:
        if default is None:
            raise fail("training", None, "a TrainingConfig (this family has no default)")
        return default
    if not isinstance(training, TrainingConfig):
        raise fail("training", training, "a TrainingConfig")
    return training


def uniform_init(shape: tuple[int, ...], fan_in: int, gen: torch.Generator) -> torch.Tensor:
    """float32 ``U(-1/sqrt(fan_in), 1/sqrt(fan_in))`` (``torch.nn.Linear``'s scale) from ``gen``.

    Parameters
    ----------
    shape : tuple of int
    fan_in : int
        Inputs of the layer (values below 1 count as 1).
    gen : torch.Generator

    Returns
    -------
    torch.Tensor
    """
    bound = 1.0 / math.sqrt(max(fan_in, 1))
    return (torch.rand(shape, generator=gen, dtype=torch.float32) * 2.0 - 1.0) * bound


def dropout(h: torch.Tensor, rate: float, gen: torch.Generator | None) -> torch.Tensor:
    """Inverted dropout of ``h`` with masks drawn from ``gen`` (not the global RNG).

    Parameters
    ----------
    h : torch.Tensor
    rate : float
        Dropout rate in [0, 1).
    gen : torch.Generator or None
        None at inference: ``h`` is returned unchanged (so is it for ``rate == 0``).

    Returns
    -------
    torch.Tensor
    """
    if gen is None or rate == 0.0:
        return h
    keep = 1.0 - rate
    mask = torch.rand(h.shape, generator=gen, dtype=h.dtype) < keep
    return h * mask.to(h.dtype) / keep


def train_rmsprop(params: dict[str, torch.Tensor], config: TrainingConfig, *, n: int,
                  gen: torch.Generator, batch_loss: Callable[[torch.Tensor], torch.Tensor],
                  evaluate: Callable[[int], tuple[bool, bool]]) -> str:
    """Train ``params`` with RMSProp on mini-batches, with early stopping.

    ``evaluate(step)`` runs at step 0, every ``config.eval_every`` steps and at
    the last step; it scores the current weights, keeps a copy of the best ones
    itself, and returns ``(improved, stop)``: whether the validation score is a
    new best, and whether to stop now (a ``monitor``'s request). Training stops
    after ``config.patience`` consecutive evaluations without improvement.

    Parameters
    ----------
    params : dict of str to torch.Tensor
        Leaf tensors with ``requires_grad``, optimised in place.
    config : TrainingConfig
    n : int
        Training-set size; mini-batches are rows of an epoch-wise permutation.
    gen : torch.Generator
        Source of the permutations (and, through ``batch_loss``, of dropout).
    batch_loss : callable
        ``batch_loss(rows) -> loss``: the scalar loss of the mini-batch of row
        indices ``rows`` (a long tensor).
    evaluate : callable
        See above.

    Returns
    -------
    str
        The stop reason: ``"max_steps"``, ``"patience"`` or ``"monitor"``.
    """
    opt = torch.optim.RMSprop(list(params.values()), lr=config.lr, alpha=config.rms_alpha,
                              eps=config.rms_eps, weight_decay=config.weight_decay)
    bs = min(config.batch_size, n)
    perm = torch.empty(0, dtype=torch.long)
    pos = n  # forces a fresh permutation at the first step
    improved, stop = evaluate(0)
    if stop:
        return "monitor"
    stale = 0 if improved else 1
    for step in range(1, config.max_steps + 1):
        if pos + bs > n:
            # Epoch-wise reshuffle; index tensors only, no loop over samples.
            perm = torch.randperm(n, generator=gen)
            pos = 0
        rows = perm[pos:pos + bs]
        pos += bs
        loss = batch_loss(rows)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % config.eval_every == 0 or step == config.max_steps:
            improved, stop = evaluate(step)
            if stop:
                return "monitor"
            stale = 0 if improved else stale + 1
            if stale >= config.patience:
                return "patience"
    return "max_steps"
