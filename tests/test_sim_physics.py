"""Physics of the scraping scene: tilt stage, grasp, edge compliance, determinism."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from conftest import press_on_board
from hypothesis import given
from hypothesis import strategies as st

from asm_envs.demos import nominal_trajectory, run_episode
from asm_envs.demos.demonstrator import minimum_jerk
from asm_envs.demos.records import METRIC_NAMES
from asm_envs.sim import ScrapingSim, board_quat, quat_to_zxy, zxy_to_quat


@pytest.fixture(scope="module")
def sim() -> ScrapingSim:
    return ScrapingSim()


_press = press_on_board


def test_reset_rejects_out_of_range_tilt(sim: ScrapingSim) -> None:
    with pytest.raises(ValueError, match=r"roll_deg=25.0.*\[-20.0, 20.0\]"):
        sim.reset(roll_deg=25.0)
    with pytest.raises(ValueError, match="pitch_deg"):
        sim.reset(pitch_deg=-20.5)
    with pytest.raises(ValueError, match="roll_deg"):
        sim.reset(roll_deg=float("nan"))


@pytest.mark.parametrize(("roll", "pitch"), [(0.0, 0.0), (12.0, 0.0), (-7.0, 15.0), (20.0, -20.0)])
def test_tilt_stage_sets_board_normal_without_rebuild(sim: ScrapingSim, roll: float,
                                                      pitch: float) -> None:
    model = sim.model
    sim.reset(roll_deg=roll, pitch_deg=pitch, seed=0)
    assert sim.model is model
    r, p = math.radians(roll), math.radians(pitch)
    # R_y(r) @ R_x(p) applied to z: analytic normal
    expected = np.array([math.sin(r) * math.cos(p), -math.sin(p), math.cos(r) * math.cos(p)])
    bid = model.body("board").id
    normal = sim.data.xmat[bid].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(normal, expected, atol=1e-12)
    q = board_quat(r, p)
    np.testing.assert_allclose(np.linalg.norm(q), 1.0)


_angle = st.floats(-1.4, 1.4, allow_nan=False)


@given(_angle, _angle, _angle)
def test_euler_quaternion_round_trip(yaw: float, pitch: float, roll: float) -> None:
    q = zxy_to_quat(yaw, pitch, roll)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    np.testing.assert_allclose(quat_to_zxy(*q), (yaw, pitch, roll), atol=1e-9)
    # and it is the rotation of the hand's joint chain R_z(yaw) R_x(pitch) R_y(roll)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, q)
    cz, sz, cx, sx, cy, sy = (np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch),
                              np.cos(roll), np.sin(roll))
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    np.testing.assert_allclose(mat.reshape(3, 3), rz @ rx @ ry, atol=1e-12)


def test_grasp_settles_and_wrench_is_gravity_compensated(sim: ScrapingSim) -> None:
    sim.reset(seed=0)
    home = np.r_[sim.geometry.home_pos, 1.0, 0, 0, 0]
    for _ in range(300):
        sim.step(home, force_control=False, roll_compliance=False)
    assert not sim.sim_unstable
    # Hanging still, MuJoCo's soft friction lets the tool creep in the grasp: in the robot's
    # grasp (-v2; fingers 33.6 deg below horizontal) 0.114 mm in this 1 s, steadily (0.38
    # mm/s measured over 5 s), against 0.010 mm in the -v1 grasp. A regression pin of that
    # measurement with a 1.75x margin; an episode's slip, on the board, is 0.34 mm at 5 deg.
    assert sim.grasp_slip < 2e-4
    np.testing.assert_allclose(sim.wrench, 0.0, atol=2e-3)
    # the grip: each finger presses the adapter with about the configured force
    grip = sim.pad_forces.sum(axis=1)
    np.testing.assert_allclose(grip, sim.scene_config.grip_force, rtol=0.1)
    np.testing.assert_allclose(sim.pose[:3], sim.geometry.home_pos, atol=2e-4)


def test_edge_load_distribution_follows_tilt(sim: ScrapingSim) -> None:
    """Compliance carries the tilt: the edge's load centroid and the contact torque keep
    growing over 0-10 deg instead of jumping to one corner (rigid blade)."""
    x_edge = np.linspace(-1.0, 1.0, sim.scene_config.n_edge)
    centroids, torques, flat = [], [], []
    for tilt in (0.0, 2.5, 5.0, 7.5, 10.0):
        _press(sim, tilt)
        f = sim.edge_forces
        assert abs(f.sum() - 1.0) < 0.1
        centroids.append(float(-(f * x_edge).sum() / f.sum()))
        torques.append(sim.roll_torque)
        flat.append(sim.flat_contact_fraction)
    assert np.all(np.diff(centroids) > 0.02), centroids
    assert np.all(np.diff(torques) > 2e-4), torques
    assert centroids[0] == pytest.approx(0.0, abs=0.01)
    assert flat[0] == 1.0 and flat[-1] < 0.8


def test_tilt_sign_symmetry(sim: ScrapingSim) -> None:
    _press(sim, 5.0)
    pos = sim.edge_forces.copy(), sim.roll_torque
    _press(sim, -5.0)
    neg = sim.edge_forces.copy(), sim.roll_torque
    np.testing.assert_allclose(pos[0], neg[0][::-1], atol=5e-3)
    assert pos[1] == pytest.approx(-neg[1], rel=0.05)


@pytest.mark.parametrize("pitch", [-5.0, 5.0])
def test_pitch_keeps_the_edge_flat_and_the_load_centred(sim: ScrapingSim, pitch: float) -> None:
    """Pitch turns the board about world x, the edge's own axis: the edge stays parallel to
    the surface, so (unlike roll) the load spreads over the whole edge, centred, with no
    roll torque, and force control still holds about 1 N along world z."""
    x_edge = np.linspace(-1.0, 1.0, sim.scene_config.n_edge)
    _press(sim, 0.0, pitch_deg=pitch)
    assert not sim.sim_unstable
    f = sim.edge_forces
    assert sim.flat_contact_fraction == 1.0
    assert abs(float((f * x_edge).sum() / f.sum())) < 0.02
    assert sim.contact_force_z == pytest.approx(1.0, abs=0.15)
    # the surface normal carries the z force: |F_n| ~ F_z / cos(pitch), within friction
    assert f.sum() == pytest.approx(1.0 / math.cos(math.radians(pitch)), rel=0.15)
    assert abs(sim.misalignment_deg) < 0.5
    roll_torque_at_pitch = abs(sim.roll_torque)
    _press(sim, 5.0)
    assert roll_torque_at_pitch < 0.1 * abs(sim.roll_torque)
    assert sim.misalignment_deg == pytest.approx(5.0, abs=0.5)


def test_force_control_follows_a_pitched_stroke(sim: ScrapingSim) -> None:
    """On a board pitched by +-3 deg the 65 mm stroke climbs or descends ~3.4 mm; the z
    force loop follows the ramp, so the whole strip is still scraped. A PI loop lags a
    ramp: uphill (+pitch, the surface rises along +y) it presses harder, downhill softer."""
    plan = nominal_trajectory(sim.geometry, sim.dt)
    fz_col = METRIC_NAMES.index("contact_force_z")
    mean_fz = {}
    for pitch in (-3.0, 0.0, 3.0):
        demo = run_episode(sim, plan, roll_deg=0.0, pitch_deg=pitch, seed=0, mode="nominal")
        fz = demo.metrics[plan.boundaries[1] + 30:, fz_col]
        assert not demo.sim_unstable and demo.grasp_slip < 2e-3
        assert sim.paint_fraction > 0.95, (pitch, sim.paint_fraction)
        assert 0.5 < min(fz) and max(fz) < 1.6, (pitch, min(fz), max(fz))
        mean_fz[pitch] = float(np.mean(fz))
    assert mean_fz[-3.0] < mean_fz[0.0] < mean_fz[3.0], mean_fz
    assert mean_fz[0.0] == pytest.approx(1.0, abs=0.1)


def test_same_seed_bit_identical_different_seed_differs(sim: ScrapingSim) -> None:
    def run(seed: int) -> tuple[np.ndarray, np.ndarray]:
        sim.reset(roll_deg=3.0, seed=seed)
        home = sim.geometry.home_pos
        poses, tac = [], []
        for k in range(150):
            z = home[2] - 0.01 * k / 150
            sim.step(np.r_[home[0], home[1], z, 1.0, 0, 0, 0], force_control=False,
                     roll_compliance=True, external_roll_torque=0.01)
            poses.append(sim.pose)
            if sim.new_tactile:
                tac.append(sim.tactile.copy())
        return np.array(poses), np.array(tac)

    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert a[1].dtype == np.int32 and a[1].shape[1] == 38
    assert not np.array_equal(a[1], c[1])  # tactile noise comes from the seed
    assert np.array_equal(a[0], c[0])  # the physics has no randomness of its own


def test_tactile_rate_is_100hz(sim: ScrapingSim) -> None:
    sim.reset(seed=0)
    home = np.r_[sim.geometry.home_pos, 1.0, 0, 0, 0]
    flags = []
    for _ in range(30):
        sim.step(home, force_control=False, roll_compliance=False)
        flags.append(sim.new_tactile)
    assert sum(flags) == 10 and flags[2] and flags[5] and not flags[0]
    assert sim.model.opt.timestep <= 0.002
    assert sim.n_substeps * sim.model.opt.timestep == pytest.approx(1.0 / 300.0)


def test_instability_is_flagged_not_raised(sim: ScrapingSim) -> None:
    sim.reset(seed=0)
    bad = np.r_[sim.geometry.home_pos, 1.0, 0, 0, 0]
    sim.data.qvel[:] = 1e12  # a diverging state
    for _ in range(5):
        sim.step(bad, force_control=False, roll_compliance=False)
    assert sim.sim_unstable
    sim.reset(seed=0)
    assert not sim.sim_unstable


def test_step_rejects_nan_pose_and_renormalises_quaternion(sim: ScrapingSim) -> None:
    sim.reset(seed=0)
    pose = np.r_[sim.geometry.home_pos, 1.0, 0, 0, 0]
    with pytest.raises(ValueError, match="desired_pose"):
        sim.step(np.r_[pose[:2], np.nan, pose[3:]], force_control=False, roll_compliance=False)
    sim.reset(seed=0)
    sim.step(np.r_[pose[:3], 2.0, 0, 0, 0], force_control=False, roll_compliance=False)
    a = sim.data.ctrl[:6].copy()
    sim.reset(seed=0)
    sim.step(pose, force_control=False, roll_compliance=False)
    np.testing.assert_array_equal(a, sim.data.ctrl[:6])


def test_tilt_reaches_tactile_only_through_contact(sim: ScrapingSim) -> None:
    """No leak: while the blade is in the air, the board's tilt changes no tactile count,
    wrench or pose bit; once it touches, the tactile pattern depends on the tilt."""
    def run(roll: float, z_end: float) -> tuple[np.ndarray, np.ndarray]:
        sim.reset(roll_deg=roll, seed=3)
        home = sim.geometry.home_pos
        tac, wr = [], []
        n = 780
        for k in range(n + 300):
            s = float(minimum_jerk(np.array(min(1.0, (k + 1) / n))))
            z = home[2] + (z_end - home[2]) * s
            sim.step(np.r_[home[0], home[1], z, 1.0, 0, 0, 0], force_control=k >= n,
                     roll_compliance=False)
            wr.append(sim.wrench)
            if sim.new_tactile:
                tac.append(sim.tactile.copy())
        return np.array(tac), np.array(wr)

    air0, w0 = run(0.0, 0.02)
    air15, w15 = run(15.0, 0.02)  # edge stays >= 18 mm above the tilted board
    assert np.array_equal(air0, air15) and np.array_equal(w0, w15)
    touch0, _ = run(0.0, -0.0005)
    touch10, _ = run(10.0, -0.0005)
    # same seed, so the same noise: any difference is contact mechanics
    assert np.abs(touch10[-50:].mean(0) - touch0[-50:].mean(0)).max() > 1.5


def test_impedance_control_tracks_a_desired_pose_in_air(sim: ScrapingSim) -> None:
    """The joint chain realises the commanded quaternion; the hand settles on the target."""
    sim.reset(seed=0)
    home = sim.geometry.home_pos
    start = np.r_[home, 1.0, 0, 0, 0]
    goal = np.r_[home + [0.004, -0.003, -0.01], zxy_to_quat(0.05, 0.07, -0.06)]
    n = 600
    for k in range(n + 300):
        s = float(minimum_jerk(np.array(min(1.0, (k + 1) / n))))
        pose = start + (goal - start) * s
        sim.step(pose, force_control=False, roll_compliance=False)
    actual = sim.pose
    np.testing.assert_allclose(actual[:3], goal[:3], atol=3e-4)
    ang = 2 * np.degrees(np.arccos(min(1.0, abs(float(actual[3:] @ goal[3:])))))
    assert ang < 0.3, ang
    assert sim.grasp_slip < 1.5e-3
