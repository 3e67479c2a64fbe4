#!/usr/bin/env python
"""Fit the electrode model's knobs to the real robot trial's tactile statistics.

This is calibration against a measurement: the distance is between the statistics table of
the authors' real corrected demonstration (+2.5 deg) and that of simulated corrected demos
at 2.5 deg (pooled PCA over every setting). No result of any learner enters it.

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
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from tqdm.auto import tqdm

from asm_envs.atomic import atomic_write_json
from asm_envs.calibration.dataset_stats import SIM_CHANNEL_NAMES, real_statistics
from asm_envs.calibration.tactile_stats import (
    BANDS,
    TactileRecording,
    band_report,
    tactile_statistics,
)
from asm_envs.demos import build_skill, collect_demos, unroll_plan
from asm_envs.sim import ScrapingSim
from asm_envs.sim.tactile import MAX_COUNT, BioTacArray, TactileConfig, film_response_range

#: Knobs of TactileConfig that the fit moves, with their search bounds (physical ranges).
KNOBS: dict[str, tuple[float, float]] = {
    "normal_gain": (10.0, 1000.0),
    "shear_gain": (-1000.0, 1000.0),  # signed: which way a drag moves the film is fitted
    "torsion_gain": (1e3, 3e5),
    "film_counts": (100.0, 1500.0),
    "divider_ratio": (0.3, 10.0),
    "kernel_sigma_m": (0.0015, 0.008),
    "lowpass_hz": (2.0, 50.0),
    "noise_std_counts": (0.05, 2.0),
    "drift_std_counts": (0.0, 2.0),
}
#: Spread of the resting counts over the electrodes of a sensor, at most [counts].
BASELINE_SPREAD = 200.0


def record(sim: ScrapingSim, *, settings: tuple[float, ...], n_demos: int, n_unrolls: int,
           seed: int) -> dict:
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
                              plan=plan, progress=False, sim=sim)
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


def simulated_statistics(config: TactileConfig, rec: dict, pad_pos: np.ndarray,
                         pad_nrm: np.ndarray, *, roll: float = 2.5) -> dict:
    """The calibration statistics of ``config`` on the recorded loads."""
    arr = BioTacArray(pad_pos, pad_nrm, config, n_fingers=2)
    unrolls = simulate_counts(arr, rec["nominal"], 7)
    expected = unrolls.mean(axis=0)
    clipped = [np.mean((unrolls <= 0) | (unrolls >= MAX_COUNT))]
    b1, b2 = rec["boundaries"]
    cuts = {1: slice(0, b1), 2: slice(b1, b2), 3: slice(b2, None)}
    by_roll = {}
    for key, loads in rec.items():
        if not isinstance(key, float):
            continue
        c = simulate_counts(arr, loads, 11)
        clipped.append(np.mean((c <= 0) | (c >= MAX_COUNT)))
        by_roll[key] = [TactileRecording(dS={p: (x - expected)[s] for p, s in cuts.items()},
                                         raw={p: x[s] for p, s in cuts.items()}) for x in c]
    pooled = [r for rs in by_roll.values() for r in rs]
    stats = tactile_statistics(by_roll[roll], pooled=pooled, channel_names=SIM_CHANNEL_NAMES)
    # an electrode at the ADC's limit carries no signal and no noise: the real trial has none
    stats["clipped_fraction"] = float(max(clipped))
    return stats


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
    values = {}
    for v, (name, (lo, hi)) in zip(np.clip(u, 0.0, 1.0), KNOBS.items(), strict=True):
        values[name] = float(lo * (hi / lo) ** v) if lo > 0 else float(lo + v * (hi - lo))
    return values


def _to_unit(config: TactileConfig) -> np.ndarray:
    """Coordinates in [0, 1] of ``config``'s knobs, clipped into the search box."""
    u = []
    for name, (lo, hi) in KNOBS.items():
        v = min(max(float(getattr(config, name)), lo), hi)
        u.append(math.log(v / lo) / math.log(hi / lo) if lo > 0 else (v - lo) / (hi - lo))
    return np.array(u)


def _to_config(u: np.ndarray, base: TactileConfig) -> TactileConfig:
    values = _from_unit(u)
    # rest the electrodes where their whole range fits the ADC (TactileConfig checks it);
    # a range wider than the ADC is infeasible and raises ValueError
    top, bottom = film_response_range(values["film_counts"], values["divider_ratio"])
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
    args = ap.parse_args(argv)
    for name in ("demos", "unrolls", "iterations", "popsize"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    args.out.mkdir(parents=True, exist_ok=True)
    real = real_statistics()
    sim = ScrapingSim()
    cache = args.out / "recording.npz"
    # the loads depend on the physics and the recording, not on the electrode model
    physics = hashlib.sha256(repr((sim.config.scene, sim.config.force, sim.config.roll,
                                   sim.config.control_hz)).encode()).hexdigest()
    key = np.array([args.demos, args.unrolls, args.seed, int(physics[:12], 16)])
    if cache.exists() and np.array_equal(np.load(cache)["key"], key.astype(np.int64)):
        # the physics does not depend on the electrode model: reuse its loads
        with np.load(cache) as z:
            rec = {"boundaries": tuple(int(b) for b in z["boundaries"])}
            for name in ("nominal", 2.5, 5.0, 7.5, 10.0):
                rec[name] = tuple(z[f"{name}_{i}"] for i in range(3))
    else:
        rec = record(sim, settings=(2.5, 5.0, 7.5, 10.0), n_demos=args.demos,
                     n_unrolls=args.unrolls, seed=args.seed)
        np.savez(cache, key=key.astype(np.int64), boundaries=np.array(rec["boundaries"]),
                 **{f"{name}_{i}": rec[name][i] for name in ("nominal", 2.5, 5.0, 7.5, 10.0)
                    for i in range(3)})
    pad_pos, pad_nrm = sim.pad_positions, sim.pad_normals
    base = TactileConfig()
    x0 = _to_unit(base)
    bar = tqdm(total=args.iterations, desc=f"fit ({args.method})", unit="it")
    best = {"d": math.inf, "x": x0}

    def objective(x: np.ndarray) -> float:
        try:
            cfg = _to_config(x, base)
        except ValueError:  # the electrode's range does not fit the 12-bit ADC
            return 100.0
        d = distance(simulated_statistics(cfg, rec, pad_pos, pad_nrm), real)
        if d < best["d"]:
            best.update(d=d, x=np.array(x, dtype=float))
            bar.set_postfix(distance=f"{d:.3f}")
        return d

    start = objective(x0)
    if args.method == "cma":
        import cma

        es = cma.CMAEvolutionStrategy(x0, 0.2, {"bounds": [0.0, 1.0], "popsize": args.popsize,
                                               "seed": args.seed + 1, "verbose": -9,
                                               "maxiter": args.iterations})
        while not es.stop():
            xs = es.ask()
            es.tell(xs, [objective(x) for x in xs])
            bar.update(1)
    else:
        minimize(objective, x0, method="Nelder-Mead", callback=lambda _x: bar.update(1),
                 options={"maxiter": args.iterations, "xatol": 1e-3, "fatol": 1e-4})
    bar.close()
    cfg = _to_config(best["x"], base)
    stats = simulated_statistics(cfg, rec, pad_pos, pad_nrm)
    fitted = {k: getattr(cfg, k) for k in KNOBS} | {"baseline_counts": cfg.baseline_counts}
    result = {"distance_start": start, "distance": best["d"], "fitted": fitted,
              "simulated": stats, "real": real,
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
    print(f"distance {start:.3f} -> {best['d']:.3f}; wrote {args.out / 'fit.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
