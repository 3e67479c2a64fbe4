"""PMNN (eqs. phase_modulation_layer, CouplingTermPhaseModulator) and the FFNN baseline:
structure, batching over output dimensions, training, selection, reproducibility."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import (
    ambiguous_task,
    make_kernels,
    phase_samples,
    random_set,
    split,
)

from feedback_models import FFNN, PMNN, SupervisedSet, TrainingConfig, nmse

C25, H25 = make_kernels(25)
# "fit" only to set shapes/normaliser
FAST = dict(training=TrainingConfig(max_steps=60, eval_every=20), num_threads=1)


def _pmnn(**kw) -> PMNN:
    return PMNN(centers=C25, widths=H25, **kw)


def _randomise(model, rng, scale=1.0) -> None:
    model.set_weights({k: rng.normal(size=v.shape) * scale
                       for k, v in model.get_weights().items()})


def _g(p, u, model) -> np.ndarray:
    """G of eq. CouplingTermPhaseModulator on the model's normalised phase velocity."""
    psi = np.exp(-model.widths * (p[:, None] - model.centers) ** 2)
    return psi / psi.sum(1, keepdims=True) * (u / model.normalizer.u_scale)[:, None]


def _reference_pmnn(model: PMNN, dS, p, u) -> np.ndarray:
    """Independent per-output-network implementation (explicit loop over M), eq.
    phase_modulation_layer then C = w^T m."""
    W = model.get_weights()
    nz = model.normalizer
    x = (dS - nz.x_mean) / nz.x_std
    G = _g(p, u, model)
    out = np.empty((dS.shape[0], model.n_outputs))
    for m in range(model.n_outputs):
        h = x
        for i in range(len(model.hidden)):
            h = np.tanh(h @ W[f"W{i}"][m].T + W[f"b{i}"][m])
        mvec = G * (h @ W["Wm"][m].T + W["bm"][m])
        out[:, m] = mvec @ W["w"][m]
    return out * nz.c_scale


def _reference_ffnn(model: FFNN, dS, p, u) -> np.ndarray:
    W = model.get_weights()
    nz = model.normalizer
    x = np.concatenate([dS, p[:, None], u[:, None]], 1) if model.phase_inputs else dS
    x = (x - nz.x_mean) / nz.x_std
    out = np.empty((dS.shape[0], model.n_outputs))
    for m in range(model.n_outputs):
        h = x
        for i in range(len(model.hidden)):
            h = np.tanh(h @ W[f"W{i}"][m].T + W[f"b{i}"][m])
        out[:, m] = h @ W["w"][m] + W["b"][m]
    return out * nz.c_scale + nz.c_offset


# ------------------------------------------------------------------- structure


@pytest.mark.parametrize("hidden", [(), (7,), (9, 5)])
def test_pmnn_output_is_exactly_zero_when_u_is_zero(hidden):
    rng = np.random.default_rng(0)
    data = random_set(300, rng, D=6, M=3, c_offset=3.0)  # non-zero target mean
    model = _pmnn(hidden=hidden, n_phase=25, **FAST)
    model.fit(data, data)
    for trial in range(3):
        if trial:
            _randomise(model, rng, scale=3.0)
        dS = rng.normal(size=(50, 6)) * 10
        p = rng.uniform(-0.5, 1.5, 50)
        C = model.predict(dS, p, np.zeros(50))
        assert C.shape == (50, 3) and C.dtype == np.float64
        assert np.all(C == 0.0)
        assert np.all(model.predict_one(dS[0], p[0], 0.0) == 0.0)
        # ...and it is not trivially zero elsewhere.
        assert np.all(np.abs(model.predict(dS, p, np.full(50, -1.0))) > 0)


