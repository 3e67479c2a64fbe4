"""The ``info`` dict of a scraping env's reset and step, and its privileged state.

Both read the simulator, the task and the episode's bookkeeping; neither changes them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from asm_envs.envs.task import Observation, ScrapingTask
from asm_envs.sim.simulator import ScrapingSim
from asm_envs.skills import SkillMemory, SkillStepper

__all__ = ["privileged_state", "step_info"]


def step_info(sim: ScrapingSim, task: ScrapingTask, obs: Observation, *,
              reward_terms: tuple[float, float, float, float], n_clipped: int,
              clipped_total: int, primitive: int, success: bool,
              tilt_deg: tuple[float, float], tool_lost_mm: float,
              coupling: list[float]) -> dict[str, Any]:
    """The info of one step (the keys of ``TiltBoardScrapingEnv``'s docstring, "Info").

    Parameters
    ----------
    sim : ScrapingSim
        The simulator after the step.
    task : ScrapingTask
        The env's task (converts ``obs`` back to ``dS`` in counts).
    obs : ndarray or dict
        The observation the step returns.
    reward_terms : (float, float, float, float)
        Paint, flat contact, misalignment and action terms.
    n_clipped, clipped_total : int
        Action entries clipped this step and since reset.
    primitive : int
        The primitive the step ran in.
    success : bool
        ``is_success``.
    tilt_deg : (float, float)
        Board roll and pitch [deg].
    tool_lost_mm : float
        Slip [mm] beyond which the tool counts as lost.
    coupling : list of float
        The 6-D coupling term applied [m, rad].
    """
    r_paint, r_flat, r_mis, r_act = reward_terms
    return {
        "roll_misalignment_deg": float(sim.misalignment_deg),
        "paint_removed": float(sim.paint_fraction),
        "flat_contact": float(sim.flat_contact_fraction),
        "tilt_deg": tilt_deg[0],
        "pitch_deg": tilt_deg[1],
        "primitive": int(primitive),
        "is_success": bool(success),
        "reward_paint": float(r_paint),
        "reward_flat_contact": float(r_flat),
        "reward_misalignment": float(r_mis),
        "reward_action": float(r_act),
        "sim_unstable": bool(sim.sim_unstable),
        "action_clipped": int(n_clipped),
        "action_clipped_total": int(clipped_total),
        "time": float(sim.time),
        "tool_slip_mm": float(sim.tool_slip_mm),
        "tool_lost": bool(sim.tool_slip_mm > tool_lost_mm),
        "coupling": np.array(coupling, dtype=np.float64),
        "dS": task.ds_counts(obs),
    }


def privileged_state(sim: ScrapingSim, stepper: SkillStepper, skill: SkillMemory,
                     coupled_primitives: tuple[int, ...], tilt_deg: tuple[float, float]
                     ) -> dict[str, Any]:
    """Ground truth for reference controllers (the oracle); not part of the observation.

    Returns
    -------
    dict
        ``roll``, ``pitch``: board tilt [rad]; ``misalignment``: true roll misalignment
        of the blade [rad]; ``goal_offset``: (3,) rotation vector [rad] of the evolving
        goal relative to the primitive's steady-state goal (what the DMP's own spring
        still pulls towards); ``primitive``; ``coupled``; ``time_coupled``: time since
        the first coupled primitive of the skill started [s] (lead-in included; 0 before
        it).
    """
    prim = stepper.primitive
    t_couple = 0.0
    if coupled_primitives:
        start = skill.primitive_starts()[coupled_primitives[0] - 1]
        t_couple = max(0.0, sim.time - start * skill.dt)
    return {
        "time_coupled": t_couple,
        "roll": math.radians(tilt_deg[0]),
        "pitch": math.radians(tilt_deg[1]),
        "misalignment": math.radians(sim.misalignment_deg),
        "goal_offset": stepper.goal_offset(),
        "primitive": prim,
        "coupled": prim in coupled_primitives and not stepper.done,
    }
