"""scripts/ablate_tactile_pattern.py, run as a user would on its smallest setting (~1 min)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import plain_real_trial

from asm_envs.calibration import HAND208_TRIAL_PATH

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "ablate_tactile_pattern.py"


@pytest.mark.slow
def test_one_row_reports_the_pattern_at_both_real_tilts(tmp_path):
    out = tmp_path / "abl"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), "--rows",
                           "no_torsion", "--demos", "1", "--trials", "1", "--no-progress"],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "results.json").read_text())
    row = doc["rows"]["no_torsion"]
    assert set(row) == {"2.5", "6.25"}
    for per in row.values():
        assert 0.0 <= per["pinned"]["max"] <= 1.0
        for p in ("2", "3"):
            s = per[p]
            assert -1.0 <= s["cosine"] <= 1.0 and 0.0 <= s["rf6_share"] <= 1.0
            assert len(s["pattern"]) == 38
    # The real RMS is the second trial's (issue 21 quotes 75.9 / 125.2 counts, which this
    # code measured, so not a reference): checked against dS rebuilt from the authors'
    # file in plain numpy (conftest.plain_real_trial), which shares no code with the script.
    for p in (2, 3):
        ds = plain_real_trial(HAND208_TRIAL_PATH, p)["ds"]
        assert doc["real_rms"]["6.25"][str(p)] == pytest.approx(np.sqrt(np.mean(ds ** 2)),
                                                                rel=1e-9)
    assert (out / "ablation.png").stat().st_size > 0 and "torsion term" in proc.stdout


@pytest.mark.parametrize("flags, message", [(["--offset-mm", "7"], "--offset-mm=7.0"),
                                            (["--trials", "0"], "--trials=0")])
def test_bad_flags_are_refused_before_any_work(tmp_path, flags, message):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(tmp_path / "x"), *flags],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 2 and message in proc.stderr
    assert not (tmp_path / "x").exists()
