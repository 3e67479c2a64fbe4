"""Skill files: a small versioned ``.npz`` (``allow_pickle=False``), written atomically.

This module is the file-format layer under :class:`~asm_envs.skills.SkillMemory`: it
reads and writes *named arrays* and knows nothing of the skill classes, which turn
themselves into arrays and back (:meth:`SkillMemory.to_arrays`,
:meth:`SkillMemory.from_arrays`; :meth:`SkillMemory.save` / :meth:`SkillMemory.load`
go through here).

Layout (format ``asm_envs.skill_memory``, version 2): scalar arrays ``format``,
``version``, ``dt``, ``tactile_dt``, ``n_basis``, ``alpha``, ``alpha_u``,
``width_scale``, ``metadata_json``; per primitive ``i`` in 1..3 the arrays
``p{i}_n_steps``, ``p{i}_pos_{weights,y0,goal}``, ``p{i}_quat_{weights,Q0,goal}``
and, once expected traces are fitted, ``p{i}_sensor_{weights,y0,goal,g0}``; and
``checksums_json``: the SHA-256 of every other array (:func:`asm_envs.safe_io.array_sha256`),
checked on load. Version 1 (no checksums) is still read, with a warning.

Every field is validated before use, against ranges that bound what a file can make the
reader allocate: a primitive has at most :data:`MAX_PRIMITIVE_STEPS` control steps, the
canonical system at most :data:`MAX_BASIS` kernels.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import warnings
from pathlib import Path

import numpy as np

from asm_envs.atomic import atomic_path
from asm_envs.constants import N_TACTILE_CHANNELS
from asm_envs.errors import DataError
from asm_envs.safe_io import array_sha256, read_npz, verify_checksums
from asm_envs.skills.plan import N_PRIMITIVES

__all__ = ["FORMAT", "FORMAT_VERSION", "MAX_BASIS", "MAX_PRIMITIVE_STEPS", "content_digest",
           "read_skill_file", "write_skill_file"]

FORMAT = "asm_envs.skill_memory"
FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)
#: Longest primitive a skill file may declare [control steps]: 10 min at 300 Hz. The env
#: sizes per-step tables from it, so it is bounded before anything is allocated.
MAX_PRIMITIVE_STEPS = 180_000
#: Most kernels of the canonical system (the paper uses 25).
MAX_BASIS = 1000
_CHECKSUMS = "checksums_json"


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


def write_skill_file(path: str | os.PathLike, content: dict[str, np.ndarray]) -> None:
    """Write a skill's named arrays to ``path`` (an ``.npz``), atomically.

    Parameters
    ----------
    path : path-like
        Destination; written through a temp file and ``os.replace``.
    content : dict of str to ndarray
        The skill's arrays (:meth:`SkillMemory.to_arrays`), without ``format`` and
        ``version``, which this function adds, and the checksums, which it computes.
    """
    arrays: dict[str, np.ndarray] = {
        "format": np.array(FORMAT),
        "version": np.array(FORMAT_VERSION, dtype=np.int64),
        **content,
    }
    arrays[_CHECKSUMS] = np.array(json.dumps(
        {k: array_sha256(v) for k, v in arrays.items()}, sort_keys=True))
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        # numpy's stub types **kwds against its keyword-only allow_pickle flag
        np.savez(f, **arrays)  # type: ignore[arg-type]


class _Fields:
    """Typed, validated access to the arrays of one skill file."""

    def __init__(self, path: Path, arrays: dict[str, np.ndarray]) -> None:
        self.path = path
        self.arrays = arrays

    def get(self, name: str) -> np.ndarray:
        if name not in self.arrays:
            raise DataError(self.path, "is missing; is this a skill file?", field=name)
        return self.arrays[name]

    def text(self, name: str) -> str:
        a = self.get(name)
        if a.shape != () or a.dtype.kind != "U":
            raise DataError(self.path, f"is a {a.dtype} array of shape {a.shape}; expected "
                                       "a string", field=name)
        return str(a[()])

    def integer(self, name: str, low: int, high: int) -> int:
        a = self.get(name)
        if a.shape != () or a.dtype.kind not in "iu":
            raise DataError(self.path, f"is a {a.dtype} array of shape {a.shape}; expected "
                                       "an integer", field=name)
        v = int(a[()])
        if not low <= v <= high:
            raise DataError(self.path, f"is out of range; allowed [{low}, {high}]",
                            field=name, value=v)
        return v

    def number(self, name: str, low: float, high: float, *, low_open: bool = True) -> float:
        a = self.get(name)
        if a.shape != () or a.dtype.kind not in "fiu":
            raise DataError(self.path, f"is a {a.dtype} array of shape {a.shape}; expected "
                                       "a number", field=name)
        v = float(a[()])
        if not (math.isfinite(v) and (v > low if low_open else v >= low) and v <= high):
            raise DataError(self.path, f"is out of range; allowed {'(' if low_open else '['}"
                                       f"{low}, {high}]", field=name, value=v)
        return v

    def matrix(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        a = self.get(name)
        if a.dtype.kind != "f" or a.shape != shape:
            raise DataError(self.path, f"is a {a.dtype} array of shape {a.shape}; expected "
                                       f"float {shape}", field=name)
        if not np.all(np.isfinite(a)):
            raise DataError(self.path, "holds NaN or inf; expected finite values", field=name)
        return np.array(a, dtype=np.float64)

    def quaternion(self, name: str) -> np.ndarray:
        q = self.matrix(name, (4,))
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
            raise DataError(self.path, "is not a unit quaternion", field=name,
                            value=float(np.linalg.norm(q)))
        return q


def read_skill_file(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a skill file written by :func:`write_skill_file`, validating every field.

    Returns
    -------
    dict of str to ndarray
        The content arrays (the layout in the module docstring, without ``format``,
        ``version`` and the checksums), each checked for its dtype, shape, range and
        finiteness; ``metadata_json`` holds a JSON object. Scalars are 0-d arrays,
        matrices float64 copies.

    Raises
    ------
    DataError
        If the file is not a regular ``.npz`` skill file, is damaged (checksum), has an
        unknown format version, or holds a field of the wrong type, shape or range; the
        message names the file and the field. (A ``ValueError`` subclass.)

    Warns
    -----
    UserWarning
        For a version-1 file, which has no checksums.
    """
    path = Path(path)
    z = _Fields(path, read_npz(path))
    fmt = z.text("format")
    if fmt != FORMAT:
        raise DataError(path, f"is not {FORMAT!r}", field="format", value=fmt)
    version = z.integer("version", 0, 2**31)
    if version not in READABLE_VERSIONS:
        raise DataError(path, f"is not supported; this asm_envs reads versions "
                              f"{READABLE_VERSIONS} (regenerate the file with "
                              "asm-envs fit-skill)", field="version", value=version)
    if version >= 2:
        try:
            checksums = json.loads(z.text(_CHECKSUMS))
        except json.JSONDecodeError as exc:
            raise DataError(path, f"is not valid JSON: {exc}", field=_CHECKSUMS) from None
        verify_checksums(path, {k: v for k, v in z.arrays.items() if k != _CHECKSUMS},
                         checksums)
    else:
        # stacklevel 3: the caller of SkillMemory.load
        warnings.warn(f"{path}: skill file version 1 carries no checksums, so damage cannot "
                      "be detected; re-save it (SkillMemory.save) to upgrade", UserWarning,
                      stacklevel=3)
    out: dict[str, np.ndarray] = {}
    dt = z.number("dt", 0.0, 0.1)
    tactile_dt = z.number("tactile_dt", 0.0, 1.0)
    ratio = tactile_dt / dt
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise DataError(path, f"must be a whole multiple of dt={dt}", field="tactile_dt",
                        value=tactile_dt)
    out["dt"], out["tactile_dt"] = np.array(dt), np.array(tactile_dt)
    out["alpha"] = np.array(z.number("alpha", 0.0, 1e4))
    n_basis = z.integer("n_basis", 2, MAX_BASIS)
    out["n_basis"] = np.array(n_basis, dtype=np.int64)
    out["alpha_u"] = np.array(z.number("alpha_u", 0.0, 1e4))
    out["width_scale"] = np.array(z.number("width_scale", 0.0, 1e3))
    text = z.text("metadata_json")
    try:
        metadata = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(path, f"is not valid JSON: {exc}", field="metadata_json") from None
    if not isinstance(metadata, dict):
        raise DataError(path, f"is a JSON {type(metadata).__name__}; expected an object",
                        field="metadata_json")
    out["metadata_json"] = np.array(text)
    for i in range(1, N_PRIMITIVES + 1):
        out[f"p{i}_n_steps"] = np.array(z.integer(f"p{i}_n_steps", 2, MAX_PRIMITIVE_STEPS),
                                        dtype=np.int64)
        for name, shape in (("pos_weights", (n_basis, 3)), ("pos_y0", (3,)),
                            ("pos_goal", (3,)), ("quat_weights", (n_basis, 3))):
            out[f"p{i}_{name}"] = z.matrix(f"p{i}_{name}", shape)
        out[f"p{i}_quat_Q0"] = z.quaternion(f"p{i}_quat_Q0")
        out[f"p{i}_quat_goal"] = z.quaternion(f"p{i}_quat_goal")
        if f"p{i}_sensor_weights" in z.arrays:
            for name, shape in (("sensor_weights", (n_basis, N_TACTILE_CHANNELS)),
                                ("sensor_y0", (N_TACTILE_CHANNELS,)),
                                ("sensor_goal", (N_TACTILE_CHANNELS,)),
                                ("sensor_g0", (N_TACTILE_CHANNELS,))):
                out[f"p{i}_{name}"] = z.matrix(f"p{i}_{name}", shape)
    return out
