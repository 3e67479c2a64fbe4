"""Phase-kernel modulation, eq. CouplingTermPhaseModulator.

``G_i(p, u) = psi_i(p) / sum_j psi_j(p) * u`` with the Gaussian basis
``psi_i(p) = exp(-h_i (p - c_i)^2)`` (eq. GaussianBasisFunction). The paper
uses the same N = 25 kernels, with the same centres, in the DMPs and in the
PMNNs, so by default the centres and widths come from the DMP core
(``asm_envs.dmp.CanonicalSystem``).

Numerics: ``psi_i / sum_j psi_j`` is evaluated as a softmax of the log-kernels
``-h_i (p - c_i)^2``. That is the same quantity, but it cannot produce 0/0
when every kernel underflows (p far outside the centres); there it tends to
the nearest kernel instead of NaN. ``G`` is a finite vector times ``u``, so
``u == 0`` gives ``G == 0`` exactly, which is what makes the PMNN output
vanish at the start and end of a primitive.
"""

from __future__ import annotations

import numpy as np
import torch

__all__ = [
    "PhaseKernelLayer",
    "check_kernels",
    "default_kernels",
    "phase_kernels",
    "phase_kernels_np",
    "resolve_kernels",
]


def default_kernels(n_phase: int) -> tuple[np.ndarray, np.ndarray]:
    """Centres and widths of the DMP's own basis, ``CanonicalSystem(n_basis=n_phase)``.

    Imported lazily: ``asm_envs`` must stay importable without torch, and
    ``import feedback_models`` should not pay for the DMP import (scipy.signal and
    numba, about 2 s cold) unless the default kernels are actually needed.

    Parameters
    ----------
    n_phase : int
        Number of phase kernels N.

    Returns
    -------
    centers, widths : ndarray, shape (N,)
        ``c_i`` and ``h_i`` of eq. GaussianBasisFunction, float64 copies.

    Raises
    ------
    ImportError
        If ``asm_envs.dmp.CanonicalSystem`` is not available; pass
        ``centers=`` and ``widths=`` explicitly in that case.
    """
    try:
        from asm_envs.dmp import CanonicalSystem
    except ImportError as exc:  # the DMP core is a separate module of the project
        raise ImportError(
            "default phase kernels need asm_envs.dmp.CanonicalSystem, which could not be "
            "imported; pass centers= and widths= explicitly"
        ) from exc
    cs = CanonicalSystem(n_basis=n_phase)
    centers = np.array(cs.centers, dtype=np.float64)
    widths = np.array(cs.widths, dtype=np.float64)
    return check_kernels(centers, widths, n_phase=n_phase)


def check_kernels(
    centers: np.ndarray, widths: np.ndarray, n_phase: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Validate kernel centres and widths.

    Parameters
    ----------
    centers, widths : array_like, shape (N,)
        ``c_i`` and ``h_i``; widths must be positive, both finite.
    n_phase : int, optional
        Expected N.

    Returns
    -------
    centers, widths : ndarray, shape (N,)
        float64 copies.

    Raises
    ------
    ValueError
        Naming ``centers`` or ``widths`` and what is wrong.
    """
    c = np.array(centers, dtype=np.float64)
    h = np.array(widths, dtype=np.float64)
    if c.ndim != 1 or c.size == 0:
        raise ValueError(f"centers: expected a non-empty 1-D array, got shape {c.shape}")
    if h.shape != c.shape:
        raise ValueError(f"widths: expected shape {c.shape} like centers, got {h.shape}")
    if n_phase is not None and c.size != n_phase:
        raise ValueError(f"centers: expected n_phase={n_phase} kernels, got {c.size}")
    if not np.all(np.isfinite(c)):
        raise ValueError("centers: must be finite")
    if not (np.all(np.isfinite(h)) and np.all(h > 0)):
        raise ValueError(f"widths: must be finite and > 0, got min {h.min()!r}")
    return c, h


def resolve_kernels(
    centers: np.ndarray | None, widths: np.ndarray | None, n_phase: int
) -> tuple[np.ndarray, np.ndarray]:
    """The kernels a model uses: the DMP's own by default, else the given ones, checked.

    The one place that implements "centres and widths: give both or neither" for every
    phase-modulated model (PMNN, the RBF families, :class:`PhaseKernelLayer`).

    Parameters
    ----------
    centers, widths : array_like, shape (n_phase,), or None
        ``c_i`` and ``h_i``; both None selects :func:`default_kernels`.
    n_phase : int
        Number of kernels N.

    Returns
    -------
    centers, widths : ndarray, shape (N,)
        float64 copies.

    Raises
    ------
    ValueError
        If exactly one of them is given, or they fail :func:`check_kernels`.
    """
    if centers is None and widths is None:
        return default_kernels(n_phase)
    if centers is None or widths is None:
        raise ValueError("centers, widths: give both or neither")
    return check_kernels(centers, widths, n_phase=n_phase)


def phase_kernels(
    p: torch.Tensor, u: torch.Tensor, centers: torch.Tensor, widths: torch.Tensor
) -> torch.Tensor:
    """Phase-kernel modulation vector G, eq. CouplingTermPhaseModulator (torch).

    Parameters
    ----------
    p, u : Tensor, shape (...)
        Phase variable and phase velocity (eq. 2ndOrderCanonicalSystemP1/P2).
    centers, widths : Tensor, shape (N,)
        Kernel centres ``c_i`` and widths ``h_i``.

    Returns
    -------
    Tensor, shape (..., N)
        ``G_i = psi_i(p) / sum_j psi_j(p) * u``; differentiable, in the
        dtype of ``p``.
    """
    logits = -widths * (p.unsqueeze(-1) - centers) ** 2
    return torch.softmax(logits, dim=-1) * u.unsqueeze(-1)


def phase_kernels_np(
    p: np.ndarray | float, u: np.ndarray | float, centers: np.ndarray, widths: np.ndarray
) -> np.ndarray:
    """NumPy twin of :func:`phase_kernels` (float64), used on the fast inference path.

    Parameters
    ----------
    p, u : float or ndarray, shape (...)
    centers, widths : ndarray, shape (N,)

    Returns
    -------
    ndarray, shape (..., N)
    """
    p = np.asarray(p, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    logits = -widths * (p[..., None] - centers) ** 2
    # Shift by the max before exp: the ratio is unchanged and cannot overflow/underflow to 0/0.
    e = np.exp(logits - logits.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True) * u[..., None]


class PhaseKernelLayer(torch.nn.Module):
    """Torch layer computing G(p, u) with fixed (non-trainable) kernels.

    The centres and widths are buffers, not parameters: the paper fixes them
    to the DMP's basis so that the PMNN's phase nodes line up with the
    forcing-term kernels.

    Parameters
    ----------
    centers, widths : array_like, shape (N,), optional
        Default: the DMP's own kernels, :func:`default_kernels` ``(n_phase)``.
    n_phase : int
        N, used only when the kernels are defaulted or to check them.
    """

    centers: torch.Tensor  # registered buffers, (N,)
    widths: torch.Tensor

    def __init__(
        self,
        centers: np.ndarray | None = None,
        widths: np.ndarray | None = None,
        n_phase: int = 25,
    ) -> None:
        super().__init__()
        c, h = resolve_kernels(centers, widths, n_phase)
        self.register_buffer("centers", torch.from_numpy(c))
        self.register_buffer("widths", torch.from_numpy(h))

    def forward(self, p: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """Return G, shape ``p.shape + (N,)``, in the dtype of ``p``."""
        return phase_kernels(p, u, self.centers.to(p.dtype), self.widths.to(p.dtype))
