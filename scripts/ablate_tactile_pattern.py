#!/usr/bin/env python
"""Ablation of the mechanisms behind the real robot's tactile pattern (issue 21, item 1).

On the robot one lateral electrode, RF6, rises and carries most of the deviation, and it
is several times its mirror image LF16. This script asks which physical mechanisms of the
simulation produce that pattern: it runs the scene with all candidate mechanisms on
(--base), then with each switched off in turn, and measures the electrode pattern against
both real trials (asm_envs.calibration.pattern).

The base row is the simulation's defaults (the calibration of issue 21), or the defaults
with --offset-mm / --edge-friction / --set overrides. Mechanisms (each row switches one
off):

* ``asymmetric grasp``: the blade sits off the adapter's centre along the pinch axis
  (SceneConfig.blade_offset), so the tool's weight, seen sideways once the hand rolls to
  the board, loads one finger more than the other; off = a centred blade;
* ``low edge friction``: the blade edge slides on the glossy board
  (SceneConfig.edge_friction); off = issue 10's 0.3, at which the edge sticks laterally
  while the force loop presses it down in primitive 2 and the tool is twisted in the grasp
  before the stroke;
* ``unequal fingers``: the two BioTacs pass different fractions of the load to their
  films (TactileConfig.finger_sensitivity); off = a matched pair;
* ``shear term``, ``torsion term``: the electrode model's shear and torsion drives
  (TactileConfig.shear_gain, torsion_gain); off = 0;
* ``protocol``: the corrected demos run the roll-torque loop at 0 N m and the nominal
  unrolls that define S_expected do not, as on the robot; off = the unrolls run it too.

Per variant: a small skill (--demos nominal demos, as many unrolls) under that variant
gives S_expected; --trials corrected demos at each real trial's tilt (+2.5 and about +6.25
deg) give dS. Reported per tilt and primitive: the cosine of the mean-dS pattern with the
real trial at that tilt, the strongest electrode and its mean, RF6's power share, RF6 / LF16
and the RMS of dS. The tilt reaches the sensor only through contact physics: no variant
reads it.

This is a diagnosis, not a calibration: nothing is fitted here (the base row's knobs come
from scripts/fit_tactile.py; docs/tactile_pattern.md). The row ``issue10`` is the whole
earlier calibration (issue 10's scene and sensor), for comparison.

Outputs in --out: results.json, table.md (also printed) and ablation.png.

Examples
--------
  python scripts/ablate_tactile_pattern.py --out runs/ablation
  python scripts/ablate_tactile_pattern.py --out /tmp/abl --rows base --trials 1 --demos 2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

#: Row id -> (label, what is switched off).
ROWS: dict[str, tuple[str, str]] = {
    "base": ("all mechanisms on", "-"),
    "no_asymmetry": ("centred blade", "asymmetric grasp"),
    "no_low_friction": ("edge friction 0.3", "low edge friction"),
    "equal_fingers": ("finger_sensitivity = (1, 1)", "unequal fingers"),
    "no_shear": ("shear_gain = 0", "shear term"),
    "no_torsion": ("torsion_gain = 0", "torsion term"),
    "no_protocol": ("unrolls with the roll-torque loop", "protocol difference"),
    "issue10": ("issue 10's calibration", "every change of issue 21"),
}

#: Issue 10's calibration (asm-envs 0.2, env ids -v0): its scene knobs that issue 21
#: changed, and its whole electrode model.
ISSUE10_SCENE: dict[str, float] = {"blade_offset": 0.0, "edge_friction": 0.3}
ISSUE10_TACTILE: dict[str, Any] = {
    "kernel_sigma_m": 0.00363, "normal_power": 1.0, "normal_gain": 382.0,
    "shear_gain": -391.0, "torsion_gain": 19990.0, "film_counts": 168.0,
    "divider_ratio": 2.57, "baseline_counts": (240.0, 440.0), "lowpass_hz": 3.64,
    "noise_std_counts": 0.362, "drift_std_counts": 0.487, "finger_sensitivity": (1.0, 1.0)}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("runs/ablation"),
                   help="output directory (default runs/ablation)")
    p.add_argument("--rows", nargs="+", default=list(ROWS), choices=list(ROWS),
                   metavar="ROW", help=f"rows to run (default all: {', '.join(ROWS)})")
    p.add_argument("--offset-mm", type=float, default=None,
                   help="blade offset along the pinch axis of the base row [mm] "
                        "(negative: toward finger 0 = RF; within +-6; default: "
                        "SceneConfig's)")
    p.add_argument("--edge-friction", type=float, default=None,
                   help="edge-board friction of the base row (default: SceneConfig's)")
    p.add_argument("--set", action="append", default=[], metavar="GROUP.FIELD=VALUE",
                   help="override a numeric knob in every row, e.g. tactile.normal_gain=120 "
                        "or scene.grip_force=4 (GROUP: scene or tactile; repeatable)")
    p.add_argument("--demos", type=int, default=3,
                   help="nominal demos (and unrolls) of each variant's skill (default 3)")
    p.add_argument("--trials", type=int, default=2,
                   help="corrected demos per tilt and variant (default 2)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--no-figures", action="store_true", help="write no PNG")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    a = p.parse_args(argv)
    if a.offset_mm is not None and not -6.0 <= a.offset_mm <= 6.0:
        p.error(f"--offset-mm={a.offset_mm} is out of range; allowed: [-6, 6] (the adapter)")
    if a.edge_friction is not None and not 0.0 <= a.edge_friction <= 10.0:
        p.error(f"--edge-friction={a.edge_friction} is out of range; allowed: [0, 10]")
    for name in ("demos", "trials"):
        if getattr(a, name) < 1:
            p.error(f"--{name}={getattr(a, name)} is out of range; allowed: >= 1")
    a.overrides = {}
    for item in a.set:
        key, _, value = item.partition("=")
        group, _, field = key.partition(".")
        try:
            a.overrides[(group, field)] = float(value)
        except ValueError:
            p.error(f"--set {item!r} is out of range; allowed: GROUP.FIELD=NUMBER")
        if group not in ("scene", "tactile") or not field:
            p.error(f"--set {item!r} is out of range; allowed: scene.FIELD or tactile.FIELD")
    return a


def variant(row: str, args: argparse.Namespace) -> tuple[Any, bool]:
    """The SimConfig of a row and whether its unrolls run the roll-torque loop."""
    from asm_envs.sim.scene import SceneConfig
    from asm_envs.sim.simulator import SimConfig
    from asm_envs.sim.tactile import TactileConfig

    scene: dict[str, Any] = {}
    if args.offset_mm is not None:
        scene["blade_offset"] = args.offset_mm * 1e-3
    if args.edge_friction is not None:
        scene["edge_friction"] = args.edge_friction
    tact: dict[str, Any] = {}
    extra = {g: {f: v for (gg, f), v in args.overrides.items() if gg == g}
             for g in ("scene", "tactile")}
    if row == "no_asymmetry":
        scene["blade_offset"] = 0.0
    elif row == "no_low_friction":
        scene["edge_friction"] = ISSUE10_SCENE["edge_friction"]
    elif row == "equal_fingers":
        tact["finger_sensitivity"] = (1.0, 1.0)
    elif row == "no_shear":
        tact["shear_gain"] = 0.0
    elif row == "no_torsion":
        tact["torsion_gain"] = 0.0
    elif row == "issue10":
        scene, tact = dict(ISSUE10_SCENE), dict(ISSUE10_TACTILE)
    try:
        cfg = SimConfig(scene=dataclasses.replace(SceneConfig(), **{**extra["scene"], **scene}),
                        tactile=dataclasses.replace(TactileConfig(),
                                                    **{**extra["tactile"], **tact}))
    except TypeError as exc:  # an unknown field name
        raise SystemExit(f"error: --set: {exc}") from None
    return cfg, row == "no_protocol"


def real_patterns() -> dict[float, dict[int, np.ndarray]]:
    """Per real trial tilt [deg]: its recording's dS per primitive, in the sim's order."""
    from asm_envs.calibration.dataset_stats import shipped_trials_in_sim_order

    return {tilt: v["dS"] for tilt, v in shipped_trials_in_sim_order().items()}


def measure(row: str, args: argparse.Namespace, real: dict[float, dict[int, np.ndarray]]
            ) -> dict[str, Any]:
    """The pattern statistics of one row at every real trial's tilt."""
    from asm_envs.calibration import SIM_CHANNEL_NAMES
    from asm_envs.calibration.pattern import (
        mean_ds_pattern,
        pattern_cosine,
        pattern_statistics,
        pinned_fractions,
    )
    from asm_envs.datasets.pairs import extract_pairs
    from asm_envs.demos import build_skill
    from asm_envs.demos.collect import collect_demo
    from asm_envs.sim.simulator import ScrapingSim

    cfg, proto = variant(row, args)
    skill = build_skill(seed=args.seed, n_demos=args.demos, progress=False, sim=ScrapingSim(cfg),
                        unroll_roll_compliance=proto)
    res: dict[str, Any] = {}
    for tilt, rds in real.items():
        ds: dict[int, list[np.ndarray]] = {2: [], 3: []}
        above_rest: list[np.ndarray] = []  # primitives 2-3, counts above each resting value
        for k in range(args.trials):
            sim = ScrapingSim(cfg)
            demo = collect_demo(tilt, k, seed=args.seed, mode="corrected", plan=skill.plan(),
                                sim=sim)
            pairs = extract_pairs(demo, skill)
            for p in ds:
                ds[p].append(pairs[p].dS)
            b1 = int(demo.segments[1]) // sim.tactile_every
            above_rest.append(demo.tactile[b1:].astype(np.float64)
                              - sim.tactile_model.baseline.reshape(-1))
        st = pattern_statistics(ds, names=SIM_CHANNEL_NAMES)
        pinned = pinned_fractions(above_rest, cfg.tactile.response_range)
        per = {}
        for p in (2, 3):
            s = st["primitives"][p]
            per[str(p)] = {
                "cosine": pattern_cosine(np.asarray(s["pattern"]), mean_ds_pattern(rds[p])),
                "strongest": s["strongest"]["name"], "strongest_mean": s["strongest"]["mean"],
                "rf6_share": s["electrode"]["power_share"], "rf6": s["electrode"]["mean"],
                "lf16": s["mirror"]["mean"], "ratio": s["ratio"], "rms": s["rms"],
                "pattern": s["pattern"]}
        per["pinned"] = {"max": float(pinned.max()),
                         "n_over_0.1": int(np.sum(pinned > 0.1)),
                         "n_over_0.9": int(np.sum(pinned > 0.9))}
        res[f"{tilt:g}"] = per
    return res


