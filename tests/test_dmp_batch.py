"""Batched rollouts equal looped single rollouts."""

import numpy as np

from asm_envs.dmp import (
    batch_forcing,
    quat_from_rotvec,
    quat_mul,
    rollout_batch,
)


def test_position_batch_equals_loop(fitted_dmps):
    dmp, _, dt = fitted_dmps
    rng = np.random.default_rng(0)
    B, n = 6, 700
    starts = rng.normal(size=(B, 3)) * 0.01
    goals = dmp.goal + rng.normal(size=(B, 3)) * 0.02
    taus = rng.uniform(1.5, 2.5, B)
    taus[3] = taus[1]  # shared tau path
    C = rng.normal(size=(B, n, 3)) * 0.1
    rb = rollout_batch(dmp, n, dt, starts=starts, goals=goals, tau=taus, coupling=C)
    for i in range(B):
        r = dmp.rollout(n, dt, y0=starts[i], goal=goals[i], tau=taus[i], coupling=C[i])
        np.testing.assert_allclose(rb.y[i], r.y, atol=1e-12)
        np.testing.assert_allclose(rb.dy[i], r.dy, atol=1e-10)
        np.testing.assert_allclose(rb.ddy[i], r.ddy, atol=1e-8)
        np.testing.assert_allclose(rb.f[i], r.f, atol=1e-12)


def test_quaternion_batch_equals_loop(fitted_dmps):
    _, qd, dt = fitted_dmps
    rng = np.random.default_rng(1)
    B, n = 5, 700
    starts = quat_mul(quat_from_rotvec(rng.normal(size=(B, 3)) * 0.1), qd.Q0)
    goals = quat_mul(quat_from_rotvec(rng.normal(size=(B, 3)) * 0.5), qd.goal)
    goals[2] = -goals[2]  # sign of the goal must not matter
    taus = rng.uniform(1.5, 2.5, B)
    C = rng.normal(size=(B, n, 3)) * 0.1
    rb = rollout_batch(qd, n, dt, starts=starts, goals=goals, tau=taus, coupling=C)
    for i in range(B):
        r = qd.rollout(n, dt, Q0=starts[i], goal=goals[i], tau=taus[i], coupling=C[i])
        np.testing.assert_allclose(rb.Q[i], r.Q, atol=1e-12)
        np.testing.assert_allclose(rb.omega[i], r.omega, atol=1e-10)
        np.testing.assert_allclose(rb.domega[i], r.domega, atol=1e-8)
        np.testing.assert_allclose(rb.Qg[i], r.Qg, atol=1e-12)


def test_batch_callable_coupling(fitted_dmps):
    dmp, qd, dt = fitted_dmps
    B, n = 4, 300
    taus = np.full(B, 2.0)
    for model in (dmp, qd):
        r0 = rollout_batch(model, n, dt, tau=taus)
        r1 = rollout_batch(model, n, dt, tau=taus,
                           coupling=lambda state, phase: np.zeros((B, 3)))
        a0 = r0.y if model is dmp else r0.Q
        a1 = r1.y if model is dmp else r1.Q
        np.testing.assert_allclose(a1, a0, atol=1e-12)
    # a state feedback coupling: damping proportional to velocity
    rb = rollout_batch(dmp, n, dt, tau=taus,
                       coupling=lambda s, ph: -5.0 * s.dy)
    r = dmp.rollout(n, dt, tau=2.0, coupling=lambda s, ph: -5.0 * s.dy)
    np.testing.assert_allclose(rb.y[0], r.y, atol=1e-12)


def test_shared_basis_forcing_and_phase_forcing_argument(fitted_dmps):
    dmp, qd, dt = fitted_dmps
    taus = np.array([1.5, 2.0, 2.0, 2.5])
    n = 500
    p, u, f = batch_forcing([dmp, qd], taus, n, dt)
    for i, tau in enumerate(taus):
        np.testing.assert_allclose(f[i, :, :3], dmp.forcing(n, dt, tau), atol=1e-12)
        np.testing.assert_allclose(f[i, :, 3:], qd.forcing(n, dt, tau), atol=1e-12)
        np.testing.assert_allclose(p[i], dmp.cs.phase(np.arange(n) * dt, tau)[0])
    a = rollout_batch(qd, n, dt, tau=taus, phase_forcing=(p, u, f[..., 3:]))
    b = rollout_batch(qd, n, dt, tau=taus)
    np.testing.assert_allclose(a.Q, b.Q, atol=1e-14)


def test_dmp_package_imports_no_torch():
    import subprocess
    import sys

    code = ("import sys, asm_envs.dmp; "
            "assert 'torch' not in sys.modules and 'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
