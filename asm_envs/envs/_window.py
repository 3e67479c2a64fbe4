"""The ``human`` window of the scraping env: MuJoCo's viewer with the env's panels beside it.

Gymnasium's :class:`~gymnasium.envs.mujoco.mujoco_rendering.WindowViewer` renders one
camera into the whole window and swaps the buffers in the same call, so nothing can be
drawn beside or over its frame from outside. :class:`PanelViewer` keeps everything of it
(the GLFW window, the MuJoCo context, the camera, the menu, the key and mouse callbacks)
and replaces only its :meth:`~PanelViewer.render`: the window is split into one part per
panel, the ``"scene"`` part renders the viewer's own (interactive) camera, the
``"contact"`` part the scene's fixed ``contact`` camera, both with ``mjr_render``, and the
``"tactile"`` part shows an RGB image with ``mjr_drawPixels``, MuJoCo's renderer call for
pixels. The loop around the drawing (pause, one step on the right arrow, the render-every-
frame switch) is the base class's (Gymnasium 1.x).

This module imports ``glfw`` and Gymnasium's viewer: the env imports it only when it opens
a ``human`` window.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import glfw
import mujoco
import numpy as np
import numpy.typing as npt
from gymnasium.envs.mujoco.mujoco_rendering import WindowViewer

__all__ = ["PanelViewer", "PanelWindow"]

#: Smallest part of the window a tactile image is drawn into [px] (the panel's minimum).
_MIN_TACTILE = (64, 96)


class PanelViewer(WindowViewer):
    """Gymnasium's GLFW viewer, drawing several panels side by side in its window.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The simulation.
    panels : sequence of {"scene", "contact", "tactile"}
        Panels, left to right.
    width, height : int
        Size of one panel [px]; the window is ``len(panels) * width`` wide. A resized
        window is split evenly.
    max_geom : int
        Size of the viewer's scene [geoms].
    contact_camera : int
        Id of the scene's ``contact`` camera.
    decorate : callable, optional
        ``decorate(scene)`` adds geoms to the ``mujoco.MjvScene`` after
        ``mjv_updateScene`` and before ``mjr_render`` (the env draws the paint with it).
    tactile : callable, optional
        ``tactile(width, height)`` returns the ``(height, width, 3)`` uint8 image of the
        ``"tactile"`` panel.

    Notes
    -----
    After each frame :attr:`viewport` spans the whole window, so reading it back
    (``mjr_readPixels``, or the T key's screenshot) gives every panel.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *, panels: Sequence[str],
                 width: int, height: int, max_geom: int, contact_camera: int,
                 decorate: Callable[[mujoco.MjvScene], object] | None = None,
                 tactile: Callable[[int, int], npt.NDArray[np.uint8]] | None = None) -> None:
        self.panels = tuple(panels)
        self._decorate = decorate
        self._tactile = tactile
        self._contact_cam = mujoco.MjvCamera()
        self._contact_cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._contact_cam.fixedcamid = int(contact_camera)
        super().__init__(model, data, width * len(self.panels), height, max_geom)

    def panel_rects(self) -> list[mujoco.MjrRect]:
        """The window's part of each panel (left to right), from its framebuffer size."""
        fw, fh = glfw.get_framebuffer_size(self.window)
        n = len(self.panels)
        return [mujoco.MjrRect(i * fw // n, 0, (i + 1) * fw // n - i * fw // n, fh)
                for i in range(n)]

    def render(self) -> None:
        """Draw one frame (or, while paused, until Space or the right arrow), as the base."""
        if self._paused:
            while self._paused:
                self._draw()
                if self._advance_by_one_step:
                    self._advance_by_one_step = False
                    break
        else:
            self._loop_count += self.model.opt.timestep / (self._time_per_render
                                                           * self._run_speed)
            if self._render_every_frame:
                self._loop_count = 1
            while self._loop_count > 0:
                self._draw()
                self._loop_count -= 1
        self._overlays.clear()
        self._markers.clear()

    def _draw(self) -> None:
        """Render every panel into its part of the window, then swap the buffers."""
        self._create_overlay()
        start = time.time()
        if self.window is None:
            return
        if glfw.window_should_close(self.window):
            glfw.destroy_window(self.window)
            self.window = None  # type: ignore[assignment]  # closed: later frames no-op
            return
        rects = self.panel_rects()
        for panel, rect in zip(self.panels, rects, strict=True):
            if panel == "tactile":
                self._draw_tactile(rect)
                continue
            cam = self.cam if panel == "scene" else self._contact_cam
            mujoco.mjv_updateScene(self.model, self.data, self.vopt, self.pert, cam,
                                   mujoco.mjtCatBit.mjCAT_ALL.value, self.scn)
            for marker in self._markers:
                self._add_marker_to_scene(marker)
            if self._decorate is not None:
                self._decorate(self.scn)
            mujoco.mjr_render(rect, self.scn, self.con)
            if panel == "scene" and not self._hide_menu:
                for gridpos, (t1, t2) in self._overlays.items():
                    mujoco.mjr_overlay(mujoco.mjtFontScale.mjFONTSCALE_150, gridpos, rect,
                                       t1, t2, self.con)
        fw, fh = glfw.get_framebuffer_size(self.window)
        self.viewport.left, self.viewport.bottom = 0, 0
        self.viewport.width, self.viewport.height = fw, fh
        glfw.swap_buffers(self.window)
        glfw.poll_events()
        self._time_per_render = 0.9 * self._time_per_render + 0.1 * (time.time() - start)

    def _draw_tactile(self, rect: mujoco.MjrRect) -> None:
        """The tactile image, drawn into ``rect`` (OpenGL's rows run bottom-up)."""
        if self._tactile is None or rect.width < _MIN_TACTILE[0] \
                or rect.height < _MIN_TACTILE[1]:
            return
        rgb = self._tactile(rect.width, rect.height)
        # a flat uint8 buffer of width * height * 3, bottom row first
        mujoco.mjr_drawPixels(np.ascontiguousarray(rgb[::-1]).reshape(-1), None, rect,
                              self.con)


class PanelWindow:
    """The env's ``human`` window: holds its :class:`PanelViewer` and draws frames.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The simulation.
    camera : int
        Fixed camera the ``"scene"`` panel starts at (Tab cycles the cameras).
    **viewer_kwargs
        The rest of :class:`PanelViewer`'s parameters.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *, camera: int,
                 **viewer_kwargs) -> None:
        #: The GLFW viewer (None once closed).
        self.viewer: PanelViewer | None = PanelViewer(model, data, **viewer_kwargs)
        self.viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.viewer.cam.fixedcamid = int(camera)

    def render(self) -> None:
        """Draw the current state into the window (its context made current first)."""
        if self.viewer is None:
            raise RuntimeError("the window is closed")
        self.viewer.make_context_current()
        self.viewer.render()

    def close(self) -> None:
        """Destroy the window and release GLFW (idempotent)."""
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None
