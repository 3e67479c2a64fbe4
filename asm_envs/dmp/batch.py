"""Batched rollouts: B trajectories with their own start, goal, tau and coupling.

All trajectories share ``dt`` and ``n_steps`` (a common control clock) and
are integrated together along a leading batch axis; the only Python loop is
over time. The arithmetic is the same explicit-Euler scheme as the single
rollouts, so batched results equal looped ones to rounding.

The forcing term is precomputed for every trajectory with one basis
evaluation per *distinct* tau (trajectories sharing tau share the phase).
Quaternions use complex pairs ``(w + x i, y + z i)`` so each quaternion
product is six complex ufunc calls on (B,) arrays. When numba is available
(optional) the array-coupling paths run compiled per-trajectory kernels
instead (:mod:`asm_envs.dmp._accel`), with identical equations.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from . import _accel
from ._validate import check_step, finite_array, int_at_least, positive_float
from .canonical import CanonicalSystem
from .goal import goal_axis_form, goal_trajectory
from .records import DMPState, DMPTrajectory, Phase, QuaternionState, QuaternionTrajectory

__all__ = ["BatchDMP", "rollout_batch", "batch_forcing"]


class BatchDMP(Protocol):
    """What a batched rollout reads of a DMP.

    :class:`~asm_envs.dmp.DMP` and :class:`~asm_envs.dmp.QuaternionDMP` (through
    :class:`~asm_envs.dmp.base.DMPBase`) have it. This module sits below them (their
    ``rollout_batch`` methods call it), so it names what it needs instead of importing
    the classes.
    """

    cs: CanonicalSystem
    weights: np.ndarray
    alpha: float
    beta: float
    alpha_g: float
    tau: float
    dt: float
    n_dims: int
    goal: np.ndarray

    @property
    def is_quaternion(self) -> bool: ...

    @property
    def start(self) -> np.ndarray: ...

    def check_rows(self, name: str, rows: np.ndarray) -> np.ndarray: ...


# Rows of the (samples x N) basis matrix evaluated at once; keeps the
# temporaries in cache (measured fastest around 2k rows on this machine).
_CHUNK = 2048


def batch_forcing(dmp: BatchDMP | Sequence[BatchDMP],
                  taus: np.ndarray, n_steps: int, dt: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phase and forcing for B time constants on ``t_k = k dt``.

    Passing several DMPs that share one canonical system (e.g. the position
    and the quaternion DMP of a primitive) evaluates the basis once for all
    of them; their forcing columns are concatenated in order. The basis
    evaluation (B x T x N exponentials) is the dominant cost of a batched
    rollout with distinct taus, so sharing it matters.

    Returns
    -------
    p, u : (B, T); f : (B, T, sum of D)
    """
    dmps: list[BatchDMP] = (list(dmp) if isinstance(dmp, (list, tuple))
                            else [dmp])  # type: ignore[list-item]
    cs = dmps[0].cs
    for other in dmps[1:]:
        if not np.array_equal(other.cs.centers, cs.centers) or not np.array_equal(
                other.cs.widths, cs.widths) or other.cs.alpha_u != cs.alpha_u:
            raise ValueError("dmp: all DMPs passed together must share the canonical system "
                             "(same n_basis, alpha_u, width_scale)")
    weights = np.concatenate([d.weights for d in dmps], axis=1)
    taus = np.asarray(taus, dtype=np.float64)
    uniq, inv_unique = np.unique(taus, return_inverse=True)
    inv: np.ndarray | None = inv_unique
    if uniq.size > taus.size // 2:
        # mostly distinct: evaluate every row directly, no gather copy
        uniq, inv = taus, None
    t = np.arange(n_steps) * dt
    w = 0.5 * cs.alpha_u / uniq[:, None]
    wt = w * t
    e = np.exp(-wt)
    p_u = (1.0 + wt) * e
    u_u = -uniq[:, None] * w * wt * e
    pf = p_u.ravel()
    uf = u_u.ravel()
    fu: np.ndarray = np.empty((pf.size, weights.shape[1]))
    # Normalisation is applied after the weight product by appending a column
    # of ones: one matmul gives both numerator and denominator.
    W1 = np.concatenate([weights, np.ones((weights.shape[0], 1))], axis=1)
    c = cs.centers
    negh = -cs.widths
    if _accel.enabled():
        fu = _accel.forcing_rows(pf, uf, cs.centers, cs.widths, weights)
    for i in range(0, pf.size if not _accel.enabled() else 0, _CHUNK):
        x = pf[i:i + _CHUNK, None] - c
        np.multiply(x, x, out=x)
        np.multiply(x, negh, out=x)
        # Exponents below -80 are clamped: exp(-80) ~ 2e-35 is < 1e-30 of the
        # dominant term (>= exp(-9) for any p in [0, 1]), so the normalised
        # result is unchanged to float64 precision, while np.exp's underflow
        # path for the huge negative exponents of the narrow late kernels is
        # ~4x slower.
        np.maximum(x, -80.0, out=x)
        np.exp(x, out=x)
        nd = x @ W1
        fu[i:i + _CHUNK] = nd[:, :-1] * (uf[i:i + _CHUNK] / nd[:, -1])[:, None]
    fu = fu.reshape(uniq.size, n_steps, -1)
    if inv is None:
        return p_u, u_u, fu
    return p_u[inv], u_u[inv], fu[inv]


