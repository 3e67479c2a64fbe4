"""The authors' real robot trials as supervised pairs ``(dS, p, u, C_target)``.

A real corrected demonstration (:func:`asm_envs.calibration.load_real_trial`: the default
trial, setting 2, board roll about +2.5 deg, or the second shipped one, hand 208 at about
+6.25 deg, in the same layout) holds both halves of a supervised pair: the 38
BioTac channels, from which :func:`asm_envs.calibration.expected_traces` rebuilds
``dS = S_actual - S_expected``, and the demonstrated orientation, from which the target
coupling term follows by eq. OriDMPCouplingTermExtraction against the published nominal
quaternion DMP of the primitive. :func:`real_pairs` returns them per primitive, in the
form of a simulated dataset (:class:`~asm_envs.datasets.hdf5.PrimitivePairs`, 100 Hz, our
channel order); :func:`real_coupling_target` gives the 300 Hz detail.

This is a **test set**. Nothing here is fitted to it, and no model, knob or selection of
the project may see its coupling term.

Two conventions for ``C_target``
--------------------------------
``"authors"`` reproduces ``dcp_quaternion('batch_compute_target_ct')`` of the authors'
``matlab/cart_dmp/quat_dmp/`` (public repository ``gsutanto/dmp``), the way their dataset
script feeds it (``computeQuatDMPCtTarget`` after
``smoothStartEndQuatTrajectoryBasedOnQuaternion``):

* the orientation is smoothed by a 2nd-order Butterworth low-pass at 1.5 Hz, run
  forwards and backwards, on the rotation vector; primitive 1 is first flattened over its
  first samples and primitive 3 over its last ones (``smoothStartEnd1DPositionProfile``,
  1.5 % padding, 3 % smoothing points); the angular velocity is the forward difference
  ``2 log(Q_{k+1} o Q_k^*) / dt`` of the smoothed orientation, low-passed again, and the
  angular acceleration its central difference;
* their time constant is ``tau_a = 0.5 / T`` with ``T = (n - 1) dt`` the primitive's
  duration, i.e. our ``tau = 2 T``;
* the start is the demo's first sample, the evolving goal starts by the Nemec & Ude rule
  from the first angular velocity and acceleration, the steady-state goal is the DMP's
  goal; the forcing term uses their Euler phase, basis and weights
  (:func:`~asm_envs.calibration.authors_forcing`, amplitude 1).

The authors' published spread of the roll coupling term (std 11.6 in primitive 2 and 7.2
in primitive 3, ``PUBLISHED_C_ROLL_STD``) is in this convention.

``"ours"`` (the default) is the convention of :func:`asm_envs.datasets.pairs.extract_pairs`:
our ``tau = T`` and Euler-consistent differences of the smoothed orientation. Our
coupling term is a residual against the nominal forcing term, and the published weights
define that forcing term only for ``tau = 2 T``. We therefore take the nominal forcing
term in our convention to be the one that reproduces the published DMP's nominal motion:
the published DMP is unrolled (the authors' forcing term driving our quaternion DMP with
``tau = 2 T``, which is their system) from the trial's start state, and ``C_target =
R(Q_demo) - R(Q_nominal)`` with ``R`` the transformation-system residual ``tau^2 domega -
a (b 2 log(Qg o Q^*) - tau omega)`` at ``tau = T``. Integrating our DMP at ``tau = T``
with forcing ``R(Q_nominal)`` and coupling ``C_target`` reproduces the smoothed
demonstration. This is the quantity the feedback models of this project learn, so it is
the one their predictions are scored on. A constant coupling term moves the orientation
by ``C / (a b)`` at rest in either convention, but the velocity and acceleration terms
weigh 2 and 4 times more at ``tau = 2 T``, so the two conventions differ where the
correction moves (on this trial the mean roll term of primitive 2 differs by a factor
of 1.2 to 1.9, depending on the smoothing).

The low-pass of the measured orientation is a separate choice (``smoothing``): the
authors' 1.5 Hz filter (the default, in both conventions) or ours, 10 Hz
(:func:`~asm_envs.datasets.pairs.smooth_pose`). Ours was chosen for the simulator's
contact jitter. On the robot a 10 Hz band keeps a 0.2-0.3 s stick-slip oscillation at
the start of primitive 3, which the ``tau^2 domega`` term turns into peaks of +-80, far
above any correction a human makes; the authors' filter is the one they chose for this
robot's data.

Phase, channels and frames
--------------------------
``p, u`` are our canonical system at ``tau = T`` (exact closed form), the phase our
feedback models take as input: a simulated primitive's ``tau`` is its duration too, so a
phase value means the same fraction of the movement in both. The authors' own Euler
phase ``(x, v)`` at ``tau_a = 0.5 / T`` is kept beside it in :class:`RealCouplingTarget`.

``dS`` is reordered into the simulator's channel order by a finger map
(:data:`FINGER_MAPS`): ``"rf_first"`` puts the real right finger RF on simulated finger 0
(the calibration's choice, :data:`~asm_envs.calibration.dataset_stats.SIM_CHANNEL_NAMES`),
``"lf_first"`` the left one. Electrode numbers 1-19 are the BioTac's own in both.

The robot's base frame has z up (primitive 1 descends 9 cm in z) and primitive 3 strokes
along +y (5.3 cm), as in our world frame, and the authors' roll target is column 4 of
their 6-D ``[position, orientation]`` coupling term (the commented selection
``Ct_target_all[:, 4]`` of ``learn_tactile_feedback_w_PMNN.py``), i.e. orientation
column 1, the rotation about y: our :data:`~asm_envs.constants.ROLL_AXIS`.
``docs/sim_to_real.md`` gives the evidence and the open assumptions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt

from asm_envs._checks import check_choice, check_finite, require
from asm_envs.calibration import (
    CHANNEL_NAMES,
    RealPrimitive,
    RealTrial,
    authors_forcing,
    authors_phase,
    expected_traces,
    load_real_trial,
)
from asm_envs.calibration.dataset_stats import SIM_CHANNEL_NAMES
from asm_envs.calibration.real_trial import ALPHA_Z
from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets.hdf5 import PrimitivePairs
from asm_envs.datasets.pairs import smooth_pose
from asm_envs.dmp import (
    CanonicalSystem,
    QuaternionDMP,
    quat_conj,
    quat_euler_derivatives,
    quat_exp,
    quat_fix_sign_flips,
    quat_log,
    quat_mul,
)

__all__ = [
    "AUTHORS_POSE_CUTOFF_HZ",
    "CONVENTIONS",
    "COUPLED_PRIMITIVES",
    "FINGER_MAPS",
    "OURS_POSE_CUTOFF_HZ",
    "SMOOTHINGS",
    "RealCouplingTarget",
    "authors_smooth_orientation",
    "channel_permutation",
    "coupling_residual",
    "real_coupling_target",
    "real_pairs",
    "relative_rotation",
]

#: Conventions of the coupling term (see the module docstring).
CONVENTIONS: tuple[str, ...] = ("ours", "authors")
#: Low-pass filters of the measured orientation (see :func:`real_coupling_target`).
SMOOTHINGS: tuple[str, ...] = ("authors", "ours", "none")
#: Primitives with a correction (the paper evaluates 2 and 3).
COUPLED_PRIMITIVES: tuple[int, ...] = (2, 3)
#: Low-pass cut-off of the authors' pose smoothing (``low_pass_cutoff_freq_pose``), Hz.
AUTHORS_POSE_CUTOFF_HZ: float = 1.5
#: Low-pass cut-off of our pairs' pose smoothing (``extract_pairs`` default), Hz.
OURS_POSE_CUTOFF_HZ: float = 10.0
#: The authors' ``percentage_padding_pose_and_joint`` and
#: ``percentage_smoothing_points_pose_and_joint`` (percent of the primitive's samples).
_AUTHORS_PADDING_PERCENT: float = 1.5
_AUTHORS_SMOOTHING_PERCENT: float = 3.0
#: The authors' start/end flattening per primitive: 1 the start only, 3 the end only.
_AUTHORS_SMOOTHING_MODE: Mapping[int, str | None] = {1: "start", 2: None, 3: "end"}

#: Finger maps: the real channel names in the simulator's channel order.
FINGER_MAPS: Mapping[str, tuple[str, ...]] = {
    "rf_first": SIM_CHANNEL_NAMES,  # sim finger 0 = RF (the calibration's map)
    "lf_first": CHANNEL_NAMES,  # sim finger 0 = LF (the swapped candidate)
}
_ALPHA = ALPHA_Z
_BETA = ALPHA_Z / 4.0


def channel_permutation(finger_map: str = "rf_first") -> np.ndarray:
    """Indices into the real trial's channels (LF1..LF19, RF1..RF19) in simulator order.

    Parameters
    ----------
    finger_map : {"rf_first", "lf_first"}, default "rf_first"
        Which real finger is simulated finger 0 (see :data:`FINGER_MAPS`).

    Returns
    -------
    ndarray of int, shape (38,)
        ``ds_sim = ds_real[:, perm]``.
    """
    check_choice("finger_map", finger_map, tuple(FINGER_MAPS))
    return np.array([CHANNEL_NAMES.index(n) for n in FINGER_MAPS[finger_map]], dtype=np.int64)


def relative_rotation(Q: np.ndarray, Q_ref: np.ndarray) -> np.ndarray:
    """World-frame rotation vector ``2 log(Q o Q_ref^*)`` per sample, rad, shape (n, 3).

    Column :data:`~asm_envs.constants.ROLL_AXIS` is the roll of ``Q`` relative to
    ``Q_ref`` about world y (the stroke axis).
    """
    return 2.0 * quat_log(quat_mul(np.asarray(Q, dtype=np.float64),
                                   quat_conj(np.asarray(Q_ref, dtype=np.float64))))


# ---------------------------------------------------------------------------- smoothing
def _flatten_ends(x: np.ndarray, mode: str | None, padding_percent: float,
                  smoothing_percent: float) -> np.ndarray:
    """``smoothStartEnd1DPositionProfile`` before its low-pass, per column of ``x`` (n, d).

    The first (or last) ``num_padding`` samples are held at the end value and the next
    ones up to ``num_smoothing_points`` are replaced by a straight line, so that the
    low-passed primitive starts (ends) at rest.
    """
    if mode is None:
        return x
    n = x.shape[0]
    n_pad = max(3, int(round(padding_percent / 100.0 * n)))
    n_smooth = max(n_pad + 3, int(round(smoothing_percent / 100.0 * n)))
    out = np.array(x, dtype=np.float64)
    idx = np.arange(n)
    if mode == "start":
        out[1:n_pad] = out[0]
        keep = np.concatenate([idx[:n_pad], idx[n_smooth:]])
        fill = idx[n_pad:n_smooth]
    else:  # "end"
        out[n - n_pad:n - 1] = out[n - 1]
        keep = np.concatenate([idx[:n - n_smooth], idx[n - n_pad:]])
        fill = idx[n - n_smooth:n - n_pad]
    for d in range(out.shape[1]):
        out[fill, d] = np.interp(fill, keep, out[keep, d])
    return out


def authors_smooth_orientation(Q: np.ndarray, dt: float, *,
                               cutoff_hz: float = AUTHORS_POSE_CUTOFF_HZ,
                               mode: str | None = None,
                               padding_percent: float = _AUTHORS_PADDING_PERCENT,
                               smoothing_percent: float = _AUTHORS_SMOOTHING_PERCENT
                               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The authors' orientation smoothing (``smoothStartEndQuatTrajectoryBasedOnQuaternion``).

    Their filter runs on ``log(Q)`` of the absolute orientation. The trial's tool points
    almost 180 deg away from the base frame (``|w| ~ 0.02``), where the log map is far
    from linear and a sign flip of ``Q`` would break it, so we filter the rotation vector
    relative to the first sample, ``2 log(Q_k o Q_0^*)`` (a few degrees here); over
    angles this small the two are the same low-pass on SO(3).

    Parameters
    ----------
    Q : ndarray, shape (n, 4)
        Unit quaternions ``w x y z``, n >= 10.
    dt : float
        Sample period, s.
    cutoff_hz : float, default 1.5
        Cut-off of the 2nd-order Butterworth filter (run forwards and backwards), Hz.
    mode : {None, "start", "end"}, default None
        Flatten the start or the end first (the authors' modes 1 and 2 of primitives 1
        and 3).
    padding_percent, smoothing_percent : float, default 1.5, 3.0
        The authors' padding and smoothing-point shares, percent of n.

    Returns
    -------
    Q_s : ndarray, shape (n, 4)
        Smoothed orientation.
    omega : ndarray, shape (n, 3)
        Angular velocity, rad/s: forward differences of ``Q_s`` (last one repeated),
        low-passed by the same filter.
    domega : ndarray, shape (n, 3)
        Angular acceleration, rad/s^2: central differences of ``omega``.
    """
    Q = quat_fix_sign_flips(np.asarray(Q, dtype=np.float64))
    require("Q.shape", Q.shape, Q.ndim == 2 and Q.shape[1] == 4 and Q.shape[0] >= 10,
            "(n >= 10, 4)")
    dt = check_finite("dt", dt, low=0.0, low_open=True)
    nyquist = 0.5 / dt
    cutoff_hz = check_finite("cutoff_hz", cutoff_hz, low=0.0, high=nyquist, low_open=True,
                             high_open=True)
    check_choice("mode", mode, (None, "start", "end"))
    b, a = butter(2, cutoff_hz / nyquist)
    pad = 3 * (max(len(a), len(b)) - 1)  # MATLAB filtfilt's edge padding
    r = relative_rotation(Q, Q[0])
    r = _flatten_ends(r, mode, padding_percent, smoothing_percent)
    r = filtfilt(b, a, r, axis=0, padlen=pad)
    Q_s = quat_mul(quat_exp(0.5 * r), Q[0])
    Q_s /= np.linalg.norm(Q_s, axis=1, keepdims=True)
    omega = np.empty((Q_s.shape[0], 3))
    omega[:-1] = relative_rotation(Q_s[1:], Q_s[:-1]) / dt
    omega[-1] = omega[-2]
    omega = filtfilt(b, a, omega, axis=0, padlen=pad)
    domega = np.gradient(omega, dt, axis=0)
    return Q_s, omega, domega


