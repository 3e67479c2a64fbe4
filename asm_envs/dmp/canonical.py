"""Second-order canonical system and the phase basis shared by all DMPs and PMNNs.

The canonical system (eqs. 2ndOrderCanonicalSystemP1/P2)::

    tau du = a_u (b_u (0 - p) - u),   tau dp = u,   p(0) = 1, u(0) = 0

is linear and state-independent. With ``b_u = a_u / 4`` it is critically
damped and has the closed form ``p(t) = (1 + w t) exp(-w t)``,
``u(t) = tau dp/dt = -tau w^2 t exp(-w t)`` with ``w = a_u / (2 tau)``.
The phase is therefore evaluated *exactly* at the sample times (no
integration error, identical in rollout and target extraction).

Basis (eq. GaussianBasisFunction): ``psi_i(p) = exp(-h_i (p - c_i)^2)``.
Centres are equally spaced in time over ``[0, tau]``: ``c_i = p(t_i)`` with
``t_i = i tau / (N - 1)``. Because ``p`` depends only on ``t / tau`` the
centres do not depend on ``tau``. At ``t = tau`` the phase has decayed to
``p = (1 + a_u/2) exp(-a_u/2) ~ 5e-5`` (for a_u = 25), i.e. ``[0, tau]`` is
already the whole range where the phase moves, so spacing up to "p ~ 0"
and spacing over ``[0, tau]`` coincide. Widths come from the neighbour
spacing, ``h_i = 1 / (width_scale * (c_{i+1} - c_i))^2`` (the last centre
reuses its left neighbour's spacing).
"""

from __future__ import annotations

import numpy as np

from . import _accel
from ._validate import int_at_least, positive_float

__all__ = ["CanonicalSystem"]


