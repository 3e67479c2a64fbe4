"""Phase-kernel modulation G (eq. CouplingTermPhaseModulator): invariants, torch/NumPy
agreement, and agreement with the DMP core's own kernels."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import make_kernels
from hypothesis import given, settings
from hypothesis import strategies as st

from feedback_models import PhaseKernelLayer, phase_kernels, phase_kernels_np
from feedback_models.phase import check_kernels, default_kernels, resolve_kernels

C25, H25 = make_kernels(25)


def _direct(p: np.ndarray, u: np.ndarray, c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Textbook form psi_i / sum_j psi_j * u, eq. GaussianBasisFunction / eq.
    CouplingTermPhaseModulator, without the softmax rewrite."""
    psi = np.exp(-h * (p[:, None] - c) ** 2)
    return psi / psi.sum(axis=1, keepdims=True) * u[:, None]


@settings(max_examples=60, deadline=None)
@given(p=st.floats(0.0, 1.0), u=st.floats(-5.0, 5.0))
def test_g_sums_to_u_and_matches_textbook_form(p, u):
    pa, ua = np.array([p]), np.array([u])
    g = phase_kernels_np(pa, ua, C25, H25)
    np.testing.assert_allclose(g.sum(), u, rtol=1e-12, atol=1e-12)  # partition of unity
    np.testing.assert_allclose(g, _direct(pa, ua, C25, H25), rtol=1e-10, atol=1e-14)
    gt = phase_kernels(torch.tensor(pa), torch.tensor(ua), torch.tensor(C25),
                       torch.tensor(H25)).numpy()
    np.testing.assert_allclose(gt, g, rtol=1e-12, atol=1e-15)
    # Same sign as u in every component (psi > 0).
    assert np.all(g * np.sign(u) >= 0)


def test_zero_velocity_gives_exact_zero_and_no_nan_far_out():
    p = np.array([-5.0, 0.0, 0.3, 1.0, 7.0])
    g = phase_kernels_np(p, np.zeros(5), C25, H25)
    assert np.all(g == 0.0)
    gt = phase_kernels(torch.tensor(p), torch.zeros(5, dtype=torch.float64),
                       torch.tensor(C25), torch.tensor(H25))
    assert torch.all(gt == 0)
    # Far from every centre the textbook ratio is 0/0 (every psi underflows); ours stays a
    # partition of unity, concentrated on the kernel with the largest log-kernel.
    far = phase_kernels_np(np.array([50.0]), np.array([1.0]), C25, H25)
    assert np.all(np.isfinite(far))
    assert far.sum() == pytest.approx(1.0)
    assert far.max() == pytest.approx(1.0)


def test_layer_is_fixed_and_differentiable_in_inputs():
    layer = PhaseKernelLayer(C25, H25, n_phase=25)
    assert list(layer.parameters()) == []  # kernels are buffers, not trained
    p = torch.tensor([0.4, 0.7], dtype=torch.float64, requires_grad=True)
    u = torch.tensor([-1.0, -2.0], dtype=torch.float64)
    g = layer(p, u)
    assert g.shape == (2, 25)
    g.sum().backward()  # sum_i G_i = u does not depend on p
    np.testing.assert_allclose(p.grad.numpy(), 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"centers": np.zeros((2, 2)), "widths": np.ones((2, 2))}, "centers"),
        ({"centers": np.zeros(3), "widths": np.ones(2)}, "widths"),
        ({"centers": np.zeros(3), "widths": -np.ones(3)}, "widths"),
        ({"centers": np.array([0, np.nan, 1.0]), "widths": np.ones(3)}, "centers"),
        ({"centers": np.zeros(3), "widths": np.ones(3), "n_phase": 4}, "centers"),
    ],
)
def test_bad_kernels_name_the_parameter(kw, name):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        check_kernels(**kw)


def _canonical_system_class():
    dmp = pytest.importorskip("asm_envs.dmp")
    cls = getattr(dmp, "CanonicalSystem", None)
    if cls is None:
        pytest.skip("asm_envs.dmp.CanonicalSystem not available yet")
    return cls


def test_g_equals_dmp_canonical_system_phase_kernels():
    """The PMNN's G must be the DMP's own (the paper places the centres "in the same way
    in the DMPs as well as in the PMNNs").

    The PMNN's default kernels are a copy of the DMP core's, so comparing the two alone
    cannot find a wrong centre: both are also checked against the module docstring of
    ``asm_envs.dmp.canonical``, worked out here: ``c_i = p(t_i)`` with ``t_i = i tau /
    (N - 1)``, ``p = (1 + w t) exp(-w t)``, ``w tau = a_u / 2 = 12.5``, and ``h_i = 1 /
    (0.55 (c_i - c_{i+1}))^2``, the last centre with its left neighbour's spacing.
    """
    cs = _canonical_system_class()(n_basis=25)
    rng = np.random.default_rng(0)
    p = np.concatenate([rng.uniform(0.0, 1.0, 200), [0.0, 1.0]])
    u = np.concatenate([-rng.uniform(0.0, 5.0, 200), [0.0, 0.0]])
    from feedback_models import PMNN

    wt = 12.5 * np.arange(25) / 24
    centres = (1 + wt) * np.exp(-wt)
    gap = centres[:-1] - centres[1:]
    widths = 1.0 / (0.55 * np.r_[gap, gap[-1]]) ** 2
    model = PMNN()  # default kernels come from the DMP core
    np.testing.assert_allclose(model.centers, centres, rtol=1e-14)
    np.testing.assert_allclose(model.widths, widths, rtol=1e-12)
    np.testing.assert_array_equal(model.centers, np.asarray(cs.centers, dtype=np.float64))
    np.testing.assert_array_equal(model.widths, np.asarray(cs.widths, dtype=np.float64))
    # G from the hand-computed kernels by the textbook ratio, against both implementations
    np.testing.assert_allclose(model.phase_kernels(p, u).reshape(len(p), 25),
                               _direct(p, u, centres, widths), rtol=1e-9, atol=1e-12)
    ref = np.asarray(cs.phase_kernels(p, u), dtype=np.float64)
    ours = model.phase_kernels(p, u)
    np.testing.assert_allclose(ours, ref.reshape(ours.shape), rtol=1e-9, atol=1e-12)


def test_resolve_kernels_gives_both_or_neither():
    """The one check every phase-modulated model runs on its centres and widths."""
    c, h = resolve_kernels(None, None, 25)
    d = default_kernels(25)
    np.testing.assert_array_equal(c, d[0])
    np.testing.assert_array_equal(h, d[1])
    c, h = resolve_kernels(C25, H25, 25)
    np.testing.assert_array_equal(c, C25)
    for half in ((C25, None), (None, H25)):
        with pytest.raises(ValueError, match="give both or neither"):
            resolve_kernels(*half, 25)
    with pytest.raises(ValueError, match="n_phase=24"):
        resolve_kernels(C25, H25, 24)
