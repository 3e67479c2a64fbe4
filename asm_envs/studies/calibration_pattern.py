"""The calibration's pattern rows: each real trial against the simulated demos at its tilt.

For each real trial (:func:`asm_envs.studies.calibration_inputs.resolve_trials`) the
simulated demos at that trial's tilt, taken from the first source that holds the tilt
(nothing is interpolated), give the pattern rows of
:func:`asm_envs.calibration.pattern.pattern_rows`: the cosine of the per-electrode
mean-``dS`` pattern, the strongest electrode and its sign, RF6's share of the ``dS``
power, RF6 against LF16, the fluctuation share, the RMS of ``dS`` and the largest pinned
fraction. Then the pinned fraction at every setting of every source (the target holds at
any tilt) and RF6 at every negative setting (on the robot it rises at either sign, issue
30). :func:`pattern_section` prints the tables as it goes and returns them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from asm_envs.calibration import CHANNEL_NAMES
from asm_envs.calibration.dataset_stats import REAL_ROLL_DEG, SIM_CHANNEL_NAMES
from asm_envs.calibration.pattern import (
    PATTERN_TARGETS,
    align_channels,
    format_pattern_rows,
    pattern_rows,
    pattern_statistics,
    pinned_fractions,
)
from asm_envs.studies.calibration_inputs import PATTERN_PRIMITIVES, TILT_TOL_DEG

__all__ = ["negative_tilt_rows", "pattern_section", "pinned_by_setting", "trial_rows"]


def _at_tilt(d: Any, rs: list[Any], deg: float) -> list[Any]:
    """The recordings ``rs`` of dataset ``d``'s demos at board roll ``deg`` [deg]."""
    return [r for r, demo in zip(rs, d.demos, strict=True)
            if abs(float(demo.roll_deg) - deg) < TILT_TOL_DEG]


def trial_rows(inputs: Mapping[str, Any]
               ) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[bool]]:
    """The pattern rows of every real trial against the simulated demos at its tilt.

    Parameters
    ----------
    inputs : mapping
        :func:`asm_envs.studies.calibration_inputs.load_pattern_inputs`.

    Returns
    -------
    (list of dict, list of dict, list of bool)
        Per trial its record (the trial, ``sim_dataset``, ``real``, ``simulated``,
        ``rows``, ``all_inside``); per trial the figure's bar row (title, channel names,
        label, primitive -> (real, simulated) mean-``dS`` patterns [counts] in the real
        channel order); and the inside flags of every banded row (a trial without
        simulated demos at its tilt counts as one False: not measured is not met).
        The rows are printed.
    """
    prims = PATTERN_PRIMITIVES
    trials, reals = inputs["trials"], inputs["reals"]
    sources, limits = inputs["sources"], inputs["limits"]
    out_trials: list[dict[str, Any]] = []
    figure_rows: list[dict[str, Any]] = []
    inside_all: list[bool] = []
    for i, (t, real) in enumerate(zip(trials, reals, strict=True)):
        found = next(((path, d, rs) for path, d, rs in sources
                      if _at_tilt(d, rs, t["roll_deg"])), None)
        sim, n_sim = None, 0
        if found is not None:
            path, d, rs = found
            mine = _at_tilt(d, rs, t["roll_deg"])
            n_sim = len(mine)
            rest, sat, _ = limits[str(path)]
            sim = pattern_statistics({p: [r.dS[p] for r in mine] for p in prims},
                                     names=SIM_CHANNEL_NAMES, saturation=sat,
                                     counts_by_prim={p: [r.raw[p] - rest for r in mine]
                                                     for p in prims})
        j = next((k for k in range(len(trials)) if k != i), None)
        rows = pattern_rows(real, sim,
                            apply_rms_ratio=abs(t["roll_deg"] - REAL_ROLL_DEG) > TILT_TOL_DEG,
                            unsound=inputs.get("unsound", [[]] * len(trials))[i],
                            other_real=None if j is None else reals[j],
                            other_label=("" if j is None else
                                         f"{trials[j]['name']} ({trials[j]['roll_text']})"))
        banded = [r["inside"] for r in rows if r["inside"] is not None]
        # No simulated demos at the tilt: its targets are not met, they are not measured.
        inside_all += banded if found is not None else [False]
        if found is None:
            where = ", ".join(str(p) for p, _, _ in sources)
            head = (f"no simulated demos at {t['roll_deg']:g} deg (searched {where}; pass "
                    "--sim-dataset with a dataset at this tilt)")
        else:
            head = f"{n_sim} simulated demos at {t['roll_deg']:g} deg of {found[0]}"
        print(f"\npattern rows: real trial {t['name']} ({t['roll_text']}) vs {head}; "
              "targets apply to the simulated values\n")
        print(format_pattern_rows(rows))
        missed = [r for r in rows if r["inside"] is False]
        if found is None:
            print("\nno simulated demos at this tilt: its targets are not measured")
        else:
            print(f"\n{len(missed)} of {len(banded)} pattern targets missed"
                  + (": " + ", ".join(f"{r['statistic']} (prim {r['primitive']})"
                                      for r in missed) if missed else ""))
        out_trials.append({**t, "sim_dataset": None if found is None else str(found[0]),
                           "real": real, "simulated": sim, "rows": rows,
                           "all_inside": bool(banded) and all(banded)})
        figure_rows.append({
            "title": f"{t['name']}\nreal trial at {t['roll_text']}", "names": CHANNEL_NAMES,
            "sim_label": f"simulated, mean of {n_sim} demos",
            "primitives": {p: (np.asarray(real["primitives"][p]["pattern"]),
                               None if sim is None else align_channels(
                                   np.asarray(sim["primitives"][p]["pattern"]),
                                   SIM_CHANNEL_NAMES, CHANNEL_NAMES))
                           for p in prims}})
    return out_trials, figure_rows, inside_all


