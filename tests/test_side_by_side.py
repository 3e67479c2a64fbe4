"""The side-by-side video's frames and files (issue 24, item 5), without rendering.

:mod:`asm_envs.envs.side_by_side` composes labelled columns and writes them as GIF, MP4 and
PNG. These tests check what the files contain: the GIF decodes to the frames it was given
(within its palette), its timing is the stated one, a column is labelled with its own
title, an episode that ends first holds its last frame, and the MP4 has every frame (when
imageio-ffmpeg is installed). The end-to-end video of the three policies is tested in
``tests/test_closed_loop_script.py``.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from PIL import Image

from asm_envs.envs import side_by_side as sbs
from asm_envs.errors import ConfigError

HAS_FFMPEG = importlib.util.find_spec("imageio_ffmpeg") is not None


def _frames(n: int, h: int = 40, w: int = 60) -> list[np.ndarray]:
    """``n`` frames: a fixed background with a square that moves and changes colour."""
    out = []
    for k in range(n):
        f = np.full((h, w, 3), (240, 240, 235), np.uint8)
        f[5:15, 2 + 4 * k:12 + 4 * k] = (20 * k % 256, 90, 200)
        out.append(f)
    return out


def _decode_gif(path) -> tuple[list[np.ndarray], list[int]]:
    """The GIF's frames as RGB and their durations [ms]."""
    frames, durations = [], []
    with Image.open(path) as im:
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
            frames.append(np.asarray(im.convert("RGB")))
    return frames, durations


def test_playback_speed_and_timing_text() -> None:
    # the env runs at 100 Hz: every 5th step at 20 fps is real time
    assert sbs.playback_speed(5, 20.0, 100.0) == pytest.approx(1.0)
    assert sbs.timing_text(5, 20, 100.0) == \
        "real time: every 5th step of the 100 Hz env at 20 fps"
    assert sbs.timing_text(10, 20, 100.0).startswith("2x real time: every 10th step")
    assert sbs.speed_text(0.5) == "0.5x real time"
    with pytest.raises(ConfigError, match="every"):
        sbs.playback_speed(0, 20.0, 100.0)


def test_stack_panels_restacks_side_by_side_panels() -> None:
    left = np.zeros((4, 3, 3), np.uint8)
    right = np.full((4, 3, 3), 255, np.uint8)
    out = sbs.stack_panels(np.concatenate([left, right], axis=1), 2)
    assert out.shape == (8, 3, 3)
    assert (out[:4] == 0).all() and (out[4:] == 255).all()
    with pytest.raises(ConfigError, match="frame.shape"):
        sbs.stack_panels(np.zeros((4, 5, 3), np.uint8), 2)


def test_pad_episodes_holds_the_last_frame_of_a_short_episode() -> None:
    assert sbs.pad_episodes([3, 1, 2]) == [[0, 1, 2], [0, 0, 0], [0, 1, 1]]


def test_frame_store_round_trips_frames() -> None:
    store = sbs.FrameStore()
    frames = _frames(3)
    for f in frames:
        store.append(f)
    assert len(store) == 3
    assert all((store[k] == frames[k]).all() for k in range(3))
    assert store.nbytes < sum(f.nbytes for f in frames)


def test_each_column_is_labelled_with_its_own_title() -> None:
    cols = [np.full((50, 200, 3), 255, np.uint8) for _ in range(3)]
    titles = ["nominal", "PMNN-adapted", "oracle"]
    frame = sbs.compose_side_by_side(cols, titles, subtitles=["a", "b", "c"],
                                     accents=[(44, 160, 44), (214, 39, 40), None],
                                     caption="a caption")
    th, ch = sbs.TITLE_HEIGHT, sbs.CAPTION_HEIGHT
    assert frame.shape == (th + 50 + ch, 600, 3)
    for k, title in enumerate(titles):
        bar = frame[:th, 200 * k + 1:200 * (k + 1) - 1].astype(int)  # inside the separators
        own = sbs.title_bar(title, 200, th, subtitle="abc"[k],
                            accent=[(44, 160, 44), (214, 39, 40), None][k])[:, 1:-1]
        assert (bar == own).all()
        # not a blank bar: there is a label below the accent stripe
        assert np.abs(bar[6:] - bar[-1, 0]).mean() > 3.0
    # the accent stripe is the policy's colour
    assert tuple(frame[0, 100]) == (44, 160, 44) and tuple(frame[0, 300]) == (214, 39, 40)
    # a caption is drawn: dark text on the light bar
    assert frame[-ch:].min() < 120
    with pytest.raises(ConfigError, match="titles"):
        sbs.compose_side_by_side(cols, titles[:2])


