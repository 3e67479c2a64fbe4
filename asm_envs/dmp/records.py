"""The records a rollout passes to a coupling callable and returns: states, phase, trajectories.

Plain data, shared by the single rollouts (:mod:`asm_envs.dmp.dmp`,
:mod:`asm_envs.dmp.quaternion_dmp`) and the batched ones (:mod:`asm_envs.dmp.batch`); in a
batched rollout every field has a leading batch axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

__all__ = ["DMPState", "DMPTrajectory", "Phase", "QuaternionState", "QuaternionTrajectory"]


class DMPState(NamedTuple):
    """State passed to a coupling callable: position y, velocity dy, goal g."""

    y: np.ndarray
    dy: np.ndarray
    g: np.ndarray


class QuaternionState(NamedTuple):
    """State passed to a coupling callable: Q (4,), omega (3,), Qg (4,)."""

    Q: np.ndarray
    omega: np.ndarray
    Qg: np.ndarray


class Phase(NamedTuple):
    """Phase passed to a coupling callable: step index k, phase p, velocity u."""

    k: int
    p: float | np.ndarray
    u: float | np.ndarray


@dataclass(frozen=True)
class DMPTrajectory:
    """Result of :meth:`DMP.rollout`; arrays have time on axis 0 (or 1 if batched).

    Attributes
    ----------
    t : (T,) time, s
    y, dy, ddy : (T, D) position, velocity, acceleration (units of y, per s, per s^2)
    g : (T, D) evolving goal
    p, u : (T,) phase and phase velocity
    f : (T, D) forcing term
    C : (T, D) coupling term that was applied
    """

    t: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    ddy: np.ndarray
    g: np.ndarray
    p: np.ndarray
    u: np.ndarray
    f: np.ndarray
    C: np.ndarray


@dataclass(frozen=True)
class QuaternionTrajectory:
    """Result of :meth:`QuaternionDMP.rollout`.

    Attributes
    ----------
    t : (T,) time, s
    Q : (T, 4) orientation (w, x, y, z), w >= 0 not enforced (continuous sequence)
    omega, domega : (T, 3) world-frame angular velocity (rad/s) and acceleration (rad/s^2)
    Qg : (T, 4) evolving goal
    p, u : (T,) phase and phase velocity
    f, C : (T, 3) forcing and applied coupling terms
    """

    t: np.ndarray
    Q: np.ndarray
    omega: np.ndarray
    domega: np.ndarray
    Qg: np.ndarray
    p: np.ndarray
    u: np.ndarray
    f: np.ndarray
    C: np.ndarray
