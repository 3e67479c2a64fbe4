"""Data card of a feedback dataset: per-setting statistics and the paper-style plots.

A dataset collected with session randomisation (``randomize_sessions``) also gets
:func:`session_statistics`: the recorded ranges and draws, and the spread of the per-demo
scale of ``dS`` (:func:`scale_statistics`); without it the card is as it was. In such a
dataset each demo's ``dS`` is the deviation from its own session's ``S_expected`` (metadata
``session_randomization["dS_reference"] == "session"``), as each real trial's is from its
own session's sensor DMPs, so its scale compares with the real trials' and with a
non-randomised dataset's: about the same at 0 deg, scaled by the session at a tilt.

The figures follow the paper's figure "robot_coupling_terms_vs_sensor_traces": per setting,
the roll coupling term on top and one electrode's deviation below, with every demo, the
demo mean and the mean +- 1 std band.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from asm_envs._checks import require
from asm_envs.calibration.dataset_stats import compare, real_statistics, simulated_statistics
from asm_envs.calibration.tactile_stats import components_for, principal_variances
from asm_envs.constants import N_TACTILE_CHANNELS, PAPER_PLOTTED_ELECTRODE, ROLL_AXIS
from asm_envs.datasets.hdf5 import FeedbackDataset

#: Channel of the paper's plotted electrode: electrode #6 of the second (right) finger.
DEFAULT_ELECTRODE = PAPER_PLOTTED_ELECTRODE


def _resample(demos_t: list[np.ndarray], demos_y: list[np.ndarray], n: int = 200
              ) -> tuple[np.ndarray, np.ndarray]:
    """Put demos of different lengths on one normalised time grid, for mean/std bands."""
    grid = np.linspace(0.0, 1.0, n)
    ys = [np.interp(grid, t / t[-1] if t[-1] > 0 else t, y) for t, y in zip(
        demos_t, demos_y, strict=True)]
    duration = float(np.mean([t[-1] for t in demos_t]))
    return grid * duration, np.stack(ys)


def setting_statistics(ds: FeedbackDataset) -> list[dict[str, Any]]:
    """Per setting and primitive 2/3: demo count, pairs, duration, C_target and dS sizes.

    Returns
    -------
    list of dict
        One row per (setting, primitive) with keys ``roll_deg``, ``primitive``, ``demos``,
        ``pairs``, ``duration_s`` (mean), ``c_roll_mean``, ``c_roll_std`` (over all pairs),
        ``c_roll_absmax``, ``ds_rms`` (RMS of dS over channels and pairs) [counts].
    """
    rows = []
    for roll in ds.settings_deg:
        members = [d for d in ds.demos if d.roll_deg == roll]
        for prim in (2, 3):
            pp = [d.primitives[prim] for d in members]
            c = np.concatenate([p.C_target[:, ROLL_AXIS] for p in pp])
            dS = np.concatenate([p.dS for p in pp])
            rows.append({
                "roll_deg": roll,
                "primitive": prim,
                "demos": len(members),
                "pairs": int(c.size),
                "duration_s": float(np.mean([p.t[-1] for p in pp])),
                "c_roll_mean": float(c.mean()),
                "c_roll_std": float(c.std()),
                "c_roll_absmax": float(np.abs(c).max()),
                "ds_rms": float(np.sqrt(np.mean(dS**2))),
            })
    return rows


def markdown_table(header: list[str], cells: list[list[str]]) -> str:
    """A Markdown table from a header row and rows of already formatted cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in cells]
    return "\n".join(lines)


def format_statistics(rows: list[dict[str, Any]]) -> str:
    """The statistics as a Markdown table."""
    return markdown_table(
        ["roll [deg]", "prim", "demos", "pairs", "duration [s]", "C_roll mean", "C_roll std",
         "abs max C_roll", "dS rms [counts]"],
        [[f"{r['roll_deg']:g}", str(r["primitive"]), str(r["demos"]), str(r["pairs"]),
          f"{r['duration_s']:.2f}", f"{r['c_roll_mean']:.3f}", f"{r['c_roll_std']:.3f}",
          f"{r['c_roll_absmax']:.3f}", f"{r['ds_rms']:.1f}"] for r in rows])


