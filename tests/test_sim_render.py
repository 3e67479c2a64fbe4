"""Offscreen rendering: frames show the board, the blade and the (removed) paint.

Skipped only where no OpenGL context can be made (the ``gl_context`` fixture of
``conftest.py``); any error after that fails.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from asm_envs.demos import nominal_trajectory
from asm_envs.sim import ScrapingSim


@pytest.fixture(scope="module")
def sim(gl_context: None) -> Iterator[ScrapingSim]:
    s = ScrapingSim()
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


def test_render_sizes_cameras_and_close(sim: ScrapingSim) -> None:
    sim.reset(roll_deg=5.0, seed=1)
    side = sim.render(camera="side", width=64, height=48)
    front = sim.render(camera="front", width=80, height=60)  # a new size rebuilds the renderer
    assert side.shape == (48, 64, 3) and front.shape == (60, 80, 3)
    assert side.std() > 10 and front.std() > 10
    np.testing.assert_array_equal(sim.render(camera="side", width=64, height=48), side)
    sim.close()
    sim.close()  # idempotent
    np.testing.assert_array_equal(sim.render(camera="side", width=64, height=48), side)
