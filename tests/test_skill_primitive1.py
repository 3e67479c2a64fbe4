"""The fitted skill's plan follows the mean teacher demo, primitive 1 included.

Regression test for a primitive-1 transient: the teacher's plan used to start 4 mm (and a
fraction of a degree of roll) off the pose where the hand rests, so every recorded demo
started with a step response. The DMP fit turned those first samples' velocity and
acceleration into a far-off initial goal (Nemec & Ude), while the skill's plan starts at
rest, and the plan's desired x swung out by ~0.19 m during primitive 1 (a 4.3 mm grasp
slip in its first 0.1 s). The same mechanism turned the 0.68 mm lift of the payload
feed-forward at t = 0 (the hand rests sagged after the grasp settles) into a 31 mm z
swing, hence primitive 1 is fitted from rest (``asm_envs.skills.memory``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from asm_envs.demos import build_skill, collect_demos, nominal_trajectory
from asm_envs.sim import ScrapingSim
from asm_envs.sim.simulator import quat_to_zxy

SEED = 0
N_DEMOS = 15
POS_TOL = 0.005  # [m], every axis
ANG_TOL_DEG = 1.0  # every axis of (yaw, pitch, roll)
EARLY_S = 0.1  # the start window of the slip check [s]
SLIP_TOL = 0.1e-3  # [m] grasp slip allowed in the first 0.1 s of the plan

@pytest.fixture(scope="module")
def sim() -> ScrapingSim:
    return ScrapingSim()


@pytest.fixture(scope="module")
def skill(sim):
    return build_skill(seed=SEED, n_demos=N_DEMOS, progress=False, sim=sim)


@pytest.fixture(scope="module")
def demos(sim):
    # the same nominal demos build_skill fits
    return collect_demos((0.0,), n_demos=N_DEMOS, seed=SEED, mode="nominal", progress=False,
                         sim=sim)


def _zxy_deg(quats: np.ndarray) -> np.ndarray:
    """(yaw, pitch, roll) [deg] of each quaternion (w, x, y, z), shape (T, 3)."""
    return np.degrees(np.array([quat_to_zxy(*q) for q in quats]))


def _resample(a: np.ndarray, n: int) -> np.ndarray:
    """Linear time normalisation of ``a`` (T, D) to ``n`` samples over the same span."""
    s = np.linspace(0.0, 1.0, a.shape[0])
    t = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(t, s, a[:, j]) for j in range(a.shape[1])], axis=1)


def _plan_primitives(plan) -> list[np.ndarray]:
    b1, b2 = plan.boundaries
    return [plan.poses[:b1], plan.poses[b1:b2], plan.poses[b2:]]


@pytest.mark.slow  # the skill fixture: 15 demos + 15 unrolls, ~20-30 s
@pytest.mark.parametrize("primitive", [1, 2, 3])
def test_plan_follows_the_mean_demo(skill, demos, primitive):
    i = primitive - 1
    seg = _plan_primitives(skill.plan())[i]
    n = seg.shape[0]
    parts = [d.pose[d.primitive_slice(i)] for d in demos]
    mean_pos = np.mean([_resample(p[:, :3], n) for p in parts], axis=0)
    mean_ang = np.mean([_resample(_zxy_deg(p[:, 3:]), n) for p in parts], axis=0)
    dev_pos = np.abs(seg[:, :3] - mean_pos).max(axis=0)
    dev_ang = np.abs(_zxy_deg(seg[:, 3:]) - mean_ang).max(axis=0)
    assert np.all(dev_pos < POS_TOL), (
        f"primitive {primitive}: max |plan - mean demo| x, y, z = {dev_pos * 1e3} mm")
    assert np.all(dev_ang < ANG_TOL_DEG), (
        f"primitive {primitive}: max |plan - mean demo| yaw, pitch, roll = {dev_ang} deg")


def _early_slip(sim: ScrapingSim, plan) -> float:
    """Running-max grasp slip [m] after the first 0.1 s of ``plan`` (as run_episode runs it).

    ``ScrapingSim.grasp_slip`` is the largest displacement of the tool in the hand frame
    since the reset, updated at the tactile rate (100 Hz); the demos only keep its value at
    the end of the episode.
    """
    sim.reset(roll_deg=0.0, seed=SEED)
    b1 = plan.boundaries[0]
    for k in range(round(EARLY_S / sim.dt)):
        sim.step(plan(k), force_control=k >= b1, roll_compliance=False)
    return float(sim.grasp_slip)


@pytest.mark.slow
def test_plan_does_not_jerk_the_grasp(sim, skill):
    slip = _early_slip(sim, skill.plan())
    assert slip < SLIP_TOL, f"grasp slip in the first {EARLY_S} s: {slip * 1e3:.3f} mm"


def test_teacher_plan_starts_where_the_hand_rests(sim):
    geo = sim.geometry
    home = np.concatenate([geo.home_pos, geo.home_quat])
    for trial in range(5):
        plan = nominal_trajectory(geo, sim.dt, rng=np.random.default_rng(trial))
        np.testing.assert_allclose(plan(0), home, atol=1e-12)
        # min-jerk start: the first steps barely move (no step at t = 0)
        d = plan.poses[1] - plan.poses[0]
        assert np.abs(d[:3]).max() < 1e-7
        assert np.abs(d[3:]).max() < 1e-7


def test_recorded_demos_start_at_rest(demos):
    n = 10  # first 1/30 s
    for d in demos:
        p = d.pose[:n]
        # x, y and orientation do not move; z rises by the payload feed-forward (the hand
        # rests sagged by m g / kp after the grasp settles), < 1 mm
        assert np.abs(p[:, :2] - p[0, :2]).max() < 1e-6, d.trial
        ang = _zxy_deg(p[:, 3:])
        assert np.abs(ang - ang[0]).max() < 1e-3, d.trial
        assert abs(p[-1, 2] - p[0, 2]) < 1e-3, d.trial
        assert math.isfinite(d.grasp_slip)
