"""scripts/measure_machine_drift.py, run as a user would (about 1 min)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_same_machine_gives_the_same_bits_in_another_process(tmp_path):
    out = tmp_path / "drift"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "measure_machine_drift.py"), "--out", str(out),
         "--variants", "host", "host_again", "openblas_prescott", "--no-skill",
         "--no-progress", "--tilt-deg", "5"],
        cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "drift.json").read_text())
    again = doc["drift"]["host_again"]
    # determinism on one machine is bit-exact: a second process changes no bit
    assert again["demo"]["bit_identical"]
    assert again["demo"]["tactile_counts"] == 0.0 and again["demo"]["position_mm"] == 0.0
    for kind in ("oracle", "kernel_weights"):
        assert again[f"episode_{kind}"]["misalignment_deg"] == 0.0
    # every variant reports the same quantities, in physical units
    assert set(doc["drift"]["openblas_prescott"]) == set(again)
    assert (out / "drift.png").stat().st_size > 0 and "| host_again |" in proc.stdout


def test_a_list_that_does_not_start_with_the_host_is_refused(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "measure_machine_drift.py"), "--out",
         str(tmp_path / "x"), "--variants", "numba_generic"],
        cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 2 and "starts with 'host'" in proc.stderr
    assert not (tmp_path / "x").exists()
