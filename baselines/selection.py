"""Choosing a fine-tuner's settings on the validation tilts, never on the test tilts.

Issue 33, item 1. A *grid* names one method and its candidate settings, each an
RL-Zoo-format override entry (:func:`baselines.config.merge` semantics: ``method`` and
``policy_kwargs`` key by key). Every candidate runs the ``validation`` preset
(:data:`baselines.config.PRESETS`: the fine-tuning tilts 11 and -4 deg, with the
``standard`` preset's seeds, evaluation, budgets, per-preset knobs and demo PMNN) through
the benchmark itself (:func:`baselines.benchmark_run.run_rl_benchmark`, one output
directory per candidate, resumable unit by unit), and is scored on the benchmark's own
targets (:mod:`baselines.stats`):

* ``final_cut_of_mean``, per validation tilt: the cut of the mean primitive-3
  misalignment at the end of the runs (3 seeds x 10 env seeds) against the demo PMNN on
  the same episodes;
* ``max_final_vs_start``: the worst seed's end against its own start.

The chosen candidate is the one of highest mean cut over the validation tilts among those
whose every seed ends at most 10 % worse than its start at both tilts (issue 33's second
target); if none does, the highest mean cut, flagged. Ties go to the earlier candidate in
the grid. Nothing here reads a test tilt.

The grid file (``base``, optional, is merged under every candidate: it names each knob
the grid varies at the value it had when the grid was written, so that adopting a chosen
value into the method's row later changes no candidate)::

    method: pi2_retrain
    base:
      method: {preset: authors_more_improved, stages: [[2, 3]]}
    candidates:
      row: {}                          # the method's row as it is
      few_samples:
        method: {samples: 10, updates: 4}
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from asm_envs.atomic import atomic_write_json, atomic_write_text
from asm_envs.errors import ConfigError
from asm_envs.parallel import DEFAULT_BACKEND
from asm_envs.safe_io import read_json_file

__all__ = ["VALIDATION_PRESET", "Grid", "choose", "format_selection", "load_grid", "plot_selection",
           "run_selection"]

#: The preset every candidate runs.
VALIDATION_PRESET = "validation"


@dataclass(frozen=True)
class Grid:
    """A grid file's contents.

    Attributes
    ----------
    method : str
        The fine-tuning method.
    base : dict
        The override entry every candidate is relative to (merged under each), naming
        every knob the grid varies at the value it had when the grid was written, so
        that adopting a chosen value into the method's row or preset later changes no
        candidate's settings.
    candidates : dict
        Name -> override entry, in the file's order.
    """

    method: str
    base: dict[str, Any]
    candidates: dict[str, dict[str, Any]]

    def entry(self, name: str) -> dict[str, Any]:
        """The full override entry of candidate ``name``: ``base``, then its own."""
        from .config import merge

        return merge(self.base, self.candidates[name])


def load_grid(path: str | Path) -> Grid:
    """The grid of a grid file (see the module docstring; ``base`` is optional).

    Raises
    ------
    ConfigError
        If the file is missing, not YAML, or not ``{method: NAME, [base: mapping,]
        candidates: {name: mapping}}`` with a registered fine-tuning method, at least one
        candidate and candidate names usable as directory names.
    """
    from .config import read_yaml
    from .registry import METHODS

    p = Path(path)
    doc = read_yaml(p, "grid")
    if not isinstance(doc, dict) or not {"method", "candidates"} <= set(doc) or \
            not set(doc) <= {"method", "base", "candidates"}:
        raise ConfigError(f"{p}: expected the keys 'method' and 'candidates' (and "
                          "optionally 'base')")
    method, cands, base = doc["method"], doc["candidates"], doc.get("base") or {}
    if method not in METHODS or METHODS[method].kind != "finetune":
        fine = [m for m, row in METHODS.items() if row.kind == "finetune"]
        raise ConfigError(f"{p}: method={method!r} is not a fine-tuning method; "
                          f"allowed: {fine}")
    if not isinstance(base, dict):
        raise ConfigError(f"{p}: base is not a mapping")
    if not isinstance(cands, dict) or not cands:
        raise ConfigError(f"{p}: candidates must be a non-empty mapping of name -> entry")
    for name, entry in cands.items():
        if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
            raise ConfigError(f"{p}: candidate name {name!r} is not a plain name "
                              "(letters, digits, '_' and '-')")
        if entry is not None and not isinstance(entry, dict):
            raise ConfigError(f"{p}: candidate {name!r} is not a mapping")
    return Grid(str(method), dict(base), {str(k): dict(v or {}) for k, v in cands.items()})


def _candidate_file(out: Path, method: str, entry: Mapping[str, Any],
                    preset_override: Mapping[str, Any] | None = None) -> Path:
    """``OUT/hyperparams.yml`` of a candidate, and ``OUT/effective.json``, the
    hyperparameters its runs train with (:func:`baselines.config.effective_hyperparams`).

    A directory whose runs trained with other hyperparameters is refused: its finished
    units would belong to other settings. (A directory from before ``effective.json``
    is checked against the settings of its ``hyperparams.yml`` today.)
    """
    from .config import effective_hyperparams

    over = None if preset_override is None else dict(preset_override)
    want = json.loads(json.dumps(effective_hyperparams(method, over, entry=dict(entry))))
    path, eff = out / "hyperparams.yml", out / "effective.json"
    if eff.is_file():
        had = read_json_file(eff)
    elif path.is_file():
        had = json.loads(json.dumps(effective_hyperparams(method, over, path)))
    else:
        had = want
    if had != want:
        raise ConfigError(f"{out}: its runs trained with other settings than the grid's "
                          f"({had!r}); remove the candidate's directory to run it again")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, yaml.safe_dump({method: dict(entry)}, sort_keys=True))
    atomic_write_json(eff, want)
    return path


def _share_nominal(out: Path, names: list[str], name: str) -> None:
    """Copy another candidate's finished nominal units into ``name``'s directory: they
    evaluate the nominal skill, which no setting changes (same env ids, tilts, seeds)."""
    mine = out / name / "units" / "nominal"
    if mine.exists():
        return
    for other in names:
        theirs = out / other / "units" / "nominal"
        if other != name and theirs.is_dir() and all(
                (d / "result.json").is_file() for d in theirs.iterdir()):
            shutil.copytree(theirs, mine)
            return


def _summary(name: str, entry: Mapping[str, Any], doc: Mapping[str, Any], method: str
             ) -> dict[str, Any]:
    """One candidate's row: per validation tilt its targets' numbers, and the mean cut."""
    targets = doc["statistics"]["targets"][method]
    tilts = {}
    for t, v in targets.items():
        start = float(sum(r["pmnn_misalignment_deg"] for r in v["runs"]) / len(v["runs"]))
        end = float(sum(r["final_misalignment_deg"] for r in v["runs"]) / len(v["runs"]))
        tilts[t] = {"pmnn_deg": start, "final_deg": end,
                    "final_cut_of_mean": float(v["final_cut_of_mean"]),
                    "max_final_vs_start": float(v["max_final_vs_start"]),
                    # the benchmark's own rule (baselines.stats: no seed ends > 10 % worse)
                    "meets_no_worse_target": bool(v["meets_no_worse_target"]),
                    "final_cut_per_seed": [float(r["final_cut"]) for r in v["runs"]]}
    cuts = [v["final_cut_of_mean"] for v in tilts.values()]
    return {"name": name, "override": dict(entry), "tilts": tilts,
            "mean_cut": float(sum(cuts) / len(cuts)),
            "no_worse": all(v["meets_no_worse_target"] for v in tilts.values()),
            # the runs' own wall times, summed (a resumed benchmark's wall_time_s is only
            # the resumption's)
            "wall_time_s": float(doc["statistics"]["methods"][method]["wall_time_s"])}


def choose(rows: list[Mapping[str, Any]]) -> tuple[str, bool]:
    """The chosen candidate's name, and whether it meets the no-worse rule (see the module
    docstring); ties go to the earlier row."""
    if not rows:
        raise ValueError("no candidates to choose from")
    ok = [r for r in rows if r["no_worse"]]
    pool = ok or list(rows)
    best = max(range(len(pool)), key=lambda k: (pool[k]["mean_cut"], -k))
    return str(pool[best]["name"]), bool(ok)


def format_selection(doc: Mapping[str, Any]) -> str:
    """The selection table as Markdown (one row per candidate, the chosen one in bold)."""
    tilts = list(doc["tilts_deg"])
    head = ["candidate", "override"] + [f"{t:g} deg: PMNN -> end [deg] (cut)"
                                        for t in tilts] + [
        "worst seed's end vs start", "mean cut", "runs' wall time [s]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in doc["candidates"]:
        # one line per cell (a wrapped flow mapping would break the Markdown row)
        cells = [r["name"], "`" + yaml.safe_dump(r["override"], default_flow_style=True,
                                                  sort_keys=True, width=10**6).strip() + "`"]
        for t in tilts:
            v = r["tilts"][f"{t:g}"]
            cells.append(f"{v['pmnn_deg']:.2f} -> {v['final_deg']:.2f} "
                         f"({v['final_cut_of_mean']:+.0%})")
        worst = max(v["max_final_vs_start"] for v in r["tilts"].values())
        cells += [f"{worst:+.0%}", f"{r['mean_cut']:+.0%}", f"{r['wall_time_s']:.0f}"]
        if r["name"] == doc["chosen"]:
            cells = [f"**{c}**" for c in cells]
        lines.append("| " + " | ".join(cells) + " |")
    base = yaml.safe_dump(doc.get("base") or {}, default_flow_style=True, sort_keys=True,
                          width=10**6).strip()
    note = "" if doc["chosen_meets_no_worse"] else (
        " No candidate kept every seed within +10 % of its start; the chosen one is the "
        "best mean cut regardless.")
    lines.append("")
    lines.append(f"Every candidate's override is merged over the grid's base, `{base}`, "
                 f"over the method's row and the {doc['preset']} preset's knobs.")
    lines.append("")
    lines.append(f"Chosen on the validation tilts ({', '.join(f'{t:g}' for t in tilts)} "
                 f"deg): **{doc['chosen']}**.{note}")
    return "\n".join(lines)


def plot_selection(doc: Mapping[str, Any], path: Path) -> Path:
    """Bar chart of each candidate's final cut per validation tilt (seeds as dots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = doc["candidates"]
    tilts = [f"{t:g}" for t in doc["tilts_deg"]]
    x = np.arange(len(rows))
    width = 0.8 / max(1, len(tilts))
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(rows) + 2.0), 3.6))
    for j, t in enumerate(tilts):
        cut = [100 * r["tilts"][t]["final_cut_of_mean"] for r in rows]
        pos = x + (j - (len(tilts) - 1) / 2) * width
        ax.bar(pos, cut, width, label=f"{t} deg")
        for i, r in enumerate(rows):
            seeds = [100 * c for c in r["tilts"][t]["final_cut_per_seed"]]
            ax.plot([pos[i]] * len(seeds), seeds, "k.", ms=3)
    ax.axhline(50, color="g", ls="--", lw=1, label="target 50 %")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(x, [r["name"] for r in rows], rotation=30, ha="right")
    ax.set_ylabel("cut of mean p3 misalignment [%]")
    ax.set_title(f"{doc['method']}: validation tilts (chosen: {doc['chosen']})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_selection(grid: str | Path, out: str | Path, *, pmnn: Path | None = None,
                  dataset: Path | None = None, cache: Path = Path("runs/baselines_cache"),
                  backend: str = DEFAULT_BACKEND, workers: int = 2,
                  ray_address: str | None = None, progress: bool = True) -> dict[str, Any]:
    """Run (or resume) every candidate of ``grid`` on the validation tilts; choose one.

    Parameters
    ----------
    grid : path-like
        The grid file (:func:`load_grid`).
    out : path-like
        Output directory: ``OUT/<candidate>/`` (its ``hyperparams.yml`` and the
        benchmark's files), then ``OUT/selection.json``, ``OUT/selection.md`` and
        ``OUT/selection.png``.
    pmnn, dataset, cache, backend, workers, ray_address, progress
        As in :func:`baselines.benchmark_run.run_rl_benchmark`.

    Returns
    -------
    dict
        The ``selection.json`` document: ``method``, ``preset``, ``tilts_deg``,
        ``base``, ``candidates`` (rows, grid order), ``chosen``,
        ``chosen_meets_no_worse``, ``chosen_hyperparams`` (what its runs trained with),
        ``table``, ``figure``.

    Raises
    ------
    ConfigError
        For a bad grid, or a candidate directory that holds other settings.
    """
    from .benchmark_run import run_rl_benchmark
    from .config import get_preset

    g = load_grid(grid)
    method = g.method
    root = Path(out)
    preset = get_preset(VALIDATION_PRESET)
    rows = []
    names = list(g.candidates)
    for name, entry in g.candidates.items():
        hp = _candidate_file(root / name, method, g.entry(name),
                             preset.overrides.get(method))
        _share_nominal(root, names, name)
        doc = run_rl_benchmark(VALIDATION_PRESET, root / name, methods=[method], pmnn=pmnn,
                               dataset=dataset, cache=cache, hyperparams=hp, backend=backend,
                               workers=workers, ray_address=ray_address, speed=False,
                               progress=progress)
        rows.append(_summary(name, entry, doc, method))
    if not all(math.isfinite(r["mean_cut"]) for r in rows):
        raise RuntimeError("a candidate's cut is not finite; see its results.json")
    chosen, meets = choose(rows)
    doc = {"method": method, "preset": VALIDATION_PRESET,
           "tilts_deg": [float(t) for t in preset.finetune_tilts], "grid": str(grid),
           "base": g.base,
           "candidates": rows, "chosen": chosen, "chosen_meets_no_worse": meets,
           # what adopting the choice means: the hyperparameters its runs trained with
           "chosen_hyperparams": read_json_file(root / chosen / "effective.json")}
    doc["table"] = format_selection(doc)
    doc["figure"] = str(plot_selection(doc, root / "selection.png"))
    atomic_write_json(root / "selection.json", doc)
    atomic_write_text(root / "selection.md", doc["table"] + "\n")
    return doc
