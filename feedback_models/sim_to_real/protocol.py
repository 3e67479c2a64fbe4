"""The fixed choices of the sim-to-real check: targets, primitives, families, finger maps.

Every value here was fixed before any model was scored on the real trials; nothing is
chosen by its score.
"""

from __future__ import annotations

__all__ = [
    "GOAL_FAMILY",
    "GOAL_NMSE_MAX",
    "MAP_ROLES",
    "PLOTTED_ELECTRODE",
    "PRIMS",
    "REPLAY_FAMILY",
    "RESULT_MAP",
    "TARGETS",
    "TILT_ATOL_DEG",
]

#: Extraction of the real C_target: (convention, smoothing) per target id, primary first
#: (:func:`asm_envs.datasets.real_pairs.real_coupling_target`).
TARGETS: dict[str, tuple[str, str]] = {
    "primary": ("ours", "authors"),
    "authors": ("authors", "authors"),
    "ours_10hz": ("ours", "ours"),
}
#: The coupled primitives scored.
PRIMS: tuple[int, ...] = (2, 3)
#: The family of the open-loop replay (the paper's model).
REPLAY_FAMILY = "pmnn_100"
#: The family the goals are stated for (issue 21: PMNN-100).
GOAL_FAMILY = "pmnn_100"
#: The finger map that is the result: simulated finger 0 sits where the robot's RF does
#: (docs/robot_grasp.md). The other map is reported as a diagnostic only.
RESULT_MAP = "rf_first"
#: How the outputs name each map's role.
MAP_ROLES: dict[str, str] = {"rf_first": "geometric: the result",
                             "lf_first": "swapped: a diagnostic only"}
#: NMSE bound of the goals: 1 is the NMSE of predicting the real mean.
GOAL_NMSE_MAX = 1.0
#: The electrode the paper's robot figure plots: the right finger's #6.
PLOTTED_ELECTRODE = "RF6"
#: Two tilts closer than this are the same setting, deg.
TILT_ATOL_DEG = 1e-6
