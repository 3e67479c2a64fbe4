"""The side-by-side video of the nominal, PMNN-adapted and oracle runs of one board tilt.

:func:`side_by_side_video` runs the three episodes with the env's render panels on and
writes them as one labelled video (:mod:`asm_envs.envs.side_by_side`): a GIF, an MP4 with
imageio-ffmpeg and a PNG still. ``asm-envs closed-loop`` and ``asm-envs demo`` write it.
Rendering headless needs ``MUJOCO_GL`` (e.g. ``egl``) set before MuJoCo is first
imported; the commands set it before they import this module.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym

import asm_envs  # noqa: F401  (registers the env ids)
from asm_envs.envs import side_by_side as sbs
from asm_envs.evaluation import PolicyFactory, builtin, rollout_policy

from .closed_loop import bundle_factory

__all__ = ["VIDEO_COLUMNS", "side_by_side_video"]

#: The side-by-side video's columns, left to right: policy name (as evaluated), title,
#: what it is, and its colour in the trace figures
#: (:data:`feedback_models.closed_loop_figures.POLICY_COLORS`).
VIDEO_COLUMNS: tuple[tuple[str, str, str, tuple[int, int, int]], ...] = (
    ("nominal", "nominal", "the skill's plan, no coupling term", (44, 160, 44)),
    ("pmnn", "PMNN-adapted", "coupling term from dS by the learned PMNN", (214, 39, 40)),
    ("oracle", "oracle", "coupling term from the true tilt (privileged)", (127, 127, 127)),
)


def side_by_side_video(model_dir: Path, out: Path, tilt: float = 10.0, every: int = 5,
                       env_kwargs: Mapping[str, Any] | None = None, *, fps: float = 20.0,
                       mp4: bool = True, seed: int = 0, still_at: float | None = 0.9
                       ) -> sbs.VideoFiles:
    """GIF, MP4 and PNG of the nominal, PMNN-adapted and oracle runs at ``tilt``, side by side.

    Each column is one episode (``seed``, board roll ``tilt``) under its title bar, with
    the env's render panels ``("contact", "tactile")`` stacked: the contact camera along
    the stroke above both BioTacs' electrode maps coloured by ``dS`` and the overlay strip
    (primitive, phase, coupling term, roll misalignment, paint removed); see
    :mod:`asm_envs.envs.side_by_side`. A frame is taken every ``every`` env steps and
    played at ``fps``: the env runs at 100 Hz, so the defaults (every 5th step at 20 fps)
    are real time; the caption line says the speed. A column whose episode ends first holds
    its last frame; the last frame is held 1.5 s before the GIF loops. A PNG of one frame
    (``still_at``) goes with them, in full colour, for a document to show.

    Parameters
    ----------
    model_dir : Path
        Coupling-policy bundle of the PMNN (the adapted policy).
    out : Path
        Output folder: ``side_by_side_{tilt:g}deg.gif``, ``.mp4`` and ``.png``.
    tilt : float
        Board roll [deg].
    every : int
        Env steps per frame, >= 1.
    env_kwargs : mapping, optional
        Passed to ``gym.make`` (e.g. ``{"skill": path}``, the skill the policy was trained
        on); they may override the panel size (``width``, ``height``: 400 x 300 px by
        default, so three columns are 1200 px wide) and ``render_panels``.
    fps : float
        Frame rate of the video [frames/s].
    mp4 : bool
        Also write the MP4 when imageio-ffmpeg is installed (else ``mp4_skipped`` says
        why there is none).
    seed : int
        Reset seed of the three episodes.
    still_at : float or None
        Where in the video the PNG's frame is, as a fraction of its length in [0, 1]
        (default 0.9: late in the stroke, where the paint left on the board shows each
        policy's result); None writes no PNG.

    Returns
    -------
    asm_envs.envs.side_by_side.VideoFiles
        The GIF, the MP4 (or why not), the PNG, the frame count and the playback speed.
    """
    # the arguments' checks before minutes of rendering
    sbs.playback_speed(every, fps, 100.0)
    if still_at is not None and not 0.0 <= still_at <= 1.0:
        raise ValueError(f"still_at={still_at!r} is out of range; allowed: [0, 1]")
    factories: dict[str, PolicyFactory] = {"nominal": builtin("nominal"),
                                           "pmnn": bundle_factory(model_dir),
                                           "oracle": builtin("oracle")}
    kwargs = {"render_mode": "rgb_array", "width": 400, "height": 300,
              "render_panels": sbs.COLUMN_PANELS, **(env_kwargs or {})}
    stores: dict[str, sbs.FrameStore] = {}
    env_hz = 100.0
    for name, _, _, _ in VIDEO_COLUMNS:
        env = gym.make("asm_envs/TiltBoardScraping-v2", **kwargs)
        base: Any = env.unwrapped
        env_hz = 1.0 / base.dt
        n_panels = len(base.render_panels)
        store = stores[name] = sbs.FrameStore()

        def grab(k: int, done: bool, env: Any = env, store: sbs.FrameStore = store,
                 n_panels: int = n_panels) -> None:
            if k % every == 0 or done:
                store.append(sbs.stack_panels(env.render(), n_panels))

        try:
            rollout_policy(env, factories[name](env), tilt_deg=tilt, seed=seed, name=name,
                           on_step=grab)
        finally:
            env.close()
    timing = sbs.timing_text(every, fps, env_hz)
    caption = (f"board roll {tilt:g} deg, seed {seed}  |  {timing}  |  per column: contact "
               f"camera along the stroke; dS of both BioTacs [counts], saturated ringed")
    return sbs.write_side_by_side(
        [stores[c[0]] for c in VIDEO_COLUMNS], out / f"side_by_side_{tilt:g}deg",
        titles=[c[1] for c in VIDEO_COLUMNS], subtitles=[c[2] for c in VIDEO_COLUMNS],
        accents=[c[3] for c in VIDEO_COLUMNS], caption=caption, fps=fps, timing=timing,
        mp4=mp4, still_at=still_at)
