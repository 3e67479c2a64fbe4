"""Paint layer on the board: a grid of cells along the scraping path.

A cell is removed where a loaded point of the blade edge passes over it. The grid lives in
the board frame (x across the path, y along it, z the board normal), so it tilts with the
board and the metrics need no knowledge of the tilt.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from asm_envs._checks import require
from asm_envs.sim import _kernel

_PAINT_RGBA = np.array([0.15, 0.35, 0.85, 1.0], dtype=np.float32)
#: Emission of the paint boxes (MuJoCo's ``mjvGeom.emission``, a fraction of the colour).
#: The hand's shadow falls on the path; without it the paint there turns navy on grey and
#: its removal is hard to see. Rendering only: paint has no physics.
_PAINT_EMISSION = 0.4
_IDENTITY_MAT = np.eye(3).ravel()


class PaintGrid:
    """Cells of paint along the scraping path, in the board frame.

    Parameters
    ----------
    width_m : float
        Width of the painted strip across the path (board x) [m]; defaults to the 11 mm
        blade edge.
    length_m : float
        Length of the strip along the path (board y) [m].
    cell_m : float
        Edge length of one square cell [m].
    x_center_m : float
        Board-frame x of the strip's centre line [m].
    y_start_m : float
        Board-frame y where the strip starts [m]; it runs toward +y.
    thickness_m : float
        Visual thickness of the paint [m] (rendering only; paint has no physics).
    compiled : bool, optional
        Run :meth:`scrape`'s loop in the numba kernel of :mod:`asm_envs.sim._kernel` (the
        same cells removed); default: when numba is importable and
        ``ASM_ENVS_DMP_NUMBA`` is not ``"0"``.
    """

    def __init__(
        self,
        width_m: float = 0.011,
        length_m: float = 0.075,
        cell_m: float = 0.001,
        x_center_m: float = 0.0,
        y_start_m: float = -0.0375,
        thickness_m: float = 0.0003,
        *,
        compiled: bool | None = None,
    ) -> None:
        if compiled is None:
            compiled = _kernel.enabled()
        elif compiled and not _kernel.enabled():
            raise ValueError("compiled=True needs numba (and ASM_ENVS_DMP_NUMBA != '0')")
        #: True when :meth:`scrape` runs in the numba kernel, else in Python.
        self.compiled = bool(compiled)
        for name, value in (("width_m", width_m), ("length_m", length_m), ("cell_m", cell_m)):
            require(name, value, value > 0, "> 0")
        require("cell_m", cell_m, cell_m <= min(width_m, length_m), "<= min(width, length)")
        self.cell_m = cell_m
        self.n_across = max(1, round(width_m / cell_m))
        self.n_along = max(1, round(length_m / cell_m))
        self.width_m = self.n_across * cell_m
        self.length_m = self.n_along * cell_m
        self.x0 = x_center_m - 0.5 * self.width_m
        self.y0 = y_start_m
        self.thickness_m = thickness_m
        # mask[i_along, i_across] is True where paint remains.
        self.mask = np.ones((self.n_along, self.n_across), dtype=bool)

    def reset(self) -> None:
        """Repaint every cell."""
        self.mask[:] = True

    @property
    def n_cells(self) -> int:
        """Total number of cells."""
        return self.mask.size

    @property
    def fraction_removed(self) -> float:
        """Fraction of the path's paint removed so far, in [0, 1]."""
        return 1.0 - float(np.count_nonzero(self.mask)) / self.mask.size

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """Board-frame x centres (n_across,) and y centres (n_along,) of the cells [m]."""
        xs = self.x0 + (np.arange(self.n_across) + 0.5) * self.cell_m
        ys = self.y0 + (np.arange(self.n_along) + 0.5) * self.cell_m
        return xs, ys

    def scrape(
        self,
        points_xy: np.ndarray,
        loaded: np.ndarray,
        half_width_m: float,
        prev_points_xy: np.ndarray | None = None,
    ) -> int:
        """Remove the cells under the loaded points of the blade edge.

        Each loaded point clears the cells whose centres lie within ``half_width_m`` of it
        across the path and inside the cell it occupies along the path. With
        ``prev_points_xy`` (the same points one step earlier) it clears the whole swept
        interval along y, so a fast stroke leaves no gaps between control steps.

        Parameters
        ----------
        points_xy : ndarray, shape (n, 2)
            Board-frame (x, y) of the edge contact points [m].
        loaded : ndarray of bool, shape (n,)
            Which points press on the board.
        half_width_m : float
            Half of the edge length each point stands for [m] (edge width / n / 2).
        prev_points_xy : ndarray, shape (n, 2), optional
            The same points at the previous step [m].

        Returns
        -------
        int
            Number of cells newly removed.
        """
        points_xy = np.asarray(points_xy, dtype=np.float64)
        loaded = np.asarray(loaded, dtype=bool)
        if points_xy.ndim != 2 or points_xy.shape[1] != 2 or loaded.shape != points_xy.shape[:1]:
            raise ValueError(
                f"points_xy {points_xy.shape} and loaded {loaded.shape} must be (n, 2) and (n,)"
            )
        if not np.any(loaded):
            return 0
        if self.compiled:
            prev_arr = (np.ascontiguousarray(prev_points_xy, dtype=np.float64)
                        if prev_points_xy is not None else points_xy)
            if prev_arr.shape != points_xy.shape:
                raise ValueError(f"prev_points_xy {prev_arr.shape} must be {points_xy.shape}")
            removed = _kernel.paint_scrape(self.mask, np.ascontiguousarray(points_xy),
                                           prev_arr, np.ascontiguousarray(loaded),
                                           float(half_width_m), self.x0, self.y0,
                                           1.0 / self.cell_m)
            if removed >= 0:
                return int(removed)
            # a non-finite loaded point: the Python path below raises, as it always has
        pts = points_xy[loaded].tolist()
        prev = (
            np.asarray(prev_points_xy, dtype=np.float64)[loaded].tolist()
            if prev_points_xy is not None
            else pts
        )
        inv = 1.0 / self.cell_m
        n_across, n_along = self.n_across, self.n_along
        before = int(np.count_nonzero(self.mask))
        # A handful of edge points per call: plain floats beat a dozen tiny numpy ops here.
        for (px, py), (_, qy) in zip(pts, prev, strict=True):
            # Cells whose centre is within half_width in x: |x0 + (c + 0.5) cell - px| <= hw.
            b0 = max(0, math.ceil((px - half_width_m - self.x0) * inv - 0.5))
            b1 = min(n_across - 1, math.floor((px + half_width_m - self.x0) * inv - 0.5))
            a0 = max(0, math.floor((min(py, qy) - self.y0) * inv))
            a1 = min(n_along - 1, math.floor((max(py, qy) - self.y0) * inv))
            if a1 >= a0 and b1 >= b0:
                self.mask[a0 : a1 + 1, b0 : b1 + 1] = False
        return before - int(np.count_nonzero(self.mask))

    def add_to_scene(
        self, scene: mujoco.MjvScene, board_pos: np.ndarray, board_mat: np.ndarray
    ) -> int:
        """Draw the remaining paint as visual-only boxes into a scene.

        Call after ``renderer.update_scene(...)`` and before ``renderer.render()``. Runs of
        adjacent remaining cells in a row are merged into one box, so the cost stays small.

        Parameters
        ----------
        scene : mujoco.MjvScene
            The scene to add geoms to (e.g. ``renderer.scene``).
        board_pos : ndarray, shape (3,)
            World position of the board frame's origin, on the painted surface [m].
        board_mat : ndarray, shape (9,) or (3, 3)
            World rotation matrix of the board frame.

        Returns
        -------
        int
            Number of geoms added (stops early when the scene is full).
        """
        rot = np.asarray(board_mat, dtype=np.float64).reshape(3, 3)
        pos0 = np.asarray(board_pos, dtype=np.float64)
        mat = rot.ravel()
        half_t = 0.5 * self.thickness_m
        added = 0
        padded = np.zeros(self.n_across + 2, dtype=np.int8)
        for i in range(self.n_along):
            padded[1:-1] = self.mask[i]
            edges = np.flatnonzero(np.diff(padded))
            y = self.y0 + (i + 0.5) * self.cell_m
            for start, stop in zip(edges[::2], edges[1::2], strict=True):
                if scene.ngeom >= scene.maxgeom:
                    return added
                x = self.x0 + 0.5 * (start + stop) * self.cell_m
                size = np.array([0.5 * (stop - start) * self.cell_m, 0.5 * self.cell_m, half_t])
                pos = pos0 + rot @ np.array([x, y, half_t])
                geom = scene.geoms[scene.ngeom]
                mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_BOX, size, pos, mat, _PAINT_RGBA)
                geom.emission = _PAINT_EMISSION
                scene.ngeom += 1
                added += 1
        return added


def edge_half_width(edge_width_m: float, n_points: int) -> float:
    """Half of the edge length that each of ``n_points`` evenly spaced points stands for [m]."""
    require("n_points", n_points, n_points >= 1, ">= 1")
    return 0.5 * edge_width_m / n_points


__all__ = ["PaintGrid", "edge_half_width"]
