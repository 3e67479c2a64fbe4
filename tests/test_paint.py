"""Properties of the paint grid (asm_envs.sim.paint)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asm_envs.sim.paint import PaintGrid, edge_half_width

EDGE_W = 0.011
N_EDGE = 7


def edge_points(y: float, x_center: float = 0.0) -> np.ndarray:
    xs = x_center + (np.arange(N_EDGE) + 0.5 - N_EDGE / 2) * EDGE_W / N_EDGE
    return np.stack([xs, np.full(N_EDGE, y)], axis=1)


def test_a_full_stroke_with_a_flat_edge_removes_everything():
    grid = PaintGrid(width_m=EDGE_W, length_m=0.065, y_start_m=0.0)
    hw = edge_half_width(EDGE_W, N_EDGE)
    prev = None
    for y in np.arange(0.0, 0.065, 0.0002):
        pts = edge_points(y)
        grid.scrape(pts, np.ones(N_EDGE, bool), hw, prev)
        prev = pts
    assert grid.fraction_removed == 1.0


def test_unloaded_edge_removes_nothing():
    grid = PaintGrid(y_start_m=0.0)
    assert grid.scrape(edge_points(0.01), np.zeros(N_EDGE, bool), 0.001) == 0
    assert grid.fraction_removed == 0.0


def test_one_loaded_corner_clears_only_its_share_of_the_width():
    grid = PaintGrid(width_m=EDGE_W, length_m=0.01, y_start_m=0.0)
    hw = edge_half_width(EDGE_W, N_EDGE)
    loaded = np.zeros(N_EDGE, bool)
    loaded[-1] = True  # a rigid blade on a tilted board: only one corner touches
    prev = None
    for y in np.arange(0.0, 0.01, 0.0002):
        pts = edge_points(y)
        grid.scrape(pts, loaded, hw, prev)
        prev = pts
    cleared_cols = np.flatnonzero(~grid.mask.all(axis=0))
    # The last edge point stands for x in [3.93, 5.5] mm: only cells centred there go.
    xs, _ = grid.cell_centers()
    pts_x = edge_points(0.0)[-1, 0]
    expected = np.flatnonzero(np.abs(xs - pts_x) <= hw)
    np.testing.assert_array_equal(cleared_cols, expected)
    assert grid.fraction_removed == pytest.approx(len(expected) / grid.n_across)


def test_sweep_fills_the_gap_of_a_large_step():
    grid = PaintGrid(width_m=EDGE_W, length_m=0.03, y_start_m=0.0)
    hw = edge_half_width(EDGE_W, N_EDGE)
    a, b = edge_points(0.0025), edge_points(0.0125)
    grid.scrape(b, np.ones(N_EDGE, bool), hw, prev_points_xy=a)
    rows = np.flatnonzero(~grid.mask.all(axis=1))
    np.testing.assert_array_equal(rows, np.arange(2, 13))
    no_sweep = PaintGrid(width_m=EDGE_W, length_m=0.03, y_start_m=0.0)
    no_sweep.scrape(b, np.ones(N_EDGE, bool), hw)
    assert np.flatnonzero(~no_sweep.mask.all(axis=1)).tolist() == [12]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-0.01, 0.01), st.floats(-0.05, 0.05), st.integers(0, 2**N_EDGE - 1)
        ),
        min_size=1,
        max_size=20,
    )
)
def test_removal_is_monotone_and_counts_add_up(strokes):
    grid = PaintGrid()
    removed_total = 0
    last = 0.0
    for x, y, bits in strokes:
        loaded = np.array([(bits >> i) & 1 for i in range(N_EDGE)], dtype=bool)
        removed_total += grid.scrape(edge_points(y, x), loaded, 0.0008)
        assert grid.fraction_removed >= last
        last = grid.fraction_removed
    assert removed_total == grid.n_cells - int(grid.mask.sum())


def test_scene_boxes_cover_exactly_the_remaining_paint():
    grid = PaintGrid(width_m=EDGE_W, length_m=0.02, y_start_m=0.0)
    rng = np.random.default_rng(0)
    grid.mask[:] = rng.random(grid.mask.shape) > 0.4
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    scene = mujoco.MjvScene(model, maxgeom=2000)
    rot = np.eye(3)
    n = grid.add_to_scene(scene, np.zeros(3), rot)
    assert n == scene.ngeom > 0
    area = sum(4 * scene.geoms[i].size[0] * scene.geoms[i].size[1] for i in range(n))
    assert area == pytest.approx(grid.mask.sum() * grid.cell_m**2)
    # Boxes sit on the board surface (z from 0 to the paint thickness).
    zs = np.array([scene.geoms[i].pos[2] for i in range(n)])
    np.testing.assert_allclose(zs, 0.5 * grid.thickness_m)


def test_bad_grid_parameters_are_rejected():
    with pytest.raises(ValueError, match="cell_m"):
        PaintGrid(cell_m=0.0)
    with pytest.raises(ValueError, match="points_xy"):
        PaintGrid().scrape(np.zeros((3, 3)), np.ones(3, bool), 0.001)
