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
def test_one_row_reports_the_pattern_at_both_tilt_signs(tmp_path):
    out = tmp_path / "abl"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), "--rows",
                           "no_torsion", "--tilts", "6.25", "-6.25", "--demos", "1",
                           "--trials", "1", "--no-progress"],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "results.json").read_text())
    assert doc["geometry"] == "robot"
    row = doc["rows"]["no_torsion"]
    assert set(row) == {"6.25", "-6.25", "sign_carriers"}
    for tilt in ("6.25", "-6.25"):
        per = row[tilt]
        assert 0.0 <= per["pinned"]["max"] <= 1.0
        for p in ("2", "3"):
            s = per[p]
            assert -1.0 <= s["cosine"] <= 1.0 and 0.0 <= s["rf6_share"] <= 1.0
            assert len(s["pattern"]) == 38 and s["rf6_rises"] == (s["rf6"] > 0)
            assert s["cosine_against"] == ("same tilt" if tilt == "6.25" else
                                           "the real trial at the opposite tilt")
    # the sign carriers are the odd parts of the two tilts' patterns, largest first
    for p in ("2", "3"):
        a = np.asarray(row["6.25"][p]["pattern"])
        b = np.asarray(row["-6.25"][p]["pattern"])
        top = row["sign_carriers"]["6.25"][p]
        assert abs(top[0][1]) == pytest.approx(np.abs(0.5 * (a - b)).max())
        assert abs(top[0][2]) <= np.abs(0.5 * (a + b)).max() + 1e-9
    # The real RMS is the second trial's (issue 21 quotes 75.9 / 125.2 counts, which this
    # code measured, so not a reference): checked against dS rebuilt from the authors'
    # file in plain numpy (conftest.plain_real_trial), which shares no code with the script.
    for p in (2, 3):
        ds = plain_real_trial(HAND208_TRIAL_PATH, p)["ds"]
        assert doc["real_rms"]["6.25"][str(p)] == pytest.approx(np.sqrt(np.mean(ds ** 2)),
                                                                rel=1e-9)
    assert (out / "ablation.png").stat().st_size > 0 and "torsion term" in proc.stdout


def test_the_cosine_leaves_out_the_faulty_channels():
    """Against the hand-208 trial the cosine runs over its sound channels only."""
    import ablate_tactile_pattern as abl  # scripts/ is on sys.path (tests/conftest.py)

    real = abl.real_patterns()
    assert int(real[2.5]["sound"].sum()) == 38
    assert int(real[6.25]["sound"].sum()) == 20  # every RF channel and LF3
    assert abl.real_at(real, -2.5) == (2.5, "the real trial at the opposite tilt")
    assert abl.real_at(real, 5.0) == (None, "no real trial at this tilt's magnitude")


@pytest.mark.parametrize("flags, message", [(["--offset-mm", "7"], "--offset-mm=7.0"),
                                            (["--trials", "0"], "--trials=0"),
                                            (["--push-lever", "0.2"], "--push-lever=0.2"),
                                            (["--rows", "issue10"], "--rows issue10")])
def test_bad_flags_are_refused_before_any_work(tmp_path, flags, message):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(tmp_path / "x"), *flags],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 2 and message in proc.stderr
    assert not (tmp_path / "x").exists()
