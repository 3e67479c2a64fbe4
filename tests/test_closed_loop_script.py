"""scripts/evaluate_closed_loop.py end to end on a small, fast policy bundle."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401
from feedback_models.policy import CouplingPolicy

ROOT = Path(__file__).resolve().parents[1]


def test_evaluate_closed_loop_writes_tables_figures_and_latency(tmp_path, fitted_model):

    env = gym.make("asm_envs/TiltBoardScraping-v0")
    model = fitted_model()
    bundle = CouplingPolicy({2: model, 3: model}, env).save(tmp_path / "bundle")
    env.close()
    out = tmp_path / "eval"
    res = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "evaluate_closed_loop.py"), "--model",
         str(bundle), "--out", str(out), "--seeds", "1", "--trained-tilts", "10",
         "--unseen-tilts", "--workers", "1", "--no-video", "--no-progress"],
        cwd=ROOT, capture_output=True, text=True, env=dict(os.environ), timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    doc = json.loads((out / "results.json").read_text())
    summary = doc["summary"]
    assert set(summary) == {"nominal", "pmnn", "oracle"}
    # Physical sanity whatever the model: rigid nominal keeps the board's roll; the oracle
    # (privileged tilt) aligns the blade.
    assert abs(summary["nominal"]["10"]["misalignment_p3_mean_deg"] - 10.0) < 0.5
    assert summary["oracle"]["10"]["misalignment_p3_mean_deg"] < 0.2
    assert np.isfinite(doc["latency"]["median_us"]) and doc["latency"]["median_us"] > 0
    assert (out / "traces_10deg.png").stat().st_size > 10_000
    assert "| pmnn | 10 |" in (out / "table.md").read_text()


def test_side_by_side_video_takes_env_kwargs(tmp_path, fitted_model, load_script):
    import imageio.v2 as imageio

    env = gym.make("asm_envs/TiltBoardScraping-v0")
    try:
        env.reset(seed=0)
        env.unwrapped.sim.render(width=64, height=48)
    except Exception as exc:  # no GL context on this machine
        pytest.skip(f"offscreen rendering unavailable: {exc}")
    model = fitted_model()
    bundle = CouplingPolicy({2: model, 3: model}, env).save(tmp_path / "bundle")
    env.close()
    script = load_script("evaluate_closed_loop")
    path = script.side_by_side_video(bundle, tmp_path, tilt=5.0, every=200,
                                     env_kwargs={"width": 64, "height": 48})
    assert path == tmp_path / "side_by_side_5deg.gif"
    frames = imageio.mimread(path)
    assert len(frames) >= 5 and frames[0].shape[:2] == (48, 128)  # two 64 x 48 views


def test_bad_arguments_are_rejected(tmp_path):
    res = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "evaluate_closed_loop.py"), "--model",
         str(tmp_path / "missing")], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 2 and "no such file" in res.stderr
