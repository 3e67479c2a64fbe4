"""The drift study's table: each variant, the shipped skill file and each 1 % gain change."""

from __future__ import annotations

from typing import Any

from asm_envs.studies.drift_variants import VARIANTS

__all__ = ["format_table"]


def _fmt(x: Any) -> str:
    return "-" if x is None else f"{x:.2g}"


def _row(name: str, switches: str, d: dict[str, Any]) -> str:
    dm, sk = d.get("demo", {}), d.get("skill", d if "expected_tactile_counts" in d else {})
    eo, ek = d.get("episode_oracle", {}), d.get("episode_kernel_weights", {})
    return "| " + " | ".join([
        name, switches, _fmt(dm.get("position_mm")), _fmt(dm.get("orientation_deg")),
        _fmt(dm.get("tactile_counts")), _fmt(dm.get("tactile_rms_counts")),
        _fmt(dm.get("paint_fraction")),
        _fmt(sk.get("position_mm")), _fmt(sk.get("orientation_deg")),
        _fmt(sk.get("expected_tactile_counts")), _fmt(sk.get("expected_tactile_rms_counts")),
        _fmt(eo.get("misalignment_deg")),
        _fmt(eo.get("paint_fraction")), _fmt(ek.get("misalignment_deg")),
        _fmt(ek.get("paint_fraction"))]) + " |"


def format_table(doc: dict[str, Any]) -> str:
    """The drift table in Markdown: each variant, the shipped file, each 1 % gain change.

    Parameters
    ----------
    doc : dict
        The study's results (``drift``, ``shipped_skill_vs_host``, ``sensitivity``), as
        :func:`asm_envs.studies.drift.measure_drift` writes them to drift.json.

    Returns
    -------
    str
        One row per entry: the demo's position [mm], orientation [deg], counts (max and
        RMS) and paint fraction; the skill's position, orientation and ``S_expected``
        (max and RMS [counts]); the episodes' misalignment [deg] and paint; ``-`` where a
        quantity was not measured.
    """
    head = ("| variant | switches | demo pos [mm] | demo ori [deg] | demo counts (max) "
            "| demo counts (RMS) | demo paint | skill pos [mm] | skill ori [deg] "
            "| S_expected max [counts] | S_expected RMS [counts] | oracle mis [deg] "
            "| oracle paint | kernel-w mis [deg] | kernel-w paint |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for name, d in doc["drift"].items():
        sw = " ".join(f"{k}={v}" for k, v in VARIANTS[name].items()) or "-"
        lines.append(_row(name, sw, d))
    if doc.get("shipped_skill_vs_host"):
        lines.append(_row("shipped file", "made on the committing machine",
                          doc["shipped_skill_vs_host"]))
    for g, d in doc.get("sensitivity", {}).items():
        lines.append(_row(g, d["change"] + " (a real change)", d))
    return "\n".join(lines)
