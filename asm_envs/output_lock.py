"""One writer per output directory: an advisory ``fcntl`` lock held for the whole run.

Two runs writing into the same ``--out`` directory would interleave their files (two
collections with different seeds once both printed "wrote dataset.h5", and the file held
only the later run's data). :func:`output_lock` makes the second writer fail at once with
:class:`~asm_envs.errors.OutputLockedError`, naming the process that holds the lock.

The lock is ``flock`` on a ``.asm_envs.lock`` file inside the directory: the kernel
releases it when the holder exits, however it exits (kill -9 included), so a stale lock
cannot outlive its process. The file itself is left in place (deleting it would let two
writers lock two different inodes).
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from asm_envs.errors import OutputLockedError

__all__ = ["LOCK_NAME", "output_lock", "run_locked"]

LOCK_NAME = ".asm_envs.lock"


def _holder(fd: int) -> str:
    """The holder recorded in the lock file, as text for an error message."""
    try:
        raw = os.pread(fd, 4096, 0).decode("utf-8", "replace")
        info = json.loads(raw)
        return (f"pid {info.get('pid')} on {info.get('host')}, started "
                f"{info.get('started')}: {info.get('command')}")
    except (OSError, ValueError):
        return "another process (no holder recorded)"


@contextmanager
def output_lock(directory: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold the exclusive write lock of ``directory`` (created if missing) for a block.

    Not re-entrant: ``flock`` locks belong to an open file description, so a second
    :func:`output_lock` on the same directory conflicts even within one process. Lock at
    one level: library writers that own a directory (``collect_dataset``) lock it
    themselves, and subcommands lock only directories no library call below them locks.

    Parameters
    ----------
    directory : path-like
        The output directory.

    Yields
    ------
    Path
        The directory.

    Raises
    ------
    OutputLockedError
        If another process holds the lock; the message names it.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputLockedError(
                f"{out} is being written by {_holder(fd)}; wait for it to finish or use "
                "another output directory") from None
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "command": " ".join(sys.argv)}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        try:
            yield out
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def run_locked(directory: str | os.PathLike[str], run: Callable[[], int], *,
               failures: Mapping[type[BaseException], int] | None = None) -> int:
    """A subcommand's work under :func:`output_lock`, as an exit status.

    Parameters
    ----------
    directory : path-like
        The subcommand's output directory.
    run : callable
        The work; returns the exit status.
    failures : mapping of exception type to exit status, optional
        Expected failures of the work (e.g. ``{JobsFailedError: 1}``): their message is
        printed to stderr as ``error: ...`` and their status returned, without a
        traceback. :class:`OutputLockedError` always maps to 2.

    Returns
    -------
    int
        ``run()``'s status, or the status of the failure that stopped it.
    """
    statuses: dict[type[BaseException], int] = {OutputLockedError: 2, **(failures or {})}
    try:
        with output_lock(directory):
            return run()
    except tuple(statuses) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return next(code for kind, code in statuses.items() if isinstance(exc, kind))
