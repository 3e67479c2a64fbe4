"""Figures of the speed benchmarks: the DMP speed-ups and the simulator's cost against slip.

matplotlib (the ``viz`` extra) is imported inside each function, with the Agg backend.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from asm_envs.atomic import atomic_path
from asm_envs.studies.dmp_speed import speedup_rows

__all__ = ["plot_cost_vs_slip", "plot_dmp_speedups"]


def plot_dmp_speedups(res: dict[str, Any], path: str | os.PathLike[str]) -> Path | None:
    """Bar chart of the speed-ups over movement-primitives, log scale, written atomically.

    Parameters
    ----------
    res : dict
        :func:`asm_envs.studies.dmp_speed.dmp_speed_results`.
    path : path-like
        The PNG to write.

    Returns
    -------
    Path or None
        ``path``, or None when matplotlib is not installed (nothing is drawn).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    rows = speedup_rows(res)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    names = ["fit", "rollout", "batch/traj\n(distinct tau)", "batch/traj\n(shared tau)"]
    sp = [b / a for _, a, b in rows]
    ax.bar(names, sp, color=["C0", "C1", "C2", "C3"])
    for x, v in enumerate(sp):
        ax.text(x, v, f"{v:.0f}x", ha="center", va="bottom")
    ax.set_yscale("log")
    ax.set_ylim(bottom=1.0)  # bars start at parity (1x)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylabel("speedup vs movement-primitives")
    ax.set_title("asm_envs.dmp vs movement_primitives CartesianDMP")
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    return path


def plot_cost_vs_slip(results: dict[str, dict[str, Any]], path: str | os.PathLike[str]
                      ) -> Path:
    """Scatter of real-time factor against grasp slip, one point per physics variant.

    Parameters
    ----------
    results : dict
        Variant name -> :func:`asm_envs.studies.sim_cost.run_variant`'s record; a variant
        that is not a model (``"model": False``, no meaningful slip) is a level line.
    path : path-like
        The PNG to write.

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name, r in results.items():
        if r["model"]:
            ax.scatter(r["slip_mm"], r["rtf"], s=50)
            ax.annotate(name, (r["slip_mm"], r["rtf"]), textcoords="offset points",
                        xytext=(5, 4), fontsize=8)
    xmin, xmax = ax.get_xlim()
    for name, r in results.items():
        if not r["model"]:  # no meaningful slip: a level, not a point
            ax.axhline(r["rtf"], color="tab:gray", ls=":", lw=1.2)
            ax.text(xmin, r["rtf"] + 0.5, f" {name}: cost bound, not a model", fontsize=8,
                    va="bottom", color="tab:gray")
    ax.axhline(60.0, color="k", ls="--", lw=0.8)
    ax.text(xmin, 60.5, " target RTF 60", fontsize=8, va="bottom")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(0.0, 66.0)
    ax.set_xlabel("max tool slip in the grasp [mm]")
    ax.set_ylabel("real-time factor (median)")
    ax.set_title(f"Speed vs grasp slip, {len(results)} physics variants")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
