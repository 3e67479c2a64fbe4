"""The teacher's press (issue 30, item 4): a push off the roll axis presses the edge harder.

A human rolls the robot's hand by pressing down on one side of it. The wrist sensor sees
that press, so the z force loop, which holds the *measured* force at 1 N, lets the board
carry the press on top: the edge's normal force is 1 N + the press, whichever way the
board tilts. With ``push_lever = 0`` the push is a pure torque, as before.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from asm_envs.demos.collect import collect_demo
from asm_envs.demos.demonstrator import DemonstratorConfig, RollTeacher
from asm_envs.demos.records import METRIC_NAMES
from asm_envs.sim import ScrapingSim
from asm_envs.sim.knob_ranges import ROBOT_PUSH_LEVER


def test_press_force_is_the_torque_over_the_lever() -> None:
    rng = np.random.default_rng(0)
    cfg = DemonstratorConfig(push_lever=0.04)
    t = RollTeacher(0.1, 0, 100, 1 / 300, cfg, rng)
    assert t.press_force(0.1) == pytest.approx(2.5)
    assert t.press_force(-0.1) == pytest.approx(2.5)  # either side presses down
    pure = DemonstratorConfig(push_lever=0.0)
    assert RollTeacher(0.1, 0, 100, 1 / 300, pure, rng).press_force(0.1) == 0.0
    # the default teacher pushes with a pure torque; the press is the ablation's candidate
    assert DemonstratorConfig().push_lever == 0.0 < ROBOT_PUSH_LEVER
    with pytest.raises(ValueError, match="push_lever"):
        DemonstratorConfig(push_lever=-0.01)
    with pytest.raises(ValueError, match="push_lever"):
        DemonstratorConfig(push_lever=math.nan)


@pytest.mark.parametrize("tilt", [5.0, -5.0])
def test_the_board_carries_the_press_at_either_tilt_sign(tilt: float) -> None:
    sim = ScrapingSim()
    lever = 0.04
    demo = collect_demo(tilt, 0, seed=0, mode="corrected", sim=sim,
                        config=DemonstratorConfig(push_lever=lever))
    assert not demo.sim_unstable
    b1 = demo.plan_boundaries[0]
    press = np.abs(demo.external_roll_torque[b1:]) / lever
    fn = demo.metrics[b1:, METRIC_NAMES.index("normal_force")]
    # on average over primitives 2-3 the normal force is 1 N + the press (the loop's
    # integrator lags the press's changes, so sample by sample it is not exact)
    sel = slice(None)
    assert press.mean() > 0.05 and press.max() > 0.4
    assert np.mean(fn) - 1.0 == pytest.approx(press.mean(), abs=0.03)
    # a pure torque leaves the normal force at the set point
    plain = collect_demo(tilt, 0, seed=0, mode="corrected", sim=sim,
                         config=DemonstratorConfig(push_lever=0.0))
    fn0 = plain.metrics[b1:, METRIC_NAMES.index("normal_force")]
    assert np.mean(fn0[sel]) == pytest.approx(1.0, abs=0.03)


def test_tactile_average_feeds_the_mean_of_the_periods_loads() -> None:
    """``SimConfig(tactile_average=True)``: each sample's loads are the mean over its three
    control steps, read by the numpy reference at every step (the -v2 default; the -v1
    sensor, ``tactile_average=False``, samples the instant)."""
    import dataclasses

    from asm_envs.sim.simulator import SimConfig

    sims = {avg: ScrapingSim(dataclasses.replace(SimConfig(), tactile_average=avg))
            for avg in (False, True)}
    per_step: list[np.ndarray] = []
    logged: dict[bool, list[np.ndarray]] = {}
    for avg, sim in sims.items():
        sim.reset(roll_deg=5.0, seed=0)
        sim.contact_log = []
        home = sim.geometry.home_pos
        for k in range(600):
            z = home[2] - min(1.0, (k + 1) / 400) * (home[2] + 0.0005)
            sim.step(np.r_[home[0], home[1], z, 1.0, 0, 0, 0], force_control=k > 400,
                     roll_compliance=False)
            if not avg:
                sim._numpy_loads()  # the instant loads at every control step
                per_step.append(sim.pad_forces.copy())
        logged[avg] = [e[0] for e in sim.contact_log]
    # the same physics (the averaging reads, it does not act), so the instant sample is
    # every third step and the averaged one the mean of the three steps ending there
    steps = np.array(per_step)
    np.testing.assert_allclose(np.array(logged[False]), steps[2::3], atol=1e-12)
    means = steps.reshape(-1, 3, *steps.shape[1:]).mean(axis=1)
    np.testing.assert_allclose(np.array(logged[True]), means, rtol=1e-9, atol=1e-12)
    assert not np.allclose(means, steps[2::3])
    with pytest.raises(ValueError, match="tactile_average"):
        SimConfig(tactile_average=1)
