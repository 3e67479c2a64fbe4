"""The calibration figure: the real trial beside the simulated demos, and the pattern bars.

Rows of :func:`plot_calibration`: top, ``dS`` of the :data:`N_PLOTTED` strongest
electrodes over primitives 2-3, the real trial against one simulated demo at its tilt;
middle, the cumulative PCA variance against the number of components per primitive 2 and
3, real against the pooled simulated demos and one simulated demo; then one row per real
trial (and per negative simulated tilt with a real trial at its magnitude): the
38-electrode mean-``dS`` pattern of primitives 2 and 3, real against simulated, as bars
labelled by channel name (:func:`plot_pattern`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_path
from asm_envs.calibration.dataset_stats import cumulative_variance

__all__ = ["N_PLOTTED", "plot_calibration", "plot_pattern"]

#: Strongest electrodes drawn per panel of the top row.
N_PLOTTED = 4


def _power_order(parts: list[np.ndarray]) -> np.ndarray:
    """Channels by decreasing power ``sum dS^2`` over the given arrays."""
    return np.argsort(-sum(np.sum(x**2, axis=0) for x in parts))


def plot_pattern(ax: Any, names: tuple[str, ...], real: np.ndarray, sim: np.ndarray | None,
                 title: str, sim_label: str) -> None:
    """Bars of the mean-dS pattern per electrode, real beside simulated (both in ``names``'
    order) [counts]."""
    x = np.arange(len(names))
    width = 0.42 if sim is not None else 0.8
    ax.bar(x - (width / 2 if sim is not None else 0.0), real, width, color="k",
           label="real")
    if sim is not None:
        ax.bar(x + width / 2, sim, width, color="tab:blue", label=sim_label)
    else:
        ax.text(0.5, 0.92, "no simulated demos at this tilt", transform=ax.transAxes,
                ha="center", va="top", color="tab:red", fontsize=9)
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=90, fontsize=6)
    ax.set_xlim(-0.7, len(names) - 0.3)
    ax.set_ylabel("mean dS [counts]")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="best")


def plot_calibration(path: Path, real: Any, sim_one: Any, sim_all: list[Any],
                     real_names: tuple[str, ...], sim_names: tuple[str, ...],
                     sim_label: str, patterns: Sequence[Mapping[str, Any]] = ()) -> None:
    """Write the calibration figure (see the module docstring) atomically as a PNG.

    Parameters
    ----------
    path : Path
        The PNG to write.
    real, sim_one : TactileRecording
        The real trial and one simulated demo at its tilt (``dS`` per primitive [counts]).
    sim_all : list of TactileRecording
        Every simulated demo (the pooled PCA spectrum).
    real_names, sim_names : tuple of str
        Channel names of the real and simulated recordings, in their orders.
    sim_label : str
        Title of the simulated demo's panel.
    patterns : sequence of mapping
        One entry per bar row: ``title``, ``names`` (the real trial's channel order),
        ``sim_label`` and ``primitives``, a mapping of primitive 2 and 3 to ``(real,
        simulated)`` mean-dS patterns (38,) [counts] in that order (simulated None without
        demos at the trial's tilt).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    n_rows = 2 + len(patterns)
    fig, axes = plt.subplots(n_rows, 2, figsize=(12, 7.5 + 3.6 * len(patterns)),
                             constrained_layout=True, squeeze=False)
    for ax, rec, names, title in ((axes[0, 0], real, real_names, "real trial (+2.5 deg)"),
                                  (axes[0, 1], sim_one, sim_names, sim_label)):
        x = np.concatenate([rec.dS[2], rec.dS[3]])
        t = np.arange(len(x)) / 100.0
        for c in _power_order([rec.dS[2], rec.dS[3]])[:N_PLOTTED]:
            ax.plot(t, x[:, c], lw=1.0, label=names[c])
        ax.axvline(len(rec.dS[2]) / 100.0, color="k", ls=":", lw=0.8)
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set_title(f"{title}: dS of the {N_PLOTTED} strongest electrodes")
        ax.set_xlabel("time since the start of primitive 2 [s] (dotted: primitive 3)")
        ax.set_ylabel("dS [counts]")
        ax.legend(fontsize=8, loc="best")
    for ax, prim in zip(axes[1], (2, 3), strict=True):
        curves = (("real trial (one demo)", real.dS[prim], "k", "-"),
                  (f"simulated, pooled ({len(sim_all)} demos)",
                   np.concatenate([r.dS[prim] for r in sim_all]), "tab:blue", "-"),
                  ("simulated, one demo", sim_one.dS[prim], "tab:blue", "--"))
        for label, x, color, ls in curves:
            cum = cumulative_variance(x)
            ax.plot(np.arange(1, len(cum) + 1), cum, color=color, ls=ls, marker=".",
                    label=label)
        ax.axhline(0.99, color="tab:red", lw=0.8, ls=":", label="99 %")
        ax.set_xlim(0.5, 20.5)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("principal components")
        ax.set_ylabel("cumulative variance share")
        ax.set_title(f"primitive {prim}: PCA spectrum of dS")
        ax.legend(fontsize=8, loc="lower right")
    for row, pat in zip(axes[2:], patterns, strict=True):
        for ax, prim in zip(row, (2, 3), strict=True):
            r, sm = pat["primitives"][prim]
            plot_pattern(ax, pat["names"], r, sm,
                         f"{pat['title']}, primitive {prim}: mean dS per electrode",
                         pat["sim_label"])
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
