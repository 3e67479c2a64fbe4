"""Quaternion DMP: reproduction, convergence, coupling extraction, sign flips."""

import numpy as np

from asm_envs.dmp import QuaternionDMP, quat_angle, quat_from_rotvec, quat_mul


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def quat_demo(T=1001, dt=0.001, deg=(5.0, -3.0, 2.0)):
    s = np.linspace(0, 1, T)
    bump = (s * (1 - s)) ** 3 * 64
    rv = np.radians(np.array(deg)) * min_jerk(s)[:, None]
    rv[:, 1] += np.radians(2.0) * bump
    q0 = quat_from_rotvec(np.array([0.1, 0.2, -0.3]))
    return quat_mul(quat_from_rotvec(rv), q0), dt


def test_reproduces_demo_and_converges():
    Q, dt = quat_demo()
    dmp = QuaternionDMP().fit(Q, dt)
    r = dmp.rollout()
    err = np.degrees(quat_angle(r.Q, Q))
    assert err.max() < 0.5, err.max()
    long = dmp.rollout(n_steps=4000)
    assert np.degrees(quat_angle(long.Q[-1], Q[-1])) < 1e-4
    np.testing.assert_allclose(np.linalg.norm(r.Q, axis=1), 1.0, atol=1e-14)


def test_new_goal_far_away_converges():
    Q, dt = quat_demo()
    dmp = QuaternionDMP().fit(Q, dt)
    goal = quat_from_rotvec(np.array([2.5, 0.0, 1.0]))  # ~155 deg away
    r = dmp.rollout(goal=goal, n_steps=6000)
    assert np.all(np.isfinite(r.Q))
    assert np.degrees(quat_angle(r.Q[-1], goal)) < 1e-4


def test_coupling_target_recovers_injected_term():
    Q, dt = quat_demo()
    dmp = QuaternionDMP().fit(Q, dt)
    n = Q.shape[0]
    _, p, u = dmp.cs.rollout(n, dt, dmp.tau)
    W = np.random.default_rng(5).normal(size=(25, 3)) * 2.0
    C = dmp.cs.phase_kernels(p, u) @ W
    r = dmp.rollout(coupling=C)
    assert np.degrees(quat_angle(r.Q, dmp.rollout().Q)).max() > 0.1
    Ct = dmp.coupling_target(r.Q, dt)
    nmse = np.mean((Ct - C) ** 2, axis=0) / np.var(C, axis=0)
    assert np.all(nmse < 1e-3), nmse
    # sign flips in the recorded data do not matter
    Qf = r.Q.copy()
    Qf[300:700] *= -1
    np.testing.assert_allclose(dmp.coupling_target(Qf, dt), Ct, atol=1e-9)


def test_coupling_callable_equals_array():
    Q, dt = quat_demo(T=301, dt=0.01)
    dmp = QuaternionDMP().fit(Q, dt)
    _, p, u = dmp.cs.rollout(301, dt, dmp.tau)
    C = dmp.cs.phase_kernels(p, u) @ np.ones((25, 3))
    r1 = dmp.rollout(coupling=C)
    r2 = dmp.rollout(coupling=lambda state, phase: C[phase.k])
    np.testing.assert_allclose(r2.Q, r1.Q, atol=1e-14)
    np.testing.assert_allclose(r2.domega, r1.domega, atol=1e-10)


def test_fit_repairs_sign_flips_and_multi_demo():
    demos, dts = [], []
    for T in (400, 700):
        Q, _ = quat_demo(T=T)
        demos.append(Q)
        dts.append(1 / 300)
    flipped = [d.copy() for d in demos]
    flipped[0][100:200] *= -1
    a = QuaternionDMP().fit(demos, dts)
    b = QuaternionDMP().fit(flipped, dts)
    np.testing.assert_allclose(a.weights, b.weights, atol=1e-8)
    for d in demos:
        r = a.rollout(n_steps=len(d), dt=1 / 300, tau=(len(d) - 1) / 300, Q0=d[0], goal=d[-1])
        assert np.degrees(quat_angle(r.Q, d)).max() < 0.5


def test_forcing_target_matches_rollout_equations():
    """f_target along a fitted rollout equals the forcing used (exact inversion)."""
    Q, dt = quat_demo()
    dmp = QuaternionDMP().fit(Q, dt)
    r = dmp.rollout()
    ft = dmp.forcing_target(r.Q, dt, goal=dmp.goal)
    np.testing.assert_allclose(ft[:-2], r.f[:-2], atol=1e-7)
