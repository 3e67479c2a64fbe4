"""Study what the simulator's physics costs under alternative solver settings and grasps.

The real-time factor of the scraping simulator is bounded by MuJoCo's contact solver
(``scripts/bench_sim.py`` reports the bound). This script reruns the same corrected demo
episodes (10 deg board, the scripted teacher) under each variant below and reports, per
variant, what it buys in speed and what it costs in physics:

* ``rtf``: simulated time / wall time of a full episode, median;
* ``physics_bound_rtf``: simulated time / time inside ``mj_step`` (MuJoCo's step timer);
* ``slip_mm``: the largest displacement of the tool in the hand over the episodes [mm];
* ``misalignment_p3_deg``: mean |roll misalignment| over primitive 3 [deg];
* ``unstable``: episodes in which the physics diverged.

Variants (``--variants``, default all):

``base``
    The calibrated scene (elliptic cones, impratio 100, Newton, 1/600 s).
``impratio30`` / ``impratio10_noslip5``
    Softer friction cones, without and with MuJoCo's noslip post-solver (noslip in place
    of a high impratio).
``pyramidal``
    Pyramidal friction cones.
``tolerance1e-6``
    A looser solver tolerance (the solver already needs about two Newton iterations).
``welded_tool``
    **A cost bound, not a model.** The 20 pad contacts are switched off and the tool is
    welded to the hand; only the edge touches the board. It has no tactile signal and its
    teacher no longer controls the blade's roll; it shows the speed of a grasp that costs
    the solver nothing.

Candidates of issue 15 that are not variants here, and why:

* **Contact exclusions.** The scene's ``contype``/``conaffinity`` already leave only the
  27 pairs that can touch (20 pads with the adapter, 7 edge spheres with the board): no
  pair is left to exclude, and an explicit ``<pair>`` list would name the same 27.
* **A 1/450 s step.** The 300 Hz control step must be a whole number of physics steps
  (``SimConfig.control_hz``): 450 / 300 = 1.5 is not; and 1/300 s (one substep) is above
  the scene's 2 ms stability bound (``SceneConfig.timestep``).
* **Pad count and size.** They set the tactile signal the calibration fitted; a change
  needs a new calibration, not a speed study.

No variant is adopted by this script: a variant replaces the default only if the
calibration bands (``tests/test_calibration_stats.py``), the slip and stability tests
and the closed-loop table all hold with it.

Writes ``DIR/results.json``, ``DIR/table.md`` and ``DIR/cost_vs_slip.png``.

Example::

    python scripts/study_sim_cost.py --out runs/study/sim_cost --episodes 3
"""

from __future__ import annotations

import argparse
import contextlib
import platform
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from asm_envs.atomic import atomic_write_json, atomic_write_text
from asm_envs.demos.records import METRIC_NAMES
from asm_envs.demos.timing import time_corrected_demo
from asm_envs.sim import ScrapingSim, SimConfig
from asm_envs.sim import simulator as simulator_module

RESULTS_VERSION = 1
_MIS = METRIC_NAMES.index("misalignment_deg")


@dataclass(frozen=True)
class Variant:
    """One physics variant: scene-config changes, ``mjOption`` overrides, or a weld."""

    name: str
    description: str
    scene: dict[str, Any] = field(default_factory=dict)
    option: dict[str, Any] = field(default_factory=dict)
    welded_tool: bool = False


VARIANTS = (
    Variant("base", "default: elliptic cones, impratio 100, Newton, 1/600 s"),
    Variant("impratio30", "impratio 30", scene={"impratio": 30.0}),
    Variant("impratio10_noslip5", "impratio 10 + 5 noslip iterations",
            scene={"impratio": 10.0}, option={"noslip_iterations": 5}),
    Variant("pyramidal", "pyramidal friction cones",
            option={"cone": mujoco.mjtCone.mjCONE_PYRAMIDAL}),
    Variant("tolerance1e-6", "solver tolerance 1e-6 (default 1e-8)",
            option={"tolerance": 1e-6}),
    Variant("welded_tool", "COST BOUND, NOT A MODEL: pad contacts off, tool welded to hand",
            welded_tool=True),
)
_BY_NAME = {v.name: v for v in VARIANTS}


def _welded(build: Callable[..., mujoco.MjSpec]) -> Callable[..., mujoco.MjSpec]:
    def build_welded(config: Any = None) -> mujoco.MjSpec:
        spec = build(config)
        for geom in spec.geoms:
            if geom.name.startswith("pad"):
                geom.contype = 0
                geom.conaffinity = 0
        spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                          name1="hand", name2="tool")
        return spec

    return build_welded


@contextlib.contextmanager
def _scene_builder(variant: Variant) -> Iterator[None]:
    """Swap the simulator's scene builder for the welded-tool bound while it is built.

    ``ScrapingSim`` compiles its model once, in ``__init__``; the swap lasts only that
    long, so no other simulator sees it.
    """
    if not variant.welded_tool:
        yield
        return
    original = simulator_module.build_spec
    simulator_module.build_spec = _welded(original)
    try:
        yield
    finally:
        simulator_module.build_spec = original


def make_sim(variant: Variant) -> ScrapingSim:
    """A simulator with ``variant`` applied (options set before the grasp settles)."""
    base = SimConfig()
    cfg = replace(base, scene=replace(base.scene, **variant.scene))
    with _scene_builder(variant):
        sim = ScrapingSim(cfg)
    for key, value in variant.option.items():
        setattr(sim.model.opt, key, value)
    return sim