# ---------------------------------------------------------------------------- extraction
def coupling_residual(Q: np.ndarray, omega: np.ndarray, domega: np.ndarray, dt: float,
                      tau: float, goal: np.ndarray) -> np.ndarray:
    """``tau^2 domega - a (b 2 log(Qg o Q^*) - tau omega)`` along a trajectory, (n, 3).

    The part of eq. OriDMPCouplingTermExtraction before the forcing term is subtracted
    (``f + C``), with ``a = 25``, ``b = a / 4``, ``a_g = a / 2``, the evolving goal
    ``Qg`` started by the Nemec & Ude rule from ``Q[0], omega[0], domega[0]`` and
    integrated (Euler on SO(3), as the authors and our core do) toward ``goal``. It is
    :meth:`asm_envs.dmp.QuaternionDMP.coupling_target` of a DMP with zero weights.

    Parameters
    ----------
    Q : ndarray, shape (n, 4)
        Orientation, unit quaternions ``w x y z``.
    omega, domega : ndarray, shape (n, 3)
        Angular velocity (rad/s) and acceleration (rad/s^2), world frame.
    dt : float
        Sample period, s.
    tau : float
        Time constant, s (ours: the duration T; the authors': 2 T).
    goal : ndarray, shape (4,)
        Steady-state goal ``QG``.

    Returns
    -------
    ndarray, shape (n, 3)
        rad (units of ``tau^2`` times an angular acceleration).
    """
    dmp = QuaternionDMP(alpha=_ALPHA, beta=_BETA)  # zero weights: the forcing term is 0
    return dmp.coupling_target(Q, dt, tau=tau, goal=goal, omega=omega, domega=domega)


