"""The authors' real robot trial as package data, and its expected sensor traces.

One real corrected scraping demonstration of Sutanto et al. (ICRA 2018), repacked from
their public repository ``gsutanto/dmp`` (MIT licence; see
``asm_envs/data/real_robot/README.md``): setting 2 (board roll about +2.5 deg), trial 3,
three primitives, with the nominal DMPs that the authors learned for every modality,
including the DMPs of the expected BioTac traces. A second trial in the same layout, from
another session on another hand at about +6.25 deg, ships beside it
(:data:`HAND208_TRIAL_PATH`; :data:`SHIPPED_TRIALS` lists both with their tilts).
:func:`load_real_trial` reads either (or any file in the layout);
:func:`expected_traces` unrolls the sensor DMPs into ``S_expected`` and returns
``dS = S_actual - S_expected`` per primitive, computed the authors' way.

Channel order
-------------
The 38 tactile channels are ``0-18 = LF electrodes 1-19`` and ``19-37 = RF electrodes
1-19`` (:data:`CHANNEL_NAMES` = ``"LF1" .. "LF19", "RF1" .. "RF19"``).

Sampling and offset
-------------------
Rows come at 300 Hz (``dt = 1/300 s``). The electrodes update at 100 Hz, so each value is
held over (normally) 3 rows; :class:`RealPrimitive` keeps one sample per update
(``tactile``, with ``update_rows`` the first row of each update). In primitives 1-2 this
is exactly every 3rd row; primitive 3 has a +-1-row timing jitter (runs of 2 and 4 rows
around rows 384-423), where plain every-3rd-row sampling would repeat 5 updates and
skip 4. The authors' offset is the mean of the first 5 *rows* (300 Hz) of primitive 1,
per channel, removed from all three primitives; the sensor DMPs were fitted on traces
offset-removed that way (their primitive-1 ``start`` is within about 1 count of 0, and
each primitive's ``start`` continues the previous one's ``goal``).

The authors' DMP formulation (``matlab/dmp_general/dcp_franzi.m``, ``c_order = 1``)
------------------------------------------------------------------------------------
Per dimension, with the movement duration ``T`` (s) that the caller passes and the
internal time constant ``tau_a = 0.5 / T`` that the function stores:

* canonical system (2nd order, ``alpha_v = 25``, ``beta_v = alpha_v / 4``)::

      dx/dt = tau_a v,   dv/dt = tau_a alpha_v (beta_v (0 - x) - v),   x(0) = 1, v(0) = 0

* transformation system (``alpha_z = 25``, ``beta_z = alpha_z / 4``)::

      dy/dt = tau_a z,   dz/dt = tau_a (alpha_z (beta_z (g - y) - z) + f)

* goal evolution (``alpha_g = alpha_z / 2``), ``dg/dt = tau_a alpha_g (G - g)``, with
  ``g(0) = y(0)`` for a start at rest (the Nemec & Ude rule);
* forcing term ``f = s * sum_i psi_i(x) w_i v / sum_i (psi_i(x) + 1e-10)`` with
  ``psi_i(x) = exp(-0.5 D_i (x - c_i)^2)``. It is scaled by the canonical *velocity*
  ``v``, not by ``(G - y0)`` nor by ``x``; ``s = (G - y0) / dG`` is a goal-amplitude
  ratio that the sensor unroll leaves at 1 (``dG`` is 0 after ``init``);
* basis centres ``c_i = (1 + alpha_z/2 t_i) exp(-alpha_z/2 t_i)`` with ``t_i =
  linspace(0, 0.5, N)``: the continuous phase at times ``i T / (N - 1)``, i.e. equally
  spaced in time over the movement ``[0, T]``; the last centre is ``7.25 e^-6.25 ~ 0.014``
  (the phase is still far from 0 at ``t = T``). Widths ``D_i = 1 / (0.55 (c_{i+1} -
  c_i))^2``, the last one repeated;
* everything is integrated by explicit Euler with step ``dt``: the phase too.

Their sensor unroll (``unrollBaselineSensoryPrimitiveMatchingDemo.m`` ->
``unrollNominalMultiDimensionalPrimitive.m``) starts at the DMP's ``start`` at rest, sets
``G`` to its ``goal``, uses ``T = dt (n - 1)`` for a demonstration of ``n`` rows and
records ``y`` *before* each ``run`` step, while ``run`` advances ``y`` with the previous
step's velocity. The recorded trace is therefore the explicit-Euler trajectory delayed
by one sample (its first sample repeated).

How this maps onto our DMP core (:mod:`asm_envs.dmp`)
-----------------------------------------------------
With our time constant ``tau = 1 / tau_a = 2 T`` every gain coincides (``alpha = 25``,
``beta = alpha/4``, ``alpha_g = alpha/2``, ``alpha_u = 25``), our phase velocity
``u = tau dp/dt`` *is* their ``v``, their weights carry over unchanged, and our
transformation system and goal evolution (explicit Euler, ``g_0 = y_0`` at rest) are
exactly theirs. Our core differs in the rest, so this module does that part itself:

1. our phase is the exact closed form ``(1 + w t) e^{-w t}``; theirs is Euler-integrated
   (on this trial the two choices move ``S_expected`` by up to about 10 counts in
   primitive 1, so the Euler phase is kept: the weights were fitted on it);
2. our centres are spaced in time over ``[0, tau] = [0, 2T]``; theirs over ``[0, T]``
   (our ``phase_of_normalized_time`` evaluated on ``[0, 0.5]`` gives theirs exactly);
3. our kernels are ``exp(-h (p - c)^2)`` with ``h = 1 / (0.55 spacing)^2``; theirs carry
   an extra 0.5, i.e. ``h = D_i / 2``;
4. the one-sample output delay above.

:func:`unroll_sensor_dmp` therefore computes the authors' phase (:func:`authors_phase`),
basis (:func:`authors_basis`) and forcing (:func:`authors_forcing`), and integrates the
transformation system with our :class:`~asm_envs.dmp.DMP` (zero weights, the forcing
given as its additive per-step input, which enters the ODE exactly as ``f`` does).

Nothing here is fitted or tuned; no module-level state is mutable.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from asm_envs._checks import check_finite, require
from asm_envs.constants import ELECTRODES_PER_FINGER
from asm_envs.dmp import DMP, CanonicalSystem
from asm_envs.errors import DataError
from asm_envs.safe_io import file_sha256, read_npz

from .channel_faults import ChannelFaults, detect_channel_faults

__all__ = [
    "ALPHA_G",
    "ALPHA_V",
    "ALPHA_Z",
    "BETA_V",
    "BETA_Z",
    "CHANNEL_NAMES",
    "DEFAULT_TRIAL_PATH",
    "DEFAULT_TRIAL_ROLL_DEG",
    "DEFAULT_TRIAL_SHA256",
    "DT",
    "HAND208_ROLL_DEG",
    "HAND208_TRIAL_PATH",
    "HAND208_TRIAL_SHA256",
    "MODALITIES",
    "N_BASIS",
    "N_OFFSET_ROWS",
    "PRIMITIVES",
    "SHIPPED_TRIALS",
    "ExpectedTraces",
    "NominalDMP",
    "RealPrimitive",
    "RealTrial",
    "authors_basis",
    "authors_forcing",
    "authors_phase",
    "expected_traces",
    "load_real_trial",
    "unroll_sensor_dmp",
]

#: Row period of the logged trial, s (300 Hz).
DT: float = 1.0 / 300.0
#: Rows per electrode update (the BioTac updates at 100 Hz).
ROWS_PER_UPDATE: int = 3
#: Tactile channel names in the order used everywhere here: LF1..LF19, RF1..RF19.
CHANNEL_NAMES: tuple[str, ...] = tuple(
    f"{finger}{k}" for finger in ("LF", "RF") for k in range(1, ELECTRODES_PER_FINGER + 1))
#: Primitive numbers of the trial (1-based, as in the file).
PRIMITIVES: tuple[int, ...] = (1, 2, 3)
#: Rows of primitive 1 averaged into the authors' offset.
N_OFFSET_ROWS: int = 5
#: The authors' DMP constants (``dcp_franzi.m``).
N_BASIS: int = 25
ALPHA_Z: float = 25.0
BETA_Z: float = ALPHA_Z / 4.0
ALPHA_G: float = ALPHA_Z / 2.0
ALPHA_V: float = ALPHA_Z
BETA_V: float = BETA_Z
#: Regulariser the authors add to each kernel in the forcing-term normaliser.
_PSI_EPS: float = 1e-10
#: Width factor of the authors' kernels relative to the centre spacing.
_WIDTH_SCALE: float = 0.55

#: Nominal-DMP modalities in the file; the first two are the sensor-trace DMPs.
MODALITIES: tuple[str, ...] = ("sense_R_LF", "sense_R_RF", "orientation", "position")
_SENSOR_MODALITIES: tuple[str, str] = ("sense_R_LF", "sense_R_RF")

_DATA_DIR: Path = Path(__file__).resolve().parent.parent / "data" / "real_robot"
#: SHA-256 of the package copy of the trial, checked when it is loaded.
DEFAULT_TRIAL_SHA256 = "3ed3d5a50ce274611c6a6ab0c0d79e68965fa02a00a191e01e287092760267aa"
#: The package copy of the trial (setting 2, board roll +2.5 deg).
DEFAULT_TRIAL_PATH: Path = _DATA_DIR / "scraping_setting2_trial3.npz"
#: Board roll of the default trial, deg: setting 2 in the authors' 1.25 deg steps.
DEFAULT_TRIAL_ROLL_DEG: float = 2.5

#: The package copy of the second real trial: another session and another hand (Barrett
#: hand 208, the authors' commit ``62e52e4``), in the same layout.
HAND208_TRIAL_PATH: Path = _DATA_DIR / "scraping_2019-07_62e52e4_hand208.npz"
#: SHA-256 of :data:`HAND208_TRIAL_PATH`, checked when it is loaded.
HAND208_TRIAL_SHA256 = "5028c50820865db2d6fa46eedd110a7c5f080361bfe14683346fd9e4e709fe14"
#: Board roll of the second trial, deg: *about* +6.25 (setting 5). Not labelled (its path
#: says setting 2); measured from the correction, the real orientation about the roll axis
#: relative to the nominal goal averages +5.5 / +6.3 deg over primitives 2 / 3 (the first
#: trial: +1.5 / +3.0). See ``asm_envs/data/real_robot/README.md``.
HAND208_ROLL_DEG: float = 6.25

#: The shipped real trials, file name -> (path, SHA-256, board roll [deg]).
SHIPPED_TRIALS: Mapping[str, tuple[Path, str, float]] = MappingProxyType({
    DEFAULT_TRIAL_PATH.name: (DEFAULT_TRIAL_PATH, DEFAULT_TRIAL_SHA256, DEFAULT_TRIAL_ROLL_DEG),
    HAND208_TRIAL_PATH.name: (HAND208_TRIAL_PATH, HAND208_TRIAL_SHA256, HAND208_ROLL_DEG),
})

# Expected shape of every field (None: the primitive's row count n).
_PRIM_FIELDS: tuple[tuple[str, tuple[int | None, ...]], ...] = (
    ("sense_LF", (None, ELECTRODES_PER_FINGER)),
    ("sense_RF", (None, ELECTRODES_PER_FINGER)),
    ("orientation", (None, 10)),
    ("position", (None, 9)),
    ("sense_proprio", (None, 7)),
)
_COMMON_DMP_FIELDS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("tau", (1, 1)), ("canonical_sys_order", (1, 1)))
_DMP_FIELDS: tuple[tuple[str, tuple[tuple[str, tuple[int, ...]], ...]], ...] = (
    ("sense_R_LF", (("w", (ELECTRODES_PER_FINGER, N_BASIS)), ("start", (ELECTRODES_PER_FINGER, 1)),
                    ("goal", (ELECTRODES_PER_FINGER, 1)), ("A_learn", (ELECTRODES_PER_FINGER, 1)))),
    ("sense_R_RF", (("w", (ELECTRODES_PER_FINGER, N_BASIS)), ("start", (ELECTRODES_PER_FINGER, 1)),
                    ("goal", (ELECTRODES_PER_FINGER, 1)), ("A_learn", (ELECTRODES_PER_FINGER, 1)))),
    ("orientation", (("w", (3, N_BASIS)), ("start", (4, 1)), ("goal", (4, 1)),
                     ("A_learn", (3, 1)))),
    ("position", (("w", (3, N_BASIS)), ("start_local", (3, 1)), ("goal_local", (3, 1)),
                  ("start_global", (3, 1)), ("goal_global", (3, 1)),
                  ("T_global_to_local_H", (4, 4)), ("T_local_to_global_H", (4, 4)),
                  ("A_learn", (3, 1)))),
)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)  # always a private copy
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------- data types
@dataclass(frozen=True, eq=False)
class NominalDMP:
    """One published nominal DMP (one modality of one primitive), as plain arrays.

    Attributes
    ----------
    modality : str
        ``"sense_R_LF"``, ``"sense_R_RF"`` (expected BioTac traces, counts),
        ``"orientation"`` (quaternion DMP) or ``"position"`` (Cartesian DMP, m).
    primitive : int
        Primitive number, 1-3.
    w : ndarray, shape (n_dims, 25)
        Forcing-term weights, one row per dimension (the authors' layout).
    start, goal : ndarray, shape (n_state,)
        Start and steady-state goal. Sensors: counts, offset-removed. Orientation: unit
        quaternions ``w x y z`` (n_state = 4). Position: the *local* frame in which the
        weights were fitted, m (the global ones are in ``frames``).
    tau : float
        The fitted (mean) movement duration, s, i.e. the ``T`` of the module docstring.
    a_learn : ndarray, shape (n_dims,)
        The authors' ``A_learn`` (their learned amplitude; unused here).
    canonical_sys_order : int
        2 (second-order canonical system) for every DMP of this trial.
    frames : mapping of str to ndarray
        Position only: ``start_global``, ``goal_global`` (3,) m, and the homogeneous
        transforms ``T_global_to_local_H``, ``T_local_to_global_H`` (4, 4). Empty otherwise.
    """

    modality: str
    primitive: int
    w: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    tau: float
    a_learn: np.ndarray
    canonical_sys_order: int
    frames: Mapping[str, np.ndarray]

    @property
    def n_dims(self) -> int:
        """Number of DMP dimensions (rows of ``w``)."""
        return int(self.w.shape[0])


@dataclass(frozen=True, eq=False)
class RealPrimitive:
    """One primitive of the real trial.

    Attributes
    ----------
    index : int
        Primitive number, 1-3.
    dt : float
        Row period, s (1/300).
    n_rows : int
        Number of 300 Hz rows n.
    update_rows : ndarray of int, shape (m,)
        First 300 Hz row of each 100 Hz electrode update (``update_rows[0] = 0``).
    tactile : ndarray, shape (m, 38)
        Electrode counts, one sample per update, channels as :data:`CHANNEL_NAMES`, with the
        logger's own (undocumented) zero.
    tactile_offset_removed : ndarray, shape (m, 38)
        ``tactile - offset`` with the trial's offset (see :class:`RealTrial`), counts.
    quaternion : ndarray, shape (n, 4)
        End-effector orientation, unit quaternion ``w x y z``.
    angular_velocity, angular_acceleration : ndarray, shape (n, 3)
        rad/s and rad/s^2.
    position, velocity, acceleration : ndarray, shape (n, 3)
        m, m/s, m/s^2.
    proprio : ndarray, shape (n, 7)
        The authors' proprioceptive channels, verbatim (meaning undocumented).
    nominal : mapping of str to NominalDMP
        The published nominal DMPs of this primitive, keyed by :data:`MODALITIES`.
    """

    index: int
    dt: float
    n_rows: int
    update_rows: np.ndarray
    tactile: np.ndarray
    tactile_offset_removed: np.ndarray
    quaternion: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    proprio: np.ndarray
    nominal: Mapping[str, NominalDMP]

    @property
    def duration(self) -> float:
        """Duration ``(n_rows - 1) dt``, s: the ``T`` the authors unroll the sensor DMPs over."""
        return (self.n_rows - 1) * self.dt

    @property
    def t(self) -> np.ndarray:
        """Time of each 300 Hz row since the primitive's start, s, shape (n,)."""
        return np.arange(self.n_rows) * self.dt

    @property
    def update_times(self) -> np.ndarray:
        """Time of each electrode update, s, shape (m,)."""
        return self.update_rows * self.dt

    def tactile_rows(self, offset_removed: bool = True) -> np.ndarray:
        """The tactile counts on the 300 Hz rows (each update held until the next).

        This reproduces the file's rows exactly (checked at load time).

        Parameters
        ----------
        offset_removed : bool, default True
            Subtract the trial's offset (the authors' ``S_actual``) or keep the raw counts.

        Returns
        -------
        ndarray, shape (n, 38)
            Counts.
        """
        src = self.tactile_offset_removed if offset_removed else self.tactile
        runs = np.diff(np.append(self.update_rows, self.n_rows))
        return np.repeat(src, runs, axis=0)


@dataclass(frozen=True, eq=False)
class RealTrial:
    """The real trial: three primitives and the authors' tactile offset.

    Attributes
    ----------
    source : str
        Path the trial was read from.
    dt : float
        Row period, s.
    offset : ndarray, shape (38,)
        Mean of the first :data:`N_OFFSET_ROWS` (5) 300 Hz rows of primitive 1, per
        channel, counts: the authors' offset, removed from every primitive.
    primitives : tuple of RealPrimitive
        Primitives 1, 2, 3 in order.
    channel_names : tuple of str
        :data:`CHANNEL_NAMES`.
    faults : ChannelFaults
        Channels that duplicate another or do not move
        (:func:`~asm_envs.calibration.channel_faults.detect_channel_faults` on the raw
        counts of all primitives). :func:`load_real_trial` warns when there are any; no
        target may use them (:attr:`sound_channels`).
    """

    source: str
    dt: float
    offset: np.ndarray
    primitives: tuple[RealPrimitive, ...]
    channel_names: tuple[str, ...] = CHANNEL_NAMES
    faults: ChannelFaults = ChannelFaults((), (), ())

    @property
    def sound_channels(self) -> tuple[str, ...]:
        """The channel names a target may use: every channel but :attr:`faults`' unsound."""
        bad = set(self.faults.unsound)
        return tuple(n for n in self.channel_names if n not in bad)

    def summary(self) -> dict[str, object]:
        """A JSON-ready summary: source, rows per primitive, the offset and the faults."""
        return {"source": self.source,
                "n_rows": {p.index: p.n_rows for p in self.primitives},
                "offset_counts": [float(v) for v in self.offset],
                "channel_names": list(self.channel_names),
                "faults": self.faults.to_dict()}

    def primitive(self, index: int) -> RealPrimitive:
        """Primitive number ``index`` (1-based, as in the paper and the file)."""
        require("index", index, index in PRIMITIVES, f"one of {PRIMITIVES}")
        return self.primitives[PRIMITIVES.index(index)]


@dataclass(frozen=True, eq=False)
class ExpectedTraces:
    """Expected sensor traces of one primitive and the deviation from them.

    All arrays are on the 300 Hz rows of the primitive (shape (n, 38), counts, channels as
    :data:`CHANNEL_NAMES`), the grid on which the authors compute them.

    Attributes
    ----------
    primitive : int
        Primitive number, 1-3.
    t : ndarray, shape (n,)
        Row times, s.
    s_expected : ndarray
        ``S_expected``: the published sensor DMPs unrolled from ``start`` toward ``goal``
        over the primitive's duration (:func:`unroll_sensor_dmp`).
    s_actual : ndarray
        ``S_actual``: the measured counts minus the trial's offset.
    ds : ndarray
        ``dS = S_actual - S_expected``.
    update_rows : ndarray of int, shape (m,)
        First row of each electrode update (see :meth:`at_update_rate`).
    """

    primitive: int
    t: np.ndarray
    s_expected: np.ndarray
    s_actual: np.ndarray
    ds: np.ndarray
    update_rows: np.ndarray

    def at_update_rate(self) -> ExpectedTraces:
        """The same traces sampled once per electrode update (about 100 Hz), shape (m, 38)."""
        r = self.update_rows
        return ExpectedTraces(primitive=self.primitive, t=_frozen(self.t[r]),
                              s_expected=_frozen(self.s_expected[r]),
                              s_actual=_frozen(self.s_actual[r]), ds=_frozen(self.ds[r]),
                              update_rows=self.update_rows)


# ---------------------------------------------------------------------------- loading
def _field(data: Mapping[str, np.ndarray], key: str, shape: tuple[int | None, ...],
           source: str) -> np.ndarray:
    """Field ``key`` as float64, checked for presence, shape and finiteness."""
    if key not in data:
        raise DataError(source, f"missing field {key!r}")
    raw = data[key]
    if raw.dtype.kind not in "biuf":
        raise DataError(source, f"field {key!r} must be numeric, got dtype {raw.dtype}")
    arr = np.asarray(raw, dtype=np.float64)
    ok = arr.ndim == len(shape) and all(s is None or s == a
                                        for s, a in zip(shape, arr.shape, strict=True))
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise DataError(source, f"field {key!r} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise DataError(source, f"field {key!r} must be finite; found {arr[bad]!r} at "
                         f"index {bad}")
    return arr


def _updates(rows: np.ndarray, key: str, source: str) -> tuple[np.ndarray, np.ndarray]:
    """One sample per electrode update from the held 300 Hz rows.

    An update is a maximal run of identical rows (over all 38 channels). Runs must be
    1-4 rows long (2-4 away from the ends: a +-1-row jitter around the nominal 3), and at
    least 90 % of them exactly 3 rows.
    """
    n = rows.shape[0]
    change = np.any(rows[1:] != rows[:-1], axis=1)
    starts = np.concatenate([[0], np.flatnonzero(change) + 1]).astype(np.int64)
    runs = np.diff(np.append(starts, n)).astype(np.int64)  # row counts
    interior = runs[1:-1]
    long_run = int(np.max(runs)) if runs.size else 0
    if long_run > ROWS_PER_UPDATE + 1 or (interior.size and int(interior.min()) < 2):
        raise DataError(source, f"field {key!r} is not held over ~{ROWS_PER_UPDATE} rows "
                         f"per electrode update (run lengths {runs.min()}..{long_run})")
    share = float(np.mean(runs == ROWS_PER_UPDATE))
    if share < 0.9:
        raise DataError(source, f"field {key!r}: only {share:.2f} of the electrode updates "
                         f"span exactly {ROWS_PER_UPDATE} rows (expected >= 0.9)")
    return starts, rows[starts]


def _nominal(data: Mapping[str, np.ndarray], modality: str, spec: tuple, prim: int,
             source: str) -> NominalDMP:
    base = f"nominal_dmp/{modality}/prim{prim}/"
    got = {k: _field(data, base + k, s, source) for k, s in spec + _COMMON_DMP_FIELDS}
    tau = float(got["tau"][0, 0])
    if not tau > 0.0:
        raise DataError(source, f"field {base + 'tau'!r} must be > 0, got {tau!r}")
    order = got["canonical_sys_order"][0, 0]
    if order != 2.0:
        raise DataError(source, f"field {base + 'canonical_sys_order'!r} must be 2 (the "
                         f"2nd-order canonical system), got {order!r}")
    if modality == "position":
        start, goal = got["start_local"][:, 0], got["goal_local"][:, 0]
        frames = {k: _frozen(got[k][:, 0] if got[k].shape[1] == 1 else got[k])
                  for k in ("start_global", "goal_global", "T_global_to_local_H",
                            "T_local_to_global_H")}
    else:
        start, goal = got["start"][:, 0], got["goal"][:, 0]
        frames = {}
    return NominalDMP(modality=modality, primitive=prim, w=_frozen(got["w"]),
                      start=_frozen(start), goal=_frozen(goal), tau=tau,
                      a_learn=_frozen(got["A_learn"][:, 0]), canonical_sys_order=2,
                      frames=MappingProxyType(frames))


def _shipped_sha256(p: Path) -> str | None:
    """The shipped checksum if ``p`` is one of the package copies, else None."""
    for path, sha, _ in SHIPPED_TRIALS.values():
        try:
            if p.resolve() == path:
                return sha
        except (OSError, RuntimeError):  # a looping symlink: the loader reports it
            return None
    return None


def load_real_trial(path: str | os.PathLike[str] | None = None, *,
                    sha256: str | None = None) -> RealTrial:
    """Load the real trial (default: the package copy) and validate every field.

    Parameters
    ----------
    path : str or path-like, optional
        An ``.npz`` archive in the layout of ``asm_envs/data/real_robot/README.md``;
        default :data:`DEFAULT_TRIAL_PATH`. Read with ``allow_pickle=False``, through
        :func:`asm_envs.safe_io.read_npz` (regular files only, sizes bounded).
    sha256 : str, optional
        Expected SHA-256 of the file. Default: the shipped checksum for a package copy
        (:data:`SHIPPED_TRIALS`: :data:`DEFAULT_TRIAL_SHA256`, :data:`HAND208_TRIAL_SHA256`),
        none for another path (the published data carry no checksum of their own; their
        fields are validated either way).

    Returns
    -------
    RealTrial

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    DataError
        (a ``ValueError``) If the file is not a regular npz archive, differs from its
        expected SHA-256, or a field is missing, has the wrong shape, is not finite, or
        (tactile) is not held over about 3 rows per electrode update. The message names
        the file and the field.
    """
    p = DEFAULT_TRIAL_PATH if path is None else Path(os.fspath(path))
    source = str(p)
    if not os.path.lexists(p):  # a dangling or looping symlink is a DataError below
        raise FileNotFoundError(f"real trial file not found: {source}")
    if sha256 is None:
        sha256 = _shipped_sha256(p)
    if sha256 is not None and file_sha256(p) != sha256:
        raise DataError(p, "SHA-256 differs from the published trial's: the file is damaged")
    data = read_npz(p)

    parts: list[dict] = []
    for i in PRIMITIVES:
        key = f"prim{i}/"
        got = {name: _field(data, key + name, shape, source) for name, shape in _PRIM_FIELDS}
        n = got["sense_LF"].shape[0]
        for name, _ in _PRIM_FIELDS:
            if got[name].shape[0] != n:
                raise DataError(source, f"field {key + name!r} has {got[name].shape[0]} "
                                 f"rows, but {key + 'sense_LF'!r} has {n}")
        if n < 3:
            raise DataError(source, f"primitive {i} has {n} rows; at least 3 are needed")
        rows = np.concatenate([got["sense_LF"], got["sense_RF"]], axis=1)
        if not np.array_equal(rows, np.round(rows)):
            raise DataError(source, f"fields {key + 'sense_LF'!r}/{key + 'sense_RF'!r} "
                             "must hold integer counts")
        update_rows, tactile = _updates(rows, key + "sense_LF/sense_RF", source)
        nominal = {m: _nominal(data, m, spec, i, source) for m, spec in _DMP_FIELDS}
        parts.append(dict(index=i, n=n, rows=rows, update_rows=update_rows, tactile=tactile,
                          got=got, nominal=nominal))

    offset = parts[0]["rows"][:N_OFFSET_ROWS].mean(axis=0)
    prims = []
    for part in parts:
        got, n = part["got"], part["n"]
        ori, pos = got["orientation"], got["position"]
        ur = part["update_rows"].copy()
        ur.setflags(write=False)
        prim = RealPrimitive(
            index=part["index"], dt=DT, n_rows=n, update_rows=ur,
            tactile=_frozen(part["tactile"]),
            tactile_offset_removed=_frozen(part["tactile"] - offset),
            quaternion=_frozen(ori[:, 0:4]), angular_velocity=_frozen(ori[:, 4:7]),
            angular_acceleration=_frozen(ori[:, 7:10]), position=_frozen(pos[:, 0:3]),
            velocity=_frozen(pos[:, 3:6]), acceleration=_frozen(pos[:, 6:9]),
            proprio=_frozen(got["sense_proprio"]), nominal=MappingProxyType(part["nominal"]))
        if not np.array_equal(prim.tactile_rows(offset_removed=False), part["rows"]):
            raise AssertionError("internal error: tactile updates do not rebuild the rows")
        prims.append(prim)
    faults = detect_channel_faults(np.concatenate([p.tactile for p in prims]), CHANNEL_NAMES)
    if faults.any:
        # A faulty channel in a target would calibrate the simulator to a wiring fault:
        # say so at load, and keep the names on the trial (RealTrial.sound_channels).
        warnings.warn(f"{source}: {len(faults.unsound)} electrode channels are unsound and "
                      f"left out of every target: {faults.describe()}", UserWarning,
                      stacklevel=2)
    return RealTrial(source=source, dt=DT, offset=_frozen(offset), primitives=tuple(prims),
                     faults=faults)


# ---------------------------------------------------------------------------- authors' DMP
def authors_basis(n_basis: int = N_BASIS, alpha_z: float = ALPHA_Z
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Basis centres and precisions of the authors' 2nd-order canonical system.

    Centres ``c_i = (1 + alpha_z/2 s_i) exp(-alpha_z/2 s_i)``, ``s_i = linspace(0, 0.5, N)``
    (our :meth:`CanonicalSystem.phase_of_normalized_time` on ``[0, 0.5]``): the phase at
    times equally spaced over the movement ``[0, T]``. Precisions ``h_i = 0.5 D_i`` with
    the authors' ``D_i = 1 / (0.55 (c_{i+1} - c_i))^2`` (last one repeated), so that
    ``psi_i(x) = exp(-h_i (x - c_i)^2)`` equals their ``exp(-0.5 D_i (x - c_i)^2)``.

    Parameters
    ----------
    n_basis : int, default 25
        Number of kernels N (>= 2).
    alpha_z : float, default 25
        The gain the authors use to place the centres.

    Returns
    -------
    centers : ndarray, shape (N,)
        Phase units, decreasing from 1 to about 0.014 (for the defaults).
    widths : ndarray, shape (N,)
        Precisions h_i, 1 / phase^2.
    """
    cs = CanonicalSystem(n_basis=n_basis, alpha_u=alpha_z)
    centers = cs.phase_of_normalized_time(np.linspace(0.0, 0.5, cs.n_basis))
    spacing = np.abs(np.diff(centers))
    spacing = np.concatenate([spacing, spacing[-1:]])
    return centers, 0.5 / (_WIDTH_SCALE * spacing) ** 2


def authors_phase(n_steps: int, duration: float, dt: float = DT, *, alpha_v: float = ALPHA_V,
                  beta_v: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The authors' canonical state (x, v), explicit Euler, on ``t_k = k dt``.

    ``x_{k+1} = x_k + dt tau_a v_k``, ``v_{k+1} = v_k + dt tau_a alpha_v (beta_v (0 - x_k)
    - v_k)``, ``x_0 = 1``, ``v_0 = 0``, ``tau_a = 0.5 / duration``. In our convention
    (``tau = 2 duration``) ``x`` is the phase p and ``v`` the phase velocity
    ``u = tau dp/dt``.

    Parameters
    ----------
    n_steps : int
        Number of samples (>= 1).
    duration : float
        Movement duration T, s (> 0).
    dt : float, default 1/300
        Integration step, s (> 0).
    alpha_v : float, default 25
    beta_v : float, optional
        Default ``alpha_v / 4`` (critical damping).

    Returns
    -------
    x, v : ndarray, shape (n_steps,)
        Phase (dimensionless, 1 -> 0) and phase velocity (dimensionless, <= 0).
    """
    require("n_steps", n_steps, isinstance(n_steps, (int, np.integer)) and n_steps >= 1,
            "an integer >= 1")
    duration = check_finite("duration", duration, low=0.0, low_open=True)
    dt = check_finite("dt", dt, low=0.0, low_open=True)
    alpha_v = check_finite("alpha_v", alpha_v, low=0.0, low_open=True)
    beta_v = alpha_v / 4.0 if beta_v is None else check_finite("beta_v", beta_v, low=0.0,
                                                               low_open=True)
    h = dt * 0.5 / duration
    x = np.empty(int(n_steps))
    v = np.empty(int(n_steps))
    xk, vk = 1.0, 0.0
    for k in range(int(n_steps)):
        x[k] = xk
        v[k] = vk
        xk, vk = xk + h * vk, vk + h * alpha_v * (beta_v * (0.0 - xk) - vk)
    return x, v


def authors_forcing(w: np.ndarray, x: np.ndarray, v: np.ndarray,
                    basis: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The authors' forcing term ``f = sum_i psi_i w_i v / sum_i (psi_i + 1e-10)``.

    Scaled by the canonical velocity ``v`` only (the goal-amplitude ratio ``s`` is 1 in
    the nominal unroll).

    Parameters
    ----------
    w : ndarray, shape (D, N)
        Weights, one row per dimension (the file's layout).
    x, v : ndarray, shape (T,)
        Canonical state from :func:`authors_phase`.
    basis : (centers, widths), optional
        Default :func:`authors_basis` with N = ``w.shape[1]``.

    Returns
    -------
    ndarray, shape (T, D)
        Units of the trace (counts for a sensor DMP), like ``alpha_z beta_z (g - y)``.
    """
    w = np.asarray(w, dtype=np.float64)
    require("w.ndim", w.ndim, w.ndim == 2, "2 (D, N)")
    centers, widths = authors_basis(w.shape[1]) if basis is None else basis
    require("basis size", len(centers), len(centers) == w.shape[1] == len(widths),
            f"{w.shape[1]} (columns of w)")
    x = np.asarray(x, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    require("x/v shapes", (x.shape, v.shape), x.ndim == 1 and x.shape == v.shape,
            "equal 1-D shapes")
    d = x[:, None] - centers
    psi = np.exp(-widths * d * d)
    norm = psi.sum(axis=1) + centers.shape[0] * _PSI_EPS
    return (psi @ w.T) * (v / norm)[:, None]


def unroll_sensor_dmp(w: np.ndarray, start: np.ndarray, goal: np.ndarray, n_steps: int,
                      dt: float = DT, *, duration: float | None = None,
                      hold_first_sample: bool = True) -> np.ndarray:
    """Unroll a published DMP the authors' way: from ``start`` at rest toward ``goal``.

    The authors' phase, basis and forcing term (see the module docstring) drive our
    :class:`~asm_envs.dmp.DMP` transformation system and goal evolution with
    ``tau = 2 duration``, which is the authors' system exactly.

    Parameters
    ----------
    w : ndarray, shape (D, N)
        Weights, one row per dimension.
    start, goal : ndarray, shape (D,) or (D, 1)
        Start and steady-state goal (units of the trace, e.g. counts).
    n_steps : int
        Number of output samples (>= 3), e.g. the demonstration's row count.
    dt : float, default 1/300
        Sample period, s.
    duration : float, optional
        Movement duration T, s; default ``(n_steps - 1) dt`` (the authors' choice when
        they unroll over a demonstration's length).
    hold_first_sample : bool, default True
        Reproduce the authors' recorded trace, which is the Euler trajectory delayed by
        one sample (``y[0] = y[1] = start``). ``False`` returns the undelayed Euler
        trajectory ``y_k``, k = 0..n_steps-1.

    Returns
    -------
    ndarray, shape (n_steps, D)
    """
    w = np.asarray(w, dtype=np.float64)
    require("w.ndim", w.ndim, w.ndim == 2, "2 (D, N)")
    n_dims = w.shape[0]
    start = np.asarray(start, dtype=np.float64).reshape(-1)
    goal = np.asarray(goal, dtype=np.float64).reshape(-1)
    require("start.size", start.size, start.size == n_dims, f"{n_dims} (rows of w)")
    require("goal.size", goal.size, goal.size == n_dims, f"{n_dims} (rows of w)")
    require("n_steps", n_steps, isinstance(n_steps, (int, np.integer)) and n_steps >= 3,
            "an integer >= 3")
    dt = check_finite("dt", dt, low=0.0, low_open=True)
    duration = ((int(n_steps) - 1) * dt if duration is None
                else check_finite("duration", duration, low=0.0, low_open=True))
    m = int(n_steps) - 1 if hold_first_sample else int(n_steps)
    x, v = authors_phase(m, duration, dt)
    f = authors_forcing(w, x, v)
    core = DMP(n_dims=n_dims, alpha=ALPHA_Z, beta=BETA_Z, alpha_g=ALPHA_G)
    traj = core.rollout(m, dt, y0=start, goal=goal, tau=2.0 * duration, coupling=f)
    if hold_first_sample:
        return np.vstack([start[None, :], traj.y])
    return traj.y


def expected_traces(trial: RealTrial) -> tuple[ExpectedTraces, ...]:
    """``S_expected`` and ``dS = S_actual - S_expected`` for every primitive of ``trial``.

    ``S_expected`` unrolls the published sensor DMPs (``sense_R_LF``, ``sense_R_RF``) of
    each primitive with :func:`unroll_sensor_dmp` from their ``start`` toward their
    ``goal`` over the primitive's ``n_rows`` (``T = (n_rows - 1) dt``, as the authors do;
    the DMPs' own ``tau`` differs from it by < 1e-4 s). ``S_actual`` is the 300 Hz counts
    minus the trial's offset (the convention the sensor DMPs were fitted on).

    Parameters
    ----------
    trial : RealTrial

    Returns
    -------
    tuple of ExpectedTraces
        One per primitive, in order 1, 2, 3.
    """
    out = []
    for prim in trial.primitives:
        n = prim.n_rows
        s_exp = np.hstack([unroll_sensor_dmp(prim.nominal[m].w, prim.nominal[m].start,
                                             prim.nominal[m].goal, n, prim.dt)
                           for m in _SENSOR_MODALITIES])
        s_act = prim.tactile_rows(offset_removed=True)
        out.append(ExpectedTraces(primitive=prim.index, t=_frozen(prim.t),
                                  s_expected=_frozen(s_exp), s_actual=_frozen(s_act),
                                  ds=_frozen(s_act - s_exp), update_rows=prim.update_rows))
    return tuple(out)
