"""The optional numba kernels and the numpy/Python fallback give the same results.

numba is optional: without it only the fallback runs (and these comparisons
are skipped); with it both paths are exercised here.
"""

import numpy as np
import pytest

from asm_envs.dmp import _accel, batch_forcing, quat_from_rotvec, quat_mul, rollout_batch


def run_all(dmp, qd, dt):
    rng = np.random.default_rng(0)
    B, n = 4, 650
    taus = rng.uniform(1.5, 2.5, B)
    starts = quat_mul(quat_from_rotvec(rng.normal(size=(B, 3)) * 0.1), qd.Q0)
    C = rng.normal(size=(B, n, 3)) * 0.1
    single_q = qd.rollout(n, dt, tau=taus[0], coupling=C[0], omega0=np.array([0.1, 0, 0.2]))
    single_p = dmp.rollout(n, dt, tau=taus[0], coupling=C[0])
    bp = rollout_batch(dmp, n, dt, tau=taus, coupling=C)
    bq = rollout_batch(qd, n, dt, starts=starts, tau=taus, coupling=C)
    f = batch_forcing([dmp, qd], taus, n, dt)[2]
    return single_q, single_p, bp, bq, f


@pytest.mark.skipif(not _accel._HAVE_NUMBA, reason="numba not installed")
def test_numba_matches_fallback(monkeypatch, fitted_dmps):
    dmp, qd, dt = fitted_dmps
    monkeypatch.setenv("ASM_ENVS_DMP_NUMBA", "1")
    assert _accel.enabled()
    fast = run_all(dmp, qd, dt)
    monkeypatch.setenv("ASM_ENVS_DMP_NUMBA", "0")
    assert not _accel.enabled()
    slow = run_all(dmp, qd, dt)
    sq, sp, bp, bq, f = fast
    sq2, sp2, bp2, bq2, f2 = slow
    np.testing.assert_allclose(sq.Q, sq2.Q, atol=1e-13)
    np.testing.assert_allclose(sq.omega, sq2.omega, atol=1e-11)
    np.testing.assert_allclose(sq.domega, sq2.domega, atol=1e-9)
    np.testing.assert_allclose(sp.y, sp2.y, atol=1e-13)
    np.testing.assert_allclose(bp.y, bp2.y, atol=1e-12)
    np.testing.assert_allclose(bp.ddy, bp2.ddy, atol=1e-8)
    np.testing.assert_allclose(bq.Q, bq2.Q, atol=1e-12)
    np.testing.assert_allclose(bq.domega, bq2.domega, atol=1e-8)
    np.testing.assert_allclose(f, f2, atol=1e-12)


def test_fallback_path_batch_equals_loop(monkeypatch, fitted_dmps):
    """The pure numpy path (what runs without numba) also matches single rollouts."""
    monkeypatch.setenv("ASM_ENVS_DMP_NUMBA", "0")
    dmp, qd, dt = fitted_dmps
    sq, sp, bp, bq, _ = run_all(dmp, qd, dt)
    np.testing.assert_allclose(bp.y[0], sp.y, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(bq.Q, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(sq.Q, axis=-1), 1.0, atol=1e-14)


def test_each_step_has_one_definition_compiled_or_not():
    """pos_step / quat_step and their gains: the compiled twin (what the numba kernels
    call) computes bit for bit what the Python one computes, also on numpy arrays."""
    rng = np.random.default_rng(4)
    y, v, g, f = rng.normal(size=(4, 50))
    kab, kat, it2 = _accel.pos_gains(25.0, 6.25, 2.6)
    assert (kab, kat, it2) == _accel.pos_gains_py(25.0, 6.25, 2.6)
    dt = 1 / 300
    arrays = _accel.pos_step_py(y, v, g, f, kab, kat, it2, dt)
    for i in range(y.size):
        one = _accel.pos_step(y[i], v[i], g[i], f[i], kab, kat, it2, dt)
        assert one == tuple(float(a[i]) for a in arrays)
    assert _accel.quat_gains(25.0, 6.25, 3.69) == _accel.quat_gains_py(25.0, 6.25, 3.69)
    q = quat_from_rotvec(rng.normal(size=3) * 0.3)
    qg = quat_from_rotvec(rng.normal(size=3) * 0.3)
    args = (*q, *rng.normal(size=3), *qg, *rng.normal(size=3),
            *_accel.quat_gains_py(25.0, 6.25, 3.69), dt)
    assert _accel.quat_step(*args) == _accel.quat_step_py(*args)


def test_callable_and_array_couplings_take_the_same_steps(fitted_dmps):
    """The callable-coupling loops (single and batched) and the array paths integrate
    the same discrete system, through the one pos_step."""
    dmp, _, dt = fitted_dmps
    rng = np.random.default_rng(5)
    C = rng.normal(size=(650, 3)) * 0.05
    by_array = dmp.rollout(650, dt, coupling=C)
    by_callable = dmp.rollout(650, dt, coupling=lambda state, phase: C[phase.k])
    np.testing.assert_allclose(by_callable.y, by_array.y, atol=1e-13)
    np.testing.assert_allclose(by_callable.ddy, by_array.ddy, atol=1e-9)
    batched = rollout_batch(dmp, 650, dt, tau=np.full(2, dmp.tau),
                            coupling=lambda state, phase: np.broadcast_to(C[phase.k], (2, 3)))
    np.testing.assert_array_equal(batched.y[0], batched.y[1])
    np.testing.assert_allclose(batched.y[0], by_callable.y, atol=1e-13)
