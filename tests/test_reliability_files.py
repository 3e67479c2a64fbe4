"""Nothing is lost or torn (issue: reliability, failures 2, 3, 6, 7 and 9).

Atomic writes clean up after killed writers, an output directory has one writer at a time,
a policy bundle is never a mix of two saves, and errors name the file and the field.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import make_demo_record

from asm_envs.atomic import atomic_write_text, remove_stale_temps
from asm_envs.cli import main
from asm_envs.datasets.hdf5 import DatasetError, load_dataset, write_dataset
from asm_envs.errors import AsmEnvsError, DataError, OutputLockedError
from asm_envs.output_lock import output_lock
from asm_envs.skills import SkillMemory

ROOT = Path(__file__).resolve().parents[1]


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


# ---------------------------------------------------------------- atomic writes (9)
def test_the_next_write_removes_the_temps_of_killed_writers(tmp_path):
    target = tmp_path / "results.json"
    dead = tmp_path / f".results.json.{_dead_pid()}.abc123.tmp"
    live = tmp_path / f".results.json.{os.getpid()}.def456.tmp"  # a concurrent writer
    other = tmp_path / f".other.json.{_dead_pid()}.x.tmp"  # another target's
    for p in (dead, live, other):
        p.write_text("partial")
    atomic_write_text(target, "done\n")
    assert target.read_text() == "done\n"
    assert not dead.exists() and live.exists() and other.exists()
    assert remove_stale_temps(tmp_path / "other.json") == [other]


def test_killed_writers_leave_nothing_after_the_next_write(tmp_path):
    """40 kills once left 25 temp files; now the next write removes all of them."""
    code = ("import sys\nfrom asm_envs.atomic import atomic_write_text\n"
            "while True:\n    atomic_write_text(sys.argv[1], 'x' * 2_000_000)\n")
    target = tmp_path / "big.txt"
    for _ in range(8):
        proc = subprocess.Popen([sys.executable, "-c", code, str(target)], cwd=ROOT)
        time.sleep(0.4)
        proc.kill()
        proc.wait()
    atomic_write_text(target, "final")
    assert target.read_text() == "final"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.txt"]


# ------------------------------------------------------------------- output locks (6)
_HOLD = """
import sys, time
from asm_envs.output_lock import output_lock
with output_lock(sys.argv[1]):
    print("held", flush=True)
    time.sleep(60)
