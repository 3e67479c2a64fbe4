"""The one definition of each DMP step, and the optional numba kernels built on them.

numba is *not* a dependency. When it is importable the rollouts use these
compiled kernels; set the environment variable ``ASM_ENVS_DMP_NUMBA=0`` to
force the numpy/Python fallback (the test suite runs both). The kernels
implement exactly the same discrete equations as the fallback paths (explicit
Euler, eq. QuatIntegration, shortest-arc log with the same series branches),
in real arithmetic, so results agree to rounding.

The steps themselves are written once, here: :func:`pos_step` (the position / sensor
transformation system with explicit Euler) and :func:`quat_step` (eq.
OriDMPTransformationSystem with eq. QuatIntegration), with their gains from
:func:`pos_gains` and :func:`quat_gains`. Each comes as a plain-Python function
(``*_py``), which also runs elementwise on numpy arrays, and as its compiled twin
(the same function under ``numba.njit``, or the plain one without numba), which the
compiled kernels here and in :mod:`asm_envs.skills._kernel` call. A compiled kernel
must call the compiled twin: numba cannot call a plain-Python function.
"""

from __future__ import annotations

import math
import os

import numpy as np

from asm_envs.constants import NUMBA_SWITCH_ENV

try:  # pragma: no cover - depends on the environment
    import numba

    _HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None  # type: ignore[assignment]
    _HAVE_NUMBA = False

__all__ = ["enabled", "forcing_rows", "pos_gains", "pos_gains_py", "pos_rollout_batch",
           "pos_step", "pos_step_py", "quat_gains", "quat_gains_py", "quat_rollout", "quat_step",
           "quat_step_py"]


def enabled() -> bool:
    """True when numba is importable and not disabled by ``ASM_ENVS_DMP_NUMBA=0``."""
    return _HAVE_NUMBA and os.environ.get(NUMBA_SWITCH_ENV, "1") != "0"


def _jit(fn):
    if _HAVE_NUMBA:
        return numba.njit(cache=True, nogil=True)(fn)
    return fn


def _pos_gains(alpha, beta, tau):  # pragma: no cover - also compiled
    """Gains ``(a b / tau^2, a tau / tau^2, 1 / tau^2)`` of :func:`_pos_step` for time constant
    ``tau`` [s]; ``tau`` may be a float or an array (one gain per trajectory)."""
    it2 = 1.0 / (tau * tau)
    return alpha * beta * it2, alpha * tau * it2, it2


def _pos_step(y, v, g, f, kab, kat, it2, dt):  # pragma: no cover - also compiled
    """One explicit-Euler step of the position / sensor transformation system.

    ``tau^2 ddy = a (b (g - y) - tau dy) + f`` (:mod:`asm_envs.dmp.dmp`), with the
    gains of :func:`_pos_gains` folded in, then ``y <- y + dt dy``, ``dy <- dy + dt ddy``.
    The single definition that every position path uses: the DMP core's callable and
    batched rollouts, its compiled batch kernel and the skill stepper (compiled or not).

    Parameters
    ----------
    y, v : float or ndarray
        Position (units of y) and velocity (per s) before the step.
    g : float or ndarray
        Evolving goal at this step (units of y).
    f : float or ndarray
        Forcing term plus coupling term (units of y, like ``tau^2 ddy``).
    kab, kat, it2 : float or ndarray
        ``a b / tau^2``, ``a tau / tau^2`` [1/s], ``1 / tau^2`` [1/s^2] (:func:`_pos_gains`).
    dt : float
        Step [s].

    Returns
    -------
    tuple
        Next ``y``, next ``dy`` and the acceleration of this step ``ddy`` [per s^2].
        Scalars in, scalars out; arrays broadcast elementwise.
    """
    a = kab * (g - y) - kat * v + f * it2
    return y + dt * v, v + dt * a, a


def _quat_gains(alpha, beta, tau):  # pragma: no cover - also compiled
    """Gains ``(2 a b / tau^2, a / tau, 1 / tau^2)`` of :func:`_quat_step` (the 2 of
    ``2 log(.)`` folded in) for time constant ``tau`` [s]."""
    it2 = 1.0 / (tau * tau)
    return 2.0 * alpha * beta * it2, alpha / tau, it2


#: Plain-Python and compiled (when numba is importable) versions of the position step.
pos_gains_py = _pos_gains
pos_step_py = _pos_step
pos_gains = _jit(_pos_gains)
pos_step = _jit(_pos_step)
quat_gains_py = _quat_gains
quat_gains = _jit(_quat_gains)


