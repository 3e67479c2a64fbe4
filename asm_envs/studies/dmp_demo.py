"""Fit position + quaternion DMPs to a synthetic scraping-like demo and measure the errors.

The demo: the hand goes down 87 mm, then strokes 65 mm along y, while the tool rotates by
a few degrees. One position DMP (3-D) and one quaternion DMP are fitted to the whole
motion and rolled out. ``asm-envs dmp-demo`` calls :func:`run_dmp_demo`, prints
:func:`format_dmp_demo` and draws :func:`plot_dmp_demo`.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_path, atomic_write_json
from asm_envs.dmp import (
    DMP,
    QuaternionDMP,
    quat_angle,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_to_rotvec,
)

__all__ = ["RESULTS_VERSION", "DMPDemoFit", "format_dmp_demo", "plot_dmp_demo",
           "run_dmp_demo", "scraping_demo"]

RESULTS_VERSION = 1


def scraping_demo(dt: float = 1 / 300, duration: float = 6.0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (T,) [s], positions (T, 3) [m] and quaternions (T, 4): down 87 mm, then 65 mm
    along y.

    Parameters
    ----------
    dt : float
        Sample period [s].
    duration : float
        Length of the demo [s].
    """
    t = np.arange(int(round(duration / dt)) + 1) * dt

    def mj(t0: float, t1: float) -> np.ndarray:
        s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        return 10 * s**3 - 15 * s**4 + 6 * s**5

    down = mj(0.2, 2.6)
    stroke = mj(2.8, 5.8)
    y = np.stack([0.002 * np.sin(np.pi * stroke), 0.065 * stroke, 0.30 - 0.087 * down], axis=1)
    rv = np.radians(np.stack([4.0 * down - 3.0 * stroke, 1.5 * down, 0.5 * stroke], axis=1))
    q0 = quat_from_rotvec(np.array([np.pi, 0.0, 0.0]))  # tool pointing down
    return t, y, quat_mul(quat_from_rotvec(rv), q0)


@dataclass(frozen=True)
class DMPDemoFit:
    """The demo, its DMP reproduction and the error summary.

    Attributes
    ----------
    t, y, q : ndarray
        The demo: times (T,) [s], positions (T, 3) [m], quaternions (T, 4).
    y_dmp, q_dmp : ndarray
        The DMPs' rollouts, same shapes.
    results : dict
        ``results.json``: errors in mm and deg, the fit + rollout time [s].
    """

    t: np.ndarray
    y: np.ndarray
    q: np.ndarray
    y_dmp: np.ndarray
    q_dmp: np.ndarray
    results: dict[str, Any]


def run_dmp_demo(out: str | os.PathLike[str], *, dt: float = 1 / 300,
                 n_basis: int = 25) -> DMPDemoFit:
    """Fit and roll out the DMPs on :func:`scraping_demo`; write ``out/results.json``.

    Parameters
    ----------
    out : path-like
        Output directory (created).
    dt : float
        Sample period [s].
    n_basis : int
        Basis functions per DMP.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    t, y, q = scraping_demo(dt)
    pos = DMP(3, n_basis=n_basis).fit(y, dt)
    rot = QuaternionDMP(n_basis=n_basis).fit(q, dt)
    rp = pos.rollout(len(t), dt)
    rq = rot.rollout(len(t), dt)
    elapsed = time.perf_counter() - t0

    pos_rmse_mm = float(np.sqrt(np.mean(np.sum((rp.y - y) ** 2, axis=1)))) * 1e3
    rot_err = np.degrees(quat_angle(rq.Q, q))
    res = {
        "version": RESULTS_VERSION,
        "samples": int(len(t)), "dt_s": dt, "n_basis": n_basis,
        "position_rmse_mm": pos_rmse_mm,
        "position_rmse_percent_of_range": (100 * np.sqrt(np.mean((rp.y - y) ** 2, axis=0))
                                           / np.maximum(np.ptp(y, axis=0), 1e-12)).tolist(),
        "orientation_rmse_deg": float(np.sqrt(np.mean(rot_err**2))),
        "orientation_max_err_deg": float(rot_err.max()),
        "position_goal_error_mm": float(np.linalg.norm(rp.y[-1] - y[-1]) * 1e3),
        "orientation_goal_error_deg": float(rot_err[-1]),
        "fit_and_rollout_s": elapsed,
    }
    atomic_write_json(out / "results.json", res)
    return DMPDemoFit(t, y, q, rp.y, rq.Q, res)


def format_dmp_demo(res: dict[str, Any]) -> str:
    """The errors and the time of :func:`run_dmp_demo`'s results, one line each."""
    return "\n".join([
        f"position RMSE        {res['position_rmse_mm']:.4f} mm",
        f"orientation error    RMSE {res['orientation_rmse_deg']:.4f} deg, "
        f"max {res['orientation_max_err_deg']:.4f} deg",
        f"goal error           {res['position_goal_error_mm']:.4f} mm, "
        f"{res['orientation_goal_error_deg']:.4f} deg",
        f"fit + rollout        {res['fit_and_rollout_s'] * 1e3:.1f} ms",
    ])


def plot_dmp_demo(fit: DMPDemoFit, path: str | os.PathLike[str]) -> Path:
    """Demo against DMP: positions [mm] and rotation from the start [deg], atomically.

    Parameters
    ----------
    fit : DMPDemoFit
        :func:`run_dmp_demo`'s result.
    path : path-like
        The PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, y, q, res = fit.t, fit.y, fit.q, fit.results
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, lab in enumerate("xyz"):
        axes[0].plot(t, y[:, i] * 1e3, f"C{i}-", lw=2, alpha=0.5, label=f"demo {lab}")
        axes[0].plot(t, fit.y_dmp[:, i] * 1e3, f"C{i}--", label=f"DMP {lab}")
    axes[0].set_ylabel("position [mm]")
    axes[0].legend(ncol=2, fontsize=8)
    # orientation relative to the start as a world-frame rotation vector
    rv_demo = np.degrees(quat_to_rotvec(quat_mul(q, quat_conj(q[:1]))))
    rv_dmp = np.degrees(quat_to_rotvec(quat_mul(fit.q_dmp, quat_conj(q[:1]))))
    for i, lab in enumerate("xyz"):
        axes[1].plot(t, rv_demo[:, i], f"C{i}-", lw=2, alpha=0.5, label=f"demo {lab}")
        axes[1].plot(t, rv_dmp[:, i], f"C{i}--", label=f"DMP {lab}")
    axes[1].set_ylabel("rotation from start [deg]")
    axes[1].set_xlabel("time [s]")
    axes[1].legend(ncol=3, fontsize=8)
    fig.suptitle(f"scraping-like demo: pos RMSE {res['position_rmse_mm']:.3f} mm, "
                 f"ori max err {res['orientation_max_err_deg']:.3f} deg")
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path