@pytest.mark.parametrize("hidden", [(), (7,), (9, 5)])
def test_pmnn_batched_outputs_equal_separate_networks(hidden):
    rng = np.random.default_rng(1)
    data = random_set(300, rng, D=6, M=3)
    model = _pmnn(hidden=hidden, **FAST)
    model.fit(data, data)
    _randomise(model, rng)
    dS = rng.normal(size=(40, 6))
    _, p, u = phase_samples(40, rng)
    np.testing.assert_allclose(model.predict(dS, p, u), _reference_pmnn(model, dS, p, u),
                               rtol=1e-10, atol=1e-12)
    # Changing network 1's weights changes only output 1.
    w = model.get_weights()
    before = model.predict(dS, p, u)
    w["Wm"][1] += 1.0
    model.set_weights(w)
    after = model.predict(dS, p, u)
    np.testing.assert_array_equal(after[:, [0, 2]], before[:, [0, 2]])
    assert np.all(after[:, 1] != before[:, 1])


@pytest.mark.parametrize("phase_inputs", [False, True])
def test_ffnn_batched_outputs_equal_separate_networks(phase_inputs):
    rng = np.random.default_rng(2)
    data = random_set(300, rng, D=6, M=3)
    model = FFNN(hidden=(8, 5), phase_inputs=phase_inputs, **FAST)
    model.fit(data, data)
    _randomise(model, rng)
    dS = rng.normal(size=(40, 6))
    _, p, u = phase_samples(40, rng)
    np.testing.assert_allclose(model.predict(dS, p, u), _reference_ffnn(model, dS, p, u),
                               rtol=1e-10, atol=1e-12)
    # A normal FFNN has an output bias: nothing makes it vanish at u = 0.
    assert np.all(model.predict(dS, p, np.zeros(40)) != 0)


def test_pmnn_without_hidden_layer_is_phase_modulated_linear():
    """hidden=() gives m = G * (W dS + b): C = sum_i G_i (w_i (W_i x + b_i)),
    affine in dS at fixed phase and linear in u."""
    rng = np.random.default_rng(3)
    data = random_set(300, rng, D=5, M=2)
    model = _pmnn(hidden=(), **FAST)
    model.fit(data, data)
    _randomise(model, rng)
    Wm = model.phase_feature_weights()
    assert Wm.shape == (2, 25, 5)
    wts = model.get_weights()
    nz = model.normalizer
    dS = rng.normal(size=(30, 5))
    _, p, u = phase_samples(30, rng)
    x = (dS - nz.x_mean) / nz.x_std
    G = _g(p, u, model)
    expected = np.einsum("nj,mj,nmj->nm", G, wts["w"],
                         np.einsum("mjd,nd->nmj", Wm, x) + wts["bm"]) * nz.c_scale
    np.testing.assert_allclose(model.predict(dS, p, u), expected, rtol=1e-10, atol=1e-12)
    # Affine in dS at fixed (p, u), linear in u.
    a = 0.3
    mix = model.predict(a * dS + (1 - a) * dS[::-1], p, u)
    np.testing.assert_allclose(mix, a * model.predict(dS, p, u)
                               + (1 - a) * model.predict(dS[::-1], p, u), atol=1e-10)
    np.testing.assert_allclose(model.predict(dS, p, 2.5 * u), 2.5 * model.predict(dS, p, u),
                               rtol=1e-12, atol=1e-12)


def test_phase_feature_weights_shape_is_n_phase_by_hidden():
    rng = np.random.default_rng(4)
    data = random_set(200, rng, D=38, M=1)
    model = _pmnn(hidden=(100,), **FAST)
    model.fit(data, data)
    assert model.phase_feature_weights().shape == (1, 25, 100)  # the paper's 25 x 100


# -------------------------------------------------------------------- training


@pytest.fixture(scope="module")
def ambiguous():
    return split(ambiguous_task(5000, np.random.default_rng(10)))


@pytest.fixture(scope="module")
def trained_pair(ambiguous):
    train, val, test = ambiguous
    kw = dict(training=TrainingConfig(dropout=0.5, lr=3e-3, batch_size=128, max_steps=1500,
                                      eval_every=50, patience=10),
              num_threads=1, seed=0)
    pmnn = _pmnn(hidden=(32,), **kw)
    h_p = pmnn.fit(train, val)
    ffnn = FFNN(hidden=(32, 25), **kw)
    h_f = ffnn.fit(train, val)
    return pmnn, h_p, ffnn, h_f


