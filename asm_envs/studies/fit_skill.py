"""Fit and write the default skill: pipeline steps 1-4 in simulation, with its summary.

``asm-envs fit-skill`` calls :func:`fit_and_save_skill`, then prints
:func:`format_skill_table`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_write_json
from asm_envs.demos import build_skill
from asm_envs.skills import SkillMemory

__all__ = ["fit_and_save_skill", "format_skill_table", "skill_summary"]


def skill_summary(skill: SkillMemory, *, path: str | os.PathLike[str], seed: int,
                  n_demos: int, wall_s: float) -> dict[str, Any]:
    """What a fitted skill file holds, as a JSON-ready dict.

    Parameters
    ----------
    skill : SkillMemory
        The fitted skill.
    path : path-like
        Where it was written.
    seed, n_demos : int
        The master seed and the number of nominal demos (and expected-trace unrolls).
    wall_s : float
        Wall time of the fit [s].

    Returns
    -------
    dict
        ``skill_file``, ``digest`` (SHA-256 of the skill's arrays), ``seed``, ``n_demos``,
        ``tau_s`` per primitive [s], ``plan_steps``, ``plan_boundaries``,
        ``expected_tactile_range_counts`` (per primitive, the range of ``S_expected``
        minus its first sample [counts]) and ``wall_s``.
    """
    plan = skill.plan()
    return {
        "skill_file": os.fspath(path),
        "digest": skill.digest(),
        "seed": seed,
        "n_demos": n_demos,
        "tau_s": [p.tau for p in skill.primitives],
        "plan_steps": plan.n_steps,
        "plan_boundaries": list(plan.boundaries),
        "expected_tactile_range_counts": [
            [float(np.min(e - e[0])), float(np.max(e - e[0]))]
            for e in (skill.expected_tactile(i) for i in (1, 2, 3))
        ],
        "wall_s": wall_s,
    }


def fit_and_save_skill(out: str | os.PathLike[str], *, seed: int = 0, n_demos: int = 15,
                       summary_json: str | os.PathLike[str] | None = None,
                       progress: bool = True) -> tuple[SkillMemory, dict[str, Any]]:
    """Fit the skill (:func:`asm_envs.demos.build_skill`) and write it atomically to ``out``.

    Parameters
    ----------
    out : path-like
        The skill file to write (``.npz``).
    seed : int
        Master seed.
    n_demos : int
        Nominal demos and expected-trace unrolls, >= 1 (15 as the paper).
    summary_json : path-like, optional
        Also write :func:`skill_summary` there.
    progress : bool
        Show tqdm bars.

    Returns
    -------
    (SkillMemory, dict)
        The skill and its summary.
    """
    t0 = time.perf_counter()
    skill = build_skill(seed=seed, n_demos=n_demos, progress=progress)
    skill.save(out)
    summary = skill_summary(skill, path=out, seed=seed, n_demos=n_demos,
                            wall_s=time.perf_counter() - t0)
    if summary_json is not None:
        atomic_write_json(Path(summary_json), summary)
    return skill, summary


def format_skill_table(skill: SkillMemory, summary: dict[str, Any]) -> str:
    """The primitives' durations and step counts, and where the skill went."""
    lines = [f"{'primitive':<10}{'tau [s]':>10}{'steps':>8}"]
    lines += [f"{i:<10}{p.tau:>10.3f}{p.n_steps:>8d}"
              for i, p in enumerate(skill.primitives, start=1)]
    lines.append(f"wrote {summary['skill_file']} (sha256 {summary['digest'][:16]}...) in "
                 f"{summary['wall_s']:.1f} s")
    return "\n".join(lines)
