"""Fuzz every loader with hostile files (issue: reliability, item 7).

For each file format (dataset / part file, skill file, model file, policy bundle, real
trial) a valid file is damaged in the ways the issue lists: seeded single-byte flips,
truncations, structural edits, an empty file, a directory, a FIFO, a symlink loop, a
pickle payload and a huge declared size. Each case must either load exactly the original
data or raise an :class:`asm_envs.errors.AsmEnvsError`, within 5 s, and no case may run
code (the pickle payloads would create a marker file).
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import struct
import threading
import time
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
import torch
from conftest import make_demo_record

from asm_envs.calibration.real_trial import DEFAULT_TRIAL_PATH, DEFAULT_TRIAL_SHA256
from asm_envs.calibration.real_trial import load_real_trial as _load_real_trial
from asm_envs.datasets.hdf5 import load_dataset, write_dataset
from asm_envs.errors import AsmEnvsError
from asm_envs.safe_io import array_sha256
from asm_envs.skills import SkillMemory, load_default_skill

N_FLIPS = 40
#: A hang guard, not a speed target: a loader answers a hostile file in 20-50 ms (and the
#: env refuses a crafted skill in about 20 ms), so 5 s is a margin of at least 100x that
#: only a blocked read or a runaway loop can exceed on a loaded machine.
TIME_LIMIT_S = 5.0
HANG_GUARD = f"a hang guard of {TIME_LIMIT_S} s, at least 100x the normal time"
MARKER_NAME = "pwned"


class _Evil:
    """Unpickling this would create the marker file: the proof that code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


# ------------------------------------------------------------------------- harness
def _run_case(load: Callable[[Path], Any], path: Path, reference: str,
              fingerprint: Callable[[Any], str]) -> str:
    """``"loaded"`` (with the original data) or ``"rejected"``; fails on anything else."""
    result: dict[str, Any] = {}

    def target() -> None:
        try:
            result["value"] = fingerprint(load(path))
        except AsmEnvsError as exc:
            result["error"] = exc
        except BaseException as exc:  # noqa: BLE001 - reported as the failure below
            result["bad"] = exc

    t0 = time.monotonic()
    worker = threading.Thread(target=target, daemon=True)  # a blocked read cannot hang us
    worker.start()
    worker.join(TIME_LIMIT_S)
    elapsed = time.monotonic() - t0
    assert not worker.is_alive(), f"{path.name}: the loader blocked ({HANG_GUARD})"
    assert elapsed < TIME_LIMIT_S, f"{path.name}: took {elapsed:.1f} s ({HANG_GUARD})"
    if "bad" in result:
        exc = result["bad"]
        raise AssertionError(f"{path.name}: {type(exc).__name__} instead of AsmEnvsError: "
                             f"{exc}") from exc
    if "value" in result:
        assert result["value"] == reference, f"{path.name}: loaded changed data silently"
        return "loaded"
    assert str(path) in str(result["error"]) or path.name in str(result["error"]), (
        f"the error does not name the file: {result['error']}")
    return "rejected"


def _flips(data: bytes, rng: np.random.Generator, n: int) -> list[bytes]:
    out = []
    for pos in rng.choice(len(data), size=min(n, len(data)), replace=False):
        b = bytearray(data)
        b[int(pos)] ^= int(rng.integers(1, 256))
        out.append(bytes(b))
    return out


def _hostile_files(tmp: Path, good: Path, rng: np.random.Generator) -> list[Path]:
    """Byte flips, truncations, empty, directory, FIFO, symlink loop, pickle payload."""
    data = good.read_bytes()
    cases = []
    for i, blob in enumerate(_flips(data, rng, N_FLIPS)):
        p = tmp / f"flip{i:02d}{good.suffix}"
        p.write_bytes(blob)
        cases.append(p)
    for frac in (0.0, 0.01, 0.25, 0.5, 0.9, 0.999):
        p = tmp / f"cut{int(frac * 1000):03d}{good.suffix}"
        p.write_bytes(data[: int(frac * len(data))])
        cases.append(p)
    d = tmp / f"a_directory{good.suffix}"
    d.mkdir()
    fifo = tmp / f"fifo{good.suffix}"
    os.mkfifo(fifo)
    loop = tmp / f"loop{good.suffix}"
    os.symlink(loop, loop)
    evil = tmp / f"pickle{good.suffix}"
    evil.write_bytes(pickle.dumps(_Evil(tmp / MARKER_NAME)))
    return [*cases, d, fifo, loop, evil]


