"""The Markdown tables of the sim-to-real results (``table.md``).

:func:`format_tables` renders a ``results.json`` document: per training dataset the
goals, the pooled scores, the primary target's scores per finger map, the other
extractions, the real coupling term against the teacher's and the open-loop replay.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from .protocol import MAP_ROLES, PRIMS, REPLAY_FAMILY, TARGETS

__all__ = ["format_goals", "format_tables"]


def _f(v: Any, digits: int = 2) -> str:
    """A table cell: ``yes``/``**no**`` for a bool, ``-`` for None or a non-finite float."""
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}f}"


def _verdict(passed: bool | None, *, bold: bool = True) -> str:
    """``pass``, ``FAIL`` (bold unless ``bold`` is False) or ``not evaluated``."""
    fail = "**FAIL**" if bold else "FAIL"
    return {True: "pass", False: fail, None: "not evaluated"}[passed]


def format_goals(goals: Mapping[str, Any], label: str) -> list[str]:
    """Markdown lines of one goals result, headed by ``label``.

    Parameters
    ----------
    goals : mapping
        One :func:`~.metrics.goal_checks` result.
    label : str
        What the goals are of (family, dataset, finger map).

    Returns
    -------
    list of str
        The heading with the verdict, then one table row per check, then a blank line.
    """
    lines = [f"**Goals, {label}: {_verdict(goals['passed'], bold=False)}** "
             f"({goals['n_failed']} of {goals['n_checks']} checks failed, "
             f"{goals['n_not_evaluated']} not evaluated)",
             "", "| goal | trial | prim | measured | bound | result |", "|---|---|---|---|---|---|"]
    for c in goals["checks"]:
        if c["goal"] == "mean_pred_rises_with_tilt":
            trials = " < ".join(c["trials"])
            if c["passed"] is None:
                lines.append(f"| mean pred rises with tilt | {trials} | {c['prim']} | - | - | "
                             f"not evaluated ({c['note']}) |")
                continue
            lo, hi = c["values"]
            t_lo, t_hi = c["tilts_deg"]
            lines.append(f"| mean pred rises with tilt | {c['trials'][0]} ({t_lo:+g} deg) < "
                         f"{c['trials'][1]} ({t_hi:+g} deg) | {c['prim']} | {_f(hi)} "
                         f"(high tilt) | > {_f(lo)} (low tilt) | {_verdict(c['passed'])} |")
        else:
            name = {"nmse_below": "NMSE", "mse_below_zero_predictor": "MSE vs zero predictor",
                    "sign_right": "sign of the mean correction (pred vs real)",
                    "pooled_below_zero_predictor": "pooled NMSE vs zero predictor's",
                    "pooled_below_one": "pooled NMSE"}[c["goal"]]
            lines.append(f"| {name} | {c['trial']} | {c['prim']} | {_f(c['value'], 3)} | "
                         f"< {_f(c['bound'], 3)} | {_verdict(c['passed'])} |")
    return lines + [""]


def format_tables(doc: dict[str, Any]) -> str:
    """The Markdown tables of ``results.json`` (what ``table.md`` holds).

    Parameters
    ----------
    doc : dict
        The results document of :func:`~.run.run_sim_to_real` (``datasets``, ``trials``,
        ``families``, ``family_labels``, ``finger_maps``, ``runs``, ``real``,
        ``pooled``, ``goals``, ``goal_family``).

    Returns
    -------
    str
        Per training dataset: the goals, the pooled scores, the primary target's scores
        per finger map (MSE in rad^2), the other extractions, the real coupling term
        against the teacher's (rad) and the open-loop replay (deg).
    """
    fams = doc["families"]
    labels = doc["family_labels"]
    trials = doc["trials"]
    lines: list[str] = []
    for ds, ds_info in doc["datasets"].items():
        runs = doc["runs"][ds]
        lines += [f"## Trained on the `{ds}` dataset ({ds_info['flag']} {ds_info['path']}, "
                  f"{ds_info['n_demos']} demos)", ""]
        goals = doc["goals"].get(ds) or {}
        if not goals:
            lines += [f"Goals not evaluated: {doc['goal_family']} is not among --families.", ""]
        for fmap, g in goals.items():
            lines += format_goals(g, f"{labels.get(doc['goal_family'], doc['goal_family'])}, "
                                     f"dataset `{ds}`, finger map `{fmap}`")
        if doc.get("pooled"):
            lines += [f"**Pooled over the {len(trials)} trials, dataset `{ds}`** (primary "
                      "target; each trial weighted equally: the mean MSE over the mean "
                      "within-trial variance plus the variance of the trial means)", "",
                      "| family | finger map | prim | pooled NMSE | pooled NMSE of zero | "
                      "below zero's | below 1 |", "|---|---|---|---|---|---|---|"]
            for fmap in doc["finger_maps"]:
                for fam in fams:
                    for prim in PRIMS:
                        s = doc["pooled"][ds][fmap][fam][str(prim)]
                        lines.append(f"| {labels[fam]} | {fmap} | {prim} | {_f(s['nmse'])} | "
                                     f"{_f(s['nmse_zero'])} | {_verdict(s['below_zero'])} | "
                                     f"{_verdict(s['below_one'])} |")
            lines.append("")
        for fmap in doc["finger_maps"]:
            lines += [f"**Primary target, dataset `{ds}`, finger map `{fmap}` "
                      f"({MAP_ROLES.get(fmap, fmap)})** (real "
                      "C_target: our convention, the authors' 1.5 Hz smoothing; MSE in rad^2)",
                      "", "| trial | tilt [deg] | family | prim | NMSE | NMSE of zero | MSE | "
                      "MSE of zero | mean pred | mean real | corr | sign | ratio |",
                      "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
            for tr, run in runs.items():
                for fam in fams:
                    for prim in PRIMS:
                        s = run["scores"]["primary"][fmap][fam][str(prim)]
                        lines.append(
                            f"| {tr} | {trials[tr]['tilt_deg']:+g} | {labels[fam]} | {prim} | "
                            f"{_f(s['nmse'])} | {_f(s['nmse_zero'])} | {_f(s['mse'])} | "
                            f"{_f(s['mse_zero'])} | {_f(s['mean_pred'])} | "
                            f"{_f(s['mean_real'])} | {_f(s['corr'])} | "
                            f"{_f(s['sign_agrees'])} | {_f(s['ratio'])} |")
            lines.append("")
        lines += [f"**Other extractions of the real C_target, dataset `{ds}`** (NMSE / NMSE "
                  "of zero / corr / ratio)", "",
                  "| trial | family | finger map | target | prim 2 | prim 3 |",
                  "|---|---|---|---|---|---|"]
        for tr, run in runs.items():
            for fam in fams:
                for fmap in doc["finger_maps"]:
                    for tid in TARGETS:
                        if tid == "primary":
                            continue
                        cells = []
                        for prim in PRIMS:
                            s = run["scores"][tid][fmap][fam][str(prim)]
                            cells.append(f"{_f(s['nmse'])} / {_f(s['nmse_zero'])} / "
                                         f"{_f(s['corr'])} / {_f(s['ratio'])}")
                        lines.append(f"| {tr} | {labels[fam]} | {fmap} | {tid} | {cells[0]} | "
                                     f"{cells[1]} |")
        lines += ["", f"**Real C_target against the teacher's, dataset `{ds}`** (rad; phase "
                  "= t / duration; the teacher at the trial's tilt or the settings around it)",
                  "", "| trial | prim | statistic | real (primary) | real (authors) | "
                  "real (ours, 10 Hz) | teacher, mean +- std over demos |",
                  "|---|---|---|---|---|---|---|"]
        for tr, run in runs.items():
            for prim in PRIMS:
                for k in ("mean", "peak", "peak_phase"):
                    r = [doc["real"][tr][tid][str(prim)][k] for tid in TARGETS]
                    t = "; ".join(f"{s} deg: {_f(per[str(prim)][k]['mean'])} +- "
                                  f"{_f(per[str(prim)][k]['std'])}"
                                  for s, per in run["teacher"].items())
                    lines.append(f"| {tr} | {prim} | {k} | {_f(r[0])} | {_f(r[1])} | "
                                 f"{_f(r[2])} | {t} |")
        if any(run.get("replay") for run in runs.values()):
            lines += ["", f"**Open-loop replay, dataset `{ds}` "
                      f"({labels.get(REPLAY_FAMILY, REPLAY_FAMILY)} drives our DMP; roll "
                      "relative to the nominal unroll, deg)**", "",
                      "| trial | finger map | prim | final, replay | final, human | "
                      "mean, replay | mean, human | RMS difference |",
                      "|---|---|---|---|---|---|---|---|"]
            for tr, run in runs.items():
                for fmap, per in run["replay"].items():
                    for prim in PRIMS:
                        r = per[str(prim)]
                        lines.append(f"| {tr} | {fmap} | {prim} | {_f(r['final_replay_deg'])} "
                                     f"| {_f(r['final_human_deg'])} | "
                                     f"{_f(r['mean_replay_deg'])} | {_f(r['mean_human_deg'])} "
                                     f"| {_f(r['rms_diff_deg'])} |")
        lines.append("")
    return "\n".join(lines).rstrip("\n")
