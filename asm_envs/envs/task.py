"""``ScrapingTask``: the scraping task without MuJoCo (spaces, units, observation, reward).

The Gymnasium env (:class:`~asm_envs.envs.scraping.TiltBoardScrapingEnv`) is a shell
around a task and a :class:`~asm_envs.sim.ScrapingSim`, as dm_control's ``Task`` sits
beside its ``Physics``. The task holds everything that is arithmetic on the skill's
tables, so that code which only converts units needs no simulator:

* the spaces (:attr:`ScrapingTask.action_space`, :attr:`ScrapingTask.observation_space`);
* the observation function (:meth:`~ScrapingTask.flat_observation`,
  :meth:`~ScrapingTask.dict_observation`, :meth:`~ScrapingTask.observation_from_tactile`)
  and its inverse :meth:`~ScrapingTask.decode_observation`;
* the action units (:meth:`~ScrapingTask.coupling_from_action`,
  :meth:`~ScrapingTask.action_from_coupling`, :meth:`~ScrapingTask.coupling_term`);
* the reward terms (:meth:`~ScrapingTask.reward_terms`) and success
  (:meth:`~ScrapingTask.is_success`).

The policies (:mod:`asm_envs.envs.policies`, ``feedback_models.policy.CouplingPolicy``),
the Minari export and the baselines take a task (:func:`task_of` finds an env's).

Units: ``dS`` in counts (observations carry ``dS / tactile_scale``), coupling terms in m
(positions) and rad (rotations), times in s, angles in deg where the name says ``_deg``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from asm_envs._checks import check_int, fail, require
from asm_envs.constants import ADC_MAX_COUNTS
from asm_envs.envs.config import (
    COUPLING_DIMS,
    OBS_MODES,
    check_choice,
    check_finite,
    check_primitives,
)
from asm_envs.skills import SkillMemory, SkillStepper, load_default_skill

__all__ = [
    "TACTILE_MAX_COUNTS",
    "TACTILE_SCALE_RANGE",
    "Action",
    "DictObservation",
    "FlatObservation",
    "Observation",
    "ScrapingTask",
    "load_skill",
    "task_of",
    "u_min",
]

#: Largest 12-bit tactile reading [counts] (:data:`asm_envs.constants.ADC_MAX_COUNTS`).
TACTILE_MAX_COUNTS = float(ADC_MAX_COUNTS)
#: Allowed ``tactile_scale`` [counts per observation unit]: the float32 observation and its
#: bounds ``+-2 (4095 + 1) / tactile_scale`` stay finite and far from float32's range.
TACTILE_SCALE_RANGE = (1e-3, 1e6)

#: ``obs_mode="flat"`` observation: ``(n_channels + 5,)`` float32.
FlatObservation: TypeAlias = npt.NDArray[np.float32]
#: ``obs_mode="dict"`` observation: key -> float32 array (see :class:`ScrapingTask`).
DictObservation: TypeAlias = dict[str, npt.NDArray[np.float32]]
#: Observation of either mode (the env's ``ObsType``).
Observation: TypeAlias = FlatObservation | DictObservation
#: Action of the action space (the env's ``ActType``); ``step`` accepts any array-like.
Action: TypeAlias = npt.NDArray[np.float32]


def u_min(skill: SkillMemory) -> float:
    """Smallest phase velocity ``-(a_u / 2) / e`` of the skill's canonical system."""
    return -0.5 * skill.primitives[0].canonical.alpha_u / math.e


def load_skill(skill: SkillMemory | str | Path | None = None) -> SkillMemory:
    """The skill a task runs: a :class:`SkillMemory`, a skill file, or None (the shipped one).

    Raises
    ------
    ValueError
        If ``skill`` is of another type, or has no expected tactile traces (``S_expected``,
        fitted by :func:`asm_envs.demos.build_skill`).
    """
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
    return skill