def test_pmnn_training_reduces_nmse(ambiguous, trained_pair):
    _, _, test = ambiguous
    pmnn, h, _, _ = trained_pair
    assert h.steps[0] == 0
    assert h.val_nmse[0][0] > 0.5  # untrained
    assert h.best_val_nmse[0] < 0.1
    assert nmse(pmnn.predict(test.dS, test.p, test.u), test.C)[0] < 0.1
    assert h.train_nmse[-1][0] < h.train_nmse[0][0]


def test_pmnn_beats_ffnn_when_the_same_ds_means_different_c_at_different_phases(
        ambiguous, trained_pair):
    """The paper's argument for PMNN (Section "Phase-Modulated Neural Network
    Structure"): a phase-blind FFNN cannot do better than E[C | dS] = 0 here."""
    _, _, test = ambiguous
    pmnn, _, ffnn, _ = trained_pair
    e_p = nmse(pmnn.predict(test.dS, test.p, test.u), test.C)[0]
    e_f = nmse(ffnn.predict(test.dS, test.p, test.u), test.C)[0]
    assert e_f > 0.9
    assert e_p < 0.1 * e_f


def test_ffnn_with_phase_inputs_training_reduces_nmse(ambiguous):
    """The variant the paper discusses: p and u as inputs make the task learnable."""
    train, val, test = ambiguous
    ffnn = FFNN(hidden=(32, 25), phase_inputs=True, num_threads=1,
                training=TrainingConfig(dropout=0.5, lr=3e-3, max_steps=1500, eval_every=50))
    h = ffnn.fit(train, val)
    assert h.best_val_nmse[0] < 0.5 * h.val_nmse[0][0]
    assert nmse(ffnn.predict(test.dS, test.p, test.u), test.C)[0] < 0.5


def test_early_stopping_restores_best_weights_per_output():
    rng = np.random.default_rng(5)
    # Pure noise targets: validation NMSE can only get worse by over-fitting 60 samples.
    train = random_set(60, rng, D=6, M=2)
    val = random_set(400, rng, D=6, M=2)
    model = _pmnn(hidden=(64,), num_threads=1,
                  training=TrainingConfig(dropout=0.0, lr=1e-2, max_steps=3000, eval_every=10,
                                          patience=5))
    h = model.fit(train, val)
    assert h.stop_reason == "patience"
    assert h.steps[-1] < 3000
    np.testing.assert_allclose(model.score(val), h.best_val_nmse, rtol=1e-4)
    vals = np.array(h.val_nmse)
    np.testing.assert_array_equal(h.best_val_nmse, vals.min(axis=0))
    for m in range(2):
        assert h.best_step[m] == h.steps[int(np.argmin(vals[:, m]))]


def test_monitor_sees_current_model_and_can_stop():
    rng = np.random.default_rng(6)
    train, val, gen = split(ambiguous_task(1500, rng))
    seen = []

    def monitor(model, rec):
        # The paper's optimistic protocol needs predictions on other data mid-training.
        seen.append((rec.step, nmse(model.predict(gen.dS, gen.p, gen.u), gen.C),
                     model.predict_one(gen.dS[0], gen.p[0], gen.u[0])))
        return rec.step >= 100

    model = _pmnn(hidden=(8,), training=TrainingConfig(max_steps=1000, eval_every=25),
                  num_threads=1)
    h = model.fit(train, val, monitor=monitor)
    assert h.stop_reason == "monitor"
    assert [s for s, _, _ in seen] == h.steps == [0, 25, 50, 75, 100]
    assert seen[0][1][0] != seen[-1][1][0]  # the monitor saw changing weights


