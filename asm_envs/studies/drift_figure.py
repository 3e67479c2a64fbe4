"""The drift study's figure: each variant's drift per quantity, on a log scale."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["FIGURE_FILE", "plot_drift"]

#: The figure's file name, in the output directory.
FIGURE_FILE = "drift.png"


def plot_drift(out: str | os.PathLike[str], doc: dict[str, Any]) -> str:
    """Bar chart of each variant's drift per quantity (log scale; needs matplotlib).

    Parameters
    ----------
    out : path-like
        The output directory; the figure is ``out/drift.png``.
    doc : dict
        The study's results (``drift``, ``shipped_skill_vs_host``, ``sensitivity``).

    Returns
    -------
    str
        The figure's path. Bit-identical results are drawn at 1e-16; the gain changes
        are hatched.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [("demo", "position_mm", "demo pos [mm]"), ("demo", "tactile_counts", "demo counts"),
            ("skill", "position_mm", "skill pos [mm]"),
            ("skill", "expected_tactile_counts", "S_expected [counts]"),
            ("episode_oracle", "misalignment_deg", "oracle mis [deg]"),
            ("episode_kernel_weights", "paint_fraction", "kernel-w paint")]
    rows = {n: d for n, d in doc["drift"].items() if n != "host"}
    if doc.get("shipped_skill_vs_host"):
        rows["shipped file"] = {"skill": doc["shipped_skill_vs_host"]}
    rows.update(doc.get("sensitivity", {}))
    names = list(rows)
    fig, ax = plt.subplots(figsize=(11, 4.8))
    width = 0.8 / max(1, len(names))
    x = np.arange(len(keys))
    for i, n in enumerate(names):
        vals = [rows[n].get(g, {}).get(k, np.nan) for g, k, _ in keys]
        vals = [max(float(v), 1e-16) if v is not None and np.isfinite(v) else np.nan
                for v in vals]
        ax.bar(x + i * width, vals, width, label=n,
               hatch="//" if n in doc.get("sensitivity", {}) else None)
    ax.set_yscale("log")
    ax.set_xticks(x + width * (len(names) - 1) / 2, [lbl for _, _, lbl in keys], rotation=15)
    ax.set_ylabel("max |difference| from host (1e-16 = bit-identical)")
    ax.set_title("Drift of the same seeded runs under other-machine switches")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(out) / FIGURE_FILE
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)
