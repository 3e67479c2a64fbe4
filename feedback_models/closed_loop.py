"""Closed-loop evaluation of feedback models: the torch side of :mod:`asm_envs.evaluation`.

The paper's step 4, in simulation: unroll the skill on boards of trained and unseen tilts
with the coupling term computed online by a learned model, and compare with the nominal
plan (zero coupling) and the privileged oracle. The evaluation itself (episodes, worker
processes, metrics, summaries) is :mod:`asm_envs.evaluation`, which knows nothing of
torch; this module only adapts a :class:`~feedback_models.policy.CouplingPolicy` bundle
to it as a picklable policy factory (``asm-envs closed-loop`` runs the whole evaluation:
:mod:`feedback_models.closed_loop_run`)::

    from asm_envs.evaluation import builtin, evaluate, summarize
    from feedback_models.closed_loop import bundle_factory

    records = evaluate({"nominal": builtin("nominal"),
                        "pmnn": bundle_factory("runs/pipeline/policy_pmnn_100"),
                        "oracle": builtin("oracle")}, tilts=[5.0, 10.0], seeds=range(5),
                       workers=2)
"""

from __future__ import annotations

import multiprocessing
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .policy import _INDEX, CouplingPolicy


@dataclass(frozen=True)
class BundleFactory:
    """Picklable ``factory(env) -> CouplingPolicy`` for a bundle written by ``save``.

    Attributes
    ----------
    path : str
        The bundle directory (:meth:`CouplingPolicy.save`).

    Notes
    -----
    In a worker process (not in the caller's) it sets torch to one intra-op thread, so
    that parallel workers do not oversubscribe the cores; the policy itself runs NumPy per
    step (``predict_one``).
    """

    path: str

    def __call__(self, env: Any) -> CouplingPolicy:
        """Load the bundle's models for ``env``."""
        if multiprocessing.parent_process() is not None:
            import torch

            torch.set_num_threads(1)
        return CouplingPolicy.load(self.path, env)


def bundle_factory(path: str | os.PathLike) -> BundleFactory:
    """Factory of the :class:`CouplingPolicy` stored in the bundle directory ``path``.

    Parameters
    ----------
    path : str or path-like
        A directory written by :meth:`CouplingPolicy.save`.

    Returns
    -------
    BundleFactory
        For :func:`asm_envs.evaluation.evaluate` (picklable, so it runs in workers).

    Raises
    ------
    ValueError
        If ``path`` is not a coupling-policy bundle (checked here, before any episode).
    """
    p = Path(path)
    if not (p / _INDEX).is_file():
        raise ValueError(f"{p}: not a coupling-policy bundle (no {_INDEX})")
    return BundleFactory(str(p))


__all__ = ["BundleFactory", "bundle_factory"]
