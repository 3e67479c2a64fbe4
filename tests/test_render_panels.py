"""The env's render panels (issue 24): the tactile panel, its overlay strip, the contact view.

Each test checks what a frame *contains*: the electrode discs' colours follow a known
``dS`` at their centres, saturated electrodes are ringed, the labels are drawn, the contact
view's paint disappears over an oracle episode, and the ``human`` window shows the same
panels as ``rgb_array``. ``rgb_array`` tests skip only where no OpenGL context can be made
(``gl_context``), ``human`` tests only where Xvfb cannot be started (``x_display``); the
panel itself needs neither.
"""

from __future__ import annotations

import copy
import math
import re

import glfw
import gymnasium as gym
import mujoco
import numpy as np
import pytest

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.calibration.dataset_stats import SIM_CHANNEL_NAMES
from asm_envs.constants import ELECTRODES_PER_FINGER, N_TACTILE_CHANNELS
from asm_envs.envs import OraclePolicy, TiltBoardScrapingEnv
from asm_envs.envs.config import RENDER_PANELS
from asm_envs.envs.tactile_panel import (
    FINGER_LABELS,
    diverging_colors,
    draw_overlay_strip,
    draw_tactile_column,
    draw_tactile_panel,
    panel_layout,
    saturated_electrodes,
)
from asm_envs.errors import ConfigError
from asm_envs.sim.tactile import TactileConfig

MAIN = "asm_envs/TiltBoardScraping-v2"
EPISODIC = "asm_envs/TiltBoardScrapingEpisodic-v2"
W, H = 480, 360


def _blue(img: np.ndarray) -> int:
    """Pixels of the blue paint colour (as in test_envs_render.py)."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((b > 120) & (b > r + 60) & (b > g + 30)))


def _at(img: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The pixel whose area contains the point ``(x, y)`` [px]."""
    return img[int(math.floor(xy[1])), int(math.floor(xy[0]))].astype(int)


# ---------------------------------------------------------------------------- the panel
def test_electrode_colours_follow_a_known_ds() -> None:
    rng = np.random.default_rng(0)
    ds = rng.uniform(-300, 300, N_TACTILE_CHANNELS)
    ds[[0, 5, 19]] = (150.0, -150.0, 0.0)  # RF1 red, RF6 blue, LF1 white
    lay = panel_layout(W, H)
    bare = draw_tactile_panel(ds, width=W, height=H, labels=False)
    labelled = draw_tactile_panel(ds, width=W, height=H)
    assert bare.shape == (H, W, 3) and bare.dtype == np.uint8
    expect = diverging_colors(ds).astype(int)
    for ch in range(N_TACTILE_CHANNELS):
        centre = lay.centres[ch]
        # the centre of each disc is its colour, exactly (full coverage, no number)
        np.testing.assert_array_equal(_at(bare, centre), expect[ch], err_msg=f"channel {ch}")
        # with the numbers drawn, below the number inside the disc
        below = centre + (0.0, 0.75 * lay.radius)
        np.testing.assert_array_equal(_at(labelled, below), expect[ch], err_msg=f"ch {ch}")
    red, blue, white = (_at(bare, lay.centres[ch]) for ch in (0, 5, 19))
    assert red[0] > 150 and red[0] > red[2] + 80  # positive dS: red
    assert blue[2] > 150 and blue[2] > blue[0] + 80  # negative dS: blue
    assert (white == 255).all()  # zero: white
    # the scale saturates at +-vmax and is symmetric about white
    np.testing.assert_array_equal(diverging_colors([500.0, 200.0]),
                                  diverging_colors([200.0, 200.0]))
    np.testing.assert_array_equal(diverging_colors([0.0], vmax=7.0), [[255, 255, 255]])
    # a smaller vmax makes the same dS darker
    assert draw_tactile_panel(ds, width=W, height=H, vmax=50.0, labels=False)[
        int(lay.centres[0][1]), int(lay.centres[0][0])].sum() < red.sum()


