"""`make demo` in miniature: ``asm-envs demo --quick`` (feedback_models.pipeline), end to end
on the real stack."""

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
        [sys.executable, "-m", "asm_envs", "demo", "--quick", "--out",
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

    # Figures: the NMSE figure, the 10 deg traces and the calibration figure; the GIF is
    # skipped in --quick. Every listed path is printed and valid.
    figures = [Path(f) for f in doc["figures"]]
    expected = [out / "benchmark" / "nmse_and_dominant_features.png",
                out / "traces_10deg.png", out / "calibration" / "calibration.png"]
    assert sorted(figures) == sorted(expected)
    assert "calibration figure skipped" not in res.stdout
    assert "calibration" not in doc["figures_skipped"]
    for f in figures:
        assert_image(f)
        assert str(f) in res.stdout
    assert "side_by_side_gif" in doc["figures_skipped"]
    for suffix in (".gif", ".mp4", ".png"):  # the video and its still: none in --quick
        assert not (out / f"side_by_side_10deg{suffix}").exists()


def test_a_failing_calibration_is_skipped_with_a_note(tmp_path, monkeypatch, capsys):
    from feedback_models import pipeline

    def broken(out, dataset):
        raise RuntimeError("no real trial here")

    monkeypatch.setattr(pipeline, "run_calibration", broken)
    fig, why = pipeline.calibration_figure(tmp_path / "cal", tmp_path / "dataset.h5")
    assert fig is None and "RuntimeError: no real trial here" in why
    assert "note: calibration figure skipped: run_calibration failed" in capsys.readouterr().out
    # a non-zero status, or no figure written, is skipped too
    calls = []
    monkeypatch.setattr(pipeline, "run_calibration",
                        lambda out, dataset: calls.append((out, dataset)) or 1)
    fig, why = pipeline.calibration_figure(tmp_path / "cal", tmp_path / "dataset.h5")
    assert fig is None and calls == [(tmp_path / "cal", tmp_path / "dataset.h5")]
    assert "returned 1 and wrote no" in why and why in capsys.readouterr().out
    monkeypatch.setattr(pipeline, "run_calibration", lambda out, dataset: 0)
    fig, why = pipeline.calibration_figure(tmp_path / "cal", tmp_path / "dataset.h5")
    assert fig is None and why.endswith(f"returned 0 and wrote no {tmp_path / 'cal'}"
                                        "/calibration.png")
    (tmp_path / "cal" / "calibration.png").write_bytes(PNG_MAGIC)
    assert pipeline.calibration_figure(tmp_path / "cal", tmp_path / "d.h5") == (
        tmp_path / "cal" / "calibration.png", None)


def test_figures_can_be_turned_off_and_need_no_viz_extra():
    from asm_envs.cli import pipeline as demo
    from asm_envs.cli import subcommand_parser
    from asm_envs.cli.registry import get_subcommand

    module, parser = subcommand_parser(get_subcommand("demo"))
    assert module is demo
    args = parser.parse_args(["--quick", "--no-figures"])
    assert args.quick and args.no_figures and args.out == Path("runs/pipeline")
    assert demo.needed_extras(args) == ("models",)
    assert demo.needed_extras(parser.parse_args([])) == ("models", "viz")


def test_bad_workers_is_a_usage_error(tmp_path, capsys):
    from asm_envs.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["demo", "--workers", "0", "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2 and "--workers must be >= 1" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
