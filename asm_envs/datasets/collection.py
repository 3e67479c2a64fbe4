"""Resumable collection of demonstration datasets (paper pipeline steps 1 and 3).

:func:`collect_dataset` runs the scripted teacher one demo per job through
:func:`asm_envs.parallel.run_jobs` (serial, a local process pool or Ray) and writes each
finished demo atomically to ``OUT/parts/<demo_id>.h5`` as soon as it comes back, so an
interrupted collection loses at most the demos in progress: rerunning the same command
skips every part already on disk whose metadata and data verify (:class:`PartStore`) and
then assembles ``OUT/dataset.h5``. Because each demo's randomness is derived from
``(seed, setting index, trial)`` alone, and each job builds its own simulator from the
same configuration, a resumed run -- on any backend -- produces exactly the arrays of an
uninterrupted one.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, is_dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs._checks import check_finite, require
from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.datasets.hdf5 import (
    FORMAT_VERSION,
    DatasetError,
    DemoRecord,
    assemble_dataset,
    demo_id_for,
    read_demos,
    read_metadata,
    write_demo_file,
)
from asm_envs.datasets.pairs import demo_record
from asm_envs.demos.collect import collect_demo
from asm_envs.output_lock import output_lock
from asm_envs.parallel import DEFAULT_BACKEND, InvalidResult, Job, run_jobs
from asm_envs.sim.simulator import ScrapingSim, SimConfig
from asm_envs.skills import PlanLike, SkillMemory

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


def _reusable(part: Path, keys: tuple[str, ...], wanted: dict[str, Any]) -> bool:
    """Whether a part file of an earlier run can be reused, after verifying all its data.

    A damaged part (checksum, schema) or one of an older format version is collected
    again, with a warning that names it. A sound part of a *different* collection is an
    error: nothing is overwritten.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # old versions: reported below
            have = read_metadata(part)
            read_demos(part)  # checksums and schema of every field
    except DatasetError as exc:
        warnings.warn(f"collecting {part.name} again: {exc}", UserWarning, stacklevel=3)
        return False
    if have.get("format_version") != FORMAT_VERSION:
        warnings.warn(f"collecting {part.name} again: it is of dataset format version "
                      f"{have.get('format_version')!r}, not {FORMAT_VERSION}", UserWarning,
                      stacklevel=3)
        return False
    if {k: have.get(k) for k in keys} != json.loads(json.dumps(wanted)):
        raise ValueError(
            f"{part} belongs to a different collection (seed, settings, skill or "
            f"simulator differ); use another out_dir or delete {part.parent}"
        )
    return True


@dataclass(frozen=True)
class PartStore:
    """The :class:`asm_envs.parallel.ResultStore` of a collection: one HDF5 part per demo.

    ``save`` writes the demo with the collection's metadata (atomically,
    :func:`~asm_envs.datasets.hdf5.write_demo_file`); ``load`` reuses a part only after
    verifying every field and checksum and that it belongs to this collection
    (:func:`_reusable`: a damaged or older part is collected again with a warning, a
    part of a different collection is an error).

    Parameters
    ----------
    metadata : dict
        The collection's metadata, written into every part.
    keys : tuple of str
        The metadata fields a reused part must match.
    """

    metadata: dict[str, Any]
    keys: tuple[str, ...]

    def save(self, path: Path, job: Job, result: DemoRecord) -> None:
        """Write one demo part atomically."""
        write_demo_file(path, result, self.metadata)

    def load(self, path: Path, job: Job) -> Path:
        """``path`` if the part can be reused; :class:`InvalidResult` to collect it again."""
        wanted = {k: self.metadata[k] for k in self.keys}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UserWarning)
            ok = _reusable(path, self.keys, wanted)
        if not ok:
            raise InvalidResult("; ".join(str(w.message) for w in caught)
                                or f"collecting {path.name} again")
        for w in caught:  # anything else _reusable reported
            warnings.warn(w.message, w.category, stacklevel=2)
        return path


