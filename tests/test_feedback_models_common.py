"""Shared synthetic-data helpers for the feedback-model tests, plus tests of the data
container, the NMSE metric and the normaliser.

The helpers are imported by the other ``test_feedback_models_*`` modules (pytest puts
``tests/`` on ``sys.path``); they are not fixtures because the data depend on arguments.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from feedback_models import Normalizer, SupervisedSet, nmse

# Canonical system of DESIGN.md "Formulation" with tau = 1: critically damped,
# p(t) = (1 + w t) exp(-w t), w = a_u / 2 = 12.5, and u = tau * dp/dt.
OMEGA = 12.5
T_END = 0.6  # p(0.6) ~ 4e-3: the primitive is essentially over


def canonical(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p, u) of the analytic canonical system at times t (tau = 1)."""
    e = np.exp(-OMEGA * t)
    return (1.0 + OMEGA * t) * e, -(OMEGA**2) * t * e


def make_kernels(n: int = 25) -> tuple[np.ndarray, np.ndarray]:
    """DMP-style test kernels: centres equally spaced in time, widths from neighbour spacing.

    These stand in for ``asm_envs.dmp.CanonicalSystem``'s kernels, which the tests
    compare against separately when that module exists.
    """
    c, _ = canonical(np.linspace(0.0, 0.5, n))
    d = np.abs(np.diff(c))
    h = 1.0 / np.r_[d, d[-1]] ** 2
    return c, h


