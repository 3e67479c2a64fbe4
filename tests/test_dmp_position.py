"""Position / sensor-trace DMP: reproduction, convergence, coupling extraction, goal moves."""

import numpy as np
import pytest

from asm_envs.dmp import DMP


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def demo(T=1001, dt=0.001, scale=1.0):
    """Point-to-point 3-D demo with a via-point bump, at rest at both ends."""
    s = np.linspace(0, 1, T)
    bump = (s * (1 - s)) ** 3 * 64
    y = np.stack([0.1 * min_jerk(s) * scale, 0.03 * bump + 0.02 * min_jerk(s),
                  -0.087 * min_jerk(s) * scale], axis=1)
    return y, dt


def test_reproduces_demo_and_converges():
    y, dt = demo()
    dmp = DMP(3).fit(y, dt)
    r = dmp.rollout()
    rng = np.ptp(y, axis=0)
    rmse = np.sqrt(np.mean((r.y - y) ** 2, axis=0))
    assert np.all(rmse < 0.01 * rng), rmse / rng
    long = dmp.rollout(n_steps=4000)
    np.testing.assert_allclose(long.y[-1], y[-1], atol=1e-6)
    np.testing.assert_allclose(long.dy[-1], 0.0, atol=1e-5)


def test_generalises_to_new_goal_and_tau():
    y, dt = demo()
    dmp = DMP(3).fit(y, dt)
    goal = y[-1] + np.array([0.02, -0.01, 0.03])
    r = dmp.rollout(goal=goal, tau=2.0, n_steps=8001)
    np.testing.assert_allclose(r.y[-1], goal, atol=1e-6)
    assert np.all(np.isfinite(r.y))


def smooth_coupling(dmp, n, dt):
    _, p, u = dmp.cs.rollout(n, dt, dmp.tau)
    rng = np.random.default_rng(7)
    W = rng.normal(size=(dmp.cs.n_basis, dmp.n_dims)) * 3.0
    return dmp.cs.phase_kernels(p, u) @ W  # PMNN-like: zero where u = 0


def test_coupling_target_recovers_injected_term():
    y, dt = demo()
    dmp = DMP(3).fit(y, dt)
    n = y.shape[0]
    C = smooth_coupling(dmp, n, dt)
    r = dmp.rollout(coupling=C)
    assert np.max(np.abs(r.y - dmp.rollout().y)) > 1e-4  # coupling had an effect
    Ct = dmp.coupling_target(r.y, dt)
    nmse = np.mean((Ct - C) ** 2, axis=0) / np.var(C, axis=0)
    assert np.all(nmse < 1e-3), nmse
    # with the rollout's own derivatives the extraction is exact
    Ce = dmp.coupling_target(r.y, dt, dy=r.dy, ddy=r.ddy)
    np.testing.assert_allclose(Ce, C, atol=1e-8 * np.abs(C).max())


def test_coupling_callable_equals_array():
    y, dt = demo()
    dmp = DMP(3).fit(y, dt)
    C = smooth_coupling(dmp, y.shape[0], dt)
    r1 = dmp.rollout(coupling=C)
    r2 = dmp.rollout(coupling=lambda state, phase: C[phase.k])
    np.testing.assert_allclose(r2.y, r1.y, atol=1e-12)
    np.testing.assert_allclose(r2.ddy, r1.ddy, atol=1e-8)


def test_zero_coupling_when_u_is_zero_keeps_convergence():
    y, dt = demo()
    dmp = DMP(3).fit(y, dt)
    n = 5000
    C = smooth_coupling(dmp, n, dt)
    r = dmp.rollout(n_steps=n, coupling=C)
    np.testing.assert_allclose(r.y[-1], dmp.goal, atol=1e-6)


def test_goal_move_mid_rollout_is_smooth():
    """Goal evolution: a goal jump moves g smoothly, so ddy has no jump."""
    y, dt = demo()
    dmp = DMP(3).fit(y, dt)
    n = y.shape[0]
    k_jump = 400
    G = np.tile(dmp.goal, (n, 1))
    G[k_jump:] += np.array([0.05, 0.05, -0.05])
    base = dmp.rollout()
    r = dmp.rollout(goal=G)
    typical = np.abs(np.diff(base.ddy, axis=0)).max(axis=0)
    jump = np.abs(np.diff(r.ddy, axis=0))[k_jump - 3:k_jump + 3].max(axis=0)
    assert np.all(jump <= 3 * typical), (jump, typical)
    # a goal jump without goal evolution would jump the acceleration by
    # a b dG / tau^2 in one step
    hard = dmp.alpha * dmp.beta * 0.05 / dmp.tau**2
    assert np.all(jump < 0.1 * hard)
    np.testing.assert_allclose(r.y[:k_jump + 1], base.y[:k_jump + 1], atol=1e-15)
    long = dmp.rollout(n_steps=6000, goal=np.tile(G[-1], (6000, 1)))
    np.testing.assert_allclose(long.y[-1], G[-1], atol=1e-6)
    const = dmp.rollout(goal=np.tile(dmp.goal, (n, 1)))
    np.testing.assert_allclose(const.y, base.y, atol=1e-12)


def test_multi_demo_fit_different_durations():
    ys, dts = [], []
    for T, sc in [(601, 1.0), (901, 1.05), (1201, 0.95)]:
        y, _ = demo(T=T, scale=sc)
        ys.append(y)
        dts.append(1 / 300)
    dmp = DMP(3).fit(ys, dts)
    assert dmp.tau == pytest.approx(np.mean([(len(y) - 1) / 300 for y in ys]))
    for y in ys:
        tau = (len(y) - 1) / 300
        r = dmp.rollout(n_steps=len(y), dt=1 / 300, tau=tau, y0=y[0], goal=y[-1])
        rmse = np.sqrt(np.mean((r.y - y) ** 2, axis=0))
        assert np.all(rmse < 0.02 * np.ptp(y, axis=0)), rmse / np.ptp(y, axis=0)


def test_sensor_trace_any_dimension():
    T, dt = 301, 0.01
    s = np.linspace(0, 1, T)
    traces = np.stack([(s * (1 - s)) ** 3 * 64 * (20 + j) + 10 * min_jerk(s) * np.cos(j)
                       for j in range(38)], axis=1) + np.arange(38)
    dmp = DMP(38).fit(traces, dt)
    r = dmp.rollout()
    assert r.y.shape == (T, 38)
    rmse = np.sqrt(np.mean((r.y - traces) ** 2, axis=0))
    assert np.all(rmse < 0.01 * np.ptp(traces, axis=0))


def test_fit_is_fit_weights_on_the_forcing_targets():
    """The shared regression (DMPBase.fit_weights) is what fit runs on its targets."""
    y, dt = demo()
    y2 = y[:800] * 0.9
    fitted = DMP(3).fit([y, y2], dt)
    by_hand = DMP(3)
    by_hand.fit_weights([by_hand.forcing_target(y, dt), by_hand.forcing_target(y2, dt)], dt)
    np.testing.assert_array_equal(by_hand.weights, fitted.weights)
