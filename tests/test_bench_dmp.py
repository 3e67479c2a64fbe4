"""``asm-envs bench dmp`` and ``asm-envs dmp-demo`` end to end on a tiny budget.

No assertion on speed (the machine is shared): the schema, the accuracy of both DMP
implementations on the same demo, the batched rollouts against single ones, and that the
comparison stops before any work, naming the extra, when movement-primitives is missing.
"""

from __future__ import annotations

import importlib.util
import json
import math

import numpy as np
import pytest

from asm_envs.cli.main import main

TINY = ["--repeats", "1", "--mp-repeats", "1", "--batch", "3", "--batch-repeats", "1",
        "--mp-subset", "2"]


def test_tiny_bench_writes_consistent_results(tmp_path, capsys):
    pytest.importorskip("movement_primitives")
    rc = main(["bench", "dmp", "--out", str(tmp_path), *TINY])
    assert rc == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    ms = doc["median_s"]
    for key, value in ms.items():
        assert math.isfinite(value) and value > 0, key
    # each speed-up is the quotient of the times it names
    assert math.isclose(doc["fit_speedup"], ms["mp_fit"] / ms["ours_fit"])
    assert math.isclose(doc["rollout_speedup"], ms["mp_rollout"] / ms["ours_rollout"])
    assert math.isclose(doc["batch_speedup"], ms["mp_per_traj"] / ms["ours_batch_per_traj"])
    assert math.isclose(ms["mp_per_traj"], ms["mp_subset_total"] / 2)
    assert math.isclose(ms["ours_batch_per_traj"], ms["ours_batch_total"] / 3)
    assert doc["setup"]["batch"] == 3 and doc["setup"]["mp_subset"] == 2
    # both reproduce the demo to a fraction of a mm and of a degree; the batch is the
    # single rollouts to rounding
    acc = doc["accuracy"]
    assert acc["ours_pos_rmse_m"] < 1e-4 and acc["mp_pos_rmse_m"] < 1e-3
    assert acc["ours_rot_max_err_deg"] < 0.05 and acc["mp_rot_max_err_deg"] < 0.1
    assert acc["batch_vs_single_max_abs_dev"] < 1e-10
    if doc["numba_kernels"]:
        assert set(doc["numpy_fallback"]) == {"ours_rollout", "ours_batch_total",
                                              "rollout_speedup", "batch_speedup"}
    out = capsys.readouterr().out
    assert "batch per trajectory (shared tau)" in out and "accuracy: ours pos RMSE" in out
    if importlib.util.find_spec("matplotlib") is not None:
        assert (tmp_path / "bench_dmp.png").stat().st_size > 5_000


def test_the_batch_draw_is_the_seeded_one():
    """The batch's inputs come from one generator seeded by --seed, in a fixed order."""
    from asm_envs.studies.dmp_speed import BatchProblem, synthetic_demo

    y, q, _ = synthetic_demo()
    a, b = BatchProblem.draw(y, q, 4, 7), BatchProblem.draw(y, q, 4, 7)
    rng = np.random.default_rng(7)
    np.testing.assert_array_equal(a.taus, rng.uniform(0.9, 1.1, 4))
    for name in ("taus", "starts", "goals", "qstarts", "qgoals", "Cp", "Cq"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.Cp.shape == a.Cq.shape == (4, y.shape[0], 3) and a.size == 4


def test_without_movement_primitives_it_stops_before_any_work(tmp_path, monkeypatch,
                                                               capsys):
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "movement_primitives"
                        else find_spec(name, *a))
    rc = main(["bench", "dmp", "--out", str(tmp_path / "out"), *TINY])
    assert rc == 1
    err = capsys.readouterr().err
    assert "bench extra" in err and 'pip install "asm-envs[bench]"' in err
    assert not (tmp_path / "out").exists()


def test_bad_budgets_are_usage_errors():
    for flag in ("--repeats", "--mp-repeats", "--batch", "--batch-repeats", "--mp-subset"):
        with pytest.raises(SystemExit) as exc:
            main(["bench", "dmp", "--out", "x", flag, "0"])
        assert exc.value.code == 2, flag


def test_dmp_demo_reproduces_the_demo(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    rc = main(["dmp-demo", "--out", str(tmp_path), "--n-basis", "25"])
    assert rc == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["samples"] == 1801 and doc["n_basis"] == 25
    assert math.isclose(doc["dt_s"], 1 / 300)
    # a fraction of a mm and of a degree over the whole motion, less at the goal
    assert 0 < doc["position_rmse_mm"] < 0.5 and doc["position_goal_error_mm"] < 0.05
    assert 0 < doc["orientation_max_err_deg"] < 0.05
    assert doc["orientation_rmse_deg"] <= doc["orientation_max_err_deg"]
    assert doc["orientation_goal_error_deg"] <= doc["orientation_max_err_deg"]
    assert len(doc["position_rmse_percent_of_range"]) == 3
    assert (tmp_path / "demo_dmp.png").stat().st_size > 5_000
    assert "position RMSE" in capsys.readouterr().out
