"""Versioned HDF5 file format of the supervised feedback-model datasets, and its loader.

A dataset holds, per corrected demonstration and per primitive, the paper's supervised
pairs: the sensor-trace deviation ``dS = S_actual - S_expected`` and the target coupling
term ``C_target`` (eq. OriDMPCouplingTermExtraction), with the movement phase ``(p, u)``
and the time, plus the raw pose and tactile recordings they came from.

Layout (``format_version`` 1)::

    /                    attrs: format_version, kind="asm_envs.feedback_dataset",
                                metadata (JSON: settings, seeds, skill digest, simulator
                                parameters, package version, sample rates, ...)
    /demos/<demo_id>     attrs: roll_deg, trial, setting_index, seed
                         attrs: has_pairs (False for nominal demos, which have no pairs)
        raw/t_pose (n,)  raw/pose (n, 7)  raw/t_tactile (m,)  raw/tactile (m, 38) int
        raw/segments (4,) int: primitive boundaries [0, b1, b2, n] in pose samples
        raw/metrics (n, 5): paint removed, flat-contact fraction, roll misalignment [deg],
                    edge normal force [N], F/T z force [N] per pose sample (METRIC_NAMES)
        prim<i>/t (k,)  p (k,)  u (k,)  dS (k, 38)  C_target (k, 3)     for i in 1, 2, 3

``C_target`` is the full 3-D orientation coupling term [rad/s^2 * s^2 = rad] expressed in
the world frame; its roll component (about the stroke axis, world y) is column
:data:`ROLL_AXIS`. Supervised pairs are sampled at the tactile rate (100 Hz): each tactile
sample is paired with the pose sample taken at the same control step.

Demo files are written atomically (temp file, then ``os.replace``), so a reader never sees
a half-written file; :func:`write_demo_file` and :func:`assemble_dataset` let a collector
write one small file per demo and merge them at the end, which makes interrupted
collections resumable.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from asm_envs._checks import check_all_finite, check_shape
from asm_envs.atomic import atomic_path
from asm_envs.constants import N_TACTILE_CHANNELS, ROLL_AXIS

FORMAT_VERSION = 1
KIND = "asm_envs.feedback_dataset"
PRIMITIVES = (1, 2, 3)
_PRIM_FIELDS = ("t", "p", "u", "dS", "C_target")
_RAW_FIELDS = ("t_pose", "pose", "t_tactile", "tactile", "segments", "metrics")


class DatasetError(ValueError):
    """A dataset file is missing, truncated, of an unknown version, or inconsistent."""


@dataclass(frozen=True)
class PrimitivePairs:
    """Supervised pairs of one primitive of one demo (100 Hz).

    Attributes
    ----------
    t : ndarray, shape (k,)
        Time since the primitive's start [s].
    p, u : ndarray, shape (k,)
        Phase variable and phase velocity (eqs. 2ndOrderCanonicalSystemP1/P2).
    dS : ndarray, shape (k, 38)
        Sensor-trace deviation ``S_actual - S_expected`` [counts].
    C_target : ndarray, shape (k, 3)
        Target orientation coupling term (eq. OriDMPCouplingTermExtraction).
    """

    t: np.ndarray
    p: np.ndarray
    u: np.ndarray
    dS: np.ndarray
    C_target: np.ndarray

    def __post_init__(self) -> None:
        k = np.asarray(self.t).shape[0]
        shapes = {"t": (k,), "p": (k,), "u": (k,), "dS": (k, N_TACTILE_CHANNELS),
                  "C_target": (k, 3)}
        for name, shape in shapes.items():
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            check_shape(name, arr, shape)
            check_all_finite(name, arr)
            object.__setattr__(self, name, arr)


@dataclass(frozen=True)
class DemoRecord:
    """One corrected demonstration as stored in a dataset file.

    Attributes
    ----------
    demo_id : str
        Unique name within the dataset, e.g. ``"s1_t03"``.
    roll_deg : float
        Board roll of the setting [deg].
    trial : int
        Index of the demo within its setting (the leave-one-demo-out fold index).
    setting_index : int
        Index of the setting in the dataset's ``settings_deg``.
    seed : int
        Seed of the demo's episode.
    raw : dict of str to ndarray
        ``t_pose`` (n,), ``pose`` (n, 7), ``t_tactile`` (m,), ``tactile`` (m, 38),
        ``segments`` (4,) primitive boundaries in pose samples, ``metrics`` (n, 5) per
        pose sample (:data:`asm_envs.demos.records.METRIC_NAMES`).
    primitives : dict of int to PrimitivePairs
        Supervised pairs of primitives 1, 2 and 3; empty for nominal demos.
    """

    demo_id: str
    roll_deg: float
    trial: int
    setting_index: int
    seed: int
    raw: Mapping[str, np.ndarray]
    primitives: Mapping[int, PrimitivePairs]


def demo_id_for(setting_index: int, trial: int) -> str:
    """Canonical demo id of a setting index and trial, e.g. ``"s1_t03"``."""
    return f"s{int(setting_index)}_t{int(trial):02d}"


def _atomic_h5(path: Path, fill: Any) -> None:
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        fill(f)


def _write_demo_group(group: h5py.Group, demo: DemoRecord) -> None:
    group.attrs["roll_deg"] = float(demo.roll_deg)
    group.attrs["trial"] = int(demo.trial)
    group.attrs["setting_index"] = int(demo.setting_index)
    group.attrs["seed"] = int(demo.seed)
    group.attrs["has_pairs"] = bool(demo.primitives)
    if demo.primitives and set(demo.primitives) != set(PRIMITIVES):
        raise ValueError(f"{demo.demo_id}: primitives {sorted(demo.primitives)}; expected 1, 2, 3")
    raw = group.create_group("raw")
    for name in _RAW_FIELDS:
        raw.create_dataset(name, data=np.asarray(demo.raw[name]))
    for i in sorted(demo.primitives):
        pairs = demo.primitives[i]
        g = group.create_group(f"prim{i}")
        for name in _PRIM_FIELDS:
            g.create_dataset(name, data=getattr(pairs, name))


def _read_demo_group(group: h5py.Group, where: str) -> DemoRecord:
    try:
        raw = {name: group["raw"][name][()] for name in _RAW_FIELDS}
        with_pairs = PRIMITIVES if bool(group.attrs["has_pairs"]) else ()
        prims = {
            i: PrimitivePairs(**{name: group[f"prim{i}"][name][()] for name in _PRIM_FIELDS})
            for i in with_pairs
        }
        attrs = {k: group.attrs[k] for k in ("roll_deg", "trial", "setting_index", "seed")}
    except KeyError as exc:
        raise DatasetError(f"{where}: missing group or field ({exc})") from None
    except ValueError as exc:
        raise DatasetError(f"{where}: {exc}") from None
    return DemoRecord(
        demo_id=group.name.rsplit("/", 1)[-1],
        roll_deg=float(attrs["roll_deg"]),
        trial=int(attrs["trial"]),
        setting_index=int(attrs["setting_index"]),
        seed=int(attrs["seed"]),
        raw=raw,
        primitives=prims,
    )


def _write_header(f: h5py.File, metadata: Mapping[str, Any]) -> None:
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["kind"] = KIND
    f.attrs["metadata"] = json.dumps(metadata, sort_keys=True)


def _open_checked(path: Path) -> h5py.File:
    if not path.exists():
        raise DatasetError(f"{path}: no such dataset file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DatasetError(
            f"{path}: not a readable HDF5 file (truncated or corrupted?): {exc}"
        ) from None
    kind = f.attrs.get("kind")
    version = f.attrs.get("format_version")
    if kind != KIND:
        f.close()
        raise DatasetError(f"{path}: kind={kind!r}; expected {KIND!r}")
    if version is None or int(version) != FORMAT_VERSION:
        f.close()
        raise DatasetError(
            f"{path}: format_version={version!r} is not supported; this asm_envs reads "
            f"version {FORMAT_VERSION}"
        )
    return f


def write_demo_file(path: str | os.PathLike, demo: DemoRecord, metadata: Mapping[str, Any]) -> None:
    """Write one demo as its own small dataset file, atomically.

    Parameters
    ----------
    path : path-like
        Destination ``.h5`` file; replaced atomically.
    demo : DemoRecord
        The demo.
    metadata : mapping
        JSON-serialisable run metadata; a resuming collector compares it with its own.
    """

    def fill(f: h5py.File) -> None:
        _write_header(f, metadata)
        _write_demo_group(f.create_group("demos").create_group(demo.demo_id), demo)

    _atomic_h5(Path(path), fill)


def read_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """The metadata of a dataset (or single-demo) file, after checking its header."""
    path = Path(path)
    with _open_checked(path) as f:
        return json.loads(f.attrs["metadata"])


def read_demos(path: str | os.PathLike) -> list[DemoRecord]:
    """All demos of a dataset (or single-demo) file, in stored order."""
    path = Path(path)
    with _open_checked(path) as f:
        if "demos" not in f:
            raise DatasetError(f"{path}: missing group 'demos'")
        return [_read_demo_group(f["demos"][k], f"{path}:/demos/{k}") for k in f["demos"]]


def write_dataset(
    path: str | os.PathLike, demos: Sequence[DemoRecord], metadata: Mapping[str, Any]
) -> None:
    """Write a whole dataset file atomically.

    Parameters
    ----------
    path : path-like
        Destination ``.h5`` file.
    demos : sequence of DemoRecord
        Demos in the order to store them (ids must be unique).
    metadata : mapping
        JSON-serialisable metadata (settings, seeds, skill digest, simulator parameters,
        package version, ...).
    """
    ids = [d.demo_id for d in demos]
    if len(set(ids)) != len(ids):
        raise ValueError(f"demos have duplicate ids: {sorted(ids)}")

    def fill(f: h5py.File) -> None:
        _write_header(f, metadata)
        group = f.create_group("demos")
        for demo in demos:
            _write_demo_group(group.create_group(demo.demo_id), demo)

    _atomic_h5(Path(path), fill)


def assemble_dataset(
    path: str | os.PathLike, part_files: Iterable[str | os.PathLike], metadata: Mapping[str, Any]
) -> None:
    """Merge single-demo files into one dataset file (atomically)."""
    demos = [d for part in part_files for d in read_demos(part)]
    write_dataset(path, demos, metadata)


@dataclass(frozen=True)
class StackedPairs:
    """Supervised pairs of one primitive stacked over demos.

    Attributes
    ----------
    dS : ndarray, shape (n, 38)
    p, u, t : ndarray, shape (n,)
    C : ndarray, shape (n, 3)
        ``C_target``; use column :data:`ROLL_AXIS` for the roll coupling term.
    demo : ndarray of int, shape (n,)
        Index into :attr:`FeedbackDataset.demos` of each row's demo.
    """

    dS: np.ndarray
    p: np.ndarray
    u: np.ndarray
    t: np.ndarray
    C: np.ndarray
    demo: np.ndarray

    def rows(self, mask: np.ndarray) -> StackedPairs:
        """The subset of rows selected by a boolean mask or index array."""
        return StackedPairs(
            self.dS[mask], self.p[mask], self.u[mask], self.t[mask], self.C[mask], self.demo[mask]
        )


class FeedbackDataset:
    """A loaded dataset: per-primitive stacked arrays, demo ids and the paper's folds.

    Use :func:`load_dataset` to create one.
    """

    def __init__(self, path: Path, metadata: dict[str, Any], demos: list[DemoRecord]) -> None:
        self.path = path
        self.metadata = metadata
        self.demos = demos
        self._stacked: dict[int, StackedPairs] = {}

    @property
    def demo_ids(self) -> list[str]:
        """Ids of the demos, in stored order."""
        return [d.demo_id for d in self.demos]

    @property
    def settings_deg(self) -> list[float]:
        """Distinct board rolls of the demos [deg], sorted."""
        return sorted({d.roll_deg for d in self.demos})

    @property
    def n_folds(self) -> int:
        """Number K of leave-one-demo-out folds: the demos per setting."""
        return len({d.trial for d in self.demos})

    def primitive(self, i: int) -> StackedPairs:
        """Pairs of primitive ``i`` (1, 2 or 3) stacked over all demos."""
        if i not in PRIMITIVES:
            raise ValueError(f"i={i!r} is out of range; allowed: {PRIMITIVES}")
        if i not in self._stacked:
            if not all(d.primitives for d in self.demos):
                raise DatasetError(f"{self.path}: holds nominal demos without supervised pairs")
            parts = [d.primitives[i] for d in self.demos]
            index = np.concatenate(
                [np.full(len(pp.t), j, dtype=np.int64) for j, pp in enumerate(parts)]
            )
            self._stacked[i] = StackedPairs(
                dS=np.concatenate([pp.dS for pp in parts]),
                p=np.concatenate([pp.p for pp in parts]),
                u=np.concatenate([pp.u for pp in parts]),
                t=np.concatenate([pp.t for pp in parts]),
                C=np.concatenate([pp.C_target for pp in parts]),
                demo=index,
            )
        return self._stacked[i]

    def leave_one_demo_out(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Fold ``k`` of the paper's leave-one-demonstration-out test.

        The ``k``-th demo of *every* setting is held out for generalization testing.

        Parameters
        ----------
        k : int
            Fold index, ``0 <= k < n_folds``.

        Returns
        -------
        train_demos, held_out_demos : ndarray of int
            Indices into :attr:`demos`; disjoint, and together all demos.
        """
        trials = sorted({d.trial for d in self.demos})
        if k not in range(len(trials)):
            raise ValueError(f"k={k!r} is out of range; allowed: 0 <= k < {len(trials)}")
        held = np.array([j for j, d in enumerate(self.demos) if d.trial == trials[k]])
        train = np.array([j for j, d in enumerate(self.demos) if d.trial != trials[k]])
        return train, held

    def __len__(self) -> int:
        return len(self.demos)

    def __repr__(self) -> str:
        return (
            f"FeedbackDataset({str(self.path)!r}, demos={len(self.demos)}, "
            f"settings_deg={self.settings_deg}, folds={self.n_folds})"
        )


def load_dataset(path: str | os.PathLike) -> FeedbackDataset:
    """Load a feedback-model dataset file.

    Parameters
    ----------
    path : path-like
        A file written by :func:`write_dataset` (e.g. by ``scripts/collect_demos.py``).

    Returns
    -------
    FeedbackDataset

    Raises
    ------
    DatasetError
        If the file is missing, truncated, of another format version, or lacks a group;
        the message names the file and what is wrong.
    """
    path = Path(path)
    metadata = read_metadata(path)
    demos = read_demos(path)
    if not demos:
        raise DatasetError(f"{path}: the dataset holds no demos")
    return FeedbackDataset(path, metadata, demos)


__all__ = [
    "FORMAT_VERSION",
    "ROLL_AXIS",
    "DatasetError",
    "DemoRecord",
    "FeedbackDataset",
    "PrimitivePairs",
    "StackedPairs",
    "assemble_dataset",
    "demo_id_for",
    "load_dataset",
    "read_demos",
    "read_metadata",
    "write_dataset",
    "write_demo_file",
]