def _batch_args(B: int | None, tau: Any, default_tau: float) -> np.ndarray:
    if tau is None:
        if B is None:
            raise ValueError("batch size is undetermined: pass tau (B,) or starts/goals (B, D)")
        return np.full(B, default_tau)
    tau = finite_array("tau", tau)
    if tau.ndim == 0:
        if B is None:
            raise ValueError("batch size is undetermined: pass tau (B,) or starts/goals (B, D)")
        tau = np.full(B, float(tau))
    if tau.ndim != 1 or (B is not None and tau.shape[0] != B):
        raise ValueError(f"tau must have shape ({B if B is not None else 'B'},), got "
                         f"{tau.shape}")
    if np.any(tau <= 0):
        raise ValueError(f"tau must be > 0 for every trajectory, got min {tau.min()!r}")
    return tau


def _coupling_arr(coupling: Any, B: int, n: int, D: int) -> np.ndarray:
    if coupling is None:
        return np.zeros((B, n, D))
    C = finite_array("coupling", coupling)
    if C.shape == (n, D):
        C = np.broadcast_to(C, (B, n, D))
    if C.shape != (B, n, D):
        raise ValueError(f"coupling must have shape ({B}, {n}, {D}) or ({n}, {D}), "
                         f"got {C.shape}")
    return C