def test_seeded_training_is_bit_reproducible_and_leaves_global_state():
    rng = np.random.default_rng(7)
    train, val, _ = split(ambiguous_task(1200, rng))
    threads = torch.get_num_threads()
    rng_state = torch.get_rng_state()

    def run(seed, cls=PMNN):
        kw = dict(training=TrainingConfig(max_steps=200, eval_every=50), num_threads=1,
                  seed=seed)
        m = _pmnn(hidden=(16,), **kw) if cls is PMNN else FFNN(hidden=(16, 8), **kw)
        h = m.fit(train, val)
        return m.get_weights(), h

    for cls in (PMNN, FFNN):
        (w1, h1), (w2, h2), (w3, _) = run(0, cls), run(0, cls), run(1, cls)
        for k in w1:
            assert np.array_equal(w1[k], w2[k]), k
        assert any(not np.array_equal(w1[k], w3[k]) for k in w1)
        assert np.array_equal(np.array(h1.val_nmse), np.array(h2.val_nmse))
    assert torch.get_num_threads() == threads  # num_threads=1 was scoped to fit
    assert torch.equal(torch.get_rng_state(), rng_state)  # no global RNG use


@pytest.mark.parametrize("family", ["pmnn0", "pmnn", "pmnn2", "ffnn", "ffnn_phase"])
def test_predict_one_agrees_with_torch_forward(family):
    rng = np.random.default_rng(8)
    data = random_set(300, rng, D=38, M=2)
    model = {
        "pmnn0": lambda: _pmnn(hidden=(), **FAST),
        "pmnn": lambda: _pmnn(hidden=(100,), **FAST),
        "pmnn2": lambda: _pmnn(hidden=(20, 10), **FAST),
        "ffnn": lambda: FFNN(**FAST),
        "ffnn_phase": lambda: FFNN(phase_inputs=True, **FAST),
    }[family]()
    model.fit(data, data)
    dS = rng.normal(size=(20, 38)) * 5
    _, p, u = phase_samples(20, rng)
    batch = model.predict(dS, p, u)
    one = np.stack([model.predict_one(dS[i], p[i], u[i]) for i in range(20)])
    assert one.shape == (20, 2) and one.dtype == np.float64
    np.testing.assert_allclose(one, batch, rtol=1e-9, atol=1e-9)
    # The float64 inference agrees with the float32 training forward too.
    nz = model.normalizer
    x = nz.norm_x(model._inputs(dS, p, u))
    g = model._phase(torch.tensor(p), torch.tensor(nz.norm_u(u))).to(torch.float32)
    with torch.no_grad():
        y32 = model._forward(model._params, torch.tensor(x, dtype=torch.float32), g,
                             None).numpy()
    np.testing.assert_allclose(nz.denorm_c(y32.astype(np.float64)), batch,
                               rtol=1e-4, atol=1e-4 * np.abs(batch).max())


def test_predict_input_errors_name_the_argument():
    rng = np.random.default_rng(9)
    data = random_set(100, rng, D=4, M=1)
    model = _pmnn(hidden=(4,), **FAST)
    with pytest.raises(RuntimeError, match="fit"):
        model.predict(data.dS, data.p, data.u)
    model.fit(data, data)
    with pytest.raises(ValueError, match=r"^dS\.shape=.*allowed"):
        model.predict(data.dS[:, :3], data.p, data.u)
    with pytest.raises(ValueError, match=r"^u\.shape=.*allowed"):
        model.predict(data.dS, data.p, data.u[:-1])
    with pytest.raises(ValueError, match=r"^p=.*allowed: finite"):
        model.predict(data.dS, np.full(100, np.nan), data.u)
    with pytest.raises(ValueError, match=r"^dS\.shape=.*allowed"):
        model.predict_one(data.dS[0, :3], 0.5, -1.0)
    with pytest.raises(ValueError, match="finite"):
        model.predict_one(data.dS[0], np.nan, -1.0)
    other = SupervisedSet(data.dS[:, :3], data.p, data.u, data.C)
    with pytest.raises(ValueError, match=r"^val\.dS\.shape=.*like train\.dS"):
        model.fit(data, other)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"hidden": (0,)}, "hidden"),
        ({"n_phase": 0}, "n_phase"),
        ({"training": {"lr": 1e-2}}, "training"),
        ({"seed": -1}, "seed"),
        ({"num_threads": 0}, "num_threads"),
    ],
)
def test_bad_kwargs_name_the_parameter(kw, name):
    kw = {"centers": C25, "widths": H25, **kw}
    if "n_phase" in kw:
        kw.update(centers=None, widths=None)
        kw["centers"], kw["widths"] = np.zeros(1), np.ones(1)
    with pytest.raises(ValueError, match=rf"^{name}="):
        PMNN(**kw)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"dropout": 1.0}, "dropout"),
        ({"lr": 0.0}, "lr"),
        ({"batch_size": 0}, "batch_size"),
        ({"max_steps": -1}, "max_steps"),
        ({"eval_every": 0}, "eval_every"),
        ({"patience": 0}, "patience"),
        ({"min_delta": -1.0}, "min_delta"),
        ({"rms_alpha": 1.0}, "rms_alpha"),
        ({"rms_eps": 0.0}, "rms_eps"),
        ({"lr": True}, "lr"),
    ],
)
def test_bad_training_knobs_name_the_parameter(kw, name):
    with pytest.raises(ValueError, match=rf"^{name}="):
        TrainingConfig(**kw)


