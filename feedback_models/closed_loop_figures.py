"""The closed-loop trace figures, in the layout of the paper's robot figure.

:func:`plot_traces` draws one PNG per board tilt: the roll coupling term on top and one
electrode's deviation below (:data:`asm_envs.evaluation.TRACE_ELECTRODE`), with the
demos of that tilt, their mean +- 1 std, and each evaluated policy's unroll (nominal,
adapted, oracle). ``asm-envs closed-loop`` and ``asm-envs demo`` write them; matplotlib
(the ``viz`` extra) is imported when it draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.datasets.hdf5 import ROLL_AXIS, load_dataset
from asm_envs.evaluation import TRACE_ELECTRODE, EpisodeRecord

__all__ = ["POLICY_COLORS", "plot_traces"]

#: Each policy's colour in the trace figures (the side-by-side video uses the same).
POLICY_COLORS: dict[str, str] = {"nominal": "tab:green", "pmnn": "tab:red",
                                 "ffnn": "tab:purple", "oracle": "tab:gray"}


def _demo_traces(dataset_path: Path | None) -> list[tuple[Any, ...]]:
    """Per demo of the dataset: its tilt [deg], time [s], roll coupling term [rad] and
    electrode deviation [counts] over primitives 2 and 3 (none without a dataset)."""
    demos: list[tuple[Any, ...]] = []
    if dataset_path is not None:
        for d in load_dataset(dataset_path).demos:
            p2, p3 = d.primitives[2], d.primitives[3]
            t = np.concatenate([p2.t, p3.t + p2.t[-1] + 0.01])
            c = np.concatenate([p2.C_target[:, ROLL_AXIS], p3.C_target[:, ROLL_AXIS]])
            s = np.concatenate([p2.dS[:, TRACE_ELECTRODE], p3.dS[:, TRACE_ELECTRODE]])
            demos.append((d.roll_deg, t, c, s))
    return demos


def plot_traces(results: Sequence[EpisodeRecord], dataset_path: Path | None,
                tilts: Sequence[float], out: Path) -> list[Path]:
    """Paper-style per-setting figures: coupling term (top), electrode deviation (bottom).

    Parameters
    ----------
    results : sequence of EpisodeRecord
        Closed-loop episodes with traces (``evaluate(..., keep_traces=True)``); at each
        tilt, those of the first record's seed are drawn.
    dataset_path : Path or None
        A corrected dataset whose demos at each tilt are drawn under the unrolls.
    tilts : sequence of float
        Board rolls [deg], one figure each.
    out : Path
        Output folder: ``traces_{tilt:g}deg.png``.

    Returns
    -------
    list of Path
        The figures, in ``tilts`` order.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    demos = _demo_traces(dataset_path)
    paths = []
    for tilt in tilts:
        fig, axes = plt.subplots(2, 1, figsize=(6, 5.5), sharex=True, constrained_layout=True)
        mine = [x for x in demos if abs(x[0] - tilt) < 1e-9]
        if mine:
            n = min(len(x[1]) for x in mine)
            for row, k in ((0, 2), (1, 3)):
                ys = np.stack([x[k][:n] for x in mine])
                for y in ys:
                    axes[row].plot(mine[0][1][:n], y, color="tab:blue", lw=0.4, alpha=0.5)
                m, sd = ys.mean(0), ys.std(0)
                axes[row].plot(mine[0][1][:n], m, "k--", lw=1.2, label="demo mean")
                axes[row].plot(mine[0][1][:n], m + sd, "k-", lw=0.7, label="demo +- 1 std")
                axes[row].plot(mine[0][1][:n], m - sd, "k-", lw=0.7)
        for r in results:
            if abs(r.tilt_deg - tilt) > 1e-9 or r.seed != results[0].seed:
                continue
            prim, tr_t, tr_c, tr_ds = (r.trace_primitive, r.trace_t, r.trace_coupling,
                                       r.trace_ds)
            if prim is None or tr_t is None or tr_c is None or tr_ds is None:
                raise ValueError(f"episode {r.policy} at {r.tilt_deg:g} deg, seed {r.seed} "
                                 "has no traces; evaluate with keep_traces=True")
            sel = prim >= 2
            t = tr_t[sel] - tr_t[sel][0]
            color = POLICY_COLORS.get(r.policy, None)
            axes[0].plot(t, tr_c[sel], color=color, lw=1.3, label=r.policy)
            axes[1].plot(t, tr_ds[sel], color=color, lw=1.0, label=r.policy)
        axes[0].set_ylabel("roll coupling term [rad]")
        axes[1].set_ylabel(f"dS channel {TRACE_ELECTRODE} [counts]")
        axes[1].set_xlabel("time since primitive 2 started [s]")
        axes[0].set_title(f"board roll {tilt:g} deg")
        handles, labels = axes[0].get_legend_handles_labels()
        uniq = dict(zip(labels, handles, strict=True))
        axes[0].legend(uniq.values(), uniq.keys(), fontsize=7, ncol=3)
        path = out / f"traces_{tilt:g}deg.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