def _check_all(tmp: Path, load: Callable[[Path], Any], fingerprint: Callable[[Any], str],
               good: Path, extra: list[Path]) -> dict[str, int]:
    reference = fingerprint(load(good))
    counts = {"loaded": 0, "rejected": 0}
    rng = np.random.default_rng(20261215)
    for path in [*_hostile_files(tmp, good, rng), *extra]:
        counts[_run_case(load, path, reference, fingerprint)] += 1
    assert not (tmp / MARKER_NAME).exists(), "a loader ran code from a pickle payload"
    return counts


def _patch_zip_sizes(src: Path, dst: Path, declared: int = 0x7FFFFFF0) -> Path:
    """A copy of a zip archive whose central directory declares a huge first entry."""
    b = bytearray(src.read_bytes())
    cd = b.find(b"PK\x01\x02")
    struct.pack_into("<I", b, cd + 24, declared)  # uncompressed size of the first entry
    dst.write_bytes(bytes(b))
    return dst


# ------------------------------------------------------------------------ datasets
def _dataset_print(ds: Any) -> str:
    parts = [json.dumps(ds.metadata, sort_keys=True)]
    for d in ds.demos:
        parts.append(repr((d.demo_id, d.roll_deg, d.trial, d.setting_index, d.seed)))
        parts += [array_sha256(d.raw[k]) for k in sorted(d.raw)]
        for i in sorted(d.primitives):
            pp = d.primitives[i]
            parts += [array_sha256(getattr(pp, k)) for k in ("t", "p", "u", "dS", "C_target")]
    return "|".join(parts)


def _edited_h5(src: Path, dst: Path, edit: Callable[[h5py.File], None]) -> Path:
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        edit(f)
    return dst


def test_dataset_loader(tmp_path):
    good = tmp_path / "good.h5"
    rng = np.random.default_rng(0)
    write_dataset(good, [make_demo_record(rng, 2.5, 0, 0), make_demo_record(rng, 5.0, 1, 0)],
                  {"settings_deg": [2.5, 5.0], "seed": 0})
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.zeros((90, 7))
    raw = "/demos/s0_t00/raw"

    def relink(name: str, link: Any) -> Callable[[h5py.File], None]:
        def edit(f: h5py.File) -> None:
            del f[f"{raw}/{name}"]
            f[f"{raw}/{name}"] = link
        return edit

    def replace(name: str, value: Any) -> Callable[[h5py.File], None]:
        def edit(f: h5py.File) -> None:
            del f[f"{raw}/{name}"]
            f[f"{raw}/{name}"] = value
        return edit

    def set_attr(where: str, key: str, value: Any) -> Callable[[h5py.File], None]:
        def edit(f: h5py.File) -> None:
            f[where].attrs[key] = value
        return edit

    def huge(f: h5py.File) -> None:
        del f[f"{raw}/t_pose"]
        f[raw].create_dataset("t_pose", shape=(2**36,), dtype="f8")  # 512 GiB, unallocated

    edits = {
        "missing_field": lambda f: f.__delitem__(f"{raw}/pose"),
        "external_link": relink("pose", h5py.ExternalLink(str(other), "/x")),
        "soft_link_loop": relink("pose", h5py.SoftLink(f"{raw}/pose")),
        "tactile_10_columns": replace("tactile", np.zeros((30, 10), dtype=np.int32)),
        "pose_nan": replace("pose", np.full((90, 7), np.nan)),
        "pose_string": replace("pose", np.array(["abc"] * 90, dtype="S3")),
        "segments_reversed": replace("segments", np.array([5, 3, 1, 0])),
        "huge_declared": huge,
        "roll_nan": set_attr("/demos/s0_t00", "roll_deg", np.nan),
        "trial_float": set_attr("/demos/s0_t00", "trial", 2.5),
        "version_abc": set_attr("/", "format_version", "abc"),
        "meta_list": set_attr("/", "metadata", json.dumps([1, 2])),
        "meta_not_json": set_attr("/", "metadata", "{not json"),
        "attr_edit": set_attr("/demos/s0_t00", "seed", 12345),
    }
    extra = [_edited_h5(good, tmp_path / f"edit_{k}.h5", e) for k, e in edits.items()]
    counts = _check_all(tmp_path, load_dataset, _dataset_print, good, extra)
    for name in edits:
        assert _run_case(load_dataset, tmp_path / f"edit_{name}.h5", "",
                         _dataset_print) == "rejected", name
    assert counts["rejected"] > counts["loaded"]


# --------------------------------------------------------------------------- skills
def _skill_print(skill: Any) -> str:
    return skill.digest() + json.dumps(skill.metadata, sort_keys=True) + repr(
        (skill.dt, skill.tactile_dt))