def test_gif_decodes_to_its_frames_at_the_stated_timing(tmp_path) -> None:
    frames = _frames(8)
    path = sbs.write_gif(frames, tmp_path / "v.gif", fps=20.0, hold_last_s=1.0)
    got, durations = _decode_gif(path)
    assert len(got) == len(frames)
    # inter-frame transparency reconstructs every frame (these have few colours: exactly)
    for g, f in zip(got, frames, strict=True):
        assert np.abs(g.astype(int) - f).max() <= 2
    # 20 fps: 50 ms a frame; the last one held 1 s more
    assert durations[:-1] == [50] * 7 and durations[-1] == 1050


def test_gif_of_a_gradient_stays_close_to_its_frames(tmp_path) -> None:
    # many colours (a smooth ramp that shifts): the one palette still follows them closely
    ramp = np.linspace(0, 255, 120)
    frames = [np.stack([np.tile(np.roll(ramp, 7 * k), (30, 1))] * 2
                       + [np.full((30, 120), 128.0)], axis=-1).astype(np.uint8)
              for k in range(5)]
    got, _ = _decode_gif(sbs.write_gif(frames, tmp_path / "g.gif", fps=10.0))
    for g, f in zip(got, frames, strict=True):
        assert np.abs(g.astype(int) - f).mean() < 3.0


@pytest.mark.skipif(not HAS_FFMPEG, reason="imageio-ffmpeg is not installed")
def test_mp4_has_every_frame_and_the_held_end(tmp_path) -> None:
    import imageio.v2 as imageio

    frames = _frames(6, h=41, w=61)  # odd sizes: padded to even for yuv420p
    path = sbs.write_mp4(frames, tmp_path / "v.mp4", fps=20.0, hold_last_s=0.5)
    with imageio.get_reader(path) as reader:
        assert reader.get_meta_data()["fps"] == pytest.approx(20.0)
        n = reader.count_frames()
        first = reader.get_data(0)
    assert n == 6 + 10
    assert first.shape == (42, 62, 3)
    assert np.abs(first[:41, :61].astype(int) - frames[0]).mean() < 8.0


def test_write_side_by_side_writes_gif_mp4_and_png(tmp_path) -> None:
    episodes = []
    for n in (4, 2, 3):  # the second episode ends first and holds its last frame
        store = sbs.FrameStore()
        for f in _frames(n, h=60, w=120):
            store.append(f)
        episodes.append(store)
    files = sbs.write_side_by_side(episodes, tmp_path / "sbs", titles=["a", "b", "c"],
                                   caption="c", fps=20.0, timing="real time", still_at=1.0)
    assert files.gif == tmp_path / "sbs.gif" and files.frames == 4
    assert files.still == tmp_path / "sbs.png"
    gif, _ = _decode_gif(files.gif)
    assert len(gif) == 4 and gif[0].shape == (sbs.TITLE_HEIGHT + 60 + sbs.CAPTION_HEIGHT, 360, 3)
    top = slice(sbs.TITLE_HEIGHT, sbs.TITLE_HEIGHT + 60)
    assert (gif[3][top, 120:240] == gif[1][top, 120:240]).all()  # held
    assert not (gif[3][top, :120] == gif[2][top, :120]).all()  # played on
    png = np.asarray(Image.open(files.still).convert("RGB"))
    assert png.shape == gif[-1].shape and np.abs(png.astype(int) - gif[-1]).mean() < 2.0
    if HAS_FFMPEG:
        assert files.mp4 == tmp_path / "sbs.mp4" and files.mp4.stat().st_size > 0
        assert files.paths == [files.gif, files.mp4, files.still]
    else:
        assert files.mp4 is None and "imageio-ffmpeg" in files.mp4_skipped
    text = files.describe()
    assert str(files.gif) in text and "real time" in text
    no_mp4 = sbs.write_side_by_side(episodes, tmp_path / "b", titles=["a", "b", "c"],
                                    fps=20.0, timing="real time", mp4=False, still_at=None)
    assert no_mp4.paths == [tmp_path / "b.gif"] and no_mp4.mp4_skipped == "not asked for"
