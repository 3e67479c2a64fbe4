"""SO(3) operations against scipy's independent implementation (scalar-last!)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from asm_envs.dmp import (
    quat_angular_acceleration,
    quat_angular_velocity,
    quat_conj,
    quat_exp,
    quat_fix_sign_flips,
    quat_log,
    quat_mul,
)


def to_scipy(q):
    return Rotation.from_quat(np.asarray(q)[..., [1, 2, 3, 0]])


def from_scipy(r):
    return r.as_quat()[..., [3, 0, 1, 2]]


@st.composite
def rotvecs(draw):
    """Rotation vectors incl. near identity and near pi."""
    axis = np.array(draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3)))
    if np.linalg.norm(axis) < 1e-3:
        axis = np.array([1.0, 0.0, 0.0])
    axis /= np.linalg.norm(axis)
    kind = draw(st.sampled_from(["tiny", "generic", "near_pi"]))
    if kind == "tiny":
        ang = draw(st.floats(0.0, 1e-6))
    elif kind == "near_pi":
        ang = np.pi - draw(st.floats(0.0, 1e-6))
    else:
        ang = draw(st.floats(0.0, np.pi))
    return axis * ang


@settings(max_examples=200, deadline=None)
@given(rotvecs())
def test_log_is_half_scipy_rotvec_and_exp_inverts(rv):
    q = from_scipy(Rotation.from_rotvec(rv))
    v = quat_log(q)
    assert np.all(np.isfinite(v))
    # same rotation as scipy (rotation vectors of angle ~pi may differ by sign)
    assert to_scipy(quat_exp(v)).approx_equal(Rotation.from_rotvec(rv), atol=1e-9)
    if np.linalg.norm(rv) < np.pi - 1e-4:
        np.testing.assert_allclose(2 * v, rv, atol=1e-12)
    q2 = quat_exp(v)  # equal up to the double-cover sign
    assert min(np.abs(q2 - q).max(), np.abs(q2 + q).max()) < 1e-12


@settings(max_examples=200, deadline=None)
@given(rotvecs(), rotvecs())
def test_composition_matches_scipy(a, b):
    qa = from_scipy(Rotation.from_rotvec(a))
    qb = from_scipy(Rotation.from_rotvec(b))
    ref = Rotation.from_rotvec(a) * Rotation.from_rotvec(b)
    assert to_scipy(quat_mul(qa, qb)).approx_equal(ref, atol=1e-12)
    assert to_scipy(quat_conj(qa)).approx_equal(Rotation.from_rotvec(a).inv(), atol=1e-12)


def test_shortest_arc_and_batched():
    rng = np.random.default_rng(0)
    q = from_scipy(Rotation.random(50, random_state=1))
    v = quat_log(q)
    v_neg = quat_log(-q)
    np.testing.assert_allclose(v, v_neg, atol=1e-12)
    assert np.all(np.linalg.norm(v, axis=-1) <= np.pi / 2 + 1e-12)
    qq = q.reshape(5, 10, 4)
    np.testing.assert_allclose(quat_log(qq).reshape(50, 3), v)
    x = rng.normal(size=(5, 10, 3))
    np.testing.assert_allclose(quat_log(quat_exp(x * 0.5)), x * 0.5, atol=1e-12)
    np.testing.assert_array_equal(quat_exp(np.zeros(3)), [1, 0, 0, 0])
    np.testing.assert_array_equal(quat_log(np.array([1.0, 0, 0, 0])), [0, 0, 0])


def test_sign_flip_repair_and_angular_velocity():
    dt = 0.01
    t = np.arange(200) * dt
    w_true = np.array([0.3, -0.2, 0.5])
    rv = t[:, None] * w_true  # constant world-frame angular velocity
    q = from_scipy(Rotation.from_rotvec(rv))
    flipped = q.copy()
    flipped[50:120] *= -1
    flipped[150] *= -1
    fixed = quat_fix_sign_flips(flipped)
    np.testing.assert_allclose(fixed, q * np.sign(q[0, 0]), atol=1e-15)
    w = quat_angular_velocity(flipped, dt)
    np.testing.assert_allclose(w, np.broadcast_to(w_true, w.shape), atol=1e-10)
    np.testing.assert_allclose(quat_angular_acceleration(flipped, dt), 0.0, atol=1e-7)


def test_angular_velocity_inverts_integrator():
    rng = np.random.default_rng(3)
    dt = 0.005
    w = rng.normal(size=(100, 3))
    q = np.empty((101, 4))
    q[0] = [1, 0, 0, 0]
    for k in range(100):
        q[k + 1] = quat_mul(quat_exp(w[k] * dt / 2), q[k])  # eq. QuatIntegration
    np.testing.assert_allclose(quat_angular_velocity(q, dt)[:100], w, atol=1e-9)