class CanonicalSystem:
    """Critically damped 2nd-order canonical system with its Gaussian phase basis.

    Parameters
    ----------
    n_basis : int, default 25
        Number of basis functions N (>= 2).
    alpha_u : float, default 25
        Gain a_u, 1 (dimensionless).
    beta_u : float or None, default None
        Gain b_u; ``None`` means ``alpha_u / 4`` (critical damping). Only the
        critically damped system has the closed form used here, so other
        values are rejected.
    width_scale : float, default 0.55
        Basis width relative to the neighbour spacing (see module docstring).

    Attributes
    ----------
    centers : ndarray, shape (N,)
        Basis centres c_i in phase units, decreasing from 1.
    widths : ndarray, shape (N,)
        Basis precisions h_i (1 / phase^2).
    """

    def __init__(self, *, n_basis: int = 25, alpha_u: float = 25.0,
                 beta_u: float | None = None, width_scale: float = 0.55) -> None:
        self.n_basis = int_at_least("n_basis", n_basis, 2)
        self.alpha_u = positive_float("alpha_u", alpha_u)
        crit = self.alpha_u / 4.0
        if beta_u is not None and abs(float(beta_u) - crit) > 1e-12 * crit:
            raise ValueError(f"beta_u must equal alpha_u/4 = {crit!r} (critical damping, needed "
                             f"for the closed-form phase), got {beta_u!r}")
        self.beta_u = crit
        self.width_scale = positive_float("width_scale", width_scale)
        s = np.linspace(0.0, 1.0, self.n_basis)
        self.centers = self.phase_of_normalized_time(s)
        spacing = np.abs(np.diff(self.centers))
        spacing = np.concatenate([spacing, spacing[-1:]])
        self.widths = 1.0 / (self.width_scale * spacing) ** 2
        self.centers.setflags(write=False)
        self.widths.setflags(write=False)

    # ------------------------------------------------------------------ phase
    def phase_of_normalized_time(self, s: np.ndarray) -> np.ndarray:
        """Phase p at normalised time ``s = t / tau`` (dimensionless)."""
        ws = 0.5 * self.alpha_u * np.asarray(s, dtype=np.float64)
        return (1.0 + ws) * np.exp(-ws)

    def phase(self, t: np.ndarray | float, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact phase and phase velocity at times ``t``.

        Parameters
        ----------
        t : array_like
            Times since the start of the primitive, s (any shape, >= 0).
        tau : float
            Time constant, s (> 0); the movement duration.

        Returns
        -------
        p : ndarray
            Phase, dimensionless, 1 -> 0.
        u : ndarray
            Phase velocity ``u = tau dp/dt`` (dimensionless, <= 0), 0 -> 0.
        """
        tau = positive_float("tau", tau)
        w = 0.5 * self.alpha_u / tau
        wt = w * np.asarray(t, dtype=np.float64)
        e = np.exp(-wt)
        return (1.0 + wt) * e, -tau * w * wt * e

    def rollout(self, n_steps: int, dt: float, tau: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Phase trajectory on the grid ``t_k = k dt``, k = 0..n_steps-1.

        Returns
        -------
        t, p, u : ndarray, shape (n_steps,)
            Time (s), phase and phase velocity (see :meth:`phase`).
        """
        n_steps = int_at_least("n_steps", n_steps, 1)
        dt = positive_float("dt", dt)
        t = np.arange(n_steps, dtype=np.float64) * dt
        p, u = self.phase(t, tau)
        return t, p, u

    # ------------------------------------------------------------------ basis
    def basis(self, p: np.ndarray) -> np.ndarray:
        """Gaussian basis psi_i(p) (eq. GaussianBasisFunction), shape (..., N)."""
        d = np.asarray(p, dtype=np.float64)[..., None] - self.centers
        return np.exp(-self.widths * d * d)

    def _clamped_basis(self, p: np.ndarray) -> np.ndarray:
        """Basis with exponents clamped at -80, for *normalised* use only.

        With neighbour-spacing widths the dominant kernel at any p in [0, 1]
        is >= exp(-9), so a kernel below exp(-80) ~ 2e-35 changes a
        normalised value by < 1e-30 relative: nothing at float64 precision.
        The clamp matters for speed: np.exp takes a ~4x slower underflow
        path for the huge negative exponents of the narrow late kernels.
        """
        x = np.asarray(p, dtype=np.float64)[..., None] - self.centers
        np.multiply(x, x, out=x)
        np.multiply(x, -self.widths, out=x)
        np.maximum(x, -80.0, out=x)
        return np.exp(x, out=x)

    def normalized_basis(self, p: np.ndarray) -> np.ndarray:
        """``psi_i(p) / sum_j psi_j(p)``, shape (..., N).

        With neighbour-spacing widths the nearest centre is never further than
        one spacing from any p in [0, 1], so the denominator cannot underflow.
        """
        psi = self._clamped_basis(p)
        return psi / psi.sum(axis=-1, keepdims=True)

    def phase_kernels(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Phase-modulation kernels G_i(p, u) (eq. CouplingTermPhaseModulator).

        ``G_i = psi_i(p) / sum_j psi_j(p) * u``; identically 0 where u = 0,
        which is what guarantees PMNN coupling terms vanish at convergence.

        Parameters
        ----------
        p, u : array_like
            Phase and phase velocity, broadcastable to a common shape S.

        Returns
        -------
        ndarray, shape S + (N,)
        """
        p, u = np.broadcast_arrays(np.asarray(p, dtype=np.float64),
                                   np.asarray(u, dtype=np.float64))
        return self.normalized_basis(p) * u[..., None]

    def forcing(self, p: np.ndarray, u: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """Forcing term f (eq. DMPForcingTerm) for weights of shape (N, D).

        Normalises after the weight product, which saves a pass over the
        (samples x N) basis matrix compared with normalising the basis first.

        Returns
        -------
        ndarray, shape p.shape + (D,)
        """
        u = np.asarray(u, dtype=np.float64)
        if _accel.enabled() and np.ndim(p) == 1 and u.shape == np.shape(p):
            return _accel.forcing_rows(p, u, self.centers, self.widths, weights)
        psi = self._clamped_basis(p)
        num = psi @ weights
        return num * (u / psi.sum(axis=-1))[..., None]

    def __repr__(self) -> str:
        return (f"CanonicalSystem(n_basis={self.n_basis}, alpha_u={self.alpha_u}, "
                f"width_scale={self.width_scale})")
