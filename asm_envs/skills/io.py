"""Skill files: a small versioned ``.npz`` (``allow_pickle=False``), written atomically.

Layout (format ``asm_envs.skill_memory``, version 1): scalar arrays ``format``,
``version``, ``dt``, ``tactile_dt``, ``n_basis``, ``alpha``, ``alpha_u``,
``width_scale``, ``metadata_json``; per primitive ``i`` in 1..3 the arrays
``p{i}_n_steps``, ``p{i}_pos_{weights,y0,goal}``, ``p{i}_quat_{weights,Q0,goal}``
and, once expected traces are fitted, ``p{i}_sensor_{weights,y0,goal,g0}``.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from asm_envs.atomic import atomic_path
from asm_envs.constants import N_TACTILE_CHANNELS
from asm_envs.dmp import DMP, CanonicalSystem, QuaternionDMP
from asm_envs.skills.memory import N_PRIMITIVES, PrimitiveSkill, SkillMemory

__all__ = ["FORMAT", "FORMAT_VERSION", "content_digest", "load_skill", "save_skill",
           "skill_to_arrays"]

FORMAT = "asm_envs.skill_memory"
FORMAT_VERSION = 1


def skill_to_arrays(skill: SkillMemory) -> dict[str, np.ndarray]:
    """All the content of a skill as named float64 / int64 / str arrays."""
    p0 = skill.primitives[0]
    cs = p0.canonical
    out: dict[str, np.ndarray] = {
        "format": np.array(FORMAT),
        "version": np.array(FORMAT_VERSION, dtype=np.int64),
        "dt": np.array(skill.dt),
        "tactile_dt": np.array(skill.tactile_dt),
        "n_basis": np.array(cs.n_basis, dtype=np.int64),
        "alpha": np.array(p0.pos.alpha),
        "alpha_u": np.array(cs.alpha_u),
        "width_scale": np.array(cs.width_scale),
        "metadata_json": np.array(json.dumps(skill.metadata, sort_keys=True)),
    }
    for i, prim in enumerate(skill.primitives, start=1):
        out[f"p{i}_n_steps"] = np.array(prim.n_steps, dtype=np.int64)
        out[f"p{i}_pos_weights"] = np.asarray(prim.pos.weights, dtype=np.float64)
        out[f"p{i}_pos_y0"] = np.asarray(prim.pos.y0, dtype=np.float64)
        out[f"p{i}_pos_goal"] = np.asarray(prim.pos.goal, dtype=np.float64)
        out[f"p{i}_quat_weights"] = np.asarray(prim.quat.weights, dtype=np.float64)
        out[f"p{i}_quat_Q0"] = np.asarray(prim.quat.Q0, dtype=np.float64)
        out[f"p{i}_quat_goal"] = np.asarray(prim.quat.goal, dtype=np.float64)
        if prim.sensor is not None:
            out[f"p{i}_sensor_weights"] = np.asarray(prim.sensor.weights, dtype=np.float64)
            out[f"p{i}_sensor_y0"] = np.asarray(prim.sensor.y0, dtype=np.float64)
            out[f"p{i}_sensor_goal"] = np.asarray(prim.sensor.goal, dtype=np.float64)
            out[f"p{i}_sensor_g0"] = np.asarray(prim.sensor_g0, dtype=np.float64)
    return out


def content_digest(arrays: dict[str, np.ndarray]) -> str:
    """sha256 over the sorted (name, dtype, shape, bytes) of every array.

    Independent of the zip container (whose entries carry time stamps), so the
    digest of a skill equals the digest of the file it was saved to.
    """
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype.str).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_skill(skill: SkillMemory, path: str | os.PathLike) -> None:
    """Write ``skill`` to ``path`` (an ``.npz``), atomically (temp file + ``os.replace``)."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **skill_to_arrays(skill))


def _scalar(arrays: dict, name: str, path: Path):
    try:
        return arrays[name][()]
    except KeyError:
        raise ValueError(f"skill file {str(path)!r} lacks {name!r}; is it a skill file?") from None


def load_skill(path: str | os.PathLike) -> SkillMemory:
    """Read a skill file written by :func:`save_skill`.

    Raises
    ------
    ValueError
        If the file is not a skill file, has an unknown format version, or is
        inconsistent; the message names the file.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, zipfile.BadZipFile, ValueError) as exc:
        raise ValueError(f"skill file {str(path)!r} cannot be read as .npz: {exc}") from exc
    fmt = str(_scalar(arrays, "format", path))
    if fmt != FORMAT:
        raise ValueError(f"skill file {str(path)!r} has format {fmt!r}; allowed: {FORMAT!r}")
    version = int(_scalar(arrays, "version", path))
    if version != FORMAT_VERSION:
        raise ValueError(f"skill file {str(path)!r} has version {version}; allowed: "
                         f"{FORMAT_VERSION} (upgrade asm_envs or regenerate the file with "
                         "scripts/fit_skill.py)")
    try:
        dt = float(arrays["dt"])
        tactile_dt = float(arrays["tactile_dt"])
        alpha = float(arrays["alpha"])
        cs = CanonicalSystem(n_basis=int(arrays["n_basis"]), alpha_u=float(arrays["alpha_u"]),
                             width_scale=float(arrays["width_scale"]))
        metadata = json.loads(str(arrays["metadata_json"]))
        prims = []
        for i in range(1, N_PRIMITIVES + 1):
            n = int(arrays[f"p{i}_n_steps"])
            tau = n * dt
            pos = DMP(3, alpha=alpha, canonical=cs)
            _set(pos, arrays[f"p{i}_pos_weights"], arrays[f"p{i}_pos_y0"],
                 arrays[f"p{i}_pos_goal"], tau, dt, (cs.n_basis, 3), 3)
            quat = QuaternionDMP(alpha=alpha, canonical=cs)
            quat.weights = _shaped(arrays[f"p{i}_quat_weights"], (cs.n_basis, 3))
            quat.Q0 = _shaped(arrays[f"p{i}_quat_Q0"], (4,))
            quat.goal = _shaped(arrays[f"p{i}_quat_goal"], (4,))
            quat.tau, quat.dt, quat.fitted = tau, dt, True
            sensor = sensor_g0 = None
            if f"p{i}_sensor_weights" in arrays:
                sensor = DMP(N_TACTILE_CHANNELS, alpha=alpha, canonical=cs)
                _set(sensor, arrays[f"p{i}_sensor_weights"], arrays[f"p{i}_sensor_y0"],
                     arrays[f"p{i}_sensor_goal"], tau, tactile_dt, (cs.n_basis, N_TACTILE_CHANNELS),
                     N_TACTILE_CHANNELS)
                sensor_g0 = _shaped(arrays[f"p{i}_sensor_g0"], (N_TACTILE_CHANNELS,))
            prims.append(PrimitiveSkill(pos=pos, quat=quat, sensor=sensor, n_steps=n,
                                        sensor_g0=sensor_g0))
        return SkillMemory(prims, dt, tactile_dt, metadata)
    except (KeyError, ValueError) as exc:
        raise ValueError(f"skill file {str(path)!r} is inconsistent: {exc}") from exc


def _shaped(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"array of shape {a.shape}; expected finite {shape}")
    return a.copy()


def _set(dmp: DMP, w, y0, goal, tau: float, dt: float, wshape, d: int) -> None:
    dmp.weights = _shaped(w, wshape)
    dmp.y0 = _shaped(y0, (d,))
    dmp.goal = _shaped(goal, (d,))
    dmp.tau, dmp.dt, dmp.fitted = tau, dt, True
