"""Versioned, atomic, weights_only save/load of every feedback-model family."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest
import torch
from conftest import make_kernels, phase_samples, random_set

import feedback_models.io as fio
from asm_envs.errors import DataError
from feedback_models import (
    FFNN,
    PCARBF,
    PMNN,
    AutoencoderRBF,
    FeedbackModel,
    TrainingConfig,
    load_model,
)

C25, H25 = make_kernels(25)
FAST = dict(training=TrainingConfig(max_steps=40, eval_every=20), num_threads=1)
AE_FAST = dict(training=replace(AutoencoderRBF.default_training, max_steps=40, eval_every=20),
               num_threads=1)

FAMILIES = {
    "pmnn": lambda: PMNN(hidden=(12,), centers=C25, widths=H25, **FAST),
    "pmnn_0": lambda: PMNN(hidden=(), centers=C25, widths=H25, **FAST),
    "ffnn": lambda: FFNN(hidden=(12, 6), **FAST),
    "ffnn_phase": lambda: FFNN(hidden=(12, 6), phase_inputs=True, **FAST),
    "pca_rbf": lambda: PCARBF(centers=C25, widths=H25),
    "ae_rbf": lambda: AutoencoderRBF(hidden=(8,), centers=C25, widths=H25, **AE_FAST),
}


def _fitted(name: str):
    rng = np.random.default_rng(0)
    data = random_set(300, rng, D=7, M=2)
    model = FAMILIES[name]()
    model.fit(data, data)
    return model


def _probe():
    rng = np.random.default_rng(1)
    _, p, u = phase_samples(25, rng)
    return rng.normal(size=(25, 7)), p, u


@pytest.mark.parametrize("name", list(FAMILIES))
def test_round_trip_gives_identical_predictions(tmp_path, name):
    model = _fitted(name)
    path = tmp_path / f"{name}.pt"
    model.save(path)
    loaded = type(model).load(path)
    assert type(loaded) is type(model)
    dS, p, u = _probe()
    np.testing.assert_array_equal(loaded.predict(dS, p, u), model.predict(dS, p, u))
    np.testing.assert_array_equal(loaded.predict_one(dS[0], p[0], u[0]),
                                  model.predict_one(dS[0], p[0], u[0]))
    cfg_a, cfg_b = model.config, loaded.config
    assert cfg_a.keys() == cfg_b.keys()
    for k in cfg_a:
        np.testing.assert_array_equal(np.asarray(cfg_a[k]), np.asarray(cfg_b[k]))
    assert loaded.history.steps == model.history.steps
    np.testing.assert_array_equal(loaded.normalizer.c_scale, model.normalizer.c_scale)
    # The generic loader dispatches on the family recorded in the file.
    again = FeedbackModel.load(path)
    assert type(again) is type(model)
    assert load_model(path).family == model.family
    if isinstance(model, PCARBF | AutoencoderRBF):
        assert loaded.n_components == model.n_components
    if isinstance(model, AutoencoderRBF):
        assert loaded.pca_dimension == model.pca_dimension


def test_file_holds_only_plain_tensors_and_containers(tmp_path):
    path = tmp_path / "m.pt"
    _fitted("pmnn").save(path)
    payload = torch.load(path, weights_only=True)
    assert payload["format"] == fio.FORMAT_NAME
    assert payload["format_version"] == fio.FORMAT_VERSION
    assert payload["family"] == "pmnn"

    def walk(x):
        if isinstance(x, dict):
            for k, v in x.items():
                assert isinstance(k, str)
                walk(v)
        elif isinstance(x, list | tuple):
            for v in x:
                walk(v)
        else:
            assert x is None or isinstance(x, torch.Tensor | str | int | float | bool), type(x)

    walk(payload)


def _rewrite(path, *, sign: bool = True, **changes):
    """Edit a model file's payload; re-signed, it is a well-formed file that is wrong."""
    payload = torch.load(path, weights_only=True)
    payload.update(changes)
    if sign:
        payload["checksums"], payload["header_sha256"] = fio._signature(payload)
    torch.save(payload, path)


def test_an_edit_without_the_checksums_is_damage(tmp_path):
    path = tmp_path / "edited.pt"
    model = _fitted("pmnn")
    model.save(path)
    state = dict(torch.load(path, weights_only=True)["state"])
    state["Wm"] = state["Wm"] + 1e-3
    _rewrite(path, sign=False, state=state)
    with pytest.raises(DataError, match=r"edited\.pt: state/Wm: checksum mismatch"):
        PMNN.load(path)
    model.save(path)
    _rewrite(path, sign=False, dims={"n_inputs": 5, "n_outputs": 1})
    with pytest.raises(DataError, match=r"edited\.pt: header_sha256"):
        PMNN.load(path)


def test_unknown_format_version_is_rejected_naming_the_file(tmp_path):
    path = tmp_path / "future.pt"
    _fitted("pmnn").save(path)
    _rewrite(path, format_version=99)
    with pytest.raises(ValueError, match=r"future\.pt: format_version: is not supported.*got 99"):
        PMNN.load(path)


