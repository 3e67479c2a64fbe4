"""Atomic file writes: write to a temp file beside the target, then ``os.replace``.

A reader (or a resumed run) therefore sees either the old file or the complete new one,
never a half-written file, even when the writer is killed.

A killed writer leaves its temp file behind. Temp names carry the writer's pid
(``.NAME.<pid>.<random>SUFFIX``), and the next write to the same target removes the
temps of writers that are no longer running (:func:`remove_stale_temps`).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np


@contextmanager
def atomic_path(path: str | os.PathLike, *, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temp path to write; on success it replaces ``path``, on error it is removed.

    Parameters
    ----------
    path : path-like
        The final file. Its directory is created if missing.
    suffix : str
        Suffix of the temp file (some writers pick the format from it, e.g. ``".png"``).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(target, suffix=suffix)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.{os.getpid()}.",
                               suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file private; give it the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def remove_stale_temps(target: str | os.PathLike, *, suffix: str = ".tmp") -> list[Path]:
    """Delete the temp files of killed writers of ``target``; return what was removed.

    Only files named ``.NAME.<pid>.*SUFFIX`` beside ``target`` whose pid is not a running
    process are removed, so a concurrent live writer's temp file is never touched.
    """
    target = Path(target)
    removed: list[Path] = []
    prefix = f".{target.name}."
    if not target.parent.is_dir():
        return removed
    for entry in target.parent.iterdir():
        name = entry.name
        if not (name.startswith(prefix) and name.endswith(suffix)):
            continue
        pid_text = name[len(prefix):].split(".", 1)[0]
        if not pid_text.isdigit() or _alive(int(pid_text)):
            continue
        try:
            entry.unlink()
            removed.append(entry)
        except FileNotFoundError:  # another writer cleaned it first
            pass
    return removed


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def atomic_write_json(path: str | os.PathLike, obj: Any, *, indent: int = 2,
                      allow_nan: bool = True) -> None:
    """Write ``obj`` as JSON (with a trailing newline) to ``path`` atomically.

    ``allow_nan=False`` rejects NaN/inf (strict JSON) with a ``ValueError`` before any
    file is touched.
    """
    atomic_write_text(path, json.dumps(obj, indent=indent, allow_nan=allow_nan) + "\n")


def atomic_write_npz(path: str | os.PathLike, arrays: Mapping[str, np.ndarray]) -> None:
    """Write ``arrays`` as an uncompressed ``.npz`` to ``path`` atomically.

    Object arrays are refused (``allow_pickle=False``), so the file can always be read back
    by :func:`asm_envs.safe_io.read_npz`, which never unpickles.

    Raises
    ------
    ValueError
        If an array holds Python objects (nothing is written then).
    """
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, allow_pickle=False, **arrays)


__all__ = ["atomic_path", "atomic_write_json", "atomic_write_npz", "atomic_write_text",
           "remove_stale_temps"]
