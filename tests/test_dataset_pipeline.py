"""The resumable collection pipeline on the real simulator (nominal mode needs no skill),
and ``asm-envs collect`` run as a user would (in a subprocess)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.hdf5 import DatasetError, load_dataset, read_demos
from asm_envs.skills import load_default_skill

#: ``asm-envs collect``, as a fresh process runs it.
COLLECT = [sys.executable, "-m", "asm_envs", "collect"]


def assert_datasets_equal(a: Path, b: Path) -> None:
    da, db = read_demos(a), read_demos(b)
    assert [d.demo_id for d in da] == [d.demo_id for d in db]
    for x, y in zip(da, db, strict=True):
        assert x.seed == y.seed
        for key in x.raw:
            np.testing.assert_array_equal(x.raw[key], y.raw[key])


def test_same_seed_gives_identical_arrays(tmp_path):
    kw = dict(settings_deg=(0.0,), demos_per_setting=2, seed=5, mode="nominal",
              progress=False)
    a = collect_dataset(tmp_path / "a", **kw)
    b = collect_dataset(tmp_path / "b", **kw)
    assert_datasets_equal(a, b)
    ds = load_dataset(a)
    assert len(ds) == 2 and ds.metadata["seed"] == 5
    seg = ds.demos[0].raw["segments"]
    assert seg[0] == 0 and seg[-1] == ds.demos[0].raw["pose"].shape[0]
    assert np.all(np.diff(seg) > 0)


def test_rerun_reuses_parts_and_refuses_a_foreign_collection(tmp_path):
    kw = dict(settings_deg=(0.0,), demos_per_setting=2, mode="nominal", progress=False)
    collect_dataset(tmp_path, seed=1, **kw)
    part = next((tmp_path / "parts").glob("*.h5"))
    mtime = part.stat().st_mtime_ns
    collect_dataset(tmp_path, seed=1, **kw)
    assert part.stat().st_mtime_ns == mtime  # reused, not recollected
    with pytest.raises(ValueError, match="different collection"):
        collect_dataset(tmp_path, seed=2, **kw)


def test_killed_collection_resumes_to_the_uninterrupted_result(tmp_path):
    args = [*COLLECT, "--nominal", "--demos-per-setting", "4", "--seed",
            "7", "--no-progress"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    killed = tmp_path / "killed"
    proc = subprocess.Popen([*args, "--out", str(killed)], env=env, cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((killed / "parts").glob("*.h5"))) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "collection finished before it could be interrupted"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = len(list((killed / "parts").glob("*.h5")))
    assert 2 <= done_before < 4 and not (killed / "dataset.h5").exists()
    for out in (killed, tmp_path / "whole"):
        res = subprocess.run([*args, "--out", str(out)], env=env, cwd=tmp_path,
                             capture_output=True, text=True)
        assert res.returncode == 0, res.stderr[-2000:]
    whole = tmp_path / "whole"
    assert_datasets_equal(killed / "dataset.h5", whole / "dataset.h5")
    assert not list((killed / "parts").glob(".*.tmp"))


def test_bad_arguments_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="skill"):
        collect_dataset(tmp_path, mode="corrected", skill=None, progress=False)
    with pytest.raises(ValueError, match="settings_deg"):
        collect_dataset(tmp_path, settings_deg=(25.0,), mode="nominal", progress=False)
    with pytest.raises(ValueError, match="demos_per_setting"):
        collect_dataset(tmp_path, demos_per_setting=0, mode="nominal", progress=False)
    out = subprocess.run([*COLLECT, "--settings-deg", "30"], cwd=tmp_path,
                         capture_output=True, text=True)
    assert out.returncode == 2 and "[-20, 20]" in out.stderr
    assert not (tmp_path / "runs").exists()  # refused before the default --out was made


def _overwrite_first_value(part: Path, dataset: str, value: float) -> None:
    """Write ``value`` over the first float64 of a stored array, in the file's bytes (as
    damage would, behind the library's back)."""
    with h5py.File(part, "r") as f:
        ds = f[dataset]
        offset = ds.id.get_chunk_info(0).byte_offset if ds.chunks else ds.id.get_offset()
        before = ds[()].ravel()[0]
    assert before != value
    with open(part, "r+b") as fh:
        fh.seek(offset)
        fh.write(np.float64(value).tobytes())


def test_resume_recollects_a_damaged_part_with_a_warning(tmp_path):
    """Failure 2: C_target[0, 1] of a part set to 2.0 once shipped in dataset.h5."""
    kw = dict(settings_deg=(2.5,), demos_per_setting=2, seed=3, mode="corrected",
              skill=load_default_skill(), progress=False)
    target = collect_dataset(tmp_path / "a", **kw)
    clean = read_demos(target)
    part = tmp_path / "a" / "parts" / "s0_t01.h5"
    _overwrite_first_value(part, "/demos/s0_t01/prim2/C_target", 2.0)
    with pytest.raises(DatasetError, match=r"s0_t01\.h5: /demos/s0_t01/prim2/C_target: "
                                           r"fails its Fletcher-32 checksum"):
        read_demos(part)
    with pytest.warns(UserWarning, match=r"collecting s0_t01\.h5 again: .*Fletcher-32"):
        collect_dataset(tmp_path / "a", **kw)
    again = read_demos(target)
    for x, y in zip(clean, again, strict=True):
        for i in (1, 2, 3):
            np.testing.assert_array_equal(x.primitives[i].C_target, y.primitives[i].C_target)