def electrode_span(ds: FeedbackDataset, *, n_offset: int = 5, percentile: float = 0.5
                   ) -> dict[str, float]:
    """Range of the offset-removed electrode values over primitives 2 and 3 [counts].

    The calibration target (``docs/architecture.md``, section "Calibration target"), from
    the paper's robot: offset-removed electrode values span about -40 to +110 counts over
    primitives 2 and 3. The offset of each demo
    is its first ``n_offset`` tactile samples (grasp closed, tool in the air), as a BioTac
    user would zero the sensor before the task.

    Parameters
    ----------
    ds : FeedbackDataset
        A dataset with raw demo records.
    n_offset : int
        Samples at the start of each demo averaged into the offset (>= 1).
    percentile : float
        Robust range: the ``percentile`` and ``100 - percentile`` percentiles over all
        channels and samples, per demo, then the median over demos; in [0, 50).

    Returns
    -------
    dict
        ``low``, ``high`` (robust, median over demos), ``min``, ``max`` (over all demos)
        [counts], and ``demos``.
    """
    require("n_offset", n_offset, n_offset >= 1, ">= 1")
    require("percentile", percentile, 0.0 <= percentile < 50.0, "[0, 50)")
    lows, highs, mins, maxs = [], [], [], []
    for d in ds.demos:
        tac = np.asarray(d.raw["tactile"], dtype=np.float64)
        t_start = d.raw["t_pose"][int(d.raw["segments"][1])]  # start of primitive 2
        dev = tac[d.raw["t_tactile"] >= t_start] - tac[:n_offset].mean(axis=0)
        if dev.size == 0:
            continue
        lows.append(np.percentile(dev, percentile))
        highs.append(np.percentile(dev, 100.0 - percentile))
        mins.append(dev.min())
        maxs.append(dev.max())
    if not lows:
        raise ValueError("no demo has tactile samples in primitives 2-3")
    return {"low": float(np.median(lows)), "high": float(np.median(highs)),
            "min": float(np.min(mins)), "max": float(np.max(maxs)), "demos": len(lows)}


def pca_spectrum(ds: FeedbackDataset, *, floor_count: int = 10) -> list[dict[str, Any]]:
    """How low-dimensional ``dS`` is: the PCA spectrum of the pooled pairs, per primitive.

    The paper's PCA kept 7 and 6 of 38 dimensions for 99 % of the variance of the real
    BioTac's ``dS``. PCA at 99 % is sensitive to any isotropic part (white noise, drift
    offsets): it must keep every direction that holds more than 1 % of the variance in
    total. ``floor_share`` estimates that part as ``n_channels * median(smallest
    floor_count eigenvalues) / total variance``.

    Parameters
    ----------
    ds : FeedbackDataset
        A corrected dataset.
    floor_count : int
        Smallest eigenvalues whose median estimates the isotropic floor (>= 1).

    Returns
    -------
    list of dict
        Per primitive 2/3: ``primitive``, ``dims_90``, ``dims_95``, ``dims_99`` (components
        needed for 90 / 95 / 99 % of the variance), ``top7_share`` (variance share of the
        first 7 components), ``floor_eigenvalue`` [counts^2], ``floor_share``,
        ``total_variance`` [counts^2].
    """
    require("floor_count", floor_count, floor_count >= 1, ">= 1")
    rows = []
    for prim in (2, 3):
        ev = principal_variances(ds.primitive(prim).dS)
        total = float(ev.sum())
        share = np.cumsum(ev) / total
        floor = float(np.median(ev[-min(floor_count, ev.size):]))
        dims = {q: components_for(share, q / 100.0) for q in (90, 95, 99)}
        rows.append({"primitive": prim, "dims_90": dims[90], "dims_95": dims[95],
                     "dims_99": dims[99], "top7_share": float(share[min(6, ev.size - 1)]),
                     "floor_eigenvalue": floor, "floor_share": ev.size * floor / total,
                     "total_variance": total})
    return rows


def format_pca_spectrum(rows: list[dict[str, Any]]) -> str:
    """:func:`pca_spectrum` as a Markdown table, with the paper's 99 % dimensions."""
    paper = {2: 7, 3: 6}
    return markdown_table(
        ["prim", "dims for 90 / 95 / 99 %", "paper, 99 %", "variance in 7 dims",
         "isotropic floor [counts^2]", "floor share of the variance"],
        [[str(r["primitive"]), f"{r['dims_90']} / {r['dims_95']} / {r['dims_99']}",
          str(paper.get(r["primitive"], "-")), f"{r['top7_share']:.2f}",
          f"{r['floor_eigenvalue']:.2f}", f"{r['floor_share']:.2f}"] for r in rows])


