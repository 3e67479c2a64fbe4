#!/usr/bin/env python
"""Sim-to-real check: feedback models trained on the simulation, tested on the real trial.

Each feedback-model family is trained on the calibrated simulated dataset with the model
and budget that scripts/benchmark_models.py uses (feedback_models.final.fit_final_models:
all demos, 85 % train, 15 % early stopping by validation NMSE) and predicts the roll
coupling term of the authors' one real corrected demonstration (setting 2, +2.5 deg;
asm_envs.datasets.real_pairs) from its real dS and phase.

The real coupling term is a TEST SET: no model, knob or selection sees it. It only
enters the metrics below.

Targets. The real C_target is extracted three ways (asm_envs.datasets.real_pairs):
"primary" is our convention (tau = T, the quantity our models learn) on the orientation
smoothed by the authors' 1.5 Hz filter; "authors" is the authors' convention (tau = 2 T,
their derivatives and forcing term; the one their published spread is in); "ours_10hz"
is our convention on our 10 Hz filter. The primary target was fixed before any model was
scored.

Channel mapping. The real fingers are mapped onto the simulated ones both ways
(--finger-maps): rf_first (simulated finger 0 = RF, the calibration's choice) and
lf_first (swapped). Every result is reported under each.

Metrics per family, primitive (2, 3) and finger map: NMSE against the real C_target
(mean squared error / variance of the target), the NMSE of predicting zero (the floor),
the Pearson correlation over time, the mean predicted and real correction, whether their
signs agree and their ratio. The real C_target is also set against the teacher's at
2.5 deg in the simulated dataset (mean, peak, phase of the peak, mean +- std over demos).

Open-loop replay. PMNN-100's prediction from the real dS drives our quaternion DMP (tau =
T, the nominal forcing term of the published DMP, from the human's start state of each
primitive); the roll it would have produced is compared with the human's.

Outputs in --out: results.json, table.md, sim_to_real.png (the paper's robot figure:
C_target and each family's prediction over the phase, the real dS of RF6 below) and
replay.png. The table is also printed.

Examples
--------
  python scripts/sim_to_real.py --out runs/sim_to_real
  python scripts/sim_to_real.py --out /tmp/s2r --quick --families pmnn_100 ffnn
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_DATASET = Path("runs/dataset/dataset.h5")
#: Extraction of the real C_target: (convention, smoothing) per target id, primary first.
TARGETS: dict[str, tuple[str, str]] = {
    "primary": ("ours", "authors"),
    "authors": ("authors", "authors"),
    "ours_10hz": ("ours", "ours"),
}
PRIMS: tuple[int, ...] = (2, 3)
#: The family of the open-loop replay (the paper's model).
REPLAY_FAMILY = "pmnn_100"
#: Board roll of the real trial, deg (setting 2); the teacher's demos compared with it.
REAL_ROLL_DEG = 2.5
#: The electrode the paper's robot figure plots: the right finger's #6.
PLOTTED_ELECTRODE = "RF6"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line (see the module docstring)."""
    from asm_envs.datasets.real_pairs import FINGER_MAPS
    from feedback_models.registry import family_ids

    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory for results.json, table.md and the figures")
    p.add_argument("--dataset", type=Path, default=DEFAULT_DATASET, metavar="PATH",
                   help=f"simulated corrected dataset (default: {DEFAULT_DATASET}); if it is "
                        "missing it is collected with scripts/collect_demos.py's defaults, "
                        "unless --no-collect")
    p.add_argument("--no-collect", action="store_true",
                   help="fail instead of collecting a missing dataset")
    p.add_argument("--trial", type=Path, default=None, metavar="PATH",
                   help="real trial .npz (default: the package copy)")
    p.add_argument("--families", nargs="+", default=list(family_ids()), choices=family_ids(),
                   metavar="ID", help="families to train (default: all): "
                   + ", ".join(family_ids()))
    p.add_argument("--finger-maps", nargs="+", default=list(FINGER_MAPS),
                   choices=list(FINGER_MAPS), metavar="MAP",
                   help="finger maps to report (default: both): " + ", ".join(FINGER_MAPS))
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the shuffles and the models (default: 0)")
    p.add_argument("--quick", action="store_true",
                   help="the benchmark's --quick budget (max 600 steps): a smoke run")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = p.parse_args(argv)
    if args.seed < 0:
        p.error(f"--seed={args.seed} must be >= 0")
    return args


