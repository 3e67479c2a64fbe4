"""collect_demos: records, calibration to the paper's primitives, segmentation, seeding."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asm_envs.demos import Demo, Plan, collect_demos, nominal_trajectory
from asm_envs.sim import ScrapingSim, quat_to_zxy


@pytest.fixture(scope="module")
def sim() -> ScrapingSim:
    return ScrapingSim()


@pytest.fixture(scope="module")
def nominal(sim: ScrapingSim) -> list[Demo]:
    return collect_demos((0.0,), n_demos=4, seed=0, mode="nominal", progress=False, sim=sim)


def test_demo_record_shapes_and_rates(nominal: list[Demo]) -> None:
    for i, d in enumerate(nominal):
        assert d.trial == i and d.roll_deg == 0.0 and d.mode == "nominal"
        n = d.pose.shape[0]
        assert d.pose.shape == (n, 7) and d.pose.dtype == np.float64
        np.testing.assert_allclose(np.diff(d.t_pose), 1.0 / 300.0)
        np.testing.assert_allclose(np.linalg.norm(d.pose[:, 3:], axis=1), 1.0, atol=1e-9)
        assert d.tactile.dtype == np.int32 and d.tactile.shape[1] == 38
        np.testing.assert_allclose(np.diff(d.t_tactile), 0.01, atol=1e-9)
        assert abs(d.t_tactile[-1] - d.t_pose[-1]) < 0.011
        assert np.all((d.tactile >= 0) & (d.tactile <= 4095))
        assert d.segments.shape == (4,) and d.segments[0] == 0 and d.segments[-1] == n
        assert np.all(np.diff(d.segments) > 0)
        assert not d.sim_unstable and d.grasp_slip < 2e-3


def test_calibration_matches_the_paper_primitives(nominal: list[Demo]) -> None:
    """Durations ~2.6 / 3.7 / 3.6 s; 87 mm down; 65 mm stroke along y; ~5 deg in prim 1."""
    for d in nominal:
        dur = np.diff(d.segments) / 300.0
        assert 2.0 < dur[0] < 3.1 and 2.8 < dur[1] < 4.6 and 2.8 < dur[2] < 4.3, dur
        p1, p3 = d.primitive_slice(0), d.primitive_slice(2)
        dz = d.pose[p1.start, 2] - d.pose[p1.stop - 1, 2]
        dy = d.pose[p3.stop - 1, 1] - d.pose[p3.start, 1]
        assert 0.080 < dz < 0.094 and 0.058 < dy < 0.072, (dz, dy)
        q0, q1 = d.pose[p1.start, 3:], d.pose[p1.stop - 1, 3:]
        ang = 2 * math.degrees(math.acos(min(1.0, abs(float(q0 @ q1)))))
        assert 3.5 < ang < 7.0, ang
    total = np.array([d.t_pose[-1] for d in nominal])
    assert np.all((total > 8.5) & (total < 11.5))
    # human-like variability: durations differ between trials
    assert np.std([d.segments[1] for d in nominal]) > 5


def test_segments_agree_with_the_plan_stages(nominal: list[Demo]) -> None:
    for d in nominal:
        b1, b2 = d.plan_boundaries
        assert abs(d.segments[1] - b1) < 0.35 * 300
        assert abs(d.segments[2] - b2) < 0.35 * 300


def test_collect_is_deterministic(sim: ScrapingSim) -> None:
    a = collect_demos((2.5,), n_demos=1, seed=4, mode="corrected", progress=False, sim=sim)[0]
    b = collect_demos((2.5,), n_demos=1, seed=4, mode="corrected", progress=False, sim=sim)[0]
    c = collect_demos((2.5,), n_demos=1, seed=5, mode="corrected", progress=False, sim=sim)[0]
    for name in ("pose", "tactile", "t_tactile", "segments", "external_roll_torque", "wrench"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.tactile, c.tactile)
    assert not np.array_equal(a.external_roll_torque, c.external_roll_torque)


def test_corrected_mode_executes_the_given_plan(sim: ScrapingSim) -> None:
    plan = nominal_trajectory(sim.geometry, sim.dt)
    short = Plan(plan.poses[:1500], boundaries=(plan.boundaries[0], 1499))
    calls = []

    class Callable:
        n_steps = short.n_steps
        boundaries = short.boundaries

        def __call__(self, k: int) -> np.ndarray:
            calls.append(k)
            return short(k)

    (d,) = collect_demos((5.0,), n_demos=1, mode="corrected", plan=Callable(), progress=False,
                         sim=sim)
    assert calls == list(range(short.n_steps))
    np.testing.assert_array_equal(d.desired_pose, short.poses)
    # the teacher pushes only after contact, toward positive roll for a positive tilt
    assert np.all(d.external_roll_torque[: short.boundaries[0]] == 0.0)
    roll_end = quat_to_zxy(*d.pose[-1, 3:])[2]
    assert math.degrees(roll_end) > 3.0


def test_bad_arguments_raise(sim: ScrapingSim) -> None:
    with pytest.raises(ValueError, match="mode"):
        collect_demos(mode="teleop", progress=False, sim=sim)
    with pytest.raises(ValueError, match="n_demos"):
        collect_demos(n_demos=0, progress=False, sim=sim)
    with pytest.raises(ValueError, match="settings_deg"):
        collect_demos((30.0,), progress=False, sim=sim)
    with pytest.raises(ValueError, match="boundaries"):
        Plan(np.zeros((10, 7)), boundaries=(5, 20))
    with pytest.raises(ValueError, match="Plan"):
        collect_demos(mode="corrected", plan=np.zeros((10, 7)), progress=False, sim=sim)
