"""BLAS and OpenMP thread counts of the jobs: the workers' environment, this process's
OpenBLAS.

Several multi-threaded BLAS libraries on a few cores oversubscribe them, and OpenBLAS
splits some reductions by thread, so :func:`~asm_envs.parallel.run_jobs` pins every job to
``threads_per_job`` threads: through :data:`THREAD_ENV` in spawned workers (read when numpy
and torch are imported there) and through OpenBLAS's own setter in this process (the serial
backend), so that every backend gives the same bits.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = ["THREAD_ENV"]

THREAD_ENV: tuple[str, ...] = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                               "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")
"""Thread-count variables set in every worker (read when numpy / torch are imported)."""


def _thread_env(threads: int | None) -> dict[str, str]:
    return {} if threads is None else {k: str(threads) for k in THREAD_ENV}


#: Symbol names of OpenBLAS's thread setter/getter: plain builds and the ``scipy_openblas``
#: builds that numpy and scipy wheels bundle (``64_``: the ILP64 one of numpy).
_OPENBLAS_PREFIXES = ("openblas_", "scipy_openblas_")
_OPENBLAS_SUFFIXES = ("", "64_")


def _loaded_openblas() -> list[tuple[Any, Any]]:
    """``(set_num_threads, get_num_threads)`` of every OpenBLAS loaded in this process.

    Linux only (the loaded libraries are read from ``/proc/self/maps``); elsewhere, or
    when none is found, an empty list.
    """
    import ctypes

    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return []
    paths = sorted({line.split()[-1] for line in maps.splitlines()
                    if "openblas" in line.rsplit("/", 1)[-1].lower()
                    and line.split()[-1].startswith("/")})
    found = []
    for lib_path in paths:
        try:
            lib = ctypes.CDLL(lib_path)  # already loaded: the same handle, no new copy
        except OSError:
            continue
        for pre in _OPENBLAS_PREFIXES:
            for suf in _OPENBLAS_SUFFIXES:
                setter = getattr(lib, f"{pre}set_num_threads{suf}", None)
                getter = getattr(lib, f"{pre}get_num_threads{suf}", None)
                if setter is not None and getter is not None:
                    getter.restype = ctypes.c_int
                    found.append((setter, getter))
                    break
            else:
                continue
            break
    return found


@contextlib.contextmanager
def _blas_threads(threads: int | None) -> Iterator[None]:
    """Run a block with ``threads`` OpenBLAS threads in this process, then restore them.

    The serial backend runs jobs here, where numpy and scipy were loaded with this
    process's thread settings; OpenBLAS splits some reductions by thread, so a different
    thread count can change the last bits of a result. Pinning the count to the
    workers' makes the serial numbers equal the pool's and Ray's.
    """
    import ctypes

    if threads is None:
        yield
        return
    libs = _loaded_openblas()
    saved = [int(get()) for _, get in libs]
    for setter, _ in libs:
        setter(ctypes.c_int(threads))
    try:
        yield
    finally:
        for (setter, _), n in zip(libs, saved, strict=True):
            setter(ctypes.c_int(n))


@contextlib.contextmanager
def _environ(values: Mapping[str, str]) -> Iterator[None]:
    """Set environment variables while worker processes are spawned, then restore them."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