# ---------------------------------------------------------------------------- metrics
def scores(pred: np.ndarray, target: np.ndarray) -> dict[str, Any]:
    """NMSE, zero-predictor NMSE, correlation and mean correction of one prediction.

    Parameters
    ----------
    pred, target : ndarray, shape (n,)
        Predicted and real roll coupling term, rad.

    Returns
    -------
    dict
        ``nmse``, ``nmse_zero`` (NMSE of predicting 0), ``corr`` (Pearson over time;
        NaN for a constant prediction), ``mean_pred``, ``mean_real`` (rad),
        ``sign_agrees`` and ``ratio`` (``mean_pred / mean_real``).
    """
    from feedback_models.metrics import nmse

    pred = np.asarray(pred, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    corr = (float(np.corrcoef(pred, target)[0, 1])
            if np.std(pred) > 0 and np.std(target) > 0 else float("nan"))
    mp, mr = float(pred.mean()), float(target.mean())
    return {"nmse": float(nmse(pred, target)[0]),
            "nmse_zero": float(nmse(np.zeros_like(target), target)[0]),
            "corr": corr, "mean_pred": mp, "mean_real": mr,
            "sign_agrees": bool(np.sign(mp) == np.sign(mr) and mr != 0),
            "ratio": mp / mr if mr != 0 else float("nan")}


def trace_stats(t: np.ndarray, duration: float, c: np.ndarray) -> dict[str, float]:
    """Mean, signed peak (largest magnitude) and phase of the peak of one roll trace.

    ``t`` in s since the primitive's start, ``duration`` in s, ``c`` in rad; the phase of
    the peak is ``t / duration`` there (0 at the start, 1 at the end).
    """
    k = int(np.argmax(np.abs(c)))
    return {"mean": float(np.mean(c)), "peak": float(c[k]),
            "peak_phase": float(t[k] / duration)}


def teacher_stats(dataset: Any, roll_deg: float = REAL_ROLL_DEG) -> dict[str, dict[str, Any]]:
    """:func:`trace_stats` of the teacher's roll coupling term at ``roll_deg``, per prim.

    Returns mean and std over the demos of each statistic, and the demos' mean trace on
    101 points of normalised time (for the figure), keyed by the primitive as a string.
    """
    from asm_envs.constants import ROLL_AXIS

    demos = [d for d in dataset.demos if abs(d.roll_deg - roll_deg) < 1e-6]
    if not demos:
        raise ValueError(f"the dataset has no demo at {roll_deg} deg; settings "
                         f"{sorted({d.roll_deg for d in dataset.demos})}")
    out: dict[str, dict[str, Any]] = {}
    grid = np.linspace(0.0, 1.0, 101)
    for prim in PRIMS:
        rows, curves = [], []
        for d in demos:
            pp = d.primitives[prim]
            dur = float(pp.t[-1]) if pp.t[-1] > 0 else 1.0
            c = pp.C_target[:, ROLL_AXIS]
            rows.append(trace_stats(pp.t, dur, c))
            curves.append(np.interp(grid, pp.t / dur, c))
        row = {k: {"mean": float(np.mean([r[k] for r in rows])),
                   "std": float(np.std([r[k] for r in rows]))}
               for k in ("mean", "peak", "peak_phase")}
        row["n_demos"] = len(demos)
        row["curve_grid"] = grid.tolist()
        row["curve_mean"] = np.mean(curves, axis=0).tolist()
        row["curve_std"] = np.std(curves, axis=0).tolist()
        out[str(prim)] = row
    return out


# ---------------------------------------------------------------------------- replay
def hold_rows(values: np.ndarray, update_rows: np.ndarray, n_rows: int) -> np.ndarray:
    """Hold one value per electrode update over the 300 Hz rows until the next update."""
    runs = np.diff(np.append(update_rows, n_rows))
    return np.repeat(values, runs, axis=0)


def replay(ct: Any, roll_c_rows: np.ndarray) -> dict[str, Any]:
    """Integrate our quaternion DMP with a predicted roll coupling term (open loop).

    Parameters
    ----------
    ct : RealCouplingTarget
        The primary target of the primitive (our convention): its ``forcing`` is the
        nominal forcing term, its start state the human's.
    roll_c_rows : ndarray, shape (n,)
        Roll coupling term on the 300 Hz rows, rad.

    Returns
    -------
    dict
        ``roll_deg`` (replayed roll relative to the nominal unroll, deg), ``human_deg``
        (the human's), and summaries: final and mean roll of both, RMS difference (deg).
    """
    from asm_envs.constants import ROLL_AXIS
    from asm_envs.datasets.real_pairs import relative_rotation
    from asm_envs.dmp import QuaternionDMP

    n = ct.t.shape[0]
    C = np.zeros((n, 3))
    C[:, ROLL_AXIS] = roll_c_rows
    traj = QuaternionDMP().rollout(n, float(ct.t[1] - ct.t[0]), Q0=ct.Q[0], goal=ct.goal,
                                   tau=ct.tau, omega0=ct.omega[0], domega0=ct.domega[0],
                                   coupling=ct.forcing + C)
    roll = np.degrees(relative_rotation(traj.Q, ct.Q_nominal)[:, ROLL_AXIS])
    human = ct.roll_deviation_deg
    return {"roll_deg": roll, "human_deg": human,
            "final_replay_deg": float(roll[-1]), "final_human_deg": float(human[-1]),
            "mean_replay_deg": float(roll.mean()), "mean_human_deg": float(human.mean()),
            "rms_diff_deg": float(np.sqrt(np.mean((roll - human) ** 2)))}


# ---------------------------------------------------------------------------- report
def _f(v: Any, digits: int = 2) -> str:
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}f}"


