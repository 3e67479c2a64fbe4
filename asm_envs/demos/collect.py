"""Demo collection: run the simulator under the scripted teacher and record ``Demo``s.

With ``randomize_sessions`` every demo runs in its own session (:mod:`asm_envs.sim.session`),
drawn by :func:`demo_session` from ``(seed, setting index, trial)`` alone: a demo's session
is the same whichever process collects it, and whether it is collected alone or in a
collection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from tqdm.auto import tqdm

from asm_envs._checks import check_choice, check_finite, require
from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.demos.demonstrator import DemonstratorConfig, RollTeacher, nominal_trajectory
from asm_envs.demos.records import METRIC_NAMES, Demo
from asm_envs.dmp import segment_zero_velocity
from asm_envs.sim.session import (
    SessionRandomization,
    resolve_session_randomization,
    sample_session,
)
from asm_envs.sim.simulator import TOOL_LOST_SLIP_MM, ScrapingSim, SimConfig
from asm_envs.skills.plan import Plan, PlanLike

_MODES = ("nominal", "corrected")
#: Child of a demo's ``SeedSequence([seed, setting_index, trial])`` that draws its session:
#: child 0 is the teacher's generator (:func:`collect_demo`), so the session's stream is
#: independent of it, and switching sessions on leaves the teacher's noise as it was.
SESSION_STREAM = 1


def demo_session(config: SimConfig, *, seed: int, setting_index: int, trial: int,
                 ranges: SessionRandomization) -> SimConfig:
    """The session of demo ``(setting_index, trial)`` of a collection with master ``seed``.

    Parameters
    ----------
    config : SimConfig
        The collection's simulator configuration (the session's centre).
    seed : int
        Master seed of the collection.
    setting_index, trial : int
        The demo's setting and trial.
    ranges : SessionRandomization
        The session ranges.

    Returns
    -------
    SimConfig
        :func:`asm_envs.sim.sample_session` of ``config``, from a generator derived from
        ``(seed, setting_index, trial)`` only (child :data:`SESSION_STREAM` of its seed
        sequence).
    """
    ss = session_seed_sequence(seed=seed, setting_index=setting_index, trial=trial)
    return sample_session(config, np.random.default_rng(ss), ranges)


def session_seed_sequence(*, seed: int, setting_index: int, trial: int
                          ) -> np.random.SeedSequence:
    """The seed sequence that draws the session of demo ``(setting_index, trial)``.

    Child :data:`SESSION_STREAM` of the demo's ``SeedSequence([seed, setting_index,
    trial])``. :func:`demo_session` draws the session from it, and the session's own
    ``S_expected`` (:func:`asm_envs.demos.demo_expected_skill`) is seeded from it too, so
    both follow from the demo's ``(seed, setting_index, trial)`` alone.

    Parameters
    ----------
    seed : int
        Master seed of the collection.
    setting_index, trial : int
        The demo's setting and trial.

    Returns
    -------
    numpy.random.SeedSequence
    """
    return np.random.SeedSequence([int(seed), int(setting_index), int(trial)],
                                  spawn_key=(SESSION_STREAM,))


def segment_demo(pose: np.ndarray, dt: float, plan_boundaries: tuple[int, int] | None = None
                 ) -> np.ndarray:
    """Primitive boundaries ``[0, b1, b2, n]`` from ZVC on the z and y velocities.

    ``b1`` is the stop of the first moving interval of z (down to contact), ``b2`` the start
    of the longest moving interval of y (the stroke), as in the paper. Falls back to the
    plan's boundaries only if the velocity signal has no such interval (a failed episode).
    """
    n = pose.shape[0]
    vz = np.gradient(pose[:, 2], dt)
    vy = np.gradient(pose[:, 1], dt)
    iz = segment_zero_velocity(vz, dt)
    iy = segment_zero_velocity(vy, dt)
    fb = plan_boundaries if plan_boundaries is not None else (n // 3, 2 * n // 3)
    b1 = int(iz[0, 1]) if len(iz) else int(fb[0])
    if len(iy):
        longest = int(np.argmax(iy[:, 1] - iy[:, 0]))
        b2 = int(iy[longest, 0])
    else:
        b2 = int(fb[1])
    b2 = max(b2, b1)
    return np.array([0, b1, b2, n], dtype=np.int64)


def run_episode(
    sim: ScrapingSim,
    plan: PlanLike,
    *,
    roll_deg: float,
    seed: int,
    trial: int = 0,
    mode: str = "nominal",
    roll_compliance: bool | None = None,
    teacher: RollTeacher | None = None,
    pitch_deg: float = 0.0,
    tool_lost_mm: float = TOOL_LOST_SLIP_MM,
) -> Demo:
    """Execute ``plan`` once and record it.

    Force control (z, 1 N) runs from the plan's primitive 2 on; roll compliance too when
    ``roll_compliance`` (default: on in ``"corrected"`` mode); ``teacher`` (if any) pushes
    the roll. ``pitch_deg`` pitches the board [deg] (the teacher and the nominal plan
    assume 0; the demo record keeps only the roll). A demo whose tool slipped more than
    ``tool_lost_mm`` [mm] in the grasp, in (0, 1000], is flagged ``tool_lost`` (the
    check of the env's ``info["tool_lost"]``); it still runs to the end, so its record
    has the shape of any other.
    """
    check_choice("mode", mode, _MODES)
    tool_lost_mm = check_finite("tool_lost_mm", tool_lost_mm, low=0.0, high=1000.0,
                                low_open=True)
    if roll_compliance is None:
        roll_compliance = mode == "corrected"
    sim.reset(roll_deg=roll_deg, pitch_deg=pitch_deg, seed=seed)
    n = int(plan.n_steps)
    b1 = int(plan.boundaries[0])
    n_tac = n // sim.tactile_every + 1
    pose = np.empty((n, 7))
    desired = np.empty((n, 7))
    wrench = np.empty((n, 6))
    push = np.zeros(n)
    metrics = np.empty((n, len(METRIC_NAMES)))
    t_tac = np.empty(n_tac)
    tac = np.empty((n_tac, sim.tactile.shape[0]), dtype=np.int32)
    j = 0
    if teacher is not None:
        teacher.prepare(n)
    for k in range(n):
        # one call writes what pose_into, wrench and the metric properties read
        sim.record_into(pose[k], wrench[k], metrics[k])
        if sim.new_tactile:
            t_tac[j] = k * sim.dt
            tac[j] = sim.tactile
            j += 1
        target = plan(k)
        desired[k] = target
        on = k >= b1
        tau = teacher(k, sim.hand_roll) if (teacher is not None and on) else 0.0
        push[k] = tau
        press = teacher.press_force(tau) if teacher is not None else 0.0
        sim.step(target, force_control=on, roll_compliance=roll_compliance and on,
                 external_roll_torque=tau, external_press_force=press)
        if sim.sim_unstable:
            break
    t_pose = np.arange(n) * sim.dt
    segments = segment_demo(pose, sim.dt, (b1, int(plan.boundaries[1])))
    return Demo(
        roll_deg=float(roll_deg), trial=trial, t_pose=t_pose, pose=pose,
        t_tactile=t_tac[:j].copy(), tactile=tac[:j].copy(), segments=segments, mode=mode,
        seed=int(seed), desired_pose=desired, wrench=wrench, external_roll_torque=push,
        metrics=metrics, grasp_slip=float(sim.grasp_slip), sim_unstable=bool(sim.sim_unstable),
        tool_lost=bool(sim.tool_slip_mm > tool_lost_mm),
        plan_boundaries=(b1, int(plan.boundaries[1])),
    )


def _as_plan(plan: object) -> PlanLike:
    if isinstance(plan, np.ndarray):
        raise ValueError(
            "plan given as a bare array has no primitive boundaries; wrap it as "
            "Plan(poses, boundaries=(b1, b2))"
        )
    for attr in ("n_steps", "boundaries"):
        if not hasattr(plan, attr):
            raise ValueError(f"plan={plan!r} lacks {attr!r}; expected a Plan-like object")
    if not callable(plan):
        raise ValueError(f"plan={plan!r} is not callable; expected plan(step_index) -> (7,)")
    return plan  # type: ignore[return-value]


def collect_demo(
    roll_deg: float,
    trial: int,
    *,
    seed: int = 0,
    setting_index: int = 0,
    mode: str = "nominal",
    plan: PlanLike | None = None,
    sim: ScrapingSim | None = None,
    config: DemonstratorConfig | None = None,
    randomize_sessions: bool | SessionRandomization = False,
) -> Demo:
    """Collect one demonstration; :func:`collect_demos` is a loop over this.

    The demo's randomness (episode seed, teacher noise and, with ``randomize_sessions``,
    its session) derives from ``(seed, setting_index, trial)`` alone, so any single demo
    of a collection can be reproduced -- or collected again after an interruption -- on
    its own.

    Parameters
    ----------
    roll_deg : float
        Board roll [deg], in [-20, 20].
    trial : int
        Index of the demo within its setting.
    seed : int
        Master seed of the collection.
    setting_index : int
        Index of the setting within the collection.
    mode : {"nominal", "corrected"}
        See :func:`collect_demos`.
    plan : Plan-like, optional
        The plan executed in corrected mode (default: the teacher's mean trajectory).
    sim : ScrapingSim, optional
        Simulator to use (a default one is built otherwise). With ``randomize_sessions``,
        its configuration is the session's centre, and the demo runs in a simulator
        built for the session.
    config : DemonstratorConfig, optional
        Teacher calibration.
    randomize_sessions : bool or SessionRandomization
        Draw the demo's session (:func:`demo_session`): True with the default ranges,
        False (default) runs in ``sim`` as it is.
    """
    if mode not in _MODES:
        check_choice("mode", mode, _MODES)
    ranges = resolve_session_randomization("randomize_sessions", randomize_sessions)
    cfg = config if config is not None else DemonstratorConfig()
    sim = sim if sim is not None else ScrapingSim()
    if ranges is not None:
        session = demo_session(sim.config, seed=seed, setting_index=setting_index,
                               trial=trial, ranges=ranges)
        sim = ScrapingSim(session, compiled=sim.compiled)
    ss = np.random.SeedSequence([int(seed), int(setting_index), int(trial)])
    ep_seed = int(ss.generate_state(1, dtype=np.uint32)[0])
    rng = np.random.default_rng(ss.spawn(1)[0])
    if mode == "nominal":
        p = nominal_trajectory(sim.geometry, sim.dt, cfg, rng)
        return run_episode(sim, p, roll_deg=roll_deg, seed=ep_seed, trial=trial, mode=mode)
    base_plan = _as_plan(plan) if plan is not None else nominal_trajectory(
        sim.geometry, sim.dt, cfg)
    b1, b2 = (int(b) for b in base_plan.boundaries)
    teacher = RollTeacher(math.radians(roll_deg), b1, max(1, b2 - b1), sim.dt, cfg, rng)
    return run_episode(sim, base_plan, roll_deg=roll_deg, seed=ep_seed, trial=trial,
                       mode=mode, teacher=teacher)


def collect_demos(
    settings_deg: Sequence[float] = (0.0,),
    n_demos: int = 15,
    seed: int = 0,
    mode: str = "nominal",
    plan: PlanLike | None = None,
    progress: bool = True,
    *,
    sim: ScrapingSim | None = None,
    config: DemonstratorConfig | None = None,
    randomize_sessions: bool | SessionRandomization = False,
) -> list[Demo]:
    """Collect demonstrations with the scripted teacher.

    Parameters
    ----------
    settings_deg : sequence of float
        Board roll of each setting [deg], each in [-20, 20].
    n_demos : int
        Demos per setting (>= 1).
    seed : int
        Master seed; each demo's seed is derived from (seed, setting index, trial).
    mode : {"nominal", "corrected"}
        ``"nominal"``: the teacher's own varied trajectories (z force control in primitives
        2-3, no roll compliance). ``"corrected"``: the robot executes ``plan`` with z force
        control and roll torque control at 0 N m in primitives 2-3; the teacher pushes the
        roll toward flat contact.
    plan : Plan-like, optional
        Used in corrected mode (ignored in nominal mode, where each trial is the teacher's
        own): an object with ``n_steps``, ``boundaries`` and ``__call__(step) -> (7,)``,
        e.g. :class:`~asm_envs.skills.Plan`. None: the teacher's mean nominal
        trajectory.
    progress : bool
        Show a tqdm progress bar.
    sim : ScrapingSim, optional
        Simulator to use (a default one is built otherwise); with ``randomize_sessions``
        the centre of every demo's session.
    config : DemonstratorConfig, optional
        Teacher calibration.
    randomize_sessions : bool or SessionRandomization
        Run each demo in its own session (:func:`demo_session`, from ``(seed, setting
        index, trial)``): True with the default ranges; False (default) runs every demo
        in ``sim``.

    Returns
    -------
    list of Demo
        Setting-major order.
    """
    check_choice("mode", mode, _MODES)
    ranges = resolve_session_randomization("randomize_sessions", randomize_sessions)
    require("n_demos", n_demos, int(n_demos) == n_demos and n_demos >= 1, "integer >= 1")
    settings = [check_finite(f"settings_deg[{k}]", s, low=-TILT_LIMIT_DEG, high=TILT_LIMIT_DEG)
                for k, s in enumerate(settings_deg)]
    cfg = config if config is not None else DemonstratorConfig()
    sim = sim if sim is not None else ScrapingSim()
    base_plan = None
    if mode == "corrected":
        base_plan = _as_plan(plan) if plan is not None else nominal_trajectory(
            sim.geometry, sim.dt, cfg)
    demos: list[Demo] = []
    total = len(settings) * int(n_demos)
    with tqdm(total=total, disable=not progress, desc=f"{mode} demos", unit="demo") as bar:
        for si, roll in enumerate(settings):
            for trial in range(int(n_demos)):
                demos.append(collect_demo(roll, trial, seed=seed, setting_index=si, mode=mode,
                                          plan=base_plan, sim=sim, config=cfg,
                                          randomize_sessions=ranges if ranges is not None
                                          else False))
                bar.update(1)
    return demos


__all__ = ["SESSION_STREAM", "Plan", "collect_demo", "collect_demos", "demo_session",
           "run_episode", "segment_demo", "session_seed_sequence"]
