"""A new session of the robot for a scraping env's reset: its simulator and expectation.

See :mod:`asm_envs.sim.session` for what a session draws, and
:func:`asm_envs.demos.session_expected_skill` for its own ``S_expected``.

Measured cost per reset (``TiltBoardScrapingEnv(randomize_sessions=True)``): building and
settling the session's simulator, about 22 ms (a full ``TiltBoardScraping`` episode steps
for some 340 ms); in ``...Prim2-v0`` / ``...Prim3-v0`` 73 / 94 ms in all, with the lead-in
simulated (a reset took 31 / 195 ms, and an episode steps 120 / 135 ms); plus the
session's ``S_expected``. Each of its unrolls runs the whole 9.9 s plan, measured 0.48 s of
wall time (2 cores at load 4), so the default of 3 adds about 1.45 s to every reset; a
reset plus its episode then takes 2.0 s instead of 0.6 s (with 0) in
``TiltBoardScraping-v2``, 1.9 instead of 0.35 s in ``...Prim2-v0`` and 2.1 instead of
0.66 s in ``...Prim3-v0`` (same machine and load). 1 unroll costs a third and misses a
15-unroll fit by 0.44-0.70 counts RMS, 3 by 0.30-0.37
(:data:`asm_envs.demos.skill_build.DEFAULT_SESSION_UNROLLS`). With 0 unrolls, ``dS``
carries the session's gains on the whole nominal contact response (measured at 0 deg,
zero action, ``...Prim3-v0``: RMS 92-124 counts over 3 sessions, against 6.0 without
sessions and 5.2-8.7 with the default).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from asm_envs.demos.skill_build import session_expected_skill
from asm_envs.sim.session import SessionRandomization, sample_session, session_values
from asm_envs.sim.simulator import ScrapingSim, SimConfig
from asm_envs.skills import SkillMemory

__all__ = ["new_session"]


def new_session(base: SimConfig, seed: int, ranges: SessionRandomization, *, compiled: Any,
                skill: SkillMemory, expected_unrolls: int
                ) -> tuple[ScrapingSim, dict[str, Any], SkillMemory | None]:
    """Draw a session around ``base`` from ``seed`` and build its simulator.

    Parameters
    ----------
    base : SimConfig
        The configuration the session is drawn around.
    seed : int
        Seeds the draw and the session's ``S_expected`` unrolls.
    ranges : SessionRandomization
        The session ranges.
    compiled : object
        The previous simulator's compiled model cache (``ScrapingSim.compiled``), reused.
    skill : SkillMemory
        The skill whose plan the session's ``S_expected`` is unrolled from.
    expected_unrolls : int
        Unrolls of the session's own ``S_expected``; 0 keeps the skill's.

    Returns
    -------
    (ScrapingSim, dict, SkillMemory or None)
        The session's simulator, its values (:func:`asm_envs.sim.session_values`) and the
        skill with the session's ``S_expected`` (None with ``expected_unrolls=0``). The
        unrolls reset the new simulator; the episode's reset follows.
    """
    config = sample_session(base, np.random.default_rng(seed), ranges)
    sim = ScrapingSim(config, compiled=compiled)
    expected = None
    if expected_unrolls:
        expected = session_expected_skill(skill, config, seed=seed, n_unrolls=expected_unrolls,
                                          sim=sim)
    return sim, session_values(config), expected
