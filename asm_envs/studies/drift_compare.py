"""How far one variant's quantities drift from the host's, in physical units.

The quantities are :func:`asm_envs.studies.drift_worker.compute_quantities`' arrays; a
difference of shapes (a run that took another number of steps) is an infinite drift.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from asm_envs.skills import SkillMemory
from asm_envs.skills.drift import pose_difference
from asm_envs.studies.drift_variants import EPISODE_KINDS

__all__ = ["compare", "compare_skill", "max_abs_difference", "rms_difference",
           "skill_quantities"]


def rms_difference(a: np.ndarray, b: np.ndarray) -> float:
    """RMS of ``a - b`` (in their unit); inf if the shapes differ, 0 if empty."""
    if a.shape != b.shape:
        return float("inf")
    return float(np.sqrt(np.mean((a - b) ** 2))) if a.size else 0.0


def max_abs_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Largest ``|a - b|`` (in their unit); inf if the shapes differ, 0 if empty."""
    if a.shape != b.shape:
        return float("inf")
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def skill_quantities(skill: SkillMemory) -> dict[str, np.ndarray]:
    """A skill's ``skill_pose`` (its plan's poses) and ``skill_tactile`` (``S_expected``
    of primitives 1-3 concatenated [counts]), as the worker records them."""
    return {"skill_pose": skill.plan().poses,
            "skill_tactile": np.concatenate([skill.expected_tactile(i) for i in (1, 2, 3)])}


def compare_skill(ref: dict[str, np.ndarray], other: dict[str, np.ndarray]) -> dict[str, Any]:
    """The drift of a skill's plan and expected traces (``skill_pose``, ``skill_tactile``).

    Returns
    -------
    dict
        ``position_mm``, ``orientation_deg`` (largest pose differences), ``pose_max_abs``,
        ``expected_tactile_counts`` (largest), ``expected_tactile_rms_counts`` and
        ``bit_identical``.
    """
    return {**pose_difference(ref["skill_pose"], other["skill_pose"]),
            "pose_max_abs": max_abs_difference(ref["skill_pose"], other["skill_pose"]),
            "expected_tactile_counts": max_abs_difference(ref["skill_tactile"],
                                                          other["skill_tactile"]),
            "expected_tactile_rms_counts": rms_difference(ref["skill_tactile"],
                                                          other["skill_tactile"]),
            "bit_identical": bool(np.array_equal(ref["skill_pose"], other["skill_pose"])
                                  and np.array_equal(ref["skill_tactile"],
                                                     other["skill_tactile"]))}


def compare(ref: dict[str, np.ndarray], other: dict[str, np.ndarray]) -> dict[str, Any]:
    """The drift of ``other`` from ``ref`` in physical units, per quantity.

    Returns
    -------
    dict
        ``demo`` (``position_mm``, ``orientation_deg``, ``tactile_counts``,
        ``tactile_rms_counts``, ``paint_fraction``, ``bit_identical``), ``skill``
        (:func:`compare_skill`, when both hold a skill) and ``episode_oracle`` /
        ``episode_kernel_weights`` (``misalignment_deg``, ``misalignment_rms_deg``,
        ``paint_fraction``, ``n_steps`` of both).
    """
    d: dict[str, Any] = {
        "demo": {**pose_difference(ref["demo_pose"], other["demo_pose"]),
                 "tactile_counts": max_abs_difference(ref["demo_tactile"],
                                                      other["demo_tactile"]),
                 "tactile_rms_counts": rms_difference(ref["demo_tactile"],
                                                      other["demo_tactile"]),
                 "paint_fraction": max_abs_difference(ref["demo_paint"], other["demo_paint"]),
                 "bit_identical": bool(np.array_equal(ref["demo_pose"], other["demo_pose"])
                                       and np.array_equal(ref["demo_tactile"],
                                                          other["demo_tactile"]))},
    }
    if "skill_pose" in ref and "skill_pose" in other:
        d["skill"] = compare_skill(ref, other)
    for kind in EPISODE_KINDS:
        d[f"episode_{kind}"] = {
            "misalignment_deg": max_abs_difference(ref[f"{kind}_misalignment_deg"],
                                                   other[f"{kind}_misalignment_deg"]),
            "misalignment_rms_deg": rms_difference(ref[f"{kind}_misalignment_deg"],
                                                   other[f"{kind}_misalignment_deg"]),
            "paint_fraction": max_abs_difference(ref[f"{kind}_paint"], other[f"{kind}_paint"]),
            "n_steps": [int(ref[f"{kind}_misalignment_deg"].size),
                        int(other[f"{kind}_misalignment_deg"].size)],
        }
    return d
