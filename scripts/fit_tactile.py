#!/usr/bin/env python
"""Fit the electrode model's knobs to the real robot trial's tactile statistics.

This is calibration against a measurement: the distance is between the statistics table of
the authors' real corrected demonstration (+2.5 deg) and that of simulated corrected demos
at 2.5 deg (pooled PCA over the dataset's settings), plus, with ``--objective
stats+pattern`` (the default), how far the simulated electrode pattern misses the targets
of issue 21 (``asm_envs.calibration.pattern.PATTERN_TARGETS``) against BOTH real trials
(+2.5 deg and about +6.25 deg): the cosine of the mean-dS pattern, RF6 strongest and
rising with its power share, RF6 against LF16, the fluctuation share, the RMS at 6.25 deg,
and no electrode pinned at its saturation at any recorded tilt within +-10 deg. The film
law's largest rise must also exceed the largest rise above rest that a real electrode
shows (a measured lower bound on the sensor's range). No result of any learner enters it.

The physics of the recording is the default SimConfig's, with ``--set scene.FIELD=VALUE``
overrides (e.g. the grasp: ``scene.blade_offset``); those are not fitted here.

The physics is run once: every tactile sample of the simulated episodes logs the contact
loads it came from (pad normal forces, fingertip forces and torques,
``ScrapingSim.contact_log``). Each candidate electrode model is then evaluated offline on
those loads, with its own noise, drift and filter, which makes one evaluation take about a
second. ``S_expected`` is the mean trace of the nominal unrolls (the pipeline fits a DMP to
that mean; the difference is below the noise).

The fitted knobs are printed and written to ``OUT/fit.json``; copy them into
``asm_envs.sim.tactile.TactileConfig`` to adopt them (the defaults there record the fit).

Examples
--------
  python scripts/fit_tactile.py --out runs/fit_tactile
  python scripts/fit_tactile.py --out runs/fit_tactile --iterations 300 --demos 8
  python scripts/fit_tactile.py --out /tmp/fit --objective stats --iterations 20
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize
from tqdm.auto import tqdm

from asm_envs.atomic import atomic_write_json
from asm_envs.calibration.dataset_stats import (
    SIM_CHANNEL_NAMES,
    real_statistics,
    shipped_trials_in_sim_order,
)
from asm_envs.calibration.pattern import (
    PATTERN_TARGETS,
    mean_ds_pattern,
    pattern_cosine,
    pattern_statistics,
    pinned_fractions,
)
from asm_envs.calibration.real_trial import DEFAULT_TRIAL_ROLL_DEG, HAND208_ROLL_DEG
from asm_envs.calibration.tactile_stats import (
    BANDS,
    TactileRecording,
    band_report,
    tactile_statistics,
)
from asm_envs.demos import build_skill, collect_demos, unroll_plan
from asm_envs.demos.demonstrator import DemonstratorConfig
from asm_envs.sim import ScrapingSim
from asm_envs.sim.knob_ranges import (
    DEMO_KNOB_RANGES,
    ROBOT_PUSH_LEVER,
    TACTILE_KNOB_RANGES,
    at_bound,
)
from asm_envs.sim.scene import V1_GRASP, SceneConfig
from asm_envs.sim.simulator import SimConfig
from asm_envs.sim.tactile import MAX_COUNT, BioTacArray, TactileConfig, film_response_range

#: Knobs of TactileConfig that the fit moves, with their search bounds: the physical ranges
#: of asm_envs.sim.knob_ranges, each with its source. There is no per-finger sensitivity:
#: no measurement on a sound finger supports one (the hand-208 trial's LF channels are
#: faulty).
KNOBS: dict[str, tuple[float, float]] = {
    name: (r.low, r.high) for name, r in TACTILE_KNOB_RANGES.items()}
#: Score of a candidate whose electrode range does not fit the ADC: above any feasible
#: candidate's distance, so the search never prefers an infeasible one.
INFEASIBLE = 1e4
#: The electrode model the fit starts from and keeps fixed outside KNOBS.
FIT_BASE = {"finger_sensitivity": (1.0, 1.0)}
#: Corrected settings of the dataset (the pooled PCA of the sign-blind statistics).
DATASET_SETTINGS = (2.5, 5.0, 7.5, 10.0)
#: Further settings of the recording: the second real trial's tilt, and negative tilts for
#: the pinning target (no pinned electrode within +-10 deg).
PATTERN_SETTINGS = (float(HAND208_ROLL_DEG), -2.5, -5.0, -10.0)
#: Negative tilts at which RF6 must rise too (issue 30, item 5: the robot's RF6 rises at
#: either tilt sign).
NEGATIVE_TILTS = (-2.5, -5.0)
#: Spread of the resting counts over the electrodes of a sensor, at most [counts].
BASELINE_SPREAD = 200.0


def record(sim: ScrapingSim, *, settings: tuple[float, ...], n_demos: int, n_unrolls: int,
           seed: int, teacher: DemonstratorConfig | None = None) -> dict:
    """Run the skill's unrolls and corrected demos once, logging the contact loads."""
    skill = build_skill(seed=seed, n_demos=15, progress=False, sim=sim)
    plan = skill.plan()
    out: dict = {"boundaries": tuple(int(b) // sim.tactile_every for b in plan.boundaries)}
    sim.contact_log = log = []
    unroll_plan(skill, n_unrolls, seed, sim=sim)
    out["nominal"] = _split(log, n_unrolls)
    for roll in tqdm(settings, desc="corrected demos", unit="setting"):
        log.clear()
        demos = collect_demos((roll,), n_demos=n_demos, seed=seed, mode="corrected",
                              plan=plan, progress=False, sim=sim, config=teacher)
        if any(d.sim_unstable for d in demos):
            raise RuntimeError(f"a corrected demo at {roll} deg went unstable")
        out[float(roll)] = _split(log, n_demos)
    sim.contact_log = None
    return out


def _split(log: list, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pads, forces, torques = (np.array([e[i] for e in log]) for i in range(3))
    return tuple(a.reshape(n, -1, *a.shape[1:]) for a in (pads, forces, torques))


def simulate_counts(arr: BioTacArray, loads: tuple, seed: int) -> np.ndarray:
    """Counts (n_episodes, T, 38) of ``arr`` on logged loads; episode ``i`` seeded ``(seed, i)``."""
    pads, forces, torques = loads
    out = np.empty((pads.shape[0], pads.shape[1], arr.n_channels))
    for i in range(pads.shape[0]):
        arr.reset(np.random.default_rng([seed, i]))
        out[i] = arr.sample_sequence(pads[i], forces[i], torques[i])
    return out


def simulate_recording(config: TactileConfig, rec: dict, pad_pos: np.ndarray,
                       pad_nrm: np.ndarray) -> dict:
    """The counts of ``config`` on every recorded setting: ``"nominal"`` (seeded 7), each
    corrected setting (seeded 11), and ``"baseline"``, the sensor's resting values (38,).
    Both the statistics and the pattern read these, so one evaluation simulates once."""
    arr = BioTacArray(pad_pos, pad_nrm, config, n_fingers=2)
    out: dict = {"nominal": simulate_counts(arr, rec["nominal"], 7),
                 "baseline": arr.baseline.reshape(-1)}
    for key, loads in rec.items():
        if isinstance(key, float):
            out[key] = simulate_counts(arr, loads, 11)
    return out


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


def _from_unit(u: np.ndarray) -> dict[str, float]:
    """Knob values from coordinates in [0, 1] (log-spaced for positive ranges)."""
    values: dict[str, Any] = {}
    for v, (name, (lo, hi)) in zip(np.clip(u, 0.0, 1.0), KNOBS.items(), strict=True):
        values[name] = float(lo * (hi / lo) ** v) if lo > 0 else float(lo + v * (hi - lo))
    return values


def _to_unit(config: TactileConfig) -> np.ndarray:
    """Coordinates in [0, 1] of ``config``'s knobs, clipped into the search box."""
    u = []
    for name, (lo, hi) in KNOBS.items():
        v = min(max(float(_knob(config, name)), lo), hi)
        u.append(math.log(v / lo) / math.log(hi / lo) if lo > 0 else (v - lo) / (hi - lo))
    return np.array(u)


def _knob(config: TactileConfig, name: str) -> float:
    """The value of knob ``name`` in ``config``."""
    return float(getattr(config, name))


def _to_config(u: np.ndarray, base: TactileConfig, *, min_rise: float = 0.0) -> TactileConfig:
    values = _from_unit(u)
    # rest the electrodes where their whole range fits the ADC (TactileConfig checks it);
    # a range wider than the ADC, or narrower than a real electrode's largest rise, is
    # infeasible and raises ValueError
    top, bottom = film_response_range(values["film_counts"], values["divider_ratio"])
    if top < min_rise:
        raise ValueError(f"largest rise {top:.0f} < the real {min_rise:.0f} counts")
    hi = min(bottom + BASELINE_SPREAD, MAX_COUNT - top)
    values["baseline_counts"] = (bottom, max(bottom, hi))
    return dataclasses.replace(base, **values)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--out", type=Path, default=Path("runs/fit_tactile"),
                    help="output directory (default: runs/fit_tactile)")
    ap.add_argument("--demos", type=int, default=6,
                    help="corrected demos per setting in the recording (default: 6)")
    ap.add_argument("--unrolls", type=int, default=8,
                    help="nominal unrolls for S_expected (default: 8)")
    ap.add_argument("--iterations", type=int, default=200,
                    help="Nelder-Mead iterations (default: 200)")
    ap.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    ap.add_argument("--method", choices=("cma", "nelder-mead"), default="cma",
                    help="optimiser: CMA-ES (global, the cma package) or Nelder-Mead from the "
                         "current defaults (local); default: cma")
    ap.add_argument("--popsize", type=int, default=10, help="CMA-ES population (default: 10)")
    ap.add_argument("--objective", choices=("stats", "stats+pattern"), default="stats+pattern",
                    help="what the fit matches: issue 10's sign-blind statistics of the first "
                         "real trial only, or also issue 21's pattern targets on both real "
                         "trials (default: stats+pattern)")
    ap.add_argument("--pattern-weight", type=float, default=1.0,
                    help="weight of the pattern penalty against the statistics distance "
                         "(default: 1)")
    ap.add_argument("--start", type=Path, default=None, metavar="FIT_JSON",
                    help="start from the knobs of an earlier fit.json instead of the "
                         "TactileConfig defaults (a longer search in steps)")
    ap.add_argument("--sigma", type=float, default=0.2,
                    help="CMA-ES initial step in the unit box of the knobs (default: 0.2)")
    ap.add_argument("--geometry", choices=("robot", "v1"), default="robot",
                    help="the grasp of the recording: the paper robot's (default; "
                         "docs/robot_grasp.md) or the -v1 scene's")
    ap.add_argument("--blade", choices=("approach", "vertical"), default="approach",
                    help="with --geometry robot: the blade along the approach axis (default, "
                         "the stated assumption) or straight down (its ablation)")
    ap.add_argument("--tactile-average", action=argparse.BooleanOptionalAction, default=True,
                    help="record the contact loads averaged over each tactile period "
                         "(SimConfig.tactile_average, the default since -v2), or with "
                         "--no-tactile-average at the sample's instant (the -v1 sensor)")
    lever = DEMO_KNOB_RANGES["push_lever"]
    ap.add_argument("--push-lever", type=float, default=DemonstratorConfig().push_lever,
                    help="lever of the teacher's press on the hand [m] with --geometry "
                         f"robot: 0 for a pure torque (the default teacher, "
                         f"{DemonstratorConfig().push_lever:g}), else within "
                         f"{lever.low:g}-{lever.high:g} ({lever.source}; the candidate "
                         f"mechanism of the ablation, {ROBOT_PUSH_LEVER:g})")
    ap.add_argument("--set", action="append", default=[], metavar="scene.FIELD=VALUE",
                    help="override a numeric SceneConfig field for the recording, e.g. "
                         "scene.blade_offset=-0.005 (repeatable; not fitted)")
    args = ap.parse_args(argv)
    scene_overrides: dict[str, float] = {}
    for item in args.set:
        key, _, value = item.partition("=")
        group, _, field = key.partition(".")
        try:
            scene_overrides[field] = float(value)
        except ValueError:
            ap.error(f"--set {item!r}: VALUE must be a number")
        if group != "scene" or field not in {f.name for f in dataclasses.fields(SceneConfig)}:
            ap.error(f"--set {item!r}: allowed: scene.FIELD=NUMBER with FIELD a SceneConfig "
                     "field")
    if args.push_lever != 0.0 and not lever.contains(args.push_lever):
        ap.error(f"--push-lever={args.push_lever} is out of range; allowed: 0 or "
                 f"[{lever.low:g}, {lever.high:g}] m")
    if not args.pattern_weight >= 0.0 or not math.isfinite(args.pattern_weight):
        ap.error(f"--pattern-weight={args.pattern_weight} must be a finite number >= 0")
    if not 0.0 < args.sigma <= 1.0:
        ap.error(f"--sigma={args.sigma} must be in (0, 1]")
    for name in ("demos", "unrolls", "iterations", "popsize"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    args.out.mkdir(parents=True, exist_ok=True)
    real = real_statistics()
    patterns = real_patterns() if args.objective == "stats+pattern" else {}
    min_rise = max((v["largest_rise"] for v in patterns.values()), default=0.0)
    base_cfg = SimConfig(tactile_average=args.tactile_average)
    # the default scene is the robot's grasp (docs/robot_grasp.md)
    geometry = {"blade_direction": args.blade} if args.geometry == "robot" else dict(V1_GRASP)
    sim = ScrapingSim(dataclasses.replace(
        base_cfg, scene=dataclasses.replace(base_cfg.scene, **{**geometry, **scene_overrides})))
    teacher = DemonstratorConfig(push_lever=args.push_lever if args.geometry == "robot" else 0.0)
    settings = DATASET_SETTINGS + (PATTERN_SETTINGS if patterns else ())
    names = ("nominal", *settings)
    cache = args.out / "recording.npz"
    # the loads depend on the physics and the recording, not on the electrode model
    physics = hashlib.sha256(repr((sim.config.scene, sim.config.force, sim.config.roll,
                                   sim.config.control_hz, sim.config.tactile_average,
                                   settings, teacher)).encode()
                             ).hexdigest()
    key = np.array([args.demos, args.unrolls, args.seed, int(physics[:12], 16)])
    if cache.exists() and np.array_equal(np.load(cache)["key"], key.astype(np.int64)):
        # the physics does not depend on the electrode model: reuse its loads
        with np.load(cache) as z:
            rec = {"boundaries": tuple(int(b) for b in z["boundaries"])}
            for name in names:
                rec[name] = tuple(z[f"{name}_{i}"] for i in range(3))
    else:
        rec = record(sim, settings=settings, n_demos=args.demos,
                     n_unrolls=args.unrolls, seed=args.seed, teacher=teacher)
        np.savez(cache, key=key.astype(np.int64), boundaries=np.array(rec["boundaries"]),
                 **{f"{name}_{i}": rec[name][i] for name in names for i in range(3)})
    pad_pos, pad_nrm = sim.pad_positions, sim.pad_normals
    base = dataclasses.replace(TactileConfig(), **FIT_BASE)
    start_cfg = base
    if base.response_range[0] < min_rise:
        # start where the range is feasible: widen the film so its largest rise clears the
        # real one by 10 %, keeping the divider (and so the convexity)
        g = 1.1 * min_rise / (1.0 + base.divider_ratio)
        top, bottom = film_response_range(g, base.divider_ratio)
        start_cfg = dataclasses.replace(base, film_counts=g,
                                        baseline_counts=(bottom, min(bottom + BASELINE_SPREAD,
                                                                     MAX_COUNT - top)))
    if args.start is not None:
        try:
            earlier = json.loads(args.start.read_text())["fitted"]
            values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in earlier.items()
                      if k in {f.name for f in dataclasses.fields(TactileConfig)}}
            start_cfg = dataclasses.replace(base, **values)
        except (OSError, KeyError, TypeError, ValueError) as exc:
            ap.error(f"--start {args.start}: not a readable fit.json with valid knobs ({exc})")
    x0 = _to_unit(start_cfg)
    bar = tqdm(total=args.iterations, desc=f"fit ({args.method})", unit="it")
    best = {"d": math.inf, "x": x0}

    def objective(x: np.ndarray) -> float:
        try:
            cfg = _to_config(x, base, min_rise=min_rise)
        except ValueError:  # the electrode's range does not fit the 12-bit ADC
            return INFEASIBLE
        counts = simulate_recording(cfg, rec, pad_pos, pad_nrm)
        # The real electrodes are not pinned at rest in the grasp: a model whose grip alone
        # drives an electrode to its rail is outside the sensor's measured range. Scored
        # above every feasible candidate, but graded, so the search finds its way back.
        at_rest = pinned_fractions(list(counts["nominal"][:, :5] - counts["baseline"]),
                                   cfg.response_range)
        if at_rest.max() > 0.0:
            return INFEASIBLE / 2.0 + 100.0 * float(np.sum(at_rest))
        d = distance(simulated_statistics(cfg, rec, pad_pos, pad_nrm, counts=counts), real)
        if patterns:
            d += args.pattern_weight * pattern_penalty(
                simulated_patterns(cfg, rec, pad_pos, pad_nrm, patterns, counts=counts),
                patterns)
        if d < best["d"]:
            best.update(d=d, x=np.array(x, dtype=float))
            bar.set_postfix(distance=f"{d:.3f}")
        return d

    start = objective(x0)
    if args.method == "cma":
        import cma

        # tolflatfitness: infeasible candidates (a range outside the ADC) all score INFEASIBLE,
        # which must not end the search while the population finds the feasible region
        es = cma.CMAEvolutionStrategy(x0, args.sigma, {
            "bounds": [0.0, 1.0], "popsize": args.popsize, "seed": args.seed + 1,
            "verbose": -9, "maxiter": args.iterations, "tolflatfitness": 100})
        while not es.stop():
            xs = es.ask()
            es.tell(xs, [objective(x) for x in xs])
            bar.update(1)
    else:
        minimize(objective, x0, method="Nelder-Mead", callback=lambda _x: bar.update(1),
                 options={"maxiter": args.iterations, "xatol": 1e-3, "fatol": 1e-4})
    bar.close()
    cfg = _to_config(best["x"], base, min_rise=min_rise)
    counts = simulate_recording(cfg, rec, pad_pos, pad_nrm)
    stats = simulated_statistics(cfg, rec, pad_pos, pad_nrm, counts=counts)
    fitted = {k: _knob(cfg, k) for k in KNOBS} | {"baseline_counts": cfg.baseline_counts,
                                                   "finger_sensitivity": cfg.finger_sensitivity}
    # a value at its range's bound is a finding, reported, never a reason to widen it
    bounds = {k: side for k in KNOBS
              if (side := at_bound(_knob(cfg, k), TACTILE_KNOB_RANGES[k])) is not None}
    pattern_doc = None
    if patterns:
        sp = simulated_patterns(cfg, rec, pad_pos, pad_nrm, patterns, counts=counts)
        pattern_doc = {"penalty": pattern_penalty(sp, patterns), "pinned": sp["pinned"],
                       "real_largest_rise": min_rise,
                       "tilts": {f"{t:g}": {str(p): {k: st["primitives"][p][k] for k in (
                           "cosine", "strongest", "electrode", "rms",
                           "fluctuation_share")} for p in (2, 3)}
                           for t, st in sp["tilts"].items()},
                       "rf6_at_negative_tilts": {f"{t:g}": {str(p): v for p, v in per.items()}
                                                 for t, per in sp["negative"].items()}}
    result = {"distance_start": start, "distance": best["d"], "fitted": fitted,
              "at_bound": bounds, "geometry": args.geometry, "blade": args.blade,
              "tactile_average": args.tactile_average,
              "push_lever": args.push_lever,
              "ranges": {k: dataclasses.asdict(r) for k, r in TACTILE_KNOB_RANGES.items()},
              "objective": args.objective, "scene_overrides": scene_overrides,
              "pattern": pattern_doc, "simulated": stats, "real": real,
              "recording": {"demos_per_setting": args.demos, "unrolls": args.unrolls,
                            "seed": args.seed}}
    atomic_write_json(args.out / "fit.json", result)
    print(json.dumps(fitted, indent=2))
    for prim in (2, 3):
        s, r = stats["primitives"][prim], real["primitives"][prim]
        print(f"prim {prim}: " + ", ".join(
            f"{k} {s[k]:.3g} (real {r[k]:.3g})" for k in
            ("rms", "top_share", "pc1_share", "white_noise", "dims_pooled")))
    print("loading:", stats["loading"], "real:", real["loading"])
    if pattern_doc is not None:
        for t, per in pattern_doc["tilts"].items():
            for p, v in per.items():
                print(f"pattern {t} deg prim {p}: cosine {v['cosine']:+.2f}, strongest "
                      f"{v['strongest']['name']} {v['strongest']['mean']:+.0f}, RF6 share "
                      f"{v['electrode']['power_share']:.2f}, RMS {v['rms']:.1f}, "
                      f"fluctuation {v['fluctuation_share']}")
        print("RF6 mean at negative tilts:", pattern_doc["rf6_at_negative_tilts"])
        print("largest pinned fraction per tilt:",
              {f"{k:g}": round(v, 3) for k, v in pattern_doc["pinned"].items()})
    for k, side in bounds.items():
        r = TACTILE_KNOB_RANGES[k]
        print(f"FINDING: {k} = {fitted[k]:.4g} sits at its {side} bound ({r.low:g} .. "
              f"{r.high:g} {r.unit}; {r.source})")
    print(f"distance {start:.3f} -> {best['d']:.3f}; wrote {args.out / 'fit.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
