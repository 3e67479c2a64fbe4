"""The simulated training sets: the default, the session-randomised and the wide dataset.

Each dataset is labelled in the outputs by its flag (:data:`DATASET_FLAGS`). The default
one (``--dataset``) is collected with the default collection if missing
(:func:`feedback_models.bench.ensure_dataset`); the two others are trained on when given,
else their default path is used and collected if missing (:func:`load_datasets`), unless
collection is off, which then skips them.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from asm_envs.datasets import FeedbackDataset, load_dataset
from asm_envs.datasets.collection import collect_dataset
from asm_envs.skills import load_default_skill

from ..bench import ensure_dataset

__all__ = [
    "DATASET_FLAGS",
    "DEFAULT_DATASET",
    "DEFAULT_RANDOMIZED",
    "DEFAULT_WIDE",
    "WIDE_SETTINGS_DEG",
    "extra_dataset",
    "load_datasets",
]

#: The default training set (``--dataset``), collected with the default collection if
#: missing.
DEFAULT_DATASET = Path("runs/dataset/dataset.h5")
#: The session-randomised training set when --dataset-randomized is not given: collected
#: like ``asm-envs collect --randomize-sessions --out runs/dataset_sessions`` if missing.
DEFAULT_RANDOMIZED = Path("runs/dataset_sessions/dataset.h5")
#: Default path of the wide training set (issue 30, item 6): the paper's tilts are all
#: positive; simulation makes negative ones free.
DEFAULT_WIDE = Path("runs/dataset_wide/dataset.h5")
#: Its settings [deg]: -10 to 10 in the paper's 2.5 deg steps, without the nominal 0.
WIDE_SETTINGS_DEG: tuple[float, ...] = (-10.0, -7.5, -5.0, -2.5, 2.5, 5.0, 7.5, 10.0)
#: Label of each training dataset in the outputs, by its flag.
DATASET_FLAGS: dict[str, str] = {"default": "--dataset", "randomized": "--dataset-randomized",
                                 "wide": "--dataset-wide"}


def extra_dataset(label: str, given: Path | None, skip: bool, default: Path,
                  collect_kw: Mapping[str, Any], flags: str, name: str, *,
                  collect: bool = True, progress: bool = True
                  ) -> tuple[Path, FeedbackDataset] | None:
    """One extra training set, loaded.

    ``given`` if not None (never collected), else None if ``skip``, else ``default``,
    collected with ``collect_kw`` if missing -- unless ``collect`` is False, which then
    skips it with a note on stderr.

    Parameters
    ----------
    label : str
        Its label, a key of :data:`DATASET_FLAGS`.
    given : Path or None
        The path its flag gave.
    skip : bool
        Do not use the default (``--no-randomized``, ``--no-wide``).
    default : Path
        Its default path (a ``dataset.h5``).
    collect_kw : mapping
        Keyword arguments of :func:`asm_envs.datasets.collection.collect_dataset` that
        make it (beside the default skill and ``progress``).
    flags : str
        The ``asm-envs collect`` flags that make it, for the messages.
    name : str
        Its name in the messages.
    collect : bool, default True
        Collect a missing default (else skip it).
    progress : bool, default True
        Progress bar of a collection.

    Returns
    -------
    (Path, FeedbackDataset) or None

    Raises
    ------
    FileNotFoundError
        Naming the flag, if ``given`` does not exist.
    """
    if given is not None:
        if not given.exists():
            raise FileNotFoundError(
                f"{DATASET_FLAGS[label]} {str(given)!r}: no such file; collect it with "
                f"asm-envs collect {flags} --out {str(given.parent)!r}")
        return given, load_dataset(given)
    if skip:
        return None
    if default.exists():
        return default, load_dataset(default)
    if not collect:
        print(f"note: {default} is missing and --no-collect is set: skipping the {name} "
              "dataset", file=sys.stderr)
        return None
    print(f"collecting the {name} dataset into {default.parent} (as asm-envs collect "
          f"{flags})", file=sys.stderr)
    path = Path(collect_dataset(default.parent, skill=load_default_skill(),
                                progress=progress, **collect_kw))
    return path, load_dataset(path)


def load_datasets(dataset: Path | None = None, *, randomized: Path | None = None,
                  no_randomized: bool = False, wide: Path | None = None,
                  no_wide: bool = False, collect: bool = True, progress: bool = True
                  ) -> dict[str, tuple[Path, FeedbackDataset]]:
    """The training datasets by label (``default``, ``randomized``, ``wide``), loaded.

    Parameters
    ----------
    dataset : Path, optional
        ``--dataset`` (default :data:`DEFAULT_DATASET`); collected with the default
        collection if missing, unless ``collect`` is False.
    randomized, wide : Path, optional
        ``--dataset-randomized`` and ``--dataset-wide``: never collected. When None, the
        module's :data:`DEFAULT_RANDOMIZED` and :data:`DEFAULT_WIDE` (read at call time)
        are used, collected if missing (with session randomisation, and at
        :data:`WIDE_SETTINGS_DEG`) unless ``collect`` is False, which then skips them.
    no_randomized, no_wide : bool, default False
        Do not use the default randomised or wide dataset.
    collect : bool, default True
        Collect a missing default dataset (``--no-collect`` is False here).
    progress : bool, default True
        Progress bars of the collections.

    Returns
    -------
    dict
        Label -> ``(path, FeedbackDataset)``, in the order default, randomized, wide.

    Raises
    ------
    FileNotFoundError or ValueError
        With a message naming the flag.
    """
    out: dict[str, tuple[Path, FeedbackDataset]] = {}
    path = ensure_dataset(DEFAULT_DATASET if dataset is None else dataset, collect=collect,
                          progress=progress)
    out["default"] = (path, load_dataset(path))
    wide_flags = " ".join(f"{t:g}" for t in WIDE_SETTINGS_DEG)
    extras = (
        ("randomized", randomized, no_randomized, DEFAULT_RANDOMIZED,
         {"randomize_sessions": True}, "--randomize-sessions", "session-randomised"),
        ("wide", wide, no_wide, DEFAULT_WIDE,
         {"settings_deg": WIDE_SETTINGS_DEG}, f"--settings-deg {wide_flags}", "wide"),
    )
    for label, given, skip, default, collect_kw, flags, name in extras:
        got = extra_dataset(label, given, skip, default, collect_kw, flags, name,
                            collect=collect, progress=progress)
        if got is not None:
            out[label] = got
    return out
