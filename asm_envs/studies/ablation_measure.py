"""The tactile pattern one ablation row produces, against the real trials.

:func:`measure` runs a row (:func:`asm_envs.studies.ablation_variant.variant`): a small
skill under the row gives ``S_expected``, corrected demos at each tilt give ``dS``, and
the pattern statistics (:mod:`asm_envs.calibration.pattern`) are taken per tilt and
primitive, with the cosine against the real trial at that tilt or, at a negative tilt,
at the same magnitude (:func:`real_at`; over the trial's sound channels only).
:func:`sign_carriers` finds the channels that carry the tilt's sign. The tilt reaches the
sensor only through contact physics: nothing here reads it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from asm_envs.calibration import SIM_CHANNEL_NAMES
from asm_envs.calibration.dataset_stats import shipped_trials_in_sim_order
from asm_envs.calibration.pattern import (
    mean_ds_pattern,
    pattern_cosine,
    pattern_statistics,
    pinned_fractions,
)
from asm_envs.datasets.pairs import extract_pairs
from asm_envs.demos import build_skill
from asm_envs.demos.collect import collect_demo
from asm_envs.sim.simulator import ScrapingSim
from asm_envs.studies.ablation_variant import AblationOptions, variant

__all__ = ["measure", "real_at", "real_patterns", "sign_carriers"]


def real_patterns() -> dict[float, dict[str, Any]]:
    """The shipped real trials, by tilt [deg].

    Returns
    -------
    dict
        Tilt -> ``dS`` (primitive -> (T, 38) [counts], in the simulator's channel order)
        and ``sound`` (38,) bool: the simulator's channels that are sound on that trial.
    """
    return {tilt: {"dS": v["dS"], "sound": v["sound"]}
            for tilt, v in shipped_trials_in_sim_order().items()}


def real_at(real: dict[float, dict[str, Any]], tilt: float) -> tuple[float | None, str]:
    """The real trial to compare a tilt with: the same tilt, else the same magnitude.

    Returns
    -------
    (float or None, str)
        The real trial's tilt [deg] (None if none matches) and how it matches.
    """
    for t in real:
        if abs(t - tilt) < 1e-9:
            return t, "same tilt"
    for t in real:
        if abs(t + tilt) < 1e-9:
            return t, "the real trial at the opposite tilt"
    return None, "no real trial at this tilt's magnitude"


def measure(row: str, opts: AblationOptions, real: dict[float, dict[str, Any]]
            ) -> dict[str, Any]:
    """The pattern statistics of one row at every tilt of ``opts.tilts``.

    Parameters
    ----------
    row : str
        The row id.
    opts : AblationOptions
        The run's settings (demos, trials, tilts, seed and the knobs of every row).
    real : dict
        :func:`real_patterns`.

    Returns
    -------
    dict
        Per tilt (``f"{tilt:g}"``): per primitive (``"2"``, ``"3"``) the cosine with the
        real pattern (and against which trial), the strongest electrode and its mean, RF6's
        share, mean and whether it rises, the RMS of ``dS`` and the mean-``dS`` pattern
        (38,) [counts]; and ``pinned`` (largest fraction, channels above 0.1 and 0.9).
        ``sign_carriers``: :func:`sign_carriers`.
    """
    cfg, teacher, proto = variant(row, opts)
    skill = build_skill(seed=opts.seed, n_demos=opts.demos, progress=False, sim=ScrapingSim(cfg),
                        unroll_roll_compliance=proto)
    res: dict[str, Any] = {}
    for tilt in opts.tilts:
        ds: dict[int, list[np.ndarray]] = {2: [], 3: []}
        above_rest: list[np.ndarray] = []  # primitives 2-3, counts above each resting value
        for k in range(opts.trials):
            sim = ScrapingSim(cfg)
            demo = collect_demo(tilt, k, seed=opts.seed, mode="corrected", plan=skill.plan(),
                                sim=sim, config=teacher)
            pairs = extract_pairs(demo, skill)
            for p in ds:
                ds[p].append(pairs[p].dS)
            b1 = int(demo.segments[1]) // sim.tactile_every
            rest = sim.tactile_model.baseline  # type: ignore[attr-defined]  # BioTac's
            above_rest.append(demo.tactile[b1:].astype(np.float64) - rest.reshape(-1))
        st = pattern_statistics(ds, names=SIM_CHANNEL_NAMES)
        pinned = pinned_fractions(above_rest, cfg.tactile.response_range)
        ref, how = real_at(real, tilt)
        per: dict[str, Any] = {}
        for p in (2, 3):
            s = st["primitives"][p]
            cos = None
            if ref is not None:
                mask = real[ref]["sound"]
                cos = pattern_cosine(np.asarray(s["pattern"])[mask],
                                     mean_ds_pattern(real[ref]["dS"][p])[mask])
            per[str(p)] = {
                "cosine": cos, "cosine_against": how if ref is not None else None,
                "strongest": s["strongest"]["name"], "strongest_mean": s["strongest"]["mean"],
                "rf6_share": s["electrode"]["power_share"], "rf6": s["electrode"]["mean"],
                "rf6_rises": bool(s["electrode"]["mean"] > 0.0), "rms": s["rms"],
                "pattern": s["pattern"]}
        per["pinned"] = {"max": float(pinned.max()),
                         "n_over_0.1": int(np.sum(pinned > 0.1)),
                         "n_over_0.9": int(np.sum(pinned > 0.9))}
        res[f"{tilt:g}"] = per
    res["sign_carriers"] = sign_carriers(res, opts.tilts)
    return res


def sign_carriers(res: dict[str, Any], tilts: Sequence[float], n: int = 4
                  ) -> dict[str, dict[str, list[Any]]]:
    """Per pair (tilt, -tilt) and primitive: the channels of the largest odd part.

    The odd part of a channel's mean ``dS`` is ``(m(+t) - m(-t)) / 2``: what flips with the
    tilt's sign. Its even part ``(m(+t) + m(-t)) / 2`` is what both signs share.

    Parameters
    ----------
    res : dict
        :func:`measure`'s per-tilt results (``f"{tilt:g}"`` -> primitive -> ``pattern``).
    tilts : sequence of float
        The tilts measured [deg]; each positive one whose negative was measured too makes
        a pair.
    n : int
        Channels per pair and primitive.

    Returns
    -------
    dict
        ``f"{t:g}"`` -> primitive -> ``[[name, odd, even], ...]`` [counts], largest
        ``|odd|`` first.
    """
    out: dict[str, dict[str, list[Any]]] = {}
    for t in tilts:
        if t <= 0 or f"{-t:g}" not in res:
            continue
        for p in ("2", "3"):
            a = np.asarray(res[f"{t:g}"][p]["pattern"])
            b = np.asarray(res[f"{-t:g}"][p]["pattern"])
            odd, even = 0.5 * (a - b), 0.5 * (a + b)
            top = np.argsort(-np.abs(odd))[:n]
            out.setdefault(f"{t:g}", {})[p] = [
                [SIM_CHANNEL_NAMES[i], float(odd[i]), float(even[i])] for i in top]
    return out
