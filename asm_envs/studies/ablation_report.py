"""The ablation's report: its Markdown tables and its figure of the mean-dS patterns."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.calibration import SIM_CHANNEL_NAMES
from asm_envs.calibration.pattern import mean_ds_pattern
from asm_envs.studies.ablation_measure import real_at
from asm_envs.studies.ablation_rows import ROWS_BY_GEOMETRY

__all__ = ["format_table", "plot"]


def format_table(doc: dict[str, Any]) -> str:
    """The ablation's tables as Markdown (``table.md``, also printed).

    One line per row, tilt and primitive (RF6's mean and whether it rises, the strongest
    electrode, RF6's share, the RMS of ``dS`` against the real trial's, the cosine with
    the real pattern); the channels that carry the tilt's sign; the pinned channels.

    Parameters
    ----------
    doc : dict
        The run's results (:func:`asm_envs.studies.ablate.ablate`): ``geometry``,
        ``real_rms`` and ``rows``.
    """
    rows = ROWS_BY_GEOMETRY[doc["geometry"]]
    head = ("| row | switched off | tilt [deg] | prim | RF6 mean [counts] | strongest | "
            "RF6 share | RMS [counts] (real) | cosine with real |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for row, res in doc["rows"].items():
        for tilt, per in res.items():
            if tilt == "sign_carriers":
                continue
            for p, s in per.items():
                if p == "pinned":
                    continue
                rr = doc["real_rms"].get(tilt, {}).get(p)
                real = "-" if rr is None else f"{rr:.1f}"
                cos = "-" if s["cosine"] is None else f"{s['cosine']:+.2f}" + (
                    "" if s["cosine_against"] == "same tilt" else " (vs +|tilt|)")
                rises = "rises" if s["rf6_rises"] else "falls"
                lines.append(
                    f"| {rows[row][0]} | {rows[row][1]} | {tilt} | {p} | {s['rf6']:+.0f} "
                    f"({rises}) | {s['strongest']} {s['strongest_mean']:+.0f} | "
                    f"{s['rf6_share']:.2f} | {s['rms']:.1f} ({real}) | {cos} |")
    lines += ["", "Channels carrying the tilt's sign: the largest odd parts (m(+t) - m(-t)) / 2 "
              "of the mean dS, each with its even part (m(+t) + m(-t)) / 2 [counts]", "",
              "| row | tilt pair | prim | odd (even) |", "|---|---|---|---|"]
    for row, res in doc["rows"].items():
        for t, per in res["sign_carriers"].items():
            for p, top in per.items():
                cells = ", ".join(f"{n} {o:+.0f} ({e:+.0f})" for n, o, e in top)
                lines.append(f"| {rows[row][0]} | +-{t} | {p} | {cells} |")
    lines += ["", "| row | tilt [deg] | channels pinned > 10 % / > 90 % of primitives 2-3 "
              "| largest pinned fraction |", "|---|---|---|---|"]
    for row, res in doc["rows"].items():
        for tilt, per in res.items():
            if tilt == "sign_carriers":
                continue
            pn = per["pinned"]
            lines.append(f"| {rows[row][0]} | {tilt} | {pn['n_over_0.1']} / {pn['n_over_0.9']} "
                         f"| {pn['max']:.2f} |")
    return "\n".join(lines)


def plot(out: Path, doc: dict[str, Any], real: dict[float, dict[str, Any]]) -> str:
    """Write ``out/ablation.png``: the mean-dS patterns per electrode at every tilt.

    One row of panels per tilt, one panel per primitive 2 and 3: the real trial (at the
    tilt's magnitude, :func:`~asm_envs.studies.ablation_measure.real_at`) against the base
    row and the earlier calibration's row (``issue21`` for the robot geometry, ``issue10``
    for -v1), where they were run [counts].

    Parameters
    ----------
    out : Path
        Output directory.
    doc : dict
        The run's results (:func:`asm_envs.studies.ablate.ablate`).
    real : dict
        :func:`~asm_envs.studies.ablation_measure.real_patterns`.

    Returns
    -------
    str
        The PNG's path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tilts = [t for t in doc["rows"][next(iter(doc["rows"]))] if t != "sign_carriers"]
    rows = ROWS_BY_GEOMETRY[doc["geometry"]]
    other = "issue21" if doc["geometry"] == "robot" else "issue10"
    fig, axes = plt.subplots(len(tilts), 2, figsize=(14, 3.0 * len(tilts)), squeeze=False)
    x = np.arange(len(SIM_CHANNEL_NAMES))
    for i, tilt in enumerate(tilts):
        ref, how = real_at(real, float(tilt))
        for j, p in enumerate((2, 3)):
            ax = axes[i][j]
            if ref is not None:
                label = "real" + ("" if how == "same tilt" else f" (at {ref:+g} deg)")
                ax.bar(x - 0.27, mean_ds_pattern(real[ref]["dS"][p]), 0.27, label=label,
                       color="k")
            for k, (row, color) in enumerate((("base", "tab:red"), (other, "tab:blue"))):
                if row in doc["rows"]:
                    sim = doc["rows"][row][tilt][str(p)]["pattern"]
                    ax.bar(x + 0.27 * k, sim, 0.27, label=rows[row][0], color=color)
            ax.set_title(f"{float(tilt):+g} deg, primitive {p}: mean dS per electrode")
            ax.set_xticks(x, SIM_CHANNEL_NAMES, rotation=90, fontsize=6)
            ax.axhline(0, color="0.6", lw=0.5)
            ax.set_ylabel("counts")
            ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / "ablation.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return str(path)
