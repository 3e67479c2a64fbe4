"""The shipped default skill is what scripts/fit_skill.py regenerates with the same seed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from asm_envs.skills import SkillMemory, default_skill_path, load_default_skill

ROOT = Path(__file__).resolve().parents[1]


def test_default_skill_is_complete():
    skill = load_default_skill()
    assert skill.has_expected_traces
    assert skill.metadata["seed"] == 0 and skill.metadata["n_demos"] == 15
    # docs/architecture.md, section "The paper's skill": about 2.6, 3.7 and 3.6 s
    for prim, ref in zip(skill.primitives, (2.6, 3.7, 3.6), strict=True):
        assert abs(prim.tau - ref) < 0.4


def test_regenerated_skill_matches_shipped_file(tmp_path):
    """Run the script as a user would (~20 s) and compare with the package data."""
    out = tmp_path / "skill.npz"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "fit_skill.py"), "--seed", "0",
                    "--n-demos", "15", "--out", str(out), "--no-progress",
                    "--summary-json", str(tmp_path / "summary.json")],
                   check=True, cwd=ROOT, capture_output=True)
    shipped = SkillMemory.load(default_skill_path())
    fresh = SkillMemory.load(out)
    hint = ("the shipped default skill is stale (did the simulator or the demonstrator "
            "change?); regenerate it: python scripts/fit_skill.py --seed 0 --n-demos 15 "
            "--out asm_envs/data/default_skill.npz")
    assert [p.n_steps for p in fresh.primitives] == [p.n_steps for p in shipped.primitives], hint
    # tolerances allow for BLAS / libm differences across machines, nothing more
    np.testing.assert_allclose(fresh.plan().poses, shipped.plan().poses, rtol=0, atol=1e-7,
                               err_msg=hint)
    for i in (1, 2, 3):
        np.testing.assert_allclose(fresh.expected_tactile(i), shipped.expected_tactile(i),
                                   rtol=0, atol=1e-4, err_msg=hint)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["digest"] == fresh.digest()