#: Phase bands of :func:`phase_statistics`: the tail ``p < 0.1`` is where the canonical
#: system has converged (``|u|`` below about 5 % of its peak).
PHASE_BANDS = (0.0, 0.1, 0.5, 1.0 + 1e-12)


def phase_statistics(ds: FeedbackDataset, bands: tuple[float, ...] = PHASE_BANDS
                     ) -> list[dict[str, Any]]:
    """Where in phase the pairs and the roll coupling term lie, per primitive 2/3.

    The PMNN's output is proportional to the phase velocity ``u`` (eq.
    CouplingTermPhaseModulator): that is its convergence guarantee. The 2nd-order
    canonical system with ``a_u = 25`` reaches ``p < 0.1`` after about 31 % of ``tau``, so
    a correction that a demonstrator *holds* until the end of a primitive lies mostly where
    ``u`` is small. This table shows how much.

    Parameters
    ----------
    ds : FeedbackDataset
        A corrected dataset.
    bands : tuple of float
        Increasing band edges in ``p``; band ``i`` is ``bands[i] <= p < bands[i+1]``.

    Returns
    -------
    list of dict
        One row per (primitive, band): ``primitive``, ``p_lo``, ``p_hi``, ``row_fraction``
        (share of the primitive's pairs), ``u_rel`` (mean ``|u|`` over the band / the
        largest ``|u|`` of the primitive), ``c_roll_mean``, ``c_roll_std`` [rad/s^2 in the
        transformation system's units] and ``c_sq_fraction`` (share of ``sum C_roll^2``).
    """
    edges = np.asarray(bands, dtype=np.float64)
    increasing = edges.ndim == 1 and edges.size >= 2 and bool(np.all(np.diff(edges) > 0))
    require("bands", bands, increasing, ">= 2 increasing edges")
    rows = []
    for prim in (2, 3):
        sp = ds.primitive(prim)
        c = sp.C[:, ROLL_AXIS]
        u_max = float(np.max(np.abs(sp.u))) or 1.0
        c_sq = float(np.sum(c**2)) or 1.0
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            m = (sp.p >= lo) & (sp.p < hi)
            cm = c[m]
            rows.append({
                "primitive": prim, "p_lo": float(lo), "p_hi": float(min(hi, 1.0)),
                "row_fraction": float(m.mean()),
                "u_rel": float(np.mean(np.abs(sp.u[m])) / u_max) if m.any() else 0.0,
                "c_roll_mean": float(cm.mean()) if m.any() else 0.0,
                "c_roll_std": float(cm.std()) if m.any() else 0.0,
                "c_sq_fraction": float(np.sum(cm**2) / c_sq),
            })
    return rows


def format_phase_statistics(rows: list[dict[str, Any]]) -> str:
    """:func:`phase_statistics` as a Markdown table."""
    return markdown_table(
        ["prim", "phase p", "share of pairs", "mean abs u / max abs u", "C_roll mean",
         "C_roll std", "share of sum C_roll^2"],
        [[str(r["primitive"]), f"[{r['p_lo']:.1f}, {r['p_hi']:.1f})",
          f"{r['row_fraction']:.2f}", f"{r['u_rel']:.3f}", f"{r['c_roll_mean']:.2f}",
          f"{r['c_roll_std']:.2f}", f"{r['c_sq_fraction']:.2f}"] for r in rows])


def calibration_table(ds: FeedbackDataset) -> list[dict[str, Any]]:
    """The real-vs-simulated tactile calibration table of ``ds``.

    The authors' real trial (+2.5 deg) against the dataset's corrected demos at 2.5 deg,
    with the PCA dimensions pooled over every demo of the dataset and the roll coupling
    term's std over every demo (see :mod:`asm_envs.calibration.dataset_stats`). The
    calibration bands apply to the simulated values.

    Parameters
    ----------
    ds : FeedbackDataset
        A corrected dataset with demos at 2.5 deg.

    Returns
    -------
    list of dict
        The rows of :func:`asm_envs.calibration.dataset_stats.compare` (``statistic``,
        ``label``, ``primitive``, ``real``, ``simulated``, ``band``, ``inside``, ``note``);
        print them with :func:`asm_envs.calibration.dataset_stats.format_comparison`.

    Raises
    ------
    ValueError
        If the dataset has no demo at 2.5 deg, or holds nominal demos without pairs.
    """
    return compare(real_statistics(), simulated_statistics(ds.demos))


