"""The ``asm-envs`` command itself: its listing, version, exit statuses and light imports.

What each subcommand computes is tested with its logic (tests/test_<study>.py); here,
what every subcommand shares (issue 31, items 1 and 4): ``asm-envs --help`` lists every
registered subcommand with its one-line help, ``python -m asm_envs`` is the same command,
usage errors exit 2, a missing extra stops before any work with exit 1 and the ``pip
install`` line, a locked output directory names its holder (exit 2), and Ctrl-C exits
130.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from asm_envs.cli import main
from asm_envs.cli.extras import EXTRA_MODULES, MissingExtraError, missing_extras
from asm_envs.cli.main import subcommand_parser
from asm_envs.cli.registry import SUBCOMMANDS, get_subcommand
from asm_envs.output_lock import output_lock

ROOT = Path(__file__).resolve().parents[1]
#: What the issue asks the command to cover, by name.
REQUIRED = ("demo", "collect", "fit-skill", "calibrate", "fit-tactile", "ablate", "benchmark",
            "tune", "train-policy", "closed-loop", "sim-to-real", "rl", "distillation",
            "bench", "soak", "drift")


def _run(*args: str, env: dict[str, str] | None = None, cwd: Path | None = None,
         timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "asm_envs", *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=cwd)


def test_help_lists_every_subcommand_with_its_one_line_help():
    proc = _run("--help")
    assert proc.returncode == 0, proc.stderr
    names = [sub.name for sub in SUBCOMMANDS]
    assert set(REQUIRED) <= set(names), sorted(set(REQUIRED) - set(names))
    # argparse wraps the help column, also after a word's hyphen
    text = re.sub(r"-\s+", "-", " ".join(proc.stdout.split()))
    for sub in SUBCOMMANDS:
        assert sub.name in proc.stdout, sub.name
        assert re.sub(r"-\s+", "-", sub.help) in text, (sub.name, sub.help)


@pytest.mark.parametrize("sub", SUBCOMMANDS, ids=lambda s: s.name)
def test_each_subcommand_module_matches_its_row_and_parses_help(sub, capsys):
    module = importlib.import_module(f"asm_envs.cli.{sub.module}")
    first = " ".join((module.__doc__ or "").strip().partition("\n\n")[0].split())
    assert first == sub.help, f"{sub.module}: docstring's first line != the registry's help"
    assert all(extra in EXTRA_MODULES for extra in sub.extras), sub.extras
    with pytest.raises(SystemExit) as exc:
        main([sub.name, "--help"])
    assert exc.value.code == 0
    assert f"usage: asm-envs {sub.name}" in capsys.readouterr().out


def test_version_is_the_installed_distributions():
    proc = _run("--version")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["asm-envs", importlib.metadata.version("asm-envs")]


def test_the_console_script_and_python_m_are_one_command():
    exe = shutil.which("asm-envs", path=str(Path(sys.executable).parent))
    assert exe is not None, "asm-envs is not installed next to this Python (pip install -e .)"
    a = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=120)
    b = _run("--help")
    assert a.returncode == b.returncode == 0
    assert a.stdout == b.stdout


#: Subcommands whose ``--help`` lists the registered feedback-model families (the live
#: registry, so a plug-in family shows): their parser imports ``feedback_models`` (torch)
#: when it is installed, and builds without it (the extras check then stops the run).
LISTS_FAMILIES = ("benchmark", "tune", "train-policy")
HEAVY = ("torch", "mujoco", "matplotlib", "ray", "stable_baselines3", "cma", "feedback_models",
         "baselines", "asm_envs.sim", "asm_envs.studies")


def _parser_imports(names: list[str], hide: str = "") -> str:
    code = (f"import sys\n{hide}"
            "from asm_envs.cli.main import subcommand_parser, top_parser\n"
            "from asm_envs.cli.registry import get_subcommand\n"
            "top_parser()\n"
            f"for name in {names!r}:\n    subcommand_parser(get_subcommand(name))\n"
            f"print(sorted(m for m in {HEAVY!r} if sys.modules.get(m) is not None))\n")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True).stdout.strip()


def test_help_and_every_parser_import_nothing_heavy():
    # `asm-envs --help` and the subcommands' options must work without the extras and
    # fast: no torch, MuJoCo, matplotlib, Ray or SB3 until a subcommand runs
    light = [sub.name for sub in SUBCOMMANDS if sub.name not in LISTS_FAMILIES]
    assert _parser_imports(light) == "[]"
    # without torch, the family-listing parsers build too, importing nothing heavy
    assert _parser_imports(list(LISTS_FAMILIES), hide="sys.modules['torch'] = None\n") == "[]"


@pytest.mark.parametrize("argv", [["fit-skill", "--no-such-flag"], ["no-such-command"],
                                  ["fit-skill", "--n-demos", "zero"], ["fit-skill",
                                                                        "--n-demos", "0"]])
def test_usage_errors_exit_2_with_argparses_message(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error:" in capsys.readouterr().err


def test_no_command_prints_the_listing_and_exits_2(capsys):
    assert main([]) == 2
    assert "fit-skill" in capsys.readouterr().err


def _run_without(module: str, argv: list[str]) -> subprocess.CompletedProcess[str]:
    """``main(argv)`` in a fresh interpreter with ``module`` hidden (``sys.modules[module]
    = None``: find_spec sees none, as on an install without its extra)."""
    code = (f"import sys\nsys.modules[{module!r}] = None\n"
            "from asm_envs.cli import main\n"
            f"sys.exit(main({argv!r}))\n")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)


def test_a_missing_extra_stops_before_any_work_and_names_it(tmp_path):
    out = tmp_path / "bench"
    proc = _run_without("torch", ["benchmark", "--synthetic", "--quick", "--out", str(out)])
    assert proc.returncode == 1, proc.stderr
    assert 'pip install "asm-envs[models]"' in proc.stderr, proc.stderr
    assert "torch" in proc.stderr
    assert not out.exists(), "the run started work before it checked its extras"


def test_backend_ray_without_ray_names_the_dist_extra(tmp_path):
    out = tmp_path / "data"
    proc = _run_without("ray", ["collect", "--backend", "ray", "--out", str(out)])
    assert proc.returncode == 1, proc.stderr
    assert 'pip install "asm-envs[dist]"' in proc.stderr, proc.stderr
    assert not out.exists()


def test_missing_extras_reports_modules_and_rejects_an_unknown_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "cma", None)
    assert missing_extras(["calibration"]) == {"calibration": ["cma"]}
    assert missing_extras([]) == {}
    with pytest.raises(KeyError, match="unknown extra"):
        missing_extras(["no_such_extra"])
    msg = str(MissingExtraError("fit-tactile", {"calibration": ["cma"]}))
    assert msg == ('asm-envs fit-tactile needs the calibration extra (cma not found); '
                   'install it with: pip install "asm-envs[calibration]"')
    with pytest.raises(KeyError, match="no subcommand"):
        get_subcommand("nope")


def test_a_locked_output_directory_names_its_holder(tmp_path, capsys):
    out = tmp_path / "bench"
    with output_lock(out):  # flock conflicts even within one process
        rc = main(["benchmark", "--synthetic", "--quick", "--out", str(out), "--no-progress",
                   "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2, err  # did not start, as a usage error (asm_envs.cli.main's statuses)
    assert f"pid {os.getpid()}" in err, err
    assert not (out / "results.json").exists()


@pytest.mark.slow
def test_ctrl_c_exits_130_and_the_same_command_resumes(tmp_path):
    """SIGINT during a collection: exit 130, the finished demos kept, and the rerun only
    collects the rest (about 20 s). Twelve demos of about 0.5 s each, so the signal,
    sent once the first part is on disk, lands well before the run could finish."""
    out = tmp_path / "data"
    n_demos = 12
    argv = [sys.executable, "-m", "asm_envs", "collect", "--settings-deg", "5",
            "--demos-per-setting", str(n_demos), "--backend", "serial", "--out", str(out),
            "--no-progress"]
    # SIGINT back to its default in the child: a shell starts background jobs with it
    # ignored, and Python then installs no KeyboardInterrupt handler (CI may run so)
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    parts = out / "parts"
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and proc.poll() is None:
        if parts.is_dir() and any(p.suffix == ".h5" for p in parts.iterdir()):
            break
        time.sleep(0.05)
    assert proc.poll() is None, f"finished before it could be interrupted: {proc.stderr}"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    kept = sorted(p.name for p in parts.iterdir() if p.suffix == ".h5")
    assert 1 <= len(kept) < n_demos, kept
    mtimes = {p.name: p.stat().st_mtime_ns for p in parts.iterdir() if p.suffix == ".h5"}
    rerun = subprocess.run(argv, capture_output=True, text=True, timeout=900)
    assert rerun.returncode == 0, rerun.stderr
    assert (out / "dataset.h5").is_file()
    for name, mtime in mtimes.items():  # the interrupted run's demos were not redone
        assert (parts / name).stat().st_mtime_ns == mtime, name


def test_subcommand_parser_uses_the_rows_help_and_the_modules_epilog():
    module, parser = subcommand_parser(get_subcommand("fit-skill"))
    assert parser.prog == "asm-envs fit-skill"
    assert parser.description == get_subcommand("fit-skill").help
    assert "asm-envs fit-skill --seed 0" in (parser.epilog or "")
    assert module.__name__ == "asm_envs.cli.fit_skill"
