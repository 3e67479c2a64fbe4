"""Closed-loop evaluation of a learned policy against the nominal plan and the oracle.

The paper's step 4 in simulation, as ``asm-envs closed-loop`` runs it
(:func:`run_closed_loop`): unroll ``asm_envs/TiltBoardScraping-v2`` at the trained tilts
and at unseen ones, with the coupling term computed online by a learned model (a
:class:`~feedback_models.policy.CouplingPolicy` bundle, loaded by
:func:`feedback_models.closed_loop.bundle_factory`), and compare with the nominal plan (no
coupling) and the privileged oracle. The episodes run through :mod:`asm_envs.evaluation`;
the figures are :mod:`feedback_models.closed_loop_figures`, the video
:mod:`feedback_models.closed_loop_video`; :func:`policy_latency` times one control step.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import asm_envs  # noqa: F401  (registers the env ids)
from asm_envs.atomic import atomic_write_json, atomic_write_text
from asm_envs.evaluation import PolicyFactory, builtin, evaluate, format_summary, summarize

from .closed_loop import bundle_factory
from .closed_loop_figures import plot_traces
from .closed_loop_video import side_by_side_video

__all__ = ["EPISODE_FIELDS", "TRAINED_TILTS", "UNSEEN_TILTS", "policy_latency",
           "run_closed_loop"]

#: The dataset's tilts, which a model is trained on [deg].
TRAINED_TILTS: tuple[float, ...] = (2.5, 5.0, 7.5, 10.0)
#: Tilts no demo was recorded at [deg]: between, beyond and of the other sign.
UNSEEN_TILTS: tuple[float, ...] = (1.25, 6.25, 8.75, 12.0, -5.0)
#: What ``results.json`` keeps of each episode.
EPISODE_FIELDS: tuple[str, ...] = ("policy", "tilt_deg", "seed", "misalignment_p3_mean_deg",
                                   "misalignment_p3_max_deg", "flat_contact",
                                   "paint_removed", "success", "unstable")


def policy_latency(model_dir: Path, repeats: int = 5000) -> dict[str, float]:
    """Median and p90 wall time of one control step of the policy at batch 1 [us].

    Parameters
    ----------
    model_dir : Path
        A coupling-policy bundle.
    repeats : int
        Timed calls, on one observation of primitive 2 (where the model runs) at 10 deg.

    Returns
    -------
    dict
        ``median_us``, ``p90_us`` [us] and ``repeats``.
    """
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    policy = bundle_factory(model_dir)(env)
    obs, _ = env.reset(seed=0, options={"roll_deg": 10.0})
    for _ in range(300):  # into primitive 2, where the model runs
        obs, *_ = env.step(policy(obs))
    times = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        policy(obs)
        times[i] = time.perf_counter() - t0
    env.close()
    return {"median_us": float(np.median(times) * 1e6),
            "p90_us": float(np.percentile(times, 90) * 1e6), "repeats": repeats}


def run_closed_loop(model: Path, out: Path, *, ffnn: Path | None = None,
                    dataset: Path | None = None, seeds: int = 10,
                    trained_tilts: Sequence[float] = TRAINED_TILTS,
                    unseen_tilts: Sequence[float] = UNSEEN_TILTS, workers: int = 2,
                    video: bool = True, progress: bool = True,
                    command: str | None = None) -> dict[str, Any]:
    """Evaluate nominal, the model (and an FFNN), oracle; write the tables, figures, video.

    Prints the summary table, the latency and what it wrote.

    Parameters
    ----------
    model : Path
        Coupling-policy bundle of the PMNN (the ``pmnn``, "adapted", policy).
    out : Path
        Output directory: ``results.json``, ``table.md``, ``traces_{tilt}deg.png`` per
        trained tilt and, with ``video``, ``side_by_side_10deg.gif`` (``.mp4``, ``.png``).
    ffnn : Path, optional
        Coupling-policy bundle of an FFNN, evaluated alongside (policy ``ffnn``).
    dataset : Path, optional
        Corrected dataset whose demos the trace figures show.
    seeds : int
        Episodes per tilt (seeds ``0 .. seeds-1``).
    trained_tilts, unseen_tilts : sequence of float
        Board rolls [deg]; one trace figure per trained tilt.
    workers : int
        Worker processes.
    video : bool
        Write the side-by-side video (skipped with a note on stderr if rendering fails).
    progress : bool
        Progress bars.
    command : str, optional
        The command line, recorded in ``results.json``.

    Returns
    -------
    dict
        The ``results.json`` document.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    factories: dict[str, PolicyFactory] = {"nominal": builtin("nominal"),
                                           "pmnn": bundle_factory(model)}
    if ffnn is not None:
        factories["ffnn"] = bundle_factory(ffnn)
    factories["oracle"] = builtin("oracle")
    policies = list(factories)
    tilts = [*trained_tilts, *unseen_tilts]
    t0 = time.perf_counter()
    results = evaluate(factories, tilts, list(range(seeds)), workers=workers,
                       progress=progress, keep_traces=True)
    wall = time.perf_counter() - t0
    summary = summarize(results)
    table = format_summary(summary)
    print(table)
    latency = policy_latency(model)
    print(f"policy latency at batch 1: median {latency['median_us']:.1f} us "
          f"(p90 {latency['p90_us']:.1f} us)")
    figures = plot_traces(results, dataset, list(trained_tilts), out)
    gif = mp4 = None
    if video:
        try:
            files = side_by_side_video(model, out)
        except Exception as exc:  # rendering is optional: say why it was skipped
            print(f"video skipped: {type(exc).__name__}: {exc}", file=sys.stderr)
        else:
            gif, mp4 = str(files.gif), files.mp4 and str(files.mp4)
            print(files.describe())
    doc = {
        "command": command,
        "policies": policies, "trained_tilts_deg": list(trained_tilts),
        "unseen_tilts_deg": list(unseen_tilts), "seeds": seeds, "wall_time_s": wall,
        "summary": summary, "latency": latency, "figures": [str(f) for f in figures],
        "video": gif, "video_mp4": mp4,
        "episodes": [{k: getattr(r, k) for k in EPISODE_FIELDS} for r in results],
    }
    atomic_write_json(out / "results.json", doc)
    atomic_write_text(out / "table.md", table + "\n")
    print(f"wrote {out / 'results.json'} ({len(results)} episodes in {wall:.0f} s)")
    return doc
