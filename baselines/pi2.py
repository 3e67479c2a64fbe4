"""PI-BB and per-time-step PI2, written from the equations, with a relative-entropy temperature.

Notation: parameters ``theta`` (n,), K sampled perturbations ``eps_k`` (K, n), costs to
minimise.

* **Temperature.** The weights of the samples are ``P_k = exp(-S_k / eta) / Z``. ``eta``
  solves the relative-entropy (REPS) dual ``g(eta) = eta * kl_bound + eta * log(mean_k
  exp(-(S_k - min S) / eta)) - min S``, so that the reweighted distribution stays within
  ``kl_bound`` nats of the sampling one (Peters et al., REPS; the temperature rule of the
  PI2 variant Sutanto et al. use, arXiv 2007.00450).
* **PI-BB** (Stulp & Sigaud's black-box PI2): one total cost per sample,
  ``theta <- theta + sum_k P_k eps_k``.
* **Per-time-step PI2** (Theodorou et al., eqs. of the PI2 update): with per-step costs
  ``c_k(t)`` (K, T), the cost-to-go ``S_k(t) = sum_{t' >= t} c_k(t')``, per-step weights
  ``P_k(t)`` from ``S(:, t)``, the basis activation ``g_t`` (n,), the projection
  ``M_t = g_t g_t^T / (g_t^T g_t)``, the per-step update ``d_t = sum_k P_k(t) M_t eps_k``,
  and the time-averaged update ``d_j = sum_t (T - t) g_{t,j} d_{t,j} / sum_t (T - t)
  g_{t,j}`` (earlier steps, which influence more of the future, weigh more).
  ``projection=False`` drops ``M_t``: ``d_t = sum_k P_k(t) eps_k`` and ``d = sum_t (T - t)
  d_t / sum_t (T - t)`` over the steps where the parameters act (the weighted
  maximum-likelihood mean per step of Chebotar et al.'s PI2, which Sutanto et al.'s code
  runs).
* **Covariance adaptation** (:func:`pi2_time_update_cov`, PI2-CMA of Stulp & Sigaud with
  the damping of the authors' PI2): the per-step weighted maximum-likelihood covariance
  ``Sigma_t = sum_k P_k(t) (eps_k - d_t)(eps_k - d_t)^T``, averaged over the steps with the
  same ``(T - t)`` weights into ``Sigma_ML``. With a damping ``c > 0`` the new covariance
  is the old one scaled, ``Sigma' = m^(1/c) Sigma`` with ``m = trace(Sigma^-1 Sigma_ML) /
  n`` (it shrinks as the samples' weights concentrate, more slowly for a larger ``c``);
  ``c = 0`` takes ``Sigma_ML`` itself.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ["pi2_bb_update", "pi2_time_update", "pi2_time_update_cov", "reps_temperature",
           "reps_weights"]


def reps_temperature(costs: np.ndarray, kl_bound: float = 1.0) -> float:
    """Temperature ``eta`` of the REPS dual for one set of sample costs.

    Parameters
    ----------
    costs : ndarray, shape (K,)
        Costs (lower is better), finite.
    kl_bound : float
        Relative-entropy bound [nats], > 0.

    Returns
    -------
    float
        ``eta > 0`` (``inf`` if all costs are equal: uniform weights).
    """
    s = np.asarray(costs, dtype=np.float64)
    if s.ndim != 1 or s.size == 0 or not np.all(np.isfinite(s)):
        raise ValueError(f"costs.shape={s.shape} is out of range; allowed: (K >= 1,), finite")
    if not (math.isfinite(kl_bound) and kl_bound > 0):
        raise ValueError(f"kl_bound={kl_bound!r} is out of range; allowed: finite > 0")
    d = s - s.min()
    spread = float(d.max())
    if spread == 0.0:
        return math.inf

    def dual(log_eta: float) -> float:
        eta = math.exp(log_eta)
        z = -d / eta
        m = z.max()
        return eta * kl_bound + eta * (m + math.log(np.mean(np.exp(z - m))))

    lo, hi = math.log(spread * 1e-6), math.log(spread * 1e6)
    res = minimize_scalar(dual, bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-10, "maxiter": 500})
    return float(math.exp(res.x))


def reps_weights(costs: np.ndarray, kl_bound: float = 1.0) -> np.ndarray:
    """Normalised sample weights ``P_k`` (K,) at the REPS temperature."""
    s = np.asarray(costs, dtype=np.float64)
    eta = reps_temperature(s, kl_bound)
    if math.isinf(eta):
        return np.full(s.size, 1.0 / s.size)
    z = -(s - s.min()) / eta
    w = np.exp(z - z.max())
    return w / w.sum()


def pi2_bb_update(theta: np.ndarray, eps: np.ndarray, costs: np.ndarray, *,
                  kl_bound: float = 1.0) -> np.ndarray:
    """One PI-BB update: ``theta + sum_k P_k eps_k``.

    Parameters
    ----------
    theta : ndarray, shape (n,)
    eps : ndarray, shape (K, n)
        The perturbations the K samples ran with (``theta + eps_k``).
    costs : ndarray, shape (K,)
        Total cost of each sample.
    kl_bound : float
        See :func:`reps_temperature`.

    Returns
    -------
    ndarray, shape (n,)
    """
    theta = np.asarray(theta, dtype=np.float64)
    eps = np.asarray(eps, dtype=np.float64)
    if eps.ndim != 2 or eps.shape[1] != theta.size:
        raise ValueError(f"eps.shape={eps.shape} is out of range; allowed: (K, {theta.size})")
    p = reps_weights(costs, kl_bound)
    if p.size != eps.shape[0]:
        raise ValueError(f"costs has {p.size} entries; allowed: K={eps.shape[0]}")
    return theta + p @ eps


def pi2_time_update(theta: np.ndarray, eps: np.ndarray, step_costs: np.ndarray,
                    activations: np.ndarray, *, kl_bound: float = 1.0,
                    projection: bool = True) -> np.ndarray:
    """One per-time-step PI2 update of the mean (see the module docstring).

    Parameters
    ----------
    theta : ndarray, shape (n,)
    eps : ndarray, shape (K, n)
    step_costs : ndarray, shape (K, T)
        Immediate cost of every step of every sample.
    activations : ndarray, shape (T, n)
        Basis activation ``g_t`` of the parameters at each step (zero where the
        parameters have no effect, e.g. in an uncoupled primitive).
    kl_bound : float
        See :func:`reps_temperature`.
    projection : bool
        Project each step's update on ``g_t`` (Theodorou et al.'s ``M_t``); False takes
        the weighted mean of the samples at each step, as the authors' PI2 does.

    Returns
    -------
    ndarray, shape (n,)
        Parameters without any activation keep their value.
    """
    out, _ = _time_update(theta, None, eps, step_costs, activations, kl_bound=kl_bound,
                          projection=projection, cov_damping=0.0)
    return out


def pi2_time_update_cov(theta: np.ndarray, cov: np.ndarray, eps: np.ndarray,
                        step_costs: np.ndarray, activations: np.ndarray, *,
                        kl_bound: float = 1.0, projection: bool = False,
                        cov_damping: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """One per-time-step PI2 update of the mean and the exploration covariance.

    The mean is :func:`pi2_time_update`'s; the covariance is adapted as in the module
    docstring (the samples ``eps`` must have been drawn from ``N(0, cov)``).

    Parameters
    ----------
    theta : ndarray, shape (n,)
    cov : ndarray, shape (n, n)
        The covariance the perturbations were drawn with, symmetric positive definite.
    eps, step_costs, activations, kl_bound, projection
        As in :func:`pi2_time_update` (``projection`` defaults to the authors' False).
    cov_damping : float
        ``c`` >= 0: the new covariance is ``m^(1/c)`` times ``cov`` (the authors use 2);
        0 takes the weighted maximum-likelihood covariance itself (singular if K <= n).

    Returns
    -------
    (theta, cov) : tuple of ndarray, shapes (n,) and (n, n)
        A covariance without any active step is returned unchanged.

    Raises
    ------
    ValueError
        If a shape is wrong, ``cov`` is not symmetric positive definite, or
        ``cov_damping`` is negative or not finite.
    """
    out, new_cov = _time_update(theta, cov, eps, step_costs, activations, kl_bound=kl_bound,
                                projection=projection, cov_damping=cov_damping)
    assert new_cov is not None  # a covariance in, a covariance out
    return out, new_cov


def _time_update(theta: np.ndarray, cov: np.ndarray | None, eps: np.ndarray,
                 step_costs: np.ndarray, activations: np.ndarray, *, kl_bound: float,
                 projection: bool, cov_damping: float
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """The shared per-step loop of :func:`pi2_time_update` and :func:`pi2_time_update_cov`
    (``cov=None``: the mean only)."""
    theta = np.asarray(theta, dtype=np.float64)
    eps = np.asarray(eps, dtype=np.float64)
    c = np.asarray(step_costs, dtype=np.float64)
    g = np.asarray(activations, dtype=np.float64)
    if eps.ndim != 2:
        raise ValueError(f"eps.shape={eps.shape} is out of range; allowed: (K, n)")
    K, n = eps.shape
    if theta.shape != (n,) or c.ndim != 2 or c.shape[0] != K or g.shape != (c.shape[1], n):
        raise ValueError(f"shapes theta {theta.shape}, eps {eps.shape}, step_costs {c.shape}, "
                         f"activations {g.shape} are out of range; allowed: (n,), (K, n), "
                         "(K, T), (T, n)")
    if not isinstance(projection, bool):
        raise ValueError(f"projection={projection!r} is out of range; allowed: True, False")
    if cov is not None:
        cov = np.asarray(cov, dtype=np.float64)
        if cov.shape != (n, n) or not np.allclose(cov, cov.T) or \
                not np.all(np.linalg.eigvalsh(cov) > 0):
            raise ValueError(f"cov (shape {cov.shape}) is out of range; allowed: a symmetric "
                             f"positive definite ({n}, {n}) matrix")
        if not (math.isfinite(cov_damping) and cov_damping >= 0):
            raise ValueError(f"cov_damping={cov_damping!r} is out of range; allowed: finite "
                             ">= 0")
    T = c.shape[1]
    togo = np.cumsum(c[:, ::-1], axis=1)[:, ::-1]  # S_k(t)
    num = np.zeros(n)
    den = np.zeros(n)
    cov_num = np.zeros((n, n))
    cov_den = 0.0
    active = np.any(g != 0.0, axis=0)  # parameters that act at some step
    for t in range(T):
        gt = g[t]
        gg = float(gt @ gt)
        if gg == 0.0:
            continue
        p = reps_weights(togo[:, t], kl_bound)
        if projection:
            # M_t eps_k = g_t (g_t . eps_k) / (g_t . g_t), averaged with P_k(t)
            d_t = gt * float(p @ (eps @ gt)) / gg
            w = (T - t) * gt
        else:
            d_t = p @ eps
            w = np.full(n, float(T - t))
        num += w * d_t
        den += w
        if cov is not None:
            r = eps - d_t
            cov_num += (T - t) * (r.T * p) @ r
            cov_den += T - t
    out = theta.copy()
    on = (den > 0) & active
    out[on] += num[on] / den[on]
    if cov is None or cov_den == 0.0:
        return out, cov
    cov_ml = cov_num / cov_den
    if cov_damping > 0:
        mult = float(np.trace(np.linalg.solve(cov, cov_ml))) / n
        return out, mult ** (1.0 / cov_damping) * cov
    return out, 0.5 * (cov_ml + cov_ml.T)