def test_wrong_family_is_rejected_naming_the_file(tmp_path):
    path = tmp_path / "a_pmnn.pt"
    _fitted("pmnn").save(path)
    with pytest.raises(ValueError, match=r"a_pmnn\.pt.*'pmnn'.*expected 'ffnn'"):
        FFNN.load(path)
    with pytest.raises(ValueError, match=r"a_pmnn\.pt.*expected 'pca_rbf'"):
        PCARBF.load(path)
    _rewrite(path, family="svm")
    with pytest.raises(ValueError, match=r"a_pmnn\.pt: family: unknown model family.*got 'svm'"):
        FeedbackModel.load(path)


def test_truncated_and_garbage_files_are_rejected_naming_the_file(tmp_path):
    path = tmp_path / "whole.pt"
    _fitted("ffnn").save(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.pt"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"cut\.pt.*not a readable"):
        FFNN.load(cut)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x00not a model" * 10)
    with pytest.raises(ValueError, match=r"junk\.pt"):
        load_model(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, other)
    with pytest.raises(ValueError, match=r"other\.pt.*not a feedback-model file"):
        load_model(other)
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        load_model(tmp_path / "missing.pt")


class _Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


def test_arbitrary_pickles_are_never_unpickled(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save({"format": fio.FORMAT_NAME, "format_version": 1, "family": "pmnn",
                "x": _Evil()}, path)
    with pytest.raises(ValueError, match=r"evil\.pt.*not a readable"):
        PMNN.load(path)


def test_missing_or_misshaped_tensors_are_rejected(tmp_path):
    path = tmp_path / "broken.pt"
    _fitted("pmnn").save(path)
    payload = torch.load(path, weights_only=True)
    state = dict(payload["state"])
    del state["Wm"]
    _rewrite(path, state=state)
    with pytest.raises(ValueError, match=r"broken\.pt.*'Wm'"):
        PMNN.load(path)
    state["Wm"] = torch.zeros(2, 3, 3)
    _rewrite(path, state=state)
    with pytest.raises(ValueError, match=r"broken\.pt.*'Wm'.*shape"):
        PMNN.load(path)


def test_save_is_atomic(tmp_path, monkeypatch):
    model = _fitted("pca_rbf")
    path = tmp_path / "m.pt"
    model.save(path)
    original = path.read_bytes()
    assert sorted(os.listdir(tmp_path)) == ["m.pt"]  # no temp file left behind

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(fio.torch, "save", boom)
    with pytest.raises(OSError, match="disk full"):
        _fitted("pmnn").save(path)
    assert path.read_bytes() == original  # the old file is untouched
    assert sorted(os.listdir(tmp_path)) == ["m.pt"]


def test_unfitted_model_cannot_be_saved(tmp_path):
    with pytest.raises(RuntimeError, match="fit"):
        FAMILIES["pmnn"]().save(tmp_path / "x.pt")


def test_each_family_class_registers_under_its_id(monkeypatch):
    """The loader's class lookup lives with the classes: a class that names its own
    ``family`` registers on definition; abstract bases and plain subclasses do not."""
    assert {k: v.__name__ for k, v in FeedbackModel.family_classes().items()} == {
        "pmnn": "PMNN", "ffnn": "FFNN", "pca_rbf": "PCARBF", "ae_rbf": "AutoencoderRBF"}
    monkeypatch.setattr(FeedbackModel, "_by_family", dict(FeedbackModel._by_family))

    class Tweaked(PMNN):  # inherits "pmnn": PMNN files still load as PMNN
        pass

    assert FeedbackModel.family_classes()["pmnn"] is PMNN

    class Toy(PCARBF):
        family = "toy_rbf"

    assert FeedbackModel.family_classes()["toy_rbf"] is Toy
    with pytest.raises(TypeError, match="'pmnn'.*already the id of"):
        type("Impostor", (PMNN,), {"family": "pmnn"})
    assert FeedbackModel.family_classes()["pmnn"] is PMNN


def test_a_registered_family_round_trips_through_the_generic_loader(tmp_path, monkeypatch):
    monkeypatch.setattr(FeedbackModel, "_by_family", dict(FeedbackModel._by_family))

    class Toy(PCARBF):
        family = "toy_rbf"

    rng = np.random.default_rng(0)
    data = random_set(200, rng, D=5, M=1)
    model = Toy(centers=C25, widths=H25)
    model.fit(data, data)
    model.save(tmp_path / "toy.pt")
    again = FeedbackModel.load(tmp_path / "toy.pt")
    assert type(again) is Toy
    dS, p, u = data.dS[:10], data.p[:10], data.u[:10]
    np.testing.assert_array_equal(again.predict(dS, p, u), model.predict(dS, p, u))
    with pytest.raises(DataError, match="holds family 'toy_rbf'.*expected 'ae_rbf'"):
        AutoencoderRBF.load(tmp_path / "toy.pt")
    assert type(PCARBF.load(tmp_path / "toy.pt")) is Toy  # a subclass of the expected one
