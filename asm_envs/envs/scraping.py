"""``TiltBoardScraping``: run the learned scraping skill with agent-chosen DMP coupling terms.

The env is a Gymnasium shell around two pieces: a :class:`~asm_envs.envs.task.ScrapingTask`
(spaces, observation and action units, reward terms, success; no MuJoCo) and a
:class:`~asm_envs.sim.ScrapingSim` (the physics and the tactile sensor). It owns the
episode: the tilt draw, the lead-in (with the free-air prefix of
:mod:`asm_envs.envs.free_air`), the online skill integration, the info, and rendering.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from asm_envs._checks import check_int, fail, require
from asm_envs.demos.skill_build import DEFAULT_SESSION_UNROLLS
from asm_envs.envs.config import (
    TiltDistribution,
    check_choice,
    check_finite,
)
from asm_envs.envs.free_air import FREE_AIR_MARGIN_STEPS, probe_free_air_prefix
from asm_envs.envs.pickling import EzPickleWithSpec
from asm_envs.envs.rendering import PanelRendering, RenderFrame, check_render_args
from asm_envs.envs.sessions import new_session
from asm_envs.envs.step_info import privileged_state, step_info
from asm_envs.envs.task import (
    TACTILE_MAX_COUNTS,
    TACTILE_SCALE_RANGE,
    Action,
    DictObservation,
    FlatObservation,
    Observation,
    ScrapingTask,
    load_skill,
    u_min,
)
from asm_envs.sim.session import SessionRandomization, resolve_session_randomization
from asm_envs.sim.simulator import TOOL_LOST_SLIP_MM, FreeAirState, ScrapingSim, SimConfig
from asm_envs.skills import SkillMemory, SkillStepper

__all__ = [
    "FREE_AIR_MARGIN_STEPS",
    "TACTILE_MAX_COUNTS",
    "TACTILE_SCALE_RANGE",
    "Action",
    "DictObservation",
    "EzPickleWithSpec",
    "FlatObservation",
    "Observation",
    "RenderFrame",
    "TiltBoardScrapingEnv",
    "u_min",
]



_LEAD_INS = ("nominal", "oracle")


class _FromTask:
    """A read-only env attribute that is its task's (the env keeps the names it always had)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        return self if obj is None else getattr(obj.task, self.name)