def rollout_batch(dmp: BatchDMP, n_steps: int | None = None,
                  dt: float | None = None, *, starts: np.ndarray | None = None,
                  goals: np.ndarray | None = None, tau: np.ndarray | float | None = None,
                  coupling: np.ndarray | Callable[..., np.ndarray] | None = None,
                  batch_size: int | None = None,
                  phase_forcing: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                  ) -> DMPTrajectory | QuaternionTrajectory:
    """Roll out B trajectories of a fitted DMP or QuaternionDMP at once.

    Parameters
    ----------
    dmp : DMP or QuaternionDMP
    n_steps, dt : common step count and period, s (defaults as in ``rollout``;
        n_steps from the largest tau).
    starts : (B, D) positions or (B, 4) quaternions; default the DMP's start.
    goals : (B, D) or (B, 4) steady-state goals; default the DMP's goal.
    tau : (B,) or scalar time constants, s; default the DMP's.
    coupling : None, array (B, n_steps, D) / (n_steps, D), or a callable
        ``C = coupling(state, phase)`` with batched :class:`DMPState` /
        :class:`QuaternionState` fields (B, ...) and :class:`Phase` with p, u
        of shape (B,), returning (B, D).
    batch_size : B when it cannot be inferred from the other arguments.
    phase_forcing : optional ``(p, u, f)`` from :func:`batch_forcing` for the
        same taus, n_steps and dt (f (B, T, D)), to share one basis evaluation
        between the position and the quaternion DMP.

    Returns
    -------
    DMPTrajectory or QuaternionTrajectory
        Fields with a leading batch axis: (B, T, ...); ``t`` is (T,).
        Trajectories start at rest with the evolving goal at the start.
    """
    quat = dmp.is_quaternion
    D = 4 if quat else dmp.n_dims
    B = batch_size
    for arr in (starts, goals):
        if arr is not None:
            B = np.shape(arr)[0] if np.ndim(arr) == 2 else B
    taus = _batch_args(B, tau, dmp.tau)
    B = taus.shape[0]
    dt = dmp.dt if dt is None else positive_float("dt", dt)
    n = (int(round(float(taus.max()) / dt)) + 1 if n_steps is None
         else int_at_least("n_steps", n_steps, 2))
    for tb in np.unique(taus):
        check_step(dt, float(tb), dmp.alpha, dmp.alpha_g)
    S = np.broadcast_to(dmp.start, (B, D)) if starts is None else finite_array(
        "starts", starts, shape=(B, D))
    G = np.broadcast_to(dmp.goal, (B, D)) if goals is None else finite_array(
        "goals", goals, shape=(B, D))
    S = dmp.check_rows("starts", S)  # unit quaternions for a QuaternionDMP
    G = dmp.check_rows("goals", G)
    if phase_forcing is None:
        p, u, f = batch_forcing(dmp, taus, n, dt)
    else:
        p, u, f = phase_forcing
        want = (B, n, 3 if quat else D)
        if np.shape(p) != (B, n) or np.shape(u) != (B, n) or np.shape(f) != want:
            raise ValueError(f"phase_forcing must be (p, u, f) with shapes ({B}, {n}), "
                             f"({B}, {n}), {want}; got {np.shape(p)}, {np.shape(u)}, "
                             f"{np.shape(f)}")
    t = np.arange(n) * dt
    C = None if callable(coupling) else _coupling_arr(coupling, B, n, 3 if quat else D)
    if quat:
        return _quat_batch(dmp, S, G, taus, t, p, u, f, C, coupling, dt)
    return _pos_batch(dmp, S, G, taus, t, p, u, f, C, coupling, dt)


