"""``asm-envs closed-loop`` (feedback_models.closed_loop_run) end to end on a small, fast
policy bundle, and its side-by-side video (feedback_models.closed_loop_video)."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401
from asm_envs.cli import closed_loop as closed_loop_cli
from asm_envs.cli import main
from feedback_models import closed_loop_run
from feedback_models import closed_loop_video as video
from feedback_models.policy import CouplingPolicy

ROOT = Path(__file__).resolve().parents[1]


def test_evaluate_closed_loop_writes_tables_figures_and_latency(tmp_path, fitted_model):

    env = gym.make("asm_envs/TiltBoardScraping-v2")
    model = fitted_model()
    bundle = CouplingPolicy({2: model, 3: model}, env).save(tmp_path / "bundle")
    env.close()
    out = tmp_path / "eval"
    res = subprocess.run(
        [sys.executable, "-m", "asm_envs", "closed-loop", "--model",
         str(bundle), "--out", str(out), "--seeds", "1", "--trained-tilts", "10",
         "--unseen-tilts", "--workers", "1", "--no-video", "--no-progress"],
        cwd=ROOT, capture_output=True, text=True, env=dict(os.environ), timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    doc = json.loads((out / "results.json").read_text())
    assert doc["command"] == (f"asm-envs closed-loop --model {bundle} --out {out} --seeds 1 "
                              "--trained-tilts 10.0 --unseen-tilts --workers 1 --no-video "
                              "--no-progress")
    assert doc["figures"] == [str(out / "traces_10deg.png")] and doc["video"] is None
    summary = doc["summary"]
    assert set(summary) == {"nominal", "pmnn", "oracle"}
    # Physical sanity whatever the model: rigid nominal keeps the board's roll; the oracle
    # (privileged tilt) aligns the blade.
    assert abs(summary["nominal"]["10"]["misalignment_p3_mean_deg"] - 10.0) < 0.5
    assert summary["oracle"]["10"]["misalignment_p3_mean_deg"] < 0.2
    assert np.isfinite(doc["latency"]["median_us"]) and doc["latency"]["median_us"] > 0
    assert (out / "traces_10deg.png").stat().st_size > 10_000
    assert "| pmnn | 10 |" in (out / "table.md").read_text()


def _blue(img: np.ndarray) -> int:
    """Pixels of the blue paint colour (as in test_render_panels.py)."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((b > 120) & (b > r + 60) & (b > g + 30)))


def _gif_frames(path: Path) -> list[np.ndarray]:
    """The decoded RGB frames of a GIF."""
    from PIL import Image

    frames = []
    with Image.open(path) as im:
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")))
    return frames


def test_side_by_side_video_labels_three_columns(tmp_path, fitted_model, gl_context):
    # The video of make demo (issue 24): nominal, PMNN-adapted and oracle side by side at
    # the default size, each column a title bar over the contact view and tactile panel.
    from asm_envs.envs import side_by_side as sbs

    env = gym.make("asm_envs/TiltBoardScraping-v2")
    model = fitted_model()
    bundle = CouplingPolicy({2: model, 3: model}, env).save(tmp_path / "bundle")
    env.close()
    # every 200th step: a handful of frames of full episodes, at 40x real time
    files = video.side_by_side_video(bundle, tmp_path, tilt=10.0, every=200)
    assert files.gif == tmp_path / "side_by_side_10deg.gif"
    assert files.timing.startswith("40x real time: every 200th step of the 100 Hz env")
    frames = _gif_frames(files.gif)
    assert len(frames) == files.frames and files.frames >= 5  # ~985 steps: 0, 200, ..., end
    th, ch = sbs.TITLE_HEIGHT, sbs.CAPTION_HEIGHT
    height, width = frames[0].shape[:2]
    assert width >= 960 and width == 3 * 400
    assert height == th + 2 * 300 + ch  # contact view above the tactile panel
    titles = [c[1] for c in video.VIDEO_COLUMNS]
    assert titles == ["nominal", "PMNN-adapted", "oracle"]
    last = frames[-1].astype(int)
    for k, (_, title, subtitle, accent) in enumerate(video.VIDEO_COLUMNS):
        bar = last[:th, 400 * k + 1:400 * (k + 1) - 1]
        own = sbs.title_bar(title, 400, th, subtitle=subtitle, accent=accent)[:, 1:-1]
        others = [sbs.title_bar(t, 400, th, subtitle=s, accent=a)[:, 1:-1]
                  for j, (_, t, s, a) in enumerate(video.VIDEO_COLUMNS) if j != k]
        # labelled (not a blank bar of its background colour, the corner's), and with its
        # own label: nearer its bar than the other columns' bars
        assert np.abs(bar[6:] - bar[-1, 0]).mean() > 3.0  # below the accent stripe
        err = np.abs(bar - own).mean()
        assert err < 2.0 and all(err < np.abs(bar - o).mean() for o in others)
    # the frames move; the oracle scrapes the paint off, the nominal plan leaves a stripe
    assert any((f != frames[0]).any() for f in frames[1:])
    contact = slice(th, th + 300)
    first, end = frames[0][contact], frames[-1][contact]
    assert _blue(end[:, 800:]) < 0.2 * _blue(first[:, 800:])
    assert _blue(end[:, :400]) > _blue(end[:, 800:])
    if importlib.util.find_spec("imageio_ffmpeg") is not None:
        import imageio.v2 as imageio

        assert files.mp4 == tmp_path / "side_by_side_10deg.mp4"
        with imageio.get_reader(files.mp4) as reader:
            assert reader.get_data(0).shape == (height, width, 3)
            assert reader.count_frames() >= files.frames
    else:
        assert files.mp4 is None and "imageio-ffmpeg" in files.mp4_skipped
    assert files.still == tmp_path / "side_by_side_10deg.png" and files.still.stat().st_size


def test_side_by_side_video_takes_env_kwargs(tmp_path, fitted_model, gl_context):
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    model = fitted_model()
    bundle = CouplingPolicy({2: model, 3: model}, env).save(tmp_path / "bundle")
    env.close()
    # the smallest panels the tactile panel fits; the scene in place of the contact view
    files = video.side_by_side_video(bundle, tmp_path, tilt=5.0, every=300, mp4=False,
                                      still_at=None,
                                      env_kwargs={"width": 96, "height": 96,
                                                  "render_panels": ("scene", "tactile")})
    assert files.paths == [tmp_path / "side_by_side_5deg.gif"]
    frames = _gif_frames(files.gif)
    assert len(frames) >= 4 and frames[0].shape[:2] == (48 + 2 * 96 + 24, 3 * 96)
    with pytest.raises(ValueError, match="still_at"):
        video.side_by_side_video(bundle, tmp_path, still_at=2.0)


def test_bad_arguments_are_rejected(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "asm_envs", "closed-loop", "--model",
         str(tmp_path / "missing")], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 2 and "no such file" in res.stderr


@pytest.mark.parametrize(("args", "message"), [
    (["--seeds", "0"], "--seeds and --workers must be >= 1"),
    (["--workers", "0"], "--seeds and --workers must be >= 1"),
    (["--unseen-tilts", "25"], "tilts [25.0] outside the tilt stage's range [-20, 20] deg"),
])
def test_bad_values_are_usage_errors(args, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["closed-loop", "--model", str(tmp_path), "--out", str(tmp_path / "out"), *args])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_default_tilts_are_the_library_defaults():
    assert tuple(closed_loop_cli.TRAINED) == closed_loop_run.TRAINED_TILTS
    assert tuple(closed_loop_cli.UNSEEN) == closed_loop_run.UNSEEN_TILTS