class TiltBoardScrapingEnv(PanelRendering, gym.Env[Observation, Action], EzPickleWithSpec):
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

    Spaces, reward and success
    --------------------------
    The env's :attr:`task` (:class:`~asm_envs.envs.task.ScrapingTask`, no MuJoCo) defines
    them; its docstring has the tables. In short: the action is the normalised coupling
    term (``Box(-1, 1, (n_act,))``, clipped and counted in ``info["action_clipped"]``; NaN
    or inf raises ``ValueError``); the flat observation is ``dS / tactile_scale``, the
    phase ``(p, u)`` and the one-hot primitive (``obs_mode="dict"`` adds the raw counts,
    pose, wrench and time); the dense reward pays paint and flat contact and charges the
    misalignment and the action; ``info["is_success"]`` is set on the last step.

    The env's methods of the same names (:meth:`decode_observation`,
    :meth:`action_from_coupling`, :meth:`coupling_from_action`, :meth:`reward_terms`,
    :meth:`observation_from_tactile`) delegate to the task.

    Info
    ----
    Besides the metrics and reward terms, every ``info`` (reset's too) carries the
    coupling term the step applied, ``info["coupling"]`` ((6,) float64, ``[pos x y z (m),
    rot x y z (rad)]``, zero in uncoupled primitives; after a reset, the one the lead-in
    left), and the observation's deviation in counts, ``info["dS"]`` ((n,) float64, what
    :meth:`decode_observation` returns), so that no caller has to convert them again.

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
        "lead-in"). ``TiltBoardScrapingPrim2-v2`` uses (2,), ``...Prim3-v2`` (3,).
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
    tool_lost_mm : float, default 20
        Slip of the tool in the grasp [mm] beyond which the episode is truncated
        with ``info["tool_lost"] = True``, in (0, 1000]
        (:data:`asm_envs.sim.simulator.TOOL_LOST_SLIP_MM`).
    obs_mode, tactile_scale, orientation_scale, position_scale : optional
        The task's observation mode and scales (:class:`~asm_envs.envs.task.ScrapingTask`:
        ``"flat"``, 100 counts per unit, 60 rad and 1 m per unit action).
    paint_reward_weight, flat_contact_reward_weight : float, default 10, 1
    misalignment_cost_weight, action_cost_weight : float, default 0.2, 0.1
    success_paint_fraction, success_misalignment_deg : float, default 0.9, 1
        The task's reward weights and success thresholds.
    sim_config : asm_envs.sim.SimConfig, optional
        Simulator configuration (scene, tactile sensor, controllers); its control and
        tactile rates must be the skill's (300 Hz, every 3rd step), and its tactile
        sensor (chosen by the type of ``sim_config.tactile``) the one the skill's
        ``S_expected`` was fitted with (the same channel count).
    randomize_sessions : bool or SessionRandomization, default False
        Session-level randomisation (:mod:`asm_envs.sim.session`): each reset draws a
        session around ``sim_config`` (per-electrode gains and resting values, the
        fingers' sensitivity, the grip force, the blade's place in the grasp) from the
        env's generator, so from the reset's seed, and runs the episode in a simulator
        built for it; :attr:`session` holds the drawn values. True uses the default
        :class:`~asm_envs.sim.SessionRandomization` ranges; False (the default) keeps one
        simulator, bit for bit as before. The draw does not read the tilt: the tilt still
        reaches the counts only through the contact physics. The free-air prefix of the
        lead-in depends on the grasp, so with randomisation ``fast_lead_in`` has no effect
        (the lead-in is simulated). What a session costs per reset is measured in
        :mod:`asm_envs.envs.sessions`.
    session_expected_unrolls : int, default 3
        With ``randomize_sessions``, the observation's ``dS`` is taken against the
        session's own ``S_expected``, as on the robot and as in the datasets collected
        with sessions: at each reset the skill's nominal plan is unrolled this many times
        at 0 deg in the session's simulator and fitted by the sensor-trace DMP
        (:func:`asm_envs.demos.session_expected_skill`, seeded from the session's seed;
        the plan and the phase stay the skill's). ``0`` keeps the skill's ``S_expected``
        for every session: then ``dS`` also carries the session's gains on the whole
        nominal contact response. No effect without ``randomize_sessions``. The default
        is on because a ``dS`` against the shipped ``S_expected`` is not what a feedback
        model trained on a session dataset reads; pass 0 where only the speed matters (the
        cost, about 0.5 s per unroll, and the accuracy of 1, 3 or 15 unrolls are in
        :mod:`asm_envs.envs.sessions`). The task's
        :attr:`~asm_envs.envs.task.ScrapingTask.expected_skill` is the session's skill,
        :attr:`session_seed` its seed. An unroll that goes numerically unstable raises
        ``RuntimeError`` at the reset (the session is not usable; none did in the ranges
        the physics was checked in).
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
    Nothing is drawn unless a frame is asked for. A frame puts the ``render_panels``
    side by side: the ``camera`` view (``"scene"``), the contact camera along the stroke
    (``"contact"``) and both BioTacs' electrode maps of ``dS`` with an overlay strip
    (``"tactile"``, needs Pillow); ``rgb_array`` returns it, ``human`` shows it in one GLFW
    window. See :class:`~asm_envs.envs.rendering.PanelRendering`.

    Pickling
    --------
    Pickling and :func:`copy.deepcopy` go through :class:`EzPickleWithSpec`: the
    copy is rebuilt from the constructor arguments (and keeps ``spec``), not from the
    MuJoCo state; reset it before stepping.

    Version history
    ---------------
    v2, the robot's own grasp (issue 30). The ids' history is in the package docstring
    (``help(asm_envs)``, "Version history").
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    # the task's configuration, under the env's old attribute names
    skill: SkillMemory = _FromTask()  # type: ignore[assignment]
    episode_primitives: tuple[int, ...] = _FromTask()  # type: ignore[assignment]
    coupled_primitives: tuple[int, ...] = _FromTask()  # type: ignore[assignment]
    coupling: str = _FromTask()  # type: ignore[assignment]
    obs_mode: str = _FromTask()  # type: ignore[assignment]
    tactile_scale: float = _FromTask()  # type: ignore[assignment]
    orientation_scale: float = _FromTask()  # type: ignore[assignment]
    position_scale: float = _FromTask()  # type: ignore[assignment]
    weights: dict[str, float] = _FromTask()  # type: ignore[assignment]
    success_paint_fraction: float = _FromTask()  # type: ignore[assignment]
    success_misalignment_deg: float = _FromTask()  # type: ignore[assignment]
    u_min: float = _FromTask()  # type: ignore[assignment]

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
        randomize_sessions: bool | SessionRandomization = False,
        session_expected_unrolls: int = DEFAULT_SESSION_UNROLLS,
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
            sim_config=sim_config, randomize_sessions=randomize_sessions,
            session_expected_unrolls=session_expected_unrolls, render_mode=render_mode,
            width=width, height=height, camera=camera, render_panels=render_panels,
        )
        # ---- validation of the episode's own knobs (before building anything)
        check_choice("lead_in", lead_in, _LEAD_INS)
        if not isinstance(fast_lead_in, bool):
            raise fail("fast_lead_in", fast_lead_in, "True or False", problem="is not a bool")
        panels = check_render_args(render_mode, render_panels, width, height,
                                   modes=self.metadata["render_modes"])
        self.tilt = TiltDistribution(tilt_distribution, roll_range_deg, settings_deg,
                                     pitch_range_deg)
        self.tool_lost_mm = check_finite("tool_lost_mm", tool_lost_mm, low=0.0, high=1000.0,
                                         low_open=True)
        if sim_config is not None and not isinstance(sim_config, SimConfig):
            raise fail("sim_config", sim_config, "None or an asm_envs.sim.SimConfig",
                       problem="is not supported")
        #: The session ranges drawn at each reset, or None (one simulator for every episode).
        self.randomize_sessions = resolve_session_randomization("randomize_sessions",
                                                                randomize_sessions)
        #: Unrolls of each session's own ``S_expected`` (0: the skill's, for every session).
        self.session_expected_unrolls = check_int("session_expected_unrolls",
                                                  session_expected_unrolls, 0)
        self.lead_in = lead_in
        self.fast_lead_in = fast_lead_in
        # free-air prefix of the lead-in: probed at the first reset that needs it
        self._free_air: FreeAirState | None = None
        self._free_air_probed = False
        self.render_mode = render_mode
        self.width, self.height, self.camera = int(width), int(height), str(camera)
        self.render_panels = panels

        # ---- the task (spaces, units, reward; checks its knobs), integrator, simulator
        skill = load_skill(skill)
        #: Spaces, observation and action units, reward terms and success (no MuJoCo).
        self.task = task = ScrapingTask(
            skill, episode_primitives=episode_primitives,
            coupled_primitives=coupled_primitives, coupling=coupling, obs_mode=obs_mode,
            tactile_scale=tactile_scale, orientation_scale=orientation_scale,
            position_scale=position_scale, paint_reward_weight=paint_reward_weight,
            flat_contact_reward_weight=flat_contact_reward_weight,
            misalignment_cost_weight=misalignment_cost_weight,
            action_cost_weight=action_cost_weight, success_paint_fraction=success_paint_fraction,
            success_misalignment_deg=success_misalignment_deg)
        cfg = sim_config if sim_config is not None else SimConfig()
        hz = 1.0 / skill.dt
        require("sim_config.control_hz", cfg.control_hz, abs(cfg.control_hz - hz) <= 1e-9 * hz,
                f"the skill's control rate {hz:g} Hz")
        require("sim_config.tactile.rate_hz", cfg.tactile.rate_hz,
                abs(cfg.tactile.rate_hz * skill.tactile_every - hz) <= 1e-9 * hz,
                f"the skill's tactile rate {hz / skill.tactile_every:g} Hz")
        self.stepper = SkillStepper(skill)
        self.sim = ScrapingSim(sim_config)
        #: The configuration each session is drawn around (``sim_config`` or the default).
        self.base_sim_config = self.sim.config
        #: The current episode's session (:func:`asm_envs.sim.session_values`), or None
        #: without session randomisation.
        self.session: dict[str, Any] | None = None
        #: The seed the current episode's session was drawn from (its ``S_expected`` is
        #: seeded from it too), or None without session randomisation.
        self.session_seed: int | None = None
        n_sensor = self.sim.tactile_model.n_channels
        require("sim_config.tactile", type(cfg.tactile).__name__, n_sensor == task.n_channels,
                f"a sensor of the skill's {task.n_channels} channels (this one has "
                f"{n_sensor}; fit the skill with it: asm_envs.demos.build_skill)")
        self.substeps = task.substeps
        self.dt = task.dt
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.action_space = task.action_space
        self.observation_space = task.observation_space
        self._window = None  # the human window, opened lazily
        self._oracle = None
        self._tilt_deg = (0.0, 0.0)
        self._ended = True
        #: The 6-D coupling term [m, rad] the last env step applied (info["coupling"]).
        self._coupling = [0.0] * 6
        #: Counts resets, so stateful policies notice a new episode.
        self.episode_id = 0

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Start an episode: draw (or set) the tilt, reset the sim and run the lead-in.

        Parameters
        ----------
        seed : int, optional
            Seeds the env's random generator (the tilt draw, the simulator's noise and,
            with ``randomize_sessions``, the session).
        options : dict, optional
            ``roll_deg``, ``pitch_deg``: the board tilt [deg], each within [-20, 20],
            instead of drawing it.

        Returns
        -------
        observation : ndarray of float32, shape (n + 5,), or dict of ndarray
            The first observation (see the class docstring).
        info : dict
            The step info keys with zero reward terms.
        """
        super().reset(seed=seed)
        roll, pitch = self._tilt_deg = self.tilt.draw(self.np_random, options)
        self.episode_id += 1
        sim_seed = int(self.np_random.integers(2**32))
        if self.randomize_sessions is not None:
            # after the tilt and noise draws, so that a seed gives the same first tilt and
            # noise with and without sessions; the draw never sees the tilt
            self._new_session(int(self.np_random.integers(2**32)))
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
        self._coupling = [0.0] * 6
        self._zero = np.zeros(self.task.n_act)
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
                          success=False, obs=obs)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _new_session(self, seed: int) -> None:
        """Draw a session from ``seed`` and put a simulator built for it in place.

        With ``session_expected_unrolls``, the task's ``S_expected`` becomes the session's
        own (:func:`asm_envs.demos.session_expected_skill`, seeded from ``seed``). The old
        simulator's renderer and the ``human`` window (which holds the old model) are
        released; the window reopens on the next render.
        """
        assert self.randomize_sessions is not None  # only called with randomisation on
        compiled = self.sim.compiled
        if self._window is not None:
            self._window.close()
            self._window = None
        self.sim.close()
        self.sim, self.session, expected = new_session(
            self.base_sim_config, seed, self.randomize_sessions, compiled=compiled,
            skill=self.skill, expected_unrolls=self.session_expected_unrolls)
        self.session_seed = seed
        if expected is not None:
            self.task.set_expected_traces(expected)

    def _free_air_prefix(self) -> FreeAirState | None:
        """The lead-in's free-air prefix, probed once; None where it does not apply.

        See :func:`asm_envs.envs.free_air.probe_free_air_prefix`; it applies with
        ``fast_lead_in`` and an uncoupled primitive 1, and not with session randomisation
        (the prefix is the grasp's, which each session changes).
        """
        if self._free_air_probed:
            return self._free_air
        self._free_air_probed = True
        if not self.fast_lead_in or 1 in self.coupled_primitives \
                or self.randomize_sessions is not None:
            return None
        self._free_air = probe_free_air_prefix(self.sim, self.stepper, self._advance,
                                               self.task.n_act)
        return self._free_air

    # ------------------------------------------------------------------ step
    def _advance(self, action: list[float]) -> int:
        """Run one env step (3 control steps) with a clipped action; returns its primitive."""
        prim = self.stepper.primitive
        c = self._coupling = self.task.coupling_term(action, prim)
        force = prim >= 2
        sim, st = self.sim, self.stepper
        for _ in range(self.substeps):
            sim.step(st.pose_view(), force_control=force, roll_compliance=False)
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
        observation : ndarray of float32, shape (n + 5,), or dict of ndarray
            The observation after the step.
        reward : float
            The dense reward (see the class docstring).
        terminated : bool
            The last primitive of ``episode_primitives`` has completed.
        truncated : bool
            The physics diverged (``info["sim_unstable"]``).
        info : dict
            Metrics, reward terms, ``is_success``, the clipping counts, the coupling term
            applied and the observation's ``dS`` in counts.

        Raises
        ------
        ValueError
            If ``action`` has the wrong shape or holds NaN or inf.
        RuntimeError
            If the episode has ended (call :meth:`reset`).
        """
        if self._ended:
            raise RuntimeError("the episode has ended; call reset()")
        clipped, n_clipped = self.task.clip_action(action)
        self._clipped_total += n_clipped
        prim = self._advance(clipped)
        sim, task = self.sim, self.task
        paint = sim.paint_fraction
        mis = sim.misalignment_deg
        r_paint, r_flat, r_mis, r_act = task.reward_terms(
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
        success = terminated and task.is_success(paint, self._mis_sum, self._mis_n, mis)
        self._ended = terminated or truncated
        reward = r_paint + r_flat + r_mis + r_act
        obs = self._observation()
        info = self._info((r_paint, r_flat, r_mis, r_act), n_clipped, prim, success, obs)
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), terminated, truncated, info

    # ------------------------------------------------------------------ observation
    def observation_from_tactile(self, tactile: np.ndarray, primitive: int, sample: int
                                 ) -> np.ndarray:
        """The flat observation for given counts at a point of the skill.

        :meth:`ScrapingTask.observation_from_tactile` (the env's own observation function,
        exposed so that recorded demos can be put in the env's observation space).
        """
        return self.task.observation_from_tactile(tactile, primitive, sample)

    def _observation(self) -> Observation:
        task, sim = self.task, self.sim
        prim, j = task.obs_index(self.stepper)
        if task.obs_mode == "flat":
            return task.flat_observation(sim.tactile, prim, j)
        return task.dict_observation(sim.tactile, prim, j, pose=sim.pose, wrench=sim.wrench,
                                     time=sim.time)

    def reward_terms(self, paint_delta: float, flat_contact: float, misalignment_deg: float,
                     action: Any, primitive: int) -> tuple[float, float, float, float]:
        """The four reward terms of one step (:meth:`ScrapingTask.reward_terms`)."""
        return self.task.reward_terms(paint_delta, flat_contact, misalignment_deg, action,
                                      primitive)

    def _info(self, reward_terms: tuple[float, float, float, float], n_clipped: int,
              primitive: int, success: bool, obs: Observation) -> dict[str, Any]:
        return step_info(self.sim, self.task, obs, reward_terms=reward_terms,
                         n_clipped=n_clipped, clipped_total=self._clipped_total,
                         primitive=primitive, success=success, tilt_deg=self._tilt_deg,
                         tool_lost_mm=self.tool_lost_mm, coupling=self._coupling)

    # ------------------------------------------------------------------ privileged
    def privileged_state(self) -> dict[str, Any]:
        """Ground truth for reference controllers (the oracle); not part of the observation.

        :func:`asm_envs.envs.step_info.privileged_state`: the tilt, the true misalignment
        and the goal offset [rad], the primitive, whether it is coupled, and the time since
        the first coupled primitive started [s].
        """
        return privileged_state(self.sim, self.stepper, self.skill, self.coupled_primitives,
                                self._tilt_deg)

    def decode_observation(self, obs: Any) -> tuple[np.ndarray, float, float, int]:
        """``(dS [counts] (n,) float64, p, u, primitive)``: the observation in the paper's units.

        :meth:`ScrapingTask.decode_observation`.
        """
        return self.task.decode_observation(obs)

    def coupling_from_action(self, action: npt.ArrayLike) -> np.ndarray:
        """The 6-D coupling ``[pos x y z (m), rot x y z (rad)]`` an action applies."""
        return self.task.coupling_from_action(action)

    def action_from_coupling(self, coupling: npt.ArrayLike) -> np.ndarray:
        """Inverse of :meth:`coupling_from_action` for the coupled dims (float32, unclipped)."""
        return self.task.action_from_coupling(coupling)

