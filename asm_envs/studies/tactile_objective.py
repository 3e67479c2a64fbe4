"""The tactile fit's objective: how far a candidate electrode model is from the robot.

The distance is between the statistics table of the authors' real corrected
demonstration (+2.5 deg) and that of the simulated corrected demos at 2.5 deg (pooled PCA
over the dataset's settings): :func:`distance` of :func:`simulated_statistics`. With the
``stats+pattern`` objective, :func:`pattern_penalty` of :func:`simulated_patterns` adds how
far the simulated electrode pattern misses the targets of issue 21
(:data:`~asm_envs.calibration.pattern.PATTERN_TARGETS`) against both real trials
(:func:`real_patterns`). No result of any learner enters it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from asm_envs.calibration.dataset_stats import SIM_CHANNEL_NAMES, shipped_trials_in_sim_order
from asm_envs.calibration.pattern import (
    PATTERN_TARGETS,
    mean_ds_pattern,
    pattern_cosine,
    pattern_statistics,
)
from asm_envs.calibration.real_trial import DEFAULT_TRIAL_ROLL_DEG
from asm_envs.calibration.tactile_stats import (
    BANDS,
    TactileRecording,
    band_report,
    tactile_statistics,
)
from asm_envs.sim.tactile import MAX_COUNT, TactileConfig
from asm_envs.studies.tactile_recording import DATASET_SETTINGS, simulate_recording

__all__ = [
    "INFEASIBLE",
    "NEGATIVE_TILTS",
    "distance",
    "pattern_penalty",
    "real_patterns",
    "simulated_patterns",
    "simulated_statistics",
]

#: Score of a candidate whose electrode range does not fit the ADC: above any feasible
#: candidate's distance, so the search never prefers an infeasible one.
INFEASIBLE = 1e4
#: Negative tilts at which RF6 must rise too (issue 30, item 5: the robot's RF6 rises at
#: either tilt sign) [deg].
NEGATIVE_TILTS = (-2.5, -5.0)


def simulated_statistics(config: TactileConfig, rec: dict, pad_pos: np.ndarray,
                         pad_nrm: np.ndarray, *, roll: float = 2.5,
                         counts: dict | None = None) -> dict:
    """The calibration statistics of ``config`` on the recorded loads (``counts``: its
    :func:`simulate_recording`, computed here when not given)."""
    if counts is None:
        counts = simulate_recording(config, rec, pad_pos, pad_nrm)
    unrolls = counts["nominal"]
    expected = unrolls.mean(axis=0)
    clipped = [np.mean((unrolls <= 0) | (unrolls >= MAX_COUNT))]
    b1, b2 = rec["boundaries"]
    cuts = {1: slice(0, b1), 2: slice(b1, b2), 3: slice(b2, None)}
    by_roll = {}
    for key in rec:
        if not isinstance(key, float) or key not in DATASET_SETTINGS:
            continue
        c = counts[key]
        clipped.append(np.mean((c <= 0) | (c >= MAX_COUNT)))
        by_roll[key] = [TactileRecording(dS={p: (x - expected)[s] for p, s in cuts.items()},
                                         raw={p: x[s] for p, s in cuts.items()}) for x in c]
    pooled = [r for rs in by_roll.values() for r in rs]
    stats = tactile_statistics(by_roll[roll], pooled=pooled, channel_names=SIM_CHANNEL_NAMES)
    # an electrode at the ADC's limit carries no signal and no noise: the real trial has none
    stats["clipped_fraction"] = float(max(clipped))
    return stats


def real_patterns() -> dict[float, dict[str, Any]]:
    """Per real trial tilt [deg]: its dS per primitive (in the simulator's channel order),
    its mean-dS pattern, its RMS, the largest rise of any electrode above rest [counts]
    and ``sound``, the mask of the simulator's channels that are sound on that trial (the
    hand-208 trial's duplicated LF channels are out of every target)."""
    out = shipped_trials_in_sim_order()
    for v in out.values():
        v["pattern"] = {p: mean_ds_pattern(x) for p, x in v["dS"].items()}
        v["rms"] = {p: float(np.sqrt(np.mean(x ** 2))) for p, x in v["dS"].items()}
    return out


def simulated_patterns(config: TactileConfig, rec: dict, pad_pos: np.ndarray,
                       pad_nrm: np.ndarray, real: dict[float, dict[str, Any]], *,
                       counts: dict | None = None) -> dict:
    """The pattern statistics of ``config`` on the recorded loads: at each real trial's tilt
    (with the cosine over that trial's sound channels), RF6's mean at the negative tilts
    of :data:`NEGATIVE_TILTS`, and the largest pinned fraction at every recorded tilt
    (``counts``: its :func:`simulate_recording`, computed here when not given)."""
    if counts is None:
        counts = simulate_recording(config, rec, pad_pos, pad_nrm)
    expected = counts["nominal"].mean(axis=0)
    b1, b2 = rec["boundaries"]
    rest = counts["baseline"]
    out: dict[str, Any] = {"tilts": {}, "pinned": {}, "negative": {}}
    for key in rec:
        if not isinstance(key, float):
            continue
        c = counts[key]
        st = pattern_statistics({2: [x[b1:b2] - expected[b1:b2] for x in c],
                                 3: [x[b2:] - expected[b2:] for x in c]},
                                names=SIM_CHANNEL_NAMES, saturation=config.response_range,
                                counts_by_prim={2: [x[b1:b2] - rest for x in c],
                                                3: [x[b2:] - rest for x in c]})
        out["pinned"][key] = st["pinned"]["max"]
        if key in real:
            mask = real[key]["sound"]
            for p in (2, 3):
                s = st["primitives"][p]
                s["cosine"] = pattern_cosine(np.asarray(s["pattern"])[mask],
                                             real[key]["pattern"][p][mask])
            out["tilts"][key] = st
        if key in NEGATIVE_TILTS:
            out["negative"][key] = {p: st["primitives"][p]["electrode"]["mean"] for p in (2, 3)}
    return out


def pattern_penalty(sim: dict, real: dict[float, dict[str, Any]],
                    targets: Any = PATTERN_TARGETS) -> float:
    """How far the simulated pattern misses issue 30's targets (0 when every one is met).

    Hinge terms: the cosine (over the trial's sound channels) below its minimum (and, more
    gently, below the 0.85 at which the two real trials agree), the strongest electrode
    not the target one or falling, its power share below the minimum, the fluctuation
    share outside its band (log), the RMS at the second trial's tilt outside 0.5-2x the
    real (log), RF6 not rising at the negative tilts (the robot's RF6 rises at either
    sign; scaled by the real first trial's RF6), and the largest pinned fraction above its
    maximum at any tilt. There is no RF6 / LF16 term: LF16 is one of the hand-208 trial's
    duplicated channels.
    """
    d = 0.0
    lo_fl, hi_fl = targets["fluctuation"]
    lo_rms, hi_rms = targets["rms_ratio"]
    i6 = SIM_CHANNEL_NAMES.index(targets["strongest"])
    for tilt, st in sim["tilts"].items():
        for p in (2, 3):
            s = st["primitives"][p]
            d += 10.0 * max(0.0, targets["cosine_min"] - s["cosine"])
            d += 2.0 * max(0.0, 0.85 - s["cosine"])
            strongest = s["strongest"]
            if strongest["name"] != targets["strongest"] \
                    or np.sign(strongest["mean"]) != targets["strongest_sign"]:
                d += 1.0
            d += 5.0 * max(0.0, targets["electrode_share_min"] - s["electrode"]["power_share"])
            fl = s["fluctuation_share"]
            if p in targets["fluctuation_primitives"] and fl is not None:
                fl = max(fl, 1e-4)
                d += 3.0 * (max(0.0, math.log(lo_fl / fl)) + max(0.0, math.log(fl / hi_fl)))
            if tilt != float(DEFAULT_TRIAL_ROLL_DEG):  # the first trial's RMS: issue 10's band
                r = max(s["rms"], 1e-3) / real[tilt]["rms"][p]
                d += 2.0 * (max(0.0, math.log(lo_rms / r)) + max(0.0, math.log(r / hi_rms)))
    first = real.get(float(DEFAULT_TRIAL_ROLL_DEG))
    for per in sim.get("negative", {}).values():
        for p, rf6 in per.items():
            scale = (abs(float(first["pattern"][p][i6])) if first is not None
                     and "pattern" in first else 100.0)
            d += 5.0 * max(0.0, -rf6) / max(scale, 1.0) + (1.0 if rf6 <= 0.0 else 0.0)
    # A pinned electrode carries no information, and the real ones are not pinned (their
    # film's range exceeds their largest rise): a steep hinge, so the search cannot buy
    # the other statistics with saturated electrodes.
    d += 50.0 * sum(max(0.0, v - targets["pinned_max"]) for v in sim["pinned"].values())
    return d


def distance(sim_stats: dict, real_stats: dict) -> float:
    """Distance between two statistics tables (squared log ratios, shares as 1 - share)."""
    d = 0.0
    for prim in (2, 3):
        s, r = sim_stats["primitives"][prim], real_stats["primitives"][prim]
        d += math.log(max(s["rms"], 1e-3) / r["rms"]) ** 2
        d += math.log(max(s["white_noise"], 1e-3) / r["white_noise"]) ** 2
        for key in ("top_share", "pc1_share"):
            d += math.log(max(1.0 - s[key], 1e-3) / max(1.0 - r[key], 1e-3)) ** 2
        hi = BANDS["dims_pooled"][prim][1]
        d += 0.1 * max(0, s["dims_pooled"] - hi) ** 2
    sl, rl = sim_stats["loading"], real_stats["loading"]
    d += math.log(max(sl["max_excursion"], 1e-3) / rl["max_excursion"]) ** 2
    d += math.log(max(1.0 - sl["rising_share"], 0.05) / max(1.0 - rl["rising_share"], 0.05)) ** 2
    # the calibration bands come from the real measurement too: leaving one costs extra
    for row in band_report(sim_stats):
        if not row["inside"]:
            edge = row["low"] if row["value"] < row["low"] else row["high"]
            d += 4.0 * math.log(max(row["value"], 1e-3) / max(edge, 1e-3)) ** 2 + 0.5
    clipped = sim_stats.get("clipped_fraction", 0.0) - real_stats.get("clipped_fraction", 0.0)
    if clipped > 0:
        d += 2.0 + 100.0 * clipped
    return d
