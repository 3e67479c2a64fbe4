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
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
GIF_MAGICS = (b"GIF87a", b"GIF89a")


def assert_image(path: Path, min_bytes: int = 10_000) -> None:
    """``path`` is a PNG or GIF (by its magic bytes, matching its suffix) of real content."""
    assert path.is_file(), f"{path} is missing"
    data = path.read_bytes()
    if path.suffix == ".png":
        assert data[:8] == PNG_MAGIC, f"{path} is not a PNG"
    elif path.suffix == ".gif":
        assert data[:6] in GIF_MAGICS, f"{path} is not a GIF"
    else:
        raise AssertionError(f"{path}: unexpected figure type")
    assert len(data) > min_bytes, f"{path} has only {len(data)} bytes"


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

    # Figures: the NMSE figure, the 10 deg traces and the calibration figure (if its script
    # is there); the GIF is skipped in --quick. Every listed path is printed and valid.
    figures = [Path(f) for f in doc["figures"]]
    expected = [out / "benchmark" / "nmse_and_dominant_features.png",
                out / "traces_10deg.png"]
    if (ROOT / "scripts" / "calibrate_tactile.py").exists():
        expected.append(out / "calibration" / "calibration.png")
    else:
        assert "calibration figure skipped" in res.stdout
    assert sorted(figures) == sorted(expected)
    for f in figures:
        assert_image(f)
        assert str(f) in res.stdout
    assert "side_by_side_gif" in doc["figures_skipped"]
    for suffix in (".gif", ".mp4", ".png"):  # the video and its still: none in --quick
        assert not (out / f"side_by_side_10deg{suffix}").exists()


def test_missing_script_is_none_and_figures_can_be_turned_off(load_script):
    mod = load_script("run_pipeline")
    assert mod.load_script("no_such_script_here") is None
    args = mod.parse_args(["--quick", "--no-figures"])
    assert args.quick and args.no_figures
