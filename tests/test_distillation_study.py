"""baselines.distillation_study and ``asm-envs distillation`` (issue 22, item 1).

Properties: the pooled share of PI2's gain kept is the ratio of the seed means and is
undefined (None) when PI2 found no gain; a real loop run under an option spends exactly
the episodes ``planned_episodes`` gives, and its log's ``kept`` is ``(c - r) / (c - o)``
of its own groups; the command refuses bad arguments with a clear message, and its help
lists the study's own options.
"""

from __future__ import annotations

import pytest

from baselines.distillation_study import (
    OPTIONS,
    format_table,
    planned_episodes,
    plot_kept,
    run_option,
    summarize,
)

# the CI smoke loop's rollout counts over any option: seconds per iteration
QUICK = {"closed_loop_rollouts": 1, "open_loop_rollouts": 1, "samples": 2,
         "improved_rollouts": 1, "retrained_rollouts": 1, "retrain_steps": 20,
         "retrain_evals": 2}


def _run(option: str, seed: int, c: float, o: float, r: float) -> dict:
    groups = {"closed_loop": {"2": c}, "open_loop": {"2": c}, "improved": {"2": o},
              "retrained": {"2": r}}
    kept = None if c - o <= 0 else (c - r) / (c - o)
    return {"option": option, "seed": seed, "pmnn_eval_mis_p3_deg": 1.0,
            "history": [{"iteration": 1, "prims": [2], **groups, "kept": {"2": kept},
                         "eval_mis_p3_deg": 0.9}]}


def test_the_pooled_share_kept_is_the_ratio_of_the_seed_means():
    runs = [_run("weighted", 0, 2.0, 1.0, 1.5), _run("weighted", 1, 3.0, 2.9, 3.2),
            _run("authors", 0, 2.0, 2.5, 2.0)]
    rows = summarize(runs)
    assert [r["option"] for r in rows] == ["authors", "weighted"]  # OPTIONS order
    authors, weighted = rows
    assert authors["kept_pooled"] is None  # PI2 made it worse: no gain to keep
    # seed means c 2.5, o 1.95, r 2.35: (2.5 - 2.35) / (2.5 - 1.95)
    assert weighted["kept_pooled"] == pytest.approx(0.15 / 0.55)
    assert weighted["kept_per_seed"] == pytest.approx([0.5, -2.0])
    assert weighted["seeds"] == [0, 1]
    table = format_table(rows)
    assert "| new setting weighted to half the rows | 1 | 2 | 2.50 | 1.95 | 2.35 | 27% " \
           "| 50%, -200% |" in table


@pytest.mark.slow
def test_a_loop_run_spends_its_planned_episodes_and_logs_its_gain(tmp_path, demos_and_pmnn):
    dataset, bundle = demos_and_pmnn
    runs = [run_option(option=o, seed=0, tilt_deg=12.0, stages=[[2]], iterations=2,
                       out_dir=str(tmp_path / o), pmnn=str(bundle), dataset=str(dataset),
                       eval_seeds=1, extra_knobs=QUICK)
            for o in ("authors", "weighted_early_stop_new")]
    for run in runs:
        knobs = run["knobs"]
        assert {k: knobs[k] for k in OPTIONS[run["option"]]} == OPTIONS[run["option"]]
        assert {k: knobs[k] for k in QUICK} == QUICK
        assert run["episodes"] == planned_episodes(knobs) == 2 * 6
        assert [e["iteration"] for e in run["history"]] == [1, 2]
        for e in run["history"]:
            c, o, r = (e[g]["2"] for g in ("closed_loop", "improved", "retrained"))
            want = None if c - o <= 0 else (c - r) / (c - o)
            assert e["kept"]["2"] == (pytest.approx(want) if want is not None else None)
    assert runs[1]["knobs"]["new_share"] == 0.5
    assert runs[1]["knobs"]["early_stop_on"] == "new"
    rows = summarize(runs)
    assert len(rows) == 4  # 2 options x 2 iterations x primitive 2
    png = plot_kept(rows, tmp_path / "kept.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, message", [
    (["--options", "bogus"], "not distillation options"),
    (["--stages", "2,x"], "each stage is primitives joined by commas"),
    (["--stages", "2,2"], "primitives are 2 and 3, each once per stage"),
    (["--iterations", "0"], "--iterations 0: must be >= 1"),
    (["--seeds", "1", "1"], "distinct non-negative integers"),
    (["--pmnn", "/nonexistent/bundle"], "no such file or directory"),
])
def test_the_command_refuses_bad_arguments(argv, message, tmp_path, capsys):
    from asm_envs.cli import main

    with pytest.raises(SystemExit) as info:
        main(["distillation", "--out", str(tmp_path / "o"), *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "asm-envs distillation: error:" in err
    assert not (tmp_path / "o").exists()  # nothing written


def test_the_help_lists_the_distillation_options(capsys):
    """The help names the options without importing the study (torch); the names are
    :data:`OPTIONS`'s own, in its order, and the default is all of them."""
    from asm_envs.cli import main
    from asm_envs.cli.distillation import OPTION_NAMES, check_arguments
    from asm_envs.cli.main import subcommand_parser
    from asm_envs.cli.registry import get_subcommand

    assert OPTION_NAMES == tuple(OPTIONS)
    with pytest.raises(SystemExit) as info:
        main(["distillation", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the help text
    assert f"distillation options (default: all): {', '.join(OPTIONS)}" in text
    _, parser = subcommand_parser(get_subcommand("distillation"))
    args = parser.parse_args(["--out", "o"])
    check_arguments(args, parser)
    assert args.options == list(OPTIONS) and args.stages == [[2, 3]]
