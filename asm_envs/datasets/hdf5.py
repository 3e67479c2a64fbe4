"""Versioned HDF5 file format of the supervised feedback-model datasets, and its loader.

A dataset holds, per corrected demonstration and per primitive, the paper's supervised
pairs: the sensor-trace deviation ``dS = S_actual - S_expected`` and the target coupling
term ``C_target`` (eq. OriDMPCouplingTermExtraction), with the movement phase ``(p, u)``
and the time, plus the raw pose and tactile recordings they came from.

Layout (``format_version`` 2)::

    /                    attrs: format_version, kind="asm_envs.feedback_dataset",
                                metadata (JSON: settings, seeds, skill digest, simulator
                                parameters, package version, sample rates, ...)
    /demos/<demo_id>     attrs: roll_deg, trial, setting_index, seed
                         attrs: has_pairs (False for nominal demos, which have no pairs)
        raw/t_pose (n,)  raw/pose (n, 7)  raw/t_tactile (m,)  raw/tactile (m, s) int
        raw/segments (4,) int: primitive boundaries [0, b1, b2, n] in pose samples
        raw/metrics (n, 6): paint removed, flat-contact fraction, roll misalignment [deg],
                    edge normal force [N], F/T z force [N], tool slip so far [mm] per
                    pose sample (METRIC_NAMES; version 1 has the first 5)
        prim<i>/t (k,)  p (k,)  u (k,)  dS (k, s)  C_target (k, 3)      for i in 1, 2, 3

``s`` is the sensor's channel count (38 with the BioTacs; the simulator record in the
metadata names the sensor): the same for every array of every demo of a file.

Integrity (version 2): every non-empty array is stored chunked with HDF5's Fletcher-32
filter, checked by the library on every read, and the root attribute ``attrs_sha256``
(SHA-256 of the header and every demo's attributes) covers what Fletcher-32 does not.
The loader validates every field against the schema before use (dtype, shape, finiteness,
ranges such as ADC counts and the tilt limit, monotone times, ordered segments), bounds
each array's declared size by the file's, and follows no soft or external links. Version 1
files (no checksums) are still read, with a warning.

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

import hashlib
import json
import os
import warnings
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from asm_envs._checks import check_all_finite, check_shape
from asm_envs.atomic import atomic_path
from asm_envs.constants import ADC_MAX_COUNTS, ROLL_AXIS, TILT_LIMIT_DEG
from asm_envs.demos.records import METRIC_NAMES
from asm_envs.errors import DataError
from asm_envs.safe_io import check_regular_file

FORMAT_VERSION = 2
#: Versions this code reads. Version 1 (no checksums) is still read, with a warning that
#: its data cannot be verified; every field is validated against the schema either way.
READABLE_VERSIONS = (1, 2)
KIND = "asm_envs.feedback_dataset"
PRIMITIVES = (1, 2, 3)
_PRIM_FIELDS = ("t", "p", "u", "dS", "C_target")
_RAW_FIELDS = ("t_pose", "pose", "t_tactile", "tactile", "segments", "metrics")
_DEMO_ATTRS = ("roll_deg", "trial", "setting_index", "seed", "has_pairs")
#: Schema of the stored arrays: (symbolic shape, dtype kinds). Symbols are per demo: n pose
#: samples, m tactile samples, k pairs of a primitive, c metric columns; s tactile channels
#: (the sensor's, one count for the whole file).
_RAW_SCHEMA: dict[str, tuple[tuple[str | int, ...], str]] = {
    "t_pose": (("n",), "f"), "pose": (("n", 7), "f"), "t_tactile": (("m",), "f"),
    "tactile": (("m", "s"), "iu"), "segments": ((4,), "iu"),
    "metrics": (("n", "c"), "f"),
}
#: Columns of ``raw/metrics`` per format version: version 1 predates ``tool_slip_mm``.
_METRIC_COLUMNS = {1: (5,), 2: (len(METRIC_NAMES),)}
_PRIM_SCHEMA: dict[str, tuple[tuple[str | int, ...], str]] = {
    "t": (("k",), "f"), "p": (("k",), "f"), "u": (("k",), "f"),
    "dS": (("k", "s"), "f"), "C_target": (("k", 3), "f"),
}


class DatasetError(DataError):
    """A dataset file is missing, damaged, of an unknown version, or inconsistent.

    A :class:`~asm_envs.errors.DataError`: the message names the file, the field (an HDF5
    path), the value and what was expected.
    """


@dataclass(frozen=True)
class PrimitivePairs:
    """Supervised pairs of one primitive of one demo (100 Hz).

    Attributes
    ----------
    t : ndarray, shape (k,)
        Time since the primitive's start [s].
    p, u : ndarray, shape (k,)
        Phase variable and phase velocity (eqs. 2ndOrderCanonicalSystemP1/P2).
    dS : ndarray, shape (k, s)
        Sensor-trace deviation ``S_actual - S_expected`` [counts], ``s`` tactile channels
        (38 with the BioTacs).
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
        # dS has the sensor's channels (38 with the BioTacs), at least one
        s = max(1, np.shape(self.dS)[1]) if np.ndim(self.dS) == 2 else 1
        shapes = {"t": (k,), "p": (k,), "u": (k,), "dS": (k, s), "C_target": (k, 3)}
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
        ``t_pose`` (n,), ``pose`` (n, 7), ``t_tactile`` (m,), ``tactile`` (m, s),
        ``segments`` (4,) primitive boundaries in pose samples, ``metrics`` (n, 6) per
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


