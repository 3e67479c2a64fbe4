"""Unit-quaternion operations on SO(3), w-first (w, x, y, z).

Conventions follow the paper's Appendix and MuJoCo:

* composition ``quat_mul(a, b)`` is ``a o b`` (eq. QuatComposition);
* ``quat_conj`` is eq. QuatConjugation;
* ``quat_log`` is eq. LogMapping, ``arccos(r)/sin(arccos(r)) q``, so
  ``2 * quat_log(Q)`` is the rotation vector (axis * angle, rad);
* ``quat_exp`` is eq. ExpMapping, ``[cos|v|, sin|v|/|v| v]``;
* angular velocities are world-frame (left multiplication), matching the
  integrator ``Q_{t+1} = exp(omega dt / 2) o Q_t`` (eq. QuatIntegration).

All functions are vectorised over leading axes and never return NaN for
finite unit-quaternion input, including at the identity and near pi.
"""

from __future__ import annotations

import numpy as np

from ._validate import finite_array, positive_float, unit_quaternions

__all__ = [
    "quat_mul",
    "quat_conj",
    "quat_log",
    "quat_exp",
    "quat_normalize",
    "quat_fix_sign_flips",
    "quat_angular_velocity",
    "quat_angular_acceleration",
    "quat_angle",
    "quat_from_rotvec",
    "quat_to_rotvec",
]

# Below this vector-part norm the closed forms are replaced by their Taylor
# series: sin(x)/x and x/sin(x) lose no accuracy to 2nd order there, and the
# division by ~0 is avoided.
_SERIES_EPS = 1e-6


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Quaternion composition ``a o b`` (eq. QuatComposition).

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions (w, x, y, z); leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Quaternion conjugate ``[r, -q]`` (eq. QuatConjugation), shape (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_log(q: np.ndarray) -> np.ndarray:
    """Logarithmic map of unit quaternions (eq. LogMapping), shortest arc.

    ``log([r, q]) = arccos(r) / sin(arccos(r)) * q``. The quaternion is first
    flipped to ``r >= 0`` so the result is the shortest rotation (angle <= pi).
    The angle is computed as ``atan2(|q|, r)``, which is accurate everywhere
    (``arccos`` loses half the digits near r = 1), and ``theta/sin(theta)`` is
    replaced by its series ``1 + theta^2/6`` near the identity.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions (w, x, y, z).

    Returns
    -------
    ndarray, shape (..., 3)
        Half the rotation vector, rad: ``2 * quat_log(q)`` is axis * angle.
    """
    q = np.asarray(q, dtype=np.float64)
    sign = np.where(q[..., :1] < 0.0, -1.0, 1.0)
    q = q * sign
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    r = q[..., :1]
    theta = np.arctan2(n, r)
    small = n < _SERIES_EPS
    # theta / n with n = |q| = sin(theta) for unit input; near the identity
    # theta/sin(theta) = 1 + theta^2/6 + O(theta^4) and theta = n + O(n^3).
    factor = np.where(small, 1.0 + n * n / 6.0, theta / np.where(small, 1.0, n))
    return factor * v


def quat_exp(v: np.ndarray) -> np.ndarray:
    """Exponential map (eq. ExpMapping): ``[cos|v|, sin|v|/|v| v]``.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Half rotation vectors, rad (``quat_exp(rotvec / 2)`` is the rotation).

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (w, x, y, z).
    """
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    small = n < _SERIES_EPS
    sinc = np.where(small, 1.0 - n * n / 6.0, np.sin(n) / np.where(small, 1.0, n))
    return np.concatenate([np.cos(n), sinc * v], axis=-1)


def quat_normalize(q: np.ndarray, *, tol: float = 1e-3, name: str = "q") -> np.ndarray:
    """Normalise quaternions whose norm is within ``tol`` of 1.

    Raises
    ------
    ValueError
        If any norm deviates from 1 by more than ``tol`` or any entry is NaN/inf.
    """
    return unit_quaternions(name, q, tol=tol)


def quat_fix_sign_flips(q: np.ndarray, *, axis: int = 0) -> np.ndarray:
    """Repair sign flips (q and -q are the same rotation) along a sequence.

    Recorded quaternions (e.g. converted from rotation matrices) may jump
    between the two hemispheres; finite differences across such a jump are
    meaningless. Each sample is negated when its dot product with the
    (already repaired) previous one is negative. The first sample is kept.

    Parameters
    ----------
    q : array_like, shape (..., T, ..., 4)
        Quaternion sequence; ``axis`` indexes time.
    axis : int
        Time axis (default 0).

    Returns
    -------
    ndarray
        Same shape, continuous in the 4-D embedding.
    """
    q = np.moveaxis(np.asarray(q, dtype=np.float64), axis, 0)
    if q.shape[0] < 2:
        return np.moveaxis(q.copy(), 0, axis)
    # A flip between consecutive samples is local; the cumulative parity of
    # flips gives each sample's sign without a Python loop over time.
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.concatenate([np.zeros((1,) + dots.shape[1:], dtype=int),
                            np.cumsum(dots < 0.0, axis=0)], axis=0)
    sign = np.where(flips % 2 == 1, -1.0, 1.0)[..., None]
    return np.moveaxis(q * sign, 0, axis)


def quat_angular_velocity(q: np.ndarray, dt: float) -> np.ndarray:
    """World-frame angular velocity of a sampled quaternion trajectory, rad/s.

    Uses the forward difference that inverts eq. QuatIntegration exactly:
    ``omega_t = 2 log(Q_{t+1} o Q_t^*) / dt``. The last sample repeats the
    previous value (no future sample exists).

    Parameters
    ----------
    q : array_like, shape (T, ..., 4)
        Unit quaternions, time on axis 0 (sign flips are repaired first).
    dt : float
        Sample period, s.

    Returns
    -------
    ndarray, shape (T, ..., 3)
    """
    dt = positive_float("dt", dt)
    q = quat_fix_sign_flips(finite_array("q", q))
    if q.shape[0] < 2:
        raise ValueError(f"q must have at least 2 samples along axis 0, got {q.shape[0]}")
    w = 2.0 * quat_log(quat_mul(q[1:], quat_conj(q[:-1]))) / dt
    return np.concatenate([w, w[-1:]], axis=0)


def quat_angular_acceleration(q: np.ndarray, dt: float) -> np.ndarray:
    """World-frame angular acceleration, rad/s^2: forward difference of
    :func:`quat_angular_velocity`, ``(omega_{t+1} - omega_t) / dt``.

    The last two samples repeat the last available value.
    """
    w = quat_angular_velocity(q, dt)
    if w.shape[0] < 3:
        raise ValueError(f"q must have at least 3 samples along axis 0, got {w.shape[0]}")
    dw = (w[1:-1] - w[:-2]) / dt
    return np.concatenate([dw, dw[-1:], dw[-1:]], axis=0)


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle between two orientations, rad in [0, pi] (shortest arc)."""
    return 2.0 * np.linalg.norm(quat_log(quat_mul(a, quat_conj(b))), axis=-1)


def quat_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Quaternion of a rotation vector (axis * angle, rad): ``exp(rotvec / 2)``."""
    return quat_exp(0.5 * np.asarray(rotvec, dtype=np.float64))


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, rad, angle <= pi): ``2 log(q)``."""
    return 2.0 * quat_log(q)
