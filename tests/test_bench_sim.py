"""``asm-envs bench sim`` and ``asm-envs bench sim-cost`` end to end on a tiny budget.

No assertion on speed (the machine is shared); only relations that hold on any machine:
time inside ``mj_step`` is part of the wall time, so the physics-only bound is at least
the measured real-time factor; MuJoCo's stage timers add up to no more than its step.
"""

from __future__ import annotations

import json
import math

from asm_envs.cli.main import main


def test_tiny_run_writes_consistent_results(tmp_path, capsys):
    rc = main(["bench", "sim", "--out", str(tmp_path), "--episodes", "1",
               "--blocks", "2", "--block-steps", "10"])
    assert rc == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    for key in ("real_time_factor", "overhead_ratio", "physics_bound_rtf", "step_us",
                "raw_mj_step_us"):
        assert math.isfinite(doc[key]) and doc[key] > 0, key
    assert doc["physics_bound_rtf"] >= doc["real_time_factor"]
    st = doc["physics_us"]
    parts = ("pos_kinematics", "pos_collision", "pos_make", "constraint", "velocity",
             "actuation", "advance")
    assert sum(st[k] for k in parts) <= st["step"] * 1.001
    # The grasp and the edge are in contact during the stroke (what the solver pays for).
    assert doc["contacts_in_stroke"] >= 10 and doc["constraint_rows_in_stroke"] >= 30
    assert "physics_bound_rtf" in capsys.readouterr().out
    # the share of the wall time inside mj_step, and the numpy reference path beside it
    assert 0 < doc["rtf_over_physics_bound"] <= 1.0
    assert doc["python_us_per_control_step"] > 0
    if doc["compiled"]:
        ref = doc["numpy_path"]
        assert 0 < ref["rtf_over_physics_bound"] <= 1.0
        assert math.isclose(ref["kernel_speedup_of_python"],
                            ref["python_us_per_control_step"]
                            / doc["python_us_per_control_step"])


def test_cost_study_labels_the_bound_and_leaves_the_default_scene_alone(tmp_path):
    rc = main(["bench", "sim-cost", "--out", str(tmp_path), "--episodes", "1",
               "--variants", "base", "welded_tool", "--no-progress"])
    assert rc == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    base, weld = doc["variants"]["base"], doc["variants"]["welded_tool"]
    for r in (base, weld):
        assert r["physics_bound_rtf"] >= r["rtf"] > 0 and r["unstable"] == 0
    # The default scene holds the tool (mm-level slip, aligned in primitive 3) and is a
    # model; the welded bound is not, and says so in the table.
    assert base["model"] and base["slip_mm"] < 2.0 and base["misalignment_p3_deg"] < 1.5
    assert not weld["model"] and weld["slip_mm"] is None
    assert "cost bound, not a model" in (tmp_path / "table.md").read_text()
    assert (tmp_path / "cost_vs_slip.png").stat().st_size > 5_000
    # The builder swap lasted only while the welded simulator was built.
    from asm_envs.sim import ScrapingSim, scene, simulator

    assert simulator.build_spec is scene.build_spec
    assert ScrapingSim().model.neq == 0


def test_cost_study_options_name_every_variant_of_the_study():
    """The command lists the variants without importing the study (it imports mujoco)."""
    from asm_envs.cli.bench_sim_cost import VARIANT_NAMES
    from asm_envs.studies.sim_cost import VARIANTS, VARIANTS_BY_NAME

    assert VARIANT_NAMES == tuple(v.name for v in VARIANTS)
    assert set(VARIANTS_BY_NAME) == set(VARIANT_NAMES)


def test_bad_budgets_are_usage_errors(capsys):
    import pytest

    for argv in (["bench", "sim", "--out", "x", "--blocks", "0"],
                 ["bench", "sim-cost", "--out", "x", "--episodes", "0"],
                 ["bench", "sim-cost", "--out", "x", "--roll", "25"],
                 ["bench", "sim-cost", "--out", "x", "--variants", "nope"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2, argv
    assert "--roll must be in [-20, 20] deg" in capsys.readouterr().err