@dataclass(frozen=True, eq=False)
class RealCouplingTarget:
    """The coupling term of one real primitive on its 300 Hz rows.

    Attributes
    ----------
    primitive : int
        Primitive number, 2 or 3 (1 works too; the paper does not couple it).
    convention : str
        ``"ours"`` or ``"authors"`` (module docstring).
    smoothing : str
        ``"authors"``, ``"ours"`` or ``"none"``: the low-pass of the measured orientation.
    t : ndarray, shape (n,)
        Time since the primitive's start, s.
    duration : float
        ``T = (n - 1) dt``, s.
    tau : float
        Time constant of the extraction, s (``T`` ours, ``2 T`` the authors').
    Q, omega, domega : ndarray, shapes (n, 4), (n, 3), (n, 3)
        The smoothed demonstrated orientation, its angular velocity (rad/s) and
        acceleration (rad/s^2), as used by the extraction.
    Q_nominal : ndarray, shape (n, 4)
        The published nominal DMP unrolled from the demo's start state (the authors'
        forcing term, ``tau = 2 T``).
    forcing : ndarray, shape (n, 3)
        The nominal forcing term in this convention, rad: the authors' ``f`` (authors),
        or the residual of ``Q_nominal`` (ours).
    C : ndarray, shape (n, 3)
        ``C_target``, rad; the roll is column :data:`~asm_envs.constants.ROLL_AXIS`.
    p, u : ndarray, shape (n,)
        Our phase and phase velocity at ``tau = T`` (the feedback models' inputs).
    x_authors, v_authors : ndarray, shape (n,)
        The authors' Euler phase and phase velocity at ``tau_a = 0.5 / T``.
    goal : ndarray, shape (4,)
        The published steady-state goal ``QG``.
    """

    primitive: int
    convention: str
    smoothing: str
    t: np.ndarray
    duration: float
    tau: float
    Q: np.ndarray
    omega: np.ndarray
    domega: np.ndarray
    Q_nominal: np.ndarray
    forcing: np.ndarray
    C: np.ndarray
    p: np.ndarray
    u: np.ndarray
    x_authors: np.ndarray
    v_authors: np.ndarray
    goal: np.ndarray

    @property
    def roll(self) -> np.ndarray:
        """Roll coupling term ``C[:, ROLL_AXIS]``, rad, shape (n,)."""
        return self.C[:, ROLL_AXIS]

    @property
    def roll_deviation_deg(self) -> np.ndarray:
        """Roll of the demo relative to the nominal unroll, deg, shape (n,)."""
        return np.degrees(relative_rotation(self.Q, self.Q_nominal)[:, ROLL_AXIS])


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def real_coupling_target(prim: RealPrimitive, *, convention: str = "ours",
                         smoothing: str = "authors", smoothing_hz: float | None = None
                         ) -> RealCouplingTarget:
    """``C_target`` of one real primitive (eq. OriDMPCouplingTermExtraction), 300 Hz.

    Parameters
    ----------
    prim : RealPrimitive
        A primitive of :func:`~asm_envs.calibration.load_real_trial`.
    convention : {"ours", "authors"}, default "ours"
        Time constant, derivative rule and nominal forcing term (module docstring):
        ``"ours"`` uses ``tau = T``, Euler-consistent differences of the smoothed
        orientation and the residual of the published nominal motion; ``"authors"``
        uses ``tau = 2 T``, their filtered forward/central differences and their forcing
        term.
    smoothing : {"authors", "ours", "none"}, default "authors"
        Low-pass of the measured orientation: the authors' (1.5 Hz on the rotation
        vector, their start/end flattening; see :func:`authors_smooth_orientation`),
        ours (:func:`~asm_envs.datasets.pairs.smooth_pose`, 10 Hz on the quaternion), or
        none (the recording as it is, Euler-consistent differences; for checks).
    smoothing_hz : float, optional
        Override of the cut-off, Hz (default :data:`AUTHORS_POSE_CUTOFF_HZ` or
        :data:`OURS_POSE_CUTOFF_HZ`).

    Returns
    -------
    RealCouplingTarget
    """
    check_choice("convention", convention, CONVENTIONS)
    check_choice("smoothing", smoothing, SMOOTHINGS)
    dt = float(prim.dt)
    n = int(prim.n_rows)
    T = prim.duration
    nominal = prim.nominal["orientation"]
    goal = np.asarray(nominal.goal, dtype=np.float64)
    w = np.asarray(nominal.w, dtype=np.float64)  # (3, 25), the authors' layout
    if smoothing == "authors":
        cut = AUTHORS_POSE_CUTOFF_HZ if smoothing_hz is None else smoothing_hz
        Q, omega, domega = authors_smooth_orientation(
            prim.quaternion, dt, cutoff_hz=cut,
            mode=_AUTHORS_SMOOTHING_MODE.get(prim.index))
    elif smoothing == "ours":
        cut = OURS_POSE_CUTOFF_HZ if smoothing_hz is None else smoothing_hz
        pose = np.concatenate([prim.position, prim.quaternion], axis=1)
        Q = smooth_pose(pose, dt, cut)[:, 3:]
        omega, domega = quat_euler_derivatives(Q, dt)
    else:
        Q = quat_fix_sign_flips(np.asarray(prim.quaternion, dtype=np.float64))
        omega, domega = quat_euler_derivatives(Q, dt)
    if convention == "ours":
        # Our rule: differences that an Euler rollout of our DMP inverts exactly.
        omega, domega = quat_euler_derivatives(Q, dt)
    x, v = authors_phase(n, T, dt)
    f_authors = authors_forcing(w, x, v)
    # The published nominal motion from the demo's start state: the authors' forcing term
    # drives our quaternion DMP at tau = 2 T, which is their transformation system.
    core = QuaternionDMP(alpha=_ALPHA, beta=_BETA)
    nom = core.rollout(n, dt, Q0=Q[0], goal=goal, tau=2.0 * T, omega0=omega[0],
                       domega0=domega[0], coupling=f_authors)
    if convention == "authors":
        tau = 2.0 * T
        forcing = f_authors
        C = coupling_residual(Q, omega, domega, dt, tau, goal) - forcing
    else:
        tau = T
        forcing = coupling_residual(nom.Q, nom.omega, nom.domega, dt, tau, goal)
        C = coupling_residual(Q, omega, domega, dt, tau, goal) - forcing
    p, u = CanonicalSystem().phase(prim.t, T)
    return RealCouplingTarget(
        primitive=int(prim.index), convention=convention, smoothing=smoothing,
        t=_frozen(prim.t), duration=T,
        tau=float(tau), Q=_frozen(Q), omega=_frozen(omega), domega=_frozen(domega),
        Q_nominal=_frozen(nom.Q), forcing=_frozen(forcing), C=_frozen(C), p=_frozen(p),
        u=_frozen(u), x_authors=_frozen(x), v_authors=_frozen(v), goal=_frozen(goal))


