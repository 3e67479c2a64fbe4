"""Bad input raises ValueError naming the parameter."""

import numpy as np
import pytest

from asm_envs.dmp import DMP, CanonicalSystem, QuaternionDMP, quat_normalize, rollout_batch


def good_demo(T=200):
    s = np.linspace(0, 1, T)
    return np.stack([s**2 * (3 - 2 * s)] * 3, axis=1)


def good_quats(T=200):
    s = np.linspace(0, 1, T)
    a = 0.1 * s
    return np.stack([np.cos(a), np.sin(a), 0 * s, 0 * s], axis=1)


def test_nan_in_demos():
    y = good_demo()
    y[10, 1] = np.nan
    with pytest.raises(ValueError,
                       match=r"^demos\[0\]\[10, 1\]=nan is out of range; allowed: finite"):
        DMP(3).fit(y, 0.01)
    q = good_quats()
    q[5, 0] = np.inf
    with pytest.raises(ValueError, match=r"demos\[0\]"):
        QuaternionDMP().fit(q, 0.01)


def test_mismatched_shapes():
    with pytest.raises(ValueError,
                       match=r"^demos\[0\]\.shape=\(100, 2\) is out of range; allowed: \(T, 3\)"):
        DMP(3).fit(np.zeros((100, 2)), 0.01)
    with pytest.raises(ValueError, match=r"demos\[1\]"):
        DMP(3).fit([good_demo(), np.zeros((100, 2))], 0.01)
    with pytest.raises(ValueError, match="dt"):
        DMP(3).fit([good_demo(), good_demo()], [0.01])
    dmp = DMP(3).fit(good_demo(), 0.01)
    with pytest.raises(ValueError, match="coupling"):
        dmp.rollout(100, 0.01, coupling=np.zeros((99, 3)))
    with pytest.raises(ValueError, match="y0"):
        dmp.rollout(y0=np.zeros(2))
    with pytest.raises(ValueError, match="starts"):
        rollout_batch(dmp, 100, 0.01, starts=np.zeros((4, 2)))
    with pytest.raises(ValueError, match="coupling"):
        dmp.rollout(100, 0.01, coupling=lambda s, p: np.zeros(2))


def test_tau_and_dt():
    dmp = DMP(3).fit(good_demo(), 0.01)
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="tau"):
            dmp.rollout(tau=bad)
    with pytest.raises(ValueError, match="dt"):
        dmp.rollout(dt=-0.1)
    with pytest.raises(ValueError, match=r"^dt=0\.05 is out of range; allowed: < tau"):
        dmp.rollout(tau=0.1, dt=0.05)
    with pytest.raises(ValueError, match="tau"):
        rollout_batch(dmp, 100, 0.01, tau=np.array([1.0, -1.0]))
    with pytest.raises(ValueError, match="tau"):
        CanonicalSystem().phase(np.arange(3), 0.0)


def test_n_basis():
    for bad in (1, 0, 2.5):
        with pytest.raises(ValueError, match="n_basis"):
            DMP(3, n_basis=bad)
        with pytest.raises(ValueError, match="n_basis"):
            QuaternionDMP(n_basis=bad)


def test_non_unit_quaternions():
    q = good_quats()
    q[50] *= 1.01
    with pytest.raises(ValueError, match=r"^\|demos\[0\]\[50\]\|=1\.01.*allowed: unit quaternions"):
        QuaternionDMP().fit(q, 0.01)
    with pytest.raises(ValueError, match="goal"):
        QuaternionDMP().fit(good_quats(), 0.01).rollout(goal=np.array([2.0, 0, 0, 0]))
    # small deviations are normalised: the fitted DMP starts and ends on the unit
    # quaternions of the demo and is the DMP of the normalised demo
    q = good_quats() * (1 + 1e-5)
    dmp = QuaternionDMP().fit(q, 0.01)
    unit = good_quats()  # the same rotations, of norm 1 by construction
    np.testing.assert_allclose(dmp.Q0, unit[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(dmp.goal, unit[-1], rtol=0, atol=1e-12)
    ref = QuaternionDMP().fit(unit, 0.01)
    np.testing.assert_allclose(dmp.weights, ref.weights, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(dmp.rollout().Q, ref.rollout().Q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(quat_normalize(q), axis=1), 1.0)
    with pytest.raises(ValueError, match=r"allowed: \(T, 4\)"):
        QuaternionDMP().fit(np.ones((100, 3)), 0.01)


def test_too_short_demo():
    with pytest.raises(ValueError,
                       match=r"^len\(demos\[0\]\)=10 is out of range; allowed: >= 20 samples"):
        DMP(3).fit(good_demo(10), 0.01)
    with pytest.raises(ValueError, match="at least"):
        DMP(3).coupling_target(good_demo(2), 0.01)