"""


@pytest.fixture
def held_lock(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(out)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
    yield out, proc
    proc.kill()
    proc.wait()


def test_a_second_writer_fails_at_once_naming_the_holder(held_lock, capsys):
    out, proc = held_lock
    t0 = time.monotonic()
    with pytest.raises(OutputLockedError, match=rf"{out}.*pid {proc.pid}"):
        with output_lock(out):
            pass
    from asm_envs.datasets.collection import collect_dataset

    with pytest.raises(OutputLockedError, match=f"pid {proc.pid}"):
        collect_dataset(out, settings_deg=(0.0,), demos_per_setting=1, mode="nominal",
                        progress=False)
    rc = main(["collect", "--nominal", "--out", str(out), "--demos-per-setting", "1",
               "--no-progress"])
    assert rc == 2 and f"pid {proc.pid}" in capsys.readouterr().err
    # A hang guard, not a speed target: the three refusals take about 0.02 s together, so
    # 10 s is a margin of well over 100x; exceeding it means something waited on the lock
    # or simulated.
    elapsed = time.monotonic() - t0
    assert elapsed < 10, f"the refusals took {elapsed:.1f} s (a hang guard of 10 s, at " \
        "least 100x the normal time: nothing may wait on the lock or simulate)"
    assert not (out / "parts").exists()


@pytest.mark.parametrize(("command", "args"), [
    ("benchmark", ["--synthetic", "--quick"]),
    ("tune", ["--family", "pca_rbf", "--synthetic"]),
    ("closed-loop", ["--model", "."]),  # an existing path: the lock is checked first
    ("demo", ["--quick"]),
    ("soak", ["--episodes", "1"]),
    ("calibrate", ["--dataset", "missing.h5"]),
    ("ablate", ["--rows", "base", "--demos", "1", "--trials", "1", "--no-progress"]),
    ("rl", ["train", "--method", "cmaes", "--tilt", "12", "--episodes", "1"]),
    ("rl", ["benchmark", "--preset", "smoke", "--methods", "cmaes", "--no-speed"]),
    ("distillation", ["--options", "authors", "--seeds", "0"]),
    ("bench", ["parallel", "--synthetic", "--backends"]),
])
def test_every_writing_subcommand_refuses_a_locked_out_dir(held_lock, capsys, command, args):
    out, proc = held_lock
    assert main([command, *args, "--out", str(out)]) == 2
    assert f"pid {proc.pid}" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [".asm_envs.lock"]  # nothing written


def test_the_lock_dies_with_its_holder(held_lock):
    out, proc = held_lock
    proc.kill()
    proc.wait()
    with output_lock(out):  # kill -9 released it
        pass


# ---------------------------------------------------------------- policy bundles (3)
@pytest.fixture(scope="module")
def env():
    import gymnasium as gym

    e = gym.make("asm_envs/TiltBoardScraping-v2")
    yield e
    e.close()


def _predictions(models: dict) -> dict[int, np.ndarray]:
    rng = np.random.default_rng(0)
    out = {}
    for k, m in sorted(models.items()):
        dS, p = rng.normal(size=(8, m.n_inputs)), np.linspace(1.0, 0.0, 8)
        out[k] = m.predict(dS, p, -p)
    return out


def test_a_killed_save_leaves_the_old_bundle_whole(tmp_path, env, fitted_model, monkeypatch):
    import feedback_models.policy as fp
    from feedback_models.policy import CouplingPolicy

    bundle = tmp_path / "policy"
    CouplingPolicy({2: fitted_model(seed=0), 3: fitted_model(seed=1)}, env).save(bundle)
    before = _predictions(CouplingPolicy.load_models(bundle))

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # the process dies after both models, before the index

    monkeypatch.setattr(fp, "atomic_write_json", killed)
    with pytest.raises(KeyboardInterrupt):
        CouplingPolicy({2: fitted_model(seed=1), 3: fitted_model(seed=0)}, env).save(bundle)
    monkeypatch.undo()
    after = _predictions(CouplingPolicy.load_models(bundle))
    for k in before:
        np.testing.assert_array_equal(before[k], after[k])
    assert len(list(bundle.glob("prim*.pt"))) == 4  # the killed save's files are orphans
    CouplingPolicy({2: fitted_model(seed=1), 3: fitted_model(seed=0)}, env).save(bundle)
    names = sorted(p.name for p in bundle.iterdir() if not p.name.startswith(".asm_envs"))
    index = json.loads((bundle / "policy.json").read_text())
    assert names == sorted([*(m["file"] for m in index["models"].values()), "policy.json"])


def test_a_mix_of_two_saves_is_refused(tmp_path, env, fitted_model):
    from feedback_models.policy import CouplingPolicy

    a, b = tmp_path / "a", tmp_path / "b"
    CouplingPolicy({2: fitted_model(seed=0), 3: fitted_model(seed=1)}, env).save(a)
    CouplingPolicy({2: fitted_model(seed=1), 3: fitted_model(seed=0)}, env).save(b)
    name = json.loads((a / "policy.json").read_text())["models"]["3"]["file"]
    other = json.loads((b / "policy.json").read_text())["models"]["3"]["file"]
    shutil.copy(b / other, a / name)  # primitive 3 of save b under save a's name
    with pytest.raises(DataError, match=rf"{name}: SHA-256 differs from the bundle index"):
        CouplingPolicy.load_models(a)


@pytest.mark.parametrize("entry", ["../prim2.pt", "/etc/hostname", "sub/prim2.pt", ".."])
def test_index_entries_cannot_leave_the_bundle(tmp_path, env, fitted_model, entry):
    from feedback_models.policy import CouplingPolicy

    bundle = tmp_path / "policy"
    CouplingPolicy({2: fitted_model(seed=0)}, env).save(bundle)
    index = json.loads((bundle / "policy.json").read_text())
    index["models"]["2"]["file"] = entry
    (bundle / "policy.json").write_text(json.dumps(index))
    with pytest.raises(DataError, match=r"policy\.json: models/2: must be a plain file name"):
        CouplingPolicy.load_models(bundle)


def test_a_version_1_bundle_loads_with_a_warning(tmp_path, env, fitted_model):
    from feedback_models.policy import CouplingPolicy

    bundle = tmp_path / "policy"
    model = fitted_model(seed=0)
    model.save(bundle / "prim2.pt")
    (bundle / "policy.json").write_text(json.dumps(
        {"format": "asm_envs.coupling_policy", "version": 1, "models": {"2": "prim2.pt"}}))
    with pytest.warns(UserWarning, match="version 1 carries no checksums"):
        loaded = CouplingPolicy.load_models(bundle)
    np.testing.assert_array_equal(_predictions(loaded)[2], _predictions({2: model})[2])


# -------------------------------------------------- errors name the file and field (7)
def _dataset(tmp_path: Path) -> Path:
    path = tmp_path / "d.h5"
    write_dataset(path, [make_demo_record(np.random.default_rng(0), 2.5, 0, 0)],
                  {"settings_deg": [2.5], "seed": 0})
    return path


@pytest.mark.parametrize(("attr", "value", "field"), [
    ("format_version", "abc", "@format_version"),
    ("metadata", json.dumps([1, 2]), "@metadata"),
    ("metadata", "{broken", "@metadata"),
    ("kind", "something else", "@kind"),
])
def test_bad_headers_name_the_file_and_the_field(tmp_path, attr, value, field):
    path = _dataset(tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs[attr] = value
    with pytest.raises(DatasetError, match=rf"d\.h5: {field}: "):
        load_dataset(path)


def test_a_version_1_dataset_loads_with_a_warning(tmp_path):
    path = _dataset(tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = 1
        del f.attrs["attrs_sha256"]
        metrics = f["/demos/s0_t00/raw/metrics"][()]
        del f["/demos/s0_t00/raw/metrics"]
        f["/demos/s0_t00/raw/metrics"] = metrics[:, :5]  # version 1 predates tool_slip_mm
    with pytest.warns(UserWarning, match="version 1 carries no checksums"):
        assert len(load_dataset(path)) == 1


def test_empty_and_special_files_are_clear_errors(tmp_path):
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(DataError, match=r"empty\.npz: is not a readable zip archive"):
        SkillMemory.load(empty)
    fifo = tmp_path / "fifo.h5"
    os.mkfifo(fifo)
    with pytest.raises(DatasetError, match=r"fifo\.h5: is a FIFO"):
        load_dataset(fifo)
    with pytest.raises(DatasetError, match="is a directory"):
        load_dataset(tmp_path)
    assert issubclass(DatasetError, AsmEnvsError) and issubclass(DatasetError, ValueError)
