"""``asm-envs rl benchmark`` end to end: a run killed mid-way and resumed gives the same
results; bad arguments are usage errors; the help lists the registered presets and methods."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[1]
COMMAND = [sys.executable, "-m", "asm_envs", "rl", "benchmark"]
METHODS = ["cmaes", "pi2"]
# wall-clock fields, the table (it has a wall-time column) and the figure paths
WALL = re.compile(r"wall|latency|speed|^table$|^figures$")


def _cmd(out: Path) -> list[str]:
    return [*COMMAND, "--preset", "smoke", "--out", str(out), "--methods",
            *METHODS, "--no-progress", "--workers", "1", "--no-speed"]


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if not WALL.search(k)}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _env():
    return {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


@pytest.mark.slow
def test_killed_and_resumed_benchmark_gives_the_same_results(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    subprocess.run(_cmd(a), check=True, env=_env(), cwd=ROOT, capture_output=True)
    proc = subprocess.Popen(_cmd(b), env=_env(), cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    first = b / "units" / "cmaes" / "seed0" / "tilt12" / "result.json"
    deadline = time.time() + 120
    while not first.is_file() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert first.is_file(), "the first run never finished"
    os.killpg(proc.pid, signal.SIGKILL)  # mid-way: pi2 not finished
    proc.wait()
    assert not (b / "results.json").exists()
    done_before = sorted(p.relative_to(b) for p in b.rglob("result.json"))
    subprocess.run(_cmd(b), check=True, env=_env(), cwd=ROOT, capture_output=True)
    ra = json.loads((a / "results.json").read_text())
    rb = json.loads((b / "results.json").read_text())
    assert _strip(ra) == _strip(rb)
    assert ra["statistics"]["methods"]["cmaes"]["runs"] == 1
    assert Path("units/cmaes/seed0/tilt12/result.json") in done_before


def test_bad_arguments_give_clear_errors(tmp_path):
    for args, msg in ((["--preset", "huge"], "not a preset"),
                      (["--preset", "smoke", "--methods", "dqn"], "not a method"),
                      (["--preset", "smoke", "--pmnn", str(tmp_path / "nope")],
                       "no such file")):
        r = subprocess.run([*COMMAND, *args, "--out", str(tmp_path / "o")],
                           env=_env(), cwd=ROOT, capture_output=True, text=True)
        assert r.returncode == 2 and msg in r.stderr, r.stderr
        assert "asm-envs rl benchmark: error:" in r.stderr, r.stderr  # its own usage
    assert not (tmp_path / "o").exists()  # refused before anything was written


def test_the_help_lists_the_registered_presets_and_methods(capsys):
    """The help texts name the presets and methods, the registries' own in their order,
    and building the parsers imports no baselines module (nor yaml, of the rl extra)."""
    from asm_envs.cli import main
    from asm_envs.cli.rl import METHOD_NAMES, PRESET_NAMES
    from baselines.config import PRESETS
    from baselines.registry import METHODS

    assert PRESET_NAMES == tuple(PRESETS)
    assert METHOD_NAMES == tuple(METHODS)
    texts = {}
    for kind in ("benchmark", "train"):
        with pytest.raises(SystemExit) as info:
            main(["rl", kind, "--help"])
        assert info.value.code == 0
        texts[kind] = " ".join(capsys.readouterr().out.split())  # argparse wraps it
        assert f"usage: asm-envs rl {kind}" in texts[kind]
        assert ", ".join(METHODS) in texts[kind]
    assert f"--preset PRESET one of {', '.join(PRESETS)}" in texts["benchmark"]
    code = ("import sys; from asm_envs.cli.main import subcommand_parser; "
            "from asm_envs.cli.registry import get_subcommand; "
            "subcommand_parser(get_subcommand('rl')); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('baselines', 'yaml', 'torch', 'feedback_models')))")
    r = subprocess.run([sys.executable, "-c", code], env=_env(), cwd=ROOT,
                       capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]"


@pytest.mark.slow
def test_the_smoke_preset_runs_every_method_end_to_end(tmp_path):
    """The CI run of ``asm-envs rl benchmark --preset smoke``: every registered method trains
    for one tiny iteration and is evaluated, and the outputs exist."""
    from baselines.registry import METHODS as ALL

    out = tmp_path / "smoke"
    res = subprocess.run([*COMMAND, "--preset", "smoke", "--out", str(out),
                          "--cache", str(tmp_path / "cache"), "--no-progress"],  # cold, as in CI
                         env=_env(), cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    doc = json.loads((out / "results.json").read_text())
    assert set(doc["statistics"]["methods"]) == set(ALL)
    assert all(doc["statistics"]["methods"][m]["runs"] >= 1 for m in ALL)
    for name in ("table.md", "curves.png", "profiles.png"):
        assert (out / name).stat().st_size > 0


@pytest.mark.slow
def test_every_method_and_the_pmnn_before_fine_tuning_share_the_env_seeds(tmp_path,
                                                                          demos_and_pmnn):
    """A smoke benchmark with 2 evaluation env seeds: every run is evaluated on the same
    env seeds at each of its tilts; the fine-tuner's curve starts on exactly the PMNN
    reference's episodes (same seeds, same numbers), and its curve points use those
    seeds too; the statistics pool seeds x episodes."""
    import dataclasses

    from baselines.benchmark import run_benchmark
    from baselines.common import eval_seeds_for
    from baselines.config import get_preset
    from baselines.stats import aggregate

    dataset, bundle = demos_and_pmnn
    preset = dataclasses.replace(get_preset("smoke"), eval_seeds=2, curve_seeds=2,
                                 speed_steps=0)
    docs = run_benchmark(preset, tmp_path / "b", methods=["pmnn", "cmaes", "pi2_retrain"],
                         pmnn=bundle, dataset=dataset, workers=1, progress=False,
                         backend="serial")
    seeds = eval_seeds_for(0, 2)
    runs = {d["method"]: d for d in docs if d["kind"] == "run"}
    assert set(runs) == {"pmnn", "cmaes", "pi2_retrain"}
    for name, d in runs.items():
        tilts = {float(r["tilt_deg"]) for r in d["records"]}
        assert sorted((r["tilt_deg"], r["seed"]) for r in d["records"]) == \
            sorted((t, s) for t in tilts for s in seeds), name
        for pt in d["curve"]:
            assert sorted(r["seed"] for r in pt["records"]) == seeds, name
    pmnn12 = {r["seed"]: r["misalignment_p3_mean_deg"] for r in runs["pmnn"]["records"]
              if r["tilt_deg"] == 12.0}
    start = runs["pi2_retrain"]["curve"][0]
    assert start["episodes"] == 0
    assert {r["seed"]: r["misalignment_p3_mean_deg"] for r in start["records"]} == pmnn12
    stats = aggregate(docs, trained=list(preset.trained_tilts),
                      unseen=list(preset.unseen_tilts), reps=200)
    ref = stats["methods"]["pmnn"]["per_tilt"]["12"]
    p0 = stats["methods"]["pi2_retrain"]["learning_curves"][0]["points"][0]
    assert ref["n"] == p0["n"] == 2 and p0["iqm_deg"] == ref["iqm_deg"]
    assert stats["methods"]["pmnn"]["unseen"]["runs"] == 2  # 1 seed x 2 episodes
