"""Canonical system and phase kernels."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from asm_envs.dmp import CanonicalSystem


@settings(max_examples=20, deadline=None)
@given(st.floats(0.2, 10.0))
def test_phase_matches_closed_form_and_ode(tau):
    cs = CanonicalSystem()
    t, p, u = cs.rollout(501, tau / 400, tau)
    w = 25.0 / (2 * tau)
    np.testing.assert_allclose(p, (1 + w * t) * np.exp(-w * t), rtol=1e-14, atol=1e-300)

    def rhs(_, x):  # tau du = a_u (b_u (0 - p) - u), tau dp = u
        pp, uu = x
        return [uu / tau, 25.0 * (25.0 / 4 * (0 - pp) - uu) / tau]

    sol = solve_ivp(rhs, (0, t[-1]), [1.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(sol.y[0], p, atol=1e-8)
    np.testing.assert_allclose(sol.y[1], u, atol=1e-8)
    assert p[0] == 1.0 and u[0] == 0.0


def test_centers_equally_spaced_in_time_and_widths():
    cs = CanonicalSystem(n_basis=25)
    s = np.linspace(0, 1, 25)
    np.testing.assert_allclose(cs.centers, (1 + 12.5 * s) * np.exp(-12.5 * s))
    assert np.all(np.diff(cs.centers) < 0)
    d = -np.diff(cs.centers)
    np.testing.assert_allclose(cs.widths[:-1], 1 / (0.55 * d) ** 2)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20))
def test_kernels_vanish_with_u_and_normalise(ps):
    cs = CanonicalSystem()
    p = np.array(ps)
    G0 = cs.phase_kernels(p, 0.0)
    assert np.all(G0 == 0.0)
    nb = cs.normalized_basis(p)
    assert np.all(np.isfinite(nb))
    np.testing.assert_allclose(nb.sum(-1), 1.0, rtol=1e-12)
    G = cs.phase_kernels(p, -0.3)
    np.testing.assert_allclose(G.sum(-1), -0.3, rtol=1e-12)


def test_forcing_equals_kernels_times_weights():
    cs = CanonicalSystem()
    rng = np.random.default_rng(0)
    W = rng.normal(size=(25, 4))
    _, p, u = cs.rollout(300, 0.01, 2.0)
    np.testing.assert_allclose(cs.forcing(p, u, W), cs.phase_kernels(p, u) @ W, atol=1e-12)
    assert np.all(cs.forcing(p, u, W)[0] == 0.0)  # u(0) = 0
