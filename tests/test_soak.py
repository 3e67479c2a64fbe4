"""``asm-envs soak`` on a tiny budget: the counts, the memory record and the JSON schema.

A lost tool and an exception are provoked on purpose, so the test shows that the soak
counts them (a soak that reports zeros because it cannot see failures would pass
otherwise).
"""

from __future__ import annotations

import json

import pytest

from asm_envs.cli import main
from asm_envs.studies.soak_episode import run_episode
from asm_envs.studies.soak_plan import ENV_ID, episode_plan
from asm_envs.studies.soak_summary import summarize


def test_tiny_soak_writes_counts_memory_and_records(tmp_path, capsys):
    rc = main(["soak", "--episodes", "3", "--out", str(tmp_path), "--seed", "5",
               "--no-progress"])
    assert rc == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["episodes"] == 3 and len(doc["records"]) == 3
    total = doc["summary"]["total"]
    assert [r["policy"] for r in doc["records"]] == ["random", "nominal", "oracle"]
    for key in ("exceptions", "nonfinite", "sim_unstable", "tool_lost", "warnings"):
        assert total[key] == 0, key
    assert total["steps"] == sum(r["steps"] for r in doc["records"]) > 900
    assert total["steps_per_s"] > 0 and doc["wall_time_s"] > 0
    for r in doc["records"]:
        assert -20.0 <= r["roll_deg"] <= 20.0 and -20.0 <= r["pitch_deg"] <= 20.0
        assert 0.0 <= r["tool_slip_mm"] < 20.0
    mem = doc["memory"]
    assert len(mem["processes"]) == 1 and mem["processes"][0]["rss_end_mb"] > 50
    assert "| total | 3 |" in capsys.readouterr().out
    # seeded: the same plan again
    assert [episode_plan(5, i) for i in range(3)] == [
        {k: r[k] for k in ("index", "policy", "roll_deg", "pitch_deg", "env_seed",
                           "action_seed")} for r in doc["records"]]


def test_soak_counts_lost_tools_exceptions_and_warnings(monkeypatch):
    """The counters see what they count: a lost tool, an exception, a warning."""
    import warnings

    import gymnasium as gym

    env = gym.make(ENV_ID, episode_primitives=(2,), tool_lost_mm=0.05)
    plan = episode_plan(0, 1)  # nominal
    rec = run_episode(env, plan)
    assert rec["tool_lost"] and rec["truncated"] and rec["exception"] is None

    def broken_step(action):
        warnings.warn("provoked", UserWarning, stacklevel=1)
        raise RuntimeError("provoked failure")

    monkeypatch.setattr(env, "step", broken_step)
    rec = run_episode(env, plan)
    assert rec["exception"] == "RuntimeError: provoked failure"
    assert rec["warnings"] == ["UserWarning: provoked"]
    summary = summarize([rec])
    assert summary["nominal"]["exceptions"] == 1 and summary["total"]["warnings"] == 1
    env.close()


def test_help_and_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["soak", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for word in ("--episodes", "--out", "--seed", "--workers", "tool_lost", "sim_unstable",
                 "random", "nominal", "oracle", "results.json"):
        assert word in out, word
    assert f"(default {ENV_ID})" in out  # the parser says the study's default env
    with pytest.raises(SystemExit) as exc:
        main(["soak", "--episodes", "0", "--out", "x"])
    assert exc.value.code == 2
    assert "allowed: >= 1" in capsys.readouterr().err
