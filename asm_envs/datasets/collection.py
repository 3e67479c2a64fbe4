"""Resumable collection of demonstration datasets (paper pipeline steps 1 and 3).

:func:`collect_dataset` runs the scripted teacher demo by demo and writes each finished demo
atomically to ``OUT/parts/<demo_id>.h5`` before starting the next, so an interrupted
collection loses at most the demo in progress: rerunning the same command skips every part
already on disk whose metadata matches and then assembles ``OUT/dataset.h5``. Because each
demo's randomness is derived from ``(seed, setting index, trial)`` alone, a resumed run
produces exactly the arrays of an uninterrupted one.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import asdict, is_dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from asm_envs._checks import check_finite, require
from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.datasets.hdf5 import (
    FORMAT_VERSION,
    DatasetError,
    assemble_dataset,
    demo_id_for,
    read_metadata,
    write_demo_file,
)
from asm_envs.datasets.pairs import demo_record
from asm_envs.demos.collect import collect_demo
from asm_envs.sim.simulator import ScrapingSim
from asm_envs.skills import SkillMemory

DATASET_FILE = "dataset.h5"
PARTS_DIR = "parts"


def _jsonable(obj: Any) -> Any:
    if is_dataclass(obj) and not isinstance(obj, type):
        return {k: _jsonable(v) for k, v in asdict(obj).items()}
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def simulator_parameters(sim: ScrapingSim) -> dict[str, Any]:
    """The simulator's configuration as JSON-ready data, plus a short digest of it."""
    params = _jsonable(sim.config)
    text = json.dumps(params, sort_keys=True, default=str)
    return {"config": params, "digest": hashlib.sha256(text.encode()).hexdigest()[:16]}


def _package_version() -> str:
    try:
        return importlib_metadata.version("asm-envs")
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


def collect_dataset(
    out_dir: str | Path,
    *,
    settings_deg: Sequence[float] = (2.5, 5.0, 7.5, 10.0),
    demos_per_setting: int = 15,
    seed: int = 0,
    mode: str = "corrected",
    skill: SkillMemory | None = None,
    sim: ScrapingSim | None = None,
    smoothing_hz: float | None = 10.0,
    progress: bool = True,
) -> Path:
    """Collect (or resume collecting) a dataset of demos and write ``OUT/dataset.h5``.

    Parameters
    ----------
    out_dir : path-like
        Output directory; ``parts/`` holds one file per finished demo.
    settings_deg : sequence of float
        Board rolls of the settings [deg], each in [-20, 20].
    demos_per_setting : int
        Demos per setting (the paper's K = 15).
    seed : int
        Master seed; demo ``(setting index, trial)`` always gets the same randomness.
    mode : {"corrected", "nominal"}
        ``"corrected"``: the robot executes ``skill.plan()`` with z force and roll torque
        control while the teacher corrects the roll; each demo yields supervised pairs.
        ``"nominal"``: the teacher's own demos (for fitting a skill); raw recordings and
        ZVC segments only.
    skill : SkillMemory, optional
        Required in corrected mode.
    sim : ScrapingSim, optional
        Simulator to use; a default one is built otherwise.
    smoothing_hz : float or None
        Cut-off of the pose filter applied before ``C_target`` is extracted [Hz].
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    Path
        The dataset file.

    Raises
    ------
    ValueError
        On bad arguments, or when ``out_dir`` already holds parts of a *different*
        collection (other seed, settings, skill or simulator): nothing is overwritten.
    """
    if mode not in ("corrected", "nominal"):
        raise ValueError(f"mode={mode!r} is out of range; allowed: 'corrected', 'nominal'")
    if mode == "corrected" and skill is None:
        raise ValueError("skill=None is out of range in corrected mode; allowed: a SkillMemory")
    require("demos_per_setting", demos_per_setting,
            int(demos_per_setting) == demos_per_setting and demos_per_setting >= 1,
            "integer >= 1")
    settings_in = tuple(settings_deg)
    require("settings_deg", settings_in, len(settings_in) > 0, "at least one setting")
    settings = [check_finite(f"settings_deg[{k}]", s, low=-TILT_LIMIT_DEG, high=TILT_LIMIT_DEG)
                for k, s in enumerate(settings_in)]
    if sim is None:
        sim = ScrapingSim()
    out = Path(out_dir)
    parts = out / PARTS_DIR
    plan = skill.plan() if (mode == "corrected" and skill is not None) else None
    meta: dict[str, Any] = {
        "format_version": FORMAT_VERSION,
        "mode": mode,
        "settings_deg": settings,
        "demos_per_setting": int(demos_per_setting),
        "seed": int(seed),
        "skill_digest": skill.digest() if (mode == "corrected" and skill is not None) else None,
        "c_target_smoothing_hz": smoothing_hz,
        "simulator": simulator_parameters(sim),
        "asm_envs_version": _package_version(),
        "pose_rate_hz": 1.0 / sim.dt,
        "pair_rate_hz": 1.0 / (sim.dt * sim.tactile_every),
        "pair_alignment": "each tactile sample is paired with the pose sample of the same "
        "control step; primitives split at the executed plan's boundaries",
        "roll_axis": "world y (the stroke axis); C_target column 1",
    }
    # Only the collection-defining fields must match for a part to be reused.
    keys = ("format_version", "mode", "settings_deg", "demos_per_setting", "seed",
            "skill_digest", "c_target_smoothing_hz", "simulator")
    wanted = {k: meta[k] for k in keys}
    files = []
    todo = []
    for si, _ in enumerate(settings):
        for trial in range(int(demos_per_setting)):
            part = parts / f"{demo_id_for(si, trial)}.h5"
            files.append(part)
            if part.exists():
                try:
                    have = read_metadata(part)
                except DatasetError:
                    todo.append((si, trial))  # a damaged part is simply collected again
                    continue
                if {k: have.get(k) for k in keys} != json.loads(json.dumps(wanted)):
                    raise ValueError(
                        f"{part} belongs to a different collection (seed, settings, skill or "
                        f"simulator differ); use another out_dir or delete {parts}"
                    )
                continue
            todo.append((si, trial))
    with tqdm(total=len(files), initial=len(files) - len(todo), disable=not progress,
              desc=f"{mode} demos", unit="demo") as bar:
        for si, trial in todo:
            demo = collect_demo(settings[si], trial, seed=seed, setting_index=si, mode=mode,
                                plan=plan, sim=sim)
            if demo.sim_unstable:
                raise RuntimeError(
                    f"demo {demo_id_for(si, trial)} at {settings[si]} deg went unstable; "
                    "the simulator configuration is not usable for this setting"
                )
            record = demo_record(demo, skill if mode == "corrected" else None, si,
                                 smoothing_hz=smoothing_hz)
            write_demo_file(parts / f"{record.demo_id}.h5", record, meta)
            bar.update(1)
    target = out / DATASET_FILE
    assemble_dataset(target, files, meta)
    return target


__all__ = ["DATASET_FILE", "PARTS_DIR", "collect_dataset", "simulator_parameters"]