def phase_samples(n: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Random times along a primitive and their (t, p, u)."""
    t = rng.uniform(0.0, T_END, n)
    p, u = canonical(t)
    return t, p, u


def ambiguous_task(n: int, rng: np.random.Generator, D: int = 8) -> SupervisedSet:
    """The paper's argument for PMNN, as data: the same dS maps to different C at
    different phases.

    ``C = u (a(t) - kappa) (v . dS)`` with ``a(t) = cos(2 pi t / T)`` and ``kappa``
    chosen so that ``E[u (a - kappa)] = 0``. ``dS`` is independent of the phase, so
    the best phase-blind predictor ``E[C | dS]`` is 0 and any FFNN on dS alone scores
    NMSE ~ 1, while the target is exactly of the phase-modulated form.
    """
    t, p, u = phase_samples(n, rng)
    x = rng.normal(size=(n, D))
    v = np.linspace(1.0, -1.0, D)
    a = np.cos(2 * np.pi * t / T_END)
    # kappa from the exact time average (uniform t), not the sample, for a clean task.
    tt = np.linspace(0.0, T_END, 200001)
    _, uu = canonical(tt)
    kappa = np.mean(uu * np.cos(2 * np.pi * tt / T_END)) / np.mean(uu)
    C = (u * (a - kappa) * (x @ v))[:, None]
    return SupervisedSet(x, p, u, C)


def split(s: SupervisedSet, fractions: tuple[float, float] = (0.8, 0.1)):
    """Contiguous train / val / test split of an i.i.d. set."""
    n = s.n
    a = int(fractions[0] * n)
    b = a + int(fractions[1] * n)
    return s.subset(slice(0, a)), s.subset(slice(a, b)), s.subset(slice(b, n))


def random_set(n: int, rng: np.random.Generator, D: int = 6, M: int = 2,
               c_offset: float = 3.0) -> SupervisedSet:
    """Unstructured data with a non-zero target mean (so a bias-ful de-normalisation
    would show up as C != 0 at u = 0)."""
    _, p, u = phase_samples(n, rng)
    return SupervisedSet(rng.normal(size=(n, D)) * 5 + 1, p, u,
                         c_offset + rng.normal(size=(n, M)))


# ----------------------------------------------------------------- SupervisedSet


def _good(n: int = 5, D: int = 4, M: int = 2) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {"dS": rng.normal(size=(n, D)), "p": rng.uniform(size=n), "u": rng.uniform(size=n),
            "C": rng.normal(size=(n, M))}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("dS", np.zeros(5)),  # 1-D
        ("dS", np.zeros((0, 4))),  # empty
        ("dS", np.full((5, 4), np.nan)),
        ("p", np.zeros(4)),  # wrong length
        ("p", np.zeros((5, 1))),  # 2-D
        ("u", np.array([0.0, 1.0, np.inf, 0.0, 0.0])),
        ("u", ["a"] * 5),  # not numeric
        ("C", np.zeros(5)),  # 1-D target
        ("C", np.zeros((4, 2))),  # wrong rows
        ("C", np.array([[0.0, np.nan]] * 5)),
    ],
)
def test_supervised_set_errors_name_the_field(field, value):
    kw = _good()
    kw[field] = value
    with pytest.raises(ValueError, match=rf"^{field}:"):
        SupervisedSet(**kw)


def test_supervised_set_is_frozen_readonly_copy():
    kw = _good()
    s = SupervisedSet(**kw)
    kw["dS"][0, 0] = 123.0  # the caller's array, after construction
    assert s.dS[0, 0] != 123.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.dS = kw["dS"]  # type: ignore[misc]
    with pytest.raises(ValueError):
        s.C[0, 0] = 1.0
    assert (s.n, s.n_inputs, s.n_outputs, len(s)) == (5, 4, 2, 5)
    both = SupervisedSet.concatenate([s, s.subset([0, 2])])
    assert both.n == 7
    np.testing.assert_array_equal(both.C[5:], s.C[[0, 2]])


# ------------------------------------------------------------------------- NMSE


def test_nmse_definition():
    rng = np.random.default_rng(1)
    y = rng.normal(size=(1000, 3)) * [1.0, 10.0, 0.1]
    assert np.all(nmse(y, y) == 0)
    # Predicting the mean gives exactly 1 (population variance).
    np.testing.assert_allclose(nmse(np.broadcast_to(y.mean(0), y.shape), y), 1.0, rtol=1e-12)
    pred = y + rng.normal(size=y.shape)
    np.testing.assert_allclose(nmse(pred, y),
                               ((pred - y) ** 2).mean(0) / y.var(0), rtol=1e-12)
    # 1-D means one output dimension; a constant target gives 0 (exact) or inf.
    assert nmse(y[:, 0], y[:, 0]).shape == (1,)
    assert nmse(np.ones(4), np.ones(4))[0] == 0.0
    assert nmse(np.zeros(4), np.ones(4))[0] == np.inf
    with pytest.raises(ValueError, match="shapes differ"):
        nmse(y, y[:, :2])


@settings(max_examples=40, deadline=None)
@given(
    y=arrays(np.float64, (30, 2), elements=st.floats(-100, 100)),
    e=arrays(np.float64, (30, 2), elements=st.floats(-10, 10)),
    a=st.floats(0.01, 100),
    b=st.floats(-100, 100),
)
def test_nmse_affine_invariant(y, e, a, b):
    """Scaling and shifting prediction and target together leaves NMSE unchanged, which is
    why the models may compute it in normalised space."""
    if np.any(np.var(y, axis=0) < 1e-3):
        return
    np.testing.assert_allclose(nmse(a * (y + e) + b, a * y + b), nmse(y + e, y),
                               rtol=1e-6, atol=1e-9)


def test_normalizer_scale_only_vs_centred():
    rng = np.random.default_rng(2)
    C = 5.0 + rng.normal(size=(500, 2))
    x = rng.normal(size=(500, 3))
    x[:, 2] = 7.0  # a constant column must not divide by zero
    u = -rng.uniform(size=500)
    nz = Normalizer.fit(x, u, C, center_output=False)
    assert np.all(nz.c_offset == 0)
    np.testing.assert_allclose(nz.c_scale, np.sqrt((C**2).mean(0)))
    np.testing.assert_allclose(nz.u_scale, np.sqrt((u**2).mean()))
    assert nz.x_std[2] == 1.0
    assert np.all(nz.denorm_c(np.zeros((3, 2))) == 0)  # scale only: 0 stays 0
    nzc = Normalizer.fit(x, u, C, center_output=True)
    np.testing.assert_allclose(nzc.c_offset, C.mean(0))
    np.testing.assert_allclose(nzc.c_scale, C.std(0))
    np.testing.assert_allclose(nzc.denorm_c(nzc.norm_c(C)), C)
    r = Normalizer.from_state(nzc.to_state())
    np.testing.assert_array_equal(r.c_offset, nzc.c_offset)


def test_canonical_helper_solves_the_ode():
    """The helper the other tests rely on is the canonical system of DESIGN.md."""
    t = np.linspace(0.01, T_END, 7)
    p, u = canonical(t)
    h = 1e-6
    pp, up = canonical(t + h)
    pm, um = canonical(t - h)
    a_u, b_u = 25.0, 25.0 / 4
    np.testing.assert_allclose((pp - pm) / (2 * h), u, atol=1e-5)  # tau dp = u
    np.testing.assert_allclose((up - um) / (2 * h), a_u * (b_u * (0 - p) - u), atol=1e-4)
    p0, u0 = canonical(np.zeros(1))
    assert p0[0] == 1.0 and u0[0] == 0.0
