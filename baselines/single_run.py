"""One RL run of a method: train (or reload), evaluate, write result.json and curve.png.

What ``asm-envs rl train`` runs. :func:`train_single_run` trains a method into its run
directory, resumable from its last checkpoint (SB3 methods: SB3's own save/load in
``OUT/checkpoint/``; episodic methods and the retraining loop: ``OUT/checkpoint.npz``),
records the finished run in ``OUT/run.json`` (:func:`baselines.runner.save_run`), then
evaluates it with :func:`asm_envs.evaluation.evaluate` and writes ``OUT/result.json`` and,
when the run has a learning curve, ``OUT/curve.png``. With ``eval_only`` it reloads a
finished run from its ``run.json`` instead of training.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from asm_envs.atomic import atomic_write_json
from asm_envs.errors import DataError

from .common import TrainOutput, eval_seeds_for, set_torch_threads
from .config import TRAINED, UNSEEN
from .registry import get_method
from .retrain_loop import distillation_table
from .runner import evaluate_output, load_run, make_context, save_run
from .stats import curve_bands, plot_curves

__all__ = ["SingleRun", "default_eval_tilts", "format_single_run", "train_single_run"]


@dataclass(frozen=True)
class SingleRun:
    """What :func:`train_single_run` did.

    Attributes
    ----------
    method : str
    seed : int
    output : TrainOutput
        The trained (or reloaded) run.
    records : list of dict
        The final evaluation's episode records (JSON scalars).
    result : Path
        ``OUT/result.json``.
    curve_png : Path or None
        ``OUT/curve.png``, or None when the run has no learning curve.
    """

    method: str
    seed: int
    output: TrainOutput
    records: list[dict[str, Any]]
    result: Path
    curve_png: Path | None


def default_eval_tilts(tilt_deg: float | None) -> list[float]:
    """The evaluation tilts [deg]: ``[tilt_deg]``, or the trained and unseen tilts."""
    return [tilt_deg] if tilt_deg is not None else [*TRAINED, *UNSEEN]


def train_single_run(method: str, out: Path, *, seed: int = 0, episodes: int | None = None,
                     tilt_deg: float | None = None, pmnn: Path | None = None,
                     dataset: Path | None = None, hyperparams: Path | None = None,
                     eval_tilts: Sequence[float] | None = None, eval_seeds: int = 10,
                     curve_points: int = 0, workers: int = 2, eval_only: bool = False,
                     fresh: bool = False, progress: bool = True) -> SingleRun:
    """Train (or reload) one run of ``method`` in ``out`` and evaluate it.

    Parameters
    ----------
    method : str
        A method of :data:`baselines.registry.METHODS`.
    out : Path
        The run directory (checkpoints, ``run.json``, ``result.json``, ``curve.png``,
        TensorBoard logs in ``tb/``).
    seed : int
        Training seed.
    episodes : int, optional
        Env-episode budget (default: the method's ``n_timesteps``).
    tilt_deg : float, optional
        Tilt of a per-tilt or fine-tuning method [deg].
    pmnn : Path, optional
        The demo PMNN bundle (the PMNN-based methods).
    dataset : Path, optional
        The demo dataset (the methods that retrain on it: ``pi2_retrain``).
    hyperparams : Path, optional
        RL-Zoo-format overrides, merged over the method's own.
    eval_tilts : sequence of float, optional
        Evaluation tilts [deg] (default: :func:`default_eval_tilts`); the learning
        curve is evaluated at them too.
    eval_seeds : int
        Env seeds (episodes) per tilt of the final evaluation and of every learning-curve
        point: ``1000 * seed + k``, ``k < eval_seeds``.
    curve_points : int
        Learning-curve evaluations over the budget.
    workers : int
        Evaluation workers.
    eval_only : bool
        Reload the finished run of ``out/run.json`` instead of training.
    fresh : bool
        Ignore existing checkpoints.
    progress : bool

    Returns
    -------
    SingleRun

    Raises
    ------
    asm_envs.errors.DataError
        If a checkpoint or ``run.json`` cannot be trusted, or ``run.json`` records a run
        of another method (``eval_only``).
    """
    set_torch_threads(1)
    tilts = list(eval_tilts) if eval_tilts else default_eval_tilts(tilt_deg)
    if eval_only:
        doc, output = load_run(out / "run.json")
        if doc.get("method") != method:
            raise DataError(out / "run.json", f"records a run of another method; "
                                              f"--method is {method!r}",
                            field="method", value=doc.get("method"))
    else:
        ctx = make_context(method, seed, out, hyperparams=hyperparams,
                           episodes=episodes, tilt_deg=tilt_deg,
                           curve_tilts=tuple(tilts),
                           # the curve's points (the start included) on the final
                           # evaluation's env seeds, so they compare episode for episode
                           curve_seeds=eval_seeds_for(seed, eval_seeds),
                           curve_points=curve_points, pmnn_bundle=pmnn,
                           dataset=dataset, progress=progress, resume=not fresh)
        output = get_method(method).train(ctx)
        save_run(out / "run.json", output, method=method, seed=seed)
    records = evaluate_output(output, method, tilts, eval_seeds_for(seed, eval_seeds),
                              workers=workers, progress=progress)
    run = {"method": method, "seed": seed, "env_id": output.env_id,
           "episodes": output.episodes, "records": records, "curve": output.curve}
    bands = curve_bands([run])
    atomic_write_json(out / "result.json",
                      {**run, "learning_curves": bands, "extra": output.extra})
    png = None
    if bands:
        png = plot_curves({"methods": {method: {"learning_curves": bands}}},
                          out / "curve.png")
    return SingleRun(method=method, seed=seed, output=output, records=records,
                     result=out / "result.json", curve_png=png)


def format_single_run(run: SingleRun) -> str:
    """The run's summary: the distillation log (``pi2_retrain``) and the mean misalignment.

    Parameters
    ----------
    run : SingleRun

    Returns
    -------
    str
        For ``pi2_retrain`` with a history, its per-iteration table
        (:func:`baselines.retrain_loop.distillation_table`), then one line: env
        episodes, the mean misalignment [deg] over the evaluation episodes and the files
        written.
    """
    lines = []
    history = run.output.extra.get("history")
    if run.method == "pi2_retrain" and history:
        lines.append(distillation_table(history))
    mis = [r["misalignment_p3_mean_deg"] for r in run.records]
    lines.append(f"{run.method} seed {run.seed}: {run.output.episodes} env episodes, mean "
                 f"misalignment {sum(mis) / len(mis):.2f} deg over {len(mis)} episodes; "
                 f"wrote {run.result}"
                 + (f" and {run.curve_png}" if run.curve_png is not None else ""))
    return "\n".join(lines)
