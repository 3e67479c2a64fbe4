"""Plans: desired TCP poses at the control rate, as the skill produces and an episode runs them.

A plan yields the desired TCP pose at each 300 Hz step. Anything with ``n_steps``,
``boundaries`` (first step of primitives 2 and 3, for the force/torque schedule) and
``__call__(step_index) -> (7,)`` works (:class:`PlanLike`); :class:`Plan` wraps a
``(T, 7)`` array. :meth:`SkillMemory.plan <asm_envs.skills.SkillMemory.plan>` and the
scripted teacher (:func:`asm_envs.demos.nominal_trajectory`) both return a :class:`Plan`;
:func:`asm_envs.demos.run_episode` executes any :class:`PlanLike`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from asm_envs._checks import check_shape, require

__all__ = ["N_PRIMITIVES", "Plan", "PlanLike"]

#: Movement primitives of the scraping skill: down to contact, rotate to flat contact,
#: scrape. A plan's two boundaries split it into these three; a skill file stores three.
N_PRIMITIVES = 3


class PlanLike(Protocol):
    """What :func:`asm_envs.demos.run_episode` needs from a plan."""

    @property
    def n_steps(self) -> int: ...

    @property
    def boundaries(self) -> tuple[int, int]: ...

    def __call__(self, step_index: int) -> np.ndarray: ...


@dataclass(frozen=True)
class Plan:
    """A desired-pose trajectory at the control rate.

    Attributes
    ----------
    poses : ndarray, shape (T, 7)
        Desired TCP pose per control step ``[x, y, z, qw, qx, qy, qz]``.
    boundaries : (int, int)
        First step of primitive 2 and of primitive 3 (force control runs from ``b1``).
    """

    poses: np.ndarray
    boundaries: tuple[int, int]

    def __post_init__(self) -> None:
        p = np.asarray(self.poses, dtype=np.float64)
        check_shape("poses", p, (None, 7), allowed="(T >= 2, 7)")
        require("poses.shape", p.shape, p.shape[0] >= 2, "(T >= 2, 7)")
        b1, b2 = self.boundaries
        require("boundaries", self.boundaries, 0 <= b1 <= b2 <= p.shape[0],
                f"0 <= b1 <= b2 <= {p.shape[0]}")
        object.__setattr__(self, "poses", p)

    @property
    def n_steps(self) -> int:
        """Number of control steps."""
        return self.poses.shape[0]

    def __call__(self, step_index: int) -> np.ndarray:
        return self.poses[step_index]
