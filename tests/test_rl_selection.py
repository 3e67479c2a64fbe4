"""baselines.selection (``asm-envs rl select``): settings chosen on the validation tilts.

The validation preset shares the standard preset's budgets, knobs and demo PMNN and never
runs a test tilt; the grid file's errors are clear; the choice follows the no-worse rule;
and a small real selection runs every candidate through the benchmark, shares the
nominal units and writes its table and figure.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from asm_envs.errors import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_the_validation_preset_is_the_standard_one_at_other_tilts():
    from baselines.config import get_preset

    val, std = get_preset("validation"), get_preset("standard")
    assert val.finetune_tilts == (11.0, -4.0)
    test_tilts = set(std.finetune_tilts)
    assert test_tilts == {12.0, -5.0}
    for field in ("finetune_tilts", "episodic_tilts", "unseen_tilts", "curve_tilts"):
        assert not set(getattr(val, field)) & test_tilts, field
    assert val.budgets == std.budgets and val.overrides == std.overrides
    for field in ("seeds", "eval_seeds", "curve_seeds", "curve_points",
                  "demo_demos_per_setting", "demo_pmnn_steps"):
        assert getattr(val, field) == getattr(std, field), field
    assert val.base == "standard" and std.base == "standard"


def test_every_committed_grid_loads(tmp_path):
    from baselines.selection import load_grid

    grids = sorted((ROOT / "baselines" / "selection_grids").glob("*.yml"))
    assert grids
    for path in grids:
        g = load_grid(path)
        assert g.candidates and path.stem == g.method
        # the base names every knob a candidate varies (pi2_retrain's loop knobs come
        # whole from its named LoopConfig preset, which the base names)
        for name in g.candidates:
            entry = g.candidates[name]
            for key in ("method", "policy_kwargs"):
                assert set(entry.get(key, {})) - {"samples", "updates", "reuse_samples",
                                                   "sigma", "closed_loop_rollouts",
                                                   "open_loop_rollouts",
                                                   "retrained_rollouts",
                                                   "improved_rollouts",
                                                   "reuse_closed_loop", "accumulate",
                                                   "new_share", "stages"} <= \
                    set(g.base.get(key, {})), (path.name, name, key)
            assert set(entry) - {"method", "policy_kwargs"} <= set(g.base), (path, name)


def test_bad_grids_are_clear_errors(tmp_path):
    from baselines.selection import load_grid

    cases = {"missing": (None, "no such file"),
             "scratch": ({"method": "ppo", "candidates": {"a": {}}},
                         "not a fine-tuning method"),
             "empty": ({"method": "pi2_retrain", "candidates": {}}, "non-empty"),
             "name": ({"method": "pi2_retrain", "candidates": {"a/b": {}}},
                      "not a plain name"),
             "keys": ({"method": "pi2_retrain"}, "expected the keys"),
             "base": ({"method": "pi2_retrain", "base": 3, "candidates": {"a": {}}},
                      "base is not a mapping"),
             "entry": ({"method": "pi2_retrain", "candidates": {"a": 3}}, "not a mapping")}
    for name, (doc, msg) in cases.items():
        path = tmp_path / f"{name}.yml"
        if doc is not None:
            path.write_text(yaml.safe_dump(doc))
        with pytest.raises(ConfigError, match=msg):
            load_grid(path)


def test_the_choice_prefers_candidates_no_seed_of_which_ends_worse():
    from baselines.selection import choose

    rows = [{"name": "a", "mean_cut": 0.6, "no_worse": False},
            {"name": "b", "mean_cut": 0.4, "no_worse": True},
            {"name": "c", "mean_cut": 0.4, "no_worse": True},
            {"name": "d", "mean_cut": 0.3, "no_worse": True}]
    assert choose(rows) == ("b", True)  # a is better on average but a seed got worse
    assert choose([{**r, "no_worse": False} for r in rows]) == ("a", False)
    with pytest.raises(ValueError):
        choose([])


def test_a_candidate_directory_with_other_settings_is_refused(tmp_path):
    from baselines.config import get_preset
    from baselines.selection import _candidate_file

    knobs = get_preset("validation").overrides["pi2_retrain"]
    p = _candidate_file(tmp_path / "c", "pi2_retrain", {"method": {"samples": 4}}, knobs)
    assert yaml.safe_load(p.read_text()) == {"pi2_retrain": {"method": {"samples": 4}}}
    eff = json.loads((tmp_path / "c" / "effective.json").read_text())
    assert eff["method"]["samples"] == 4 and eff["method"]["preset"] == "validated_100"
    assert _candidate_file(tmp_path / "c", "pi2_retrain", {"method": {"samples": 4}},
                           knobs) == p
    # the same settings spelt out (e.g. a base added later) are the same candidate
    _candidate_file(tmp_path / "c", "pi2_retrain",
                    {"method": {"samples": 4, "preset": "validated_100"}}, knobs)
    with pytest.raises(ConfigError, match="trained with other settings"):
        _candidate_file(tmp_path / "c", "pi2_retrain", {"method": {"samples": 5}}, knobs)
    # a preset whose knobs changed since the runs: refused too
    with pytest.raises(ConfigError, match="trained with other settings"):
        _candidate_file(tmp_path / "c", "pi2_retrain", {"method": {"samples": 4}},
                        {"method": {"preset": "authors"}})


def test_the_command_refuses_a_missing_grid(tmp_path):
    r = subprocess.run([sys.executable, "-m", "asm_envs", "rl", "select", "--grid",
                        str(tmp_path / "nope.yml"), "--out", str(tmp_path / "o")],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "no such file" in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_small_selection_runs_every_candidate_and_chooses_the_best(tmp_path,
                                                                     demos_and_pmnn,
                                                                     monkeypatch):
    """Two pi2_retrain candidates on one validation tilt, smoke-sized: each runs through
    the benchmark into its own directory, the second reuses the first's nominal units,
    the chosen one is the one of the higher cut, and the table and figure are written."""
    from baselines import config
    from baselines.selection import run_selection

    tiny = dataclasses.replace(config.get_preset("smoke"), name="validation",
                               finetune_tilts=(11.0,), unseen_tilts=(11.0,),
                               episodic_tilts=(11.0,), curve_tilts=(11.0,),
                               speed_steps=0, budgets_of="smoke")
    monkeypatch.setitem(config.PRESETS, "validation", tiny)
    dataset, bundle = demos_and_pmnn
    grid = tmp_path / "grid.yml"
    grid.write_text(yaml.safe_dump({"method": "pi2_retrain", "candidates": {
        "row": {}, "reuse": {"method": {"updates": 2, "reuse_samples": 2}}}},
        sort_keys=False))
    doc = run_selection(grid, tmp_path / "sel", pmnn=bundle, dataset=dataset,
                        backend="serial", workers=1, progress=False)
    assert [r["name"] for r in doc["candidates"]] == ["row", "reuse"]
    for r in doc["candidates"]:
        res = json.loads((tmp_path / "sel" / r["name"] / "results.json").read_text())
        assert res["preset"] == "validation" and res["finetune_tilts_deg"] == [11.0]
        t = r["tilts"]["11"]
        assert t["final_cut_of_mean"] == pytest.approx(1 - t["final_deg"] / t["pmnn_deg"])
    nominal = [sorted((tmp_path / "sel" / n / "units" / "nominal").rglob("result.json"))
               for n in ("row", "reuse")]
    assert [p.read_bytes() for p in nominal[0]] == [p.read_bytes() for p in nominal[1]]
    best = max(doc["candidates"], key=lambda r: (r["no_worse"], r["mean_cut"]))
    assert doc["chosen"] == best["name"]
    table = (tmp_path / "sel" / "selection.md").read_text()
    assert f"**{doc['chosen']}**" in table
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert len(rows) == 2 + 2 and all(r.endswith("|") for r in rows)  # one line per row
    assert (tmp_path / "sel" / "selection.png").stat().st_size > 0
    again = run_selection(grid, tmp_path / "sel", pmnn=bundle, dataset=dataset,
                          backend="serial", workers=1, progress=False)
    # resumed from the finished runs: the same rows, the runs' wall times included
    assert again["candidates"] == doc["candidates"] and again["chosen"] == doc["chosen"]


def test_an_override_file_wins_over_the_presets_knobs(tmp_path):
    """A candidate's ``--hyperparams`` entry is merged after the preset's knobs: the
    standard preset's pi2_retrain stages once silently replaced a candidate's (and the
    record listed the preset's). Keys the file does not name keep the preset's value
    (here the standard preset's named loop, ``validated_100``)."""
    from baselines.benchmark import budgets_for
    from baselines.config import get_preset
    from baselines.retrain_loop import VALIDATED_100, LoopConfig
    from baselines.runner import make_context

    path = tmp_path / "hp.yml"
    path.write_text(yaml.safe_dump({"pi2_retrain": {"method": {"stages": [[3]],
                                                                 "samples": 12}}}))
    preset = get_preset("validation")
    assert preset.overrides["pi2_retrain"]["method"] == {"preset": "validated_100"}
    ctx = make_context("pi2_retrain", 0, tmp_path / "run", hyperparams=path,
                       override=preset.overrides["pi2_retrain"], tilt_deg=11.0)
    assert ctx.hp["method"]["stages"] == [[3]] and ctx.hp["method"]["samples"] == 12
    assert ctx.hp["method"]["preset"] == "validated_100"  # the preset's, kept
    assert LoopConfig.from_knobs(ctx.hp["method"]) == dataclasses.replace(
        VALIDATED_100, stages=((3,),), samples=12)
    recorded = budgets_for(preset, ["pi2_retrain"], path)["pi2_retrain"]["hyperparams"]
    assert recorded == ctx.hp
    plain = make_context("pi2_retrain", 0, tmp_path / "run2",
                         override=preset.overrides["pi2_retrain"], tilt_deg=11.0)
    assert LoopConfig.from_knobs(plain.hp["method"]) == VALIDATED_100
    assert budgets_for(preset, ["pi2_retrain"])["pi2_retrain"]["hyperparams"] == plain.hp


@pytest.mark.parametrize("method", ["ppo_pmnn"])
def test_the_standard_settings_are_the_candidate_the_validation_record_chose(method):
    """What a standard run of ``method`` trains with is what the committed selection
    record's chosen candidate trained with on the validation tilts (pi2_retrain's loop:
    tests/test_retrain_loop.py, through its named LoopConfig preset)."""
    from baselines.config import effective_hyperparams, get_preset

    rec = json.loads((ROOT / "docs" / "records" / "rl_selection" / method /
                      "selection.json").read_text())
    assert rec["preset"] == "validation" and rec["tilts_deg"] == [11.0, -4.0]
    standard = effective_hyperparams(method, get_preset("standard").overrides.get(method))
    assert json.loads(json.dumps(standard)) == rec["chosen_hyperparams"]
