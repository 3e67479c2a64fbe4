"""PCA+RBF and autoencoder+RBF: separated feature learning followed by the closed-form
phase-modulated linear layer (Section "Comparison between Separated versus Embedded
Feature Representation and Phase-Dependent Learning")."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import make_kernels, phase_samples, random_set, split

from feedback_models import PCARBF, AutoencoderRBF, SupervisedSet, fit_pca, nmse
from feedback_models.rbf import fit_phase_linear_ridge, phase_linear_features

C25, H25 = make_kernels(25)
AE_TRAINING = AutoencoderRBF.default_training
AE_FAST = dict(training=replace(AE_TRAINING, max_steps=300, eval_every=50), num_threads=1)


def _g(p, u):
    psi = np.exp(-H25 * (p[:, None] - C25) ** 2)
    return psi / psi.sum(1, keepdims=True) * u[:, None]


def low_rank_phase_linear_task(n, rng, k=5, D=38, M=2, noise=0.0) -> SupervisedSet:
    """dS on a k-dim subspace of R^D; C = sum_i G_i(p,u) (A_i s + a_i), exactly the
    PCA+RBF model class (PCA of rank-k data recovers s up to an invertible map)."""
    s = rng.normal(size=(n, k)) * np.linspace(2.0, 1.0, k)
    L = rng.normal(size=(k, D))
    dS = s @ L + rng.normal(size=D) * 3 + noise * rng.normal(size=(n, D))
    _, p, u = phase_samples(n, rng)
    A = rng.normal(size=(M, 25, k))
    a = rng.normal(size=(M, 25))
    C = np.einsum("nj,nmj->nm", _g(p, u), np.einsum("mjk,nk->nmj", A, s) + a)
    return SupervisedSet(dS, p, u, C)


def test_pca_keeps_the_fewest_components_for_the_variance():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2000, 6)) * np.array([10.0, 5.0, 2.0, 1.0, 0.1, 0.01])
    ratio = np.array([100, 25, 4, 1, 0.01, 1e-4]) / 130.0101
    for variance, k in [(0.7, 1), (0.9, 2), (0.99, 3), (0.995, 4), (0.99999, 5)]:
        pca = fit_pca(x, variance)
        cum = np.cumsum(pca["explained_variance_ratio"])
        assert pca["components"].shape == (k, 6), variance
        assert cum[k - 1] >= variance and (k == 1 or cum[k - 2] < variance)
    np.testing.assert_allclose(fit_pca(x, 0.99)["explained_variance_ratio"], ratio, rtol=0.1)
    assert fit_pca(x, 0.99, n_components=3)["components"].shape == (3, 6)


def test_pcarbf_closed_form_recovers_phase_linear_ground_truth():
    rng = np.random.default_rng(1)
    train, val, test = split(low_rank_phase_linear_task(4000, rng, k=5))
    model = PCARBF(variance=0.99, centers=C25, widths=H25)
    h = model.fit(train, val)
    assert model.n_components == 5
    assert h.stop_reason == "closed_form"
    err = nmse(model.predict(test.dS, test.p, test.u), test.C)
    assert np.all(err < 1e-3), err
    one = np.stack([model.predict_one(test.dS[i], test.p[i], test.u[i]) for i in range(20)])
    np.testing.assert_allclose(one, model.predict(test.dS[:20], test.p[:20], test.u[:20]),
                               rtol=1e-9, atol=1e-9)
    W, b = model.phase_linear_weights()
    assert W.shape == (2, 25, 5) and b.shape == (2, 25)


def test_ridge_is_chosen_per_output_by_validation_nmse():
    rng = np.random.default_rng(2)
    n, P = 300, 40
    F = rng.normal(size=(n, P))
    beta = rng.normal(size=(P, 2))
    y = F @ beta
    y[:, 1] = rng.normal(size=n)  # output 1 is pure noise: heavy ridge wins on validation
    Fv = rng.normal(size=(n, P))
    yv = Fv @ beta
    yv[:, 1] = rng.normal(size=n)
    grid = (1e-10, 1e-4, 1e-2, 1.0, 100.0)
    sol = fit_phase_linear_ridge(F, y, Fv, yv, grid)
    assert sol["grid_val_nmse"].shape == (5, 2)
    np.testing.assert_array_equal(sol["best_index"], np.argmin(sol["grid_val_nmse"], axis=0))
    assert sol["ridge"][0] <= 1e-4 and sol["ridge"][1] >= 1.0
    # The smallest ridge is ordinary least squares.
    ols = np.linalg.lstsq(F, y[:, :1], rcond=None)[0]
    np.testing.assert_allclose(sol["beta"][:, :1], ols, rtol=1e-6, atol=1e-8)


def test_phase_linear_features_layout():
    rng = np.random.default_rng(3)
    G, z = rng.normal(size=(4, 3)), rng.normal(size=(4, 2))
    F = phase_linear_features(G, z)
    assert F.shape == (4, 9)
    np.testing.assert_array_equal(F[:, 1 * 3 + 0], G[:, 1] * z[:, 0])
    np.testing.assert_array_equal(F[:, 2 * 3 + 2], G[:, 2])  # bias column


@pytest.mark.parametrize("cls", [PCARBF, AutoencoderRBF])
def test_rbf_families_are_exactly_zero_when_u_is_zero(cls):
    rng = np.random.default_rng(4)
    data = random_set(400, rng, D=10, M=3, c_offset=3.0)  # non-zero target mean
    kw = AE_FAST if cls is AutoencoderRBF else {}
    model = cls(centers=C25, widths=H25, **kw)
    model.fit(data, data)
    # Random head weights too, not only the fitted ones.
    for trial in range(2):
        if trial:
            model._W = rng.normal(size=model._W.shape) * 10
            model._b = rng.normal(size=model._b.shape) * 10
            model._fast = model._build_fast()
        dS = rng.normal(size=(50, 10)) * 10
        p = rng.uniform(-0.5, 1.5, 50)
        assert np.all(model.predict(dS, p, np.zeros(50)) == 0.0)
        assert np.all(model.predict_one(dS[0], p[0], 0.0) == 0.0)
        assert np.all(model.predict(dS, p, np.full(50, -1.0)) != 0.0)


def test_autoencoder_rbf_latent_defaults_to_pca_dimension_and_fits():
    rng = np.random.default_rng(5)
    train, val, test = split(low_rank_phase_linear_task(3000, rng, k=4, noise=0.01))
    pca = PCARBF(centers=C25, widths=H25)
    pca.fit(train, val)
    ae = AutoencoderRBF(centers=C25, widths=H25, hidden=(16,), num_threads=1,
                        training=replace(AE_TRAINING, max_steps=1500, eval_every=50, lr=3e-3))
    h = ae.fit(train, val)
    assert ae.n_components == ae.pca_dimension == pca.n_components == 4
    rec = h.extra["autoencoder"]
    assert rec["val_mse"][0] > min(rec["val_mse"])  # training reduced reconstruction error
    # Separated features: the AE code is a nonlinear map of s, so the linear head is only
    # approximately right, but far better than chance.
    err = nmse(ae.predict(test.dS, test.p, test.u), test.C)
    assert np.all(err < 0.3), err
    one = np.stack([ae.predict_one(test.dS[i], test.p[i], test.u[i]) for i in range(20)])
    np.testing.assert_allclose(one, ae.predict(test.dS[:20], test.p[:20], test.u[:20]),
                               rtol=1e-9, atol=1e-9)
    r = ae.reconstruct(test.dS)
    assert r.shape == test.dS.shape
    assert np.mean((r - test.dS) ** 2) < np.var(test.dS)


def test_autoencoder_keeps_its_own_training_defaults():
    # The autoencoder shares TrainingConfig with PMNN/FFNN but not its defaults.
    assert AE_TRAINING.dropout == 0.0 and AE_TRAINING.max_steps == 3000
    ae = AutoencoderRBF()
    assert ae.training is AE_TRAINING
    assert AutoencoderRBF.from_config(ae.config).training == AE_TRAINING
    assert PCARBF.default_training is None and "lr" not in PCARBF().config


def test_autoencoder_rbf_seeded_reproducible_and_explicit_latent():
    rng = np.random.default_rng(6)
    data = random_set(500, rng, D=8, M=1)
    a = AutoencoderRBF(latent=3, centers=C25, widths=H25, seed=3, **AE_FAST)
    b = AutoencoderRBF(latent=3, centers=C25, widths=H25, seed=3, **AE_FAST)
    a.fit(data, data)
    b.fit(data, data)
    assert a.n_components == 3
    np.testing.assert_array_equal(a.predict(data.dS, data.p, data.u),
                                  b.predict(data.dS, data.p, data.u))


@pytest.mark.parametrize(
    ("cls", "kw", "name"),
    [
        (PCARBF, {"variance": 0.0}, "variance"),
        (PCARBF, {"variance": 1.5}, "variance"),
        (PCARBF, {"ridge": ()}, "ridge"),
        (PCARBF, {"ridge": -1.0}, "ridge"),
        (PCARBF, {"components": 0}, "components"),
        (AutoencoderRBF, {"latent": 0}, "latent"),
        (AutoencoderRBF, {"hidden": (3, -1)}, "hidden"),
        (AutoencoderRBF, {"training": {"max_steps": 10}}, "training"),
    ],
)
def test_bad_kwargs_name_the_parameter(cls, kw, name):
    with pytest.raises(ValueError, match=rf"^{name}="):
        cls(centers=C25, widths=H25, **kw)
