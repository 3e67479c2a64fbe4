"""``asm-envs tune`` (feedback_models.tune) end to end (smoke) and the --config file it writes.

Properties: a tiny Ray Tune + Optuna search on a synthetic dataset writes a best
configuration that ``asm-envs benchmark --config`` reads and applies (recorded in
results.json, and changing the numbers); the objective never builds the test split or
the held-out demos; bad configuration files are rejected with clear messages.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray")
pytest.importorskip("optuna")

from asm_envs.cli import main  # noqa: E402
from asm_envs.errors import ConfigError, DataError  # noqa: E402
from feedback_models.bench import read_config, write_config  # noqa: E402
from feedback_models.tune import tuning_sets  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_tune_smoke_writes_a_config_the_benchmark_applies(tmp_path):
    out = tmp_path / "tune"
    r = subprocess.run([sys.executable, "-m", "asm_envs", "tune", "--family",
                        "pca_rbf", "--synthetic", "--quick", "--samples", "2", "--folds", "1",
                        "--primitives", "2", "--workers", "2", "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    doc = json.loads((out / "best_config.json").read_text())
    assert doc["config_version"] == 1 and set(doc["families"]) == {"pca_rbf"}
    knobs = doc["families"]["pca_rbf"]["model"]
    assert set(knobs) == {"variance", "n_phase"} and 0.8 <= knobs["variance"] <= 0.999
    assert "validation" in doc["tuning"]["objective"]
    trials = json.loads((out / "trials.json").read_text())["pca_rbf"]
    assert len(trials) == 2 and all(t["val_nmse"] >= 0 for t in trials)
    best = doc["tuning"]["best"]["pca_rbf"]
    assert best["val_nmse"] == min(t["val_nmse"] for t in trials)
    assert f"wrote {out / 'best_config.json'} and {out / 'trials.json'}" in r.stdout
    # The benchmark reads it, applies it and records it.
    runs = {}
    for name, extra in (("default", []), ("tuned", ["--config", str(out / "best_config.json")])):
        d = tmp_path / name
        rc = main(["benchmark", "--dataset", str(out / "synthetic_dataset.h5"), "--out",
                   str(d), "--families", "pca_rbf", "--primitives", "2", "--folds", "2",
                   "--quick", "--no-progress", "--no-figures", "--backend", "serial",
                   *extra])
        assert rc == 0
        runs[name] = json.loads((d / "results.json").read_text())
    tuned = runs["tuned"]["metadata"]["overrides"]
    assert tuned == {"pca_rbf": {"model": knobs, "training": {}}}
    assert runs["default"]["metadata"]["overrides"] == {}
    assert (runs["tuned"]["results"]["pca_rbf"]["2"]["gen"]["folds"]
            != runs["default"]["results"]["pca_rbf"]["2"]["gen"]["folds"])


def test_the_objective_never_builds_test_or_generalization_rows(tmp_path):
    from feedback_models.bench import write_synthetic_dataset

    data = write_synthetic_dataset(tmp_path / "d.h5", settings_deg=(2.5, 10.0),
                                   demos_per_setting=3, durations_s=(0.5, 1.0, 1.0))
    from asm_envs.datasets import load_dataset

    ds = load_dataset(data)
    items = tuning_sets(data, [2], [0, 1], 0)
    for item in items:
        assert set(item["sets"]) == {"train", "val"}
        _, held = ds.leave_one_demo_out(item["fold"])
        n_held = int(sum(d.primitives[2].dS.shape[0] for j, d in enumerate(ds.demos)
                         if j in set(held.tolist())))
        n_all = ds.primitive(2).dS.shape[0]
        n_used = sum(s.n for s in item["sets"].values())
        assert n_used < n_all - n_held  # the test split is left out too


def test_bad_config_files_are_rejected(tmp_path):
    good = write_config(tmp_path / "c.json", {"pmnn_100": {"model": {"hidden": [50]},
                                                           "training": {"lr": 0.005}}})
    cfg = read_config(good)
    assert cfg == {"pmnn_100": {"model": {"hidden": (50,)}, "training": {"lr": 0.005}}}
    cases = [({"config_version": 2, "families": {}}, DataError, "config_version"),
             ({"config_version": 1}, DataError, "families"),
             ({"config_version": 1, "families": {"svm": {}}}, ConfigError, "svm"),
             ({"config_version": 1, "families": {"pmnn_100": {"model": {"depth": 3}}}},
              ConfigError, "depth"),
             ({"config_version": 1, "families": {"pca_rbf": {"training": {"lr": 0.1}}}},
              ConfigError, "trains nothing"),
             ({"config_version": 1, "families": {"pmnn_100": {"training": {"weight_decay":
                                                                           -0.1}}}},
              ConfigError, "weight_decay=-0.1"),
             ({"config_version": 1, "families": {"pmnn_100": {"training": {"lr": -1}}}},
              ConfigError, "lr=-1")]
    for doc, exc, msg in cases:
        p = tmp_path / "bad.json"
        p.write_text(json.dumps(doc))
        with pytest.raises(exc, match=msg):
            read_config(p)


@pytest.mark.parametrize(("args", "message"), [
    (["--family", "ae_rbf"], "invalid choice: 'ae_rbf'"),  # not tunable
    (["--family", "pca_rbf", "--samples", "0"], "--samples=0 is out of range"),
    (["--family", "pca_rbf", "--ray-address", " "], "--ray-address='' is out of range"),
    (["--family", "pca_rbf", "--dataset", "no/such.h5"], "no such file (collect it with "
                                                         "asm-envs collect"),
])
def test_bad_options_are_usage_errors(args, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["tune", "--out", str(tmp_path / "out"), *args])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