def scale_statistics(ds: FeedbackDataset, *, n_offset: int = 5) -> list[dict[str, Any]]:
    """How much the scale of ``dS`` varies from demo to demo, per primitive 2/3.

    A demo's scale is the RMS of its ``dS`` over channels and pairs of the primitive. Its
    spread over demos *within* a setting is what a session changes (the tilt is the same);
    the spread over all demos holds the tilt too. For comparison, the two real trials
    differ 4.4x (primitive 2) and 5.7x (primitive 3) in this RMS, from tilt and session
    together (:mod:`asm_envs.sim.session`). In a dataset collected with sessions, each
    demo's ``dS`` is taken against its own session's ``S_expected`` (the real trials'
    convention), so the scale is the session's gain on the deviation that the tilt and the
    teacher cause, not on the whole nominal contact response. Measured (4 corrected demos
    per setting, seed 0, 3 unrolls per session), pooled RMS of primitive 2 / 3 in counts:
    4.6 / 6.2 at 0 deg (per demo 3.2-6.7 / 5.3-7.2), 37 / 48 at 2.5 deg and 62 / 86 at
    6.25 deg; without sessions 3.8 / 6.1, 33 / 27 and 88 / 82. Against the shipped
    ``S_expected`` the same session demos gave 75-118 / 42-115 per demo at 0 deg.

    Parameters
    ----------
    ds : FeedbackDataset
        A corrected dataset.
    n_offset : int
        First tactile samples of each demo (grasp closed, tool in the air) averaged into
        its resting value (>= 1).

    Returns
    -------
    list of dict
        Per primitive: ``primitive``, ``ds_rms`` (pooled over demos) [counts],
        ``demo_rms_median``, ``demo_rms_min``, ``demo_rms_max`` [counts], ``demo_rms_ratio``
        (largest over smallest demo), ``within_setting_ratio`` (the largest over the
        smallest demo of a setting, median over settings), ``within_setting_log_std`` (of
        ``ln`` of the demo scale about its setting's mean, pooled over settings) and
        ``resting_spread_counts`` (per channel, the standard deviation over a setting's
        demos of the resting value, median over channels and settings; the same for both
        primitives) [counts].
    """
    require("n_offset", n_offset, n_offset >= 1, ">= 1")
    rest = np.stack([np.asarray(d.raw["tactile"][:n_offset], dtype=np.float64).mean(axis=0)
                     for d in ds.demos])
    spreads = [rest[[j for j, d in enumerate(ds.demos) if d.roll_deg == roll]].std(axis=0)
               for roll in ds.settings_deg]
    resting = float(np.median(np.concatenate(spreads)))
    rows = []
    for prim in (2, 3):
        scale = np.array([np.sqrt(np.mean(d.primitives[prim].dS ** 2)) for d in ds.demos])
        # a demo without any deviation has no scale to compare; keep the logs finite
        log_scale = np.log(np.maximum(scale, 1e-12))
        ratios, residuals = [], []
        for roll in ds.settings_deg:
            idx = [j for j, d in enumerate(ds.demos) if d.roll_deg == roll]
            ratios.append(float(scale[idx].max() / max(scale[idx].min(), 1e-12)))
            residuals.append(log_scale[idx] - log_scale[idx].mean())
        res = np.concatenate(residuals)
        rows.append({
            "primitive": prim,
            "ds_rms": float(np.sqrt(np.mean(ds.primitive(prim).dS ** 2))),
            "demo_rms_median": float(np.median(scale)),
            "demo_rms_min": float(scale.min()),
            "demo_rms_max": float(scale.max()),
            "demo_rms_ratio": float(scale.max() / max(scale.min(), 1e-12)),
            "within_setting_ratio": float(np.median(ratios)),
            "within_setting_log_std": float(np.sqrt(np.mean(res ** 2))),
            "resting_spread_counts": resting,
        })
    return rows


