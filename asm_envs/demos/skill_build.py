"""Build the skill from the teacher's demos (pipeline steps 1-4) and unroll its plan.

This sits on the demos floor, above :mod:`asm_envs.skills`: it runs the simulator and the
scripted teacher (:func:`~asm_envs.demos.collect_demos`, :func:`~asm_envs.demos.run_episode`)
and fits a :class:`~asm_envs.skills.SkillMemory` to what they record. Loading the shipped
skill (:func:`asm_envs.skills.load_default_skill`) needs none of this and stays in skills.
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from asm_envs._checks import require
from asm_envs.demos.collect import collect_demos, run_episode
from asm_envs.demos.records import Demo
from asm_envs.sim import ScrapingSim
from asm_envs.skills.memory import SkillMemory

__all__ = ["build_skill", "unroll_plan"]

#: SeedSequence tag of the expected-trace unrolls (the nominal demos use tag 0 =
#: the first setting of collect_demos), so the two streams never share seeds.
_UNROLL_STREAM = 1_000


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
