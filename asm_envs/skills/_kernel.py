"""Optional numba kernel of one :class:`~asm_envs.skills.SkillStepper` control step.

Same arithmetic, branch for branch, as the plain-Python path of the stepper (and as
the DMP core's compiled quaternion loop). numba is optional: without it, or with
``ASM_ENVS_DMP_NUMBA=0`` (the DMP core's switch), the stepper runs in Python floats.
One call costs about 0.6 us against about 5 us for the Python path.

State layout ``s`` (13,): ``y (3), Q (4, w first), dy (3), omega (3)``, so ``s[:7]`` is
the desired pose. Table row ``tab[k]`` (13,): evolving goal ``g (3)``, position forcing
``f (3)``, evolving goal ``Qg (4)``, orientation forcing ``f (3)``. ``gains``: position
``a b / tau^2, a / tau, 1 / tau^2``, orientation ``2 a b / tau^2, a / tau, 1 / tau^2``.
"""

from __future__ import annotations

import math
import os

try:  # pragma: no cover - depends on the environment
    import numba

    _HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None
    _HAVE_NUMBA = False

__all__ = ["advance", "enabled"]


def enabled() -> bool:
    """True when numba is importable and not disabled by ``ASM_ENVS_DMP_NUMBA=0``."""
    return _HAVE_NUMBA and os.environ.get("ASM_ENVS_DMP_NUMBA", "1") != "0"


def _advance(s, acc, tab, k, gains, c0, c1, c2, c3, c4, c5, dt):  # pragma: no cover
    t = tab[k]
    # ---- position: explicit Euler
    kab, kat, it2 = gains[0], gains[1], gains[2]
    y0, y1, y2 = s[0], s[1], s[2]
    v0, v1, v2 = s[7], s[8], s[9]
    a0 = kab * (t[0] - y0) - kat * v0 + (t[3] + c0) * it2
    a1 = kab * (t[1] - y1) - kat * v1 + (t[4] + c1) * it2
    a2 = kab * (t[2] - y2) - kat * v2 + (t[5] + c2) * it2
    s[0] = y0 + dt * v0
    s[1] = y1 + dt * v1
    s[2] = y2 + dt * v2
    s[7] = v0 + dt * a0
    s[8] = v1 + dt * a1
    s[9] = v2 + dt * a2
    acc[0] = a0
    acc[1] = a1
    acc[2] = a2
    # ---- orientation: eq. OriDMPTransformationSystem + eq. QuatIntegration
    qw, qx, qy, qz = s[3], s[4], s[5], s[6]
    wx, wy, wz = s[10], s[11], s[12]
    gw, gx, gy, gz = t[6], t[7], t[8], t[9]
    kab2, kat, it2 = gains[3], gains[4], gains[5]
    rw = gw * qw + gx * qx + gy * qy + gz * qz  # R = Qg o Q^*
    rx = -gw * qx + gx * qw - gy * qz + gz * qy
    ry = -gw * qy + gx * qz + gy * qw - gz * qx
    rz = -gw * qz - gx * qy + gy * qx + gz * qw
    nv = math.sqrt(rx * rx + ry * ry + rz * rz)
    if nv < 1e-6:
        fac = kab2 * (1.0 + nv * nv / 6.0)
    else:
        fac = kab2 * math.atan2(nv, abs(rw)) / nv
    if rw < 0.0:
        fac = -fac
    ax = fac * rx - kat * wx + (t[10] + c3) * it2
    ay = fac * ry - kat * wy + (t[11] + c4) * it2
    az = fac * rz - kat * wz + (t[12] + c5) * it2
    h = 0.5 * dt
    nw = math.sqrt(wx * wx + wy * wy + wz * wz)
    phi = nw * h
    if phi < 1e-2:
        p2 = phi * phi
        sn = h * (1.0 - p2 / 6.0 * (1.0 - p2 / 20.0 * (1.0 - p2 / 42.0)))
        ew = 1.0 - p2 / 2.0 * (1.0 - p2 / 12.0 * (1.0 - p2 / 30.0 * (1.0 - p2 / 56.0)))
    else:
        sn = math.sin(phi) / nw
        ew = math.cos(phi)
    ex = sn * wx
    ey = sn * wy
    ez = sn * wz
    nqw = ew * qw - ex * qx - ey * qy - ez * qz
    nqx = ew * qx + ex * qw + ey * qz - ez * qy
    nqy = ew * qy - ex * qz + ey * qw + ez * qx
    nqz = ew * qz + ex * qy - ey * qx + ez * qw
    inv = 1.0 / math.sqrt(nqw * nqw + nqx * nqx + nqy * nqy + nqz * nqz)
    s[3] = nqw * inv
    s[4] = nqx * inv
    s[5] = nqy * inv
    s[6] = nqz * inv
    s[10] = wx + dt * ax
    s[11] = wy + dt * ay
    s[12] = wz + dt * az
    acc[3] = ax
    acc[4] = ay
    acc[5] = az


advance = numba.njit(cache=True, nogil=True)(_advance) if _HAVE_NUMBA else None
