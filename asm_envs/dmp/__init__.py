"""DMP core: canonical system, phase basis, position/sensor and quaternion DMPs, SO(3) ops.

Implements the formulation of Sutanto et al., ICRA 2018 (see ``docs/architecture.md``,
section "Formulation"). Quaternions are w-first (w, x, y, z).
No torch import anywhere in here.

Public API
----------
quat_mul, quat_conj, quat_log, quat_exp, quat_normalize, quat_fix_sign_flips,
quat_angular_velocity, quat_angular_acceleration, quat_angle,
quat_from_rotvec, quat_to_rotvec
    SO(3) operations (:mod:`.so3`).
CanonicalSystem
    Phase p(t), u(t) and the shared kernels (:mod:`.canonical`).
DMP, QuaternionDMP
    Position / sensor-trace and orientation DMPs with fit, rollout,
    forcing_target and coupling_target (:mod:`.dmp`, :mod:`.quaternion_dmp`); what
    they share is in :mod:`.base`, their records in :mod:`.records`, the goal
    system's closed forms in :mod:`.goal`.
rollout_batch, batch_forcing
    Batched rollouts over a leading batch axis (:mod:`.batch`).
segment_zero_velocity
    ZVC segmentation (:mod:`.segmentation`).

Design choices (details in each module's docstring)
---------------------------------------------------
* Phase: exact closed form ``p = (1 + w t) exp(-w t)`` sampled at ``t_k = k dt``.
* Basis centres: ``c_i = p(t_i)``, ``t_i`` equally spaced over ``[0, tau]``
  (``p(tau) ~ 5e-5``, so this is also "up to p ~ 0"); widths
  ``h_i = 1 / (0.55 (c_{i+1} - c_i))^2``.
* Integrator: explicit Euler for (y, dy) and eq. QuatIntegration for
  (Q, omega), renormalised each step; targets use the matching forward
  differences, so extraction inverts a rollout exactly (up to rounding).
* Goal evolution: discrete closed forms (state independent); g_0 by the
  Nemec & Ude rule, ``g_0 = y_0`` for a start at rest.
* One step, one definition: :func:`._accel.pos_step` and :func:`._accel.quat_step`
  (each with a plain-Python twin) are the Euler steps every time-stepped path calls,
  the skill stepper included.
* Speed: position rollouts are an IIR filter (scipy.signal.lfilter); the
  quaternion loop runs in Python complex scalars. If numba is importable the
  time loops and the batched basis evaluation use compiled kernels
  (:mod:`._accel`, disable with ``ASM_ENVS_DMP_NUMBA=0``); numba is optional.

Inside the package the modules import only downwards: ``so3``, ``_validate``,
``_accel``, ``canonical``, ``records``, ``goal``, then ``batch`` (which works on any
:class:`.batch.BatchDMP`), ``base``, and the two DMP classes on top.
"""

from .batch import batch_forcing, rollout_batch
from .canonical import CanonicalSystem
from .dmp import DMP, DMPState, DMPTrajectory, Phase, euler_derivatives
from .quaternion_dmp import (
    QuaternionDMP,
    QuaternionState,
    QuaternionTrajectory,
    quat_euler_derivatives,
)
from .segmentation import segment_zero_velocity
from .so3 import (
    quat_angle,
    quat_angular_acceleration,
    quat_angular_velocity,
    quat_conj,
    quat_exp,
    quat_fix_sign_flips,
    quat_from_rotvec,
    quat_log,
    quat_mul,
    quat_normalize,
    quat_to_rotvec,
)

__all__ = [
    "CanonicalSystem",
    "DMP",
    "DMPState",
    "DMPTrajectory",
    "Phase",
    "QuaternionDMP",
    "QuaternionState",
    "QuaternionTrajectory",
    "batch_forcing",
    "euler_derivatives",
    "quat_angle",
    "quat_angular_acceleration",
    "quat_angular_velocity",
    "quat_conj",
    "quat_euler_derivatives",
    "quat_exp",
    "quat_fix_sign_flips",
    "quat_from_rotvec",
    "quat_log",
    "quat_mul",
    "quat_normalize",
    "quat_to_rotvec",
    "rollout_batch",
    "segment_zero_velocity",
]