def run_variant(variant: Variant, episodes: int, roll_deg: float) -> dict[str, Any]:
    """Time ``episodes`` corrected demos of ``variant`` and measure their physics."""
    sim = make_sim(variant)
    sim.reset(seed=0)  # settle the grasp outside the timings
    rtf, bound, slip, mis, unstable = [], [], [], [], 0
    for seed in range(episodes):
        run = time_corrected_demo(sim, roll_deg, seed)
        demo = run.demo
        rtf.append(run.rtf)
        bound.append(run.physics_bound_rtf)
        slip.append(demo.grasp_slip * 1e3)
        b2 = demo.plan_boundaries[1]
        mis.append(float(np.mean(np.abs(demo.metrics[b2:, _MIS]))))
        unstable += int(demo.sim_unstable)
    model = not variant.welded_tool
    # The weld pins the tool at its compile-time pose, not the settled grasp, and the teacher
    # no longer steers the blade: slip and misalignment mean nothing there.
    return {"description": variant.description, "model": model,
            "rtf": float(np.median(rtf)), "physics_bound_rtf": float(np.median(bound)),
            "slip_mm": float(np.max(slip)) if model else None,
            "misalignment_p3_deg": float(np.mean(mis)) if model else None,
            "unstable": unstable, "rtf_per_episode": rtf}


def format_table(results: dict[str, dict[str, Any]], roll_deg: float, episodes: int) -> str:
    """Markdown table of :func:`run_variant` results, with ratios against ``base``."""
    base = results.get("base")
    lines = [f"# Physics cost of the scraping simulator: {episodes} corrected episodes at "
             f"{roll_deg:g} deg per variant", "",
             "| variant | RTF | RTF / base | physics-only bound | max slip [mm] | "
             "P3 misalignment [deg] | unstable |", "|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        ratio = f"{r['rtf'] / base['rtf']:.2f}" if base else "-"
        label = name if r["model"] else f"{name} (cost bound, not a model)"
        slip = "n/a" if r["slip_mm"] is None else f"{r['slip_mm']:.2f}"
        mis = "n/a" if r["misalignment_p3_deg"] is None else f"{r['misalignment_p3_deg']:.2f}"
        lines.append(f"| {label} | {r['rtf']:.1f} | {ratio} | {r['physics_bound_rtf']:.1f} | "
                     f"{slip} | {mis} | {r['unstable']} |")
    return "\n".join(lines) + "\n"


def plot(results: dict[str, dict[str, Any]], path: Path) -> Path:
    """Scatter of real-time factor against grasp slip, one point per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name, r in results.items():
        if r["model"]:
            ax.scatter(r["slip_mm"], r["rtf"], s=50)
            ax.annotate(name, (r["slip_mm"], r["rtf"]), textcoords="offset points",
                        xytext=(5, 4), fontsize=8)
    xmin, xmax = ax.get_xlim()
    for name, r in results.items():
        if not r["model"]:  # no meaningful slip: a level, not a point
            ax.axhline(r["rtf"], color="tab:gray", ls=":", lw=1.2)
            ax.text(xmin, r["rtf"] + 0.5, f" {name}: cost bound, not a model", fontsize=8,
                    va="bottom", color="tab:gray")
    ax.axhline(60.0, color="k", ls="--", lw=0.8)
    ax.text(xmin, 60.5, " target RTF 60", fontsize=8, va="bottom")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(0.0, 66.0)
    ax.set_xlabel("max tool slip in the grasp [mm]")
    ax.set_ylabel("real-time factor (median)")
    ax.set_title(f"Speed vs grasp slip, {len(results)} physics variants")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, type=Path, help="output directory")
    ap.add_argument("--episodes", type=int, default=3, help="episodes per variant (default 3)")
    ap.add_argument("--roll", type=float, default=10.0, help="board roll [deg] (default 10)")
    ap.add_argument("--variants", nargs="+", default=[v.name for v in VARIANTS],
                    choices=[v.name for v in VARIANTS], metavar="NAME",
                    help="variants to run (default: all): " + ", ".join(_BY_NAME))
    ap.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error("--episodes must be >= 1")
    if not -20.0 <= args.roll <= 20.0:
        ap.error("--roll must be in [-20, 20] deg")
    from tqdm import tqdm

    results: dict[str, dict[str, Any]] = {}
    for name in tqdm(list(dict.fromkeys(args.variants)), desc="variants",
                     disable=args.no_progress):
        results[name] = run_variant(_BY_NAME[name], args.episodes, args.roll)
    args.out.mkdir(parents=True, exist_ok=True)
    doc = {"version": RESULTS_VERSION, "roll_deg": args.roll, "episodes": args.episodes,
           "variants": results, "mujoco": mujoco.__version__,
           "python": sys.version.split()[0], "machine": platform.machine()}
    table = format_table(results, args.roll, args.episodes)
    atomic_write_json(args.out / "results.json", doc)
    atomic_write_text(args.out / "table.md", table)
    plot(results, args.out / "cost_vs_slip.png")
    print(table)
    print(f"wrote {args.out / 'results.json'}, table.md, cost_vs_slip.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