def _quat_step(qw, qx, qy, qz, wx, wy, wz, gw, gx, gy, gz, fx, fy, fz, kab2, kat, it2,
               dt):  # pragma: no cover - also compiled
    """One explicit step of eq. OriDMPTransformationSystem with eq. QuatIntegration.

    The single definition of the orientation step that the DMP core's compiled rollout and
    the skill stepper (compiled or not) all use. ``f`` is the forcing term plus the
    coupling term; ``kab2 = 2 a b / tau^2``, ``kat = a / tau``, ``it2 = 1 / tau^2``
    (:func:`_quat_gains`).
    Returns the next ``Q`` (4, renormalised), the next ``omega`` (3) and the angular
    acceleration of this step (3), as one flat tuple.
    """
    rw = gw * qw + gx * qx + gy * qy + gz * qz  # R = Qg o Q^*
    rx = -gw * qx + gx * qw - gy * qz + gz * qy
    ry = -gw * qy + gx * qz + gy * qw - gz * qx
    rz = -gw * qz - gx * qy + gy * qx + gz * qw
    nv = math.sqrt(rx * rx + ry * ry + rz * rz)
    if nv < 1e-6:  # theta / sin(theta) series near the identity
        fac = kab2 * (1.0 + nv * nv / 6.0)
    else:
        fac = kab2 * math.atan2(nv, abs(rw)) / nv
    if rw < 0.0:  # shortest arc
        fac = -fac
    ax = fac * rx - kat * wx + fx * it2
    ay = fac * ry - kat * wy + fy * it2
    az = fac * rz - kat * wz + fz * it2
    h = 0.5 * dt
    nw = math.sqrt(wx * wx + wy * wy + wz * wz)
    phi = nw * h
    if phi < 1e-2:
        # Taylor series, truncation < phi^8/9! ~ 3e-22: exact in float64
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
    return (nqw * inv, nqx * inv, nqy * inv, nqz * inv, wx + dt * ax, wy + dt * ay,
            wz + dt * az, ax, ay, az)


#: Plain-Python and compiled (when numba is importable) versions of :func:`_quat_step`.
quat_step_py = _quat_step
quat_step = _jit(_quat_step)


@_jit
def _quat_one(q0, w0, qG, K, th0, logrho, f, C, dt, tau, alpha, beta, Q, W, A,
              QGout):  # pragma: no cover - compiled
    """One trajectory. The goal is the closed form of the discrete goal system,
    ``Qg_k = cos(h_k) QG + sin(h_k) K``, ``h_k = th0 rho^k / 2``, ``K = [0, -n] o QG``
    (:func:`asm_envs.dmp.goal.goal_axis_form`); F = f + C is summed on the fly."""
    n = f.shape[0]
    kab2, kat, it2 = quat_gains(alpha, beta, tau)
    qw, qx, qy, qz = q0[0], q0[1], q0[2], q0[3]
    wx = w0[0]
    wy = w0[1]
    wz = w0[2]
    rho = math.exp(logrho)
    decay = 1.0
    for k in range(n):
        Q[k, 0] = qw
        Q[k, 1] = qx
        Q[k, 2] = qy
        Q[k, 3] = qz
        W[k, 0] = wx
        W[k, 1] = wy
        W[k, 2] = wz
        # rho^k by repeated multiplication: within ~k ulp of exp(k log rho)
        hk = 0.5 * th0 * decay
        decay *= rho
        ck = math.cos(hk)
        sk = math.sin(hk)
        gw = ck * qG[0] + sk * K[0]
        gx = ck * qG[1] + sk * K[1]
        gy = ck * qG[2] + sk * K[2]
        gz = ck * qG[3] + sk * K[3]
        QGout[k, 0] = gw
        QGout[k, 1] = gx
        QGout[k, 2] = gy
        QGout[k, 3] = gz
        qw, qx, qy, qz, wx, wy, wz, ax, ay, az = quat_step(
            qw, qx, qy, qz, wx, wy, wz, gw, gx, gy, gz, f[k, 0] + C[k, 0], f[k, 1] + C[k, 1],
            f[k, 2] + C[k, 2], kab2, kat, it2, dt)
        A[k, 0] = ax
        A[k, 1] = ay
        A[k, 2] = az


@_jit
def _quat_batch(q0, w0, qG, K, th0, logrho, f, C, taus, dt, alpha, beta, Q, W, A,
                QGout):  # pragma: no cover - compiled
    for b in range(q0.shape[0]):
        _quat_one(q0[b], w0[b], qG[b], K[b], th0[b], logrho[b], f[b], C[b], dt, taus[b],
                  alpha, beta, Q[b], W[b], A[b], QGout[b])


