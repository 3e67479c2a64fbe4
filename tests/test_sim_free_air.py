"""The cached free-air prefix of the lead-in changes nothing an episode produces.

``TiltBoardScrapingPrim2/3-v0`` simulate primitive 1 (and 2) at every reset. With
``fast_lead_in=True`` (the default) the approach in the air is resumed from one cached
state (:meth:`ScrapingSim.resume`); these tests compare it, bit for bit, with the full
lead-in: observations, rewards, infos, tactile counts and the contact log, at the extreme
and at random tilts and seeds.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401
from asm_envs.demos import nominal_trajectory
from asm_envs.envs.scraping import FREE_AIR_MARGIN_STEPS
from asm_envs.sim import ScrapingSim


def _items(info: dict) -> list:
    """The info's items, arrays (``coupling``, ``dS``) as bytes, so lists compare with ==."""
    return sorted((k, v.tobytes() if isinstance(v, np.ndarray) else v) for k, v in info.items())


def _trace(env, tilts, n_steps: int) -> list:
    """Everything an agent sees over a few resets and steps, as one flat list."""
    out: list = []
    for seed, (roll, pitch) in enumerate(tilts):
        obs, info = env.reset(seed=seed, options={"roll_deg": roll, "pitch_deg": pitch})
        out += [obs.tobytes(), _items(info), env.unwrapped.sim.tactile.tobytes()]
        rng = np.random.default_rng(seed)
        for _ in range(n_steps):
            obs, r, term, trunc, info = env.step(rng.uniform(-1.2, 1.2, 1))
            out += [obs.tobytes(), float(r).hex(), term, trunc, _items(info)]
    return out


@pytest.mark.parametrize("env_id", ["asm_envs/TiltBoardScrapingPrim3-v2",
                                    "asm_envs/TiltBoardScrapingPrim2-v2"])
def test_fast_lead_in_is_bit_identical(env_id):
    # extreme tilts in both directions; not a pitch below about -10 deg, where the edge
    # slides down the board at issue 21's friction and the tool is lost in the lead-in
    tilts = [(20.0, -5.0), (-20.0, 20.0), (3.3, 7.1), (-12.0, 0.0)]
    fast = gym.make(env_id)
    full = gym.make(env_id, fast_lead_in=False)
    a = _trace(fast, tilts, 25)
    b = _trace(full, tilts, 25)
    prefix = fast.unwrapped._free_air
    assert prefix is not None and prefix.n_steps > 300  # most of primitive 1 is skipped
    assert full.unwrapped._free_air is None
    assert len(a) == len(b)
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        assert x == y, i


def test_fast_lead_in_keeps_the_contact_log():
    envs = [gym.make("asm_envs/TiltBoardScrapingPrim3-v2", fast_lead_in=f) for f in (True, False)]
    logs = []
    for env in envs:
        env.reset(seed=0)  # the probe runs here, with its own log
        sim = env.unwrapped.sim
        sim.contact_log = []
        env.reset(seed=5, options={"roll_deg": 8.0})
        logs.append(sim.contact_log)
    assert len(logs[0]) == len(logs[1]) > 500
    for x, y in zip(*logs, strict=True):
        for u, v in zip(x, y, strict=True):
            np.testing.assert_array_equal(u, v)


def test_prefix_stops_before_the_earliest_corner_contact():
    env = gym.make("asm_envs/TiltBoardScrapingPrim3-v2").unwrapped
    env.reset(seed=0)
    prefix = env._free_air
    assert prefix is not None
    sim, st = env.sim, env.stepper
    m = sim.model
    board = np.flatnonzero(m.geom_bodyid == sim._board_id)
    # at the corner that touches first, the first board contact comes after the prefix
    # plus the margin, and never within the prefix
    sim.reset(roll_deg=20.0, pitch_deg=-20.0, seed=0)
    st.reset()
    k = 0
    while not np.isin(sim.data.contact.geom, board).any():
        env._advance([0.0])
        k += 1
    assert k * env.substeps >= prefix.n_steps + FREE_AIR_MARGIN_STEPS * env.substeps


def test_no_prefix_when_primitive_1_is_coupled():
    env = gym.make("asm_envs/TiltBoardScrapingPrim3-v2", coupled_primitives=(1, 2, 3))
    env.reset(seed=0, options={"roll_deg": 5.0})
    assert env.unwrapped._free_air is None and env.unwrapped._free_air_probed


def test_fast_lead_in_is_checked():
    with pytest.raises(ValueError, match="fast_lead_in"):
        gym.make("asm_envs/TiltBoardScrapingPrim3-v2", fast_lead_in=1)


def test_resume_and_capture_guards():
    sim = ScrapingSim()
    plan = nominal_trajectory(sim.geometry, sim.dt)
    sim.contact_log = []
    sim.reset(roll_deg=0.0, seed=0)
    for k in range(30):
        sim.step(plan(k), force_control=False, roll_compliance=False)
    with pytest.raises(RuntimeError, match="samples"):
        sim.free_air_state(sim.contact_log)  # the reset's own sample included
    state = sim.free_air_state(sim.contact_log[1:])
    with pytest.raises(RuntimeError, match="directly follow"):
        sim.resume(state)
    sim.step(plan(30), force_control=False, roll_compliance=False)
    with pytest.raises(RuntimeError, match="tactile sample"):
        sim.free_air_state(sim.contact_log[1:])
    # after the edge touched the board there is no free-air state
    sim.reset(roll_deg=0.0, seed=0)
    b1, b2 = plan.boundaries
    for k in range(b2 + 30):
        sim.step(plan(k), force_control=k >= b1, roll_compliance=False)
    with pytest.raises(RuntimeError, match="before board contact"):
        sim.free_air_state(sim.contact_log)
    # resuming on a fresh reset reaches the stepped state exactly
    other = ScrapingSim()
    other.reset(roll_deg=-7.0, seed=3)
    other.resume(state)
    ref = ScrapingSim()
    ref.reset(roll_deg=-7.0, seed=3)
    for k in range(30):
        ref.step(plan(k), force_control=False, roll_compliance=False)
    for k in range(30, 90):
        for s in (other, ref):
            s.step(plan(k), force_control=False, roll_compliance=False)
    np.testing.assert_array_equal(other.tactile, ref.tactile)
    np.testing.assert_array_equal(other.data.qpos, ref.data.qpos)
    assert other.metrics() == ref.metrics()
