"""One run: train a method (``RunContext``) and evaluate it with ``asm_envs.evaluation``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from asm_envs.evaluation import evaluate

from .common import RunContext, TrainOutput, eval_seeds_for, set_torch_threads
from .config import load_hyperparams, merge
from .registry import get_method

__all__ = ["evaluate_output", "make_context", "train_and_evaluate"]


def make_context(method: str, seed: int, out_dir: str | Path, *, hyperparams: str | Path | None
                 = None, override: dict[str, Any] | None = None, **kwargs: Any) -> RunContext:
    """A :class:`RunContext` with the method's hyperparameters (and ``override``) loaded."""
    get_method(method)
    hp = merge(load_hyperparams(method, hyperparams), override)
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
