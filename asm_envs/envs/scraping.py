"""``TiltBoardScraping``: run the learned scraping skill with agent-chosen DMP coupling terms."""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import gymnasium as gym
import mujoco
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import EzPickle

from asm_envs._checks import check_int, fail, require
from asm_envs.constants import ADC_MAX_COUNTS, N_TACTILE_CHANNELS, TILT_LIMIT_DEG
from asm_envs.envs.config import (
    COUPLING_DIMS,
    OBS_MODES,
    TiltDistribution,
    check_choice,
    check_finite,
    check_primitives,
    check_render_panels,
)
from asm_envs.sim.simulator import TOOL_LOST_SLIP_MM, FreeAirState, ScrapingSim, SimConfig
from asm_envs.skills import SkillMemory, SkillStepper, load_default_skill

if TYPE_CHECKING:
    from asm_envs.envs._window import PanelWindow

__all__ = [
    "TACTILE_MAX_COUNTS",
    "Action",
    "DictObservation",
    "EzPickleWithSpec",
    "FlatObservation",
    "Observation",
    "RenderFrame",
    "TiltBoardScrapingEnv",
    "u_min",
]

#: Largest 12-bit tactile reading [counts] (:data:`asm_envs.constants.ADC_MAX_COUNTS`).
TACTILE_MAX_COUNTS = float(ADC_MAX_COUNTS)
#: Allowed ``tactile_scale`` [counts per observation unit]: the float32 observation and its
#: bounds ``+-2 (4095 + 1) / tactile_scale`` stay finite and far from float32's range.
TACTILE_SCALE_RANGE = (1e-3, 1e6)

#: ``obs_mode="flat"`` observation: ``(43,)`` float32.
FlatObservation: TypeAlias = npt.NDArray[np.float32]
#: ``obs_mode="dict"`` observation: key -> float32 array (see the env's docstring).
DictObservation: TypeAlias = dict[str, npt.NDArray[np.float32]]
#: Observation of either mode (the env's ``ObsType``).
Observation: TypeAlias = FlatObservation | DictObservation
#: Action of the action space (the env's ``ActType``); ``step`` accepts any array-like.
Action: TypeAlias = npt.NDArray[np.float32]
#: ``rgb_array`` frame: ``(height, n_panels * width, 3)`` uint8 (the panels side by side).
RenderFrame: TypeAlias = npt.NDArray[np.uint8]


def u_min(skill: SkillMemory) -> float:
    """Smallest phase velocity ``-(a_u / 2) / e`` of the skill's canonical system."""
    return -0.5 * skill.primitives[0].canonical.alpha_u / math.e


class EzPickleWithSpec(EzPickle):
    """:class:`gymnasium.utils.EzPickle` that also keeps the env's registration ``spec``.

    Unpickling (and :func:`copy.deepcopy`) rebuilds the env from its constructor
    arguments, so the MuJoCo state is not copied: reset the copy before stepping it.
    ``gym.make`` sets ``spec`` after construction, which plain ``EzPickle`` would drop.
    """

    spec: EnvSpec | None

    def __getstate__(self) -> dict[str, Any]:
        """Constructor arguments and ``spec``."""
        return {**super().__getstate__(), "spec": getattr(self, "spec", None)}

    def __setstate__(self, d: dict[str, Any]) -> None:
        """Rebuild from the constructor arguments, then restore ``spec``."""
        super().__setstate__(d)
        self.spec = d.get("spec")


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


_LEAD_INS = ("nominal", "oracle")
#: Env steps the cached free-air prefix of the lead-in stops before the earliest board
#: contact of the probed extreme tilts (a margin for contacts between the probe's checks).
FREE_AIR_MARGIN_STEPS = 10
_INFO_KEYS = (
    "roll_misalignment_deg", "paint_removed", "flat_contact", "tilt_deg", "pitch_deg",
    "primitive", "is_success", "reward_paint", "reward_flat_contact", "reward_misalignment",
    "reward_action", "sim_unstable", "action_clipped", "action_clipped_total", "time",
    "tool_slip_mm", "tool_lost",
)