def _pos_batch(dmp: BatchDMP, S: np.ndarray, G: np.ndarray, taus: np.ndarray, t: np.ndarray,
               p: np.ndarray, u: np.ndarray, f: np.ndarray, C: np.ndarray | None,
               coupling: Any, dt: float) -> DMPTrajectory:
    B, D = S.shape
    n = t.shape[0]
    a, b = dmp.alpha, dmp.beta
    if callable(coupling):
        g = goal_trajectory(S.copy(), G, n, dt, taus, dmp.alpha_g)  # g0 = y0 (at rest)
        y, v, acc, Ct = _pos_batch_loop(dmp, S, g, f, p, u, taus, dt, coupling)
        return DMPTrajectory(t=t, y=y, dy=v, ddy=acc, g=g, p=p, u=u, f=f, C=Ct)
    if _accel.enabled():
        # C is returned as passed (no copy); zeros are calloc'ed lazily
        Ct = np.zeros((B, n, D)) if C is None else C
        logrho = np.log(1.0 - dmp.alpha_g * dt / taus)
        y, v, acc, g = _accel.pos_rollout_batch(S, S, G, logrho, f, Ct, taus, dt, a, b)
        return DMPTrajectory(t=t, y=y, dy=v, ddy=acc, g=g, p=p, u=u, f=f, C=Ct)
    # Everything time-major (T, B, D) so the per-step slices are contiguous;
    # in-place operations avoid page-faulting fresh multi-MB temporaries.
    decay = np.exp(np.log(1.0 - dmp.alpha_g * dt / taus) * np.arange(n)[:, None])  # (T, B)
    g = (S - G) * decay[:, :, None]
    g += G
    F = np.array(f.transpose(1, 0, 2))
    Ct = np.zeros((B, n, D)) if C is None else np.array(C)
    if C is not None:
        F += Ct.transpose(1, 0, 2)
    # Same recurrence as DMP._rollout_linear: y_{k+2} = c1 y_{k+1} - c2 y_k + x_k,
    # x_k = d (a b g_k + F_k), with per-trajectory coefficients.
    kap = a * dt / taus
    d = (dt / taus) ** 2
    c1 = (2.0 - kap)[:, None]
    c2 = (1.0 - kap + d * a * b)[:, None]
    x = g * (d * a * b)[:, None]
    x += F * d[:, None]
    yt = np.empty((n, B, D))
    yt[0] = S
    yt[1] = S  # start at rest: y_1 = y_0 + dt * 0
    tmp = np.empty((B, D))
    mul = np.multiply
    for k in range(n - 2):
        out = yt[k + 2]
        mul(c1, yt[k + 1], out=out)
        mul(c2, yt[k], out=tmp)
        out -= tmp
        out += x[k]
    vt = np.empty_like(yt)
    np.subtract(yt[1:], yt[:-1], out=vt[:-1])
    vt[:-1] *= 1.0 / dt
    it2 = (1.0 / taus**2)[:, None]
    # acc = (a b (g - y) - a tau v + F) / tau^2, reusing x's buffer
    acc = np.subtract(g, yt, out=x)
    acc *= (a * b * it2)
    F *= it2
    acc += F
    vt[-1] = 0.0
    kat = (a / taus)[:, None]
    acc -= vt * kat
    # The last velocity follows from the Euler step out of sample T-2.
    vt[-1] = vt[-2] + dt * acc[-2]
    acc[-1] -= vt[-1] * kat
    tr = (1, 0, 2)
    return DMPTrajectory(t=t, y=yt.transpose(tr), dy=vt.transpose(tr), ddy=acc.transpose(tr),
                         g=g.transpose(tr), p=p, u=u, f=f, C=Ct)


