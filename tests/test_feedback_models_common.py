"""The feedback-model data container, the NMSE metric and the normaliser, and the
synthetic-phase helper of ``conftest`` that the other feedback-model tests rely on."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import T_END, canonical
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from feedback_models import Normalizer, SupervisedSet, nmse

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
    with pytest.raises(ValueError, match=rf"^{field}\b.*; allowed: "):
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
    # unique entries: hypothesis otherwise fills most arrays with one repeated value, and a
    # target without variance has no NMSE to compare (about half the examples were lost)
    y=arrays(np.float64, (30, 2), elements=st.floats(-100, 100), unique=True),
    e=arrays(np.float64, (30, 2), elements=st.floats(-10, 10)),
    a=st.floats(0.01, 100),
    b=st.floats(-100, 100),
)
def test_nmse_affine_invariant(y, e, a, b):
    """Scaling and shifting prediction and target together leaves NMSE unchanged, which is
    why the models may compute it in normalised space."""
    assume(np.all(np.var(y, axis=0) >= 1e-3))  # the rare near-constant column left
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
    """The helper the other tests rely on solves the 2nd-order canonical system
    (eq. CanonicalSystem of the paper, alpha_u = 25, beta_u = alpha_u / 4)."""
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