def format_tables(doc: dict[str, Any]) -> str:
    """The Markdown tables of ``results.json``."""
    fams = doc["families"]
    labels = doc["family_labels"]
    lines = []
    for fmap in doc["finger_maps"]:
        lines += [f"**Primary target, finger map `{fmap}`** (real C_target: our convention, "
                  "the authors' 1.5 Hz smoothing)", "",
                  "| family | prim | NMSE | NMSE of zero | corr | mean pred | mean real | "
                  "sign | ratio |", "|---|---|---|---|---|---|---|---|---|"]
        for fam in fams:
            for prim in PRIMS:
                s = doc["scores"]["primary"][fmap][fam][str(prim)]
                lines.append(f"| {labels[fam]} | {prim} | {_f(s['nmse'])} | "
                             f"{_f(s['nmse_zero'])} | {_f(s['corr'])} | {_f(s['mean_pred'])} | "
                             f"{_f(s['mean_real'])} | {_f(s['sign_agrees'])} | "
                             f"{_f(s['ratio'])} |")
        lines.append("")
    lines += ["**Other extractions of the real C_target** (NMSE / NMSE of zero / corr / "
              "ratio)", "",
              "| family | finger map | target | prim 2 | prim 3 |", "|---|---|---|---|---|"]
    for fam in fams:
        for fmap in doc["finger_maps"]:
            for tid in TARGETS:
                if tid == "primary":
                    continue
                cells = []
                for prim in PRIMS:
                    s = doc["scores"][tid][fmap][fam][str(prim)]
                    cells.append(f"{_f(s['nmse'])} / {_f(s['nmse_zero'])} / {_f(s['corr'])} / "
                                 f"{_f(s['ratio'])}")
                lines.append(f"| {labels[fam]} | {fmap} | {tid} | {cells[0]} | {cells[1]} |")
    lines += ["", f"**Real C_target against the teacher's at {REAL_ROLL_DEG:g} deg** "
              "(rad; phase = t / duration)", "",
              "| prim | statistic | real (primary) | real (authors) | real (ours, 10 Hz) | "
              "teacher, mean +- std over demos |", "|---|---|---|---|---|---|"]
    for prim in PRIMS:
        t = doc["teacher"][str(prim)]
        for k in ("mean", "peak", "peak_phase"):
            r = [doc["real"][tid][str(prim)][k] for tid in TARGETS]
            lines.append(f"| {prim} | {k} | {_f(r[0])} | {_f(r[1])} | {_f(r[2])} | "
                         f"{_f(t[k]['mean'])} +- {_f(t[k]['std'])} |")
    if doc.get("replay"):
        lines += ["", f"**Open-loop replay ({labels.get(REPLAY_FAMILY, REPLAY_FAMILY)} "
                  "drives our DMP; roll relative to the nominal unroll, deg)**", "",
                  "| finger map | prim | final, replay | final, human | mean, replay | "
                  "mean, human | RMS difference |", "|---|---|---|---|---|---|---|"]
        for fmap, per in doc["replay"].items():
            for prim in PRIMS:
                r = per[str(prim)]
                lines.append(f"| {fmap} | {prim} | {_f(r['final_replay_deg'])} | "
                             f"{_f(r['final_human_deg'])} | {_f(r['mean_replay_deg'])} | "
                             f"{_f(r['mean_human_deg'])} | {_f(r['rms_diff_deg'])} |")
    return "\n".join(lines)