def format_table(doc: dict[str, Any]) -> str:
    """One line per row, tilt and primitive."""
    head = ("| row | switched off | tilt [deg] | prim | cosine with real | strongest | "
            "RF6 share | RF6 / LF16 | RMS [counts] (real) |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for row, res in doc["rows"].items():
        for tilt, per in res.items():
            for p, s in per.items():
                if p == "pinned":
                    continue
                ratio = "-" if s["ratio"] is None else f"{s['ratio']:.2f}"
                lines.append(
                    f"| {ROWS[row][0]} | {ROWS[row][1]} | {tilt} | {p} | {s['cosine']:+.2f} | "
                    f"{s['strongest']} {s['strongest_mean']:+.0f} | {s['rf6_share']:.2f} | "
                    f"{ratio} ({s['rf6']:+.0f} / {s['lf16']:+.0f}) | {s['rms']:.1f} "
                    f"({doc['real_rms'][tilt][p]:.1f}) |")
    lines += ["", "| row | tilt [deg] | channels pinned > 10 % / > 90 % of primitives 2-3 "
              "| largest pinned fraction |", "|---|---|---|---|"]
    for row, res in doc["rows"].items():
        for tilt, per in res.items():
            pn = per["pinned"]
            lines.append(f"| {ROWS[row][0]} | {tilt} | {pn['n_over_0.1']} / {pn['n_over_0.9']} "
                         f"| {pn['max']:.2f} |")
    return "\n".join(lines)


def plot(out: Path, doc: dict[str, Any], real: dict[float, dict[int, np.ndarray]]) -> str:
    """The mean-dS patterns per electrode: real vs the base row vs today's defaults."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from asm_envs.calibration import SIM_CHANNEL_NAMES
    from asm_envs.calibration.pattern import mean_ds_pattern

    tilts = list(real)
    fig, axes = plt.subplots(len(tilts), 2, figsize=(14, 3.2 * len(tilts)), squeeze=False)
    x = np.arange(len(SIM_CHANNEL_NAMES))
    for i, tilt in enumerate(tilts):
        for j, p in enumerate((2, 3)):
            ax = axes[i][j]
            ref = mean_ds_pattern(real[tilt][p])
            ax.bar(x - 0.27, ref, 0.27, label="real", color="k")
            for k, (row, color) in enumerate((("base", "tab:red"), ("issue10", "tab:blue"))):
                if row in doc["rows"]:
                    sim = doc["rows"][row][f"{tilt:g}"][str(p)]["pattern"]
                    ax.bar(x + 0.27 * k, sim, 0.27, label=ROWS[row][0], color=color)
            ax.set_title(f"{tilt:g} deg, primitive {p}: mean dS per electrode")
            ax.set_xticks(x, SIM_CHANNEL_NAMES, rotation=90, fontsize=6)
            ax.axhline(0, color="0.6", lw=0.5)
            ax.set_ylabel("counts")
            if i == 0 and j == 0:
                ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "ablation.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def run(args: argparse.Namespace, argv: list[str] | None) -> int:
    """Run the rows and write the outputs."""
    from tqdm.auto import tqdm

    from asm_envs.atomic import atomic_write_json
    from asm_envs.sim.scene import SceneConfig
    from asm_envs.sim.tactile import TactileConfig

    t0 = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    real = real_patterns()
    doc: dict[str, Any] = {
        "command": shlex.join([Path(sys.argv[0]).name,
                               *(argv if argv is not None else sys.argv[1:])]),
        "offset_mm": args.offset_mm, "edge_friction": args.edge_friction,
        "defaults": {"scene": {k: getattr(SceneConfig(), k) for k in ISSUE10_SCENE},
                     "tactile": {k: getattr(TactileConfig(), k) for k in ISSUE10_TACTILE}},
        "overrides": {f"{g}.{f}": v for (g, f), v in args.overrides.items()},
        "demos": args.demos, "trials": args.trials, "seed": args.seed,
        "real_rms": {f"{t:g}": {str(p): float(np.sqrt(np.mean(v[p] ** 2))) for p in (2, 3)}
                     for t, v in real.items()},
        "rows": {},
    }
    for row in tqdm(args.rows, desc="ablation rows", disable=args.no_progress):
        doc["rows"][row] = measure(row, args, real)
    files = {"results": str(args.out / "results.json"), "table": str(args.out / "table.md")}
    if not args.no_figures:
        files["figure"] = plot(args.out, doc, real)
    doc["files"] = files
    doc["wall_time_s"] = time.perf_counter() - t0
    table = format_table(doc)
    (args.out / "table.md").write_text(table + "\n")
    atomic_write_json(args.out / "results.json", json.loads(json.dumps(doc, default=float)))
    print(table)
    print("wrote", *files.values(), sep="\n  ")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: run(args, argv))


if __name__ == "__main__":
    sys.exit(main())