def session_statistics(ds: FeedbackDataset) -> dict[str, Any] | None:
    """What the dataset's session randomisation drew and what it did; None without it.

    Parameters
    ----------
    ds : FeedbackDataset
        A corrected dataset; collected with ``randomize_sessions``
        (``asm-envs collect --randomize-sessions``), its metadata holds
        ``session_randomization``.

    Returns
    -------
    dict or None
        None for a dataset collected without session randomisation. Otherwise ``ranges``
        (as recorded), ``dS_reference`` (``"session"``: every demo's ``dS`` is against its
        own session's ``S_expected``; None for a nominal dataset, which has no pairs),
        ``drawn`` (over the demos' recorded sessions: ``demos``,
        ``grip_force_n`` and ``blade_offset_mm`` as ``[min, max]``, ``finger_ratio``
        ``[min, max]`` of finger 0's sensitivity over finger 1's, ``electrode_gain_log_std``
        and ``baseline_offset_std_counts``, the realised spreads over channels, median
        over demos; None where the metadata does not record them) and ``scale``
        (:func:`scale_statistics`).
    """
    info = ds.metadata.get("session_randomization")
    if not isinstance(info, dict):
        return None
    sessions = info.get("sessions")
    drawn: dict[str, Any] | None = None
    if isinstance(sessions, dict) and sessions:
        values = list(sessions.values())

        def span(key: str, scale: float = 1.0) -> list[float]:
            v = np.array([float(s[key]) * scale for s in values])
            return [float(v.min()), float(v.max())]

        def spread(key: str, log: bool) -> float | None:
            rows = [np.asarray(s[key], dtype=np.float64) for s in values
                    if s.get(key) is not None]
            if not rows:
                return None
            return float(np.median([np.std(np.log(r) if log else r) for r in rows]))

        ratios = np.array([s["finger_sensitivity"][0] / s["finger_sensitivity"][1]
                           for s in values if len(s.get("finger_sensitivity") or ()) >= 2])
        drawn = {
            "demos": len(values),
            "grip_force_n": span("grip_force_n"),
            "blade_offset_mm": span("blade_offset_m", 1e3),
            "finger_ratio": ([float(ratios.min()), float(ratios.max())] if ratios.size
                             else None),
            "electrode_gain_log_std": spread("electrode_gain", True),
            "baseline_offset_std_counts": spread("baseline_offset_counts", False),
        }
    return {"ranges": info.get("ranges"), "dS_reference": info.get("dS_reference"),
            "drawn": drawn, "scale": scale_statistics(ds)}


def format_session_statistics(stats: dict[str, Any]) -> str:
    """:func:`session_statistics` as text: the ranges, the draws and a Markdown table."""
    lines = [f"session randomisation: ranges {stats['ranges']}"]
    if stats.get("dS_reference") == "session":
        lines.append("dS of each demo against its own session's S_expected")
    drawn = stats.get("drawn")
    if drawn:
        def pair(v: list[float] | None, fmt: str) -> str:
            return "-" if v is None else f"{v[0]:{fmt}} .. {v[1]:{fmt}}"

        def one(v: float | None, fmt: str) -> str:
            return "-" if v is None else f"{v:{fmt}}"

        lines.append(
            f"drawn over {drawn['demos']} demos: grip {pair(drawn['grip_force_n'], '.2f')} N, "
            f"blade offset {pair(drawn['blade_offset_mm'], '.2f')} mm, finger 0 / finger 1 "
            f"sensitivity {pair(drawn['finger_ratio'], '.2f')}, electrode gain log std "
            f"{one(drawn['electrode_gain_log_std'], '.2f')}, resting shift std "
            f"{one(drawn['baseline_offset_std_counts'], '.1f')} counts (medians over demos)")
    lines.append(markdown_table(
        ["prim", "dS rms [counts]", "demo rms median [min, max]", "max / min over demos",
         "max / min within a setting", "log std within settings",
         "resting value spread [counts]"],
        [[str(r["primitive"]), f"{r['ds_rms']:.1f}",
          f"{r['demo_rms_median']:.1f} [{r['demo_rms_min']:.1f}, {r['demo_rms_max']:.1f}]",
          f"{r['demo_rms_ratio']:.2f}", f"{r['within_setting_ratio']:.2f}",
          f"{r['within_setting_log_std']:.2f}", f"{r['resting_spread_counts']:.1f}"]
         for r in stats["scale"]]))
    return "\n".join(lines)


