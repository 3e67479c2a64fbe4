"""Estimated wall times of an RL preset's units, from finished units of earlier runs.

A unit's time is the wall time of a finished unit of the same method (the one with the
most env episodes) in the given ``asm-envs rl benchmark`` output directories, scaled
linearly by its env episodes (training + learning-curve + evaluation episodes; the
nominal references by their episodes; the speed probe by its steps).
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines.benchmark import Unit, all_tilts, eval_tilts, plan_units
from baselines.common import eval_seeds_for
from baselines.config import Preset, get_preset
from baselines.registry import METHODS

__all__ = ["full_unit_episodes", "rl_unit_times", "unit_episodes"]


def unit_episodes(doc: Mapping[str, Any]) -> int:
    """Env episodes a finished RL unit ran: training + learning curve + evaluation.

    Parameters
    ----------
    doc : mapping
        A unit's ``result.json`` document.

    Returns
    -------
    int
        For a nominal reference, its evaluation episodes.
    """
    if doc.get("kind") == "nominal":
        return len(doc.get("records", []))
    curve = sum(len(p.get("records", [])) for p in doc.get("curve", []))
    return int(doc.get("episodes", 0)) + curve + len(doc.get("records", []))


def full_unit_episodes(unit: Unit, preset: Preset) -> int:
    """Env episodes of a unit of ``preset`` (the same count as :func:`unit_episodes`).

    Parameters
    ----------
    unit : baselines.benchmark.Unit
        A nominal reference or a training run (not the speed probe).
    preset : baselines.config.Preset

    Returns
    -------
    int
    """
    if unit.kind == "nominal":
        seeds = {s for k in range(preset.seeds)
                 for s in eval_seeds_for(k, max(preset.eval_seeds, preset.curve_seeds))}
        return len(all_tilts(preset)) * len(seeds)
    per_tilt = unit.tilt_deg is not None
    n_curve = 1 if per_tilt else len(preset.curve_tilts)
    n_eval = 1 if per_tilt else len(eval_tilts(preset))
    return (int(preset.budgets.get(unit.method, 0))
            + preset.curve_points * n_curve * preset.curve_seeds
            + n_eval * preset.eval_seeds)


def rl_unit_times(run_dirs: Sequence[Path], preset_name: str = "full") -> dict[str, Any]:
    """Estimated wall time [s] of every unit of an RL preset, from finished units.

    Parameters
    ----------
    run_dirs : sequence of Path
        Output directories of ``asm-envs rl benchmark`` runs (their
        ``units/**/result.json`` are read, nothing is written).
    preset_name : str
        The preset to project.

    Returns
    -------
    dict
        ``units`` (the preset's unit count), ``durations_s`` (of the estimated units),
        ``per_method``: method -> {``units``, ``unit_s``, ``measured_s``,
        ``measured_size``, ``size``, ``source``} (sizes in env episodes, or steps for the
        speed probe), and ``missing`` (methods without a measured unit, left out).
    """
    preset = get_preset(preset_name)
    units = plan_units(preset, list(METHODS))
    best: dict[str, tuple[int, float, str, dict[str, Any]]] = {}
    for d in run_dirs:
        for f in sorted(Path(d).glob("units/**/result.json")):
            try:
                doc = json.loads(f.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            kind = doc.get("kind")
            key = ("nominal:" + str(doc.get("env_id")) if kind == "nominal" else
                   "speed" if kind == "speed" else str(doc.get("method")))
            size = (int(doc["speed"]["steps"]) if kind == "speed" else unit_episodes(doc))
            if "wall_time_s" in doc and size > 0 and size > best.get(key, (0,))[0]:
                best[key] = (size, float(doc["wall_time_s"]), str(f), doc)
    per: dict[str, dict[str, Any]] = {}
    durations: list[float] = []
    missing: list[str] = []
    for u in units:
        key = ("nominal:" + u.method if u.kind == "nominal" else
               "speed" if u.kind == "speed" else u.method)
        if key not in best:
            if key not in missing:
                missing.append(key)
            continue
        size, wall, src, _ = best[key]
        full = preset.speed_steps if u.kind == "speed" else full_unit_episodes(u, preset)
        t = wall * full / size
        durations.append(t)
        row = per.setdefault(key, {"units": 0, "unit_s": [], "measured_s": wall,
                                   "measured_size": size, "size": [], "source": src})
        row["units"] += 1
        row["unit_s"].append(t)
        row["size"].append(full)
    for row in per.values():
        row["unit_s"] = statistics.fmean(row["unit_s"])
        row["size"] = statistics.fmean(row["size"])
    return {"preset": preset_name, "units": len(units), "estimated_units": len(durations),
            "durations_s": durations, "per_method": per, "missing": missing}