def quat_rollout(q0: np.ndarray, w0: np.ndarray, qG: np.ndarray, K: np.ndarray,
                 th0: np.ndarray, logrho: np.ndarray, f: np.ndarray, C: np.ndarray,
                 taus: np.ndarray, dt: float, alpha: float, beta: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Quaternion Euler rollout of B trajectories: Q (B,T,4), omega, domega (B,T,3), Qg.

    ``f`` and ``C`` are (B, T, 3) (any strides); the goal is generated in the
    kernel from (QG, K, th0, log rho) per trajectory.
    """
    B, n = f.shape[:2]
    Q = np.empty((B, n, 4))
    W = np.empty((B, n, 3))
    A = np.empty((B, n, 3))
    G = np.empty((B, n, 4))
    _quat_batch(np.ascontiguousarray(q0, dtype=np.float64),
                np.ascontiguousarray(w0, dtype=np.float64), np.ascontiguousarray(qG),
                np.ascontiguousarray(K), np.ascontiguousarray(th0),
                np.ascontiguousarray(logrho), f, C,
                np.ascontiguousarray(taus, dtype=np.float64), dt, alpha, beta, Q, W, A, G)
    return Q, W, A, G


@_jit
def _pos_batch(y0, g0, G, logrho, f, C, taus, dt, alpha, beta, Y, V, A,
               Gout):  # pragma: no cover - compiled
    B, n, D = f.shape
    y = np.empty(D)
    v = np.empty(D)
    for b in range(B):
        kab, kat, it2 = pos_gains(alpha, beta, taus[b])
        for d in range(D):
            y[d] = y0[b, d]
            v[d] = 0.0
        for k in range(n):
            decay = math.exp(logrho[b] * k)  # rho^k, as in goal.goal_trajectory
            for d in range(D):
                g = G[b, d] + (g0[b, d] - G[b, d]) * decay
                Gout[b, k, d] = g
                Y[b, k, d] = y[d]
                V[b, k, d] = v[d]
                y[d], v[d], A[b, k, d] = pos_step(y[d], v[d], g, f[b, k, d] + C[b, k, d], kab,
                                                  kat, it2, dt)


def pos_rollout_batch(y0: np.ndarray, g0: np.ndarray, G: np.ndarray, logrho: np.ndarray,
                      f: np.ndarray, C: np.ndarray, taus: np.ndarray, dt: float,
                      alpha: float, beta: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Position Euler rollout of B trajectories (start at rest): y, dy, ddy, g (B,T,D).

    The goal ``g_k = G + (g0 - G) rho^k`` is generated in the kernel.
    """
    shape = f.shape
    Y = np.empty(shape)
    V = np.empty(shape)
    A = np.empty(shape)
    Gout = np.empty(shape)
    _pos_batch(np.ascontiguousarray(y0), np.ascontiguousarray(g0), np.ascontiguousarray(G),
               np.ascontiguousarray(logrho), f, C,
               np.ascontiguousarray(taus, dtype=np.float64), dt, alpha, beta, Y, V, A, Gout)
    return Y, V, A, Gout


@_jit
def _exponents(p, c, nh, E):  # pragma: no cover - compiled
    """E[m, i] = max(-h_i (p_m - c_i)^2, -80), fused in one pass.

    Kernels below exp(-80) are < 1e-30 of the dominant one (>= exp(-9)), so the
    clamp changes nothing at float64 precision; it keeps np.exp on its fast
    (non-underflow) path."""
    for m in range(p.shape[0]):
        pm = p[m]
        for i in range(c.shape[0]):
            e = pm - c[i]
            e = nh[i] * e * e
            E[m, i] = e if e > -80.0 else -80.0


# Rows per chunk: keeps the (rows x N) exponent block in L1/L2 (measured).
_CHUNK = 1024


def forcing_rows(p: np.ndarray, u: np.ndarray, centers: np.ndarray, widths: np.ndarray,
                 weights: np.ndarray) -> np.ndarray:
    """Forcing term (eq. DMPForcingTerm) for flat phase arrays p, u (M,) -> (M, D).

    Exponents in a compiled pass, then numpy's SIMD exp and one matmul that
    yields numerator and normaliser together (a column of ones).
    """
    p = np.ascontiguousarray(p, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    M = p.shape[0]
    W1 = np.concatenate([weights, np.ones((weights.shape[0], 1))], axis=1)
    out = np.empty((M, weights.shape[1]))
    nh = np.ascontiguousarray(-widths)
    c = np.ascontiguousarray(centers)
    E = np.empty((min(_CHUNK, M), c.shape[0]))
    for i in range(0, M, _CHUNK):
        pp = p[i:i + _CHUNK]
        e = E[:pp.shape[0]]
        _exponents(pp, c, nh, e)
        np.exp(e, out=e)
        nd = e @ W1
        np.multiply(nd[:, :-1], (u[i:i + _CHUNK] / nd[:, -1])[:, None], out=out[i:i + _CHUNK])
    return out
