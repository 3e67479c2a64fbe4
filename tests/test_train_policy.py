"""``asm-envs train-policy`` (feedback_models.final.train_policy): a bundle the env loads."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401
from asm_envs.cli import main
from asm_envs.datasets import load_dataset
from feedback_models.bench import write_synthetic_dataset
from feedback_models.final import fit_final_models
from feedback_models.policy import CouplingPolicy


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    path = tmp_path_factory.mktemp("train_policy") / "dataset.h5"
    return write_synthetic_dataset(path, settings_deg=(2.5, 10.0), demos_per_setting=2,
                                   durations_s=(0.5, 1.0, 1.0))


def test_train_policy_writes_the_bundle_of_the_final_models(dataset, tmp_path, capsys):
    out = tmp_path / "bundle"
    assert main(["train-policy", "--family", "pca_rbf", "--dataset", str(dataset),
                 "--out", str(out), "--seed", "3"]) == 0
    text = capsys.readouterr()
    assert "primitive 2: PCARBF" in text.out and "primitive 3: PCARBF" in text.out
    assert f"wrote {out}" in text.out
    assert "warning" not in text.err  # a synthetic dataset records no skill to compare
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    try:
        policy = CouplingPolicy.load(out, env)
        # the same models fit_final_models makes with that seed
        want = fit_final_models(load_dataset(dataset), family="pca_rbf", seed=3)
        assert sorted(policy.models) == [2, 3]
        rows = load_dataset(dataset).primitive(2)
        for prim in (2, 3):
            np.testing.assert_array_equal(
                policy.models[prim].predict(rows.dS[:5], rows.p[:5], rows.u[:5]),
                want[prim].predict(rows.dS[:5], rows.p[:5], rows.u[:5]))
    finally:
        env.close()


@pytest.mark.parametrize(("args", "message"), [
    (["--family", "svm"], "invalid choice: 'svm'"),
    (["--dataset", "no/such.h5"], "no such file (collect it with asm-envs collect)"),
    (["--skill", "no/such.npz"], "--skill no/such.npz: no such file"),
])
def test_bad_options_are_usage_errors(args, message, dataset, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train-policy", "--dataset", str(dataset), "--out", str(tmp_path / "b"), *args])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
