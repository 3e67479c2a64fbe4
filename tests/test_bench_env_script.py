"""``scripts/bench_env.py`` end to end on a tiny budget: schema and invariants.

No assertion on speed (the machine is shared); only what holds on any machine: every
rate is finite and positive, the ratios are the quotients of the rates they name, and the
env costs at least the simulator facade it wraps.
"""

from __future__ import annotations

import json
import math


def test_tiny_run_writes_consistent_results(tmp_path, capsys, load_script):
    rc = load_script("bench_env").main([
        "--out", str(tmp_path), "--episodes", "1", "--block-steps", "50",
        "--pusher-blocks", "1", "--vec-steps", "5", "--resets", "1",
        "--episodic-episodes", "1", "--policy-episodes", "1", "--rl-steps", "0"])
    assert rc == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    for key in ("env_steps_per_s", "overhead_ratio", "sim_only_overhead_ratio",
                "pusher_v5_steps_per_s", "async_vec2_steps_per_s", "async_vec_scaling",
                "episodic_episodes_per_s"):
        assert math.isfinite(doc[key]) and doc[key] > 0, key
    vec = doc["async_vec_steps_per_s"]
    assert math.isclose(doc["async_vec_scaling"], vec["2"] / vec["1"])
    p3 = doc["prim3_resets"]
    assert math.isclose(p3["reset_speedup"], p3["reset_s_full"] / p3["reset_s_fast"])
    assert p3["episode_steps_per_s_with_resets"] > 0
    # the env wraps the simulator: whole episodes cost at least the facade's steps
    assert doc["overhead_ratio"] >= doc["sim_only_overhead_ratio"] * 0.9
    assert doc["rl_probe"] is None
    assert doc["policies"]["oracle"]["success_rate"] == 1.0
    out = capsys.readouterr().out
    assert "Prim3 reset" in out and "Episodic-v0 episodes/s" in out


def test_rejects_bad_budgets(load_script):
    import pytest

    mod = load_script("bench_env")
    for flag in ("--resets", "--episodic-episodes"):
        with pytest.raises(SystemExit):
            mod.main(["--out", "x", flag, "0"])
    with pytest.raises(SystemExit):
        mod.main(["--out", "x", "--rl-steps", "-1"])
