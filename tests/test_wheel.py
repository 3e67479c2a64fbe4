"""The built wheel works outside the checkout (issue 31, item 3).

The test builds the wheel from a copy of the distribution's sources, installs it with
``--no-deps`` into a temporary target, and from a directory outside the checkout runs
``asm-envs --help`` and a real subcommand that writes a file (``fit-skill``). The
dependencies come from this environment; the project's own packages come only from the
target, which the run proves by where ``asm_envs`` is imported from. About 1 min.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What the wheel is built from: the distribution's files, nothing of tests/ or scripts/.
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "asm_envs", "feedback_models",
           "baselines")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict[str, Path]:
    """Build the wheel, install it into a target; its paths and the env to run it in."""
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(path, src / name)
    dist = base / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "--quiet", "-w", str(dist), str(src)], check=True, timeout=600,
                   capture_output=True)
    wheels = sorted(dist.glob("asm_envs-*.whl"))
    assert len(wheels) == 1, wheels
    target = base / "target"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--quiet",
                    "--target", str(target), str(wheels[0])], check=True, timeout=600,
                   capture_output=True)
    outside = base / "outside"
    outside.mkdir()
    return {"wheel": wheels[0], "target": target, "outside": outside}


def _env(target: Path) -> dict[str, str]:
    env = dict(os.environ)
    # the target first: the checkout's editable install must not be what runs
    env["PYTHONPATH"] = str(target)
    env.setdefault("MUJOCO_GL", "egl")
    return env


def test_the_wheel_ships_the_package_data_and_no_scripts_or_tests(installed):
    names = zipfile.ZipFile(installed["wheel"]).namelist()
    for needed in ("asm_envs/data/default_skill.npz", "asm_envs/data/biotac_electrodes.csv",
                   "baselines/hyperparams.yml", "baselines/selection_grids/pi2_retrain.yml",
                   "asm_envs/cli/registry.py",
                   "asm_envs/__main__.py"):
        assert needed in names, needed
    assert any(n.startswith("asm_envs/data/real_robot/") for n in names)
    assert not [n for n in names if n.startswith(("scripts/", "tests/"))]
    entry = [n for n in names if n.endswith("entry_points.txt")]
    assert entry, "no entry_points.txt"
    text = zipfile.ZipFile(installed["wheel"]).read(entry[0]).decode()
    assert "asm-envs = asm_envs.cli:main" in text


def test_installed_command_runs_outside_the_checkout(installed):
    target, outside = installed["target"], installed["outside"]
    env = _env(target)
    where = subprocess.run([sys.executable, "-c", "import asm_envs, feedback_models, baselines;"
                            "print(asm_envs.__file__); print(feedback_models.__file__);"
                            "print(baselines.__file__)"], cwd=outside, env=env,
                           capture_output=True, text=True, check=True, timeout=120)
    for line in where.stdout.split():
        assert Path(line).is_relative_to(target), line
    exe = target / "bin" / "asm-envs"
    assert exe.is_file(), "the wheel installed no asm-envs console script"
    help_ = subprocess.run([str(exe), "--help"], cwd=outside, env=env, capture_output=True,
                           text=True, timeout=120)
    assert help_.returncode == 0, help_.stderr
    assert "fit-skill" in help_.stdout and "sim-to-real" in help_.stdout
    run = subprocess.run([str(exe), "fit-skill", "--n-demos", "1", "--out", "skill.npz",
                          "--summary-json", "summary.json", "--no-progress"], cwd=outside,
                         env=env, capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    assert (outside / "skill.npz").is_file() and (outside / "summary.json").is_file()
    with np.load(outside / "skill.npz") as z:
        assert len(z.files) > 5
    assert not (outside / "runs").exists()  # only where --out said
