#!/usr/bin/env python
"""Compare the simulated tactile signals with the authors' real robot trial, side by side.

The real trial (Sutanto et al., ICRA 2018; setting 2, board roll +2.5 deg, one corrected
demo, shipped with asm_envs) and the simulated corrected demos at 2.5 deg of a dataset go
through the same statistics (asm_envs.calibration.tactile_stats): RMS of dS, power share of
the 6 strongest electrodes, first-component share and PCA dimensions for 99 % (one demo;
pooled: the real trial's one demo vs every demo of the dataset, the PCA the PCA+RBF family
sees), white noise, strongest electrodes, primitive-1 loading, and the roll coupling
term's std (real: the authors' published var_ground_truth values; simulated: every demo
of the dataset). Simulated channels are named with the calibration's finger mapping
(simulated finger 0 = real RF, finger 1 = real LF).

The calibration bands (asm_envs.calibration.tactile_stats.BANDS) apply to the simulated
values; they are reported, not enforced: the exit status is 0 whenever the comparison ran,
unless --strict (then 1 if any band is missed). A missing or unreadable dataset exits 2.

Outputs in --out: results.json (real, simulated, rows, all_inside) and calibration.png
(top: dS of the strongest electrodes over primitives 2-3, real trial vs the first simulated
2.5 deg demo; bottom: cumulative PCA variance vs components per primitive 2 and 3, real vs
pooled simulated and one simulated demo). The table is also printed.

Examples
--------
  python scripts/collect_demos.py                        # the dataset, if not there yet
  python scripts/calibrate_tactile.py --out runs/calibration
  python scripts/calibrate_tactile.py --out /tmp/cal --dataset /tmp/tiny/dataset.h5 --strict
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_DATASET = Path("runs/dataset/dataset.h5")
#: Strongest electrodes drawn per panel of the top row.
N_PLOTTED = 4


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line (see the module docstring)."""
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory for results.json and calibration.png")
    p.add_argument("--dataset", type=Path, default=DEFAULT_DATASET, metavar="PATH",
                   help=f"simulated corrected dataset (default: {DEFAULT_DATASET}); make it "
                        "with python scripts/collect_demos.py")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 if any simulated statistic is outside its calibration band")
    return p.parse_args(argv)


def _power_order(parts: list[np.ndarray]) -> np.ndarray:
    """Channels by decreasing power ``sum dS^2`` over the given arrays."""
    return np.argsort(-sum(np.sum(x**2, axis=0) for x in parts))


def plot_calibration(path: Path, real: Any, sim_one: Any, sim_all: list[Any],
                     real_names: tuple[str, ...], sim_names: tuple[str, ...],
                     sim_label: str) -> None:
    """Write the two-row calibration figure (see the module docstring) atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from asm_envs.atomic import atomic_path
    from asm_envs.calibration.dataset_stats import cumulative_variance

    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), constrained_layout=True)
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
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; returns the exit status."""
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args))


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`main`, with ``args.out`` locked."""
    if not args.dataset.is_file():
        print(f"error: dataset {args.dataset} is missing; make it with "
              f"`python scripts/collect_demos.py` (default output {DEFAULT_DATASET}) or pass "
              "--dataset PATH", file=sys.stderr)
        return 2
    from asm_envs.atomic import atomic_write_json
    from asm_envs.calibration import CHANNEL_NAMES
    from asm_envs.calibration.dataset_stats import (
        REAL_ROLL_DEG,
        SIM_CHANNEL_NAMES,
        compare,
        format_comparison,
        real_recording,
        real_statistics,
        recordings_from_demo_records,
        simulated_statistics,
    )
    from asm_envs.datasets.hdf5 import DatasetError, load_dataset

    try:
        ds = load_dataset(args.dataset)
        sim = simulated_statistics(ds.demos, roll_deg=REAL_ROLL_DEG)
    except (DatasetError, ValueError) as exc:
        print(f"error: {args.dataset}: {exc}", file=sys.stderr)
        return 2
    real = real_statistics()
    rows = compare(real, sim)
    all_inside = all(r["inside"] for r in rows if r["inside"] is not None)
    print(f"real trial (+{REAL_ROLL_DEG:g} deg, 1 demo) vs {sim['n_demos']} simulated demos "
          f"at {REAL_ROLL_DEG:g} deg of {args.dataset} (pooled PCA over {sim['n_pooled']} "
          "demos); bands apply to the simulated values\n")
    print(format_comparison(rows))
    missed = [r for r in rows if r["inside"] is False]
    print(f"\n{len(missed)} of {sum(r['inside'] is not None for r in rows)} banded statistics "
          "outside their band" + (": " + ", ".join(
              f"{r['statistic']}" + (f" (prim {r['primitive']})" if r["primitive"] else "")
              for r in missed) if missed else ""))

    recs = recordings_from_demo_records(ds.demos)
    first = next(r for r, d in zip(recs, ds.demos, strict=True)
                 if abs(d.roll_deg - REAL_ROLL_DEG) < 1e-6)
    fig_path = args.out / "calibration.png"
    plot_calibration(fig_path, real_recording(), first, recs, CHANNEL_NAMES,
                     SIM_CHANNEL_NAMES, f"simulated {first.label} ({REAL_ROLL_DEG:g} deg)")
    doc = {"dataset": str(args.dataset), "roll_deg": REAL_ROLL_DEG, "real": real,
           "simulated": sim, "rows": rows, "all_inside": all_inside,
           "figure": str(fig_path)}
    atomic_write_json(args.out / "results.json", doc)
    print("wrote", args.out / "results.json", fig_path, sep="\n  ")
    return 1 if args.strict and not all_inside else 0


if __name__ == "__main__":
    sys.exit(main())