def _create(group: h5py.Group, name: str, data: Any) -> None:
    """A dataset with HDF5's own Fletcher-32 checksum (which needs chunked storage)."""
    arr = np.asarray(data)
    if arr.size == 0:  # nothing to checksum, and HDF5 cannot chunk an empty extent
        group.create_dataset(name, data=arr)
    else:
        group.create_dataset(name, data=arr, chunks=True, fletcher32=True)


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
        _create(raw, name, demo.raw[name])
    for i in sorted(demo.primitives):
        pairs = demo.primitives[i]
        g = group.create_group(f"prim{i}")
        for name in _PRIM_FIELDS:
            _create(g, name, getattr(pairs, name))


def _attrs_digest(metadata_json: str, demo_attrs: Mapping[str, Mapping[str, Any]]) -> str:
    """SHA-256 over the header and every demo's attributes, which Fletcher-32 (a filter on
    dataset chunks) does not cover."""
    plain = {d: {k: (bool(v) if k == "has_pairs" else float(v) if k == "roll_deg" else int(v))
                 for k, v in a.items()} for d, a in demo_attrs.items()}
    text = json.dumps({"kind": KIND, "format_version": FORMAT_VERSION,
                       "metadata": metadata_json, "demos": plain}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _write_header(f: h5py.File, metadata: Mapping[str, Any]) -> None:
    """Root attributes; call after the demos are written (the digest covers their attrs)."""
    text = json.dumps(metadata, sort_keys=True)
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["kind"] = KIND
    f.attrs["metadata"] = text
    demos = f["demos"]
    f.attrs["attrs_sha256"] = _attrs_digest(
        text, {k: {a: demos[k].attrs[a] for a in _DEMO_ATTRS} for k in demos})


class _Reader:
    """Validating reader of one open dataset file: every field is checked before use.

    Links other than hard links (soft, external) are refused, as are external and virtual
    storage, so a file cannot pull data from elsewhere; each array's declared size is
    bounded by the file's size before it is read; Fletcher-32 failures are reported as
    damage.
    """

    def __init__(self, path: Path, f: h5py.File) -> None:
        self.path = path
        self.f = f
        self.budget = path.stat().st_size  # no compression: the data fit in the file
        self.version = 0
        self.metadata: dict[str, Any] = {}
        self.metadata_json = ""

    def error(self, where: str | None, problem: str, value: Any = None) -> DatasetError:
        return DatasetError(self.path, problem, field=where, value=value)

    def child(self, group: h5py.Group, name: str, where: str, kind: type) -> Any:
        link = group.get(name, getlink=True)
        if link is None:
            raise self.error(where, "is missing")
        if not isinstance(link, h5py.HardLink):
            raise self.error(where, f"is a {type(link).__name__}; only plain groups and "
                                    "datasets are read")
        obj = group[name]
        if not isinstance(obj, kind):
            raise self.error(where, f"is a {type(obj).__name__}; expected a {kind.__name__}")
        return obj

    def array(self, group: h5py.Group, name: str, where: str,
              schema: tuple[str | int, ...], kinds: str, symbols: dict[str, int]
              ) -> np.ndarray:
        """A dataset's data after every check; its symbolic dims (``"n"``...) are bound in
        ``symbols`` by the first field that has them and must agree in the others."""
        ds = self.child(group, name, where, h5py.Dataset)
        if len(ds.shape) != len(schema):
            raise self.error(where, f"has shape {ds.shape}; expected {schema}")
        shape = tuple(symbols.setdefault(d, int(have)) if isinstance(d, str) else d
                      for have, d in zip(ds.shape, schema, strict=True))
        if ds.external or ds.is_virtual:
            raise self.error(where, "uses external or virtual storage; refused")
        if ds.dtype.kind not in kinds:
            raise self.error(where, f"has dtype {ds.dtype}; expected kind {kinds!r}")
        if ds.shape != shape:
            raise self.error(where, f"has shape {ds.shape}; expected {shape}")
        nbytes = int(ds.size) * ds.dtype.itemsize
        if nbytes > self.budget:
            raise self.error(where, f"declares {nbytes} bytes, more than the file holds")
        self.budget -= nbytes
        if self.version >= 2 and ds.size > 0 and not ds.fletcher32:
            raise self.error(where, "has no Fletcher-32 checksum (required by version 2)")
        try:
            data = ds[()]
        except OSError as exc:
            raise self.error(where, f"fails its Fletcher-32 checksum or cannot be read: "
                                    f"{exc}") from None
        if kinds == "f" and not np.all(np.isfinite(data)):
            raise self.error(where, "holds NaN or inf; expected finite values")
        return data

    def attr(self, obj: Any, key: str, where: str, kind: str) -> Any:
        if key not in obj.attrs:
            raise self.error(f"{where}@{key}", "is missing")
        v = obj.attrs[key]
        ok = {"int": isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)),
              "float": isinstance(v, (float, int, np.floating, np.integer))
              and not isinstance(v, (bool, np.bool_)),
              "bool": isinstance(v, (bool, np.bool_)),
              "str": isinstance(v, (str, bytes))}[kind]
        if not ok or (kind == "float" and not np.isfinite(float(v))):
            raise self.error(f"{where}@{key}", f"is not a{'n' if kind == 'int' else ''} "
                                               f"{kind}" + (" (finite)" if kind == "float"
                                                             else ""), v)
        return v.decode() if isinstance(v, bytes) else v