def collect_part(*, roll_deg: float, trial: int, seed: int, setting_index: int, mode: str,
                 plan: PlanLike | None, skill: SkillMemory | None,
                 sim_config: SimConfig, smoothing_hz: float | None) -> DemoRecord:
    """One job of :func:`collect_dataset`: collect one demo and extract its record.

    Builds its own simulator from ``sim_config`` (a few ms), so the job depends on its
    arguments only and gives the same arrays in any process.

    Parameters
    ----------
    roll_deg : float
        Board roll of the setting [deg].
    trial : int
        Index of the demo within its setting.
    seed : int
        Master seed of the collection.
    setting_index : int
        Index of the setting.
    mode : {"corrected", "nominal"}
        See :func:`collect_dataset`.
    plan : Plan-like or None
        The skill's plan (corrected mode).
    skill : SkillMemory or None
        The skill (corrected mode: ``S_expected`` and ``C_target`` of the pairs).
    sim_config : SimConfig
        The simulator's configuration.
    smoothing_hz : float or None
        Cut-off of the pose filter before ``C_target`` is extracted [Hz].

    Returns
    -------
    DemoRecord

    Raises
    ------
    RuntimeError
        If the simulation went unstable, or the tool slipped out of the grasp
        (``Demo.tool_lost``): neither is a demonstration to learn from.
    """
    demo = collect_demo(roll_deg, trial, seed=seed, setting_index=setting_index, mode=mode,
                        plan=plan, sim=ScrapingSim(sim_config))
    if demo.sim_unstable:
        raise RuntimeError(
            f"demo {demo_id_for(setting_index, trial)} at {roll_deg} deg went unstable; "
            "the simulator configuration is not usable for this setting"
        )
    if demo.tool_lost:
        raise RuntimeError(
            f"demo {demo_id_for(setting_index, trial)} at {roll_deg} deg lost the tool "
            f"(slip {float(demo.metric('tool_slip_mm').max()):.1f} mm); the simulator "
            "configuration is not usable for this setting"
        )
    return demo_record(demo, skill if mode == "corrected" else None, setting_index,
                       smoothing_hz=smoothing_hz)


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
    backend: str = DEFAULT_BACKEND,
    workers: int = 2,
    ray_address: str | None = None,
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
        Simulator whose configuration the demos use (each job builds its own simulator
        from ``sim.config``); default ``ScrapingSim()``.
    smoothing_hz : float or None
        Cut-off of the pose filter applied before ``C_target`` is extracted [Hz].
    progress : bool
        Show a tqdm progress bar.
    backend : {"serial", "process", "ray"}
        Where the demos are collected (:func:`asm_envs.parallel.run_jobs`, one demo per
        job); the arrays do not depend on it.
    workers : int
        Demos collected at once (>= 1; ignored by ``"serial"``).
    ray_address : str, optional
        A running Ray cluster to join (``backend="ray"``); default a local instance.

    Returns
    -------
    Path
        The dataset file.

    Raises
    ------
    ValueError
        On bad arguments, or when ``out_dir`` already holds parts of a *different*
        collection (other seed, settings, skill or simulator): nothing is overwritten.
    OutputLockedError
        If another process is collecting into ``out_dir`` (the directory is locked for the
        whole collection, see :func:`asm_envs.output_lock.output_lock`).
    asm_envs.parallel.JobsFailedError
        If some demos failed (e.g. an unstable simulation): the others are stored, the
        dataset is not assembled; the message lists each failed demo's arguments and
        traceback.

    Warns
    -----
    UserWarning
        For each part of an earlier run that is damaged or of an older format version;
        it is collected again.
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
    files = []
    jobs = []
    for si, _ in enumerate(settings):
        for trial in range(int(demos_per_setting)):
            part = parts / f"{demo_id_for(si, trial)}.h5"
            files.append(part)
            jobs.append(Job(collect_part, {
                "roll_deg": settings[si], "trial": trial, "seed": int(seed),
                "setting_index": si, "mode": mode, "plan": plan,
                "skill": skill if mode == "corrected" else None, "sim_config": sim.config,
                "smoothing_hz": smoothing_hz}, part, name=demo_id_for(si, trial)))
    with output_lock(out):
        run_jobs(jobs, backend, workers=workers, ray_address=ray_address,
                 store=PartStore(meta, keys), progress=progress, desc=f"{mode} demos")
        target = out / DATASET_FILE
        assemble_dataset(target, files, meta)
    return target


__all__ = ["DATASET_FILE", "PARTS_DIR", "PartStore", "collect_dataset", "collect_part",
           "simulator_parameters"]
