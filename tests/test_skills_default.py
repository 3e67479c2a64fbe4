"""The shipped default skill is what ``asm-envs fit-skill`` regenerates with the same seed,
within the tolerances measured across machines."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from asm_envs.demos import build_skill
from asm_envs.sim.scene import SceneConfig
from asm_envs.sim.simulator import ScrapingSim, SimConfig
from asm_envs.skills import SkillMemory, default_skill_path, load_default_skill
from asm_envs.skills.drift import skill_difference

ROOT = Path(__file__).resolve().parents[1]


def test_default_skill_is_complete():
    skill = load_default_skill()
    assert skill.has_expected_traces
    assert skill.metadata["seed"] == 0 and skill.metadata["n_demos"] == 15
    # docs/architecture.md, section "The paper's skill": about 2.6, 3.7 and 3.6 s
    for prim, ref in zip(skill.primitives, (2.6, 3.7, 3.6), strict=True):
        assert abs(prim.tau - ref) < 0.4


# Agreement with a file made on another machine: bit-exactness is a promise for one machine
# only, so the shipped skill is compared within tolerances measured across machines
# (docs/cross_machine.md; `asm-envs drift --out runs/drift --with-sensitivity`). Measured:
# this skill file, regenerated on an AMD EPYC (AVX2) from the file made on the committing
# machine, differs by 0.0011 mm and 1.9e-5 deg in the plan
# and by 0.015 / 0.33 / 2.6 counts RMS in S_expected (primitives 1-3); the emulated machines
# (numba generic, OpenBLAS Prescott/SandyBridge) by < 1e-11 mm. A real change, a controller
# gain up 1 % (hand impedance, z force loop), moves the plan by 0.0066-0.0085 mm and
# 4.7e-4-6.6e-4 deg, so the plan tolerances below sit between the two.
#: Largest plan position difference allowed [mm]: 2.7x the measured cross-machine drift.
PLAN_POSITION_TOL_MM = 0.003
#: Largest plan orientation difference allowed [deg]: 5x the measured cross-machine drift.
PLAN_ORIENTATION_TOL_DEG = 1e-4
#: RMS difference of S_expected allowed per primitive [counts]: about 4x the measured drift.
#: The contact of the unrolls amplifies the last bits (up to 35 counts at one sample of
#: primitive 3 across machines), so S_expected guards against a changed sensor model, not
#: against a 1 % gain; the plan does that.
EXPECTED_RMS_TOL_COUNTS = (0.1, 1.5, 10.0)

HINT = ("the shipped default skill is stale (did the simulator or the demonstrator "
        "change?); regenerate it: asm-envs fit-skill --seed 0 --n-demos 15 "
        "--out asm_envs/data/default_skill.npz")


def mismatches(diff: dict) -> list[str]:
    """What of a :func:`~asm_envs.skills.drift.skill_difference` exceeds its tolerance."""
    bad = []
    if not diff["same_steps"]:
        bad.append("primitive step counts differ")
    if diff["position_mm"] > PLAN_POSITION_TOL_MM:
        bad.append(f"plan position {diff['position_mm']:.3g} mm > {PLAN_POSITION_TOL_MM} mm")
    if diff["orientation_deg"] > PLAN_ORIENTATION_TOL_DEG:
        bad.append(f"plan orientation {diff['orientation_deg']:.3g} deg > "
                   f"{PLAN_ORIENTATION_TOL_DEG} deg")
    for i, (r, tol) in enumerate(zip(diff["expected_rms_counts"], EXPECTED_RMS_TOL_COUNTS,
                                     strict=True)):
        if r > tol:
            bad.append(f"S_expected of primitive {i + 1}: {r:.3g} counts RMS > {tol}")
    return bad


def test_regenerated_skill_matches_shipped_file(tmp_path):
    """Run the command as a user would (~20 s) and compare with the package data."""
    out = tmp_path / "skill.npz"
    subprocess.run([sys.executable, "-m", "asm_envs", "fit-skill", "--seed", "0",
                    "--n-demos", "15", "--out", str(out), "--no-progress",
                    "--summary-json", str(tmp_path / "summary.json")],
                   check=True, cwd=ROOT, capture_output=True)
    shipped = SkillMemory.load(default_skill_path())
    fresh = SkillMemory.load(out)
    diff = skill_difference(fresh, shipped)
    assert not mismatches(diff), f"{mismatches(diff)}: {HINT}"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["digest"] == fresh.digest()


@pytest.mark.slow
def test_the_tolerances_still_catch_a_one_percent_gain_change():
    """The same check fails for a skill fitted with the hand impedance up 1 % (~30 s)."""
    cfg = SimConfig(scene=dataclasses.replace(SceneConfig(), hand_kp_lin=3030.0))
    changed = build_skill(seed=0, n_demos=15, progress=False, sim=ScrapingSim(cfg))
    bad = mismatches(skill_difference(changed, SkillMemory.load(default_skill_path())))
    assert any(b.startswith("plan") for b in bad), bad