class ScrapingTask:
    """Spaces, observation and action units, reward terms and success of the scraping task.

    The tables on the 100 Hz grid are computed once from the skill: ``S_expected`` per
    primitive (:meth:`SkillMemory.expected_tactile`) and the exact canonical-system phase
    ``(p, u)`` of every sample. :meth:`set_expected_traces` swaps the ``S_expected`` tables
    for another skill's of the same motion (a session's own, see
    :func:`asm_envs.demos.session_expected_skill`); :attr:`expected_skill` is the skill
    they come from.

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
    ``Box(float32, (n + 5,))``, ``n = n_channels``; with the BioTac sensor ``n = 38``:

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
    ``Dict`` with ``dS`` (n), ``phase`` (2: p, u), ``primitive`` (3, one-hot),
    ``tactile`` (n raw counts), ``pose`` (7: actual TCP ``x y z qw qx qy qz``,
    m), ``wrench`` (6: F/T at the TCP, hand frame, N and N m) and ``time``
    (1: s since the skill started), all float32.

    Reward (dense; weights are kwargs; ``dt = 0.01`` s)
    ---------------------------------------------------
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

    Parameters
    ----------
    skill : SkillMemory, str, Path or None
        The skill, or a skill file; None loads the shipped default (:func:`load_skill`).
    n_channels : int, optional
        Tactile channels of the sensor the task reads; must be the skill's (its
        ``S_expected`` columns). Default: the skill's.
    episode_primitives : tuple of int, default (1, 2, 3)
        Contiguous primitives one episode runs.
    coupled_primitives : tuple of int, default (2, 3)
        Primitives in which the action is applied.
    coupling : {"roll", "orientation", "pose"}, default "roll"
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
    paint_reward_weight, flat_contact_reward_weight : float, default 10, 1
    misalignment_cost_weight, action_cost_weight : float, default 0.2, 0.1
    success_paint_fraction : float, default 0.9
    success_misalignment_deg : float, default 1
    """

    def __init__(
        self,
        skill: SkillMemory | str | Path | None = None,
        *,
        n_channels: int | None = None,
        episode_primitives: tuple[int, ...] = (1, 2, 3),
        coupled_primitives: tuple[int, ...] = (2, 3),
        coupling: str = "roll",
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
    ) -> None:
        check_choice("coupling", coupling, tuple(COUPLING_DIMS))
        check_choice("obs_mode", obs_mode, OBS_MODES)
        ep = check_primitives("episode_primitives", episode_primitives)
        require("episode_primitives", episode_primitives,
                list(ep) == list(range(ep[0], ep[-1] + 1)),
                "contiguous primitives, e.g. (1, 2, 3), (2,), (3,)")
        self.episode_primitives = ep
        self.coupled_primitives = check_primitives("coupled_primitives", coupled_primitives,
                                                   allow_empty=True)
        self.tactile_scale = check_finite("tactile_scale", tactile_scale,
                                          low=TACTILE_SCALE_RANGE[0], high=TACTILE_SCALE_RANGE[1])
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
        self.skill = skill = load_skill(skill)
        self.coupling = coupling
        self.obs_mode = obs_mode
        # The scales' bounds come from the skill's springs: C / (a b) is the steady offset.
        ab_rot = min(p.quat.alpha * p.quat.beta for p in skill.primitives)
        ab_pos = min(p.pos.alpha * p.pos.beta for p in skill.primitives)
        self.orientation_scale = check_finite("orientation_scale", orientation_scale, low=0.0,
                                              high=math.pi * ab_rot, low_open=True)
        self.position_scale = check_finite("position_scale", position_scale, low=0.0,
                                           high=0.1 * ab_pos, low_open=True)
        #: Control steps per env step (the skill's ``tactile_every``).
        self.substeps = skill.tactile_every
        #: Env step [s] (one tactile period).
        self.dt = skill.tactile_dt

        # per-primitive tables on the 100 Hz grid: S_expected, p, u
        #: The skill whose ``S_expected`` the observation's ``dS`` is taken against.
        self.expected_skill = skill
        self.expected = [skill.expected_tactile(i) for i in (1, 2, 3)]
        n_skill = int(self.expected[0].shape[1])
        if n_channels is None:
            n_channels = n_skill
        n_channels = check_int("n_channels", n_channels, 1)
        require("n_channels", n_channels, n_channels == n_skill,
                f"the skill's {n_skill} S_expected channels (fit the skill with this sensor: "
                "asm_envs.demos.build_skill)")
        #: Tactile channels of ``dS`` and of the raw counts.
        self.n_channels = n_channels
        #: Per primitive, the phase ``(p, u)`` of each 100 Hz sample, as lists of floats.
        self.phase: list[tuple[list[float], list[float]]] = []
        for i, prim in enumerate(skill.primitives, start=1):
            m = prim.n_steps // self.substeps + 1
            p, u = skill.phase(i, np.arange(m) * self.dt)
            self.phase.append((p.tolist(), u.tolist()))
        self._dims = np.array(COUPLING_DIMS[coupling])
        self._scales = np.where(self._dims < 3, self.position_scale, self.orientation_scale)
        self._onehot = np.eye(3, dtype=np.float32)
        self._dims_l, self._scales_l = self._dims.tolist(), self._scales.tolist()
        #: Entries of an action.
        self.n_act = len(self._dims)

        # ---- spaces
        self.action_space = spaces.Box(-1.0, 1.0, (self.n_act,), dtype=np.float32)
        ds_lim = 2.0 * (TACTILE_MAX_COUNTS + 1.0) / self.tactile_scale
        _check_expected_range("skill S_expected range", self.expected)
        self._inv_scale = 1.0 / self.tactile_scale
        self._expected_scaled = [e * self._inv_scale for e in self.expected]
        self.u_min = u_min(skill)
        n = n_channels
        low = np.r_[np.full(n, -ds_lim), 0.0, self.u_min - 1e-3, np.zeros(3)]
        high = np.r_[np.full(n, ds_lim), 1.0, 0.0, np.ones(3)]
        flat = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self.observation_space: spaces.Space[Any]
        if obs_mode == "flat":
            self.observation_space = flat
        else:
            f32 = np.float32
            self.observation_space = spaces.Dict({
                "dS": spaces.Box(-ds_lim, ds_lim, (n,), dtype=f32),
                "phase": spaces.Box(np.array([0.0, self.u_min - 1e-3], f32),
                                    np.array([1.0, 0.0], f32), dtype=f32),
                "primitive": spaces.Box(0.0, 1.0, (3,), dtype=f32),
                "tactile": spaces.Box(0.0, TACTILE_MAX_COUNTS, (n,), dtype=f32),
                "pose": spaces.Box(np.array([-2, -2, -2, -1, -1, -1, -1], f32),
                                   np.array([2, 2, 2, 1, 1, 1, 1], f32), dtype=f32),
                "wrench": spaces.Box(-1e4, 1e4, (6,), dtype=f32),
                "time": spaces.Box(0.0, 1e3, (1,), dtype=f32),
            })

    def set_expected_traces(self, skill: SkillMemory | None) -> None:
        """Take the observation's ``dS`` against ``skill``'s ``S_expected`` from now on.

        For a session of the robot, which runs this task's skill but expects its own touch
        (:func:`asm_envs.demos.session_expected_skill`); the plan, phase, spaces and
        rewards stay the task's. The observation space's ``dS`` bounds hold for any
        ``S_expected`` in the checked range, so they do not change.

        Parameters
        ----------
        skill : SkillMemory or None
            A skill with expected traces, of the same primitives' step counts and channels
            as :attr:`skill`; None goes back to :attr:`skill`'s own.

        Raises
        ------
        ConfigError
            A ``ValueError`` if ``skill`` has no expected traces, other primitive lengths,
            another channel count, or an ``S_expected`` outside the checked range.
        """
        if skill is None:
            skill = self.skill
        if not isinstance(skill, SkillMemory) or not skill.has_expected_traces:
            raise fail("skill", skill, "None or a SkillMemory with expected traces (e.g. "
                       "asm_envs.demos.session_expected_skill)", problem="is not supported")
        steps = [p.n_steps for p in skill.primitives]
        require("skill primitive n_steps", steps,
                steps == [p.n_steps for p in self.skill.primitives] and
                skill.tactile_every == self.substeps,
                f"the task's {[p.n_steps for p in self.skill.primitives]} (the same motion)")
        expected = [skill.expected_tactile(i) for i in (1, 2, 3)]
        n_ch = int(expected[0].shape[1])
        require("skill S_expected channels", n_ch, n_ch == self.n_channels,
                f"the task's {self.n_channels}")
        _check_expected_range("skill S_expected range", expected)
        self.expected_skill = skill
        self.expected = expected
        self._expected_scaled = [e * self._inv_scale for e in expected]

    # ------------------------------------------------------------------ observation
    def obs_index(self, stepper: SkillStepper) -> tuple[int, int]:
        """``(primitive, 100 Hz sample)`` the observation refers to at the stepper's state.

        After the episode's last primitive (or the skill) has ended it is that
        primitive's last sample.
        """
        last = self.episode_primitives[-1]
        if stepper.done or stepper.primitive > last:
            p = min(last, 3)
            return p, self.skill.primitives[p - 1].n_steps // self.substeps
        return stepper.primitive, stepper.k // self.substeps

    def observation_from_tactile(self, tactile: np.ndarray, primitive: int, sample: int
                                 ) -> FlatObservation:
        """The flat observation for given counts at a point of the skill (checked).

        The task's observation function, so that recorded demos can be put in the env's
        observation space (the Minari export does this).

        Parameters
        ----------
        tactile : ndarray, shape (n_channels,)
            Tactile counts.
        primitive : {1, 2, 3}
            Current primitive.
        sample : int
            100 Hz sample index since the primitive started (0 = its first step).

        Returns
        -------
        ndarray of float32, shape (n_channels + 5,)
        """
        check_choice("primitive", primitive, (1, 2, 3))
        n = len(self.phase[primitive - 1][0])
        check_int("sample", sample, 0, n - 1)
        return self.flat_observation(np.asarray(tactile), primitive, sample)

    def flat_observation(self, tac: np.ndarray, prim: int, j: int) -> FlatObservation:
        """The flat observation of counts ``tac`` at sample ``j`` of primitive ``prim``.

        No argument checks (the env's hot path; :meth:`observation_from_tactile` checks).
        """
        # tactile in [0, 4095] and S_expected within the checked table range keep dS
        # inside the space bounds, so no per-step clip is needed
        n = self.n_channels
        obs = np.empty(n + 5, dtype=np.float32)
        obs[:n] = tac * self._inv_scale - self._expected_scaled[prim - 1][j]
        obs[n] = self.phase[prim - 1][0][j]
        obs[n + 1] = self.phase[prim - 1][1][j]
        obs[n + 2:] = self._onehot[prim - 1]
        return obs

    def dict_observation(self, tac: np.ndarray, prim: int, j: int, *, pose: np.ndarray,
                         wrench: np.ndarray, time: float) -> DictObservation:
        """The ``obs_mode="dict"`` observation (see the class docstring).

        Parameters
        ----------
        tac : ndarray, shape (n_channels,)
            Tactile counts.
        prim, j : int
            Primitive and its 100 Hz sample.
        pose : ndarray, shape (7,)
            Actual TCP pose ``[x, y, z, qw, qx, qy, qz]`` [m]; non-finite entries and
            positions beyond +-2 m are mapped into the space.
        wrench : ndarray, shape (6,)
            F/T at the TCP, hand frame [N, N m]; clipped to +-1e4.
        time : float
            Time since the skill started [s].
        """
        flat = self.flat_observation(tac, prim, j)
        n = self.n_channels
        pose = np.nan_to_num(pose, nan=0.0, posinf=2.0, neginf=-2.0)
        pose[:3] = np.clip(pose[:3], -2.0, 2.0)
        wrench = np.clip(np.nan_to_num(wrench), -1e4, 1e4)
        return {
            "dS": flat[:n].copy(),
            "phase": flat[n:n + 2].copy(),
            "primitive": self._onehot[prim - 1].copy(),
            "tactile": tac.astype(np.float32),
            "pose": pose.astype(np.float32),
            "wrench": wrench.astype(np.float32),
            "time": np.array([time], dtype=np.float32),
        }

    def decode_observation(self, obs: Any) -> tuple[np.ndarray, float, float, int]:
        """``(dS [counts] (n_channels,) float64, p, u, primitive)`` of a flat or dict obs.

        The inverse of the observation scaling, for feedback models that work in the
        paper's units (e.g. a PMNN trained on ``dS`` in counts with its own phase kernels).
        """
        if isinstance(obs, dict):
            ds, (p, u), onehot = obs["dS"], obs["phase"], obs["primitive"]
        else:
            obs = np.asarray(obs)
            n = self.n_channels
            ds, p, u, onehot = obs[:n], obs[n], obs[n + 1], obs[n + 2:]
        return (np.asarray(ds, dtype=np.float64) * self.tactile_scale, float(p), float(u),
                int(np.argmax(onehot)) + 1)

    def ds_counts(self, obs: Any) -> np.ndarray:
        """The ``dS`` of an observation in counts (n_channels,) float64, as decoded."""
        ds = obs["dS"] if isinstance(obs, dict) else np.asarray(obs)[:self.n_channels]
        return np.asarray(ds, dtype=np.float64) * self.tactile_scale

    # ------------------------------------------------------------------ actions
    def coupling_from_action(self, action: npt.ArrayLike) -> np.ndarray:
        """The 6-D coupling ``[pos x y z (m), rot x y z (rad)]`` an action applies."""
        c = np.zeros(6)
        c[self._dims] = np.clip(np.asarray(action, dtype=np.float64), -1, 1) * self._scales
        return c

    def action_from_coupling(self, coupling: npt.ArrayLike) -> np.ndarray:
        """Inverse of :meth:`coupling_from_action` for the coupled dims (float32, unclipped)."""
        c = np.asarray(coupling, dtype=np.float64).reshape(6)
        return (c[self._dims] / self._scales).astype(np.float32)

    def clip_action(self, action: npt.ArrayLike) -> tuple[list[float], int]:
        """The action's entries clipped to [-1, 1] as Python floats, and how many were clipped.

        Numeric dtypes only (bool, integer, float: what ``Box.contains`` can cast to
        float32); a string such as ``"0.5"`` is rejected, not parsed.

        Raises
        ------
        ValueError
            If ``action`` is not numeric, has the wrong shape, or holds NaN or inf.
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
        if len(vals) != self.n_act:
            raise fail("action.shape", np.shape(action), str(self.action_space.shape))
        clipped, n_clipped = [], 0
        for v in vals:
            if not math.isfinite(v):
                raise fail("action", np.asarray(action), "finite values (no NaN or inf), "
                           "clipped to [-1, 1]")
            c = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
            n_clipped += c != v
            clipped.append(c)
        return clipped, n_clipped

    def coupling_term(self, action: list[float], primitive: int) -> list[float]:
        """The 6-D coupling term [m, rad] a clipped action applies in ``primitive``.

        :meth:`coupling_from_action` on Python floats (the env's hot path: ``action`` is
        already clipped); zero in an uncoupled primitive.
        """
        c = [0.0] * 6
        if primitive in self.coupled_primitives:
            for d, a, s in zip(self._dims_l, action, self._scales_l, strict=True):
                c[d] = a * s
        return c

    # ------------------------------------------------------------------ reward, success
    def reward_terms(self, paint_delta: float, flat_contact: float, misalignment_deg: float,
                     action: Any, primitive: int) -> tuple[float, float, float, float]:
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

    def is_success(self, paint_fraction: float, misalignment_p3_sum_deg: float,
                   n_p3_steps: int, misalignment_deg: float) -> bool:
        """Whether an episode that has just ended (terminated) succeeded.

        Parameters
        ----------
        paint_fraction : float
            Fraction of the path scraped at the end.
        misalignment_p3_sum_deg : float
            Sum of ``|misalignment|`` over the steps of primitive 3 [deg].
        n_p3_steps : int
            Steps of primitive 3.
        misalignment_deg : float
            Final roll misalignment [deg].
        """
        if self.episode_primitives[-1] == 3:
            mean_mis = misalignment_p3_sum_deg / max(1, n_p3_steps)
            return (paint_fraction >= self.success_paint_fraction
                    and mean_mis <= self.success_misalignment_deg)
        return abs(misalignment_deg) <= self.success_misalignment_deg


def _check_expected_range(name: str, expected: list[np.ndarray]) -> None:
    """``S_expected`` within the range for which the ``dS`` bounds of the space hold."""
    lo = min(float(e.min()) for e in expected)
    hi = max(float(e.max()) for e in expected)
    require(name, (round(lo), round(hi)),
            lo >= -TACTILE_MAX_COUNTS and hi <= 2.0 * TACTILE_MAX_COUNTS,
            f"within [-{TACTILE_MAX_COUNTS:.0f}, {2 * TACTILE_MAX_COUNTS:.0f}] counts")


def task_of(obj: Any) -> ScrapingTask:
    """The :class:`ScrapingTask` of a task, a scraping env, or a wrapper of one.

    Raises
    ------
    TypeError
        If ``obj`` has no task (not a ``TiltBoardScraping`` env).
    """
    if isinstance(obj, ScrapingTask):
        return obj
    task = getattr(getattr(obj, "unwrapped", obj), "task", None)
    if not isinstance(task, ScrapingTask):
        raise TypeError(f"{obj!r} is neither a ScrapingTask nor a TiltBoardScraping env "
                        "(or a wrapper of one)")
    return task