class TiltBoardScrapingEnv(gym.Env[Observation, Action], EzPickleWithSpec):
    """Scrape paint off a tilted board by coupling the nominal skill's DMPs.

    An episode executes the skill of :mod:`asm_envs.skills` (the nominal position
    and quaternion DMPs of primitives 1 "down to contact", 2 "rotate to flat
    contact", 3 "scrape along y", chained with continuity) on a board whose
    tilt the agent does not observe. The agent supplies the DMP coupling term
    ``C`` of eq. OriDMPTransformationSystem (and its position analogue) in the
    coupled primitives; it observes the tactile deviation ``dS = S_actual -
    S_expected`` and the movement phase, as the paper's feedback models do.

    Timing
    ------
    One env step is one tactile period (100 Hz, ``dt = 0.01`` s): three 300 Hz
    control steps, each integrating the DMPs one Euler step online with the
    action's coupling term (held for the three steps) and running the physics
    substeps. The z force control (1 N) is on in primitives 2 and 3; the roll
    is position-controlled (no compliance): corrections come only through ``C``.
    Primitive boundaries fall on env steps (the skill rounds every ``tau`` to
    whole tactile periods).

    Action space
    ------------
    ``Box(-1, 1, (n,), float32)``; the coupling term is ``C = action * scale``:

    =================  ==  ====================================  ============================
    coupling           n   entries                               scale of ``C`` per unit
    =================  ==  ====================================  ============================
    ``"roll"``         1   rotation about world y (stroke axis)  ``orientation_scale`` (rad)
    ``"orientation"``  3   rotation about world x, y, z          ``orientation_scale`` (rad)
    ``"pose"``         6   position x, y, z, then rotation       ``position_scale`` (m) x 3,
                           about world x, y, z                   ``orientation_scale`` x 3
    =================  ==  ====================================  ============================

    ``C`` has the units of ``tau^2`` times an acceleration: rad for rotations, m
    for positions. A constant ``C`` holds the desired pose off the nominal one
    by ``C / (a b) = C / 156.25`` in steady state, so the default
    ``orientation_scale = 60`` rad lets ``|action| <= 1`` hold up to 22 deg of
    roll correction (10 deg needs about 0.45). In uncoupled primitives the
    action has no effect and no cost. Out-of-range actions are clipped and
    counted (``info["action_clipped"]``); NaN or inf raises ``ValueError``.

    Observation space (``obs_mode="flat"``)
    ----------------------------------------
    ``Box(float32, (43,))``:

    =======  ============================================================  ===========
    index    quantity                                                       range
    =======  ============================================================  ===========
    0-37     ``dS / tactile_scale``: electrode counts minus S_expected      +-8192/scale
             at the current phase (finger 0's 19 first)
    38       phase ``p`` (1 -> 0 over the current primitive)                [0, 1]
    39       phase velocity ``u`` (0 -> min -> 0)                           [-a_u/2e, 0]
    40-42    one-hot current primitive (1, 2, 3)                            {0, 1}
    =======  ============================================================  ===========

    ``p`` and ``u`` are the exact canonical-system values, unscaled, so a PMNN
    can compute its phase kernels from them. ``obs_mode="dict"`` gives a
    ``Dict`` with ``dS`` (38), ``phase`` (2: p, u), ``primitive`` (3, one-hot),
    ``tactile`` (38 raw counts), ``pose`` (7: actual TCP ``x y z qw qx qy qz``,
    m), ``wrench`` (6: F/T at the TCP, hand frame, N and N m) and ``time``
    (1: s since the skill started), all float32.

    Reward (dense; weights are kwargs; ``dt = 0.01`` s)
    --------------------------------------------------
    ``r = paint_reward_weight * (paint fraction removed during the step)
    + flat_contact_reward_weight * flat_contact * dt
    - misalignment_cost_weight * |roll misalignment in deg| * dt
    - action_cost_weight * |action|^2 * dt``. The flat-contact and misalignment
    terms count in primitives 2 and 3 (in contact); the action cost only in
    coupled primitives. Every term is in ``info`` (``reward_paint``,
    ``reward_flat_contact``, ``reward_misalignment``, ``reward_action``).

    Success (``info["is_success"]``, separate from the reward, set on the last step)
    ------------------------------------------------------------------------------
    At least ``success_paint_fraction`` (0.9) of the path scraped and a mean
    ``|roll misalignment|`` of at most ``success_misalignment_deg`` (1 deg) over
    primitive 3. An episode that ends with primitive 2 succeeds when the final
    misalignment is within ``success_misalignment_deg``.

    Episode end
    -----------
    ``terminated`` when the last primitive of ``episode_primitives`` completes;
    ``truncated`` with ``info["sim_unstable"] = True`` if the physics diverges
    (never an exception), and with ``info["tool_lost"] = True`` once the tool has
    slipped more than ``tool_lost_mm`` in the grasp (``info["tool_slip_mm"]``, the
    largest slip since reset, is reported every step; a normal episode slips about
    0.6 mm). A lost tool ends the episode even if the physics stays finite: the
    skill then scrapes with nothing in the hand.

    Parameters
    ----------
    skill : SkillMemory, str, Path or None
        The skill, or a skill file; None loads the shipped default.
    episode_primitives : tuple of int, default (1, 2, 3)
        Contiguous primitives one episode runs; earlier ones run at reset (the
        "lead-in"). ``TiltBoardScrapingPrim2-v0`` uses (2,), ``...Prim3-v0`` (3,).
    coupled_primitives : tuple of int, default (2, 3)
        Primitives in which the action is applied.
    coupling : {"roll", "orientation", "pose"}, default "roll"
    lead_in : {"nominal", "oracle"}, default "oracle"
        Policy executing the coupled primitives before ``episode_primitives[0]``
        at reset (Prim3: primitive 2 corrected as in the demonstrations, or not).
    fast_lead_in : bool, default True
        Start the lead-in from a cached free-air state instead of simulating the approach
        in the air at every reset (the same observations, rewards and counts bit for bit;
        see :meth:`reset`). Only applies when primitive 1 is uncoupled.
    tilt_distribution : {"uniform", "discrete"}, default "uniform"
    roll_range_deg : (float, float), default (0, 10)
        Board roll range of ``"uniform"`` [deg], within [-20, 20].
    settings_deg : tuple of float, default (0, 2.5, 5, 7.5, 10)
        Board rolls of ``"discrete"`` [deg].
    pitch_range_deg : (float, float), default (0, 0)
        Board pitch, uniform [deg].
    obs_mode : {"flat", "dict"}, default "flat"
    tactile_scale : float, default 100
        Counts per unit of the ``dS`` observation (the coupled primitives' ``dS``
        spans about +-40 counts at 10 deg), in [1e-3, 1e6] (so the float32
        observation and its bounds ``+-8192 / tactile_scale`` stay finite).
    orientation_scale : float, default 60
        Coupling term per unit action for rotations [rad], in ``(0, a b pi]``
        (491 rad for the default skill, ``a b`` the smallest spring gain of the
        skill's quaternion DMPs): one unit of action holds at most a half turn.
    position_scale : float, default 1
        Coupling term per unit action for positions [m] (6.4 mm steady offset), in
        ``(0, 0.1 a b]`` (15.6 m for the default skill): at most 10 cm per unit.
    tool_lost_mm : float, default 20
        Slip of the tool in the grasp [mm] beyond which the episode is truncated
        with ``info["tool_lost"] = True``, in (0, 1000]
        (:data:`asm_envs.sim.simulator.TOOL_LOST_SLIP_MM`).
    paint_reward_weight, flat_contact_reward_weight : float, default 10, 1
    misalignment_cost_weight, action_cost_weight : float, default 0.2, 0.1
    success_paint_fraction : float, default 0.9
    success_misalignment_deg : float, default 1
    sim_config : asm_envs.sim.SimConfig, optional
        Simulator configuration (scene, tactile noise, controllers); its control and
        tactile rates must be the skill's (300 Hz, every 3rd step).
    render_mode : {"rgb_array", "human"}, optional
    render_panels : tuple of {"scene", "contact", "tactile"}, default ("scene",)
        Panels of a rendered frame, left to right (see Rendering below); each is
        ``width`` x ``height``.
    width, height : int, default 640, 480
        Size of one panel [px] (an ``rgb_array`` frame and the ``human`` window are
        ``len(render_panels) * width`` wide).
    camera : {"side", "front", "closeup", "contact"}, default "side"
        Camera of the ``"scene"`` panel; the ``human`` window starts at it.

    Rendering
    ---------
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

    Pickling
    --------
    Pickling and :func:`copy.deepcopy` go through :class:`EzPickleWithSpec`: the
    copy is rebuilt from the constructor arguments (and keeps ``spec``), not from the
    MuJoCo state; reset it before stepping.

    Reset options
    -------------
    ``reset(seed=..., options={"roll_deg": r, "pitch_deg": q})`` sets the tilt
    [deg] (each within [-20, 20]) instead of drawing it.

    Version history
    ---------------
    * v0: initial release (asm-envs 0.1).
    * v0, asm-envs 0.2 (unreleased): the tactile calibration against the authors' real
      trial changes what the observations carry, at the same ids. The pinch now runs along
      the stroke/roll axis, so a board's roll twists the tool in the grasp; the electrode
      model gains torsion, a signed shear and a thin-film response, with gains, filter,
      noise and drift fitted to the real trial's statistics (``scripts/fit_tactile.py``);
      the teacher's plan starts at the hand's rest pose, which removes primitive 1's
      0.19 m swing from the default skill. Old datasets and skills are stale.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(
        self,
        *,
        skill: SkillMemory | str | Path | None = None,
        episode_primitives: tuple[int, ...] = (1, 2, 3),
        coupled_primitives: tuple[int, ...] = (2, 3),
        coupling: str = "roll",
        lead_in: str = "oracle",
        fast_lead_in: bool = True,
        tilt_distribution: str = "uniform",
        roll_range_deg: tuple[float, float] = (0.0, 10.0),
        settings_deg: tuple[float, ...] = (0.0, 2.5, 5.0, 7.5, 10.0),
        pitch_range_deg: tuple[float, float] = (0.0, 0.0),
        obs_mode: str = "flat",
        tactile_scale: float = 100.0,
        orientation_scale: float = 60.0,
        position_scale: float = 1.0,
        paint_reward_weight: float = 10.0,
        flat_contact_reward_weight: float = 1.0,
        misalignment_cost_weight: float = 0.2,
        action_cost_weight: float = 0.1,
        success_paint_fraction: float = 0.9,
        success_misalignment_deg: float = 1.0,
        tool_lost_mm: float = TOOL_LOST_SLIP_MM,
        sim_config: Any = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "side",
        render_panels: tuple[str, ...] = ("scene",),
    ) -> None:
        EzPickleWithSpec.__init__(
            self, skill=skill, episode_primitives=episode_primitives,
            coupled_primitives=coupled_primitives, coupling=coupling, lead_in=lead_in,
            fast_lead_in=fast_lead_in,
            tilt_distribution=tilt_distribution, roll_range_deg=roll_range_deg,
            settings_deg=settings_deg, pitch_range_deg=pitch_range_deg, obs_mode=obs_mode,
            tactile_scale=tactile_scale, orientation_scale=orientation_scale,
            position_scale=position_scale, paint_reward_weight=paint_reward_weight,
            flat_contact_reward_weight=flat_contact_reward_weight,
            misalignment_cost_weight=misalignment_cost_weight,
            action_cost_weight=action_cost_weight, success_paint_fraction=success_paint_fraction,
            success_misalignment_deg=success_misalignment_deg, tool_lost_mm=tool_lost_mm,
            sim_config=sim_config,
            render_mode=render_mode, width=width, height=height, camera=camera,
            render_panels=render_panels,
        )
        # ---- validation (before building anything)
        check_choice("coupling", coupling, tuple(COUPLING_DIMS))
        check_choice("obs_mode", obs_mode, OBS_MODES)
        check_choice("lead_in", lead_in, _LEAD_INS)
        if not isinstance(fast_lead_in, bool):
            raise fail("fast_lead_in", fast_lead_in, "True or False", problem="is not a bool")
        if render_mode is not None:
            check_choice("render_mode", render_mode, self.metadata["render_modes"])
        panels = check_render_panels("render_panels", render_panels)
        if render_mode is not None and "tactile" in panels \
                and importlib.util.find_spec("PIL") is None:
            raise ImportError("render_panels with 'tactile' needs Pillow: pip install "
                              "'asm-envs[viz]' (or pip install pillow)")
        ep = check_primitives("episode_primitives", episode_primitives)
        require("episode_primitives", episode_primitives,
                list(ep) == list(range(ep[0], ep[-1] + 1)),
                "contiguous primitives, e.g. (1, 2, 3), (2,), (3,)")
        self.episode_primitives = ep
        self.coupled_primitives = check_primitives("coupled_primitives", coupled_primitives,
                                                   allow_empty=True)
        self.tilt = TiltDistribution(tilt_distribution, roll_range_deg, settings_deg,
                                     pitch_range_deg)
        self.tactile_scale = check_finite("tactile_scale", tactile_scale,
                                          low=TACTILE_SCALE_RANGE[0], high=TACTILE_SCALE_RANGE[1])
        self.tool_lost_mm = check_finite("tool_lost_mm", tool_lost_mm, low=0.0, high=1000.0,
                                         low_open=True)
        self.weights = {
            name: check_finite(name, value, low=0.0)
            for name, value in (("paint_reward_weight", paint_reward_weight),
                                ("flat_contact_reward_weight", flat_contact_reward_weight),
                                ("misalignment_cost_weight", misalignment_cost_weight),
                                ("action_cost_weight", action_cost_weight))
        }
        self.success_paint_fraction = check_finite("success_paint_fraction",
                                                   success_paint_fraction, low=0.0, high=1.0)
        self.success_misalignment_deg = check_finite("success_misalignment_deg",
                                                     success_misalignment_deg, low=0.0)
        for name, v in (("width", width), ("height", height)):
            check_int(name, v, 16, 8192)
        if "tactile" in panels:  # the smallest panel its labels and strip fit in
            for name, v, low in (("width", width, 64), ("height", height, 96)):
                require(name, v, v >= low, f"integers in [{low}, 8192] with 'tactile' in "
                        "render_panels")
        if sim_config is not None and not isinstance(sim_config, SimConfig):
            raise fail("sim_config", sim_config, "None or an asm_envs.sim.SimConfig",
                       problem="is not supported")
        self.coupling = coupling
        self.obs_mode = obs_mode
        self.lead_in = lead_in
        self.fast_lead_in = fast_lead_in
        # free-air prefix of the lead-in: probed at the first reset that needs it
        self._free_air: FreeAirState | None = None
        self._free_air_probed = False
        self.render_mode = render_mode
        self.width, self.height, self.camera = int(width), int(height), str(camera)
        self.render_panels = panels

        # ---- skill, integrator, simulator
        if skill is None:
            skill = load_default_skill()
        elif isinstance(skill, (str, Path)):
            skill = SkillMemory.load(skill)
        elif not isinstance(skill, SkillMemory):
            raise fail("skill", skill, "a SkillMemory, a skill file path or None",
                       problem="is not supported")
        if not skill.has_expected_traces:
            raise fail("skill", skill, "a skill after fit_expected_traces (see "
                       "asm_envs.demos.build_skill)", problem="has no expected tactile traces")
        self.skill = skill
        # The scales' bounds come from the skill's springs: C / (a b) is the steady offset.
        ab_rot = min(p.quat.alpha * p.quat.beta for p in skill.primitives)
        ab_pos = min(p.pos.alpha * p.pos.beta for p in skill.primitives)
        self.orientation_scale = check_finite("orientation_scale", orientation_scale, low=0.0,
                                              high=math.pi * ab_rot, low_open=True)
        self.position_scale = check_finite("position_scale", position_scale, low=0.0,
                                           high=0.1 * ab_pos, low_open=True)
        cfg = sim_config if sim_config is not None else SimConfig()
        hz = 1.0 / skill.dt
        require("sim_config.control_hz", cfg.control_hz, abs(cfg.control_hz - hz) <= 1e-9 * hz,
                f"the skill's control rate {hz:g} Hz")
        require("sim_config.tactile.rate_hz", cfg.tactile.rate_hz,
                abs(cfg.tactile.rate_hz * skill.tactile_every - hz) <= 1e-9 * hz,
                f"the skill's tactile rate {hz / skill.tactile_every:g} Hz")
        self.stepper = SkillStepper(skill)
        self.sim = ScrapingSim(sim_config)
        self.substeps = skill.tactile_every
        self.dt = skill.tactile_dt
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}

        # per-primitive tables on the 100 Hz grid: S_expected, p, u
        self._expected = [skill.expected_tactile(i) for i in (1, 2, 3)]
        self._phase = []
        for i, prim in enumerate(skill.primitives, start=1):
            m = prim.n_steps // self.substeps + 1
            p, u = skill.phase(i, np.arange(m) * self.dt)
            self._phase.append((p.tolist(), u.tolist()))
        self._dims = np.array(COUPLING_DIMS[coupling])
        self._scales = np.where(self._dims < 3, self.position_scale, self.orientation_scale)
        self._onehot = np.eye(3, dtype=np.float32)
        self._dims_l, self._scales_l = self._dims.tolist(), self._scales.tolist()
        self._n_act = len(self._dims)

        # ---- spaces
        n_act = len(self._dims)
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), dtype=np.float32)
        ds_lim = 2.0 * (TACTILE_MAX_COUNTS + 1.0) / self.tactile_scale
        lo = min(float(e.min()) for e in self._expected)
        hi = max(float(e.max()) for e in self._expected)
        require("skill S_expected range", (round(lo), round(hi)),
                lo >= -TACTILE_MAX_COUNTS and hi <= 2.0 * TACTILE_MAX_COUNTS,
                f"within [-{TACTILE_MAX_COUNTS:.0f}, {2 * TACTILE_MAX_COUNTS:.0f}] counts")
        self._inv_scale = 1.0 / self.tactile_scale
        self._expected_scaled = [e * self._inv_scale for e in self._expected]
        self.u_min = u_min(skill)
        low = np.r_[np.full(N_TACTILE_CHANNELS, -ds_lim), 0.0, self.u_min - 1e-3, np.zeros(3)]
        high = np.r_[np.full(N_TACTILE_CHANNELS, ds_lim), 1.0, 0.0, np.ones(3)]
        flat = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        if obs_mode == "flat":
            self.observation_space = flat
        else:
            f32 = np.float32
            dict_space: spaces.Space[Any] = spaces.Dict({
                "dS": spaces.Box(-ds_lim, ds_lim, (N_TACTILE_CHANNELS,), dtype=f32),
                "phase": spaces.Box(np.array([0.0, self.u_min - 1e-3], f32),
                                    np.array([1.0, 0.0], f32), dtype=f32),
                "primitive": spaces.Box(0.0, 1.0, (3,), dtype=f32),
                "tactile": spaces.Box(0.0, TACTILE_MAX_COUNTS, (N_TACTILE_CHANNELS,), dtype=f32),
                "pose": spaces.Box(np.array([-2, -2, -2, -1, -1, -1, -1], f32),
                                   np.array([2, 2, 2, 1, 1, 1, 1], f32), dtype=f32),
                "wrench": spaces.Box(-1e4, 1e4, (6,), dtype=f32),
                "time": spaces.Box(0.0, 1e3, (1,), dtype=f32),
            })
            self.observation_space = dict_space
        self._window: PanelWindow | None = None  # the human window, opened lazily
        self._oracle = None
        self._tilt_deg = (0.0, 0.0)
        self._ended = True
        #: Counts resets, so stateful policies notice a new episode.
        self.episode_id = 0

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Start an episode: draw (or set) the tilt, reset the sim and run the lead-in.

        Parameters
        ----------
        seed : int, optional
            Seeds the env's random generator (the tilt draw and the simulator's noise).
        options : dict, optional
            ``roll_deg``, ``pitch_deg``: the board tilt [deg], each within [-20, 20],
            instead of drawing it.

        Returns
        -------
        observation : ndarray of float32, shape (43,), or dict of ndarray
            The first observation (see the class docstring).
        info : dict
            The step info keys with zero reward terms.
        """
        super().reset(seed=seed)
        if options is not None and not isinstance(options, Mapping):
            raise fail("options", options, "None or a dict with keys 'roll_deg', 'pitch_deg'",
                       problem="is not supported")
        options = dict(options or {})
        unknown = sorted(map(str, set(options) - {"roll_deg", "pitch_deg"}))
        if unknown:
            raise fail("options", options, "keys 'roll_deg', 'pitch_deg'",
                       problem=f"has unknown keys {unknown}")
        roll, pitch = self.tilt.sample(self.np_random)
        if "roll_deg" in options:
            roll = check_finite("options['roll_deg']", options["roll_deg"], low=-TILT_LIMIT_DEG,
                                high=TILT_LIMIT_DEG)
        if "pitch_deg" in options:
            pitch = check_finite("options['pitch_deg']", options["pitch_deg"],
                                 low=-TILT_LIMIT_DEG, high=TILT_LIMIT_DEG)
        self._tilt_deg = (roll, pitch)
        self.episode_id += 1
        sim_seed = int(self.np_random.integers(2**32))
        first = self.episode_primitives[0]
        prefix = self._free_air_prefix() if first > 1 else None
        self.sim.reset(roll_deg=roll, pitch_deg=pitch, seed=sim_seed)
        self.stepper.reset()
        if prefix is not None:
            # the approach in the air does not depend on the tilt or the seed: resume it,
            # and replay the (uncoupled) skill steps it took
            self.sim.resume(prefix)
            for _ in range(prefix.n_steps):
                self.stepper.step(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._ended = False
        self._clipped_total = 0
        self._mis_sum = 0.0
        self._mis_n = 0
        self._last_paint = 0.0
        self._zero = np.zeros(len(self._dims))
        # lead-in: run the primitives before the episode's first one
        if first > 1:
            policy = None
            if self.lead_in == "oracle" and any(p < first for p in self.coupled_primitives):
                from asm_envs.envs.policies import OraclePolicy

                policy = OraclePolicy(self)
            while (self.stepper.primitive < first and not self.sim.sim_unstable
                   and self.sim.tool_slip_mm <= self.tool_lost_mm):
                a = self._zero if policy is None else policy(None)
                self._advance(np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0).tolist())
            self._last_paint = self.sim.paint_fraction
        obs = self._observation()
        info = self._info(reward_terms=(0.0, 0.0, 0.0, 0.0), n_clipped=0, primitive=first,
                          success=False)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _free_air_prefix(self) -> FreeAirState | None:
        """The lead-in's free-air prefix, probed once; None where it does not apply.

        Until the tool touches the board, nothing the physics computes depends on the
        tilt (it only moves the board) or on the seed (it only drives the tactile noise),
        and primitive 1, uncoupled, commands the same poses at every tilt. So the state
        some steps before the first board contact is the same for every episode, up to
        what :meth:`ScrapingSim.resume` recomputes.

        The earliest contact over all tilts happens at a corner of the tilt box
        ``[-20, 20]^2`` deg: the distance of a tool point ``q`` above the board's plane,
        ``n(roll, pitch) . q = cos(pitch) (sin(roll) q_x + cos(roll) q_z) - sin(pitch)
        q_y``, is concave in roll and in pitch over the box for a point above the board
        near the pivot, so its minimum lies at a corner. The probe runs primitive 1 at
        the four corners (two seeds), finds the first step with a board contact in any of
        them, stops :data:`FREE_AIR_MARGIN_STEPS` earlier, and keeps the prefix only if
        the four MuJoCo states there agree bit for bit.
        """
        if self._free_air_probed:
            return self._free_air
        self._free_air_probed = True
        if not self.fast_lead_in or 1 in self.coupled_primitives:
            return None
        sim, st = self.sim, self.stepper
        m = sim.model
        board = np.flatnonzero(m.geom_bodyid == mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_BODY, "board"))
        zero = [0.0] * self._n_act
        lim = TILT_LIMIT_DEG
        corners = [(-lim, -lim, 0), (lim, lim, 0), (-lim, lim, 1), (lim, -lim, 1)]
        size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION)

        def run(roll: float, pitch: float, seed: int, n: int | None) -> list[np.ndarray]:
            """MuJoCo states after each env step of primitive 1: to the first board
            contact (included), the end of primitive 1 or ``n`` steps; [] if unstable."""
            sim.reset(roll_deg=roll, pitch_deg=pitch, seed=seed)
            st.reset()
            states: list[np.ndarray] = []
            while st.primitive == 1 and not sim.sim_unstable and len(states) != n:
                self._advance(zero)
                state = np.empty(size)
                mujoco.mj_getState(m, sim.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
                states.append(state)
                if n is None and np.isin(sim.data.contact.geom, board).any():
                    return states
            return [] if sim.sim_unstable else states

        saved_log = sim.contact_log
        try:
            sim.contact_log = None
            runs = [run(roll, pitch, seed, None) for roll, pitch, seed in corners]
            if not all(runs):
                return None  # unstable at a corner
            cut = min(len(r) for r in runs) - FREE_AIR_MARGIN_STEPS
            if cut < 1 or not all(np.array_equal(r[cut - 1], runs[0][cut - 1])
                                  for r in runs[1:]):
                return None
            # the prefix itself, with the loads of its tactile samples
            log: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
            sim.contact_log = log
            again = run(*corners[0], cut)
            if len(again) != cut or not np.array_equal(again[-1], runs[0][cut - 1]):
                return None
            self._free_air = sim.free_air_state(log[1:])
        finally:
            sim.contact_log = saved_log
        return self._free_air

    # ------------------------------------------------------------------ step
    def _advance(self, action: list[float]) -> int:
        """Run one env step (3 control steps) with a clipped action; returns its primitive."""
        prim = self.stepper.primitive
        c = [0.0] * 6
        if prim in self.coupled_primitives:
            for d, a, s in zip(self._dims_l, action, self._scales_l, strict=True):
                c[d] = a * s
        force = prim >= 2
        sim, st = self.sim, self.stepper
        for _ in range(self.substeps):
            sim.step(st.pose(), force_control=force, roll_compliance=False)
            st.step(*c)
            if sim.sim_unstable:
                break
        return prim

    def step(self, action: npt.ArrayLike
             ) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Run one 100 Hz step with the coupling term ``C = action * scale``.

        Parameters
        ----------
        action : array_like of float, shape (n,)
            Normalised coupling term; clipped to [-1, 1] (counted in ``info``).

        Returns
        -------
        observation : ndarray of float32, shape (43,), or dict of ndarray
            The observation after the step.
        reward : float
            The dense reward (see the class docstring).
        terminated : bool
            The last primitive of ``episode_primitives`` has completed.
        truncated : bool
            The physics diverged (``info["sim_unstable"]``).
        info : dict
            Metrics, reward terms, ``is_success`` and the clipping counts.

        Raises
        ------
        ValueError
            If ``action`` has the wrong shape or holds NaN or inf.
        RuntimeError
            If the episode has ended (call :meth:`reset`).
        """
        if self._ended:
            raise RuntimeError("the episode has ended; call reset()")
        vals = self._action_values(action)
        clipped, n_clipped = [], 0
        for v in vals:
            if not math.isfinite(v):
                raise fail("action", np.asarray(action), "finite values (no NaN or inf), "
                           "clipped to [-1, 1]")
            c = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
            n_clipped += c != v
            clipped.append(c)
        self._clipped_total += n_clipped
        prim = self._advance(clipped)
        sim = self.sim
        paint = sim.paint_fraction
        mis = sim.misalignment_deg
        r_paint, r_flat, r_mis, r_act = self.reward_terms(
            paint - self._last_paint, sim.flat_contact_fraction, mis, clipped, prim)
        self._last_paint = paint
        if prim == 3:
            self._mis_sum += abs(mis)
            self._mis_n += 1
        unstable = bool(sim.sim_unstable)
        lost = sim.tool_slip_mm > self.tool_lost_mm
        truncated = unstable or lost
        last = self.episode_primitives[-1]
        terminated = (not truncated) and (self.stepper.done or self.stepper.primitive > last)
        success = False
        if terminated:
            if last == 3:
                mean_mis = self._mis_sum / max(1, self._mis_n)
                success = (paint >= self.success_paint_fraction
                           and mean_mis <= self.success_misalignment_deg)
            else:
                success = abs(mis) <= self.success_misalignment_deg
        self._ended = terminated or truncated
        reward = r_paint + r_flat + r_mis + r_act
        obs = self._observation()
        info = self._info((r_paint, r_flat, r_mis, r_act), n_clipped, prim, success)
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), terminated, truncated, info

    def _action_values(self, action: npt.ArrayLike) -> list[float]:
        """The action's entries as Python floats, after its dtype and shape checks.

        Numeric dtypes only (bool, integer, float: what ``Box.contains`` can cast to
        float32); a string such as ``"0.5"`` is rejected, not parsed.
        """
        try:
            a = np.asarray(action)
        except (TypeError, ValueError):
            raise fail("action", action, "numbers in [-1, 1]",
                       problem="is not numeric") from None
        if a.dtype.kind not in "biuf":
            raise fail("action", action, "numbers (bool, int or float dtype) in [-1, 1]",
                       problem="is not numeric")
        # Python floats: for <= 6 entries this is several times cheaper than numpy calls.
        vals = a.astype(np.float64).reshape(-1).tolist()
        if len(vals) != self._n_act:
            raise fail("action.shape", np.shape(action), str(self.action_space.shape))
        return vals

    # ------------------------------------------------------------------ observation
    def _obs_index(self) -> tuple[int, int]:
        """(primitive, 100 Hz sample) the observation refers to."""
        st = self.stepper
        last = self.episode_primitives[-1]
        if st.done or st.primitive > last:
            p = min(last, 3)
            return p, self.skill.primitives[p - 1].n_steps // self.substeps
        return st.primitive, st.k // self.substeps

    def observation_from_tactile(self, tactile: np.ndarray, primitive: int, sample: int
                                 ) -> np.ndarray:
        """The flat observation for given electrode counts at a point of the skill.

        The env's own observation function, exposed so that recorded demos can be put in
        the env's observation space (the Minari export does this).

        Parameters
        ----------
        tactile : ndarray, shape (38,)
            Electrode counts.
        primitive : {1, 2, 3}
            Current primitive.
        sample : int
            100 Hz sample index since the primitive started (0 = its first step).

        Returns
        -------
        ndarray of float32, shape (43,)
        """
        check_choice("primitive", primitive, (1, 2, 3))
        n = len(self._phase[primitive - 1][0])
        check_int("sample", sample, 0, n - 1)
        return self._flat_observation(np.asarray(tactile), primitive, sample)

    def _flat_observation(self, tac: np.ndarray, prim: int, j: int) -> np.ndarray:
        # tactile in [0, 4095] and S_expected within the checked table range keep dS
        # inside the space bounds, so no per-step clip is needed
        obs = np.empty(N_TACTILE_CHANNELS + 5, dtype=np.float32)
        obs[:N_TACTILE_CHANNELS] = tac * self._inv_scale - self._expected_scaled[prim - 1][j]
        obs[N_TACTILE_CHANNELS] = self._phase[prim - 1][0][j]
        obs[N_TACTILE_CHANNELS + 1] = self._phase[prim - 1][1][j]
        obs[N_TACTILE_CHANNELS + 2:] = self._onehot[prim - 1]
        return obs

    def _observation(self) -> Observation:
        prim, j = self._obs_index()
        tac = self.sim.tactile
        flat = self._flat_observation(tac, prim, j)
        if self.obs_mode == "flat":
            return flat
        pose = np.nan_to_num(self.sim.pose, nan=0.0, posinf=2.0, neginf=-2.0)
        pose[:3] = np.clip(pose[:3], -2.0, 2.0)
        wrench = np.clip(np.nan_to_num(self.sim.wrench), -1e4, 1e4)
        return {
            "dS": flat[:N_TACTILE_CHANNELS].copy(),
            "phase": flat[N_TACTILE_CHANNELS:N_TACTILE_CHANNELS + 2].copy(),
            "primitive": self._onehot[prim - 1].copy(),
            "tactile": tac.astype(np.float32),
            "pose": pose.astype(np.float32),
            "wrench": wrench.astype(np.float32),
            "time": np.array([self.sim.time], dtype=np.float32),
        }

    def reward_terms(self, paint_delta: float, flat_contact: float, misalignment_deg: float,
                     action, primitive: int) -> tuple[float, float, float, float]:
        """The four reward terms of one step (see the class docstring), from its metrics.

        Parameters
        ----------
        paint_delta : float
            Fraction of the path's paint removed during the step.
        flat_contact : float
            Flat-contact fraction of the edge after the step.
        misalignment_deg : float
            Roll misalignment of the blade after the step [deg].
        action : sequence of float
            The (clipped) action of the step.
        primitive : int
            The primitive the step ran in.

        Returns
        -------
        (paint, flat_contact, misalignment, action) : tuple of float
        """
        w = self.weights
        contact = primitive >= 2
        r_paint = w["paint_reward_weight"] * paint_delta
        r_flat = w["flat_contact_reward_weight"] * flat_contact * self.dt if contact else 0.0
        r_mis = -w["misalignment_cost_weight"] * abs(misalignment_deg) * self.dt \
            if contact else 0.0
        r_act = -w["action_cost_weight"] * sum(float(c) * float(c) for c in action) * self.dt \
            if primitive in self.coupled_primitives else 0.0
        return r_paint, r_flat, r_mis, r_act

    def _info(self, reward_terms, n_clipped: int, primitive: int, success: bool) -> dict:
        sim = self.sim
        r_paint, r_flat, r_mis, r_act = reward_terms
        return {
            "roll_misalignment_deg": float(sim.misalignment_deg),
            "paint_removed": float(sim.paint_fraction),
            "flat_contact": float(sim.flat_contact_fraction),
            "tilt_deg": self._tilt_deg[0],
            "pitch_deg": self._tilt_deg[1],
            "primitive": int(primitive),
            "is_success": bool(success),
            "reward_paint": float(r_paint),
            "reward_flat_contact": float(r_flat),
            "reward_misalignment": float(r_mis),
            "reward_action": float(r_act),
            "sim_unstable": bool(sim.sim_unstable),
            "action_clipped": int(n_clipped),
            "action_clipped_total": int(self._clipped_total),
            "time": float(sim.time),
            "tool_slip_mm": float(sim.tool_slip_mm),
            "tool_lost": bool(sim.tool_slip_mm > self.tool_lost_mm),
        }

    # ------------------------------------------------------------------ privileged
    def privileged_state(self) -> dict[str, Any]:
        """Ground truth for reference controllers (the oracle); not part of the observation.

        Returns
        -------
        dict
            ``roll``, ``pitch``: board tilt [rad]; ``misalignment``: true roll
            misalignment of the blade [rad]; ``goal_offset``: (3,) rotation vector
            [rad] of the evolving goal relative to the primitive's steady-state goal
            (what the DMP's own spring still pulls towards); ``primitive``; ``coupled``;
            ``time_coupled``: time since the first coupled primitive of the skill started
            [s] (lead-in included; 0 before it).
        """
        st = self.stepper
        prim = st.primitive
        t_couple = 0.0
        if self.coupled_primitives:
            start = self.skill.primitive_starts()[self.coupled_primitives[0] - 1]
            t_couple = max(0.0, self.sim.time - start * self.skill.dt)
        return {
            "time_coupled": t_couple,
            "roll": math.radians(self._tilt_deg[0]),
            "pitch": math.radians(self._tilt_deg[1]),
            "misalignment": math.radians(self.sim.misalignment_deg),
            "goal_offset": st.goal_offset(),
            "primitive": prim,
            "coupled": prim in self.coupled_primitives and not st.done,
        }

    def decode_observation(self, obs) -> tuple[np.ndarray, float, float, int]:
        """``(dS [counts] (38,) float64, p, u, primitive)`` from a flat or dict observation.

        The inverse of the observation scaling, for feedback models that work in the
        paper's units (e.g. a PMNN trained on ``dS`` in counts with its own phase kernels).
        """
        if isinstance(obs, dict):
            ds, (p, u), onehot = obs["dS"], obs["phase"], obs["primitive"]
        else:
            obs = np.asarray(obs)
            n = N_TACTILE_CHANNELS
            ds, p, u, onehot = obs[:n], obs[n], obs[n + 1], obs[n + 2:]
        return (np.asarray(ds, dtype=np.float64) * self.tactile_scale, float(p), float(u),
                int(np.argmax(onehot)) + 1)

    def coupling_from_action(self, action: np.ndarray) -> np.ndarray:
        """The 6-D coupling ``[pos x y z (m), rot x y z (rad)]`` an action applies."""
        c = np.zeros(6)
        c[self._dims] = np.clip(np.asarray(action, dtype=np.float64), -1, 1) * self._scales
        return c

    def action_from_coupling(self, coupling: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`coupling_from_action` for the coupled dims (float32, unclipped)."""
        c = np.asarray(coupling, dtype=np.float64).reshape(6)
        return (c[self._dims] / self._scales).astype(np.float32)

    # ------------------------------------------------------------------ render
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

        prim, j = self._obs_index()
        tac = self.sim.tactile
        model = self.sim.tactile_model
        c = self._applied_coupling()
        return draw_tactile_column(
            tac - self._expected[prim - 1][j],
            saturated=saturated_electrodes(tac, model.baseline,
                                           response_range=model.config.response_range),
            primitive=prim, phase=self._phase[prim - 1][0][j],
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
