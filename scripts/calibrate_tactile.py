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

Then the pattern rows (asm_envs.calibration.pattern; the targets of issue 21, item 3), for
each real trial (--trial, repeatable; default both shipped trials: setting 2 at +2.5 deg
and the second session's hand-208 trial at about +6.25 deg) against the simulated demos at
that trial's tilt, taken from --dataset or else from the first --sim-dataset that holds the
tilt (none holding it: the rows say "no simulated demos at this tilt"; nothing is
interpolated): the cosine of the per-electrode mean-dS pattern with the real trial (the
real column: the cosine between the real trials), the strongest electrode by |mean dS|
and its sign, RF6's share of the dS power, RF6 against its mirror image LF16, the top
electrode's share of fluctuation above 1 Hz, the RMS of dS (banded at 0.5-2x the real
trial's away from 2.5 deg, where issue 10's bands hold) and the largest pinned fraction
over channels (primitives 2-3 within 2 % of the film law's saturation, read from the
dataset's recorded TactileConfig). The pinned fraction is also listed for every setting of
every dataset (the target holds at any tilt).

The calibration bands (asm_envs.calibration.tactile_stats.BANDS) and the pattern targets
(asm_envs.calibration.pattern.PATTERN_TARGETS) apply to the simulated values; they are
reported, not enforced: the exit status is 0 whenever the comparison ran, unless --strict
(then 1 if any band of the first table is missed) or --strict-pattern (1 if any pattern
target is missed). A missing or unreadable dataset or trial exits 2.

Outputs in --out: results.json (real, simulated, rows, all_inside; pattern,
pattern_all_inside) and calibration.png (top: dS of the strongest electrodes over
primitives 2-3, real trial vs the first simulated 2.5 deg demo; middle: cumulative PCA
variance vs components per primitive 2 and 3, real vs pooled simulated and one simulated
demo; then one row per real trial: the 38-electrode mean-dS pattern of primitives 2 and 3,
real vs simulated at its tilt, as bars labelled by channel name). The tables are also
printed.

Settings the pattern rows need and no given dataset holds (--pattern-settings: by default
the second real trial's 6.25 deg, and the negative tilts -2.5, -5 and -10 deg of the
pinning target and of RF6 rising at negative tilts, issue 30) are collected with the
default skill, --pattern-demos corrected demos each (seed 0), into OUT/pattern_demos/ and
searched after the --sim-dataset files; --no-collect skips that (their rows then say "no
simulated demos at this tilt").

Examples
--------
  python scripts/collect_demos.py                        # the dataset, if not there yet
  python scripts/calibrate_tactile.py --out runs/calibration
  python scripts/calibrate_tactile.py --out /tmp/cal --no-collect
  python scripts/calibrate_tactile.py --out /tmp/cal --dataset /tmp/tiny/dataset.h5 --strict
  python scripts/collect_demos.py --settings-deg 6.25 --out runs/dataset_6p25
  python scripts/calibrate_tactile.py --out runs/calibration \
      --sim-dataset runs/dataset_6p25/dataset.h5
  python scripts/calibrate_tactile.py --out /tmp/cal --trial my_trial.npz@3.75
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_DATASET = Path("runs/dataset/dataset.h5")
#: Strongest electrodes drawn per panel of the top row.
N_PLOTTED = 4
#: Two board rolls closer than this are one setting [deg].
TILT_TOL_DEG = 1e-6
#: Primitives of the pattern rows (the corrected ones).
_PRIMS = (2, 3)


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
    p.add_argument("--trial", action="append", default=None, metavar="PATH[@DEG]",
                   help="real trial for the pattern rows (repeatable; default: both shipped "
                        "trials). A shipped trial (recognised by its SHA-256, wherever it "
                        "lies) knows its tilt; any other file needs it as PATH@DEG")
    p.add_argument("--sim-dataset", action="append", default=[], type=Path, metavar="PATH",
                   help="further simulated dataset(s), searched in order for demos at a "
                        "trial's tilt that --dataset does not hold (e.g. one collected with "
                        "collect_demos.py --settings-deg 6.25)")
    p.add_argument("--pattern-settings", type=float, nargs="*",
                   default=[6.25, -2.5, -5.0, -10.0],
                   metavar="DEG",
                   help="board rolls [deg] the pattern and pinning rows need; those no "
                        "dataset holds are collected into OUT/pattern_demos (default: 6.25 "
                        "-5 -10)")
    p.add_argument("--pattern-demos", type=int, default=5, metavar="N",
                   help="corrected demos per collected pattern setting (default: 5)")
    p.add_argument("--no-collect", action="store_true",
                   help="collect nothing: settings no dataset holds get no simulated rows")
    p.add_argument("--strict-pattern", action="store_true",
                   help="exit 1 if any simulated pattern value misses its target (a trial "
                        "without simulated demos at its tilt counts as missed)")
    a = p.parse_args(argv)
    if a.pattern_demos < 1:
        p.error(f"--pattern-demos={a.pattern_demos} is out of range; allowed: >= 1")
    bad = [v for v in a.pattern_settings if not -20.0 <= v <= 20.0]
    if bad:
        p.error(f"--pattern-settings {bad} is out of range; allowed: -20 .. 20 deg")
    return a


def collect_missing_settings(args: argparse.Namespace, held: Sequence[float],
                             trial_tilts: Sequence[float] = ()) -> Path | None:
    """Collect the real trials' tilts and the --pattern-settings that no dataset holds (see
    the module docstring).

    Returns the collected dataset's path, or None when nothing was missing or
    ``--no-collect`` is set.
    """
    wanted: list[float] = []
    for v in [*trial_tilts, *args.pattern_settings]:
        if not any(abs(float(v) - w) < 1e-9 for w in wanted):
            wanted.append(float(v))
    missing = [v for v in wanted if not any(abs(v - float(h)) < 1e-9 for h in held)]
    if not missing or args.no_collect:
        return None
    from asm_envs.datasets.collection import collect_dataset
    from asm_envs.skills import load_default_skill

    print(f"collecting {args.pattern_demos} corrected demos at {missing} deg for the pattern "
          f"rows into {args.out / 'pattern_demos'}")
    return Path(collect_dataset(args.out / "pattern_demos", settings_deg=missing,
                                demos_per_setting=args.pattern_demos, seed=0,
                                skill=load_default_skill()))


def parse_trial(spec: str) -> tuple[Path, float | None]:
    """``PATH`` or ``PATH@DEG`` -> (path, tilt in deg or None)."""
    head, sep, tail = spec.rpartition("@")
    if sep:
        try:
            return Path(head), float(tail)
        except ValueError:
            pass  # an "@" that belongs to the path
    return Path(spec), None


def tactile_limits(metadata: Any) -> tuple[np.ndarray, tuple[float, float], str]:
    """Resting counts (38,) and film-law limits (rise, fall) [counts] of a dataset's sensor.

    Read from the TactileConfig the dataset recorded (``metadata["simulator"]["config"]
    ["tactile"]``); the default TactileConfig if it holds none (said in the returned note).
    """
    from asm_envs.sim.tactile import BioTacArray, TactileConfig

    note = "the TactileConfig the dataset records"
    try:
        raw = dict(metadata["simulator"]["config"]["tactile"])
        raw["baseline_counts"] = tuple(raw["baseline_counts"])
        cfg = TactileConfig(**raw)
    except (KeyError, TypeError, ValueError) as exc:
        cfg, note = TactileConfig(), f"the default TactileConfig (the dataset's: {exc!r})"
    # The resting counts are a property of the sensor (sensor_id), drawn when a BioTacArray
    # is built; one dummy pad builds one without a scene.
    arr = BioTacArray(np.array([[0.0, 0.0, -0.007]]), np.array([[0.0, 0.0, -1.0]]), cfg,
                      n_fingers=2, compiled=False)
    return arr.baseline.reshape(-1), cfg.response_range, note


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
    """Write the calibration figure (see the module docstring) atomically.

    ``patterns`` holds one entry per real trial for the bar rows: ``title``, ``names`` (the
    real trial's channel order), ``sim_label`` and ``primitives``, a mapping of primitive 2
    and 3 to ``(real, simulated)`` mean-dS patterns (38,) in that order (simulated None
    without demos at the trial's tilt).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from asm_envs.atomic import atomic_path
    from asm_envs.calibration.dataset_stats import cumulative_variance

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
    recs = recordings_from_demo_records(ds.demos)
    try:
        held = list(ds.settings_deg)
        for path in args.sim_dataset:
            if path.is_file():
                held += list(load_dataset(path).settings_deg)
        tilts = [t["roll_deg"] for t in resolve_trials(args.trial)]
        extra = collect_missing_settings(args, held, tilts)
    except (DatasetError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if extra is not None:
        args.sim_dataset = [*args.sim_dataset, extra]
    try:  # every input of the pattern rows, before anything is printed
        inputs = load_pattern_inputs(args, ds, recs)
    except (DatasetError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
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

    pattern = pattern_section(inputs)
    first = next(r for r, d in zip(recs, ds.demos, strict=True)
                 if abs(d.roll_deg - REAL_ROLL_DEG) < TILT_TOL_DEG)
    fig_path = args.out / "calibration.png"
    plot_calibration(fig_path, real_recording(), first, recs, CHANNEL_NAMES,
                     SIM_CHANNEL_NAMES, f"simulated {first.label} ({REAL_ROLL_DEG:g} deg)",
                     patterns=pattern.pop("figure_rows"))
    doc = {"dataset": str(args.dataset), "roll_deg": REAL_ROLL_DEG, "real": real,
           "simulated": sim, "rows": rows, "all_inside": all_inside,
           "pattern": pattern, "pattern_all_inside": pattern["all_inside"],
           "figure": str(fig_path)}
    atomic_write_json(args.out / "results.json", doc)
    print("wrote", args.out / "results.json", fig_path, sep="\n  ")
    if args.strict and not all_inside:
        return 1
    return 1 if args.strict_pattern and not pattern["all_inside"] else 0


def resolve_trials(specs: Sequence[str] | None) -> list[dict[str, Any]]:
    """The real trials of the pattern rows: path, tilt, how the tilt is known, SHA-256.

    Raises
    ------
    FileNotFoundError, ValueError
        A missing file, or an unknown file given without its tilt.
    """
    from asm_envs.calibration.real_trial import HAND208_TRIAL_SHA256, SHIPPED_TRIALS
    from asm_envs.safe_io import file_sha256

    if specs is None:
        specs = [str(path) for path, _, _ in SHIPPED_TRIALS.values()]
    by_sha = {sha: deg for _, sha, deg in SHIPPED_TRIALS.values()}
    out = []
    for spec in specs:
        path, deg = parse_trial(spec)
        if not path.is_file():
            raise FileNotFoundError(f"real trial {path} is missing")
        sha = file_sha256(path)
        shipped = sha in by_sha
        about = ""
        if deg is None:
            if not shipped:
                raise ValueError(f"real trial {path}: not a shipped trial, so its tilt is "
                                 f"unknown; pass it as --trial {path}@DEG")
            deg = by_sha[sha]
            # the second trial's tilt is measured from its correction, not labelled
            about = "about " if sha == HAND208_TRIAL_SHA256 else ""
        out.append({"path": str(path), "name": path.name, "roll_deg": float(deg),
                    "roll_text": f"{about}{deg:+g} deg", "sha256": sha,
                    "shipped": shipped})
    return out


def load_pattern_inputs(args: argparse.Namespace, ds: Any, recs: list[Any]
                        ) -> dict[str, Any]:
    """Everything the pattern rows read: the real trials' pattern statistics and the
    simulated sources (``--dataset``, then each ``--sim-dataset``) with their sensor limits.

    Raises
    ------
    FileNotFoundError, ValueError
        A missing or unreadable trial or dataset (``DatasetError`` is a ``ValueError``).
    """
    from asm_envs.calibration import CHANNEL_NAMES, load_real_trial
    from asm_envs.calibration.dataset_stats import real_recording, recordings_from_demo_records
    from asm_envs.calibration.pattern import pattern_statistics
    from asm_envs.datasets.hdf5 import DatasetError, load_dataset

    trials = resolve_trials(args.trial)
    # The simulated sources, searched in order: --dataset, then each --sim-dataset.
    sources = [(args.dataset, ds, recs)]
    for path in args.sim_dataset:
        if not path.is_file():
            raise FileNotFoundError(f"simulated dataset {path} is missing")
        try:
            extra = load_dataset(path)
            sources.append((path, extra, recordings_from_demo_records(extra.demos)))
        except (DatasetError, ValueError) as exc:
            raise ValueError(f"{path}: {exc}") from exc
    limits = {str(path): tactile_limits(d.metadata) for path, d, _ in sources}
    reals, unsound = [], []
    for t in trials:
        trial = load_real_trial(t["path"], sha256=t["sha256"] if t["shipped"] else None)
        rec = real_recording(trial)
        reals.append(pattern_statistics({p: rec.dS[p] for p in _PRIMS}, names=CHANNEL_NAMES))
        unsound.append(list(trial.faults.unsound))  # out of every target (issue 30)
    return {"trials": trials, "reals": reals, "unsound": unsound, "sources": sources,
            "limits": limits}


def pattern_section(inputs: Mapping[str, Any]) -> dict[str, Any]:
    """The pattern rows of every real trial (printed), the pinned fractions per setting,
    and the figure's bar rows (``figure_rows``, popped by the caller)."""
    from asm_envs.calibration import CHANNEL_NAMES
    from asm_envs.calibration.dataset_stats import REAL_ROLL_DEG, SIM_CHANNEL_NAMES
    from asm_envs.calibration.pattern import (
        PATTERN_TARGETS,
        align_channels,
        format_pattern_rows,
        pattern_rows,
        pattern_statistics,
        pinned_fractions,
    )

    prims = _PRIMS
    trials, reals = inputs["trials"], inputs["reals"]
    sources, limits = inputs["sources"], inputs["limits"]

    def at_tilt(d: Any, rs: list[Any], deg: float) -> list[Any]:
        return [r for r, demo in zip(rs, d.demos, strict=True)
                if abs(float(demo.roll_deg) - deg) < TILT_TOL_DEG]

    out_trials: list[dict[str, Any]] = []
    figure_rows: list[dict[str, Any]] = []
    inside_all: list[bool] = []
    for i, (t, real) in enumerate(zip(trials, reals, strict=True)):
        found = next(((path, d, rs) for path, d, rs in sources
                      if at_tilt(d, rs, t["roll_deg"])), None)
        sim, n_sim = None, 0
        if found is not None:
            path, d, rs = found
            mine = at_tilt(d, rs, t["roll_deg"])
            n_sim = len(mine)
            rest, sat, _ = limits[str(path)]
            sim = pattern_statistics({p: [r.dS[p] for r in mine] for p in prims},
                                     names=SIM_CHANNEL_NAMES, saturation=sat,
                                     counts_by_prim={p: [r.raw[p] - rest for r in mine]
                                                     for p in prims})
        j = next((k for k in range(len(trials)) if k != i), None)
        rows = pattern_rows(real, sim,
                            apply_rms_ratio=abs(t["roll_deg"] - REAL_ROLL_DEG) > TILT_TOL_DEG,
                            unsound=inputs.get("unsound", [[]] * len(trials))[i],
                            other_real=None if j is None else reals[j],
                            other_label=("" if j is None else
                                         f"{trials[j]['name']} ({trials[j]['roll_text']})"))
        banded = [r["inside"] for r in rows if r["inside"] is not None]
        # No simulated demos at the tilt: its targets are not met, they are not measured.
        inside_all += banded if found is not None else [False]
        if found is None:
            where = ", ".join(str(p) for p, _, _ in sources)
            head = (f"no simulated demos at {t['roll_deg']:g} deg (searched {where}; pass "
                    "--sim-dataset with a dataset at this tilt)")
        else:
            head = f"{n_sim} simulated demos at {t['roll_deg']:g} deg of {found[0]}"
        print(f"\npattern rows: real trial {t['name']} ({t['roll_text']}) vs {head}; "
              "targets apply to the simulated values\n")
        print(format_pattern_rows(rows))
        missed = [r for r in rows if r["inside"] is False]
        if found is None:
            print("\nno simulated demos at this tilt: its targets are not measured")
        else:
            print(f"\n{len(missed)} of {len(banded)} pattern targets missed"
                  + (": " + ", ".join(f"{r['statistic']} (prim {r['primitive']})"
                                      for r in missed) if missed else ""))
        out_trials.append({**t, "sim_dataset": None if found is None else str(found[0]),
                           "real": real, "simulated": sim, "rows": rows,
                           "all_inside": bool(banded) and all(banded)})
        figure_rows.append({
            "title": f"{t['name']}\nreal trial at {t['roll_text']}", "names": CHANNEL_NAMES,
            "sim_label": f"simulated, mean of {n_sim} demos",
            "primitives": {p: (np.asarray(real["primitives"][p]["pattern"]),
                               None if sim is None else align_channels(
                                   np.asarray(sim["primitives"][p]["pattern"]),
                                   SIM_CHANNEL_NAMES, CHANNEL_NAMES))
                           for p in prims}})

    # The no-pinning target holds at any tilt: every setting of every dataset.
    pinned = []
    for path, d, rs in sources:
        rest, sat, note = limits[str(path)]
        for deg in sorted({float(demo.roll_deg) for demo in d.demos}):
            mine = at_tilt(d, rs, deg)
            frac = pinned_fractions([r.raw[p] - rest for r in mine for p in prims], sat)
            k = int(np.argmax(frac))
            pinned.append({"dataset": str(path), "roll_deg": deg, "n_demos": len(mine),
                           "max": float(frac[k]), "max_name": SIM_CHANNEL_NAMES[k],
                           "n_over_0.1": int(np.sum(frac > PATTERN_TARGETS["pinned_max"])),
                           "n_over_0.9": int(np.sum(frac > 0.9)),
                           "inside": bool(frac[k] <= PATTERN_TARGETS["pinned_max"]),
                           "limits": [float(sat[0]), float(sat[1])], "limits_from": note})
    print(f"\npinned electrodes (primitives 2-3 within 2 % of the film law's saturation; "
          f"target: no channel above {PATTERN_TARGETS['pinned_max']:g}) at every simulated "
          "setting\n")
    print("| dataset | roll [deg] | demos | largest fraction | channels > 0.1 | "
          "channels > 0.9 | inside |\n|---|---|---|---|---|---|---|")
    for r in pinned:
        print(f"| {r['dataset']} | {r['roll_deg']:g} | {r['n_demos']} | {r['max']:.3f} "
              f"({r['max_name']}) | {r['n_over_0.1']} | {r['n_over_0.9']} | "
              f"{'yes' if r['inside'] else '**no**'} |")
    inside_all += [r["inside"] for r in pinned]
    # On the robot RF6 rises at negative tilts too (issue 30, item 5): in simulation, at
    # every negative setting of every dataset.
    i6 = SIM_CHANNEL_NAMES.index(PATTERN_TARGETS["strongest"])
    negative = []
    for path, d, rs in sources:
        for deg in sorted({float(demo.roll_deg) for demo in d.demos if demo.roll_deg < 0}):
            mine = at_tilt(d, rs, deg)
            pats = {p: np.concatenate([r.dS[p] for r in mine]).mean(axis=0) for p in prims}
            means = {p: float(pats[p][i6]) for p in prims}
            negative.append({"dataset": str(path), "roll_deg": deg, "n_demos": len(mine),
                             "rf6_mean": {str(p): v for p, v in means.items()},
                             "inside": all(v > 0.0 for v in means.values())})
            # The figure at the other sign too: the simulated pattern at -t beside the real
            # trial at +t, where one exists (on the robot RF6 rises at both signs).
            k = next((j for j, t in enumerate(trials)
                      if abs(t["roll_deg"] + deg) < TILT_TOL_DEG), None)
            if k is not None:
                figure_rows.append({
                    "title": f"simulated at {deg:g} deg\nbeside the real trial at "
                             f"{trials[k]['roll_text']}",
                    "names": CHANNEL_NAMES,
                    "sim_label": f"simulated at {deg:g} deg, mean of {len(mine)} demos",
                    "primitives": {p: (np.asarray(reals[k]["primitives"][p]["pattern"]),
                                       align_channels(pats[p], SIM_CHANNEL_NAMES,
                                                      CHANNEL_NAMES))
                                   for p in prims}})
    if negative:
        print(f"\n{PATTERN_TARGETS['strongest']} at negative tilts (simulation; target: "
              "rising in every primitive, as on the robot)\n")
        print("| dataset | roll [deg] | demos | " + " | ".join(f"mean dS, P{p}" for p in prims)
              + " | inside |\n|---|---|---|" + "---|" * len(prims) + "---|")
        for r in negative:
            print(f"| {r['dataset']} | {r['roll_deg']:g} | {r['n_demos']} | "
                  + " | ".join(f"{r['rf6_mean'][str(p)]:+.1f}" for p in prims)
                  + f" | {'yes' if r['inside'] else '**no**'} |")
    inside_all += [r["inside"] for r in negative]
    return {"targets": {k: list(v) if isinstance(v, tuple) else v
                        for k, v in PATTERN_TARGETS.items()},
            "trials": out_trials, "pinned_by_setting": pinned,
            "rf6_at_negative_tilts": negative,
            "all_inside": bool(inside_all) and all(inside_all), "figure_rows": figure_rows}


if __name__ == "__main__":
    sys.exit(main())
