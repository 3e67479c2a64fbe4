"""Reading files that may be hostile: regular files only, bounded sizes, checksums.

Every loader of the package (datasets, skills, model files, policy bundles, the real
trial) opens its input through these helpers, so the same rules hold everywhere:

- only regular files are opened: a directory, a FIFO, a device or a symlink loop is a
  :class:`~asm_envs.errors.DataError` *before* anything is opened (so a FIFO cannot block
  the reader);
- a file cannot make the reader allocate more than its own size justifies (an ``.npz``
  entry that declares more bytes than the archive holds is refused before it is read);
- nothing is unpickled (``allow_pickle=False`` throughout);
- arrays carry SHA-256 checksums (:func:`array_sha256`), checked on load.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.errors import DataError

__all__ = ["MAX_JSON_BYTES", "array_sha256", "check_regular_file", "check_zip_sizes",
           "file_sha256", "read_json_file", "read_npz", "verify_checksums"]

#: Largest JSON side file (a bundle manifest, a config) read [bytes]; ours are < 10 kB.
MAX_JSON_BYTES = 16 * 2**20


def check_regular_file(path: str | os.PathLike[str]) -> Path:
    """``path`` as a :class:`Path`, if it names an existing regular file (after symlinks).

    Raises
    ------
    DataError
        If it does not exist, is a directory, a FIFO, a socket or a device, or is a
        symlink loop. Nothing is opened, so none of these can block.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise DataError(p, "no such file") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise DataError(p, "is a symlink loop") from None
        raise DataError(p, f"cannot be examined: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise DataError(p, "is a directory; expected a file")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "a device")
        raise DataError(p, f"is {kind}; expected a regular file")
    return p


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of a regular file's bytes."""
    p = check_regular_file(path)
    h = hashlib.sha256()
    with open(p, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


#: Largest expansion a deflated zip entry may declare (numeric arrays compress ~2-5x).
MAX_DEFLATE_RATIO = 64


def check_zip_sizes(path: str | os.PathLike[str]) -> Path:
    """Refuse a zip container (``.npz``, ``torch.save`` files) whose entries declare more
    bytes than the archive can justify: a stored entry no more than its stored bytes, a
    deflated one no more than :data:`MAX_DEFLATE_RATIO` times them.

    Raises
    ------
    DataError
        If the file is not a regular file, not a zip archive, or declares too much.
    """
    p = check_regular_file(path)
    try:
        with zipfile.ZipFile(p) as zf:
            infos = zf.infolist()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
        raise DataError(p, f"is not a readable zip archive: {exc}{_pickle_hint(p)}") from None
    for info in infos:
        ratio = 1 if info.compress_type == zipfile.ZIP_STORED else MAX_DEFLATE_RATIO
        if info.file_size > ratio * info.compress_size + 4096:
            raise DataError(p, f"declares {info.file_size} bytes from {info.compress_size} "
                               "stored; refusing to allocate them", field=info.filename)
    return p


#: First bytes of a pickle of protocol 2 or later (PROTO opcode then the protocol number).
_PICKLE_MAGIC = tuple(bytes([0x80, k]) for k in range(2, 6))


def _pickle_hint(path: Path) -> str:
    """``"; it is a pickle, ..."`` if the file starts like a pickle, else ``""``.

    A file that should be a zip but is a pickle is most likely an older writer's format
    (``pickle.dump``); the message says so, and that it will not be loaded.
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(2)
    except OSError:
        return ""
    if head in _PICKLE_MAGIC:
        return "; it is a pickle, which is never loaded (unpickling can run arbitrary code)"
    return ""


def _read_npy(fh: Any, limit: int) -> np.ndarray:
    """One ``.npy`` stream, refusing object dtypes and shapes beyond ``limit`` bytes
    *before* allocating (``np.lib.format.read_array`` allocates from the header)."""
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
    else:
        raise ValueError(f"unsupported .npy version {version}")
    if dtype.hasobject:
        raise ValueError("holds Python objects; only plain arrays are read (no unpickling)")
    count = 1
    for d in shape:
        count *= int(d)
    nbytes = count * dtype.itemsize
    if nbytes > limit:
        raise ValueError(f"declares {nbytes} bytes of data in a {limit}-byte entry")
    buf = fh.read(nbytes)
    if len(buf) != nbytes:
        raise ValueError(f"is truncated: {len(buf)} of {nbytes} bytes")
    arr = np.frombuffer(buf, dtype=dtype, count=count).copy()
    return arr.reshape(shape[::-1]).T if fortran else arr.reshape(shape)


def array_sha256(array: np.ndarray) -> str:
    """SHA-256 (hex) of an array's dtype, shape and C-order bytes.

    dtype and shape are hashed too, so a reinterpretation of the same bytes (e.g. a flipped
    shape entry) fails the check as surely as a flipped value.
    """
    a = np.ascontiguousarray(array)
    h = hashlib.sha256()
    h.update(a.dtype.str.encode())
    h.update(repr(tuple(int(d) for d in a.shape)).encode())
    h.update(a.tobytes())
    return h.hexdigest()


def verify_checksums(path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray],
                     checksums: Any) -> None:
    """Check every array against its recorded SHA-256; both sets of names must match.

    Parameters
    ----------
    path : path-like
        The file the arrays came from (for the message).
    arrays : mapping of str to ndarray
        The arrays as loaded.
    checksums : mapping of str to str
        The recorded :func:`array_sha256` of each array.

    Raises
    ------
    DataError
        Naming the first array that is missing, unlisted or whose checksum differs.
    """
    if not isinstance(checksums, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in checksums.items()):
        raise DataError(path, "is not a mapping of array names to SHA-256 strings",
                        field="checksums")
    for name in sorted(set(arrays) | set(checksums)):
        if name not in checksums:
            raise DataError(path, "has no recorded checksum", field=name)
        if name not in arrays:
            raise DataError(path, "is listed in the checksums but missing", field=name)
        if array_sha256(arrays[name]) != checksums[name]:
            raise DataError(path, "checksum mismatch: the file is damaged", field=name)


def read_npz(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` (``np.savez`` or ``np.savez_compressed``), safely.

    Each entry's declared size is bounded by its stored bytes (:func:`check_zip_sizes`) and
    each array's header by its entry before anything is allocated; object arrays are
    refused (no unpickling); any damage to the container is a :class:`DataError` naming
    the file and the entry.
    """
    p = check_zip_sizes(path)
    try:
        with zipfile.ZipFile(p) as zf:
            infos = zf.infolist()
            out: dict[str, np.ndarray] = {}
            for info in infos:
                name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
                try:
                    with zf.open(info) as fh:
                        out[name] = _read_npy(fh, info.file_size)
                except (ValueError, OSError, EOFError, zipfile.BadZipFile,
                        NotImplementedError) as exc:
                    raise DataError(p, f"entry cannot be read as an array: {exc}",
                                    field=name) from None
            return out
    except DataError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError,
            RuntimeError) as exc:
        raise DataError(p, f"is not a readable .npz archive: {exc}") from None


def read_json_file(path: str | os.PathLike[str], *, max_bytes: int = MAX_JSON_BYTES
                   ) -> dict[str, Any]:
    """A JSON object from a regular file of at most ``max_bytes``.

    Raises
    ------
    DataError
        If the file is not a regular file, too large, not UTF-8 JSON, or not an object.
    """
    p = check_regular_file(path)
    size = p.stat().st_size
    if size > max_bytes:
        raise DataError(p, f"is {size} bytes; a JSON side file is at most {max_bytes}")
    try:
        obj = json.loads(p.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise DataError(p, f"is not valid JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise DataError(p, f"holds a JSON {type(obj).__name__}; expected an object")
    return obj
