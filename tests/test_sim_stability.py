"""Stability of whole episodes across tilts: no NaN/warnings, the grasp holds, 3 segments."""

from __future__ import annotations

import numpy as np
import pytest

from asm_envs.demos import RollTeacher, nominal_trajectory, run_episode
from asm_envs.demos.demonstrator import DemonstratorConfig
from asm_envs.sim import ScrapingSim


def _episodes(n: int, seed: int):
    sim = ScrapingSim()
    cfg = DemonstratorConfig()
    rng = np.random.default_rng(seed)
    mean_plan = nominal_trajectory(sim.geometry, sim.dt, cfg)
    for i in range(n):
        tilt = float(rng.uniform(-15.0, 15.0))
        ep_rng = np.random.default_rng([seed, i])
        if i % 2 == 0:  # the teacher's own varied trajectory, rigid roll
            plan = nominal_trajectory(sim.geometry, sim.dt, cfg, ep_rng)
            demo = run_episode(sim, plan, roll_deg=tilt, seed=i, trial=i)
        else:  # corrected mode: compliant roll, teacher pushes toward flat contact
            b1, b2 = mean_plan.boundaries
            teacher = RollTeacher(np.radians(tilt), b1, b2 - b1, sim.dt, cfg, ep_rng)
            demo = run_episode(sim, mean_plan, roll_deg=tilt, seed=i, trial=i,
                               mode="corrected", teacher=teacher)
        yield tilt, demo


def _check(tilt: float, demo) -> None:
    assert not demo.sim_unstable, tilt
    assert np.all(np.isfinite(demo.pose)) and np.all(np.isfinite(demo.wrench))
    assert demo.grasp_slip < 2e-3, (tilt, demo.grasp_slip)
    seg = np.diff(demo.segments)
    assert len(seg) == 3 and np.all(seg > 300), (tilt, demo.segments)  # each > 1 s
    # the edge stays on the board through the stroke (contact is kept)
    s = demo.primitive_slice(2)
    assert np.mean(demo.metric("normal_force")[s] > 0.5) > 0.95, tilt


def test_extreme_tilts_quick() -> None:
    for tilt, demo in _episodes(4, seed=99):
        _check(tilt, demo)


@pytest.mark.slow
def test_200_seeded_episodes_are_stable() -> None:
    tilts = []
    for tilt, demo in _episodes(200, seed=2024):
        _check(tilt, demo)
        tilts.append(tilt)
    assert min(tilts) < -13 and max(tilts) > 13