def plot_figures(out: Path, doc: dict[str, Any], curves: dict[str, Any]) -> dict[str, str]:
    """Write sim_to_real.png and replay.png; returns their paths by name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fmaps = doc["finger_maps"]
    fams = doc["families"]
    files = {}
    fig, axes = plt.subplots(len(fmaps) + 1, 2, figsize=(12, 3.2 * (len(fmaps) + 1)),
                             sharex=True, squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for col, prim in enumerate(PRIMS):
        c = curves["real"][prim]
        teacher = doc["teacher"][str(prim)]
        for row, fmap in enumerate(fmaps):
            ax = axes[row, col]
            ax.plot(c["s"], c["primary"], "k", lw=2.2, label="real C_target (primary)")
            ax.plot(c["s"], c["authors"], "k--", lw=1.2, label="real, authors' convention")
            g = np.asarray(teacher["curve_grid"])
            m, sd = np.asarray(teacher["curve_mean"]), np.asarray(teacher["curve_std"])
            ax.fill_between(g, m - sd, m + sd, color="0.8", label=f"teacher {REAL_ROLL_DEG:g}"
                            " deg, mean +- std")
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
    fig.suptitle("Feedback models trained in simulation, on the real robot's trial (+2.5 deg)")
    fig.tight_layout()
    path = out / "sim_to_real.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    files["figure"] = str(path)
    if curves.get("replay"):
        fig, axes = plt.subplots(1, 2, figsize=(12, 3.6), squeeze=False)
        for col, prim in enumerate(PRIMS):
            ax = axes[0, col]
            first = next(iter(curves["replay"].values()))[prim]
            ax.plot(first["s"], first["human_deg"], "k", lw=2.2, label="human (real trial)")
            for k, (fmap, per) in enumerate(curves["replay"].items()):
                ax.plot(per[prim]["s"], per[prim]["roll_deg"], color=colors[k], lw=1.2,
                        label=f"replay, {REPLAY_FAMILY}, {fmap}")
            ax.axhline(0.0, color="0.5", lw=0.8, label="nominal")
            ax.set_title(f"primitive {prim}: roll relative to the nominal plan")
            ax.set_xlabel("phase (t / duration)")
            ax.set_ylabel("roll [deg]")
        axes[0, 0].legend(fontsize=8)
        fig.tight_layout()
        path = out / "replay.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files["replay_figure"] = str(path)
    return files


# ---------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    """Run the sim-to-real check; returns the exit status."""
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args, argv))


def _run(args: argparse.Namespace, argv: list[str] | None) -> int:
    """The work of :func:`main`, with ``args.out`` locked (one writer at a time)."""
    t_start = time.perf_counter()
    import torch
    from tqdm import tqdm

    from asm_envs.atomic import atomic_write_json
    from asm_envs.calibration import load_real_trial
    from asm_envs.calibration.real_trial import CHANNEL_NAMES
    from asm_envs.constants import ROLL_AXIS
    from asm_envs.datasets import load_dataset
    from asm_envs.datasets.real_pairs import (
        channel_permutation,
        real_coupling_target,
        real_pairs,
    )
    from feedback_models.bench import DEFAULT_BUDGET, QUICK_BUDGET, ensure_dataset
    from feedback_models.final import fit_final_models
    from feedback_models.registry import get_family

    torch.set_num_threads(1)  # a shared 2-core machine: one thread per training
    try:
        trial = load_real_trial(args.trial)
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        path = ensure_dataset(args.dataset, collect=not args.no_collect,
                              progress=not args.no_progress)
        dataset = load_dataset(path)
        teacher = teacher_stats(dataset)
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)

    # The real trial: targets (independent of the finger map) and pairs per finger map.
    cts = {tid: {prim: real_coupling_target(trial.primitive(prim), convention=conv,
                                            smoothing=sm) for prim in PRIMS}
           for tid, (conv, sm) in TARGETS.items()}
    pairs = {fmap: real_pairs(trial, finger_map=fmap, primitives=PRIMS)
             for fmap in args.finger_maps}
    rows = {prim: trial.primitive(prim).update_rows for prim in PRIMS}
    targets = {tid: {prim: cts[tid][prim].roll[rows[prim]] for prim in PRIMS}
               for tid in TARGETS}

    budget = QUICK_BUDGET if args.quick else DEFAULT_BUDGET
    preds: dict[str, dict[str, dict[int, np.ndarray]]] = {f: {} for f in args.finger_maps}
    wall: dict[str, float] = {}
    models_by_family = {}
    bar = tqdm(args.families, desc="train on simulation", disable=args.no_progress)
    for fam in bar:
        bar.set_postfix_str(fam)
        t0 = time.perf_counter()
        models = fit_final_models(dataset, family=fam, prims=PRIMS, seed=args.seed,
                                  budget=budget)
        wall[fam] = time.perf_counter() - t0
        models_by_family[fam] = models
        for fmap in args.finger_maps:
            preds[fmap][fam] = {prim: models[prim].predict(pairs[fmap][prim].dS,
                                                           pairs[fmap][prim].p,
                                                           pairs[fmap][prim].u)[:, 0]
                                for prim in PRIMS}
    bar.close()

    sc = {tid: {fmap: {fam: {str(prim): scores(preds[fmap][fam][prim], targets[tid][prim])
                             for prim in PRIMS} for fam in args.families}
                for fmap in args.finger_maps} for tid in TARGETS}
    real = {tid: {str(prim): trace_stats(cts[tid][prim].t[rows[prim]],
                                         cts[tid][prim].duration, targets[tid][prim])
                  for prim in PRIMS} for tid in TARGETS}

    replay_doc: dict[str, dict[str, Any]] = {}
    replay_curves: dict[str, dict[int, dict[str, np.ndarray]]] = {}
    if REPLAY_FAMILY in models_by_family:
        for fmap in args.finger_maps:
            replay_doc[fmap], replay_curves[fmap] = {}, {}
            for prim in PRIMS:
                ct = cts["primary"][prim]
                c_rows = hold_rows(preds[fmap][REPLAY_FAMILY][prim], rows[prim],
                                   trial.primitive(prim).n_rows)
                r = replay(ct, c_rows)
                s = ct.t / ct.duration
                replay_curves[fmap][prim] = {"s": s, "roll_deg": r.pop("roll_deg"),
                                             "human_deg": r.pop("human_deg")}
                replay_doc[fmap][str(prim)] = r

    labels = {fam: get_family(fam).label for fam in args.families}
    plotted = CHANNEL_NAMES.index(PLOTTED_ELECTRODE)
    perm_ref = channel_permutation(args.finger_maps[0])
    doc: dict[str, Any] = {
        "note": "The real C_target is a test set: no model, knob or selection saw it.",
        "command": shlex.join([Path(sys.argv[0]).name,
                               *(argv if argv is not None else sys.argv[1:])]),
        "dataset": str(path), "trial": trial.source, "seed": args.seed,
        "budget": vars(budget) if hasattr(budget, "__dict__") else str(budget),
        "quick": bool(args.quick), "families": list(args.families), "family_labels": labels,
        "finger_maps": list(args.finger_maps),
        "targets": {tid: {"convention": c, "smoothing": s} for tid, (c, s) in TARGETS.items()},
        "primary_target": "primary", "roll_axis": ROLL_AXIS,
        "scores": sc, "real": real, "teacher": teacher, "replay": replay_doc,
        "goals": {fmap: {"pmnn_sign_both_prims": all(
                             sc["primary"][fmap][REPLAY_FAMILY][str(p)]["sign_agrees"]
                             for p in PRIMS),
                         "pmnn_nmse_below_zero_both_prims": all(
                             sc["primary"][fmap][REPLAY_FAMILY][str(p)]["nmse"]
                             < sc["primary"][fmap][REPLAY_FAMILY][str(p)]["nmse_zero"]
                             for p in PRIMS)}
                  for fmap in args.finger_maps} if REPLAY_FAMILY in args.families else {},
        "wall_time_train_s": wall,
    }
    files = {"results": str(args.out / "results.json"), "table": str(args.out / "table.md")}
    if not args.no_figures:
        curves = {"real": {}, "pred": preds, "replay": replay_curves}
        for prim in PRIMS:
            ct = cts["primary"][prim]
            r = rows[prim]
            ds_real = pairs[args.finger_maps[0]][prim].dS[:, np.argsort(perm_ref)]
            curves["real"][prim] = {"s": ct.t[r] / ct.duration, "primary": targets["primary"][prim],
                                    "authors": targets["authors"][prim],
                                    "ds_plotted": ds_real[:, plotted]}
        files.update(plot_figures(args.out, doc, curves))
    doc["files"] = files
    doc["wall_time_s"] = time.perf_counter() - t_start
    table = format_tables(doc)
    (args.out / "table.md").write_text(table + "\n")
    atomic_write_json(args.out / "results.json", json.loads(json.dumps(doc, default=float)))
    print(table)
    print(f"wall time {doc['wall_time_s']:.1f} s; wrote", *files.values(), sep="\n  ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