def _resaved(good: Path, dst: Path, *, sign: bool = True, **changes: Any) -> Path:
    with np.load(good) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update({k: np.asarray(v) for k, v in changes.items()})
    if sign:
        arrays["checksums_json"] = np.array(json.dumps(
            {k: array_sha256(v) for k, v in arrays.items() if k != "checksums_json"}))
    np.savez(dst, **arrays)
    return dst


def test_skill_loader(tmp_path):
    good = tmp_path / "good.npz"
    load_default_skill().save(good)
    t = tmp_path
    with open(t / "object_array.npz", "wb") as f:
        np.savez(f, format=np.array("asm_envs.skill_memory"),
                 x=np.array([_Evil(t / MARKER_NAME)], dtype=object))
    header = np.lib.format.header_data_from_array_1_0(np.zeros(3))
    header["shape"] = (10**12,)
    with zipfile.ZipFile(t / "huge_header.npz", "w") as zf, zf.open("x.npy", "w") as fh:
        np.lib.format.write_array_header_1_0(fh, header)
        fh.write(np.zeros(3).tobytes())
    extra = [
        _resaved(good, t / "n_steps_3e9.npz", p3_n_steps=np.array(3 * 10**9)),
        _resaved(good, t / "dt_zero.npz", dt=np.array(0.0)),
        _resaved(good, t / "unsigned_edit.npz", sign=False, p2_pos_goal=np.zeros(3)),
        _resaved(good, t / "weights_nan.npz",
                 p2_quat_weights=np.full((25, 3), np.nan)),
        _resaved(good, t / "meta_list.npz", metadata_json=np.array("[1, 2]")),
        _patch_zip_sizes(good, t / "huge_entry.npz"),
        t / "object_array.npz",
        t / "huge_header.npz",
    ]
    counts = _check_all(tmp_path, SkillMemory.load, _skill_print, good, extra)
    for path in extra:
        assert _run_case(SkillMemory.load, path, "", _skill_print) == "rejected", path.name
    assert counts["rejected"] > counts["loaded"]


def test_a_crafted_skill_cannot_exhaust_memory_through_the_env(tmp_path):
    """Failure 1: p3_n_steps = 3e9 once grew gym.make(..., skill=x.npz) to 22.9 GB."""
    import gymnasium as gym

    good = tmp_path / "good.npz"
    load_default_skill().save(good)
    bad = _resaved(good, tmp_path / "x.npz", p3_n_steps=np.array(3 * 10**9))
    t0 = time.monotonic()
    with pytest.raises(AsmEnvsError, match=r"x\.npz: p3_n_steps: is out of range"):
        gym.make("asm_envs/TiltBoardScrapingPrim3-v2", skill=str(bad))
    elapsed = time.monotonic() - t0
    assert elapsed < TIME_LIMIT_S, f"the bad skill was refused after {elapsed:.1f} s " \
        f"({HANG_GUARD}: it must be refused before any simulation)"


# ---------------------------------------------------------------------- model files
def _model_print(model: Any) -> str:
    rng = np.random.default_rng(3)
    n_in = model.n_inputs
    dS, p = rng.normal(size=(16, n_in)), np.linspace(1.0, 0.0, 16)
    return array_sha256(model.predict(dS, p, -p)) + repr(sorted(model.config))


def _resigned_pt(good: Path, dst: Path, edit: Callable[[dict], None]) -> Path:
    import feedback_models.io as fio

    payload = torch.load(good, weights_only=True)
    edit(payload)
    payload["checksums"], payload["header_sha256"] = fio._signature(payload)
    torch.save(payload, dst)
    return dst


def _load_model(path: Path) -> Any:
    from feedback_models import load_model

    return load_model(path)


def test_model_loader(tmp_path, fitted_model):
    good = tmp_path / "good.pt"
    fitted_model(seed=0).save(good)
    t = tmp_path
    torch.save({"format": "asm_envs.feedback_models", "format_version": 2,
                "x": _Evil(t / MARKER_NAME)}, t / "torch_pickle.pt")

    def normalizer(key: str, value: float) -> Callable[[dict], None]:
        def edit(payload: dict) -> None:
            payload["normalizer"][key] = torch.full_like(payload["normalizer"][key], value)
        return edit

    def nan_weights(payload: dict) -> None:
        key = sorted(payload["state"])[0]
        payload["state"][key] = torch.full_like(payload["state"][key], float("nan"))

    extra = [
        _resigned_pt(good, t / "nan_weights.pt", nan_weights),
        _resigned_pt(good, t / "x_std_zero.pt", normalizer("x_std", 0.0)),
        _resigned_pt(good, t / "c_scale_nan.pt", normalizer("c_scale", float("nan"))),
        _resigned_pt(good, t / "dims_huge.pt",
                     lambda p: p["dims"].update(n_inputs=10**9)),
        _patch_zip_sizes(good, t / "huge_entry.pt"),
        t / "torch_pickle.pt",
    ]
    counts = _check_all(tmp_path, _load_model, _model_print, good, extra)
    for path in extra:
        assert _run_case(_load_model, path, "", _model_print) == "rejected", path.name
    assert counts["rejected"] > counts["loaded"]


