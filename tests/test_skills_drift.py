"""asm_envs.skills.drift: differences of poses and skills in physical units."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asm_envs.skills import load_default_skill
from asm_envs.skills.drift import pose_difference, quaternion_angle_deg, skill_difference


def _quat_about(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.r_[math.cos(angle / 2), math.sin(angle / 2) * axis]


@pytest.mark.parametrize("angle_deg", [1e-9, 1e-6, 0.01, 5.0, 90.0, 179.0])
def test_the_angle_between_two_rotations_is_the_relative_rotation(angle_deg):
    q0 = _quat_about([0.3, -1.0, 0.2], 0.7)
    # a further rotation by angle_deg about another axis, composed on the right
    dq = _quat_about([1.0, 0.5, -0.4], math.radians(angle_deg))
    w0, v0, w1, v1 = q0[0], q0[1:], dq[0], dq[1:]
    q1 = np.r_[w0 * w1 - v0 @ v1, w0 * v1 + w1 * v0 + np.cross(v0, v1)]
    assert quaternion_angle_deg(q0, q1) == pytest.approx(angle_deg, rel=1e-6)
    assert quaternion_angle_deg(q0, -q1) == pytest.approx(angle_deg, rel=1e-6)  # sign-blind


def test_pose_difference_in_mm_and_deg():
    a = np.zeros((5, 7))
    a[:, 3] = 1.0
    b = a.copy()
    b[2, :3] = [0.003, -0.004, 0.0]  # 5 mm at one sample
    b[4, 3:] = _quat_about([0, 1, 0], math.radians(0.25))
    d = pose_difference(a, b)
    assert d["position_mm"] == pytest.approx(5.0)
    assert d["orientation_deg"] == pytest.approx(0.25)
    assert pose_difference(a, b[:4])["position_mm"] == math.inf


def test_a_skill_differs_from_itself_by_nothing():
    skill = load_default_skill()
    d = skill_difference(skill, skill)
    assert d["same_steps"] and d["position_mm"] == 0.0 and d["orientation_deg"] == 0.0
    assert d["expected_max_counts"] == [0.0] * 3 and d["expected_rms_counts"] == [0.0] * 3
