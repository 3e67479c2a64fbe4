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

With ``randomize_sessions`` each demo runs in its own session
(:func:`asm_envs.demos.collect.demo_session`, from ``(seed, setting index, trial)``), drawn
here before the jobs start, so it is the same for any backend and worker count. The
dataset's metadata then records how it was made, under ``session_randomization``: the
ranges, the seed stream, and every demo's drawn values by demo id (``sessions``; the parts
carry the ranges only, which with the seed and the simulator fix the sessions).

A corrected demo's ``dS`` is then taken against its own session's ``S_expected``
(:func:`asm_envs.demos.demo_expected_skill`: the skill's plan unrolled
``session_expected_unrolls`` times at 0 deg in the session, fitted by the sensor-trace DMP),
as on the robot, where every session comes with its own sensor DMPs; against the shipped
``S_expected`` it would carry the session's gains on the whole nominal contact response
(measured at 0 deg, 4 sessions: 7-31x the RMS of a non-randomised demo's, and the tilt
barely showed: 6.25 over 2.5 deg 1.09 / 0.90 in primitives 2 / 3, against 1.69 / 1.77
against each session's own and 2.68 / 3.01 without sessions). The metadata says so:
``session_randomization["dS_reference"] = "session"`` and
``session_randomization["expected_traces"]``. The plan, the phase and ``C_target`` stay
the skill's.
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
from asm_envs.demos.collect import SESSION_STREAM, collect_demo, demo_session
from asm_envs.demos.skill_build import (
    DEFAULT_SESSION_UNROLLS,
    EXPECTED_TRACE_CHILD,
    demo_expected_skill,
)
from asm_envs.output_lock import output_lock
from asm_envs.parallel import DEFAULT_BACKEND, InvalidResult, Job, run_jobs
from asm_envs.sim.session import (
    SessionRandomization,
    resolve_session_randomization,
    session_values,
)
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
            f"{part} belongs to a different collection (seed, settings, skill, "
            f"simulator or session randomisation differ); use another out_dir or delete "
            f"{part.parent}"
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
        The metadata fields a reused part must match (a field absent from ``metadata``
        must be absent from the part too).
    """

    metadata: dict[str, Any]
    keys: tuple[str, ...]

    def save(self, path: Path, job: Job, result: DemoRecord) -> None:
        """Write one demo part atomically."""
        write_demo_file(path, result, self.metadata)

    def load(self, path: Path, job: Job) -> Path:
        """``path`` if the part can be reused; :class:`InvalidResult` to collect it again."""
        wanted = {k: self.metadata.get(k) for k in self.keys}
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
                 sim_config: SimConfig, smoothing_hz: float | None,
                 session_expected_unrolls: int | None = None) -> DemoRecord:
    """One job of :func:`collect_dataset`: collect one demo and extract its record.

    Builds its own simulator from ``sim_config`` (a few ms), so the job depends on its
    arguments only and gives the same arrays in any process. With
    ``session_expected_unrolls``, ``sim_config`` is the demo's session, and the pairs'
    ``dS`` is taken against that session's own ``S_expected``
    (:func:`asm_envs.demos.demo_expected_skill`, in the same simulator after the demo).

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
    session_expected_unrolls : int, optional
        Unrolls of the session's ``S_expected`` (>= 1; corrected mode); None (default)
        takes ``dS`` against ``skill``'s own.

    Returns
    -------
    DemoRecord

    Raises
    ------
    RuntimeError
        If the simulation went unstable, or the tool slipped out of the grasp
        (``Demo.tool_lost``): neither is a demonstration to learn from.
    """
    sim = ScrapingSim(sim_config)
    demo = collect_demo(roll_deg, trial, seed=seed, setting_index=setting_index, mode=mode,
                        plan=plan, sim=sim)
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
    pair_skill = skill if mode == "corrected" else None
    if pair_skill is not None and session_expected_unrolls is not None:
        # after the demo, in its simulator: every unroll resets it, and the demo is recorded
        pair_skill = demo_expected_skill(pair_skill, sim_config, seed=seed,
                                         setting_index=setting_index, trial=trial,
                                         n_unrolls=session_expected_unrolls, sim=sim)
    return demo_record(demo, pair_skill, setting_index, smoothing_hz=smoothing_hz)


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
    randomize_sessions: bool | SessionRandomization = False,
    session_expected_unrolls: int = DEFAULT_SESSION_UNROLLS,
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
    randomize_sessions : bool or SessionRandomization
        Run every demo in its own session drawn around ``sim.config``
        (:func:`asm_envs.demos.collect.demo_session`): True with the default ranges of
        :class:`~asm_envs.sim.SessionRandomization`; False (default) runs every demo with
        ``sim.config``, and the metadata is as before. In corrected mode each demo's
        ``dS`` is then taken against its session's own ``S_expected`` (see the module
        docstring).
    session_expected_unrolls : int
        With ``randomize_sessions`` in corrected mode, the unrolls of each session's
        ``S_expected`` (>= 1; default 3, :data:`asm_envs.demos.skill_build.DEFAULT_SESSION_UNROLLS`,
        where its cost and accuracy are measured). Each costs about 0.5 s per demo.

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
    ranges = resolve_session_randomization("randomize_sessions", randomize_sessions)
    require("session_expected_unrolls", session_expected_unrolls,
            not isinstance(session_expected_unrolls, bool)
            and int(session_expected_unrolls) == session_expected_unrolls
            and session_expected_unrolls >= 1, "integer >= 1")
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
    if ranges is not None:
        meta["session_randomization"] = {
            "ranges": ranges.to_dict(),
            "stream": f"SeedSequence([seed, setting_index, trial], spawn_key=({SESSION_STREAM},))"
                      " -> asm_envs.sim.sample_session(simulator config, rng, ranges)",
        }
        if mode == "corrected":
            meta["session_randomization"].update({
                # what a pair's dS is the deviation from: the demo's own session's S_expected
                "dS_reference": "session",
                "expected_traces": {
                    "n_unrolls": int(session_expected_unrolls),
                    "roll_compliance": False,
                    "stream": f"child {EXPECTED_TRACE_CHILD} of the session's SeedSequence -> "
                              "asm_envs.demos.unroll_plan(skill, n_unrolls, seed) in the "
                              "session's simulator, at 0 deg",
                    "method": "the skill's nominal plan unrolled in the session, the mean "
                              "trace fitted by the sensor-trace DMP "
                              "(asm_envs.demos.demo_expected_skill); the plan, phase and "
                              "C_target are the skill's (skill_digest)",
                },
            })
    # Only the collection-defining fields must match for a part to be reused; a part of a
    # collection with sessions has "session_randomization", one without has none.
    keys = ("format_version", "mode", "settings_deg", "demos_per_setting", "seed",
            "skill_digest", "c_target_smoothing_hz", "simulator", "session_randomization")
    files = []
    jobs = []
    sessions: dict[str, Any] = {}
    for si, _ in enumerate(settings):
        for trial in range(int(demos_per_setting)):
            demo_id = demo_id_for(si, trial)
            part = parts / f"{demo_id}.h5"
            files.append(part)
            config = sim.config
            if ranges is not None:
                config = demo_session(sim.config, seed=seed, setting_index=si, trial=trial,
                                      ranges=ranges)
                sessions[demo_id] = session_values(config)
            jobs.append(Job(collect_part, {
                "roll_deg": settings[si], "trial": trial, "seed": int(seed),
                "setting_index": si, "mode": mode, "plan": plan,
                "skill": skill if mode == "corrected" else None, "sim_config": config,
                "smoothing_hz": smoothing_hz,
                "session_expected_unrolls": (int(session_expected_unrolls)
                                             if ranges is not None and mode == "corrected"
                                             else None)}, part, name=demo_id))
    dataset_meta = meta
    if ranges is not None:
        dataset_meta = {**meta, "session_randomization": {
            **meta["session_randomization"], "sessions": sessions}}
    with output_lock(out):
        run_jobs(jobs, backend, workers=workers, ray_address=ray_address,
                 store=PartStore(meta, keys), progress=progress, desc=f"{mode} demos")
        target = out / DATASET_FILE
        assemble_dataset(target, files, dataset_meta)
    return target


__all__ = ["DATASET_FILE", "PARTS_DIR", "PartStore", "collect_dataset", "collect_part",
           "simulator_parameters"]