def test_training_config_is_shared_and_flattened_into_the_config():
    """One frozen TrainingConfig for every torch family; model files keep the flat layout."""
    cfg = TrainingConfig(lr=np.float64(2e-3), max_steps=np.int64(7))
    assert type(cfg.lr) is float and type(cfg.max_steps) is int
    with pytest.raises(AttributeError):
        cfg.lr = 1.0  # type: ignore[misc]
    for model in (_pmnn(hidden=(4,), training=cfg), FFNN(hidden=(4,), training=cfg)):
        assert model.training is cfg
        assert {k: model.config[k] for k in cfg.as_dict()} == cfg.as_dict()
        rebuilt = type(model).from_config(model.config)
        assert rebuilt.training == cfg and rebuilt.config.keys() == model.config.keys()
    assert PMNN.default_training == TrainingConfig()


# ------------------------------------------------------------------ warm start


def _scaled(s: SupervisedSet, k: float) -> SupervisedSet:
    """``s`` with dS and C scaled by ``k`` (a fresh fit would get another normaliser)."""
    return SupervisedSet(s.dS * k, s.p, s.u, s.C * k)


@pytest.mark.parametrize("family", ["pmnn", "ffnn"])
def test_warm_start_continues_from_the_weights_and_keeps_the_normaliser(family):
    rng = np.random.default_rng(11)
    train, val, _ = split(ambiguous_task(1500, rng))
    make = (lambda **kw: _pmnn(hidden=(16,), **kw)) if family == "pmnn" else \
        (lambda **kw: FFNN(hidden=(16,), phase_inputs=True, **kw))
    cfg = TrainingConfig(lr=3e-3, max_steps=200, eval_every=20, patience=50)
    model = make(training=cfg, num_threads=1, seed=0)
    model.fit(train, val)
    nz, before = model.normalizer, model.get_weights()
    # New data on another scale: a fresh fit would refit the normaliser to it.
    train2, val2 = _scaled(train, 3.0), _scaled(val, 3.0)
    fresh = make(training=cfg, num_threads=1, seed=1)
    fresh.fit(train2, val2)
    assert not np.allclose(fresh.normalizer.x_std, nz.x_std)
    score0 = model.score(val2)
    h = model.fit(train2, val2, warm_start=True)
    assert model.normalizer is nz
    # step 0 scores the kept weights: the same function as before the call
    np.testing.assert_allclose(h.val_nmse[0], score0, rtol=1e-5)
    assert np.all(h.best_val_nmse <= h.val_nmse[0])
    np.testing.assert_allclose(model.score(val2), h.best_val_nmse, rtol=1e-4)
    after = model.get_weights()
    assert any(not np.array_equal(before[k], after[k]) for k in before)  # it trained
    assert model.history is h


