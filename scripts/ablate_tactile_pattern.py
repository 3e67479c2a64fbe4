#!/usr/bin/env python
"""Ablation of the mechanisms behind the real robot's tactile pattern (issues 21 and 30).

On the robot one lateral electrode, RF6, rises and carries most of the deviation, at
positive tilts and, on the authors' other trials, at negative ones too: the tilt's sign
sits in the smaller channels. This script asks which physical mechanisms of the
simulation produce that pattern: it runs the scene with all candidate mechanisms on
(the ``base`` row), then with each switched off in turn, at both tilt signs, and
measures the electrode pattern against both real trials (asm_envs.calibration.pattern).

Geometry (--geometry). ``robot`` (default, issue 30): the paper robot's own grasp,
pinching across the stroke with the hand tilted forward (docs/robot_grasp.md), matched
fingers, the edge friction at 0.3 (steel on a glossy board under dry-erase ink, within
the lubricated-to-dry glass-on-metal range 0.2-0.7), the teacher pressing on the hand
(--push-lever, 0.04 m), the contact loads averaged over each tactile period, and the
electrode model's defaults (issue 30's calibration): the -v2 simulator. ``v1``: the -v1
scene and its calibration (scene.V1_GRASP, tactile.V1_TACTILE, a pure-torque teacher,
instant loads), with issue 21's rows. Rows of the robot geometry (each
switches one thing off, or swaps an assumption for its alternative):

* ``no_press``: the teacher's push is a pure torque about y instead of a press on one
  side of the hand (DemonstratorConfig.push_lever = 0); with the press the z force loop
  lets the board carry it, whichever way the board tilts;
* ``no_protocol``: the nominal unrolls that define S_expected run the roll-torque loop
  too, as the corrected demos do (on the robot only the corrected demos ran it);
* ``linear_skin``: a film whose largest rise equals its deepest fall (divider_ratio 1),
  so compression moves an electrode no more than release does;
* ``no_shear``, ``no_torsion``: the electrode model's shear and torsion drives off;
* ``vertical_blade``: the blade leaves the adapter straight down, to meet the board
  square, instead of along the approach axis (an assumption's alternative);
* ``mirrored_mounting``: the lateral electrodes mirrored (TactileConfig.mounting), the
  mounting the finger's geometry does not give (a diagnostic, never a result);
* ``pinch_y``: the -v1 grasp, pinching along the stroke with the fingers straight down,
  with the robot row's other knobs;
* ``issue21``: the whole -v1 calibration (its scene, sensor and pure-torque teacher).

The edge meeting the board at a corner is not a row: no switch removes it without
changing the task (the teacher would have to know the tilt before contact).

Per row: a small skill (--demos nominal demos, as many unrolls) under that row gives
S_expected; --trials corrected demos at each tilt of --tilts give dS. Reported per tilt
and primitive: RF6's mean and whether it rises, the strongest electrode, RF6's power
share, the RMS of dS, the cosine of the mean-dS pattern with the real trial at that tilt
(at a negative tilt: with the real trial at the same magnitude, labelled so; over the
trial's sound channels only, so the hand-208 trial's duplicated LF channels count for
nothing), and the channels that carry the tilt's sign (the largest odd part between a
tilt and its negative). The tilt reaches the sensor only through contact physics: no row
reads it.

This is a diagnosis, not a calibration: nothing is fitted here.

Outputs in --out: results.json, table.md (also printed) and ablation.png.

Examples
--------
  python scripts/ablate_tactile_pattern.py --out runs/ablation
  python scripts/ablate_tactile_pattern.py --out /tmp/abl --rows base --trials 1 --demos 2
  python scripts/ablate_tactile_pattern.py --geometry v1 --out runs/ablation_v1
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

#: Row id -> (label, what is switched off), per geometry.
ROWS_BY_GEOMETRY: dict[str, dict[str, tuple[str, str]]] = {
    "robot": {
        "base": ("all mechanisms on", "-"),
        "no_press": ("teacher's push a pure torque", "the press on one side of the hand"),
        "no_protocol": ("unrolls with the roll-torque loop", "protocol difference"),
        "linear_skin": ("divider_ratio = 1", "convex film law"),
        "no_shear": ("shear_gain = 0", "shear term"),
        "no_torsion": ("torsion_gain = 0", "torsion term"),
        "vertical_blade": ("blade straight down", "blade along the approach"),
        "mirrored_mounting": ("lateral electrodes mirrored", "the finger's mounting"),
        "pinch_y": ("-v1 grasp (pinch along y)", "the robot's grasp"),
        "issue21": ("issue 21's calibration", "every change of issue 30"),
    },
    "v1": {
        "base": ("all mechanisms on", "-"),
        "no_asymmetry": ("centred blade", "asymmetric grasp"),
        "no_low_friction": ("edge friction 0.3", "low edge friction"),
        "equal_fingers": ("finger_sensitivity = (1, 1)", "unequal fingers"),
        "no_shear": ("shear_gain = 0", "shear term"),
        "no_torsion": ("torsion_gain = 0", "torsion term"),
        "no_protocol": ("unrolls with the roll-torque loop", "protocol difference"),
        "issue10": ("issue 10's calibration", "every change of issue 21"),
    },
}
#: Every row id of either geometry (for --rows).
ROWS: dict[str, tuple[str, str]] = {k: v for rows in ROWS_BY_GEOMETRY.values()
                                    for k, v in rows.items()}
#: Default tilts [deg]: both real trials' and two negative ones.
DEFAULT_TILTS = (2.5, 6.25, -2.5, -5.0)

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
    p.add_argument("--geometry", choices=list(ROWS_BY_GEOMETRY), default="robot",
                   help="the grasp of the base row (default robot: the paper robot's)")
    p.add_argument("--rows", nargs="+", default=None, choices=list(ROWS), metavar="ROW",
                   help="rows to run (default: all of the geometry's; robot: "
                        f"{', '.join(ROWS_BY_GEOMETRY['robot'])}; v1: "
                        f"{', '.join(ROWS_BY_GEOMETRY['v1'])})")
    p.add_argument("--tilts", nargs="+", type=float, default=list(DEFAULT_TILTS),
                   metavar="DEG", help="board rolls of the corrected demos [deg] (default "
                                       f"{' '.join(f'{t:g}' for t in DEFAULT_TILTS)})")
    from asm_envs.sim.knob_ranges import DEMO_KNOB_RANGES, ROBOT_PUSH_LEVER

    lever = DEMO_KNOB_RANGES["push_lever"]
    p.add_argument("--push-lever", type=float, default=ROBOT_PUSH_LEVER,
                   help="lever of the teacher's press in the robot rows [m] (default "
                        f"{ROBOT_PUSH_LEVER:g}; within {lever.low:g}-{lever.high:g})")
    p.add_argument("--offset-mm", type=float, default=None,
                   help="blade offset along the pinch axis of the base row [mm] "
                        "(negative: toward finger 0 = RF; within +-6; default: the "
                        "geometry's)")
    p.add_argument("--edge-friction", type=float, default=None,
                   help="edge-board friction of the base row (default: the geometry's)")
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
    if a.rows is None:
        a.rows = list(ROWS_BY_GEOMETRY[a.geometry])
    wrong = [r for r in a.rows if r not in ROWS_BY_GEOMETRY[a.geometry]]
    if wrong:
        p.error(f"--rows {' '.join(wrong)} is out of range; allowed for --geometry "
                f"{a.geometry}: {', '.join(ROWS_BY_GEOMETRY[a.geometry])}")
    if a.offset_mm is not None and not -6.0 <= a.offset_mm <= 6.0:
        p.error(f"--offset-mm={a.offset_mm} is out of range; allowed: [-6, 6] (the adapter)")
    if a.edge_friction is not None and not 0.0 <= a.edge_friction <= 10.0:
        p.error(f"--edge-friction={a.edge_friction} is out of range; allowed: [0, 10]")
    if not lever.contains(a.push_lever):
        p.error(f"--push-lever={a.push_lever} is out of range; allowed: "
                f"[{lever.low:g}, {lever.high:g}] m")
    if any(not -20.0 <= t <= 20.0 for t in a.tilts):
        p.error(f"--tilts {a.tilts} is out of range; allowed: each in [-20, 20] deg")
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


def variant(row: str, args: argparse.Namespace) -> tuple[Any, Any, bool]:
    """The SimConfig, the DemonstratorConfig of a row and whether its unrolls run the
    roll-torque loop."""
    from asm_envs.demos.demonstrator import DemonstratorConfig
    from asm_envs.sim.scene import V1_GRASP, SceneConfig
    from asm_envs.sim.simulator import SimConfig
    from asm_envs.sim.tactile import V1_TACTILE, TactileConfig

    # The defaults are the robot's grasp (-v2); the -v1 rows rebuild the -v1 simulator:
    # its scene, its electrode model, its pure-torque teacher and its instant tactile loads.
    scene: dict[str, Any] = {}
    tact: dict[str, Any] = {}
    lever = args.push_lever
    sim_kw: dict[str, Any] = {}  # the SimConfig defaults: -v2's averaged tactile loads
    if args.geometry == "v1" or row == "issue21":
        scene, tact, lever = dict(V1_GRASP), dict(V1_TACTILE), 0.0
        sim_kw["tactile_average"] = False
    if args.offset_mm is not None:
        scene["blade_offset"] = args.offset_mm * 1e-3
    if args.edge_friction is not None:
        scene["edge_friction"] = args.edge_friction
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
        scene, tact = {**V1_GRASP, **ISSUE10_SCENE}, dict(ISSUE10_TACTILE)
    elif row == "no_press":
        lever = 0.0
    elif row == "linear_skin":
        # kappa = 1: the film's largest rise equals its deepest fall
        tact["divider_ratio"] = 1.0
    elif row == "vertical_blade":
        scene["blade_direction"] = "vertical"
    elif row == "mirrored_mounting":
        tact["mounting"] = "mirrored"
    elif row == "pinch_y":
        scene.update(pinch_axis="y", approach_deg=90.0)
    try:
        knobs = {**extra["tactile"], **tact}
        if row == "linear_skin":
            # a symmetric film has a deeper fall: rest the electrodes where it fits the ADC
            from asm_envs.sim.tactile import film_response_range

            base = TactileConfig()
            top, bottom = film_response_range(knobs.get("film_counts", base.film_counts),
                                              knobs["divider_ratio"])
            spread = base.baseline_counts[1] - base.baseline_counts[0]
            knobs["baseline_counts"] = (bottom, min(bottom + spread, 4095.0 - top))
        tcfg = dataclasses.replace(TactileConfig(), **knobs)
        cfg = SimConfig(scene=dataclasses.replace(SceneConfig(), **{**extra["scene"], **scene}),
                        tactile=tcfg, **sim_kw)
    except TypeError as exc:  # an unknown field name
        raise SystemExit(f"error: --set: {exc}") from None
    except ValueError as exc:
        raise SystemExit(f"error: row {row}: {exc}") from None
    return cfg, DemonstratorConfig(push_lever=lever), row == "no_protocol"


def real_patterns() -> dict[float, dict[str, Any]]:
    """Per real trial tilt [deg]: its dS per primitive in the sim's order, and the sim's
    channels that are sound on that trial (a boolean mask)."""
    from asm_envs.calibration.dataset_stats import shipped_trials_in_sim_order

    return {tilt: {"dS": v["dS"], "sound": v["sound"]}
            for tilt, v in shipped_trials_in_sim_order().items()}


def real_at(real: dict[float, dict[str, Any]], tilt: float) -> tuple[float | None, str]:
    """The real trial to compare a tilt with: the same tilt, else the same magnitude."""
    for t in real:
        if abs(t - tilt) < 1e-9:
            return t, "same tilt"
    for t in real:
        if abs(t + tilt) < 1e-9:
            return t, "the real trial at the opposite tilt"
    return None, "no real trial at this tilt's magnitude"


def measure(row: str, args: argparse.Namespace, real: dict[float, dict[str, Any]]
            ) -> dict[str, Any]:
    """The pattern statistics of one row at every tilt of ``args.tilts``."""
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

    cfg, teacher, proto = variant(row, args)
    skill = build_skill(seed=args.seed, n_demos=args.demos, progress=False, sim=ScrapingSim(cfg),
                        unroll_roll_compliance=proto)
    res: dict[str, Any] = {}
    for tilt in args.tilts:
        ds: dict[int, list[np.ndarray]] = {2: [], 3: []}
        above_rest: list[np.ndarray] = []  # primitives 2-3, counts above each resting value
        for k in range(args.trials):
            sim = ScrapingSim(cfg)
            demo = collect_demo(tilt, k, seed=args.seed, mode="corrected", plan=skill.plan(),
                                sim=sim, config=teacher)
            pairs = extract_pairs(demo, skill)
            for p in ds:
                ds[p].append(pairs[p].dS)
            b1 = int(demo.segments[1]) // sim.tactile_every
            above_rest.append(demo.tactile[b1:].astype(np.float64)
                              - sim.tactile_model.baseline.reshape(-1))
        st = pattern_statistics(ds, names=SIM_CHANNEL_NAMES)
        pinned = pinned_fractions(above_rest, cfg.tactile.response_range)
        ref, how = real_at(real, tilt)
        per: dict[str, Any] = {}
        for p in (2, 3):
            s = st["primitives"][p]
            cos = None
            if ref is not None:
                mask = real[ref]["sound"]
                cos = pattern_cosine(np.asarray(s["pattern"])[mask],
                                     mean_ds_pattern(real[ref]["dS"][p])[mask])
            per[str(p)] = {
                "cosine": cos, "cosine_against": how if ref is not None else None,
                "strongest": s["strongest"]["name"], "strongest_mean": s["strongest"]["mean"],
                "rf6_share": s["electrode"]["power_share"], "rf6": s["electrode"]["mean"],
                "rf6_rises": bool(s["electrode"]["mean"] > 0.0), "rms": s["rms"],
                "pattern": s["pattern"]}
        per["pinned"] = {"max": float(pinned.max()),
                         "n_over_0.1": int(np.sum(pinned > 0.1)),
                         "n_over_0.9": int(np.sum(pinned > 0.9))}
        res[f"{tilt:g}"] = per
    res["sign_carriers"] = sign_carriers(res, args.tilts)
    return res


def sign_carriers(res: dict[str, Any], tilts: list[float], n: int = 4
                  ) -> dict[str, dict[str, list[Any]]]:
    """Per pair (tilt, -tilt) and primitive: the channels of the largest odd part.

    The odd part of a channel's mean ``dS`` is ``(m(+t) - m(-t)) / 2``: what flips with the
    tilt's sign. Its even part ``(m(+t) + m(-t)) / 2`` is what both signs share.
    """
    from asm_envs.calibration import SIM_CHANNEL_NAMES

    out: dict[str, dict[str, list[Any]]] = {}
    for t in tilts:
        if t <= 0 or f"{-t:g}" not in res:
            continue
        for p in ("2", "3"):
            a = np.asarray(res[f"{t:g}"][p]["pattern"])
            b = np.asarray(res[f"{-t:g}"][p]["pattern"])
            odd, even = 0.5 * (a - b), 0.5 * (a + b)
            top = np.argsort(-np.abs(odd))[:n]
            out.setdefault(f"{t:g}", {})[p] = [
                [SIM_CHANNEL_NAMES[i], float(odd[i]), float(even[i])] for i in top]
    return out


def format_table(doc: dict[str, Any]) -> str:
    """One line per row, tilt and primitive; the channels that carry the sign; pinning."""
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
    """The mean-dS patterns per electrode at every tilt: real (at the tilt's magnitude)
    against the base row and the earlier calibration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from asm_envs.calibration import SIM_CHANNEL_NAMES
    from asm_envs.calibration.pattern import mean_ds_pattern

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
        "geometry": args.geometry, "tilts": list(args.tilts), "push_lever": args.push_lever,
        "offset_mm": args.offset_mm, "edge_friction": args.edge_friction,
        "defaults": {"scene": {k: getattr(SceneConfig(), k) for k in ISSUE10_SCENE},
                     "tactile": {k: getattr(TactileConfig(), k) for k in ISSUE10_TACTILE}},
        "overrides": {f"{g}.{f}": v for (g, f), v in args.overrides.items()},
        "demos": args.demos, "trials": args.trials, "seed": args.seed,
        "real_rms": {f"{t:g}": {str(p): float(np.sqrt(np.mean(v["dS"][p] ** 2)))
                                for p in (2, 3)} for t, v in real.items()},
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
