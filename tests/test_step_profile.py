"""``asm-envs bench profile``: the per-step profile counts what one env step runs."""

from __future__ import annotations

import inspect
import json

import pytest

from asm_envs.cli import main
from asm_envs.cli.bench_profile import DEFAULT_ENV_ID
from asm_envs.studies.step_profile import profile_env_steps


def test_the_profile_counts_three_control_steps_and_one_tactile_sample_per_env_step():
    result = profile_env_steps(episodes=1, top=200)
    rows = {r["where"]: r for r in result["rows"]}
    mj = next(r for w, r in rows.items() if "mj_step" in w)
    # one env step = three 300 Hz control steps, one mj_step(nstep=k) call each
    assert mj["calls_per_step"] == pytest.approx(3.0)
    contact = next(r for w, r in rows.items() if w.endswith("(_contact_pass)")
                   and "simulator.py" in w)
    assert contact["calls_per_step"] == pytest.approx(1.0)  # the 100 Hz contact pass
    env_step = next(r for w, r in rows.items() if w.endswith("(step)") and "scraping.py" in w)
    assert env_step["calls_per_step"] == pytest.approx(1.0)
    # cumulative time of env.step bounds every piece's own time, and the own times add up
    # to no more than it
    assert all(r["own_us_per_step"] <= env_step["cum_us_per_step"] + 1e-9 for r in rows.values())
    assert sum(r["own_us_per_step"] for r in rows.values()) <= 1.05 * result[
        "us_per_step_profiled"]
    assert result["env_steps"] > 300 and result["us_per_step"] > 0


def test_the_command_writes_the_table_and_its_default_is_the_studys(tmp_path, capsys):
    assert inspect.signature(profile_env_steps).parameters["env_id"].default == DEFAULT_ENV_ID
    assert main(["bench", "profile", "--out", str(tmp_path), "--episodes", "1",
                 "--top", "5"]) == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    assert len(doc["rows"]) == 5
    assert (tmp_path / "table.md").read_text().count("\n| `") == 5
    assert "calls per step" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["bench", "profile", "--out", str(tmp_path), "--roll-deg", "30"])
    assert exc.value.code == 2