def real_pairs(trial: RealTrial | None = None, *, convention: str = "ours",
               finger_map: str = "rf_first", primitives: Sequence[int] = COUPLED_PRIMITIVES,
               smoothing: str = "authors", smoothing_hz: float | None = None
               ) -> dict[int, PrimitivePairs]:
    """The real trial's supervised pairs, one per electrode update (~100 Hz).

    Parameters
    ----------
    trial : RealTrial, optional
        Any trial of :func:`~asm_envs.calibration.load_real_trial`; default its default
        trial (the package copy of setting 2).
    convention : {"ours", "authors"}, default "ours"
        Convention of ``C_target`` (module docstring).
    finger_map : {"rf_first", "lf_first"}, default "rf_first"
        Channel order of ``dS`` (:func:`channel_permutation`).
    primitives : sequence of int, default (2, 3)
        Primitives to return.
    smoothing : {"authors", "ours", "none"}, default "authors"
        Low-pass of the measured orientation (:func:`real_coupling_target`).
    smoothing_hz : float, optional
        Override of its cut-off, Hz.

    Returns
    -------
    dict of int to PrimitivePairs
        ``t`` (s since the primitive's start), ``p, u`` (our phase at ``tau = T``),
        ``dS`` (counts, simulator channel order), ``C_target`` (rad, 3-D, roll in column
        :data:`~asm_envs.constants.ROLL_AXIS`), sampled on the first 300 Hz row of each
        electrode update.
    """
    trial = load_real_trial() if trial is None else trial
    perm = channel_permutation(finger_map)
    traces = {e.primitive: e for e in expected_traces(trial)}
    out: dict[int, PrimitivePairs] = {}
    for i in primitives:
        prim = trial.primitive(int(i))
        ct = real_coupling_target(prim, convention=convention, smoothing=smoothing,
                                  smoothing_hz=smoothing_hz)
        rows = prim.update_rows
        out[int(i)] = PrimitivePairs(t=ct.t[rows], p=ct.p[rows], u=ct.u[rows],
                                     dS=traces[prim.index].ds[rows][:, perm],
                                     C_target=ct.C[rows])
    return out
