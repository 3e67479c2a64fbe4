"""The error types of asm-envs: one base class, so a caller can catch everything we raise.

Every error the package raises on purpose derives from :class:`AsmEnvsError`:

- :class:`ConfigError` (also a :class:`ValueError`): a parameter out of its allowed range,
  raised by the checks of :mod:`asm_envs._checks` as
  ``"{name}={value!r} is out of range; allowed: {allowed}"``.
- :class:`DataError` (also a :class:`ValueError`): a file that cannot be trusted: missing,
  not a regular file, damaged (checksum), of an unknown format version, or holding a field
  of the wrong shape, dtype or range. It names the file, the field, the value and what was
  expected.
- :class:`OutputLockedError` (also a :class:`RuntimeError`): another process is writing to
  the same output directory.

Subclassing the builtin types keeps ``except ValueError`` in user code working.
"""

from __future__ import annotations

import os
from typing import Any

__all__ = ["AsmEnvsError", "ConfigError", "DataError", "OutputLockedError"]


class AsmEnvsError(Exception):
    """Base class of every error asm-envs raises on purpose."""


class ConfigError(AsmEnvsError, ValueError):
    """A parameter (kwarg, CLI flag, config field) outside its allowed range."""


class DataError(AsmEnvsError, ValueError):
    """A file that cannot be trusted, naming the file, the field, the value and the rule.

    Parameters
    ----------
    path : path-like
        The file (or bundle directory) being read.
    field : str, optional
        The field inside it (an HDF5 path, an npz key, a JSON key); None for the whole file.
    problem : str
        What is wrong and what was expected, e.g. ``"shape (5, 10); expected (n, 38)"``.
    value : object, optional
        The offending value, if it is small enough to show.
    """

    def __init__(self, path: str | os.PathLike[str], problem: str, *, field: str | None = None,
                 value: Any = None) -> None:
        self.path = os.fspath(path)
        self.field = field
        self.problem = problem
        self.value = value
        where = self.path if field is None else f"{self.path}: {field}"
        shown = "" if value is None else f" (got {_short(value)})"
        super().__init__(f"{where}: {problem}{shown}")


class OutputLockedError(AsmEnvsError, RuntimeError):
    """Another writer holds the lock of an output directory."""


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