def _read_demo_group(r: _Reader, demos: h5py.Group, demo_id: str) -> DemoRecord:
    where = f"/demos/{demo_id}"
    group = r.child(demos, demo_id, where, h5py.Group)
    roll = float(r.attr(group, "roll_deg", where, "float"))
    if not -TILT_LIMIT_DEG <= roll <= TILT_LIMIT_DEG:
        raise r.error(f"{where}@roll_deg", f"is outside [-{TILT_LIMIT_DEG}, "
                                           f"{TILT_LIMIT_DEG}] deg", roll)
    ints = {k: int(r.attr(group, k, where, "int")) for k in ("trial", "setting_index", "seed")}
    for k, v in ints.items():
        if v < 0:
            raise r.error(f"{where}@{k}", "is negative", v)
    has_pairs = bool(r.attr(group, "has_pairs", where, "bool"))
    raw_group = r.child(group, "raw", f"{where}/raw", h5py.Group)
    symbols: dict[str, int] = {}
    raw = {}
    for name in _RAW_FIELDS:
        raw[name] = r.array(raw_group, name, f"{where}/raw/{name}", *_RAW_SCHEMA[name],
                            symbols)
    n, m = symbols["n"], symbols["m"]
    if symbols["s"] < 1:
        raise r.error(f"{where}/raw/tactile", "has no channels; expected the sensor's (>= 1)")
    if symbols["c"] not in _METRIC_COLUMNS[r.version]:
        raise r.error(f"{where}/raw/metrics", f"has {symbols['c']} columns; expected "
                      f"{_METRIC_COLUMNS[r.version]} in format version {r.version} "
                      f"({', '.join(METRIC_NAMES)})")
    tactile = raw["tactile"]
    if tactile.size and (tactile.min() < 0 or tactile.max() > ADC_MAX_COUNTS):
        raise r.error(f"{where}/raw/tactile", f"holds counts outside [0, {ADC_MAX_COUNTS}]",
                      (int(tactile.min()), int(tactile.max())))
    seg = raw["segments"]
    if not (seg[0] == 0 and seg[-1] == n and np.all(np.diff(seg) >= 0)):
        raise r.error(f"{where}/raw/segments", f"expected [0, b1, b2, {n}] non-decreasing",
                      seg.tolist())
    for name, count in (("t_pose", n), ("t_tactile", m)):
        t = raw[name]
        if count > 1 and not np.all(np.diff(t) > 0):
            raise r.error(f"{where}/raw/{name}", "is not strictly increasing")
    norms = np.linalg.norm(raw["pose"][:, 3:], axis=1)
    if n and np.max(np.abs(norms - 1.0)) > 1e-6:
        raise r.error(f"{where}/raw/pose", "holds non-unit quaternions in columns 3:7",
                      float(norms[np.argmax(np.abs(norms - 1.0))]))
    prims = {}
    for i in PRIMITIVES if has_pairs else ():
        pg = r.child(group, f"prim{i}", f"{where}/prim{i}", h5py.Group)
        psym: dict[str, int] = {"s": symbols["s"]}  # dS has the raw tactile's channels
        fields = {}
        for name in _PRIM_FIELDS:
            fields[name] = r.array(pg, name, f"{where}/prim{i}/{name}", *_PRIM_SCHEMA[name],
                                   psym)
        if psym["k"] > m:
            raise r.error(f"{where}/prim{i}", f"has {psym['k']} pairs, more than the {m} "
                                              "tactile samples of the demo")
        if np.any((fields["p"] < 0.0) | (fields["p"] > 1.0)):
            raise r.error(f"{where}/prim{i}/p", "leaves the phase range [0, 1]")
        prims[i] = PrimitivePairs(**fields)
    return DemoRecord(demo_id=demo_id, roll_deg=roll, trial=ints["trial"],
                      setting_index=ints["setting_index"], seed=ints["seed"], raw=raw,
                      primitives=prims)