def test_maps_are_labelled_lf_left_and_rf_right() -> None:
    ds = np.zeros(N_TACTILE_CHANNELS)
    lay = panel_layout(W, H)
    bare = draw_tactile_panel(ds, width=W, height=H, labels=False)
    labelled = draw_tactile_panel(ds, width=W, height=H)
    assert FINGER_LABELS == ("RF", "LF")
    # the labels' names match the calibration's channel names (finger 0 = RF)
    assert SIM_CHANNEL_NAMES[0].startswith("RF") and SIM_CHANNEL_NAMES[19].startswith("LF")
    for name in ("LF", "RF"):
        x0, y0, x1, y1 = lay.label_boxes[name]
        box = labelled[y0:y1, x0:x1].astype(int)
        assert (bare[y0:y1, x0:x1] == 255).all()  # blank without labels
        assert np.count_nonzero(box.sum(axis=2) < 200) > 30  # dark text where the label is
    lf = lay.label_boxes["LF"]
    rf = lay.label_boxes["RF"]
    assert lf[2] <= rf[0]  # LF left of RF
    rf_x = lay.centres[:ELECTRODES_PER_FINGER, 0]
    lf_x = lay.centres[ELECTRODES_PER_FINGER:, 0]
    assert lf_x.max() < lf[2] + 0.5 * (rf[0] - lf[2]) < rf_x.min()  # each map under its label
    assert lf_x.max() < rf_x.min()
    # the numbers and the colour bar's title are drawn only with labels
    assert np.abs(labelled.astype(int) - bare.astype(int)).sum() > 0
    # no disc overlaps another
    c = lay.centres
    gap = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
    gap[np.diag_indices(N_TACTILE_CHANNELS)] = np.inf
    assert gap.min() > 2.0 * (lay.radius + lay.ring)


