"""baselines.pi2: the authors' PI2 variant (no projection, adapted covariance), by hand."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.pi2 import pi2_time_update, pi2_time_update_cov


def test_without_projection_the_update_is_the_weighted_mean_of_the_samples():
    """One step, equal costs: uniform weights, so the update is the samples' mean."""
    eps = np.array([[1.0, -2.0], [3.0, 4.0]])
    g = np.array([[0.5, 0.1]])  # any non-zero activation
    out = pi2_time_update(np.zeros(2), eps, np.ones((2, 1)), g, projection=False)
    np.testing.assert_allclose(out, [2.0, 1.0])
    # with the projection, the same samples move only along g
    proj = pi2_time_update(np.zeros(2), eps, np.ones((2, 1)), g, projection=True)
    assert proj[0] / proj[1] == pytest.approx(0.5 / 0.1)


def test_damped_covariance_is_the_old_one_scaled_by_the_trace_ratio_root():
    """1-D, two samples +-1 with equal costs: the weighted ML variance is 1; the old
    variance 4 gives m = 1/4, and with damping 2 the new variance is 4 * (1/4)^(1/2) = 2."""
    eps = np.array([[1.0], [-1.0]])
    costs = np.ones((2, 3))
    g = np.ones((3, 1))
    theta, cov = pi2_time_update_cov(np.zeros(1), np.array([[4.0]]), eps, costs, g,
                                     cov_damping=2.0)
    assert theta == pytest.approx([0.0])
    assert cov[0, 0] == pytest.approx(2.0)
    # undamped: the ML variance itself
    _, cov0 = pi2_time_update_cov(np.zeros(1), np.array([[4.0]]), eps, costs, g,
                                  cov_damping=0.0)
    assert cov0[0, 0] == pytest.approx(1.0)


@pytest.mark.parametrize(("projection", "max_err"), [(True, 0.01), (False, 0.3)])
def test_covariance_shrinks_while_pi2_improves_a_tracking_cost(projection, max_err):
    """Both variants improve a tracking cost while the damped covariance narrows; without
    the projection (the authors' variant) every step's update moves every weight, so it
    gets less far before the exploration has shrunk (measured: 15 % of the start's error,
    against below 0.01 % with the projection)."""
    rng = np.random.default_rng(4)
    T, n = 60, 5
    centers = np.linspace(0, T - 1, n)
    g = np.exp(-0.5 * ((np.arange(T)[:, None] - centers) / 6.0) ** 2)
    g /= g.sum(axis=1, keepdims=True)
    y = g @ rng.uniform(-1, 1, n)
    theta, cov = np.zeros(n), 0.16 * np.eye(n)
    err0 = np.mean((g @ theta - y) ** 2)
    for _ in range(40):
        eps = rng.standard_normal((20, n)) @ np.linalg.cholesky(cov).T
        costs = ((g @ (theta + eps).T).T - y) ** 2
        theta, cov = pi2_time_update_cov(theta, cov, eps, costs, g, cov_damping=2.0,
                                         projection=projection)
    assert np.mean((g @ theta - y) ** 2) < max_err * err0
    assert np.trace(cov) < 0.1 * 0.16 * n  # the exploration narrowed
    np.testing.assert_allclose(cov, cov[0, 0] * np.eye(n))  # damped: a scaled sigma^2 I


def test_bad_covariances_are_refused():
    eps, c, g = np.ones((2, 2)), np.ones((2, 3)), np.ones((3, 2))
    for bad in (np.eye(3), np.array([[1.0, 2.0], [0.0, 1.0]]), -np.eye(2)):
        with pytest.raises(ValueError, match="symmetric positive definite"):
            pi2_time_update_cov(np.zeros(2), bad, eps, c, g)
    with pytest.raises(ValueError, match="cov_damping"):
        pi2_time_update_cov(np.zeros(2), np.eye(2), eps, c, g, cov_damping=-1.0)
    with pytest.raises(ValueError, match="projection"):
        pi2_time_update(np.zeros(2), eps, c, g, projection=1)
