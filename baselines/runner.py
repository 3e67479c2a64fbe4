"""One run: train a method (``RunContext``) and evaluate it with ``asm_envs.evaluation``.

A finished run is recorded as JSON (:func:`save_run`, :func:`load_run`): its counts,
curve, extras and its policy factory as a kind and the factory's fields, so a finished
run is re-evaluated without unpickling anything.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any

from asm_envs._checks import fail
from asm_envs.atomic import atomic_write_json
from asm_envs.errors import DataError
from asm_envs.evaluation import evaluate
from asm_envs.safe_io import read_json_file

from .common import RunContext, SB3Factory, TrainOutput, eval_seeds_for, set_torch_threads
from .config import effective_hyperparams
from .registry import METHODS, get_method, resolve

__all__ = ["RUN_FORMAT", "evaluate_output", "factory_from_json", "factory_to_json",
           "load_run", "make_context", "save_run", "train_and_evaluate"]

#: ``format`` of a run record (``run.json``); ``version`` is :data:`RUN_VERSION`.
RUN_FORMAT = "baselines-run"
RUN_VERSION = 1


def _factory_classes() -> dict[str, type]:
    """Every factory a method returns, by the kind recorded in a run record: the shared
    ones, and those the methods' rows name (:attr:`Method.factories
    <baselines.registry.Method.factories>`, imported here)."""
    from feedback_models.closed_loop import BundleFactory

    classes: dict[str, type] = {"sb3": SB3Factory, "bundle": BundleFactory}
    for method in METHODS.values():
        for kind, path in method.factories.items():
            cls = resolve(path)
            if classes.setdefault(kind, cls) is not cls:
                raise fail(f"{method.name}.factories[{kind!r}]", path,
                           f"{classes[kind].__name__}, the class other rows give it",
                           problem="names another class")
    return classes


def factory_to_json(factory: Any) -> dict[str, Any]:
    """A method's policy factory as ``{"kind": ..., field: value, ...}``.

    Raises
    ------
    asm_envs.errors.ConfigError
        If it is not one of the factories the methods return.
    """
    for kind, cls in _factory_classes().items():
        if type(factory) is cls:
            fields = {f.name: getattr(factory, f.name) for f in dataclasses.fields(cls)}
            return {"kind": kind, **{k: list(v) if isinstance(v, tuple) else v
                                     for k, v in fields.items()}}
    raise fail("factory", type(factory).__name__, str(tuple(_factory_classes())),
               problem="cannot be recorded")


def factory_from_json(doc: Any, path: str | os.PathLike[str]) -> Any:
    """The factory :func:`factory_to_json` recorded (fields checked: str, number, list).

    Raises
    ------
    DataError
        Naming ``path`` if the kind is unknown or the fields are not the factory's.
    """
    classes = _factory_classes()
    kind = doc.get("kind") if isinstance(doc, dict) else None
    if kind not in classes:
        raise DataError(path, f"is not a factory kind; allowed: {tuple(classes)}",
                        field="factory.kind", value=kind)
    cls = classes[kind]
    names = {f.name for f in dataclasses.fields(cls)}
    fields = {k: v for k, v in doc.items() if k != "kind"}
    if set(fields) != names:
        raise DataError(path, f"has the fields {sorted(fields)}; expected {sorted(names)}",
                        field="factory")
    for k, v in fields.items():
        ok = (isinstance(v, (str, int, float)) and not isinstance(v, bool)) or (
            isinstance(v, list) and all(isinstance(x, (int, float))
                                        and not isinstance(x, bool) for x in v))
        if not ok:
            raise DataError(path, "is not a string, a number or a list of numbers",
                            field=f"factory.{k}", value=v)
    return cls(**{k: tuple(float(x) for x in v) if isinstance(v, list) else v
                  for k, v in fields.items()})


def save_run(path: str | os.PathLike[str], out: TrainOutput, *, method: str, seed: int
             ) -> None:
    """Record a finished run as JSON at ``path`` (atomically).

    Parameters
    ----------
    path : path-like
        The record (``OUT/run.json``).
    out : TrainOutput
        Its ``extra`` must be JSON-friendly, as :class:`TrainOutput` requires.
    method : str
    seed : int
    """
    atomic_write_json(path, {"format": RUN_FORMAT, "version": RUN_VERSION, "method": method,
                             "seed": int(seed), "env_id": out.env_id,
                             "episodes": int(out.episodes), "steps": int(out.steps),
                             "curve": out.curve, "extra": out.extra,
                             "factory": factory_to_json(out.factory)})


def load_run(path: str | os.PathLike[str]) -> tuple[dict[str, Any], TrainOutput]:
    """The record :func:`save_run` wrote, and its :class:`TrainOutput`.

    Read as JSON (:func:`asm_envs.safe_io.read_json_file`); nothing is unpickled. The
    factory may still load files its run wrote (an SB3 zip through SB3's own ``load``:
    trusted run directories only).

    Raises
    ------
    DataError
        If ``path`` is not a run record of this version (e.g. one of an older version,
        whose policy was in a pickle, ``output.pkl``, that is never loaded).
    """
    doc = read_json_file(path)
    if doc.get("format") != RUN_FORMAT or doc.get("version") != RUN_VERSION:
        raise DataError(path, f"is not a {RUN_FORMAT!r} record of version {RUN_VERSION} "
                              "(an older run's output.pkl is never loaded: train it again "
                              "with --fresh)", value=doc.get("format"))
    for key, kind in (("env_id", str), ("episodes", int), ("steps", int), ("curve", list),
                      ("extra", dict)):
        if not isinstance(doc.get(key), kind) or isinstance(doc.get(key), bool):
            raise DataError(path, f"is not a {kind.__name__}", field=key, value=doc.get(key))
    out = TrainOutput(factory=factory_from_json(doc.get("factory"), path),
                      env_id=doc["env_id"], episodes=doc["episodes"], steps=doc["steps"],
                      curve=doc["curve"], extra=doc["extra"])
    return doc, out


def make_context(method: str, seed: int, out_dir: str | Path, *, hyperparams: str | Path | None
                 = None, override: dict[str, Any] | None = None, **kwargs: Any) -> RunContext:
    """A :class:`RunContext` with the method's hyperparameters loaded: its row, then
    ``override`` (a preset's knobs), then the ``hyperparams`` file's entry
    (:func:`baselines.config.effective_hyperparams`)."""
    hp = effective_hyperparams(method, override, hyperparams)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return RunContext(method=method, seed=int(seed), out_dir=out, hp=hp, **kwargs)


def evaluate_output(out: TrainOutput, name: str, tilts: list[float], seeds: list[int], *,
                    workers: int = 1, progress: bool = False) -> list[dict[str, Any]]:
    """Evaluate a trained run; the records' scalars (JSON-friendly)."""
    records = evaluate({name: out.factory}, tilts, seeds, env_id=out.env_id, workers=workers,
                       progress=progress)
    return [r.scalars() for r in records]


def train_and_evaluate(ctx: RunContext, *, eval_tilts: list[float], eval_seeds: int,
                       workers: int = 1) -> dict[str, Any]:
    """Train ``ctx`` and evaluate it at ``eval_tilts`` with ``eval_seeds`` episodes each.

    Returns
    -------
    dict
        ``method, seed, tilt_deg, env_id, episodes, steps, curve, extra, records,
        wall_time_s`` (the run's result document).
    """
    set_torch_threads(1)
    t0 = time.perf_counter()
    out = get_method(ctx.method).train(ctx)
    t_train = time.perf_counter() - t0
    records = evaluate_output(out, ctx.method, eval_tilts, eval_seeds_for(ctx.seed, eval_seeds),
                              workers=workers, progress=ctx.progress)
    return {"method": ctx.method, "seed": ctx.seed, "tilt_deg": ctx.tilt_deg,
            "env_id": out.env_id, "episodes": out.episodes, "steps": out.steps,
            "curve": out.curve, "extra": out.extra, "records": records,
            "train_wall_s": t_train, "wall_time_s": time.perf_counter() - t0}