# ------------------------------------------------------------------- policy bundles
def _bundle_print(models: dict) -> str:
    return "|".join(f"{k}:{_model_print(m)}" for k, m in sorted(models.items()))


def _load_bundle(path: Path) -> dict:
    from feedback_models.policy import CouplingPolicy

    return CouplingPolicy.load_models(path)


def _bundle_variants(tmp: Path, good: Path) -> list[Path]:
    """Bundles whose index or files are hostile."""
    index = json.loads((good / "policy.json").read_text())
    name2 = index["models"]["2"]["file"]
    out = []

    def variant(tag: str, models: dict | None = None, raw: bytes | None = None) -> None:
        d = tmp / f"bundle_{tag}"
        shutil.copytree(good, d)
        if raw is not None:
            (d / "policy.json").write_bytes(raw)
        else:
            doc = dict(index, models=dict(index["models"], **(models or {})))
            (d / "policy.json").write_text(json.dumps(doc))
        out.append(d)

    variant("dotdot", {"2": {"file": f"../{name2}", "sha256": "0" * 64}})
    variant("absolute", {"2": {"file": "/etc/passwd", "sha256": "0" * 64}})
    variant("torn", {"3": index["models"]["2"] | {"file": index["models"]["3"]["file"]}})
    variant("missing", {"2": {"file": "prim2-0000000000000000.pt", "sha256": "0" * 64}})
    variant("pickle", raw=pickle.dumps(_Evil(tmp / MARKER_NAME)))
    variant("not_json", raw=b"{\"format\": ")
    variant("list", raw=b"[1, 2, 3]")
    variant("version_abc", raw=json.dumps(dict(index, version="abc")).encode())
    link = tmp / "bundle_symlink_out"
    shutil.copytree(good, link)
    (link / name2).unlink()
    os.symlink(good / name2, link / name2)  # same bytes, but outside the bundle
    out.append(link)
    return out


def test_bundle_loader(tmp_path, fitted_model):
    import gymnasium as gym

    from feedback_models.policy import CouplingPolicy

    env = gym.make("asm_envs/TiltBoardScraping-v2")
    good = tmp_path / "good_bundle"
    CouplingPolicy({2: fitted_model(seed=0), 3: fitted_model(seed=1)}, env).save(good)
    env.close()
    reference = _bundle_print(_load_bundle(good))
    rng = np.random.default_rng(7)
    for path in _bundle_variants(tmp_path, good):
        assert _run_case(_load_bundle, path, reference, _bundle_print) == "rejected", path
    # byte flips of the index and of one model file, through the whole bundle loader
    for target in ("policy.json", json.loads((good / "policy.json").read_text())
                   ["models"]["3"]["file"]):
        data = (good / target).read_bytes()
        for i, blob in enumerate(_flips(data, rng, 12)):
            d = tmp_path / f"flipped_{Path(target).stem}_{i}"
            shutil.copytree(good, d)
            (d / target).write_bytes(blob)
            _run_case(_load_bundle, d, reference, _bundle_print)
    assert not (tmp_path / MARKER_NAME).exists()


# -------------------------------------------------------------------- the real trial
def _trial_print(trial: Any) -> str:
    parts = [array_sha256(trial.offset)]
    for p in trial.primitives:
        parts += [array_sha256(np.asarray(getattr(p, k))) for k in
                  ("tactile", "quaternion", "angular_velocity", "position", "update_rows")]
    return "|".join(parts)


def test_real_trial_loader(tmp_path):
    good = tmp_path / "trial.npz"
    shutil.copy(DEFAULT_TRIAL_PATH, good)

    def load(path: Path) -> Any:
        return _load_real_trial(path, sha256=DEFAULT_TRIAL_SHA256)

    extra = [_patch_zip_sizes(good, tmp_path / "huge_entry.npz")]
    counts = _check_all(tmp_path, load, _trial_print, good, extra)
    assert counts["rejected"] > counts["loaded"]
    assert _run_case(load, extra[0], "", _trial_print) == "rejected"