@contextmanager
def _open_checked(path: Path) -> Iterator[_Reader]:
    """The validated header of a dataset file, as a :class:`_Reader` over the open file.

    Any failure of the HDF5 library on a damaged file is reported as a
    :class:`DatasetError` naming the file; nothing but our validated fields is read.
    """
    try:
        check_regular_file(path)
    except DataError as exc:
        raise DatasetError(path, exc.problem) from None
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DatasetError(path, f"is not a readable HDF5 file (truncated or corrupted?): "
                                 f"{exc}") from None
    try:
        r = _Reader(path, f)
        kind = f.attrs.get("kind")
        if kind != KIND:
            raise r.error("@kind", f"expected {KIND!r}", kind)
        version = f.attrs.get("format_version")
        if (not isinstance(version, (int, np.integer)) or isinstance(version, np.bool_)
                or int(version) not in READABLE_VERSIONS):
            raise r.error("@format_version", f"is not supported; this asm_envs reads "
                                             f"versions {READABLE_VERSIONS}", version)
        r.version = int(version)
        if r.version < FORMAT_VERSION:
            warnings.warn(f"{path}: dataset format version {r.version} carries no checksums, "
                          "so damage cannot be detected; re-create it with "
                          "asm-envs collect to upgrade", UserWarning, stacklevel=4)
        text = r.attr(f, "metadata", "", "str")
        try:
            meta = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise r.error("@metadata", f"is not valid JSON: {exc}") from None
        if not isinstance(meta, dict):
            raise r.error("@metadata", f"is a JSON {type(meta).__name__}; expected an object")
        r.metadata, r.metadata_json = meta, text
        yield r
    except DatasetError:
        raise
    except (OSError, KeyError, ValueError, TypeError, RuntimeError, AttributeError) as exc:
        # h5py's own failure on a structure damaged below our checks
        raise DatasetError(path, f"is damaged: {type(exc).__name__}: {exc}") from None
    finally:
        f.close()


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
        _write_demo_group(f.create_group("demos").create_group(demo.demo_id), demo)
        _write_header(f, metadata)

    _atomic_h5(Path(path), fill)


def read_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """The metadata of a dataset (or single-demo) file, after checking its header.

    Only the header is read: use :func:`read_demos` to verify the data as well.
    """
    with _open_checked(Path(path)) as r:
        return dict(r.metadata)


def read_demos(path: str | os.PathLike) -> list[DemoRecord]:
    """All demos of a dataset (or single-demo) file, in stored order, verified.

    Every field is checked against the format's schema and, from version 2 on, every
    array against its Fletcher-32 checksum and the attributes against ``attrs_sha256``.

    Raises
    ------
    DatasetError
        Naming the file, the field and what is wrong.
    """
    path = Path(path)
    with _open_checked(path) as r:
        demos_group = r.child(r.f, "demos", "/demos", h5py.Group)
        ids = list(demos_group)
        out = [_read_demo_group(r, demos_group, k) for k in ids]
        channels = sorted({d.raw["tactile"].shape[1] for d in out})
        if len(channels) > 1:
            raise r.error("/demos", "mixes tactile channel counts; expected one sensor's",
                          channels)
        if r.version >= 2:
            digest = r.attr(r.f, "attrs_sha256", "", "str")
            mine = _attrs_digest(r.metadata_json, {
                d.demo_id: {"roll_deg": d.roll_deg, "trial": d.trial,
                            "setting_index": d.setting_index, "seed": d.seed,
                            "has_pairs": bool(d.primitives)} for d in out})
            if digest != mine:
                raise r.error("@attrs_sha256", "does not match the header and demo "
                                               "attributes: the file is damaged")
        return out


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
        group = f.create_group("demos")
        for demo in demos:
            _write_demo_group(group.create_group(demo.demo_id), demo)
        _write_header(f, metadata)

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
    dS : ndarray, shape (n, s)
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
                raise DatasetError(self.path, "holds nominal demos without supervised pairs")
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
        A file written by :func:`write_dataset` (e.g. by ``asm-envs collect``).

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
        raise DatasetError(path, "holds no demos")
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
