"""The units of work of :func:`~asm_envs.parallel.run_jobs` and what becomes of them.

A :class:`Job` is one picklable, seeded call; a :class:`ResultStore` (by default
:class:`JsonStore`) writes its result and reads it back on resume; a job that raises
becomes a :class:`JobFailure`, and :class:`JobsFailedError` reports them all.
:func:`_call` runs one job where it lands (this process, a pool worker or a Ray task),
catching its exception so that a failure never looks like a lost worker.
"""

from __future__ import annotations

import json
import pickle
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from asm_envs.atomic import atomic_write_json
from asm_envs.errors import AsmEnvsError

__all__ = ["InvalidResult", "Job", "JobFailure", "JobsFailedError", "JsonStore", "ResultStore",
           "WorkerTraceback"]


@dataclass(frozen=True)
class Job:
    """One seeded function call ``fn(**kwargs)`` with its own output file.

    Attributes
    ----------
    fn : callable
        A top-level (importable, hence picklable) function. It must take all of its
        randomness from ``kwargs`` (a seed), so that any backend gives the same result.
    kwargs : mapping of str to object
        Its keyword arguments; picklable.
    output : Path or None
        Where the result is stored (atomically, by the driver, see :class:`ResultStore`),
        and what a rerun checks to skip the job. None: never stored, always run.
    name : str
        Short label for the progress bar and the failure report (default: ``fn``'s name).
    """

    fn: Callable[..., Any]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    output: Path | None = None
    name: str = ""

    def label(self) -> str:
        """The name shown in the progress bar and in failure reports."""
        return self.name or getattr(self.fn, "__qualname__", repr(self.fn))

    def describe(self) -> str:
        """``label(key=value, ...)``, long values shortened (for the failure report)."""
        parts = []
        for k, v in self.kwargs.items():
            text = repr(v)
            parts.append(f"{k}={text if len(text) <= 120 else text[:117] + '...'}")
        return f"{self.label()}({', '.join(parts)})"


class InvalidResult(AsmEnvsError):
    """Raised by :meth:`ResultStore.load`: the stored result cannot be reused; run again.

    The message says why (it is shown as a warning).
    """


class ResultStore(Protocol):
    """How results are written to and read back from a job's output file."""

    def save(self, path: Path, job: Job, result: Any) -> None:
        """Write ``result`` of ``job`` to ``path`` atomically (the file appears whole)."""

    def load(self, path: Path, job: Job) -> Any:
        """The stored result of ``job`` at ``path`` (an existing file).

        Raises
        ------
        InvalidResult
            If the file cannot be reused (damaged, other configuration): the job runs
            again. Any other exception stops :func:`~asm_envs.parallel.run_jobs` before
            a job is started.
        """


@dataclass(frozen=True)
class JsonStore:
    """A :class:`ResultStore` of JSON files (``asm_envs.atomic.atomic_write_json``).

    Python's ``json`` writes floats with ``repr``, which reads back to the same double,
    so a stored result equals the computed one bit for bit (NaN and inf included).

    Parameters
    ----------
    encode : callable, optional
        ``encode(result) -> JSON-ready object`` (default: the result itself).
    decode : callable, optional
        ``decode(document, job) -> result``; raises :class:`InvalidResult` (or
        ``KeyError`` / ``TypeError`` / ``ValueError``, treated alike) for a document that
        does not belong to ``job`` (default: the document itself).
    """

    encode: Callable[[Any], Any] | None = None
    decode: Callable[[Any, Job], Any] | None = None

    def save(self, path: Path, job: Job, result: Any) -> None:
        """Write ``encode(result)`` as JSON, atomically."""
        atomic_write_json(path, self.encode(result) if self.encode else result)

    def load(self, path: Path, job: Job) -> Any:
        """Read and decode ``path``; :class:`InvalidResult` if it is not valid."""
        try:
            doc = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise InvalidResult(f"{path}: not a readable JSON result ({exc}); running "
                                f"{job.label()} again") from None
        if self.decode is None:
            return doc
        try:
            return self.decode(doc, job)
        except InvalidResult:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidResult(f"{path}: not a result of {job.label()} "
                                f"({type(exc).__name__}: {exc}); running it again") from None


@dataclass(frozen=True)
class JobFailure:
    """A job that raised (or whose worker was lost).

    Attributes
    ----------
    index : int
        Position of the job in the submitted list.
    job : str
        The job with its arguments (:meth:`Job.describe`).
    error : str
        ``"ExceptionType: message"``.
    traceback : str
        The formatted traceback, from the worker.
    exception : BaseException or None
        The exception the job raised: the object itself on the serial backend, a copy
        (pickled back from the worker, without its traceback) on the others; None if it
        cannot be pickled, or for a lost worker.
    """

    index: int
    job: str
    error: str
    traceback: str
    exception: BaseException | None = field(default=None, compare=False, repr=False)


class WorkerTraceback(Exception):
    """The traceback text of a job that raised in a worker process, as an exception.

    Set as the ``__cause__`` of an exception re-raised from a :class:`JobFailure` of a
    pool or Ray job, so the worker's traceback is printed with it (as
    ``concurrent.futures`` does).
    """

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return f"\n\"\"\"\n{self.text.rstrip()}\n\"\"\""


class JobsFailedError(AsmEnvsError, RuntimeError):
    """Some jobs failed; the others finished and their results are stored.

    Attributes
    ----------
    failures : list of JobFailure
    results : list
        Every job's result in submission order, None for the failed ones (and, with
        ``fail_fast``, for the jobs that were not started).
    not_run : int
        Jobs not started because of ``fail_fast`` (0 otherwise).
    """

    def __init__(self, failures: list[JobFailure], results: list[Any], not_run: int = 0
                 ) -> None:
        self.failures = failures
        self.results = results
        self.not_run = int(not_run)
        others = ("the others finished and are stored" if not not_run else
                  f"{not_run} were not started after the first failure, the others "
                  "finished and are stored")
        lines = [f"{len(failures)} of {len(results)} jobs failed ({others}; rerun the "
                 "same command to retry only the failed and unstarted ones):"]
        for f in failures:
            lines += [f"--- job {f.index}: {f.job}", f"{f.error}", f.traceback.rstrip()]
        super().__init__("\n".join(lines))


def _portable(exc: BaseException) -> BaseException | None:
    """``exc`` if a pickle round trip reproduces it (so it can leave a worker), else None."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:  # noqa: BLE001 - any failure means "cannot travel"
        return None
    return exc


def _call(fn: Callable[..., Any], kwargs: Mapping[str, Any], portable: bool = True,
          ) -> tuple[bool, Any]:
    """Run one job: ``(True, result)`` or ``(False, (error, traceback, exception))``.

    Exceptions of the job are caught here, in the worker, so they never look like a lost
    worker to the backend (no retry) and never take the pool down. ``exception`` is the
    exception object, or None when ``portable`` (it has to be pickled back from a worker)
    and it does not survive a pickle round trip.
    """
    try:
        return True, fn(**kwargs)
    except Exception as exc:  # noqa: BLE001 - reported with the job's arguments
        return False, (f"{type(exc).__name__}: {exc}", traceback.format_exc(),
                       _portable(exc) if portable else exc)
