"""Offscreen rendering: frames show the board, the blade and the (removed) paint."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from asm_envs.demos import nominal_trajectory  # noqa: E402
from asm_envs.sim import ScrapingSim  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    s = ScrapingSim()
    try:
        s.reset(seed=0)
        s.render(width=64, height=48)
    except Exception as exc:  # no GL context on this machine
        pytest.skip(f"offscreen rendering unavailable: {exc}")
    yield s
    s.close()


def _blue(img: np.ndarray) -> int:
    """Pixels of the blue paint colour."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((b > 120) & (b > r + 60) & (b > g + 30)))


def test_render_shape_and_removed_paint_is_visible(sim: ScrapingSim) -> None:
    plan = nominal_trajectory(sim.geometry, sim.dt)
    sim.reset(roll_deg=0.0, seed=0)
    before = sim.render(camera="side", width=320, height=240)
    assert before.dtype == np.uint8 and before.shape == (240, 320, 3)
    assert before.std() > 10  # not a blank frame
    b1 = plan.boundaries[0]
    for k in range(plan.n_steps):
        sim.step(plan(k), force_control=k >= b1, roll_compliance=False)
    after = sim.render(camera="side", width=320, height=240)
    assert sim.paint_fraction > 0.9
    assert _blue(before) > 200
    assert _blue(after) < 0.2 * _blue(before)
