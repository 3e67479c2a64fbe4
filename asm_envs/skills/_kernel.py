"""Optional numba kernel of one :class:`~asm_envs.skills.SkillStepper` control step.

Both steps are the DMP core's own: :func:`asm_envs.dmp._accel.pos_step` for the position
and :func:`asm_envs.dmp._accel.quat_step` for the orientation, so the stepper, compiled
or not, and the core's rollouts share one definition of each. numba is optional:
without it, or with ``ASM_ENVS_DMP_NUMBA=0`` (the DMP core's switch), the stepper runs
in Python floats (the same steps' ``*_py`` twins).
One call costs about 0.6 us against about 5 us for the Python path.

State layout ``s`` (13,): ``y (3), Q (4, w first), dy (3), omega (3)``, so ``s[:7]`` is
the desired pose. Table row ``tab[k]`` (13,): evolving goal ``g (3)``, position forcing
``f (3)``, evolving goal ``Qg (4)``, orientation forcing ``f (3)``. ``gains``: position
``a b / tau^2, a tau / tau^2, 1 / tau^2`` (:func:`asm_envs.dmp._accel.pos_gains`),
orientation ``2 a b / tau^2, a / tau, 1 / tau^2`` (:func:`asm_envs.dmp._accel.quat_gains`).
"""

from __future__ import annotations

from asm_envs.dmp._accel import _HAVE_NUMBA, enabled, numba, pos_step, quat_step

__all__ = ["advance", "enabled"]
# ``enabled`` is the DMP core's own switch (one definition, one environment variable:
# :data:`asm_envs.constants.NUMBA_SWITCH_ENV`).


def _advance(s, acc, tab, k, gains, c0, c1, c2, c3, c4, c5, dt):  # pragma: no cover
    t = tab[k]
    # ---- position: explicit Euler, one call per dimension
    kab, kat, it2 = gains[0], gains[1], gains[2]
    s[0], s[7], acc[0] = pos_step(s[0], s[7], t[0], t[3] + c0, kab, kat, it2, dt)
    s[1], s[8], acc[1] = pos_step(s[1], s[8], t[1], t[4] + c1, kab, kat, it2, dt)
    s[2], s[9], acc[2] = pos_step(s[2], s[9], t[2], t[5] + c2, kab, kat, it2, dt)
    # ---- orientation: eq. OriDMPTransformationSystem + eq. QuatIntegration
    qw, qx, qy, qz = s[3], s[4], s[5], s[6]
    wx, wy, wz = s[10], s[11], s[12]
    gw, gx, gy, gz = t[6], t[7], t[8], t[9]
    kab2, kat, it2 = gains[3], gains[4], gains[5]
    nqw, nqx, nqy, nqz, nwx, nwy, nwz, ax, ay, az = quat_step(
        qw, qx, qy, qz, wx, wy, wz, gw, gx, gy, gz, t[10] + c3, t[11] + c4, t[12] + c5,
        kab2, kat, it2, dt)
    s[3] = nqw
    s[4] = nqx
    s[5] = nqy
    s[6] = nqz
    s[10] = nwx
    s[11] = nwy
    s[12] = nwz
    acc[3] = ax
    acc[4] = ay
    acc[5] = az


advance = numba.njit(cache=True, nogil=True)(_advance) if _HAVE_NUMBA else None