def test_warm_start_is_seeded_and_equals_a_continued_copy():
    rng = np.random.default_rng(12)
    train, val, _ = split(ambiguous_task(1200, rng))
    cfg = TrainingConfig(lr=3e-3, max_steps=100, eval_every=20)
    base = _pmnn(hidden=(8,), training=cfg, num_threads=1, seed=0)
    base.fit(train, val)
    ref = base.predict(val.dS, val.p, val.u)
    cfg2 = TrainingConfig(lr=1e-3, max_steps=80, eval_every=10, dropout=0.0)
    copies = []
    for _ in range(2):
        c = _pmnn(hidden=(8,), training=cfg2, num_threads=1, seed=5).init_from(base)
        assert c.is_fitted and c.normalizer is base.normalizer
        np.testing.assert_array_equal(c.predict(val.dS, val.p, val.u), ref)
        c.fit(train, val, warm_start=True)
        copies.append(c.get_weights())
    for k in copies[0]:
        np.testing.assert_array_equal(copies[0][k], copies[1][k])
    # the source is left unchanged
    np.testing.assert_array_equal(base.predict(val.dS, val.p, val.u), ref)
    assert any(not np.array_equal(copies[0][k], base.get_weights()[k]) for k in copies[0])


def test_warm_start_restores_the_weights_when_training_raises():
    rng = np.random.default_rng(13)
    train, val, _ = split(ambiguous_task(800, rng))
    model = _pmnn(hidden=(8,), training=TrainingConfig(max_steps=100, eval_every=10),
                  num_threads=1)
    model.fit(train, val)
    ref = model.predict(val.dS, val.p, val.u)
    ref_one = model.predict_one(val.dS[0], val.p[0], val.u[0])

    def boom(m, rec):
        if rec.step >= 30:
            raise KeyboardInterrupt
        return None

    with pytest.raises(KeyboardInterrupt):
        model.fit(train, val, monitor=boom, warm_start=True)
    assert model.is_fitted
    np.testing.assert_array_equal(model.predict(val.dS, val.p, val.u), ref)
    np.testing.assert_array_equal(model.predict_one(val.dS[0], val.p[0], val.u[0]), ref_one)


def test_warm_start_and_init_from_errors_name_the_problem():
    from feedback_models import PCARBF

    rng = np.random.default_rng(14)
    train, val, _ = split(ambiguous_task(600, rng))
    with pytest.raises(ValueError, match="needs a fitted model"):
        _pmnn(hidden=(4,), **FAST).fit(train, val, warm_start=True)
    fitted = _pmnn(hidden=(4,), **FAST)
    fitted.fit(train, val)
    wide = SupervisedSet(np.concatenate([train.dS, train.dS], 1), train.p, train.u, train.C)
    with pytest.raises(ValueError, match="D=16"):
        fitted.fit(wide, wide, warm_start=True)
    with pytest.raises(ValueError, match="not supported"):
        PCARBF().fit(train, val, warm_start=True)
    with pytest.raises(ValueError, match="hidden"):
        _pmnn(hidden=(5,), **FAST).init_from(fitted)
    with pytest.raises(ValueError, match="allowed: PMNN"):
        _pmnn(hidden=(4,), **FAST).init_from(FFNN(hidden=(4,), **FAST))
    with pytest.raises(ValueError, match="not fitted"):
        _pmnn(hidden=(4,), **FAST).init_from(_pmnn(hidden=(4,), **FAST))


def test_weight_decay_shrinks_the_weights_and_defaults_to_none():
    """RMSProp's L2 penalty (``TrainingConfig.weight_decay``): 0 by default (the paper's
    training), and a positive value ends training with smaller weights, same seed."""
    assert TrainingConfig().weight_decay == 0.0
    with pytest.raises(ValueError, match=r"^weight_decay=-1\.0 is out of range"):
        TrainingConfig(weight_decay=-1.0)
    data = random_set(300, np.random.default_rng(4), D=6, M=1)
    norms = []
    for wd in (0.0, 0.5):
        cfg = TrainingConfig(max_steps=200, eval_every=200, patience=5, weight_decay=wd)
        model = _pmnn(hidden=(8,), training=cfg, num_threads=1)
        model.fit(data, data)
        norms.append(sum(float(np.sum(w**2)) for w in model.get_weights().values()))
    assert norms[1] < 0.9 * norms[0]
