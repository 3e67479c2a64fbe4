"""The measured and projected figures of a scaling run, as Markdown tables."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["format_tables"]


def format_tables(doc: Mapping[str, Any]) -> str:
    """The measured and projected figures of a results.json document, as Markdown.

    Parameters
    ----------
    doc : mapping
        :func:`~baselines.parallel_bench.run.run_parallel_bench`'s document.

    Returns
    -------
    str
        The measured runs and overheads [s], the per-job time quantiles [s], the serial
        share [s] and the projected wall times [s] with their speedups.
    """
    m = doc["measured"]
    lines = [f"Measured ({m['jobs']} jobs; {doc['machine']['cpus']} CPUs, load average "
             f"{doc['machine']['loadavg_start'][0]:.1f} at the start):", "",
             "| backend | workers | wall [s] | speedup vs serial | median job [s] | "
             "same numbers |", "|---|---|---|---|---|---|"]
    for r in m["runs"]:
        lines.append(f"| {r['backend']} | {r['workers']} | {r['wall_s']:.1f} | "
                     f"{r['speedup']:.2f} | {r['job_s_median']:.2f} | "
                     f"{'yes' if r['identical'] else 'NO'} |")
    lines += ["", "| backend | start-up + shut-down [s] | per-job overhead, median [s] | "
              "per-job overhead, p90 [s] | per-job overhead from the 1-worker run [s] |",
              "|---|---|---|---|---|"]
    for b, o in m["overheads"].items():
        run = o.get("per_job_s_from_run")
        lines.append(f"| {b} | {o['fixed_s']:.2f} | {o['per_job_s']:.4f} | "
                     f"{o['per_job_s_p90']:.4f} | "
                     f"{'' if run is None else f'{run:.2f}'} |")
    q = m["job_time_quantiles_s"]
    lines += ["", "Per-job time (serial) [s]: " + ", ".join(f"{k} {v:.2f}"
                                                             for k, v in q.items()),
              f"Serial share of the full benchmark (load, build, hash its jobs): "
              f"{m['full_benchmark_serial_share_s']:.2f} s", ""]
    md = doc["model"]
    lines += [f"Projected ({md['formula']}; c = {md['startup_s']:.2f} s and o = "
              f"{md['per_job_s']:.4f} s of {md['backend']}):", ""]
    proj = doc["projection"]
    ns = list(proj["benchmark"]["wall_s"])
    lines += ["| work | jobs | serial [s] | " + " | ".join(f"{n} workers [s] (speedup)"
                                                            for n in ns) + " |",
              "|---|---|---|" + "---|" * len(ns)]
    for name, p in (("model benchmark", proj["benchmark"]),
                    (f"RL `{proj['rl']['preset']}` preset", proj["rl"])):
        lines.append(f"| {name} | {p['jobs']} | {p['serial_s']:.0f} | " + " | ".join(
            f"{p['wall_s'][n]:.0f} ({p['speedup'][n]:.1f}x)" for n in ns) + " |")
    rl = proj["rl"]
    lines.append("")
    lines.append(f"RL: {rl['estimated_units']} of the preset's {rl['units']} units "
                 f"estimated; longest {rl['longest_job_s']:.0f} s"
                 + (f"; no measured unit for {', '.join(rl['missing'])} (left out)"
                    if rl["missing"] else ""))
    b = proj["benchmark"]
    if b["families_not_measured"]:
        lines.append(f"Benchmark: families not measured, left out: "
                     f"{', '.join(b['families_not_measured'])}")
    return "\n".join(lines)
