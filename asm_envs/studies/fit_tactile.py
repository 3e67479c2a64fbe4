"""Fit the electrode model's knobs to the real robot trials' tactile statistics.

:func:`fit_tactile` is ``asm-envs fit-tactile``: it records the contact loads once
(:mod:`asm_envs.studies.tactile_recording`), then searches the knobs' unit box
(:mod:`asm_envs.studies.tactile_knobs`) with CMA-ES or Nelder-Mead (:func:`search`) for
the smallest objective (:mod:`asm_envs.studies.tactile_objective`), and writes the fitted
knobs, the statistics they give and the real ones to ``OUT/fit.json``.
:func:`format_fit_report` is what the command prints.

The physics of the recording is the default SimConfig's with the grasp of ``geometry``
and ``scene_overrides``; those are not fitted here. ``S_expected`` is the mean trace of
the nominal unrolls (the pipeline fits a DMP to that mean; the difference is below the
noise).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize
from tqdm.auto import tqdm

from asm_envs._checks import fail
from asm_envs.atomic import atomic_write_json
from asm_envs.calibration.dataset_stats import real_statistics
from asm_envs.calibration.pattern import pinned_fractions
from asm_envs.demos.demonstrator import DemonstratorConfig
from asm_envs.sim import ScrapingSim
from asm_envs.sim.knob_ranges import DEMO_KNOB_RANGES, TACTILE_KNOB_RANGES, at_bound
from asm_envs.sim.scene import V1_GRASP, SceneConfig
from asm_envs.sim.simulator import SimConfig
from asm_envs.studies.tactile_knobs import (
    KNOBS,
    feasible_start,
    fit_base,
    knob,
    read_start_config,
    to_config,
    to_unit,
)
from asm_envs.studies.tactile_objective import (
    INFEASIBLE,
    distance,
    pattern_penalty,
    real_patterns,
    simulated_patterns,
    simulated_statistics,
)
from asm_envs.studies.tactile_recording import (
    DATASET_SETTINGS,
    PATTERN_SETTINGS,
    load_or_record,
    simulate_recording,
)

__all__ = ["METHODS", "OBJECTIVES", "fit_tactile", "format_fit_report", "recording_sim",
           "search"]

#: The optimisers: CMA-ES (global, the cma package) or Nelder-Mead (local).
METHODS = ("cma", "nelder-mead")
#: What the fit matches: issue 10's sign-blind statistics of the first real trial only,
#: or also issue 21's pattern targets on both real trials.
OBJECTIVES = ("stats", "stats+pattern")


def recording_sim(geometry: str = "robot", blade: str = "approach",
                  tactile_average: bool = True,
                  scene_overrides: Mapping[str, float] | None = None) -> ScrapingSim:
    """The simulator of the recording.

    Parameters
    ----------
    geometry : {"robot", "v1"}
        The paper robot's grasp (the default scene, docs/robot_grasp.md) or the -v1
        scene's (:data:`~asm_envs.sim.scene.V1_GRASP`).
    blade : {"approach", "vertical"}
        With ``geometry="robot"``: the blade along the approach axis or straight down.
    tactile_average : bool
        Contact loads averaged over each tactile period (-v2), or at the sample's instant.
    scene_overrides : mapping, optional
        SceneConfig field -> value, over the geometry's.
    """
    base_cfg = SimConfig(tactile_average=tactile_average)
    # the default scene is the robot's grasp (docs/robot_grasp.md)
    grasp = {"blade_direction": blade} if geometry == "robot" else dict(V1_GRASP)
    return ScrapingSim(dataclasses.replace(
        base_cfg, scene=dataclasses.replace(base_cfg.scene,
                                            **{**grasp, **(scene_overrides or {})})))


def search(objective: Callable[[np.ndarray], float], x0: np.ndarray, *, method: str,
           iterations: int, popsize: int, sigma: float, seed: int, bar: Any) -> None:
    """Minimise ``objective`` over the unit box from ``x0``; the caller keeps the best.

    Parameters
    ----------
    objective : callable
        Point of the box -> score.
    x0 : ndarray
        The start.
    method : {"cma", "nelder-mead"}
        CMA-ES (bounds [0, 1], seeded ``seed + 1``) or Nelder-Mead.
    iterations : int
        CMA-ES generations or Nelder-Mead iterations.
    popsize : int
        CMA-ES population.
    sigma : float
        CMA-ES initial step in the unit box.
    seed : int
        The fit's master seed.
    bar : tqdm
        Advanced once per iteration.
    """
    if method == "cma":
        import cma

        # tolflatfitness: infeasible candidates (a range outside the ADC) all score INFEASIBLE,
        # which must not end the search while the population finds the feasible region
        es = cma.CMAEvolutionStrategy(x0, sigma, {
            "bounds": [0.0, 1.0], "popsize": popsize, "seed": seed + 1,
            "verbose": -9, "maxiter": iterations, "tolflatfitness": 100})
        while not es.stop():
            xs = es.ask()
            es.tell(xs, [objective(x) for x in xs])
            bar.update(1)
    else:
        minimize(objective, x0, method="Nelder-Mead", callback=lambda _x: bar.update(1),
                 options={"maxiter": iterations, "xatol": 1e-3, "fatol": 1e-4})


def _check(*, demos: int, unrolls: int, iterations: int, popsize: int, method: str,
           objective: str, pattern_weight: float, sigma: float, geometry: str, blade: str,
           push_lever: float, scene_overrides: Mapping[str, float]) -> None:
    for name, value in (("demos", demos), ("unrolls", unrolls), ("iterations", iterations),
                        ("popsize", popsize)):
        if value < 1:
            raise fail(name, value, ">= 1")
    for name, choice, allowed in (("method", method, METHODS),
                                  ("objective", objective, OBJECTIVES),
                                  ("geometry", geometry, ("robot", "v1")),
                                  ("blade", blade, ("approach", "vertical"))):
        if choice not in allowed:
            raise fail(name, choice, str(allowed), problem="is not supported")
    if not pattern_weight >= 0.0 or not math.isfinite(pattern_weight):
        raise fail("pattern_weight", pattern_weight, "a finite number >= 0")
    if not 0.0 < sigma <= 1.0:
        raise fail("sigma", sigma, "(0, 1]")
    lever = DEMO_KNOB_RANGES["push_lever"]
    if push_lever != 0.0 and not lever.contains(push_lever):
        raise fail("push_lever", push_lever, f"0 or [{lever.low:g}, {lever.high:g}] m")
    fields = {f.name for f in dataclasses.fields(SceneConfig)}
    for name in scene_overrides:
        if name not in fields:
            raise fail("scene_overrides", name, "SceneConfig fields")


def fit_tactile(out: str | os.PathLike[str], *, demos: int = 6, unrolls: int = 8,
                iterations: int = 200, seed: int = 0, method: str = "cma", popsize: int = 10,
                objective: str = "stats+pattern", pattern_weight: float = 1.0,
                start: str | os.PathLike[str] | None = None, sigma: float = 0.2,
                geometry: str = "robot", blade: str = "approach",
                tactile_average: bool = True, push_lever: float | None = None,
                scene_overrides: Mapping[str, float] | None = None) -> dict[str, Any]:
    """Fit the electrode model's knobs; write ``out/fit.json`` (and ``recording.npz``).

    Parameters
    ----------
    out : path-like
        Output directory (created). ``recording.npz`` there caches the contact loads.
    demos : int
        Corrected demos per setting in the recording.
    unrolls : int
        Nominal unrolls for ``S_expected``.
    iterations : int
        CMA-ES generations or Nelder-Mead iterations.
    seed : int
        Master seed of the recording and the search.
    method : {"cma", "nelder-mead"}
        The optimiser (:func:`search`).
    popsize : int
        CMA-ES population.
    objective : {"stats", "stats+pattern"}
        The statistics distance alone, or plus the pattern penalty on both real trials.
    pattern_weight : float
        Weight of the pattern penalty against the statistics distance, finite, >= 0.
    start : path-like, optional
        Start from the knobs of an earlier ``fit.json`` instead of the TactileConfig
        defaults.
    sigma : float
        CMA-ES initial step in the unit box, in (0, 1].
    geometry, blade, tactile_average, scene_overrides
        The recording's physics (:func:`recording_sim`).
    push_lever : float, optional
        Lever of the teacher's press on the hand [m] with ``geometry="robot"``: 0 for a
        pure torque, else within ``DEMO_KNOB_RANGES["push_lever"]``; default the default
        teacher's (``DemonstratorConfig().push_lever``).

    Returns
    -------
    dict
        What ``fit.json`` holds: ``distance_start``, ``distance``, ``fitted`` (the knobs,
        the resting counts and the finger sensitivity), ``at_bound`` (knobs at a bound of
        their range: a finding), the options, ``ranges``, ``pattern`` (None for the
        ``stats`` objective), ``simulated`` and ``real`` statistics, ``recording``.

    Raises
    ------
    ConfigError
        An option out of range, or a ``start`` file that is not a readable fit.json.
    """
    push_lever = DemonstratorConfig().push_lever if push_lever is None else push_lever
    scene_overrides = dict(scene_overrides or {})
    _check(demos=demos, unrolls=unrolls, iterations=iterations, popsize=popsize,
           method=method, objective=objective, pattern_weight=pattern_weight, sigma=sigma,
           geometry=geometry, blade=blade, push_lever=push_lever,
           scene_overrides=scene_overrides)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    real = real_statistics()
    patterns = real_patterns() if objective == "stats+pattern" else {}
    min_rise = max((v["largest_rise"] for v in patterns.values()), default=0.0)
    sim = recording_sim(geometry, blade, tactile_average, scene_overrides)
    teacher = DemonstratorConfig(push_lever=push_lever if geometry == "robot" else 0.0)
    settings = DATASET_SETTINGS + (PATTERN_SETTINGS if patterns else ())
    rec = load_or_record(out / "recording.npz", sim, settings=settings, demos=demos,
                         unrolls=unrolls, seed=seed, teacher=teacher)
    pad_pos, pad_nrm = sim.pad_positions, sim.pad_normals
    base = fit_base()
    start_cfg = feasible_start(base, min_rise)
    if start is not None:
        start_cfg = read_start_config(start, base)
    x0 = to_unit(start_cfg)
    bar = tqdm(total=iterations, desc=f"fit ({method})", unit="it")
    best: dict[str, Any] = {"d": math.inf, "x": x0}

    def score(x: np.ndarray) -> float:
        try:
            cfg = to_config(x, base, min_rise=min_rise)
        except ValueError:  # the electrode's range does not fit the 12-bit ADC
            return INFEASIBLE
        counts = simulate_recording(cfg, rec, pad_pos, pad_nrm)
        # The real electrodes are not pinned at rest in the grasp: a model whose grip alone
        # drives an electrode to its rail is outside the sensor's measured range. Scored
        # above every feasible candidate, but graded, so the search finds its way back.
        at_rest = pinned_fractions(list(counts["nominal"][:, :5] - counts["baseline"]),
                                   cfg.response_range)
        if at_rest.max() > 0.0:
            return INFEASIBLE / 2.0 + 100.0 * float(np.sum(at_rest))
        d = distance(simulated_statistics(cfg, rec, pad_pos, pad_nrm, counts=counts), real)
        if patterns:
            d += pattern_weight * pattern_penalty(
                simulated_patterns(cfg, rec, pad_pos, pad_nrm, patterns, counts=counts),
                patterns)
        if d < best["d"]:
            best.update(d=d, x=np.array(x, dtype=float))
            bar.set_postfix(distance=f"{d:.3f}")
        return d

    distance_start = score(x0)
    search(score, x0, method=method, iterations=iterations, popsize=popsize, sigma=sigma,
           seed=seed, bar=bar)
    bar.close()
    cfg = to_config(best["x"], base, min_rise=min_rise)
    counts = simulate_recording(cfg, rec, pad_pos, pad_nrm)
    stats = simulated_statistics(cfg, rec, pad_pos, pad_nrm, counts=counts)
    fitted = {k: knob(cfg, k) for k in KNOBS} | {"baseline_counts": cfg.baseline_counts,
                                                  "finger_sensitivity": cfg.finger_sensitivity}
    # a value at its range's bound is a finding, reported, never a reason to widen it
    bounds = {k: side for k in KNOBS
              if (side := at_bound(knob(cfg, k), TACTILE_KNOB_RANGES[k])) is not None}
    pattern_doc = None
    if patterns:
        sp = simulated_patterns(cfg, rec, pad_pos, pad_nrm, patterns, counts=counts)
        pattern_doc = {"penalty": pattern_penalty(sp, patterns), "pinned": sp["pinned"],
                       "real_largest_rise": min_rise,
                       "tilts": {f"{t:g}": {str(p): {k: st["primitives"][p][k] for k in (
                           "cosine", "strongest", "electrode", "rms",
                           "fluctuation_share")} for p in (2, 3)}
                           for t, st in sp["tilts"].items()},
                       "rf6_at_negative_tilts": {f"{t:g}": {str(p): v for p, v in per.items()}
                                                 for t, per in sp["negative"].items()}}
    result = {"distance_start": distance_start, "distance": best["d"], "fitted": fitted,
              "at_bound": bounds, "geometry": geometry, "blade": blade,
              "tactile_average": tactile_average,
              "push_lever": push_lever,
              "ranges": {k: dataclasses.asdict(r) for k, r in TACTILE_KNOB_RANGES.items()},
              "objective": objective, "scene_overrides": scene_overrides,
              "pattern": pattern_doc, "simulated": stats, "real": real,
              "recording": {"demos_per_setting": demos, "unrolls": unrolls, "seed": seed}}
    atomic_write_json(out / "fit.json", result)
    return result


def format_fit_report(result: Mapping[str, Any], path: str | os.PathLike[str]) -> str:
    """What ``asm-envs fit-tactile`` prints of a :func:`fit_tactile` result.

    The fitted knobs (JSON), the simulated statistics beside the real ones per primitive,
    the pattern values per tilt (with the pattern objective), the knobs at a bound of
    their range (FINDING lines) and the distance from start to end; ``path`` is the
    ``fit.json`` written.
    """
    fitted, stats, real = result["fitted"], result["simulated"], result["real"]
    lines = [json.dumps(fitted, indent=2)]
    for prim in (2, 3):
        s, r = stats["primitives"][prim], real["primitives"][prim]
        lines.append(f"prim {prim}: " + ", ".join(
            f"{k} {s[k]:.3g} (real {r[k]:.3g})" for k in
            ("rms", "top_share", "pc1_share", "white_noise", "dims_pooled")))
    lines.append(f"loading: {stats['loading']} real: {real['loading']}")
    pattern_doc = result["pattern"]
    if pattern_doc is not None:
        for t, per in pattern_doc["tilts"].items():
            for p, v in per.items():
                lines.append(
                    f"pattern {t} deg prim {p}: cosine {v['cosine']:+.2f}, strongest "
                    f"{v['strongest']['name']} {v['strongest']['mean']:+.0f}, RF6 share "
                    f"{v['electrode']['power_share']:.2f}, RMS {v['rms']:.1f}, "
                    f"fluctuation {v['fluctuation_share']}")
        lines.append(f"RF6 mean at negative tilts: {pattern_doc['rf6_at_negative_tilts']}")
        pinned = {f"{k:g}": round(v, 3) for k, v in pattern_doc["pinned"].items()}
        lines.append(f"largest pinned fraction per tilt: {pinned}")
    for k, side in result["at_bound"].items():
        r = TACTILE_KNOB_RANGES[k]
        lines.append(f"FINDING: {k} = {fitted[k]:.4g} sits at its {side} bound ({r.low:g} .. "
                     f"{r.high:g} {r.unit}; {r.source})")
    lines.append(f"distance {result['distance_start']:.3f} -> {result['distance']:.3f}; "
                 f"wrote {path}")
    return "\n".join(lines)
