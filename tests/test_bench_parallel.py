"""baselines.parallel_bench and ``asm-envs bench parallel``: the projection model, the RL
unit estimates, a tiny run.

Properties: list scheduling longest first (LPT) and the Amdahl-with-overheads projection
give the hand-computed wall times; RL unit times are the measured ones scaled by env
episodes, for every unit of the preset; the overhead probe returns its jobs in order;
a serial-only run on a synthetic dataset writes results.json, the figure and the tables,
and its projection follows from its own measured figures; the command refuses a family
that is not registered and asks for the extras its options need.
"""

from __future__ import annotations

import argparse
import json
import math

import pytest

pytest.importorskip("torch")

from asm_envs.cli import main  # noqa: E402
from baselines.parallel_bench import (  # noqa: E402
    lpt_makespan,
    measure_overheads,
    project_wall_time,
)
from baselines.parallel_bench.rl_units import rl_unit_times  # noqa: E402


def test_lpt_makespan_and_projection():
    assert lpt_makespan([3, 3, 2, 2, 2], 2) == 7  # LPT, not the optimum 6
    assert lpt_makespan([3, 3, 2, 2, 2], 1) == 12
    assert lpt_makespan([3, 3, 2, 2, 2], 64) == 3  # bounded by the longest job
    assert lpt_makespan([], 4) == 0
    with pytest.raises(ValueError, match="workers=0"):
        lpt_makespan([1.0], 0)
    p = project_wall_time([4.0, 4.0], [1, 2, 16], serial_s=10.0, startup_s=2.0,
                          per_job_s=0.5)
    assert p["serial_s"] == 18.0 and p["work_s"] == 8.0 and p["jobs"] == 2
    assert p["wall_s"] == {"1": 21.0, "2": 16.5, "16": 16.5}
    assert p["speedup"]["2"] == pytest.approx(18.0 / 16.5)
    assert p["serial_fraction"] == pytest.approx(10.0 / 18.0)
    # A negative measured overhead (noise) counts as none.
    assert project_wall_time([1.0], [1], per_job_s=-0.1)["wall_s"]["1"] == 1.0


def test_rl_unit_times_scale_measured_units_by_episodes(tmp_path):
    from baselines.benchmark import plan_units
    from baselines.config import get_preset
    from baselines.registry import METHODS

    unit = tmp_path / "run" / "units" / "cmaes" / "seed0" / "tilt12"
    unit.mkdir(parents=True)
    (unit / "result.json").write_text(json.dumps(
        {"kind": "run", "method": "cmaes", "episodes": 4, "wall_time_s": 10.0,
         "curve": [{"records": [{}]}], "records": [{}, {}]}))  # 4 + 1 + 2 episodes
    est = rl_unit_times([tmp_path / "run", tmp_path / "missing"], "full")
    full = get_preset("full")
    units = plan_units(full, list(METHODS))
    n_cmaes = sum(u.method == "cmaes" and u.kind == "run" for u in units)
    assert est["units"] == len(units) and est["estimated_units"] == n_cmaes
    episodes = full.budgets["cmaes"] + full.curve_points * full.curve_seeds + full.eval_seeds
    assert est["durations_s"] == [pytest.approx(10.0 * episodes / 7)] * n_cmaes
    assert est["per_method"]["cmaes"]["units"] == n_cmaes
    assert "cmaes" not in est["missing"] and "ppo" in est["missing"]
    assert "speed" in est["missing"] and "nominal:asm_envs/TiltBoardScraping-v2" in est["missing"]


def test_overhead_probe():
    o = measure_overheads("serial", jobs=3)  # the same code path as the pool's and Ray's
    assert o["jobs"] == 3 and o["startup_s"] > 0 and o["per_job_s"] >= 0
    assert o["fixed_s"] == pytest.approx(o["startup_s"] + o["shutdown_s"])
    assert o["wall_s"] >= o["fixed_s"]


def test_serial_run_writes_results_figure_and_a_consistent_projection(tmp_path, capsys):
    rc = main(["bench", "parallel", "--out", str(tmp_path / "bp"), "--synthetic",
               "--families", "pmnn_0", "pca_rbf", "--max-steps", "20", "--backends",
               "--rl-runs", "--project", "4", "64", "--no-progress"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "| serial | 1 |" in text and "| model benchmark | 60 |" in text
    doc = json.loads((tmp_path / "bp" / "results.json").read_text())
    # the command that repeats the run: the options that are not their defaults
    assert doc["command"] == (f"asm-envs bench parallel --out {tmp_path / 'bp'} --synthetic "
                              "--families pmnn_0 pca_rbf --max-steps 20 --backends "
                              "--project 4 64 --rl-runs --no-progress")
    assert (tmp_path / "bp" / "scaling.png").stat().st_size > 10_000
    assert not (tmp_path / "bp" / "work").exists()
    m = doc["measured"]
    assert m["jobs"] == 2 and [r["backend"] for r in m["runs"]] == ["serial"]
    assert {t["family"] for t in m["job_times"]} == {"pmnn_0", "pca_rbf"}
    bench = doc["projection"]["benchmark"]
    assert bench["full_jobs"] == 210 and bench["folds"] == 15
    assert set(bench["families_not_measured"]) == {"pmnn_100", "pmnn_6", "ffnn",
                                                   "ffnn_phase", "ae_rbf"}
    # The projection is the model applied to this run's own measurements.
    per = {(t["family"], t["prim"]): t["job_s"] for t in m["job_times"]}
    durations = [per[(f, 2)] for f in ("pmnn_0", "pca_rbf") for _ in range(2 * 15)]
    again = project_wall_time(durations, [4, 64],
                              serial_s=m["full_benchmark_serial_share_s"])
    for n in ("4", "64"):
        assert bench["wall_s"][n] == pytest.approx(again["wall_s"][n])
    assert bench["wall_s"]["64"] <= bench["wall_s"]["4"] < bench["serial_s"]
    assert doc["projection"]["rl"]["estimated_units"] == 0
    assert math.isfinite(doc["machine"]["loadavg_start"][0])


def test_an_unregistered_family_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["bench", "parallel", "--out", str(tmp_path / "bp"), "--synthetic",
              "--families", "pmnn_0", "nope"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "asm-envs bench parallel: error: argument --families: invalid choice: 'nope'" in err
    assert "'pmnn_0'" in err  # the registered ones are listed
    assert not (tmp_path / "bp").exists()  # refused before anything was written


def test_the_extras_follow_the_options():
    from asm_envs.cli.bench_parallel import needed_extras

    def args(*, figures: bool, backends: list[str]) -> argparse.Namespace:
        return argparse.Namespace(no_figures=not figures, backends=backends)

    assert needed_extras(args(figures=True, backends=["process", "ray"])) == \
        ("models", "rl", "viz", "dist")
    assert needed_extras(args(figures=False, backends=["process"])) == ("models", "rl")
    assert needed_extras(args(figures=False, backends=[])) == ("models", "rl")
