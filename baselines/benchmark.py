"""The benchmark: preset x methods x seeds (x tilts) as resumable run units.

Every unit (a nominal reference evaluation, one training run, the speed probe) is one job
of :func:`asm_envs.parallel.run_jobs` (serial, a local process pool or Ray), and its
``result.json`` is written atomically when it finishes; a rerun skips finished units and
restarts an unfinished one from scratch (its directory is cleared), so each unit is
deterministic for its seed and a resumed benchmark gives the same numbers as an
uninterrupted one, on any backend.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from asm_envs.evaluation import builtin, evaluate
from asm_envs.parallel import DEFAULT_BACKEND, InvalidResult, Job, JsonStore, run_jobs

from .common import eval_seeds_for
from .config import Preset, effective_hyperparams, load_hyperparams
from .registry import METHODS, get_method
from .runner import make_context, train_and_evaluate

__all__ = ["Unit", "plan_units", "run_benchmark", "run_unit"]


@dataclass(frozen=True)
class Unit:
    """One resumable piece of work.

    Attributes
    ----------
    kind : {"nominal", "run", "speed"}
    method : str
        Method name (``kind == "run"``), or the env id (``"nominal"``).
    seed : int
    tilt_deg : float or None
    """

    kind: str
    method: str
    seed: int = 0
    tilt_deg: float | None = None

    def path(self, root: Path) -> Path:
        """The unit's directory under ``root``."""
        if self.kind == "nominal":
            return root / "units" / "nominal" / self.method.replace("/", "_")
        if self.kind == "speed":
            return root / "units" / "speed"
        d = root / "units" / self.method / f"seed{self.seed}"
        return d / f"tilt{self.tilt_deg:g}" if self.tilt_deg is not None else d

    def label(self) -> str:
        t = "" if self.tilt_deg is None else f" tilt {self.tilt_deg:g}"
        return f"{self.kind} {self.method} seed {self.seed}{t}"


def eval_tilts(preset: Preset) -> list[float]:
    """Trained then unseen tilts (the from-scratch and reference evaluation set)."""
    return [*preset.trained_tilts, *preset.unseen_tilts]


def all_tilts(preset: Preset) -> list[float]:
    """Every tilt any unit evaluates at (the nominal references cover them all)."""
    seen: list[float] = []
    for t in [*eval_tilts(preset), *preset.episodic_tilts, *preset.finetune_tilts,
              *preset.curve_tilts]:
        if t not in seen:
            seen.append(float(t))
    return seen


def plan_units(preset: Preset, methods: list[str]) -> list[Unit]:
    """The units of a benchmark, in run order."""
    for m in methods:
        get_method(m)
    env_ids = []
    for m in methods:
        eid = load_hyperparams(m)["env_id"]
        eid = "asm_envs/TiltBoardScraping-v2" if "Episodic" in eid else eid
        if eid not in env_ids:
            env_ids.append(eid)
    if "asm_envs/TiltBoardScraping-v2" not in env_ids:
        env_ids.append("asm_envs/TiltBoardScraping-v2")
    units = [Unit("nominal", e) for e in env_ids]
    for m in methods:
        kind = METHODS[m].kind
        for s in range(preset.seeds):
            if kind == "per_tilt":
                units += [Unit("run", m, s, float(t)) for t in preset.episodic_tilts]
            elif kind == "finetune":
                units += [Unit("run", m, s, float(t)) for t in preset.finetune_tilts]
            else:
                units.append(Unit("run", m, s))
    if preset.speed_steps > 0:
        units.append(Unit("speed", "speed"))
    return units


def _run_unit(unit: Unit, preset: Preset, *, root: Path, pmnn: Path | None,
              dataset: Path | None, workers: int, progress: bool,
              hyperparams: Path | None) -> dict[str, Any]:
    t0 = time.perf_counter()
    if unit.kind == "nominal":
        seeds = sorted({s for k in range(preset.seeds)
                        for s in eval_seeds_for(k, max(preset.eval_seeds, preset.curve_seeds))})
        recs = evaluate({"nominal": builtin("nominal")}, all_tilts(preset), seeds,
                        env_id=unit.method, workers=workers, progress=progress)
        return {"kind": "nominal", "env_id": unit.method,
                "records": [r.scalars() for r in recs],
                "wall_time_s": time.perf_counter() - t0}
    if unit.kind == "speed":
        from .speed import speed_probe

        return {"kind": "speed", "speed": speed_probe(preset.speed_steps),
                "wall_time_s": time.perf_counter() - t0}
    method = get_method(unit.method)
    kind = method.kind
    curve_tilts = (list(preset.curve_tilts) if kind == "scratch" else
                   [unit.tilt_deg] if unit.tilt_deg is not None else [])
    ctx = make_context(
        unit.method, unit.seed, unit.path(root), hyperparams=hyperparams,
        override=preset.overrides.get(unit.method),
        episodes=preset.budgets.get(unit.method), tilt_deg=unit.tilt_deg,
        curve_tilts=tuple(curve_tilts), curve_seeds=eval_seeds_for(unit.seed,
                                                                   preset.curve_seeds),
        curve_points=preset.curve_points, pmnn_bundle=pmnn, dataset=dataset,
        progress=progress, resume=False)
    tilts = eval_tilts(preset) if unit.tilt_deg is None else [unit.tilt_deg]
    doc = train_and_evaluate(ctx, eval_tilts=tilts, eval_seeds=preset.eval_seeds,
                             workers=workers)
    doc["kind"] = "run"
    doc["wall_time_s"] = time.perf_counter() - t0
    return doc


