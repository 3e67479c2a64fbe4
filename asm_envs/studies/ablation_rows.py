"""The rows of the tactile-pattern ablation (``asm-envs ablate``): one table per geometry.

Each row switches one candidate mechanism off, or swaps an assumption for its
alternative; ``base`` has them all on. :func:`asm_envs.studies.ablation_variant.variant`
turns a row into its simulator, teacher and protocol. This module holds the tables only.
(``asm_envs.cli.ablate`` lists the row ids again, so that ``--help`` loads no study; a
test holds the two lists equal.)
"""

from __future__ import annotations

from typing import Any

__all__ = ["DEFAULT_TILTS", "ISSUE10_SCENE", "ISSUE10_TACTILE", "ROWS", "ROWS_BY_GEOMETRY"]

#: Row id -> (label, what is switched off), per geometry.
ROWS_BY_GEOMETRY: dict[str, dict[str, tuple[str, str]]] = {
    "robot": {
        "base": ("all mechanisms on", "-"),
        "no_press": ("teacher's push a pure torque", "the press on one side of the hand"),
        "no_protocol": ("unrolls with the roll-torque loop", "protocol difference"),
        "linear_skin": ("divider_ratio = 1", "convex film law"),
        "no_shear": ("shear_gain = 0", "shear term"),
        "no_torsion": ("torsion_gain = 0", "torsion term"),
        "vertical_blade": ("blade straight down", "blade along the approach"),
        "mirrored_mounting": ("lateral electrodes mirrored", "the finger's mounting"),
        "pinch_y": ("-v1 grasp (pinch along y)", "the robot's grasp"),
        "issue21": ("issue 21's calibration", "every change of issue 30"),
    },
    "v1": {
        "base": ("all mechanisms on", "-"),
        "no_asymmetry": ("centred blade", "asymmetric grasp"),
        "no_low_friction": ("edge friction 0.3", "low edge friction"),
        "equal_fingers": ("finger_sensitivity = (1, 1)", "unequal fingers"),
        "no_shear": ("shear_gain = 0", "shear term"),
        "no_torsion": ("torsion_gain = 0", "torsion term"),
        "no_protocol": ("unrolls with the roll-torque loop", "protocol difference"),
        "issue10": ("issue 10's calibration", "every change of issue 21"),
    },
}
#: Every row id of either geometry (for --rows).
ROWS: dict[str, tuple[str, str]] = {k: v for rows in ROWS_BY_GEOMETRY.values()
                                    for k, v in rows.items()}
#: Default tilts [deg]: both real trials' and two negative ones.
DEFAULT_TILTS = (2.5, 6.25, -2.5, -5.0)

#: Issue 10's calibration (asm-envs 0.2, env ids -v0): its scene knobs that issue 21
#: changed, and its whole electrode model.
ISSUE10_SCENE: dict[str, float] = {"blade_offset": 0.0, "edge_friction": 0.3}
ISSUE10_TACTILE: dict[str, Any] = {
    "kernel_sigma_m": 0.00363, "normal_power": 1.0, "normal_gain": 382.0,
    "shear_gain": -391.0, "torsion_gain": 19990.0, "film_counts": 168.0,
    "divider_ratio": 2.57, "baseline_counts": (240.0, 440.0), "lowpass_hz": 3.64,
    "noise_std_counts": 0.362, "drift_std_counts": 0.487, "finger_sensitivity": (1.0, 1.0)}