def pinned_by_setting(inputs: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The largest pinned fraction at every setting of every simulated source (printed).

    The no-pinning target holds at any tilt. A channel is pinned in a sample when it is
    within 2 % of the film law's saturation of the sensor the dataset was made with
    (:func:`asm_envs.calibration.pattern.pinned_fractions`, primitives 2-3).

    Parameters
    ----------
    inputs : mapping
        :func:`asm_envs.studies.calibration_inputs.load_pattern_inputs`.

    Returns
    -------
    list of dict
        Per (dataset, roll [deg]): ``n_demos``, ``max`` and ``max_name`` (the largest
        fraction and its channel), ``n_over_0.1``, ``n_over_0.9``, ``inside``, ``limits``
        [counts] and ``limits_from``.
    """
    prims = PATTERN_PRIMITIVES
    sources, limits = inputs["sources"], inputs["limits"]
    pinned = []
    for path, d, rs in sources:
        rest, sat, note = limits[str(path)]
        for deg in sorted({float(demo.roll_deg) for demo in d.demos}):
            mine = _at_tilt(d, rs, deg)
            frac = pinned_fractions([r.raw[p] - rest for r in mine for p in prims], sat)
            k = int(np.argmax(frac))
            pinned.append({"dataset": str(path), "roll_deg": deg, "n_demos": len(mine),
                           "max": float(frac[k]), "max_name": SIM_CHANNEL_NAMES[k],
                           "n_over_0.1": int(np.sum(frac > PATTERN_TARGETS["pinned_max"])),
                           "n_over_0.9": int(np.sum(frac > 0.9)),
                           "inside": bool(frac[k] <= PATTERN_TARGETS["pinned_max"]),
                           "limits": [float(sat[0]), float(sat[1])], "limits_from": note})
    print(f"\npinned electrodes (primitives 2-3 within 2 % of the film law's saturation; "
          f"target: no channel above {PATTERN_TARGETS['pinned_max']:g}) at every simulated "
          "setting\n")
    print("| dataset | roll [deg] | demos | largest fraction | channels > 0.1 | "
          "channels > 0.9 | inside |\n|---|---|---|---|---|---|---|")
    for r in pinned:
        print(f"| {r['dataset']} | {r['roll_deg']:g} | {r['n_demos']} | {r['max']:.3f} "
              f"({r['max_name']}) | {r['n_over_0.1']} | {r['n_over_0.9']} | "
              f"{'yes' if r['inside'] else '**no**'} |")
    return pinned


def negative_tilt_rows(inputs: Mapping[str, Any]
                       ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """RF6's mean ``dS`` at every negative setting of every simulated source (printed).

    On the robot RF6 rises at negative tilts too (issue 30, item 5); the target is RF6
    rising in every primitive.

    Parameters
    ----------
    inputs : mapping
        :func:`asm_envs.studies.calibration_inputs.load_pattern_inputs`.

    Returns
    -------
    (list of dict, list of dict)
        Per (dataset, roll [deg]): ``n_demos``, ``rf6_mean`` (primitive -> mean ``dS``
        [counts]) and ``inside``; and the figure's bar rows of the simulated pattern at
        ``-t`` beside the real trial at ``+t``, where a real trial is at ``+t``.
    """
    prims = PATTERN_PRIMITIVES
    trials, reals, sources = inputs["trials"], inputs["reals"], inputs["sources"]
    i6 = SIM_CHANNEL_NAMES.index(PATTERN_TARGETS["strongest"])
    negative: list[dict[str, Any]] = []
    figure_rows: list[dict[str, Any]] = []
    for path, d, rs in sources:
        for deg in sorted({float(demo.roll_deg) for demo in d.demos if demo.roll_deg < 0}):
            mine = _at_tilt(d, rs, deg)
            pats = {p: np.concatenate([r.dS[p] for r in mine]).mean(axis=0) for p in prims}
            means = {p: float(pats[p][i6]) for p in prims}
            negative.append({"dataset": str(path), "roll_deg": deg, "n_demos": len(mine),
                             "rf6_mean": {str(p): v for p, v in means.items()},
                             "inside": all(v > 0.0 for v in means.values())})
            # The figure at the other sign too: the simulated pattern at -t beside the real
            # trial at +t, where one exists (on the robot RF6 rises at both signs).
            k = next((j for j, t in enumerate(trials)
                      if abs(t["roll_deg"] + deg) < TILT_TOL_DEG), None)
            if k is not None:
                figure_rows.append({
                    "title": f"simulated at {deg:g} deg\nbeside the real trial at "
                             f"{trials[k]['roll_text']}",
                    "names": CHANNEL_NAMES,
                    "sim_label": f"simulated at {deg:g} deg, mean of {len(mine)} demos",
                    "primitives": {p: (np.asarray(reals[k]["primitives"][p]["pattern"]),
                                       align_channels(pats[p], SIM_CHANNEL_NAMES,
                                                      CHANNEL_NAMES))
                                   for p in prims}})
    if negative:
        print(f"\n{PATTERN_TARGETS['strongest']} at negative tilts (simulation; target: "
              "rising in every primitive, as on the robot)\n")
        print("| dataset | roll [deg] | demos | " + " | ".join(f"mean dS, P{p}" for p in prims)
              + " | inside |\n|---|---|---|" + "---|" * len(prims) + "---|")
        for r in negative:
            print(f"| {r['dataset']} | {r['roll_deg']:g} | {r['n_demos']} | "
                  + " | ".join(f"{r['rf6_mean'][str(p)]:+.1f}" for p in prims)
                  + f" | {'yes' if r['inside'] else '**no**'} |")
    return negative, figure_rows


def pattern_section(inputs: Mapping[str, Any]) -> dict[str, Any]:
    """The pattern rows of every real trial, the pinned fractions per setting and RF6 at
    the negative tilts, printed in that order.

    Parameters
    ----------
    inputs : mapping
        :func:`asm_envs.studies.calibration_inputs.load_pattern_inputs`.

    Returns
    -------
    dict
        ``targets`` (:data:`~asm_envs.calibration.pattern.PATTERN_TARGETS`, JSON-ready),
        ``trials`` (:func:`trial_rows`), ``pinned_by_setting``, ``rf6_at_negative_tilts``,
        ``all_inside`` (every target met, and at least one measured) and ``figure_rows``
        (the figure's bar rows, for :func:`asm_envs.studies.calibration_figure.
        plot_calibration`; the caller pops them before writing the JSON).
    """
    out_trials, figure_rows, inside_all = trial_rows(inputs)
    pinned = pinned_by_setting(inputs)
    inside_all += [r["inside"] for r in pinned]
    negative, negative_figures = negative_tilt_rows(inputs)
    figure_rows += negative_figures
    inside_all += [r["inside"] for r in negative]
    return {"targets": {k: list(v) if isinstance(v, tuple) else v
                        for k, v in PATTERN_TARGETS.items()},
            "trials": out_trials, "pinned_by_setting": pinned,
            "rf6_at_negative_tilts": negative,
            "all_inside": bool(inside_all) and all(inside_all), "figure_rows": figure_rows}