def run_unit(*, unit: Unit, preset: Preset, root: Path, pmnn: Path | None,
             dataset: Path | None, workers: int, progress: bool,
             hyperparams: Path | None) -> dict[str, Any]:
    """One job of :func:`run_benchmark`: run ``unit`` from scratch; its result document.

    The unit's directory is cleared first (what an interrupted run left there is not
    reused: the unit is the unit of resumption), then the unit runs. Its
    ``result.json`` is written by :func:`run_benchmark`'s driver.

    Parameters
    ----------
    unit : Unit
    preset : Preset
    root : Path
        The benchmark's output directory.
    pmnn, dataset : Path or None
        The demo PMNN bundle and its dataset.
    workers : int
        Evaluation worker processes inside the unit (1 when units run in parallel).
    progress : bool
        Progress bars inside the unit.
    hyperparams : Path or None
        An RL-Zoo-format override file (:func:`baselines.config.load_hyperparams`).

    Returns
    -------
    dict
        The unit's result document.
    """
    d = unit.path(root)
    if d.exists():  # an interrupted unit: the run is the unit of resumption
        shutil.rmtree(d)
    d.mkdir(parents=True, exist_ok=True)
    return _run_unit(unit, preset, root=root, pmnn=pmnn, dataset=dataset, workers=workers,
                     progress=progress, hyperparams=hyperparams)


def _decode_unit(doc: Any, job: Job) -> dict[str, Any]:
    """A stored unit result, if it is one of this unit (else InvalidResult: run it again)."""
    unit: Unit = job.kwargs["unit"]
    if not isinstance(doc, dict) or doc.get("kind") != unit.kind:
        raise InvalidResult(f"{job.output}: not a {unit.kind!r} unit result; running "
                            f"{unit.label()} again")
    return doc


def run_benchmark(preset: Preset, out: str | Path, *, methods: list[str] | None = None,
                  pmnn: Path | None = None, dataset: Path | None = None, workers: int = 2,
                  progress: bool = True, hyperparams: Path | None = None,
                  backend: str = DEFAULT_BACKEND, ray_address: str | None = None
                  ) -> list[dict]:
    """Run (or resume) every unit; the unit results in plan order.

    Parameters
    ----------
    preset : Preset
    out : path-like
        Output directory; unit results go to ``OUT/units/.../result.json``.
    methods : list of str, optional
        Subset of :data:`~baselines.registry.METHODS` (default: all).
    pmnn, dataset : Path, optional
        The demo PMNN bundle and its dataset (needed by the PMNN-based methods).
    workers : int
        Units run at once (>= 1). With ``backend="serial"`` the units run one after the
        other in this process and ``workers`` is the evaluation pool of each unit; on the
        other backends every unit evaluates in its own worker (one process), so the
        cores go to the units. The numbers do not depend on either.
    progress : bool
    hyperparams : Path, optional
        An RL-Zoo-format override file (:func:`baselines.config.load_hyperparams`).
    backend : {"serial", "process", "ray"}
        Where the units run (:func:`asm_envs.parallel.run_jobs`).
    ray_address : str, optional
        A running Ray cluster to join (``backend="ray"``); default a local instance.

    Returns
    -------
    list of dict

    Raises
    ------
    asm_envs.parallel.JobsFailedError
        If some units raised; the finished ones are stored.
    """
    root = Path(out)
    names = list(methods) if methods else list(METHODS)
    if any(get_method(m).needs_pmnn for m in names) and pmnn is None:
        raise ValueError("the PMNN-based methods need pmnn= (a CouplingPolicy bundle)")
    units = plan_units(preset, names)
    serial = backend == "serial"
    jobs = [Job(run_unit, {"unit": unit, "preset": preset, "root": root, "pmnn": pmnn,
                           "dataset": dataset, "workers": workers if serial else 1,
                           "progress": progress and serial, "hyperparams": hyperparams},
                unit.path(root) / "result.json", name=unit.label())
            for unit in units]
    docs = run_jobs(jobs, backend, workers=workers, ray_address=ray_address,
                    store=JsonStore(decode=_decode_unit), progress=progress,
                    desc=f"benchmark {preset.name}")
    return list(docs)


def budgets_for(preset: Preset, methods: list[str], hyperparams: Path | None = None
                ) -> dict[str, Any]:
    """Per method, the episode budget and the hyperparameters its runs train with (for the
    record: the row, the preset's knobs, then the ``hyperparams`` file's entry)."""
    return {m: {"episodes": preset.budgets.get(m),
                "hyperparams": effective_hyperparams(m, preset.overrides.get(m), hyperparams)}
            for m in methods}
