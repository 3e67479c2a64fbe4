"""The figures of the sim-to-real check, per (dataset, trial).

``sim_to_real_<dataset>_<trial>.png`` is the paper's robot figure: the real C_target and
each family's prediction over the phase, with the teacher's band, the real dS of
:data:`~.protocol.PLOTTED_ELECTRODE` below; ``replay_<dataset>_<trial>.png`` the
open-loop replay's roll against the human's. matplotlib is imported when plotting.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.calibration.real_trial import CHANNEL_NAMES
from asm_envs.datasets.real_pairs import channel_permutation

from .protocol import PLOTTED_ELECTRODE, PRIMS, REPLAY_FAMILY
from .trials import RealTrialData

__all__ = ["figure_curves", "plot_figures"]


def figure_curves(data: RealTrialData, finger_maps: Sequence[str],
                  preds: Mapping[str, Mapping[str, Mapping[int, np.ndarray]]],
                  replay_curves: Mapping[str, Any]) -> dict[str, Any]:
    """What :func:`plot_figures` draws for one (dataset, trial) pair.

    Parameters
    ----------
    data : RealTrialData
        The trial's targets and pairs (:func:`~.trials.real_trial_data`).
    finger_maps : sequence of str
        The finger maps reported; the first one's pairs give the plotted dS.
    preds : mapping
        ``preds[finger_map][family][prim]``: the predicted roll coupling term on the
        electrode updates, rad.
    replay_curves : mapping
        ``replay_curves[finger_map][prim]``: the replay's ``s``, ``roll_deg`` and
        ``human_deg`` (empty without the replay family).

    Returns
    -------
    dict
        ``real[prim]``: phase ``s`` (t / duration) of the updates, the ``primary`` and
        ``authors`` targets (rad) and ``ds_plotted`` (dS of
        :data:`~.protocol.PLOTTED_ELECTRODE`, counts); ``pred``; ``replay``.
    """
    plotted = CHANNEL_NAMES.index(PLOTTED_ELECTRODE)
    # Back from the simulator's channel order to the trial's, to find RF6.
    inverse = np.argsort(channel_permutation(finger_maps[0]))
    curves: dict[str, Any] = {"real": {}, "pred": preds, "replay": replay_curves}
    for prim in PRIMS:
        ct = data.cts["primary"][prim]
        r = data.rows[prim]
        ds_real = data.pairs[finger_maps[0]][prim].dS[:, inverse]
        curves["real"][prim] = {"s": ct.t[r] / ct.duration,
                                "primary": data.targets["primary"][prim],
                                "authors": data.targets["authors"][prim],
                                "ds_plotted": ds_real[:, plotted]}
    return curves


def plot_figures(out: Path, doc: dict[str, Any], curves: dict[str, Any], dataset: str,
                 trial: str) -> dict[str, str]:
    """Write the figure and the replay figure of one (dataset, trial) pair.

    Parameters
    ----------
    out : Path
        Output directory.
    doc : dict
        The results document (``finger_maps``, ``families``, ``family_labels``,
        ``trials``, ``runs``: the teacher's curves).
    curves : dict
        :func:`figure_curves` of the pair.
    dataset, trial : str
        The pair's labels.

    Returns
    -------
    dict of str to str
        The files written, keyed ``figure:<dataset>:<trial>`` and (when ``curves`` holds
        a replay) ``replay_figure:<dataset>:<trial>``: ``sim_to_real_<dataset>_<trial>.png``
        and ``replay_<dataset>_<trial>.png`` in ``out``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fmaps = doc["finger_maps"]
    fams = doc["families"]
    tilt = doc["trials"][trial]["tilt_deg"]
    teacher = doc["runs"][dataset][trial]["teacher"]
    files: dict[str, str] = {}
    fig, axes = plt.subplots(len(fmaps) + 1, 2, figsize=(12, 3.2 * (len(fmaps) + 1)),
                             sharex=True, squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    greys = ("0.8", "0.65")
    for col, prim in enumerate(PRIMS):
        c = curves["real"][prim]
        for row, fmap in enumerate(fmaps):
            ax = axes[row, col]
            ax.plot(c["s"], c["primary"], "k", lw=2.2, label="real C_target (primary)")
            ax.plot(c["s"], c["authors"], "k--", lw=1.2, label="real, authors' convention")
            for j, (setting, per) in enumerate(teacher.items()):
                tp = per[str(prim)]
                g = np.asarray(tp["curve_grid"])
                m, sd = np.asarray(tp["curve_mean"]), np.asarray(tp["curve_std"])
                ax.fill_between(g, m - sd, m + sd, color=greys[j % len(greys)], alpha=0.7,
                                label=f"teacher {setting} deg, mean +- std")
            for k, fam in enumerate(fams):
                ax.plot(c["s"], curves["pred"][fmap][fam][prim], color=colors[k % len(colors)],
                        lw=1.0, label=doc["family_labels"][fam])
            ax.axhline(0.0, color="0.5", lw=0.5)
            ax.set_title(f"primitive {prim}, finger map {fmap}")
            ax.set_ylabel("roll coupling term [rad]")
        ax = axes[-1, col]
        ax.plot(c["s"], c["ds_plotted"], "k")
        ax.set_ylabel(f"dS of {PLOTTED_ELECTRODE} [counts]")
        ax.set_xlabel("phase (t / duration)")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Feedback models trained on the {dataset} simulated dataset, on the real "
                 f"trial {trial} ({tilt:+g} deg)")
    fig.tight_layout()
    path = out / f"sim_to_real_{dataset}_{trial}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    files[f"figure:{dataset}:{trial}"] = str(path)
    if curves.get("replay"):
        fig, axes = plt.subplots(1, 2, figsize=(12, 3.6), squeeze=False)
        for col, prim in enumerate(PRIMS):
            ax = axes[0, col]
            first = next(iter(curves["replay"].values()))[prim]
            ax.plot(first["s"], first["human_deg"], "k", lw=2.2, label="human (real trial)")
            for k, (fmap, per) in enumerate(curves["replay"].items()):
                ax.plot(per[prim]["s"], per[prim]["roll_deg"], color=colors[k % len(colors)],
                        lw=1.2, label=f"replay, {REPLAY_FAMILY}, {fmap}")
            ax.axhline(0.0, color="0.5", lw=0.8, label="nominal")
            ax.set_title(f"primitive {prim}: roll relative to the nominal plan")
            ax.set_xlabel("phase (t / duration)")
            ax.set_ylabel("roll [deg]")
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"Open-loop replay: {dataset} dataset, real trial {trial} ({tilt:+g} deg)")
        fig.tight_layout()
        path = out / f"replay_{dataset}_{trial}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files[f"replay_figure:{dataset}:{trial}"] = str(path)
    return files
