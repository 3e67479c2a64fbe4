"""Force and roll-torque control, and the roll correction, on full scripted episodes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asm_envs.demos import collect_demos, nominal_trajectory, run_episode
from asm_envs.sim import ForceControlConfig, PIForceController, ScrapingSim


@pytest.fixture(scope="module")
def sim() -> ScrapingSim:
    return ScrapingSim()


@pytest.fixture(scope="module")
def corrected10(sim: ScrapingSim):
    return collect_demos((10.0,), n_demos=2, seed=11, mode="corrected", progress=False, sim=sim)


@pytest.fixture(scope="module")
def rigid10(sim: ScrapingSim):
    plan = nominal_trajectory(sim.geometry, sim.dt)
    return run_episode(sim, plan, roll_deg=10.0, seed=5, mode="nominal")


@pytest.fixture(scope="module")
def flat0(sim: ScrapingSim):
    plan = nominal_trajectory(sim.geometry, sim.dt)
    return run_episode(sim, plan, roll_deg=0.0, seed=5, mode="nominal")


def _steady(demo, prim: int = 2) -> slice:
    """Middle 80 % of a primitive (the steady part, away from its start/stop)."""
    s = demo.primitive_slice(prim)
    n = s.stop - s.start
    return slice(s.start + n // 10, s.stop - n // 10)


def test_pi_force_controller_drives_error_to_zero_on_a_spring() -> None:
    """Closed loop with a linear contact spring: the integral removes the steady error."""
    dt = 1.0 / 300.0
    ctrl = PIForceController(ForceControlConfig(), dt)
    k_series = 2000.0  # N/m, hand impedance in series with the contact
    z_plan, z_surface = 0.0, -0.0002
    force = 0.0
    for _ in range(900):
        z_cmd = z_plan + ctrl.update(force, True)
        force = max(0.0, k_series * (z_surface - z_cmd))
    assert force == pytest.approx(1.0, abs=1e-3)
    assert ctrl.update(force, False) == 0.0


@pytest.mark.parametrize("which", ["flat0", "corrected10"])
def test_z_force_tracks_1N_in_steady_scraping(which: str, request) -> None:
    demos = request.getfixturevalue(which)
    demos = demos if isinstance(demos, list) else [demos]
    for demo in demos:
        s = _steady(demo)
        ft = demo.metric("contact_force_z")[s]
        true = demo.metric("normal_force")[s]
        # what the loop measures stays within 0.3 N of its set point ...
        assert np.all(np.abs(ft - 1.0) < 0.3), (ft.min(), ft.max())
        # ... and the edge's true load averages 1 N
        assert abs(np.mean(true) - 1.0) < 0.1
        # The edge sticks and slips on the board at the published friction (0.3, -v2):
        # the true load chatters about its mean (std 0.21 N in primitive 2 of flat0,
        # 0.002 at -v1's 0.02) and leaves the 0.3 N band 11 % of the time. A regression
        # pin of that measurement (0.89 inside, flat0), not a property of the controller.
        assert np.mean(np.abs(true - 1.0) < 0.3) > 0.85


def test_roll_correction_aligns_blade_at_10deg(corrected10, rigid10) -> None:
    for demo in corrected10:
        mis = demo.metric("misalignment_deg")[demo.primitive_slice(2)]
        assert np.max(np.abs(mis)) < 1.5, np.max(np.abs(mis))
    mis_rigid = rigid10.metric("misalignment_deg")[rigid10.primitive_slice(2)]
    assert np.all(np.abs(mis_rigid - 10.0) < 1.5)  # rigid: stays near the tilt
    paint_corr = min(d.metric("paint_removed")[-1] for d in corrected10)
    paint_rigid = rigid10.metric("paint_removed")[-1]
    # >= 10 of the 11 one-millimetre columns: the grasp lets the tool shift ~0.4 mm along the
    # pinch axis under its own weight once the hand is rolled, so an outer column may stay
    assert paint_corr > 0.85
    assert paint_rigid < paint_corr - 0.25, (paint_rigid, paint_corr)
    flat_rigid = rigid10.metric("flat_contact_fraction")[_steady(rigid10)].mean()
    flat_corr = np.mean([d.metric("flat_contact_fraction")[_steady(d)].mean()
                         for d in corrected10])
    assert flat_corr > 0.95 and flat_rigid < 0.75


def test_flat_board_scrapes_the_whole_strip(flat0) -> None:
    assert flat0.metric("paint_removed")[-1] > 0.95
    assert np.abs(flat0.metric("misalignment_deg")[flat0.primitive_slice(2)]).max() < 1.0


def test_roll_compliance_yields_to_a_push(sim: ScrapingSim) -> None:
    """In free air, a constant push turns the hand at about ki * torque (admittance)."""
    sim.reset(seed=0)
    home = np.r_[sim.geometry.home_pos, 1.0, 0, 0, 0]
    tau = 0.02
    n = 150
    for _ in range(n):
        sim.step(home, force_control=False, roll_compliance=True, external_roll_torque=tau)
    ki = sim.config.roll.ki
    expected = ki * tau * n * sim.dt  # integral part dominates
    assert sim.hand_roll == pytest.approx(expected, rel=0.35)
    sim.reset(seed=0)
    for _ in range(n):
        sim.step(home, force_control=False, roll_compliance=False, external_roll_torque=tau)
    # rigid: only the impedance deflection tau / kp
    assert abs(sim.hand_roll) < 2 * tau / sim.scene_config.hand_kp_rot
    assert math.isfinite(sim.roll_torque)
