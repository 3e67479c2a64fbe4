"""The scaling figure: per-job times, measured speedups, projected wall times."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["plot_scaling"]


def plot_scaling(doc: Mapping[str, Any], path: Path) -> Path:
    """Per-job times, measured speedups and projected wall times, as a PNG.

    Parameters
    ----------
    doc : mapping
        :func:`~baselines.parallel_bench.run.run_parallel_bench`'s document (without
        ``files``).
    path : Path
        The PNG to write (its directory is created).

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = doc["measured"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    fams: dict[str, list[float]] = {}
    for t in m["job_times"]:
        fams.setdefault(t["family"], []).append(t["job_s"])
    for i, v in enumerate(fams.values()):
        ax[0].scatter([i] * len(v), v, color="C0")
    ax[0].set_xticks(range(len(fams)), list(fams), rotation=30, ha="right")
    ax[0].set_ylabel("job time, serial [s]")
    ax[0].set_title("per-job time")
    runs = [r for r in m["runs"] if r["backend"] != "serial"]
    ax[1].bar(range(len(runs)), [r["speedup"] for r in runs],
              color=["C1" if r["backend"] == "process" else "C2" for r in runs])
    ax[1].set_xticks(range(len(runs)), [f"{r['backend']}\n{r['workers']} w" for r in runs])
    ax[1].axhline(1.0, color="k", lw=0.8)
    ax[1].set_ylabel("speedup vs serial (same run)")
    ax[1].set_title(f"measured, {doc['machine']['cpus']} CPUs, load "
                    f"{doc['machine']['loadavg_start'][0]:.1f}")
    for name, p in (("model benchmark", doc["projection"]["benchmark"]),
                    ("RL " + doc["projection"]["rl"]["preset"], doc["projection"]["rl"])):
        ns = [int(n) for n in p["wall_s"]]
        ax[2].plot([1, *ns], [p["serial_s"], *p["wall_s"].values()], "o-", label=name)
    ax[2].set_xscale("log")
    ax[2].set_yscale("log")
    ax[2].set_xlabel("workers")
    ax[2].set_ylabel("projected wall time [s]")
    ax[2].set_title("projected (Amdahl + overheads, LPT)")
    ax[2].legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
