"""Rendering of the scraping env: ``rgb_array`` frames and the ``human`` window.

:class:`PanelRendering` is the env's rendering half (a mixin of
:class:`~asm_envs.envs.scraping.TiltBoardScrapingEnv`): it composes the ``render_panels``
(the ``camera`` view, the ``contact`` camera, the tactile panel) side by side, offscreen
through :meth:`asm_envs.sim.ScrapingSim.render` or in one GLFW window
(:class:`asm_envs.envs._window.PanelWindow`). It reads the env's simulator, task and
stepper, and changes nothing they compute.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, TypeAlias

import gymnasium as gym
import mujoco
import numpy as np
import numpy.typing as npt

from asm_envs._checks import check_int, require
from asm_envs.envs.config import check_choice, check_render_panels
from asm_envs.envs.task import ScrapingTask
from asm_envs.sim.simulator import ScrapingSim
from asm_envs.sim.tactile import BioTacArray
from asm_envs.skills import SkillStepper

if TYPE_CHECKING:
    from asm_envs.envs._window import PanelWindow

__all__ = ["PanelRendering", "RenderFrame", "check_render_args"]

#: ``rgb_array`` frame: ``(height, n_panels * width, 3)`` uint8 (the panels side by side).
RenderFrame: TypeAlias = npt.NDArray[np.uint8]


def _release_egl_context() -> None:
    """Release the thread's current EGL context, if any.

    MuJoCo's offscreen renderer (``MUJOCO_GL=egl``) leaves its context current, and
    libglvnd refuses to make the window's GLX context current on top of it (and the
    other way round); so the window releases the EGL context before each frame and
    its own after it.
    """
    if "mujoco.egl" not in sys.modules:  # no EGL context was ever made
        return
    from OpenGL import EGL

    if EGL.eglGetCurrentContext():
        EGL.eglMakeCurrent(EGL.eglGetCurrentDisplay(), EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE,
                           EGL.EGL_NO_CONTEXT)


def check_render_args(render_mode: str | None, render_panels: Any, width: int, height: int,
                      *, modes: Sequence[str]) -> tuple[str, ...]:
    """Check the env's rendering knobs; the panels as a tuple.

    Parameters
    ----------
    render_mode : str or None
        One of ``modes``, or None (no rendering).
    render_panels : sequence of str
        Distinct names from :data:`asm_envs.envs.config.RENDER_PANELS`.
    width, height : int
        Size of one panel [px], in [16, 8192]; at least 64 x 96 with ``"tactile"``
        (the smallest panel its labels and strip fit in).
    modes : sequence of str
        The env's render modes.

    Raises
    ------
    ValueError
        For a knob out of range.
    ImportError
        If a ``"tactile"`` panel is to be rendered and Pillow is missing.
    """
    if render_mode is not None:
        check_choice("render_mode", render_mode, modes)
    panels = check_render_panels("render_panels", render_panels)
    if render_mode is not None and "tactile" in panels \
            and importlib.util.find_spec("PIL") is None:
        raise ImportError("render_panels with 'tactile' needs Pillow: pip install "
                          "'asm-envs[viz]' (or pip install pillow)")
    for name, v in (("width", width), ("height", height)):
        check_int(name, v, 16, 8192)
    if "tactile" in panels:  # the smallest panel its labels and strip fit in
        for name, v, low in (("width", width, 64), ("height", height, 96)):
            require(name, v, v >= low, f"integers in [{low}, 8192] with 'tactile' in "
                    "render_panels")
    return panels


class PanelRendering:
    """The env's :meth:`render` and :meth:`close`.

    Nothing is drawn unless a frame is asked for: without a ``render_mode`` the env
    never renders, and ``step`` does no panel work in ``rgb_array`` mode. A frame puts
    the ``render_panels`` side by side:

    * ``"scene"``: the ``camera`` view (:meth:`asm_envs.sim.ScrapingSim.render`,
      offscreen, the remaining paint drawn).
    * ``"contact"``: the scene's ``contact`` camera, close on the blade's edge and the
      board, looking along the stroke (+y): a roll misalignment shows as the edge
      tilting against the board, and a misaligned edge leaves a stripe of paint.
    * ``"tactile"``: both BioTacs' 19 electrodes, LF and RF, coloured by ``dS``
      [counts] with a colour bar, saturated electrodes ringed, above a strip with the
      primitive and its phase, the coupling term applied [rad], the roll
      misalignment [deg] and the paint removed
      (:func:`asm_envs.envs.tactile_panel.draw_tactile_column`; needs Pillow, which
      the ``viz`` extra brings).

    ``rgb_array``: :meth:`render` returns the composed frame, ``(height,
    len(render_panels) * width, 3)``; with the default ``("scene",)`` it is the
    simulator's frame, as before. ``human``: one GLFW window (needs a display, e.g.
    Xvfb), refreshed on every ``reset`` and ``step``, with the same panels: MuJoCo's
    viewer (Gymnasium's :class:`~gymnasium.envs.mujoco.mujoco_rendering.WindowViewer`:
    Tab cycles the scene panel's cameras, Space pauses, the mouse moves the camera)
    renders the scene and contact views into their parts of the window, and the
    tactile panel is drawn beside them with ``mjr_drawPixels``
    (:class:`asm_envs.envs._window.PanelWindow`).

    The env sets the attributes below in its constructor.
    """

    render_mode: str | None
    render_panels: tuple[str, ...]
    width: int
    height: int
    camera: str
    coupling: str
    sim: ScrapingSim
    task: ScrapingTask
    stepper: SkillStepper
    _window: PanelWindow | None
    _board_body: int

    def render(self) -> RenderFrame | None:
        """Return the current frame (``rgb_array``) or refresh the window (``human``).

        Both show the ``render_panels`` side by side (see the class docstring, section
        Rendering). ``human`` mode renders on every ``reset`` and ``step`` by itself.

        Returns
        -------
        ndarray of uint8, shape (height, len(render_panels) * width, 3), or None
            The frame in ``rgb_array`` mode; None in ``human`` mode, and (with a
            warning) without a render mode.

        Raises
        ------
        RuntimeError
            In ``human`` mode on Linux without a display (``DISPLAY`` and
            ``WAYLAND_DISPLAY`` unset).
        ValueError
            In ``human`` mode, if ``camera`` is not a camera of the scene.
        """
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to the constructor")
            return None
        if self.render_mode == "rgb_array":
            return self._compose_frame()
        self._render_window()
        return None

    def _compose_frame(self) -> RenderFrame:
        """The ``rgb_array`` frame: each panel ``width`` x ``height``, left to right."""
        w, h = self.width, self.height
        frames = []
        for panel in self.render_panels:
            if panel == "tactile":
                frames.append(self._tactile_image(w, h))
            else:  # the same size for both cameras, so the simulator keeps one renderer
                cam = self.camera if panel == "scene" else "contact"
                frames.append(self.sim.render(camera=cam, width=w, height=h))
        return frames[0] if len(frames) == 1 else np.concatenate(frames, axis=1)

    def _applied_coupling(self) -> np.ndarray:
        """The 6-D coupling ``[pos x y z (m), rot x y z (rad)]`` the skill's DMPs run with.

        The stepper holds the last step's coupling term (zero-order hold, zero in an
        uncoupled primitive and after a reset), which is what acts on the DMPs now.
        """
        return np.asarray(self.stepper._c_hold, dtype=np.float64)

    def _tactile_image(self, width: int, height: int) -> RenderFrame:
        """The ``"tactile"`` panel: electrode maps of the current ``dS``, with its strip."""
        from asm_envs.envs.tactile_panel import draw_tactile_column, saturated_electrodes

        task = self.task
        prim, j = task.obs_index(self.stepper)
        tac = self.sim.tactile
        model = self.sim.tactile_model
        if not isinstance(model, BioTacArray):  # the panel draws BioTac electrode maps
            raise ValueError(f"render_panels with 'tactile' draws BioTac electrodes; the "
                             f"sensor is a {type(model).__name__}")
        c = self._applied_coupling()
        return draw_tactile_column(
            tac - task.expected[prim - 1][j],
            saturated=saturated_electrodes(tac, model.baseline,
                                           response_range=model.config.response_range),
            primitive=prim, phase=task.phase[prim - 1][0][j],
            coupling_rad=float(c[4]) if self.coupling == "roll" else c[3:6].tolist(),
            misalignment_deg=float(self.sim.misalignment_deg),
            paint_removed=float(self.sim.paint_fraction), time_s=float(self.sim.time),
            width=width, height=height)

    def _open_window(self) -> PanelWindow:
        """The ``human`` window with the ``render_panels``, starting at ``camera``."""
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                     or os.environ.get("WAYLAND_DISPLAY")):
            raise RuntimeError("render_mode='human' needs a display (DISPLAY or "
                               "WAYLAND_DISPLAY is unset); use render_mode='rgb_array' "
                               "headless")
        from asm_envs.envs._window import PanelWindow

        model = self.sim.model
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, self.camera)
        if cam < 0:
            names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i)
                     for i in range(model.ncam)]
            raise ValueError(f"camera={self.camera!r} is not supported; allowed: {names}")
        self._board_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "board")
        n_paint = self.sim.paint.mask.size  # bound on the paint boxes (one per run of cells)
        return PanelWindow(
            model, self.sim.data, camera=cam, panels=self.render_panels, width=self.width,
            height=self.height, max_geom=model.ngeom + n_paint + 1000,
            contact_camera=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "contact"),
            decorate=self._add_paint, tactile=self._tactile_image,
        )

    def _add_paint(self, scene: mujoco.MjvScene) -> None:
        """Draw the remaining paint into a window's scene (it is not part of the model)."""
        data = self.sim.data
        self.sim.paint.add_to_scene(scene, data.xpos[self._board_body],
                                    data.xmat[self._board_body])

    def _render_window(self) -> None:
        """Draw the current state, with the remaining paint, into the ``human`` window."""
        import glfw

        # before the window exists too: creating it makes its GLX context current
        _release_egl_context()
        if self._window is None:
            self._window = self._open_window()
        self._window.render()
        # Free the thread for an offscreen (EGL) context; None detaches (GLFW's NULL).
        glfw.make_context_current(None)  # type: ignore[arg-type]

    def close(self) -> None:
        """Close the ``human`` window (if open) and release the simulator's renderer."""
        if self._window is not None:
            self._window.close()
            self._window = None
        if getattr(self, "sim", None) is not None:
            self.sim.close()
