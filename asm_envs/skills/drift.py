"""How far two runs of the same seeded work differ, in physical units.

The project's results are bit-exact on one machine, not across machines: another CPU
rounds differently (docs/cross_machine.md), and contact amplifies the last bits. A
comparison with a file made elsewhere (the shipped default skill, say) therefore asks
how far apart two results are in millimetres, degrees and counts, and holds that to a
tolerance measured across machines (``asm-envs drift``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["pose_difference", "quaternion_angle_deg", "skill_difference"]


def quaternion_angle_deg(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (w-first, sign-blind) [deg].

    ``2 atan2(|v|, |w|)`` of ``qa^-1 qb``: exact near zero, where ``2 arccos(qa . qb)``
    has a floor of about 1e-6 deg from rounding.

    Parameters
    ----------
    qa, qb : ndarray, shape (..., 4)

    Returns
    -------
    ndarray, shape (...)
    """
    qa, qb = np.asarray(qa, dtype=np.float64), np.asarray(qb, dtype=np.float64)
    wa, va = qa[..., :1], -qa[..., 1:]
    wb, vb = qb[..., :1], qb[..., 1:]
    w = wa[..., 0] * wb[..., 0] - np.sum(va * vb, axis=-1)
    v = wa * vb + wb * va + np.cross(va, vb)
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w)))


def pose_difference(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Largest position [mm] and orientation [deg] difference of two pose arrays.

    Parameters
    ----------
    a, b : ndarray, shape (n, 7)
        Poses ``[x, y, z, qw, qx, qy, qz]`` [m], sample by sample.

    Returns
    -------
    dict
        ``position_mm``, ``orientation_deg`` (both inf if the shapes differ).
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 7:
        return {"position_mm": float("inf"), "orientation_deg": float("inf")}
    if not len(a):
        return {"position_mm": 0.0, "orientation_deg": 0.0}
    pos = 1e3 * float(np.max(np.linalg.norm(a[:, :3] - b[:, :3], axis=1)))
    ang = float(np.max(quaternion_angle_deg(a[:, 3:], b[:, 3:])))
    return {"position_mm": pos, "orientation_deg": ang}


def skill_difference(a: Any, b: Any) -> dict[str, Any]:
    """How far two skills' plans and expected sensor traces are apart.

    Parameters
    ----------
    a, b : SkillMemory
        Skills with expected traces.

    Returns
    -------
    dict
        ``same_steps`` (the primitives' step counts agree), the plan's
        ``position_mm`` and ``orientation_deg`` (largest over the plan), and per
        primitive the expected traces' largest and RMS difference
        (``expected_max_counts``, ``expected_rms_counts``, lists of 3).
    """
    steps_a = [p.n_steps for p in a.primitives]
    steps_b = [p.n_steps for p in b.primitives]
    out: dict[str, Any] = {"same_steps": steps_a == steps_b}
    if not out["same_steps"]:
        inf = float("inf")
        out.update(position_mm=inf, orientation_deg=inf, expected_max_counts=[inf] * 3,
                   expected_rms_counts=[inf] * 3)
        return out
    out.update(pose_difference(a.plan().poses, b.plan().poses))
    mx, rms = [], []
    for i in (1, 2, 3):
        d = np.asarray(a.expected_tactile(i), np.float64) - np.asarray(b.expected_tactile(i),
                                                                       np.float64)
        mx.append(float(np.max(np.abs(d))) if d.size else 0.0)
        rms.append(float(np.sqrt(np.mean(d * d))) if d.size else 0.0)
    out["expected_max_counts"], out["expected_rms_counts"] = mx, rms
    return out
