"""The ``Demo`` record: one demonstration as recorded by :func:`collect_demos`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DEMO_FORMAT_VERSION = 1

#: Column names of :attr:`Demo.metrics`.
METRIC_NAMES = (
    "paint_removed",  # fraction of the painted path removed so far
    "flat_contact_fraction",  # fraction of the 11 mm edge in loaded contact
    "misalignment_deg",  # roll of the blade edge relative to the board surface [deg]
    "normal_force",  # total normal force on the edge [N]
    "contact_force_z",  # F/T-measured upward force [N]
    "tool_slip_mm",  # largest slip of the tool in the grasp so far [mm] (the env's info key)
)


@dataclass
class Demo:
    """One demonstration.

    Attributes
    ----------
    roll_deg : float
        Board roll of the setting [deg].
    trial : int
        Index of the demo within its setting.
    t_pose : ndarray, shape (n,)
        Times of the pose samples [s] (300 Hz, starting at 0).
    pose : ndarray, shape (n, 7)
        Actual TCP pose ``[x, y, z, qw, qx, qy, qz]`` (world frame, w-first quaternion).
    t_tactile : ndarray, shape (m,)
        Times of the tactile samples [s] (100 Hz, on the same clock as ``t_pose``).
    tactile : ndarray of int32, shape (m, 38)
        Electrode counts, finger 0's 19 first.
    segments : ndarray of int, shape (4,)
        Primitive boundaries in pose samples, ``[0, b1, b2, n]``: primitive ``i`` spans
        ``segments[i]:segments[i+1]``. Found by ZVC on the recorded z and y velocities.
    mode : str
        ``"nominal"`` or ``"corrected"``.
    seed : int
        Seed of this demo's simulator episode and demonstrator noise.
    desired_pose : ndarray, shape (n, 7)
        The pose commanded to the impedance controller (before the force/torque loops).
    wrench : ndarray, shape (n, 6)
        F/T-measured external wrench at the TCP, hand frame ``[f, tau]`` [N, N m].
    external_roll_torque : ndarray, shape (n,)
        The demonstrator's push about world y [N m] (0 in nominal demos).
    metrics : ndarray, shape (n, len(METRIC_NAMES))
        Contact/paint metrics per pose sample (see :data:`METRIC_NAMES`).
    grasp_slip : float
        Largest displacement of the tool in the hand during the demo [m].
    sim_unstable : bool
        True if the physics diverged (the demo should then be discarded).
    tool_lost : bool
        True if the tool slipped more than the collection's threshold in the grasp
        (``tool_lost_mm`` of :func:`~asm_envs.demos.collect.run_episode`, 20 mm by
        default; the same check as the env's ``info["tool_lost"]``); the demo should
        then be discarded.
    plan_boundaries : tuple of int
        First step of primitives 2 and 3 in the executed plan (force-control schedule).
    """

    roll_deg: float
    trial: int
    t_pose: np.ndarray
    pose: np.ndarray
    t_tactile: np.ndarray
    tactile: np.ndarray
    segments: np.ndarray
    mode: str = "nominal"
    seed: int = 0
    desired_pose: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    wrench: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    external_roll_torque: np.ndarray = field(default_factory=lambda: np.zeros(0))
    metrics: np.ndarray = field(default_factory=lambda: np.zeros((0, len(METRIC_NAMES))))
    grasp_slip: float = 0.0
    sim_unstable: bool = False
    tool_lost: bool = False
    plan_boundaries: tuple[int, int] = (0, 0)
    version: int = DEMO_FORMAT_VERSION

    def metric(self, name: str) -> np.ndarray:
        """Column ``name`` of :attr:`metrics`."""
        try:
            return self.metrics[:, METRIC_NAMES.index(name)]
        except ValueError:
            raise ValueError(f"name={name!r} is not a metric; allowed: {METRIC_NAMES}") from None

    def primitive_slice(self, i: int) -> slice:
        """Pose-sample slice of primitive ``i`` (0, 1 or 2)."""
        if i not in (0, 1, 2):
            raise ValueError(f"i={i!r} is out of range; allowed: 0, 1, 2")
        return slice(int(self.segments[i]), int(self.segments[i + 1]))

    def tactile_slice(self, i: int) -> slice:
        """Tactile-sample slice covering primitive ``i`` (by time)."""
        s = self.primitive_slice(i)
        t0 = self.t_pose[s.start]
        t1 = self.t_pose[s.stop - 1] if s.stop < len(self.t_pose) else np.inf
        lo = int(np.searchsorted(self.t_tactile, t0 - 1e-9))
        hi = int(np.searchsorted(self.t_tactile, t1 + 1e-9))
        return slice(lo, hi)


__all__ = ["DEMO_FORMAT_VERSION", "METRIC_NAMES", "Demo"]
