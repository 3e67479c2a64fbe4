"""`make demo` in miniature: the whole pipeline with --quick, end to end on the real stack."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_quick_pipeline_runs_end_to_end(tmp_path):
    out = tmp_path / "pipeline"
    res = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "run_pipeline.py"), "--quick", "--out",
         str(out), "--no-progress"],
        cwd=ROOT, capture_output=True, text=True, env=dict(os.environ), timeout=900,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert "Leave-one-demo-out NMSE" in res.stdout and "Closed loop" in res.stdout
    doc = json.loads((out / "summary.json").read_text())
    for prim in ("2", "3"):
        for split in ("train", "val", "test", "gen"):
            assert math.isfinite(doc["nmse"]["pmnn_100"][prim][split]["mean"])
    loop = doc["closed_loop"]
    assert set(loop) == {"nominal", "pmnn", "oracle"}
    # The nominal plan, rigidly tracked, keeps the blade near the board's roll; the oracle
    # (true tilt) removes it: a sanity bound on the closed loop, whatever the model learned.
    assert loop["nominal"]["10"]["misalignment_p3_mean_deg"] > 8.0
    assert loop["oracle"]["10"]["misalignment_p3_mean_deg"] < 1.0
    assert (out / "policy_pmnn_100" / "policy.json").exists()
