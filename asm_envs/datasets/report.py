"""The report of a collected corrected dataset: its statistics as text, its data card as PNGs.

``asm-envs collect --report`` calls :func:`report_dataset` on the dataset it has just
written: the per-setting, per-phase and PCA statistics, the electrode span, the
real-vs-simulated calibration table, the session draws (a dataset collected with
``--randomize-sessions`` only) and the data-card figures (:func:`~asm_envs.datasets.
datacard.plot_datacard`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from asm_envs.calibration.dataset_stats import format_comparison
from asm_envs.datasets.datacard import (
    calibration_table,
    electrode_span,
    format_pca_spectrum,
    format_phase_statistics,
    format_session_statistics,
    format_statistics,
    pca_spectrum,
    phase_statistics,
    plot_datacard,
    session_statistics,
    setting_statistics,
)
from asm_envs.datasets.hdf5 import load_dataset

__all__ = ["format_electrode_span", "report_dataset"]

def _silent(text: str) -> None:
    """Print nothing (the default ``echo``)."""


def format_electrode_span(span: dict[str, float]) -> str:
    """The electrode span line of the report (values [counts], from
    :func:`~asm_envs.datasets.datacard.electrode_span`), with the architecture's target."""
    return (f"offset-removed electrode values over primitives 2-3: {span['low']:.0f} .. "
            f"{span['high']:.0f} counts (0.5-99.5 %, median over demos; extremes "
            f"{span['min']:.0f} .. {span['max']:.0f}); target (docs/architecture.md): "
            "about -40 .. +110")


def report_dataset(path: str | os.PathLike[str], figures_dir: str | os.PathLike[str], *,
                   echo: Callable[[str], object] | None = None) -> dict[str, Any]:
    """Compute a corrected dataset's statistics, print them and save its data card.

    Parameters
    ----------
    path : path-like
        The dataset file (``OUT/dataset.h5`` of a corrected collection).
    figures_dir : path-like
        Where the data-card PNGs go (``asm-envs collect`` uses ``OUT/datacard``).
    echo : callable, optional
        Called with each block of the report's text as it is computed (``print`` for a
        terminal); by default nothing is printed.

    Returns
    -------
    dict
        The summary entries, in this order: ``phase_statistics``, ``pca_spectrum``,
        ``electrode_span`` [counts], ``calibration_table`` (absent when the dataset has no
        demos at the real trial's tilt), ``session_randomization`` (only for a dataset
        collected with session randomisation), ``statistics`` (per setting) and
        ``figures`` (the PNG paths, as strings).
    """
    say = _silent if echo is None else echo
    summary: dict[str, Any] = {}
    ds = load_dataset(path)
    rows = setting_statistics(ds)
    say(format_statistics(rows))
    phase_rows = phase_statistics(ds)
    say("")
    say(format_phase_statistics(phase_rows))
    summary["phase_statistics"] = phase_rows
    spectrum = pca_spectrum(ds)
    summary["pca_spectrum"] = spectrum
    say("")
    say(format_pca_spectrum(spectrum))
    span = electrode_span(ds)
    summary["electrode_span"] = span
    say("\n" + format_electrode_span(span))
    try:
        calibration = calibration_table(ds)
    except ValueError as exc:
        say(f"\nreal-vs-simulated calibration table skipped: {exc}")
    else:
        summary["calibration_table"] = calibration
        say("\nreal trial (+2.5 deg) vs the simulated 2.5 deg demos (bands apply to the "
            "simulated values):")
        say(format_comparison(calibration))
    session = session_statistics(ds)
    if session is not None:  # only a dataset collected with randomised sessions
        summary["session_randomization"] = session
        say("")
        say(format_session_statistics(session))
    pngs = plot_datacard(ds, Path(figures_dir))
    summary["statistics"] = rows
    summary["figures"] = [str(p) for p in pngs]
    say("\n  ".join(["figures:", *(str(p) for p in pngs)]))
    return summary
