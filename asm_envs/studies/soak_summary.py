"""The soak's counts: per policy and in total, the memory growth, the warnings, the table."""

from __future__ import annotations

import math
from typing import Any

from asm_envs.studies.soak_plan import POLICIES

__all__ = ["MAX_WARNING_KINDS", "format_table", "jsonable", "memory_summary", "summarize",
           "warning_kinds"]

#: How many distinct warning messages results.json keeps (each with its count).
MAX_WARNING_KINDS = 20


def summarize(records: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per policy and ``"total"``: episodes, the counts, steps, episode time, steps/s.

    Parameters
    ----------
    records : list of dict
        :func:`~asm_envs.studies.soak_episode.run_episode`'s records.

    Returns
    -------
    dict
        For each of ``POLICIES`` and ``"total"``: ``episodes``, ``exceptions``,
        ``nonfinite``, ``sim_unstable``, ``tool_lost``, ``warnings`` (every occurrence),
        ``success``, ``steps``, ``episode_time_s`` [s] (episodes only, env construction
        excluded), ``steps_per_s`` and ``max_tool_slip_mm`` [mm].
    """
    out: dict[str, dict[str, Any]] = {}
    for name in (*POLICIES, "total"):
        rs = [r for r in records if name == "total" or r["policy"] == name]
        steps = sum(r["steps"] for r in rs)
        wall = sum(r["wall_s"] for r in rs)
        out[name] = {
            "episodes": len(rs),
            "exceptions": sum(r["exception"] is not None for r in rs),
            "nonfinite": sum(bool(r["nonfinite"]) for r in rs),
            "sim_unstable": sum(bool(r["sim_unstable"]) for r in rs),
            "tool_lost": sum(bool(r["tool_lost"]) for r in rs),
            "warnings": sum(len(r["warnings"]) for r in rs),
            "success": sum(bool(r["success"]) for r in rs),
            "steps": steps,
            "episode_time_s": wall,
            "steps_per_s": steps / wall if wall > 0 else 0.0,
            "max_tool_slip_mm": max((r["tool_slip_mm"] for r in rs), default=0.0),
        }
    return out


def memory_summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """RSS of every process that ran episodes [MiB], and the largest growths.

    Returns
    -------
    dict
        ``processes`` (per pid: its ``memory`` record plus ``growth_mb`` and
        ``growth_after_first_mb``), ``max_growth_mb`` and ``max_growth_after_first_mb``.
    """
    last: dict[int, dict[str, float]] = {}
    for r in records:  # records of one process arrive in the order it ran them
        last[r["pid"]] = r["memory"]
    procs = []
    for pid, m in sorted(last.items()):
        procs.append({"pid": pid, **m,
                      "growth_mb": m["rss_end_mb"] - m["rss_start_mb"],
                      "growth_after_first_mb": m["rss_end_mb"] - m["rss_after_first_mb"]})
    return {
        "processes": procs,
        "max_growth_mb": max((p["growth_mb"] for p in procs), default=0.0),
        "max_growth_after_first_mb": max((p["growth_after_first_mb"] for p in procs),
                                         default=0.0),
    }


def warning_kinds(records: list[dict[str, Any]]) -> dict[str, int]:
    """Distinct warning messages and their counts (the most frequent first, at most
    :data:`MAX_WARNING_KINDS`)."""
    counts: dict[str, int] = {}
    for r in records:
        for w in r["warnings"]:
            counts[w] = counts.get(w, 0) + 1
    top = sorted(counts.items(), key=lambda kv: -kv[1])[:MAX_WARNING_KINDS]
    return dict(top)


def format_table(summary: dict[str, dict[str, Any]], memory: dict[str, Any]) -> str:
    """Markdown table of the counts per policy, then the memory line."""
    head = ("| policy | episodes | exceptions | non-finite | sim_unstable | tool_lost | "
            "warnings | success | steps | steps/s |")
    lines = [head, "|" + "---|" * 10]
    for name, s in summary.items():
        lines.append(f"| {name} | {s['episodes']} | {s['exceptions']} | {s['nonfinite']} | "
                     f"{s['sim_unstable']} | {s['tool_lost']} | {s['warnings']} | "
                     f"{s['success']} | {s['steps']} | {s['steps_per_s']:.0f} |")
    lines.append("")
    lines.append(f"RSS growth per process: {memory['max_growth_mb']:.1f} MiB over the run "
                 f"({memory['max_growth_after_first_mb']:.1f} MiB after the first episode), "
                 f"{len(memory['processes'])} process(es)")
    return "\n".join(lines)


def jsonable(value: Any) -> Any:
    """``value`` with non-finite floats as None (strict JSON)."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
