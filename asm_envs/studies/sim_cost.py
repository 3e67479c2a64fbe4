"""What the simulator's physics costs under alternative solver settings and grasps.

The real-time factor of the scraping simulator is bounded by MuJoCo's contact solver
(``asm-envs bench sim`` reports the bound). This study reruns the same corrected demo
episodes (10 deg board, the scripted teacher) under each :data:`VARIANTS` entry and
reports, per variant, what it buys in speed and what it costs in physics
(:func:`run_variant`). No variant is adopted here: a variant replaces the default only if
the calibration bands, the slip and stability tests and the closed-loop table all hold
with it.

``asm-envs bench sim-cost`` calls :func:`run_sim_cost_study`, prints its table and draws
:func:`asm_envs.studies.speed_figures.plot_cost_vs_slip`.
"""

from __future__ import annotations

import contextlib
import os
import platform
import sys
from collections.abc import Callable, Iterable, Iterator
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
from asm_envs.studies.speed_figures import plot_cost_vs_slip

__all__ = ["RESULTS_VERSION", "VARIANTS", "VARIANTS_BY_NAME", "Variant", "format_table",
           "make_sim", "run_sim_cost_study", "run_variant"]

RESULTS_VERSION = 1
_MIS = METRIC_NAMES.index("misalignment_deg")


@dataclass(frozen=True)
class Variant:
    """One physics variant: scene-config changes, ``mjOption`` overrides, or a weld.

    Attributes
    ----------
    name, description : str
    scene : dict
        ``SceneConfig`` fields to replace.
    option : dict
        ``model.opt`` attributes to set after the model is compiled.
    welded_tool : bool
        Switch the pad contacts off and weld the tool to the hand (a cost bound, not a
        model).
    """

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
#: :data:`VARIANTS` by name.
VARIANTS_BY_NAME = {v.name: v for v in VARIANTS}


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
    """Time ``episodes`` corrected demos of ``variant`` and measure their physics.

    Parameters
    ----------
    variant : Variant
    episodes : int
        Episodes (seeds ``0 .. episodes-1``).
    roll_deg : float
        Board roll [deg].

    Returns
    -------
    dict
        ``description``, ``model`` (False for a cost bound), ``rtf`` and
        ``physics_bound_rtf`` (medians), ``slip_mm`` (largest tool displacement in the
        hand [mm]), ``misalignment_p3_deg`` (mean |roll misalignment| over primitive 3
        [deg]; both None for a cost bound), ``unstable`` (episodes whose physics
        diverged), ``rtf_per_episode``.
    """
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


def run_sim_cost_study(out: str | os.PathLike[str], *, variants: Iterable[str],
                       episodes: int = 3, roll_deg: float = 10.0,
                       progress: bool = True) -> tuple[dict[str, Any], str]:
    """Run ``variants`` (names of :data:`VARIANTS`, duplicates once, in order) and write
    ``out/results.json``, ``out/table.md`` and ``out/cost_vs_slip.png``.

    Parameters
    ----------
    out : path-like
        Output directory (created).
    variants : iterable of str
        Variant names.
    episodes : int
        Episodes per variant.
    roll_deg : float
        Board roll [deg].
    progress : bool
        Show a tqdm bar over the variants.

    Returns
    -------
    (dict, str)
        The results document and the markdown table.
    """
    from tqdm import tqdm

    results: dict[str, dict[str, Any]] = {}
    for name in tqdm(list(dict.fromkeys(variants)), desc="variants", disable=not progress):
        results[name] = run_variant(VARIANTS_BY_NAME[name], episodes, roll_deg)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"version": RESULTS_VERSION, "roll_deg": roll_deg, "episodes": episodes,
           "variants": results, "mujoco": mujoco.__version__,
           "python": sys.version.split()[0], "machine": platform.machine()}
    table = format_table(results, roll_deg, episodes)
    atomic_write_json(out / "results.json", doc)
    atomic_write_text(out / "table.md", table)
    plot_cost_vs_slip(results, out / "cost_vs_slip.png")
    return doc, table
