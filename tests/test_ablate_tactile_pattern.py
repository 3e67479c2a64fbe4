"""``asm-envs ablate``, run as a user would on its smallest setting (~1 min)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import plain_real_trial

from asm_envs.calibration import HAND208_TRIAL_PATH

ABLATE = [sys.executable, "-m", "asm_envs", "ablate"]


@pytest.mark.slow
def test_one_row_reports_the_pattern_at_both_tilt_signs(tmp_path):
    out = tmp_path / "abl"
    proc = subprocess.run([*ABLATE, "--out", str(out), "--rows",
                           "no_torsion", "--tilts", "6.25", "-6.25", "--demos", "1",
                           "--trials", "1", "--no-progress"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "results.json").read_text())
    assert doc["geometry"] == "robot" and doc["push_lever"] == 0.04
    # the recorded command repeats the run, every option spelled out
    assert doc["command"] == (f"asm-envs ablate --out {out} --geometry robot --rows no_torsion "
                              "--tilts 6.25 -6.25 --push-lever 0.04 --demos 1 --trials 1 "
                              "--seed 0 --no-progress")
    row = doc["rows"]["no_torsion"]
    assert set(row) == {"6.25", "-6.25", "sign_carriers"}
    for tilt in ("6.25", "-6.25"):
        per = row[tilt]
        assert 0.0 <= per["pinned"]["max"] <= 1.0
        for p in ("2", "3"):
            s = per[p]
            assert -1.0 <= s["cosine"] <= 1.0 and 0.0 <= s["rf6_share"] <= 1.0
            assert len(s["pattern"]) == 38 and s["rf6_rises"] == (s["rf6"] > 0)
            assert s["cosine_against"] == ("same tilt" if tilt == "6.25" else
                                           "the real trial at the opposite tilt")
    # the sign carriers are the odd parts of the two tilts' patterns, largest first
    for p in ("2", "3"):
        a = np.asarray(row["6.25"][p]["pattern"])
        b = np.asarray(row["-6.25"][p]["pattern"])
        top = row["sign_carriers"]["6.25"][p]
        assert abs(top[0][1]) == pytest.approx(np.abs(0.5 * (a - b)).max())
        assert abs(top[0][2]) <= np.abs(0.5 * (a + b)).max() + 1e-9
    # The real RMS is the second trial's (issue 21 quotes 75.9 / 125.2 counts, which this
    # code measured, so not a reference): checked against dS rebuilt from the authors'
    # file in plain numpy (conftest.plain_real_trial), which shares no code with the command.
    for p in (2, 3):
        ds = plain_real_trial(HAND208_TRIAL_PATH, p)["ds"]
        assert doc["real_rms"]["6.25"][str(p)] == pytest.approx(np.sqrt(np.mean(ds ** 2)),
                                                                rel=1e-9)
    assert (out / "ablation.png").stat().st_size > 0 and "torsion term" in proc.stdout


def test_the_cosine_leaves_out_the_faulty_channels():
    """Against the hand-208 trial the cosine runs over its sound channels only."""
    from asm_envs.studies.ablation_measure import real_at, real_patterns

    real = real_patterns()
    assert int(real[2.5]["sound"].sum()) == 38
    assert int(real[6.25]["sound"].sum()) == 20  # every RF channel and LF3
    assert real_at(real, -2.5) == (2.5, "the real trial at the opposite tilt")
    assert real_at(real, 5.0) == (None, "no real trial at this tilt's magnitude")


@pytest.mark.parametrize("flags, message", [(["--offset-mm", "7"], "--offset-mm=7.0"),
                                            (["--trials", "0"], "--trials=0"),
                                            (["--push-lever", "0.2"], "--push-lever=0.2"),
                                            (["--rows", "issue10"], "--rows issue10")])
def test_bad_flags_are_refused_before_any_work(tmp_path, flags, message):
    proc = subprocess.run([*ABLATE, "--out", str(tmp_path / "x"), *flags],
                          cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 2 and message in proc.stderr
    assert not (tmp_path / "x").exists()


def test_the_library_refuses_what_the_command_refuses(tmp_path):
    from asm_envs.errors import ConfigError
    from asm_envs.studies.ablate import run_ablation
    from asm_envs.studies.ablation_variant import AblationOptions, variant

    for kw, message in (({"offset_mm": 7.0}, "offset_mm=7.0"), ({"trials": 0}, "trials=0"),
                        ({"push_lever": 0.2}, "push_lever=0.2"),
                        ({"rows": ("issue10",)}, "rows=['issue10']"),
                        ({"tilts": (25.0,)}, "tilts=[25.0]")):
        with pytest.raises(ConfigError, match=re.escape(message)):
            run_ablation(tmp_path / "x", AblationOptions(**kw))
    assert not (tmp_path / "x").exists()
    # an override naming no field stops the row, naming the option
    with pytest.raises(ConfigError, match="--set"):
        variant("base", AblationOptions(overrides={("tactile", "no_such_knob"): 1.0}))


def test_the_push_lever_help_states_the_defaults_it_resolves():
    """The help names the push lever's default and range without importing the simulator;
    they must be the values run() resolves."""
    from asm_envs.cli import subcommand_parser
    from asm_envs.cli.registry import get_subcommand
    from asm_envs.demos.demonstrator import DemonstratorConfig
    from asm_envs.sim.knob_ranges import DEMO_KNOB_RANGES, ROBOT_PUSH_LEVER

    lever = DEMO_KNOB_RANGES["push_lever"]
    for name, default in (("ablate", ROBOT_PUSH_LEVER),
                          ("fit-tactile", DemonstratorConfig().push_lever)):
        _, parser = subcommand_parser(get_subcommand(name))
        (action,) = [a for a in parser._actions if a.dest == "push_lever"]
        text = " ".join(action.help.split())
        assert f"{lever.low:g}-{lever.high:g}" in text and f"{ROBOT_PUSH_LEVER:g}" in text
        assert f"{default:g}" in text and action.default is None, name


def test_the_commands_row_list_is_the_studys():
    """``asm-envs ablate`` lists the rows without importing the study: the same rows."""
    from asm_envs.cli import ablate as cli
    from asm_envs.studies import ablation_rows

    assert cli.ROW_IDS == {g: tuple(rows) for g, rows in ablation_rows.ROWS_BY_GEOMETRY.items()}
    assert cli.ALL_ROWS == tuple(ablation_rows.ROWS)
    assert cli.DEFAULT_TILTS == ablation_rows.DEFAULT_TILTS


def test_ablate_needs_matplotlib_only_for_its_figure():
    from asm_envs.cli import ablate
    from asm_envs.cli.main import subcommand_parser
    from asm_envs.cli.registry import get_subcommand

    _, parser = subcommand_parser(get_subcommand("ablate"))
    assert ablate.needed_extras(parser.parse_args([])) == ("viz",)
    assert ablate.needed_extras(parser.parse_args(["--no-figures"])) == ()
