"""Env rendering: ``rgb_array`` frames and the ``human`` window (under Xvfb), paint included.

``rgb_array`` tests skip only where no OpenGL context can be made (``gl_context``);
``human`` tests only where Xvfb cannot be started (``x_display``). Both fixtures are in
``conftest.py``.
"""

from __future__ import annotations

import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.envs import TiltBoardScrapingEnv

MAIN = "asm_envs/TiltBoardScraping-v2"
EPISODIC = "asm_envs/TiltBoardScrapingEpisodic-v2"


def _blue(img: np.ndarray) -> int:
    """Pixels of the blue paint colour."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((b > 120) & (b > r + 60) & (b > g + 30)))


def _window_pixels(env: TiltBoardScrapingEnv) -> np.ndarray:
    """What the ``human`` window shows (top row first)."""
    viewer = env._window.viewer
    viewer.make_context_current()
    buf = np.zeros((viewer.viewport.height, viewer.viewport.width, 3), np.uint8)
    mujoco.mjr_readPixels(buf, None, viewer.viewport, viewer.con)
    return np.flipud(buf)


def test_render_rgb_array(gl_context: None) -> None:
    e = gym.make(MAIN, render_mode="rgb_array", width=64, height=48)
    e.reset(seed=0)
    frame = e.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 10
    # the env's frame is the simulator's, remaining paint drawn
    np.testing.assert_array_equal(frame, e.unwrapped.sim.render(width=64, height=48))
    e.close()
    ep = gym.make(EPISODIC, render_mode="rgb_array", width=64, height=48)
    ep.reset(seed=0)
    assert ep.render().shape == (48, 64, 3)
    ep.close()


def test_render_without_a_mode_warns_and_returns_none() -> None:
    e = TiltBoardScrapingEnv()
    e.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert e.render() is None
    e.close()


def test_human_render_without_display_fails_clearly(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    e = TiltBoardScrapingEnv(render_mode="human")
    if sys.platform.startswith("linux"):
        with pytest.raises(RuntimeError, match="rgb_array"):
            e.reset(seed=0)
    e.close()


def test_human_window_shows_the_scene_and_the_paint(x_display: str) -> None:
    e = TiltBoardScrapingEnv(render_mode="human", width=640, height=480)
    e.reset(seed=0, options={"roll_deg": 0.0})  # opens the window and draws a frame
    viewer = e._window.viewer
    assert (viewer.viewport.width, viewer.viewport.height) == (640, 480)
    side = mujoco.mj_name2id(e.sim.model, mujoco.mjtObj.mjOBJ_CAMERA, "side")
    assert viewer.cam.type == mujoco.mjtCamera.mjCAMERA_FIXED and viewer.cam.fixedcamid == side
    for _ in range(3):
        e.step(np.zeros(1, np.float32))
    img = _window_pixels(e)
    assert img.std() > 10  # not a blank window
    assert _blue(img) > 200  # the paint layer is drawn (it is not part of the MuJoCo model)
    e.sim.paint.mask[:] = False  # all paint removed: the next frame shows none
    e.render()
    assert _blue(_window_pixels(e)) < 20
    e.close()
    assert e._window is None
    e.close()  # idempotent


def test_human_window_and_offscreen_frames_in_one_process(x_display: str,
                                                          gl_context: None) -> None:
    """A ``human`` window (GLX) and offscreen frames (MUJOCO_GL's context) take turns."""
    e = TiltBoardScrapingEnv(render_mode="human", width=160, height=120)
    e.reset(seed=0)
    first = e.sim.render(width=64, height=48)
    for _ in range(2):
        e.step(np.zeros(1, np.float32))
        frame = e.sim.render(width=64, height=48)
        assert frame.shape == (48, 64, 3) and frame.std() > 10
    assert first.std() > 10
    e.close()


def test_checker_renders_every_declared_mode(x_display: str, gl_context: None) -> None:
    """Gymnasium's checker makes the env in each of ``metadata["render_modes"]`` and renders."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e = gym.make(MAIN, render_mode="rgb_array", width=64, height=48)
        gym_check_env(e.unwrapped)
        e.close()
