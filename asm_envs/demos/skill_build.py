"""Build the skill from the teacher's demos (pipeline steps 1-4) and unroll its plan.

This sits on the demos floor, above :mod:`asm_envs.skills`: it runs the simulator and the
scripted teacher (:func:`~asm_envs.demos.collect_demos`, :func:`~asm_envs.demos.run_episode`)
and fits a :class:`~asm_envs.skills.SkillMemory` to what they record. Loading the shipped
skill (:func:`asm_envs.skills.load_default_skill`) needs none of this and stays in skills.

A session of the robot (:mod:`asm_envs.sim.session`) runs the shipped skill's motion but
has its own expectation of the touch: on the robot each session's sensor-trace DMPs are
learned from that session's nominal unrolls. :func:`session_expected_skill` makes it the
way :func:`build_skill` makes the default session's (step 4): the skill's nominal plan
unrolled at 0 deg in the session's simulator, the mean trace fitted by the sensor-trace
DMP (:meth:`SkillMemory.with_expected_traces`). :func:`demo_expected_skill` seeds it from a
demo's ``(seed, setting index, trial)``.
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from asm_envs._checks import fail, require
from asm_envs.demos.collect import collect_demos, run_episode, session_seed_sequence
from asm_envs.demos.records import Demo
from asm_envs.sim import ScrapingSim, SimConfig
from asm_envs.skills.memory import SkillMemory

__all__ = [
    "DEFAULT_SESSION_UNROLLS",
    "EXPECTED_TRACE_CHILD",
    "build_skill",
    "demo_expected_skill",
    "expected_trace_seed",
    "session_expected_skill",
    "unroll_plan",
]

#: SeedSequence tag of the expected-trace unrolls (the nominal demos use tag 0 =
#: the first setting of collect_demos), so the two streams never share seeds.
_UNROLL_STREAM = 1_000

#: Default unrolls of a session's ``S_expected`` (:func:`session_expected_skill`). The
#: shipped skill used 15 (its ``metadata["n_expected_unrolls"]``), but each unroll is a
#: whole 9.9 s run of the plan, about 0.47 s of wall time, while a corrected demo takes
#: about 0.6 s; 15 would make a session's demo some 12x dearer, 3 about 3x. Measured
#: (default session, the fit against one of 15 other unrolls, RMS over channels and
#: samples): 3 unrolls miss it by 0.30-0.37 counts in primitives 1-3 (1 unroll by
#: 0.44-0.70, 5 by 0.23-0.28, and the shipped fit of 15 differs from another 15 by
#: 0.17-0.51), against a ``dS`` RMS of 4-6 counts at 0 deg: 3 add under 1 % to it.
DEFAULT_SESSION_UNROLLS = 3

#: Child of a session's seed sequence that seeds its expected-trace unrolls; the session's
#: draw itself reads the sequence's own state (``np.random.default_rng(sequence)``), never
#: a child, so the two are independent.
EXPECTED_TRACE_CHILD = 0


def unroll_plan(skill: SkillMemory, n_unrolls: int, seed: int, *, sim: ScrapingSim | None = None,
                roll_deg: float = 0.0, progress: bool = False,
                roll_compliance: bool = False) -> list[Demo]:
    """Execute the skill's nominal plan ``n_unrolls`` times with the z force control on.

    Parameters
    ----------
    skill : SkillMemory
    n_unrolls : int
        Number of executions (>= 1).
    seed : int
        Master seed; unroll ``k`` runs with a seed derived from ``(seed, 1000, k)``.
    sim : ScrapingSim, optional
        Simulator to reuse.
    roll_deg : float
        Board roll [deg].
    progress : bool
        Show a tqdm bar.
    roll_compliance : bool
        Run the roll-torque loop at 0 N m as well, as the corrected demos do. Off by
        default, as on the robot: the paper's nominal unrolls ran without it, so
        ``S_expected`` and the corrected demos differ in protocol (issue 21's ablation
        switches that difference off with True).

    Returns
    -------
    list of Demo
        Recorded as ``mode="nominal"``: force control from primitive 2, roll compliance
        only if ``roll_compliance``, no teacher.
    """
    require("n_unrolls", n_unrolls,
            not isinstance(n_unrolls, bool) and int(n_unrolls) == n_unrolls and n_unrolls >= 1,
            "integer >= 1")
    sim = sim if sim is not None else ScrapingSim()
    plan = skill.plan()
    out = []
    for k in tqdm(range(int(n_unrolls)), disable=not progress, desc="expected-trace unrolls",
                  unit="unroll"):
        ss = np.random.SeedSequence([int(seed), _UNROLL_STREAM, k])
        ep_seed = int(ss.generate_state(1, dtype=np.uint32)[0])
        demo = run_episode(sim, plan, roll_deg=roll_deg, seed=ep_seed, trial=k, mode="nominal",
                           roll_compliance=roll_compliance)
        if demo.sim_unstable:
            raise RuntimeError(f"unroll {k} (seed {ep_seed}) went numerically unstable")
        out.append(demo)
    return out


def build_skill(seed: int = 0, n_demos: int = 15, progress: bool = True,
                sim: ScrapingSim | None = None,
                *, n_unrolls: int | None = None, n_basis: int = 25,
                unroll_roll_compliance: bool = False) -> SkillMemory:
    """Run pipeline steps 1-4 and return the fitted skill.

    1. ``n_demos`` nominal demos at 0 deg (:func:`asm_envs.demos.collect_demos`);
    2. their ZVC segmentation (done by the demo collection);
    3. :meth:`SkillMemory.fit` of the per-primitive position and quaternion DMPs;
    4. ``n_unrolls`` (default ``n_demos``) unrolls of the nominal plan at 0 deg with the
       z force control on, and :meth:`SkillMemory.fit_expected_traces`.

    Parameters
    ----------
    seed : int
        Master seed of the demos and unrolls.
    n_demos : int
        Nominal demos (the paper: 15).
    progress : bool
        Show tqdm bars.
    sim : ScrapingSim, optional
        Simulator to reuse (default: a new default one).
    n_unrolls : int, optional
        Expected-trace unrolls (default ``n_demos``).
    n_basis : int
        Basis functions per DMP.
    unroll_roll_compliance : bool
        The expected-trace unrolls run the roll-torque loop too (see :func:`unroll_plan`).
    """
    sim = sim if sim is not None else ScrapingSim()
    demos = collect_demos((0.0,), n_demos=n_demos, seed=seed, mode="nominal",
                          progress=progress, sim=sim)
    bad = [d.trial for d in demos if d.sim_unstable]
    if bad:
        raise RuntimeError(f"nominal demos {bad} went numerically unstable")
    skill = SkillMemory.fit(demos, n_basis=n_basis,
                            metadata={"seed": int(seed), "n_demos": int(n_demos)})
    n_unrolls = n_demos if n_unrolls is None else n_unrolls
    unrolls = unroll_plan(skill, n_unrolls, seed, sim=sim, progress=progress,
                          roll_compliance=unroll_roll_compliance)
    skill.fit_expected_traces(unrolls)
    return skill


def expected_trace_seed(session_seed: int | np.random.SeedSequence) -> int:
    """The master seed of a session's expected-trace unrolls (for :func:`unroll_plan`).

    Parameters
    ----------
    session_seed : int or numpy.random.SeedSequence
        What the session was drawn from: the int given to ``np.random.default_rng`` (as the
        env's reset does) or the seed sequence (a demo's,
        :func:`asm_envs.demos.collect.session_seed_sequence`).

    Returns
    -------
    int
        A 32-bit seed from child :data:`EXPECTED_TRACE_CHILD` of the session's sequence
        (computed, not spawned: the given sequence is not changed).
    """
    if isinstance(session_seed, np.random.SeedSequence):
        ss = session_seed
    elif isinstance(session_seed, (int, np.integer)) and not isinstance(session_seed, bool) \
            and session_seed >= 0:
        ss = np.random.SeedSequence(int(session_seed))
    else:
        raise fail("session_seed", session_seed,
                   "an int >= 0 or a numpy.random.SeedSequence", problem="is not supported")
    child = np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, EXPECTED_TRACE_CHILD),
                                   pool_size=ss.pool_size)
    return int(child.generate_state(1, dtype=np.uint32)[0])


def session_expected_skill(skill: SkillMemory, config: SimConfig, *,
                           seed: int | np.random.SeedSequence,
                           n_unrolls: int = DEFAULT_SESSION_UNROLLS,
                           roll_compliance: bool = False, sim: ScrapingSim | None = None,
                           progress: bool = False) -> SkillMemory:
    """``skill`` with the ``S_expected`` of the session ``config``: its motion, the session's touch.

    Step 4 of :func:`build_skill` in the session: the skill's nominal plan unrolled
    ``n_unrolls`` times at 0 deg with the z force control on (:func:`unroll_plan`) in a
    simulator of ``config``, and the mean trace fitted by the sensor-trace DMP
    (:meth:`SkillMemory.with_expected_traces`, the code path of
    :meth:`SkillMemory.fit_expected_traces`). The plan is ``skill``'s: the motion skill
    stays the shipped one, only the expectation of the touch is the session's, as on the
    robot, where each session's sensor DMPs are learned from its own nominal unrolls.

    Parameters
    ----------
    skill : SkillMemory
        The skill the session runs (its plan is unrolled; it is not changed).
    config : SimConfig
        The session's simulator configuration (e.g. from
        :func:`asm_envs.sim.sample_session`).
    seed : int or numpy.random.SeedSequence
        The seed the session was drawn from; the unrolls use
        :func:`expected_trace_seed` of it, so the session fixes its ``S_expected``.
    n_unrolls : int
        Unrolls averaged (>= 1); default :data:`DEFAULT_SESSION_UNROLLS` (3; the cost and
        accuracy are measured there).
    roll_compliance : bool
        Run the roll-torque loop in the unrolls (see :func:`unroll_plan`); default off, as
        :func:`build_skill` fits the shipped skill.
    sim : ScrapingSim, optional
        A simulator of ``config`` to reuse (it is reset by every unroll); default a new one.
    progress : bool
        Show a tqdm bar.

    Returns
    -------
    SkillMemory
        A new skill whose metadata also records ``expected_traces``: ``{"reference":
        "session", "unroll_seed", "n_unrolls", "roll_compliance"}``.

    Raises
    ------
    ConfigError
        A ``ValueError`` if an argument is of the wrong type or out of range, or if ``sim``
        is not a simulator of ``config``.
    RuntimeError
        If an unroll went numerically unstable.
    """
    if not isinstance(skill, SkillMemory):
        raise fail("skill", skill, "an asm_envs.skills.SkillMemory", problem="is not supported")
    if not isinstance(config, SimConfig):
        raise fail("config", config, "an asm_envs.sim.SimConfig", problem="is not supported")
    if not isinstance(roll_compliance, bool):
        raise fail("roll_compliance", roll_compliance, "True or False", problem="is not a bool")
    if sim is None:
        sim = ScrapingSim(config)
    else:
        require("sim", type(sim).__name__, isinstance(sim, ScrapingSim) and sim.config == config,
                "None or a ScrapingSim built from config")
    unroll_seed = expected_trace_seed(seed)
    unrolls = unroll_plan(skill, n_unrolls, unroll_seed, sim=sim, progress=progress,
                          roll_compliance=roll_compliance)
    return skill.with_expected_traces(unrolls, metadata={"expected_traces": {
        "reference": "session", "unroll_seed": unroll_seed, "n_unrolls": int(n_unrolls),
        "roll_compliance": roll_compliance}})


def demo_expected_skill(skill: SkillMemory, config: SimConfig, *, seed: int,
                        setting_index: int, trial: int,
                        n_unrolls: int = DEFAULT_SESSION_UNROLLS,
                        sim: ScrapingSim | None = None) -> SkillMemory:
    """The skill with the ``S_expected`` of demo ``(setting_index, trial)``'s session.

    :func:`session_expected_skill` of the session :func:`asm_envs.demos.collect.demo_session`
    draws for the demo, seeded from the same sequence
    (:func:`~asm_envs.demos.collect.session_seed_sequence`): a demo's ``dS`` follows from
    the collection's ``seed`` and the demo's ``(setting_index, trial)`` alone.

    Parameters
    ----------
    skill : SkillMemory
        The skill the demo executed.
    config : SimConfig
        The demo's session (what :func:`~asm_envs.demos.collect.demo_session` returned).
    seed : int
        Master seed of the collection.
    setting_index, trial : int
        The demo's setting and trial.
    n_unrolls : int
        Unrolls averaged (>= 1), default :data:`DEFAULT_SESSION_UNROLLS`.
    sim : ScrapingSim, optional
        A simulator of ``config`` to reuse.

    Returns
    -------
    SkillMemory
        For :func:`asm_envs.datasets.pairs.extract_pairs` of the demo.
    """
    ss = session_seed_sequence(seed=seed, setting_index=setting_index, trial=trial)
    return session_expected_skill(skill, config, seed=ss, n_unrolls=n_unrolls, sim=sim)