def test_colour_bar_runs_from_red_to_blue_through_white() -> None:
    lay = panel_layout(W, H)
    img = draw_tactile_panel(np.zeros(N_TACTILE_CHANNELS), width=W, height=H)
    x0, y0, x1, y1 = lay.colorbar
    column = img[y0:y1, (x0 + x1) // 2].astype(int)
    top, mid, bottom = column[1], column[len(column) // 2], column[-2]
    assert top[0] > top[2] + 60 and bottom[2] > bottom[0] + 60
    assert mid.min() > 235


def test_saturated_electrodes_are_ringed() -> None:
    lay = panel_layout(W, H)
    sat = np.zeros(N_TACTILE_CHANNELS, dtype=bool)
    sat[[3, 25]] = True
    ds = np.full(N_TACTILE_CHANNELS, 40.0)
    img = draw_tactile_panel(ds, saturated=sat, width=W, height=H)
    plain = draw_tactile_panel(ds, width=W, height=H)
    on_ring = lay.radius + 0.5 * lay.ring
    for ch in range(N_TACTILE_CHANNELS):
        for angle in np.linspace(0.0, 2 * np.pi, 8, endpoint=False):
            p = lay.centres[ch] + on_ring * np.array([np.cos(angle), np.sin(angle)])
            if sat[ch]:
                assert _at(img, p).max() < 60, (ch, angle)  # black ring
            else:
                assert _at(img, p).min() > 100, (ch, angle)  # no ring: near the skin's
                np.testing.assert_array_equal(_at(img, p), _at(plain, p))


def test_saturation_comes_from_the_film_response_range() -> None:
    cfg = TactileConfig()
    rise, fall = cfg.response_range
    base = np.full(N_TACTILE_CHANNELS, 300.0)
    counts = base.copy()
    counts[0] = 300 + rise  # the film closed
    counts[1] = 300 - fall  # fully open
    counts[2] = 300 + 0.9 * rise  # below the 0.95 margin
    counts[3] = 300 + 0.96 * rise
    sat = saturated_electrodes(counts, base.reshape(2, 19))
    assert sat[[0, 1, 3]].all() and not sat[2] and not sat[4:].any()
    assert saturated_electrodes(counts, base, fraction=0.85)[2]
    adc = base.copy()
    adc[[5, 6]] = (0, 4095)  # the ADC's ends, whatever the baseline
    assert saturated_electrodes(adc, np.full(38, 2000.0), response_range=(5000.0, 5000.0))[
        [5, 6]].all()
    with pytest.raises(ConfigError, match=r"^fraction=0 is out of range"):
        saturated_electrodes(counts, base, fraction=0)
    with pytest.raises(ConfigError, match=r"^counts.shape=\(19,\) is out of range"):
        saturated_electrodes(counts[:19], base)


def test_overlay_strip_shows_the_numbers() -> None:
    kw = dict(primitive=2, phase=0.53, coupling_rad=12.3, misalignment_deg=-0.42,
              paint_removed=0.37, width=W, height=100)
    strip = draw_overlay_strip(**kw)
    assert strip.shape == (100, W, 3) and strip.dtype == np.uint8
    background = strip[0, 0].astype(int)
    assert np.count_nonzero(np.abs(strip.astype(int) - background).sum(axis=2) > 150) > 500
    # each number moves pixels: the text is drawn from the values
    for key, other in (("primitive", 3), ("coupling_rad", -4.0), ("misalignment_deg", 7.5),
                       ("phase", 0.1), ("coupling_rad", (0.1, 12.3, -1.0))):
        assert np.any(draw_overlay_strip(**{**kw, key: other}) != strip), key
    # the paint bar fills from the left in proportion to the paint removed
    none = draw_overlay_strip(**{**kw, "paint_removed": 0.0})
    full = draw_overlay_strip(**{**kw, "paint_removed": 1.0})
    bar = np.flatnonzero(np.any(none != full, axis=(0, 2)))
    half = draw_overlay_strip(**{**kw, "paint_removed": 0.5})
    filled = np.flatnonzero(np.any(half != none, axis=(0, 2)) & np.isin(np.arange(W), bar))
    assert bar.size > 0.3 * W and abs(filled.size / bar.size - 0.5) < 0.1
    # a diverged simulation's misalignment is drawn, not raised
    assert draw_overlay_strip(**{**kw, "misalignment_deg": float("nan")}).shape == strip.shape
    with pytest.raises(ConfigError, match=r"^primitive=4 is out of range"):
        draw_overlay_strip(**{**kw, "primitive": 4})


def test_tactile_column_stacks_the_panel_and_the_strip() -> None:
    ds = np.linspace(-100, 100, N_TACTILE_CHANNELS)
    kw = dict(primitive=1, phase=1.0, coupling_rad=0.0, misalignment_deg=3.0,
              paint_removed=0.0)
    col = draw_tactile_column(ds, width=W, height=H, strip_fraction=0.25, **kw)
    strip_h = round(0.25 * H)
    assert col.shape == (H, W, 3)
    np.testing.assert_array_equal(col[:H - strip_h], draw_tactile_panel(ds, width=W,
                                                                        height=H - strip_h))
    np.testing.assert_array_equal(col[H - strip_h:],
                                  draw_overlay_strip(width=W, height=strip_h, **kw))


def test_panel_inputs_are_checked() -> None:
    with pytest.raises(ConfigError, match=r"^ds.shape=\(37,\) is out of range"):
        draw_tactile_panel(np.zeros(37))
    with pytest.raises(ConfigError, match=r"^ds=.*finite values"):
        draw_tactile_panel(np.full(38, np.nan))
    with pytest.raises(ConfigError, match=r"^vmax=0 is out of range"):
        draw_tactile_panel(np.zeros(38), vmax=0)
    with pytest.raises(ConfigError, match=r"^width=10 is out of range"):
        draw_tactile_panel(np.zeros(38), width=10)


# ---------------------------------------------------------------------------- the env
FORMAT = re.compile(r"^render_panels=.+ is not supported; allowed: a non-empty tuple of "
                    r"distinct names from \('scene', 'contact', 'tactile'\)$")


@pytest.mark.parametrize("bad", ["scene", (), ("scene", "scene"), ("pixels",), (1,), None,
                                 ("scene", "tactile", "depth")])
def test_render_panels_are_checked(bad) -> None:
    with pytest.raises(ConfigError) as exc:
        TiltBoardScrapingEnv(render_panels=bad)
    assert FORMAT.match(str(exc.value)), str(exc.value)


def test_render_panels_default_and_size_checks() -> None:
    assert RENDER_PANELS == ("scene", "contact", "tactile")
    env = TiltBoardScrapingEnv()
    assert env.render_panels == ("scene",)
    env.close()
    env = TiltBoardScrapingEnv(render_panels=["tactile", "scene"])  # any sequence, kept
    assert env.render_panels == ("tactile", "scene")
    assert copy.deepcopy(env).render_panels == ("tactile", "scene")  # EzPickle keeps it
    env.close()
    with pytest.raises(ConfigError, match=r"^height=48 is out of range; allowed: integers "
                                          r"in \[96, 8192\] with 'tactile'"):
        TiltBoardScrapingEnv(render_panels=("tactile",), width=64, height=48)


def test_steps_do_no_panel_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a render call, stepping never draws, whatever the panels or the mode."""
    def boom(*_a, **_k):
        raise AssertionError("drew a panel in step()")

    for mode in (None, "rgb_array"):
        env = TiltBoardScrapingEnv(render_mode=mode, render_panels=RENDER_PANELS)
        monkeypatch.setattr(env, "_tactile_image", boom)
        monkeypatch.setattr(env, "_compose_frame", boom)
        monkeypatch.setattr(env.sim, "render", boom)
        env.reset(seed=0)
        for _ in range(5):
            env.step(np.zeros(1, np.float32))
        env.close()


def test_tactile_panel_shows_the_envs_ds_and_coupling() -> None:
    """The env's panel colours each electrode by the observation's dS [counts]."""
    env = TiltBoardScrapingEnv(render_panels=("tactile",), width=W, height=H,
                               episode_primitives=(2, 3))
    obs, _ = env.reset(seed=1, options={"roll_deg": 10.0})
    for _ in range(60):
        obs, *_ = env.step(np.array([0.3], np.float32))
    ds, p, _, prim = env.decode_observation(obs)
    assert prim == 2
    # the coupling term the DMPs run with is the action's
    np.testing.assert_allclose(env._applied_coupling()[4], 0.3 * env.orientation_scale,
                               rtol=1e-6)
    img = env._tactile_image(W, H)
    strip_h = round(0.25 * H)
    lay = panel_layout(W, H - strip_h)
    expect = diverging_colors(ds).astype(int)
    for ch in range(N_TACTILE_CHANNELS):
        below = lay.centres[ch] + (0.0, 0.75 * lay.radius)
        np.testing.assert_allclose(_at(img, below), expect[ch], atol=1, err_msg=f"ch {ch}")
    env.close()


def test_contact_view_paint_decreases_over_an_oracle_episode(gl_context: None) -> None:
    e = gym.make(MAIN, render_mode="rgb_array", render_panels=("contact",), width=240,
                 height=180)
    obs, _ = e.reset(seed=0, options={"roll_deg": 10.0})
    counts = [_blue(e.render())]
    policy = OraclePolicy(e)
    done, n, info = False, 0, {}
    while not done:
        obs, _, terminated, truncated, info = e.step(policy(obs))
        done = terminated or truncated
        n += 1
        if n % 100 == 0:
            counts.append(_blue(e.render()))
    counts.append(_blue(e.render()))
    assert info["paint_removed"] > 0.95
    assert counts[0] > 300  # the strip is in view at the start
    assert counts[-1] < 0.05 * counts[0]  # and gone at the end
    assert max(counts[len(counts) // 2:]) < counts[0]
    # the contact camera is its own view, not the scene camera's
    frame = e.render()
    assert not np.array_equal(frame, e.unwrapped.sim.render(camera="side", width=240,
                                                            height=180))
    e.close()


def test_rgb_array_composes_the_panels(gl_context: None) -> None:
    w, h = 160, 120
    e = gym.make(MAIN, render_mode="rgb_array", render_panels=("scene", "contact", "tactile"),
                 width=w, height=h)
    e.reset(seed=0, options={"roll_deg": 5.0})
    for _ in range(3):
        e.step(np.zeros(1, np.float32))
    env = e.unwrapped
    frame = e.render()
    assert frame.shape == (h, 3 * w, 3) and frame.dtype == np.uint8
    np.testing.assert_array_equal(frame[:, :w], env.sim.render(camera="side", width=w,
                                                               height=h))
    np.testing.assert_array_equal(frame[:, w:2 * w], env.sim.render(camera="contact", width=w,
                                                                    height=h))
    np.testing.assert_array_equal(frame[:, 2 * w:], env._tactile_image(w, h))
    assert _blue(frame[:, w:2 * w]) > 100  # the contact view shows the paint
    e.close()
    # the default stays the scene alone; the episodic env forwards the kwarg
    ep = gym.make(EPISODIC, render_mode="rgb_array", render_panels=("scene", "tactile"),
                  width=128, height=96)
    ep.reset(seed=0)
    assert ep.render().shape == (96, 256, 3)
    ep.close()


def _window_pixels(env: TiltBoardScrapingEnv) -> np.ndarray:
    """The whole ``human`` window (top row first)."""
    viewer = env._window.viewer
    viewer.make_context_current()
    buf = np.zeros((viewer.viewport.height, viewer.viewport.width, 3), np.uint8)
    mujoco.mjr_readPixels(buf, None, viewer.viewport, viewer.con)
    glfw.make_context_current(None)  # free the thread for the offscreen (EGL) context
    return np.flipud(buf)


def test_human_window_shows_the_same_panels(x_display: str, gl_context: None) -> None:
    w, h = 320, 240
    e = TiltBoardScrapingEnv(render_mode="human", render_panels=("scene", "contact", "tactile"),
                             width=w, height=h)
    e.reset(seed=0, options={"roll_deg": 10.0})
    viewer = e._window.viewer
    viewer._hide_menu = True  # the H key: at 240 px the menu covers the scene's paint
    for _ in range(3):
        e.step(np.zeros(1, np.float32))
    side = mujoco.mj_name2id(e.sim.model, mujoco.mjtObj.mjOBJ_CAMERA, "side")
    assert viewer.cam.type == mujoco.mjtCamera.mjCAMERA_FIXED and viewer.cam.fixedcamid == side
    img = _window_pixels(e)
    assert img.shape == (h, 3 * w, 3)
    scene, contact, tactile = img[:, :w], img[:, w:2 * w], img[:, 2 * w:]
    assert scene.std() > 10 and contact.std() > 10
    assert _blue(scene) > 100 and _blue(contact) > 100  # the paint, in both views
    # the tactile panel is the rgb_array one, pixel for pixel
    np.testing.assert_array_equal(tactile, e._tactile_image(w, h))
    # the contact view is the contact camera's (compare its offscreen frame loosely:
    # the window's and the offscreen renderer's rasterisation may differ at edges)
    offscreen = e.sim.render(camera="contact", width=w, height=h)
    assert np.abs(contact.astype(int) - offscreen.astype(int)).mean() < 12
    e.sim.paint.mask[:] = False  # all paint removed: the next frame shows none
    e.render()
    img = _window_pixels(e)
    assert _blue(img[:, :2 * w]) < 20
    e.close()
    assert e._window is None
    e.close()