def _pos_batch_loop(dmp: BatchDMP, S: np.ndarray, g: np.ndarray, f: np.ndarray,
                    p: np.ndarray, u: np.ndarray, taus: np.ndarray, dt: float, coupling: Any
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Euler steps with a state-dependent coupling callable (batched): ``y, dy, ddy, C``.

    Each step is :func:`asm_envs.dmp._accel.pos_step_py` on (B, D) arrays, with one
    set of gains per trajectory.
    """
    B, D = S.shape
    n = g.shape[1]
    kab, kat, it2 = _accel.pos_gains_py(dmp.alpha, dmp.beta, taus[:, None])
    y = np.empty((B, n, D))
    v = np.empty((B, n, D))
    acc = np.empty((B, n, D))
    Ct = np.empty((B, n, D))
    yk = S.copy()
    vk = np.zeros((B, D))
    for k in range(n):
        y[:, k] = yk
        v[:, k] = vk
        ck = np.asarray(coupling(DMPState(yk.copy(), vk.copy(), g[:, k]),
                                 Phase(k, p[:, k], u[:, k])), dtype=np.float64)
        if ck.shape != (B, D) or not np.all(np.isfinite(ck)):
            raise ValueError(f"coupling must return a finite array of shape ({B}, {D}), "
                             f"got shape {ck.shape} at step {k}")
        Ct[:, k] = ck
        yk, vk, acc[:, k] = _accel.pos_step_py(yk, vk, g[:, k], f[:, k] + ck, kab, kat, it2, dt)
    return y, v, acc, Ct


def _pair_to_quat(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    return np.stack([qa.real, qa.imag, qb.real, qb.imag], axis=-1)


def _quat_goal_pairs(Qg0: np.ndarray, QG: np.ndarray, n: int, dt: float, taus: np.ndarray,
                     alpha_g: float) -> np.ndarray:
    """Goal trajectories (closed form of :func:`.goal.quat_goal_trajectory`) as complex
    pairs, (T, B, 2) complex, whose float64 view is (T, B, 4) = (w, x, y, z).

    The goal rotates about the fixed axis n of e_0, so only the angle decays:
    ``Qg_k = [cos(h_k), -sin(h_k) n] o QG``, ``h_k = rho^k |e_0| / 2``. The
    product is linear in (cos h_k, sin h_k):
    ``Qg_k = cos(h_k) QG + sin(h_k) K`` with ``K = [0, -n] o QG`` per trajectory.
    """
    QG, K, th0, rho = goal_axis_form(Qg0, QG, dt, taus, alpha_g)
    half = 0.5 * th0 * np.exp(np.log(rho) * np.arange(n)[:, None])  # (T, B)
    QGc = np.ascontiguousarray(QG).view(np.complex128)  # (B, 2)
    Kc = np.ascontiguousarray(K).view(np.complex128)
    out = np.cos(half)[:, :, None] * QGc
    out += np.sin(half)[:, :, None] * Kc
    return out


def _quat_batch(dmp: BatchDMP, S: np.ndarray, G: np.ndarray, taus: np.ndarray,
                t: np.ndarray, p: np.ndarray, u: np.ndarray, f: np.ndarray,
                C: np.ndarray | None, coupling: Any, dt: float) -> QuaternionTrajectory:
    """Batched Euler loop; same arithmetic as ``quaternion_dmp._integrate_scalar``.

    Numpy call overhead (~1 us) dominates at B ~ 256, so the step is written
    to minimise the number of ufunc calls: complex-pair quaternions, gains
    folded into precomputed arrays, in-place outputs.
    """
    B = S.shape[0]
    n = t.shape[0]
    a, b = dmp.alpha, dmp.beta
    cb = callable(coupling)
    if not cb and _accel.enabled():
        Ct = np.zeros((B, n, 3)) if C is None else C
        QG, K, th0, rho = goal_axis_form(S, G, dt, taus, dmp.alpha_g)
        Q, w, dw, Qg = _accel.quat_rollout(S, np.zeros((B, 3)), QG, K, th0, np.log(rho), f,
                                           Ct, taus, dt, a, b)
        return QuaternionTrajectory(t=t, Q=Q, omega=w, domega=dw, Qg=Qg, p=p, u=u, f=f, C=Ct)
    Qgc = _quat_goal_pairs(S, G, n, dt, taus, dmp.alpha_g)  # Qg0 = Q0 (start at rest)
    ga = Qgc[:, :, 0]
    gb = Qgc[:, :, 1]
    Ct = np.zeros((B, n, 3)) if C is None else np.array(C)
    it2 = 1.0 / taus**2
    # Forcing (+ coupling) / tau^2, time-major, in a (T, B, 4) = (0, x, y, z)
    # float layout whose complex view gives (y + i z) without a copy.
    F4 = np.zeros((n, B, 4))
    np.multiply(f.transpose(1, 0, 2), it2[:, None], out=F4[:, :, 1:])
    if C is not None and not cb:
        F4[:, :, 1:] += C.transpose(1, 0, 2) * it2[:, None]
    fx = F4[:, :, 1]
    fb = F4.view(np.complex128)[:, :, 1]
    kab2 = 2.0 * a * b * it2  # the 2 of 2 log(.) folded in
    kat = a / taus
    half_dt = 0.5 * dt
    # Quaternion pairs stored as (T, B, 2) complex: its float64 view is
    # (T, B, 4) = (w, x, y, z) with no copy.
    oq = np.empty((n, B, 2), dtype=complex)
    oqa = oq[:, :, 0]
    oqb = oq[:, :, 1]
    # omega and domega in the same (0, x, y, z) layout: x is a float column,
    # (y + i z) a complex column, and [..., 1:] is the (T, B, 3) result view.
    W4 = np.zeros((n, B, 4))
    A4 = np.zeros((n, B, 4))
    owx = W4[:, :, 1]
    owb = W4.view(np.complex128)[:, :, 1]
    oax = A4[:, :, 1]
    oab = A4.view(np.complex128)[:, :, 1]
    oqa[0] = S[:, 0] + 1j * S[:, 1]
    oqb[0] = S[:, 2] + 1j * S[:, 3]
    owx[0] = 0.0
    owb[0] = 0.0
    conj, absv, hypot, mul = np.conjugate, np.abs, np.hypot, np.multiply
    ea = np.empty(B, dtype=complex)
    tiny = 1e-300
    for k in range(n):
        qa = oqa[k]
        qb = oqb[k]
        wx = owx[k]
        wb = owb[k]
        cqa = conj(qa)
        cqb = conj(qb)
        g_a = ga[k]
        g_b = gb[k]
        ra = g_a * cqa
        ra += g_b * cqb
        rb = g_b * qa
        rb -= g_a * qb
        rw = ra.real
        rx = ra.imag
        nv = hypot(rx, absv(rb))
        # 2 theta / |v| with theta = atan2(|v|, |w|) (shortest arc). atan2(n, w)/n
        # is accurate for any n > 0; n = 0 gives 0 * 0 = 0 = e as required.
        fac = np.arctan2(nv, absv(rw))
        fac /= np.maximum(nv, tiny)
        fac *= kab2
        fac = np.copysign(fac, rw, out=fac)
        ax = mul(fac, rx, out=oax[k])
        ax -= kat * wx
        ax += fx[k]
        abv = mul(fac, rb, out=oab[k])
        abv -= kat * wb
        abv += fb[k]
        if cb:
            Qk = np.stack([qa.real, qa.imag, qb.real, qb.imag], axis=1)
            Wk = np.stack([wx, wb.real, wb.imag], axis=1)
            ck = np.asarray(coupling(QuaternionState(Qk, Wk, _pair_to_quat(ga[k], gb[k])),
                                     Phase(k, p[:, k], u[:, k])), dtype=np.float64)
            if ck.shape != (B, 3) or not np.all(np.isfinite(ck)):
                raise ValueError(f"coupling must return a finite array of shape ({B}, 3), "
                                 f"got shape {ck.shape} at step {k}")
            Ct[:, k] = ck
            ax += ck[:, 0] * it2
            abv += (ck[:, 1] + 1j * ck[:, 2]) * it2
        if k == n - 1:
            break
        # exp(omega dt / 2) o Q, renormalised
        nw = hypot(wx, absv(wb))
        phi = nw * half_dt
        s = np.sin(phi)
        s /= np.maximum(nw, tiny)  # sin(|w| dt/2)/|w|; w = 0 gives s * w = 0
        ea.real = np.cos(phi)
        ea.imag = s * wx
        eb = s * wb
        na = ea * qa
        na -= eb * cqb
        nb = ea * qb
        nb += eb * cqa
        inv = hypot(absv(na), absv(nb))
        np.divide(na, inv, out=oqa[k + 1])
        np.divide(nb, inv, out=oqb[k + 1])
        np.add(wx, dt * ax, out=owx[k + 1])
        np.add(wb, dt * abv, out=owb[k + 1])
    Q = oq.view(np.float64).transpose(1, 0, 2)
    Qg = Qgc.view(np.float64).transpose(1, 0, 2)
    w = W4[:, :, 1:].transpose(1, 0, 2)
    dw = A4[:, :, 1:].transpose(1, 0, 2)
    return QuaternionTrajectory(t=t, Q=Q, omega=w, domega=dw, Qg=Qg,
                                p=p, u=u, f=f, C=Ct)

