"""What the benchmark reports: the statistics over folds, the Markdown tables, the figure.

:func:`aggregate` turns per-job NMSEs into ``mean`` / ``std`` / ``folds`` per
family, primitive and split; :func:`paired_comparisons` tests PMNN-100 against
every other family fold by fold (wins, Wilcoxon signed-rank); :func:`format_tables`
renders a ``results.json`` document as Table I and the family tables, and
:func:`plot_nmse_and_dominant_features` draws the paper's figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_path

from ..registry import FAMILIES
from .jobs import JobResult
from .protocol import PROTOCOLS, REFERENCE_FAMILY, SPLITS

__all__ = [
    "FAMILY_COLORS",
    "PAPER_PCA_DIMENSIONS",
    "PAPER_TABLE_I",
    "PROTOCOL_LABELS",
    "aggregate",
    "dominant_feature_mask",
    "format_tables",
    "paired_comparison",
    "paired_comparisons",
    "plot_nmse_and_dominant_features",
]

SPLIT_TITLES = {"train": "Training", "val": "Validation", "test": "Testing",
                "gen": "Generalization"}
FAMILY_COLORS: dict[str, str] = {
    "pmnn_100": "#d62728", "pmnn_6": "#2ca02c", "pmnn_0": "#ff7f0e", "ffnn": "#1f77b4",
    "ffnn_phase": "#17becf", "pca_rbf": "#9467bd", "ae_rbf": "#8c564b",
}
PROTOCOL_LABELS = {
    "honest": "honest (selected by validation NMSE)",
    "paper_optimistic": "paper protocol, OPTIMISTIC (selected by the lowest generalization "
                        "NMSE, as in the paper)",
}
# Table I of the paper (PMNN-100, roll coupling term), mean and std over K = 15 folds.
PAPER_TABLE_I: dict[str, dict[str, tuple[float, float]]] = {
    "2": {"train": (0.15, 0.05), "val": (0.15, 0.05), "test": (0.16, 0.06),
          "gen": (0.36, 0.19)},
    "3": {"train": (0.22, 0.05), "val": (0.22, 0.05), "test": (0.22, 0.05),
          "gen": (0.32, 0.13)},
}
PAPER_PCA_DIMENSIONS = {"2": 7, "3": 6}


# ------------------------------------------------------------------ statistics


def aggregate(results: Sequence[JobResult], protocol: str) -> dict[str, Any]:
    """``results[family][prim][split] = {"mean", "std", "folds"}`` for one protocol.

    ``folds`` lists the per-fold NMSE in fold order; ``std`` is the population
    standard deviation over folds.

    Parameters
    ----------
    results : sequence of JobResult
        From :func:`feedback_models.bench.jobs.run_jobs`.
    protocol : str
        One of :data:`~feedback_models.bench.protocol.PROTOCOLS`.

    Returns
    -------
    dict
    """
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol={protocol!r}; allowed: {PROTOCOLS}")
    table: dict[str, Any] = {}
    for r in sorted(results, key=lambda r: r.fold):
        cell = table.setdefault(r.family, {}).setdefault(str(r.prim), {})
        for s in SPLITS:
            cell.setdefault(s, {"folds": []})["folds"].append(float(r.nmse[protocol][s]))
    for fam in table.values():
        for prim in fam.values():
            for s in SPLITS:
                v = np.asarray(prim[s]["folds"])
                prim[s] = {"mean": float(v.mean()), "std": float(v.std()),
                           "folds": [float(x) for x in v]}
    return table


def paired_comparison(reference: Sequence[float], other: Sequence[float]) -> dict[str, Any]:
    """Paired per-fold comparison of two NMSE vectors (lower is better).

    Parameters
    ----------
    reference, other : sequence of float
        Per-fold NMSE of the reference family (PMNN-100) and of the other one,
        in the same fold order.

    Returns
    -------
    dict
        ``n``; ``wins`` (folds where reference < other), ``losses``, ``ties``;
        ``mean_diff`` = mean(other - reference); ``p_value``: two-sided
        Wilcoxon signed-rank test (``scipy.stats.wilcoxon``, zero differences
        dropped); 1.0 if every difference is zero.
    """
    from scipy.stats import wilcoxon

    a = np.asarray(reference, dtype=np.float64)
    b = np.asarray(other, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1 or a.size == 0:
        raise ValueError(f"reference, other: need equal-length 1-D vectors, got {a.shape} "
                         f"and {b.shape}")
    d = b - a
    if np.all(d == 0):
        p = 1.0
    else:
        p = float(wilcoxon(a, b, zero_method="wilcox", alternative="two-sided").pvalue)
    return {"n": int(a.size), "wins": int(np.sum(a < b)), "losses": int(np.sum(a > b)),
            "ties": int(np.sum(a == b)), "mean_diff": float(d.mean()), "p_value": p}


def paired_comparisons(table: Mapping[str, Any], reference: str = REFERENCE_FAMILY,
                       split: str = "gen") -> dict[str, dict[str, Any]]:
    """:func:`paired_comparison` of ``reference`` against every other family, per primitive."""
    out: dict[str, dict[str, Any]] = {}
    if reference not in table:
        return out
    for fam, prims in table.items():
        if fam == reference:
            continue
        for prim, cell in prims.items():
            if prim in table[reference]:
                out.setdefault(fam, {})[prim] = paired_comparison(
                    table[reference][prim][split]["folds"], cell[split]["folds"])
    return out


# ----------------------------------------------------------------- formatting


def _pm(cell: Mapping[str, float]) -> str:
    """``mean±std`` of a table cell, two decimals."""
    return f"{cell['mean']:.2f}±{cell['std']:.2f}"


def format_tables(doc: Mapping[str, Any]) -> str:
    """The Markdown tables of a ``results.json`` document.

    Parameters
    ----------
    doc : mapping
        As returned by :func:`feedback_models.bench.run.run_benchmark`.

    Returns
    -------
    str
    """
    res = doc["results"]
    proto = doc["protocol"]
    label = PROTOCOL_LABELS[proto]
    md = doc["metadata"]
    lines = [f"# Feedback-model benchmark: leave-one-demo-out, "
             f"{md['n_folds_run']} of K = {md['K']} folds", "",
             f"Protocol: **{label}**.", "",
             f"Dataset: `{md['dataset']['path']}` (metadata digest "
             f"`{md['dataset']['metadata_digest'][:16]}`"
             f"{', SYNTHETIC' if md['dataset'].get('synthetic') else ''}). "
             f"NMSE of the roll coupling term, mean±std over folds.", ""]
    if proto != "honest":
        lines += ["> **Optimistic**: every value below was selected at the step (or ridge) "
                  "with the lowest *generalization* NMSE, as the paper did; it is not an "
                  "unbiased estimate.", ""]
    if REFERENCE_FAMILY in res:
        lines += [f"## Table I: PMNN-100 ({'optimistic' if proto != 'honest' else 'honest'}) "
                  "vs the paper (paper: real robot, its optimistic protocol)", "",
                  "| | Training | Validation | Testing | Generalization |",
                  "|---|---|---|---|---|"]
        for prim in sorted(res[REFERENCE_FAMILY]):
            cell = res[REFERENCE_FAMILY][prim]
            lines.append(f"| Prim. {prim} (ours) | " +
                         " | ".join(_pm(cell[s]) for s in SPLITS) + " |")
            if prim in PAPER_TABLE_I:
                pap = PAPER_TABLE_I[prim]
                lines.append(f"| Prim. {prim} (paper) | " +
                             " | ".join(f"{pap[s][0]:.2f}±{pap[s][1]:.2f}" for s in SPLITS)
                             + " |")
        lines.append("")
    prims = sorted({p for fam in res.values() for p in fam})
    lines += ["## Generalization NMSE of all families"
              + (" (optimistic)" if proto != "honest" else ""), "",
              "| Family | " + " | ".join(f"Prim. {p}" for p in prims) + " |",
              "|---|" + "---|" * len(prims)]
    for fam in FAMILIES:
        if fam in res:
            lines.append(f"| {FAMILIES[fam].label} (`{fam}`) | " +
                         " | ".join(_pm(res[fam][p]["gen"]) if p in res[fam] else "-"
                                    for p in prims) + " |")
    oracle = doc.get("reference", {}).get("tilt_phase_oracle", {}).get("results", {})
    if oracle:
        lines.append("| *tilt-and-phase oracle (privileged: knows the tilt)* | " +
                     " | ".join(_pm(oracle[p]["gen"]) if p in oracle else "-" for p in prims)
                     + " |")
    lines.append("")
    if oracle:
        lines += ["The oracle predicts a held-out demo's coupling term as the mean, at the same "
                  "phase, of the training demos of its own tilt (`feedback_models.reference`): "
                  "what is left is the demonstrator's trial-to-trial variability.", ""]
    paired = doc.get("paired", {}).get("comparisons", {})
    if paired:
        lines += [f"## Paired per-fold comparison: PMNN-100 vs each family "
                  f"(generalization NMSE{', optimistic' if proto != 'honest' else ''})", "",
                  "Wins = folds where PMNN-100 has the lower NMSE; p = two-sided Wilcoxon "
                  "signed-rank test; Δ = mean(other − PMNN-100).", "",
                  "| vs | " + " | ".join(f"Prim. {p}: wins, p, Δ" for p in prims) + " |",
                  "|---|" + "---|" * len(prims)]
        for fam in FAMILIES:
            if fam in paired:
                cells = []
                for p in prims:
                    c = paired[fam].get(p)
                    cells.append("-" if c is None else
                                 f"{c['wins']}/{c['n']}, p={c['p_value']:.3g}, "
                                 f"Δ={c['mean_diff']:+.3f}")
                lines.append(f"| {FAMILIES[fam].label} | " + " | ".join(cells) + " |")
        lines.append("")
    pca = doc.get("pca_dimensions", {})
    if pca:
        lines += ["## PCA dimensions (99 % variance)", "",
                  "| Primitive | per fold | most common | paper |", "|---|---|---|---|"]
        for p, c in sorted(pca.items()):
            lines.append(f"| {p} | {c['per_fold']} | {c['mode']} of {c['of']} | "
                         f"{PAPER_PCA_DIMENSIONS.get(p, '-')} of 38 |")
        lines.append("")
    return "\n".join(lines)


# --------------------------------------------------------------------- figures


def dominant_feature_mask(W: np.ndarray, top: int = 10) -> np.ndarray:
    """Boolean mask of the ``top`` largest ``|W|`` entries of every row.

    Parameters
    ----------
    W : ndarray, shape (n_phase, hidden)
        PMNN's phase-feature weights (one output network).
    top : int

    Returns
    -------
    ndarray of bool, same shape
    """
    W = np.asarray(W)
    if W.ndim != 2 or not 1 <= top <= W.shape[1]:
        raise ValueError(f"W shape {W.shape}, top={top}: need a 2-D W with >= top columns")
    idx = np.argsort(-np.abs(W), axis=1, kind="stable")[:, :top]
    mask = np.zeros(W.shape, dtype=bool)
    np.put_along_axis(mask, idx, True, axis=1)
    return mask


def _bars(ax: Any, res: Mapping[str, Any], fams: Sequence[str], prim: str, title: str) -> None:
    """NMSE bars (mean ± std per split) of the families ``fams`` on axes ``ax``."""
    fams = [f for f in fams if f in res and prim in res[f]]
    x = np.arange(len(SPLITS))
    w = 0.8 / max(len(fams), 1)
    for i, fam in enumerate(fams):
        c = res[fam][prim]
        ax.bar(x + (i - (len(fams) - 1) / 2) * w, [c[s]["mean"] for s in SPLITS], w,
               yerr=[c[s]["std"] for s in SPLITS], capsize=2, label=FAMILIES[fam].label,
               color=FAMILY_COLORS[fam])
    ax.set_xticks(x, [SPLIT_TITLES[s] for s in SPLITS], fontsize=8)
    ax.set_ylabel("NMSE")
    ax.set_title(title, fontsize=9)
    if fams:
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "not run", ha="center", va="center", transform=ax.transAxes)


def plot_nmse_and_dominant_features(doc: Mapping[str, Any],
                                    weights: Mapping[str, np.ndarray], path: Path) -> Path:
    """The paper's figure "nmse_and_dominant_features", one row per primitive.

    Left: PMNN-100, PMNN without hidden layer, FFNN; middle: PCA+RBF, AE+RBF,
    PMNN-6, PMNN-100 (NMSE per split, mean ± std over folds); right: the top-10
    hidden features by ``|weight|`` per phase kernel (yellow) of PMNN-100 in the
    first fold run, from its ``n_phase x hidden`` matrix.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    res = doc["results"]
    prims = sorted({p for fam in res.values() for p in fam})
    opt = doc["protocol"] != "honest"
    fig, axes = plt.subplots(len(prims), 3, figsize=(16, 4.2 * len(prims)), squeeze=False)
    for r, prim in enumerate(prims):
        _bars(axes[r, 0], res, ("pmnn_100", "pmnn_0", "ffnn"), prim,
              f"Prim. {prim}: PMNN vs FFNN")
        _bars(axes[r, 1], res, ("pca_rbf", "ae_rbf", "pmnn_6", "pmnn_100"), prim,
              f"Prim. {prim}: separated vs embedded features")
        ax = axes[r, 2]
        W = weights.get(prim)
        if W is None:
            ax.text(0.5, 0.5, "PMNN-100 not run", ha="center", va="center",
                    transform=ax.transAxes)
            ax.set_axis_off()
            continue
        ax.imshow(dominant_feature_mask(W, 10), aspect="auto", interpolation="nearest",
                  cmap=ListedColormap(["#3b4cc0", "#fde725"]))
        ax.set_xlabel("regular hidden-layer node")
        ax.set_ylabel("phase kernel")
        ax.set_title(f"Prim. {prim}: top-10 features per phase kernel (yellow), "
                     f"PMNN-100 fold {doc['metadata']['folds'][0]}", fontsize=9)
    fig.suptitle("Roll coupling-term NMSE, leave-one-demo-out — "
                 + ("OPTIMISTIC (paper protocol: selected by generalization NMSE)" if opt
                    else "honest (selected by validation NMSE)"), fontsize=11)
    fig.tight_layout()
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return path


