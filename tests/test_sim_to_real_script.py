"""Tests of ``scripts/sim_to_real.py`` on a small synthetic dataset (no simulator).

Properties: a quick run writes results.json, table.md and both figures, with every
score finite and wired to the real trial's targets (the zero predictor's NMSE and the
real mean equal what :func:`asm_envs.datasets.real_pairs.real_pairs` gives); the replay
driven by the real coupling term itself reproduces the human's roll; a missing dataset is
a clear error, not a traceback.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sim_to_real as s2r  # scripts/ is on sys.path (tests/conftest.py)

from asm_envs.calibration import load_real_trial
from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets.real_pairs import real_coupling_target, real_pairs
from feedback_models.bench import write_synthetic_dataset


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("s2r")
    data = write_synthetic_dataset(tmp / "dataset.h5", demos_per_setting=3,
                                   durations_s=(1.0, 1.5, 1.5))
    out = tmp / "out"
    rc = s2r.main(["--out", str(out), "--dataset", str(data), "--no-collect", "--quick",
                   "--families", "pmnn_100", "pca_rbf", "--no-progress"])
    assert rc == 0
    return out, json.loads((out / "results.json").read_text())


def test_outputs_and_scores(run):
    out, doc = run
    for name in ("results.json", "table.md", "sim_to_real.png", "replay.png"):
        assert (out / name).stat().st_size > 0
    trial = load_real_trial()
    assert set(doc["scores"]) == set(s2r.TARGETS)
    for tid, (conv, sm) in s2r.TARGETS.items():
        pairs = real_pairs(trial, convention=conv, smoothing=sm)
        for fmap in ("rf_first", "lf_first"):
            for fam in ("pmnn_100", "pca_rbf"):
                for prim in (2, 3):
                    s = doc["scores"][tid][fmap][fam][str(prim)]
                    c = pairs[prim].C_target[:, ROLL_AXIS]
                    assert s["nmse_zero"] == pytest.approx(np.mean(c ** 2) / np.var(c))
                    assert s["mean_real"] == pytest.approx(c.mean())
                    assert math.isfinite(s["nmse"]) and s["nmse"] >= 0
                    assert -1.0 <= s["corr"] <= 1.0
                    assert s["ratio"] == pytest.approx(s["mean_pred"] / s["mean_real"])
    for goals in doc["goals"].values():
        assert set(goals) == {"pmnn_sign_both_prims", "pmnn_nmse_below_zero_both_prims"}
    assert doc["teacher"]["2"]["n_demos"] == 3
    table = (out / "table.md").read_text()
    assert "| PMNN-100 | 2 |" in table and "teacher" in table
    assert set(doc["replay"]) == {"rf_first", "lf_first"}


def test_scores_match_hand_computation():
    pred = np.array([1.0, 2.0, 3.0, 4.0])
    target = np.array([2.0, 2.0, 4.0, 4.0])
    s = s2r.scores(pred, target)
    assert s["nmse"] == pytest.approx(np.mean((pred - target) ** 2) / 1.0)
    assert s["nmse_zero"] == pytest.approx(np.mean(target ** 2) / 1.0)
    assert s["ratio"] == pytest.approx(2.5 / 3.0) and s["sign_agrees"]
    assert s2r.scores(-pred, target)["sign_agrees"] is False
    st = s2r.trace_stats(np.arange(4.0), 4.0, np.array([0.0, -3.0, 2.0, 1.0]))
    assert st == {"mean": 0.0, "peak": -3.0, "peak_phase": 0.25}


def test_replay_with_the_real_target_reproduces_the_human():
    prim = load_real_trial().primitive(2)
    ct = real_coupling_target(prim)
    r = s2r.replay(ct, ct.roll)
    # Only the roll column is replayed; the human's small pitch/yaw corrections (left
    # out) move the roll by a few 1e-4 deg through the coupling of rotations.
    assert r["rms_diff_deg"] < 1e-2
    zero = s2r.replay(ct, np.zeros_like(ct.roll))
    assert abs(zero["final_replay_deg"]) < 1e-6  # zero coupling follows the nominal plan
    assert abs(zero["final_human_deg"]) > 0.5


def test_missing_dataset_is_a_clear_error(tmp_path, capsys):
    rc = s2r.main(["--out", str(tmp_path / "o"), "--dataset", str(tmp_path / "none.h5"),
                   "--no-collect", "--no-progress"])
    assert rc == 2
    assert "error:" in capsys.readouterr().err
