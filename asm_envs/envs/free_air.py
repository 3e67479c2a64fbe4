"""The lead-in's free-air prefix: the state before the tool can touch the board, probed once.

``TiltBoardScrapingPrim2/3-v2`` run primitive 1 (and 2) at every reset. Until the tool
touches the board, nothing the physics computes depends on the tilt (it only moves the
board) or on the seed (it only drives the tactile noise), and primitive 1, uncoupled,
commands the same poses at every tilt. So the state some steps before the first board
contact is the same for every episode, up to what :meth:`ScrapingSim.resume` recomputes;
:func:`probe_free_air_prefix` finds it, and the env resumes from it instead of simulating
the approach again (the same observations, rewards and counts bit for bit).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.sim.simulator import FreeAirState, ScrapingSim
from asm_envs.skills import SkillStepper

__all__ = ["FREE_AIR_MARGIN_STEPS", "probe_free_air_prefix"]

#: Env steps the cached free-air prefix of the lead-in stops before the earliest board
#: contact of the probed extreme tilts (a margin for contacts between the probe's checks).
FREE_AIR_MARGIN_STEPS = 10


def probe_free_air_prefix(sim: ScrapingSim, stepper: SkillStepper,
                          advance: Callable[[list[float]], object], n_act: int, *,
                          margin_steps: int = FREE_AIR_MARGIN_STEPS,
                          tilt_limit_deg: float = TILT_LIMIT_DEG) -> FreeAirState | None:
    """The lead-in's free-air prefix, or None where it cannot be proven the same everywhere.

    The earliest contact over all tilts happens at a corner of the tilt box
    ``[-lim, lim]^2`` deg: the distance of a tool point ``q`` above the board's plane,
    ``n(roll, pitch) . q = cos(pitch) (sin(roll) q_x + cos(roll) q_z) - sin(pitch) q_y``,
    is concave in roll and in pitch over the box for a point above the board near the
    pivot, so its minimum lies at a corner. The probe runs primitive 1 at the four corners
    (two seeds), finds the first step with a board contact in any of them, stops
    ``margin_steps`` earlier, and keeps the prefix only if the four MuJoCo states there
    agree bit for bit.

    The probe resets and steps ``sim`` and ``stepper`` (the env's own); the caller resets
    them again before its episode. Primitive 1 must be uncoupled.

    Parameters
    ----------
    sim : ScrapingSim
        The env's simulator.
    stepper : SkillStepper
        The env's skill stepper.
    advance : callable
        ``advance(action)``: one env step (``tactile_every`` control steps) with a clipped
        action (a list of ``n_act`` floats), as the env runs it.
    n_act : int
        Entries of an action (the zero action is run).
    margin_steps : int
        Env steps the prefix stops before the earliest board contact.
    tilt_limit_deg : float
        Half-width of the tilt box [deg] (the envs' tilt limit).

    Returns
    -------
    FreeAirState or None
        None if a corner run is unstable, the states differ, or the prefix is empty.
    """
    m = sim.model
    board = np.flatnonzero(m.geom_bodyid == mujoco.mj_name2id(
        m, mujoco.mjtObj.mjOBJ_BODY, "board"))
    zero = [0.0] * n_act
    lim = tilt_limit_deg
    corners = [(-lim, -lim, 0), (lim, lim, 0), (-lim, lim, 1), (lim, -lim, 1)]
    size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION)

    def run(roll: float, pitch: float, seed: int, n: int | None) -> list[np.ndarray]:
        """MuJoCo states after each env step of primitive 1: to the first board
        contact (included), the end of primitive 1 or ``n`` steps; [] if unstable."""
        sim.reset(roll_deg=roll, pitch_deg=pitch, seed=seed)
        stepper.reset()
        states: list[np.ndarray] = []
        while stepper.primitive == 1 and not sim.sim_unstable and len(states) != n:
            advance(zero)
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
        cut = min(len(r) for r in runs) - margin_steps
        if cut < 1 or not all(np.array_equal(r[cut - 1], runs[0][cut - 1])
                              for r in runs[1:]):
            return None
        # the prefix itself, with the loads of its tactile samples
        log: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        sim.contact_log = log
        again = run(*corners[0], cut)
        if len(again) != cut or not np.array_equal(again[-1], runs[0][cut - 1]):
            return None
        return sim.free_air_state(log[1:])
    finally:
        sim.contact_log = saved_log
