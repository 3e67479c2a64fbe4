"""The robot's grasp (issue 30, item 1): the scene's fingers against the real robot's logged palm.

The reference is independent of our code: the palm orientation the authors' robot logged in
both shipped real trials (``prim<i>/orientation``, forward kinematics of its joints;
``shared/data/robot_geometry.md``). In the palm frame the pinch runs along x, the approach
(out of the palm, along the fingers) is z, and the middle finger's side is +y; RF sits at
palm +x, which is world -x.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import mujoco
import numpy as np
import pytest
from conftest import press_on_board

from asm_envs.calibration.real_trial import SHIPPED_TRIALS, load_real_trial
from asm_envs.sim import ScrapingSim
from asm_envs.sim.scene import (
    ROBOT_APPROACH_DEG,
    SceneConfig,
    approach_axis,
    finger_sensor_rotation,
)
from asm_envs.sim.simulator import SimConfig
from asm_envs.sim.tactile import load_electrodes

#: The robot's grasp: the default scene since -v2 (docs/robot_grasp.md).
ROBOT = {"pinch_axis": "x", "approach_deg": ROBOT_APPROACH_DEG, "blade_offset": 0.0}


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(n, 4) w-first unit quaternions -> (n, 3, 3), written out here as a reference."""
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


@pytest.fixture(scope="module")
def logged_palm() -> dict[tuple[str, int], np.ndarray]:
    """Each shipped trial's palm rotations (n, 3, 3) in primitives 2 and 3."""
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the hand-208 trial's faulty LF channels
        for name, (path, _, _) in SHIPPED_TRIALS.items():
            trial = load_real_trial(path)
            for prim in (2, 3):
                out[(name, prim)] = _quat_to_matrix(trial.primitive(prim).quaternion)
    return out


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def test_approach_angle_is_the_logged_palms(logged_palm: dict) -> None:
    """ROBOT_APPROACH_DEG: the palm z below horizontal, mean of the four (trial, primitive)."""
    means = []
    for rot in logged_palm.values():
        z = rot[:, :, 2]
        means.append(np.degrees(np.arctan2(-z[:, 2], np.hypot(z[:, 0], z[:, 1]))).mean())
    assert ROBOT_APPROACH_DEG == pytest.approx(np.mean(means), abs=0.05)
    assert all(31.0 < m < 36.0 for m in means)


def test_finger_frames_match_the_logged_palm(logged_palm: dict) -> None:
    """Finger 0 (world -x) is RF at palm +x: its sensor axes against the logged palm's."""
    rf = finger_sensor_rotation(0, "x", ROBOT_APPROACH_DEG)
    lf = finger_sensor_rotation(1, "x", ROBOT_APPROACH_DEG)
    for key, rot in logged_palm.items():
        px, py, pz = (rot[:, :, i].mean(axis=0) for i in range(3))
        # distal along the approach; the face's outward normal (-z_s) toward the other
        # finger; RF's -y side (electrodes 1-6) and LF's +y side (11-16) toward the
        # middle finger. The logs' few degrees of yaw and board-stage roll remain.
        assert _angle_deg(rf[:, 0], pz) < 7.0, key
        assert _angle_deg(lf[:, 0], pz) < 7.0, key
        assert _angle_deg(rf[:, 2], px) < 7.0, key  # RF sits at palm +x: face toward -x
        assert _angle_deg(lf[:, 2], -px) < 7.0, key
        assert _angle_deg(-rf[:, 1], py) < 7.0, key
        assert _angle_deg(lf[:, 1], py) < 7.0, key
        assert px[0] < -0.99  # the palm's x, so the pinch, runs along world -x


def test_rf6_and_lf16_face_the_middle_finger_side() -> None:
    """The electrode normals in the hand frame: RF6 and LF16 point up and forward."""
    _, nrm = load_electrodes()
    up_fwd = np.array([0.0, math.sin(math.radians(ROBOT_APPROACH_DEG)),
                       math.cos(math.radians(ROBOT_APPROACH_DEG))])
    rf6 = finger_sensor_rotation(0, "x", ROBOT_APPROACH_DEG) @ nrm[5]
    lf16 = finger_sensor_rotation(1, "x", ROBOT_APPROACH_DEG) @ nrm[15]
    assert rf6 @ up_fwd > 0.95 and lf16 @ up_fwd > 0.95


def test_approach_axis_and_its_checks() -> None:
    np.testing.assert_array_equal(approach_axis(90.0), [0.0, 0.0, -1.0])
    a = approach_axis(30.0)
    np.testing.assert_allclose(a, [0.0, math.sqrt(3) / 2, -0.5], atol=1e-15)
    with pytest.raises(ValueError, match="approach_deg"):
        SceneConfig(pinch_axis="y", approach_deg=30.0)
    with pytest.raises(ValueError, match="blade_direction"):
        SceneConfig(blade_direction="sideways")
    with pytest.raises(ValueError, match="approach_deg"):
        approach_axis(0.0)


@pytest.fixture(scope="module", params=["approach", "vertical"])
def robot_sim(request: pytest.FixtureRequest) -> ScrapingSim:
    scene = dataclasses.replace(SceneConfig(), **ROBOT, blade_direction=request.param)
    return ScrapingSim(SimConfig(scene=scene))


def test_robot_grasp_holds_and_is_gravity_compensated(robot_sim: ScrapingSim) -> None:
    sim = robot_sim
    sim.reset(seed=0)
    home = np.r_[sim.geometry.home_pos, 1.0, 0, 0, 0]
    for _ in range(300):
        sim.step(home, force_control=False, roll_compliance=False)
    assert not sim.sim_unstable
    # grasp_slip is in mm: under 1 um hanging still (the tilted pads carry the weight
    # partly in shear, so the tool creeps a fraction of a micrometre)
    assert sim.grasp_slip < 1e-3
    np.testing.assert_allclose(sim.wrench, 0.0, atol=2e-3)
    np.testing.assert_allclose(sim.pad_forces.sum(axis=1), sim.scene_config.grip_force,
                               rtol=0.1)
    # finger 0 (RF) sits at world -x of finger 1
    m, d = sim.model, sim.data
    f0, f1 = (d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"finger{s}")]
              for s in (0, 1))
    assert f1[0] - f0[0] > 0.015 and abs(f1[1] - f0[1]) < 1e-9


def test_robot_grasp_edge_touches_flat_and_loads_mirror_with_the_tilt(
        robot_sim: ScrapingSim) -> None:
    press_on_board(robot_sim, 0.0)
    flat = robot_sim.edge_forces.copy()
    assert abs(flat.sum() - 1.0) < 0.1
    assert robot_sim.flat_contact_fraction == 1.0
    press_on_board(robot_sim, 5.0)
    pos = robot_sim.edge_forces.copy()
    press_on_board(robot_sim, -5.0)
    neg = robot_sim.edge_forces.copy()
    assert abs(pos.sum() - 1.0) < 0.1
    # the geometry is mirror-symmetric about the stroke's vertical plane
    np.testing.assert_allclose(pos, neg[::-1], atol=5e-3)
    assert not np.allclose(pos, flat, atol=5e-3)
