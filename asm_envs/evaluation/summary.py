"""Aggregates of evaluated episodes over seeds (:func:`summarize`) and their table."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from asm_envs.evaluation.records import EpisodeRecord

__all__ = ["format_summary", "summarize"]

_MEAN_KEYS = ("misalignment_p3_mean_deg", "misalignment_p3_max_deg", "flat_contact",
              "paint_removed")
_SPREAD_KEYS = ("misalignment_p3_mean_deg", "flat_contact", "paint_removed")


def summarize(records: Sequence[EpisodeRecord]) -> dict[str, dict[str, dict[str, float]]]:
    """Aggregates over seeds, per policy and tilt.

    Parameters
    ----------
    records : sequence of EpisodeRecord

    Returns
    -------
    dict
        ``summary[policy][f"{tilt:g}"]`` (policies and tilts in first-seen order) with

        * ``misalignment_p3_mean_deg``, ``flat_contact``, ``paint_removed``: means over
          the episodes, each with ``*_std`` (population std) and ``*_median``;
        * ``misalignment_p3_max_deg``: the max over the episodes;
        * ``success_rate``; ``unstable``, ``tool_lost``: the numbers of unstable
          episodes and of episodes that lost the tool; ``episodes``;
        * ``return``, ``return_std``; ``steps``: mean steps;
        * ``wall_time_s``: mean per episode [s]; ``latency_median_us``: median of the
          episodes' median policy-call time [us].

        Means propagate NaN (e.g. an episode that never reached primitive 3).
    """
    groups: dict[str, dict[str, list[EpisodeRecord]]] = {}
    for r in records:
        groups.setdefault(r.policy, {}).setdefault(f"{r.tilt_deg:g}", []).append(r)
    summary: dict[str, dict[str, dict[str, float]]] = {}
    for policy, by_tilt in groups.items():
        summary[policy] = {}
        for tilt, rs in by_tilt.items():
            row: dict[str, float] = {k: float(np.mean([getattr(x, k) for x in rs]))
                                     for k in _MEAN_KEYS}
            row["misalignment_p3_max_deg"] = float(np.max([x.misalignment_p3_max_deg
                                                           for x in rs]))
            row["success_rate"] = float(np.mean([x.success for x in rs]))
            row["unstable"] = int(sum(x.unstable for x in rs))
            row["tool_lost"] = int(sum(x.tool_lost for x in rs))
            row["episodes"] = len(rs)
            for k in _SPREAD_KEYS:
                v = [getattr(x, k) for x in rs]
                row[f"{k}_std"] = float(np.std(v))
                row[f"{k}_median"] = float(np.median(v))
            ret = [x.episode_return for x in rs]
            row["return"] = float(np.mean(ret))
            row["return_std"] = float(np.std(ret))
            row["steps"] = float(np.mean([x.steps for x in rs]))
            row["wall_time_s"] = float(np.mean([x.wall_time_s for x in rs]))
            row["latency_median_us"] = float(np.median([x.latency_median_us for x in rs]))
            summary[policy][tilt] = row
    return summary


def format_summary(summary: Mapping[str, Mapping[str, Mapping[str, float]]], *,
                   extended: bool = False) -> str:
    """A :func:`summarize` result as a Markdown table (one row per policy and tilt).

    Parameters
    ----------
    summary : mapping
        As returned by :func:`summarize`.
    extended : bool
        Add the std of the mean misalignment, the return and the median policy latency.

    Returns
    -------
    str
    """
    head = ("| policy | tilt [deg] | mean mis. P3 [deg] | max mis. P3 [deg] | flat contact "
            "| paint removed | success |")
    rule = "|---|---|---|---|---|---|---|"
    if extended:
        head += " mis. P3 std [deg] | return | latency [us] |"
        rule += "---|---|---|"
    lines = [head, rule]
    for policy, by_tilt in summary.items():
        for tilt, r in sorted(by_tilt.items(), key=lambda kv: float(kv[0])):
            line = (f"| {policy} | {tilt} | {r['misalignment_p3_mean_deg']:.2f} "
                    f"| {r['misalignment_p3_max_deg']:.2f} | {r['flat_contact']:.2f} "
                    f"| {r['paint_removed']:.3f} | {r['success_rate']:.0%} |")
            if extended:
                line += (f" {r['misalignment_p3_mean_deg_std']:.2f} | {r['return']:.2f} "
                         f"| {r['latency_median_us']:.1f} |")
            lines.append(line)
    return "\n".join(lines)