def _band(ax: Any, t: np.ndarray, ys: np.ndarray, color: str) -> None:
    mean, std = ys.mean(axis=0), ys.std(axis=0)
    ax.plot(t, mean, "k--", lw=1.2)
    ax.plot(t, mean + std, "k-", lw=0.8)
    ax.plot(t, mean - std, "k-", lw=0.8)
    ax.fill_between(t, mean - std, mean + std, color=color, alpha=0.15)


def plot_datacard(ds: FeedbackDataset, out_dir: str | Path, *,
                  electrode: int = DEFAULT_ELECTRODE) -> list[Path]:
    """Save the data-card figures as PNG files.

    Parameters
    ----------
    ds : FeedbackDataset
        A corrected dataset.
    out_dir : path-like
        Where to write the PNGs.
    electrode : int
        Channel (0-37 with the BioTacs; below the dataset's channel count) to plot in the
        sensor-trace figures.

    Returns
    -------
    list of Path
        ``c_target_roll.png`` (per primitive 2/3, C_target vs time for each setting, mean
        +- 1 std), ``ds_electrode.png`` (the electrode's dS vs time per setting) and
        ``coupling_vs_traces_prim2.png`` / ``_prim3.png`` (the paper's figure layout).
    """
    n_channels = ds.demos[0].raw["tactile"].shape[1] if ds.demos else N_TACTILE_CHANNELS
    require("electrode", electrode, 0 <= electrode < n_channels, f"0..{n_channels - 1}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    settings = ds.settings_deg
    colors = plt.cm.viridis(np.linspace(0.1, 0.9, len(settings)))
    paths = []

    def per_setting(prim: int, roll: float, what: str
                    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        members = [d.primitives[prim] for d in ds.demos if d.roll_deg == roll]
        ts = [p.t for p in members]
        if what == "c":
            ys = [p.C_target[:, ROLL_AXIS] for p in members]
        else:
            ys = [p.dS[:, electrode] for p in members]
        return ts, ys

    for what, name, ylabel in (
        ("c", "c_target_roll.png", "C_target roll [rad]"),
        ("s", "ds_electrode.png", f"dS channel {electrode} [counts]"),
    ):
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), constrained_layout=True)
        for ax, prim in zip(axes, (2, 3), strict=True):
            for color, roll in zip(colors, settings, strict=True):
                t, ys = _resample(*per_setting(prim, roll, what))
                mean, std = ys.mean(axis=0), ys.std(axis=0)
                ax.plot(t, mean, color=color, label=f"{roll:g} deg")
                ax.fill_between(t, mean - std, mean + std, color=color, alpha=0.2)
            ax.set_title(f"primitive {prim}")
            ax.set_xlabel("time since primitive start [s]")
            ax.set_ylabel(ylabel)
        axes[0].legend(fontsize=8)
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        paths.append(out / name)

    for prim in (2, 3):
        fig, axes = plt.subplots(2, len(settings), figsize=(3.2 * len(settings), 5.2),
                                 sharex="col", squeeze=False, constrained_layout=True)
        for col, roll in enumerate(settings):
            for row, what in enumerate(("c", "s")):
                ax = axes[row, col]
                demo_ts, demo_ys = per_setting(prim, roll, what)
                for t, y in zip(demo_ts, demo_ys, strict=True):
                    ax.plot(t, y, color="tab:blue", lw=0.5, alpha=0.6)
                _band(ax, *_resample(demo_ts, demo_ys), "tab:blue")
                if row == 0:
                    ax.set_title(f"({chr(97 + col)}) {roll:g} deg roll")
                else:
                    ax.set_xlabel("time [s]")
            axes[0, col].set_ylabel("C roll [rad]" if col == 0 else "")
            axes[1, col].set_ylabel(f"dS ch {electrode}" if col == 0 else "")
        fig.suptitle(f"primitive {prim}: roll coupling term (top) vs sensor deviation (bottom)")
        name = f"coupling_vs_traces_prim{prim}.png"
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        paths.append(out / name)
    return paths


__all__ = [
    "DEFAULT_ELECTRODE",
    "PHASE_BANDS",
    "calibration_table",
    "electrode_span",
    "format_pca_spectrum",
    "format_phase_statistics",
    "format_session_statistics",
    "format_statistics",
    "markdown_table",
    "pca_spectrum",
    "phase_statistics",
    "plot_datacard",
    "scale_statistics",
    "session_statistics",
    "setting_statistics",
]
