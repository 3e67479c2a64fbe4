"""BioTac-like electrode model: contact pressure distribution -> 19 electrode counts per finger.

The model turns what MuJoCo can measure on a compliant fingertip -- the normal force on each
of several small pad geoms, and the total contact force on the fingertip -- into the 19
impedance-electrode signals of a SynTouch BioTac, sampled at 100 Hz as 12-bit counts.

Signal chain, per finger ``f`` and electrode ``k`` (all steps are array operations):

1. **Spatial pressure kernel.** Each pad ``j`` at skin point ``r_j`` with outward normal
   ``n_j`` loads electrode ``k`` (at ``e_k``, normal ``m_k``) through

   ``K_kj = exp(-|e_k - r_j|^2 / (2 sigma^2)) * max(0, m_k . n_j)^gamma``,

   a Gaussian in distance weighted by how squarely the pad faces the electrode. The drive
   is ``d_k = g_n * sum_j K_kj F_j`` [counts], with ``F_j`` the pad's normal force [N].
2. **Shear.** Tangential load drags the skin and the fluid under it toward one side:
   ``s_k = g_s * m_k . t_tan`` [counts], with ``t_tan`` the fingertip's total contact force
   in the sensor frame less its part along the contact face's normal ``n_f`` (the mean
   normal of the finger's pads).
3. **Torsion.** A moment ``T`` about ``n_f`` (through the pad patch's centre ``c``) twists
   the skin along the rotational field ``n_f x (r - c)``: ``q_k = g_t * T * m_k . (n_f x
   (e_k - c)) / R`` with ``R`` the 7 mm skin radius. It loads the lateral electrodes at
   diagonal corners (e.g. 11 and 6 against 1 and 16), which is the pattern of the real
   robot's trial when a board's roll twists the tool in the pinch.
4. **Thin fluid film, read through a divider.** An electrode reads the impedance of the
   conductive fluid film between it and the skin, which grows as ``1 / h`` with the film
   thickness ``h``, through a voltage divider, so the reading is ``1 / (1 + kappa h /
   h0)`` of its span. The drive closes the film linearly, ``x = h / h0 = max(0, 1 - D /
   G)`` with ``D = d_k + s_k + q_k``, and the response relative to the open film is
   ``delta_k = C [1 / (1 + kappa x) - 1 / (1 + kappa)]`` [counts], with ``C = G (1 +
   kappa)^2 / kappa`` so that the small-signal gain is one. The law is convex: a
   compressed electrode responds more than a relieved one (the real trial's loading
   excursions are mostly rises); and it saturates at ``G (1 + kappa)`` once the skin
   closes the film, as face electrodes under a firm grip do.
5. **Sensor electronics.** ``raw = baseline_k + delta_k + drift_k(t)``, low-pass filtered
   (first order, ``lowpass_hz``: the skin and fluid do not pass the fast contact jitter),
   plus white Gaussian noise, rounded and clipped to 12-bit integer counts in
   ``[0, 4095]``. The baselines are a fixed property of each sensor (derived from
   ``sensor_id``, not from the episode seed), the drift is an Ornstein-Uhlenbeck process
   with a slow time constant whose state is drawn per episode.

The defaults are a scripted fit (``asm-envs fit-tactile``) of the gains, film, filter,
noise, drift and the fingers' sensitivity to the statistics of the authors' two real
corrected trials (``asm_envs.calibration``: issue 10's sign-blind statistics and issue
21's electrode pattern): a calibration against measurements, never against a learning
result.

Nothing here knows about the board or its tilt: a tilt reaches these counts only through
the contact forces the physics produces.

Frames follow the BioTac product manual (``asm_envs/data/biotac_electrodes.csv``): +x points
to the distal tip, y is lateral, and the contact face is the -z side.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from types import MappingProxyType
from typing import Any

import numpy as np

from asm_envs._checks import check_finite, check_int, fail, require
from asm_envs.constants import ADC_MAX_COUNTS as MAX_COUNT
from asm_envs.constants import ELECTRODES_PER_FINGER as N_ELECTRODES
from asm_envs.sim import _kernel

_SKIN_RADIUS_M = 0.007  # BioTac skin radius, the length unit of the torsion field


def load_electrodes() -> tuple[np.ndarray, np.ndarray]:
    """Load the BioTac electrode layout shipped with the package.

    Returns
    -------
    positions : ndarray, shape (19, 3)
        Electrode centres in the BioTac sensor frame [m].
    normals : ndarray, shape (19, 3)
        Outward unit normals of the electrodes.
    """
    text = resources.files("asm_envs").joinpath("data/biotac_electrodes.csv").read_text()
    rows = [r for r in csv.reader(line for line in text.splitlines() if not line.startswith("#"))]
    header, body = rows[0], rows[1:]
    cols = {name: i for i, name in enumerate(header)}
    data = np.array([[float(r[cols[c]]) for c in header[1:]] for r in body], dtype=np.float64)
    if data.shape != (N_ELECTRODES, 6):
        raise ValueError(f"biotac_electrodes.csv has shape {data.shape}; expected (19, 6)")
    positions = data[:, 0:3] * 1e-3
    normals = data[:, 3:6] / np.linalg.norm(data[:, 3:6], axis=1, keepdims=True)
    return positions, normals


def default_pad_layout(
    n_along: int = 6,
    n_across: int = 4,
    *,
    skin_radius_m: float = 0.007,
    x_range_m: tuple[float, float] = (-0.0145, 0.0035),
    half_angle_deg: float = 36.0,
    face_angle_deg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Points on a BioTac-shaped skin where the fingertip's contact pads sit.

    The BioTac's contact face is modelled as a cylinder of radius ``skin_radius_m`` about
    the sensor x axis, closed at the distal end (``x > 0``) by a hemisphere of the same
    radius, so distal pads are recessed and tilted toward +x like the real fingertip.
    Pads cover ``n_along`` stations in x and ``n_across`` angles about x, symmetric about
    the direction ``face_angle_deg`` (measured about x from -z toward +y: 0 is the BioTac's
    face, whose normal is -z; +90 and -90 are its +y and -y sides, where the lateral
    electrodes 11-16 and 1-6 sit).

    Parameters
    ----------
    n_along, n_across : int
        Number of pads along the finger axis and across it (each >= 1).
    skin_radius_m : float
        Radius of the skin surface [m].
    x_range_m : (float, float)
        First and last pad station along x [m], sensor frame.
    half_angle_deg : float
        Angular half-span of the pad rows about the face direction [deg], in (0, 90).
    face_angle_deg : float
        Direction about x of the skin patch that touches the object [deg], in [-90, 90].

    Returns
    -------
    positions : ndarray, shape (n_along * n_across, 3)
        Skin-surface points [m] in the sensor frame. A pad sphere of radius ``r`` should be
        centred at ``position - r * normal`` so that its outer surface is the skin.
    normals : ndarray, shape (n_along * n_across, 3)
        Outward unit normals of the skin at those points.
    """
    require("n_along", n_along, n_along >= 1, ">= 1")
    require("n_across", n_across, n_across >= 1, ">= 1")
    require("skin_radius_m", skin_radius_m, skin_radius_m > 0, "> 0")
    require("half_angle_deg", half_angle_deg, 0 < half_angle_deg < 90, "(0, 90)")
    require("face_angle_deg", face_angle_deg, -90 <= face_angle_deg <= 90, "[-90, 90]")
    x0, x1 = x_range_m
    require("x_range_m", x_range_m, x0 < x1 and x1 < skin_radius_m, "x0 < x1 < skin_radius_m")
    xs = np.linspace(x0, x1, n_along) if n_along > 1 else np.array([0.5 * (x0 + x1)])
    half = math.radians(half_angle_deg)
    angles = np.linspace(-half, half, n_across) if n_across > 1 else np.zeros(1)
    angles = angles + math.radians(face_angle_deg)
    x, a = np.meshgrid(xs, angles, indexing="ij")
    x, a = x.ravel(), a.ravel()
    # Direction about the x axis, measured from -z toward +y.
    dy, dz = np.sin(a), -np.cos(a)
    cap = x > 0.0
    radial = np.where(cap, np.sqrt(skin_radius_m**2 - np.where(cap, x, 0.0) ** 2), skin_radius_m)
    positions = np.stack([x, radial * dy, radial * dz], axis=1)
    normals = np.stack([np.where(cap, x, 0.0), radial * dy, radial * dz], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return positions, normals


@dataclass(frozen=True)
class TactileConfig:
    """Parameters of the electrode model, fitted to the authors' real trial.

    The defaults of the gains, film, divider, kernel width, filter, noise, drift and the
    baselines are issue 30's calibration on the robot's grasp (env ids -v2), rounded to 3
    digits: ``docs/records/fit_tactile_v7/fit_pure_torque.json``, made by ``asm-envs
    fit-tactile --out runs/fit_v7_torque --start
    docs/records/fit_tactile_v6/fit_friction_0.3_averaged.json --demos 4 --unrolls 5
    --iterations 80 --popsize 10 --sigma 0.08`` at the edge friction 0.3, a pure-torque
    teacher, averaged loads and matched fingers. It is CMA-ES, inside the sourced ranges
    below, on the distance between the real and simulated statistics tables of
    :mod:`asm_envs.calibration` plus the miss of issue 30's pattern targets on the real
    trials' sound channels (``asm_envs.calibration.pattern``). The filter sits at its low
    bound: a finding, reported in docs/robot_grasp.md with the pattern it misses, not a
    reason to widen a range. :data:`V1_TACTILE` holds the -v1 knobs, fitted on the other
    grasp.

    Ranges
    ------
    Every knob a calibration moves has a physical range with its source in
    :data:`asm_envs.sim.knob_ranges.TACTILE_KNOB_RANGES` (issue 30); each entry below
    names it. A fitted value at a bound is a finding, reported by ``asm-envs fit-tactile``.
    There is no per-finger sensitivity in that table: no measurement on a sound finger
    supports one.

    Attributes
    ----------
    rate_hz : float
        Sample rate [Hz]; the BioTac electrodes are read at 100 Hz.
    kernel_sigma_m : float
        Width of the spatial pressure kernel [m]. 2.41 mm, near the low bound of its
        range: a pad loads mostly the electrode under it (-v1: 4.65 mm).
        Range 2-7 mm: the electrode spacing to the skin radius.
    normal_power : float
        Exponent ``gamma`` on the electrode/pad normal alignment.
    normal_gain : float
        ``g_n``: counts per newton of kernel-weighted pad force. 496: the grip is felt,
        and no electrode sits within 2 % of a rail at any tilt within +-10 deg.
        Range 60-1000 counts/N: the BioTac's 0.01 N resolution at the trials'
        noise, to the largest real rise under the grip. The -v1 value, 13, is
        below it.
    shear_gain : float
        ``g_s``: counts per newton of tangential fingertip force on an electrode whose
        normal lies in the tangential plane. Signed: which way a drag moves the fluid film
        over an electrode is not known a priori; 91.9: a drag of the skin toward an
        electrode raises it, the sign the ablation on the robot's grasp asks for
        (docs/robot_grasp.md; -v1: -684 on the other grasp).
        Range +-1645 counts/N: a 1 N drag moves no electrode beyond the largest
        real rise.
    film_counts : float
        ``G``: the drive that closes the fluid film over an electrode [counts] (see the
        module docstring, step 4). 918: with ``divider_ratio`` it sets the largest rise
        (1854 counts) above rest, which must exceed the largest rise a real electrode
        shows (1645 counts, the second real trial): a measured lower bound.
        Range 100-1500 counts, with the largest rise at least the real one and
        the whole range inside the ADC.
    divider_ratio : float
        ``kappa``: the divider's reference against the open film's impedance; it sets
        how convex the response is (the largest rise is ``kappa`` times the deepest
        fall). 1.02: a nearly symmetric film (-v1: 3.85).
        Range 0.3-10.
    torsion_gain : float
        ``g_t``: counts per N m of torsion about the contact face's normal, for an
        electrode whose normal lies along the skin's rotational drag at one skin radius
        from the contact centre. -22800: the opposite sign to the shear's, as the
        ablation on the robot's grasp asks (a twist that raises the proximal-upper and
        distal-lower corners; docs/robot_grasp.md; -v1: 64200).
        Range +-3.3e5 counts/(N m): a 0.005 N m twist moves no electrode beyond
        the largest real rise.
    torsion_about : {"patch_centre", "pressure_centre"}
        The point about which the contact moment counts as torsion. ``"patch_centre"``
        (the default, as calibrated): the fixed centre of the pad patch, so a shear
        force whose line runs off that centre (the tool's weight carried by one pad row
        more than the other) also counts as twist. ``"pressure_centre"``: the centre of
        the pads' normal forces at each sample, so a shear force acting where the skin
        is pressed drags the skin and only a true moment about the contact twists it
        (issue 21's ablation: no measurable effect on the pattern).
    baseline_counts : (float, float)
        Range of the per-electrode resting values [counts]; the electrode's whole range
        (``-G (1 + kappa) / kappa`` to ``+G (1 + kappa)`` about rest) must fit the ADC.
        (1819, 2019): as low as the film's deepest fall allows (1818 counts), 200 counts
        wide, as the fit rests them.
    sensor_id : int
        Identity of the physical sensor pair; fixes the baselines (not the episode seed).
    lowpass_hz : float
        Cut-off of the first-order filter [Hz]. 5.11 Hz, at the low bound of its range:
        the fit smooths the stroke's 1-5 Hz variation of the fingertip loads, which is
        stronger in the simulation than the real top electrode's fluctuation says (a
        finding; docs/robot_grasp.md; -v1: 49.5 Hz).
        Range 5-50 Hz: up to the Nyquist limit of the 100 Hz sampling.
    noise_std_counts : float
        Standard deviation of the white electronic noise [counts]. 0.0825: the rest of the
        real trial's first-difference noise (0.62-0.70 counts) comes from the contact and
        the 1-count ADC rounding.
        Range 0-0.70 counts: at most the real trials' white noise.
    drift_std_counts : float
        Stationary standard deviation of the slow baseline drift [counts]. 0.0734: a
        per-demo offset this small keeps the pooled PCA at the real trial's few
        dimensions.
        Range 0-2 counts; no measurement on the shipped trials bounds it.
    drift_time_constant_s : float
        Correlation time of the drift (Ornstein-Uhlenbeck) [s].
    finger_sensitivity : tuple of float
        Per finger (finger 0 first), the fraction of the contact drive (pressure, shear
        and torsion) that reaches its electrodes' fluid film, dimensionless in (0, 10].
        Unequal fingers: two BioTacs differ in skin thickness, wear and fluid fill, so the
        same load moves one sensor's film more than the other's. ``(1.0, 1.0)`` is a
        matched pair; the calibration fits it to the real trials' finger asymmetry
        (RF6 against its mirror LF16, issue 21). A finger beyond the tuple's length
        uses 1.0. Default ``(1.0, 1.0)``: no measurement on a sound finger supports
        another value (issue 30; the -v1 ``(1.0, 0.229)`` was fitted in part to the
        hand-208 trial's faulty LF channels).
    electrode_gain : tuple of float, optional
        Per channel (finger-major, ``n_fingers * 19``), a further factor on the drive,
        dimensionless in (0, 10]: the skin's local thickness over each electrode. None
        (default) is 1 everywhere. Session randomisation draws it
        (:mod:`asm_envs.sim.session`).
    baseline_offset_counts : tuple of float, optional
        Per channel, a shift of the resting value [counts] on top of the sensor's
        baselines: a re-seated skin rests elsewhere. None (default) is no shift. It must
        keep the electrode's range inside the ADC.
    mounting : {"barrett", "mirrored"}
        How the electrode layout sits on the finger. ``"barrett"`` (default): as the
        product manual's layout file gives it, which on the robot's grasp puts RF's
        electrodes 1-6 and LF's 11-16 on the middle finger's side
        (docs/robot_grasp.md). ``"mirrored"``: the lateral electrodes mirrored through the
        sensor's x-z plane (1-6 on +y, 11-16 on -y); no rigid mounting with the face toward
        the object gives it, so it is an ablation of the layout file's y convention only.
    """

    rate_hz: float = 100.0
    kernel_sigma_m: float = 0.00241
    normal_power: float = 1.0
    normal_gain: float = 496.0
    shear_gain: float = 91.9
    torsion_gain: float = -22800.0
    film_counts: float = 918.0
    divider_ratio: float = 1.02
    baseline_counts: tuple[float, float] = (1819.0, 2019.0)
    sensor_id: int = 0
    lowpass_hz: float = 5.11
    noise_std_counts: float = 0.0825
    drift_std_counts: float = 0.0734
    drift_time_constant_s: float = 60.0
    torsion_about: str = "patch_centre"
    finger_sensitivity: tuple[float, ...] = (1.0, 1.0)
    electrode_gain: tuple[float, ...] | None = None
    baseline_offset_counts: tuple[float, ...] | None = None
    mounting: str = "barrett"

    def __post_init__(self) -> None:
        # NaN fails every comparison and inf passes "> 0": check_finite rejects both.
        check_finite("rate_hz", self.rate_hz, low=0.0, high=10_000.0, low_open=True)
        check_finite("kernel_sigma_m", self.kernel_sigma_m, low=0.0, high=0.1, low_open=True)
        check_finite("normal_power", self.normal_power, low=0.0, high=100.0)
        check_finite("normal_gain", self.normal_gain, low=0.0, high=1e6)
        check_finite("shear_gain", self.shear_gain, low=-1e6, high=1e6)
        check_finite("torsion_gain", self.torsion_gain, low=-1e8, high=1e8)
        if self.mounting not in MOUNTINGS:
            raise fail("mounting", self.mounting, str(MOUNTINGS), problem="is not supported")
        if self.torsion_about not in TORSION_CENTRES:
            raise fail("torsion_about", self.torsion_about, str(TORSION_CENTRES),
                       problem="is not supported")
        check_finite("film_counts", self.film_counts, low=0.0, high=float(MAX_COUNT),
                     low_open=True)
        check_finite("divider_ratio", self.divider_ratio, low=0.0, high=1e3, low_open=True)
        check_int("sensor_id", self.sensor_id, 0)
        if isinstance(self.baseline_counts, (str, bytes)) \
                or not isinstance(self.baseline_counts, (Sequence, np.ndarray)) \
                or len(self.baseline_counts) != 2:
            raise fail("baseline_counts", self.baseline_counts, "a (lo, hi) pair of counts")
        lo, hi = (check_finite(f"baseline_counts[{i}]", v) for i, v in
                  enumerate(self.baseline_counts))
        top, bottom = self.response_range
        # The electronics map the electrode's whole range into the ADC: nothing clips.
        require(
            "baseline_counts",
            self.baseline_counts,
            bottom <= lo <= hi <= MAX_COUNT - top,
            f"{bottom:.0f} <= lo <= hi <= {MAX_COUNT - top:.0f} (film_counts and "
            "divider_ratio set the electrode's range)",
        )
        nyquist = 0.5 * self.rate_hz
        check_finite("lowpass_hz", self.lowpass_hz, low=0.0, high=nyquist, low_open=True)
        check_finite("noise_std_counts", self.noise_std_counts, low=0.0, high=float(MAX_COUNT))
        check_finite("drift_std_counts", self.drift_std_counts, low=0.0, high=float(MAX_COUNT))
        check_finite("drift_time_constant_s", self.drift_time_constant_s, low=0.0, high=1e6,
                     low_open=True)
        for name in ("finger_sensitivity", "electrode_gain", "baseline_offset_counts"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) \
                    or len(value) == 0:
                raise fail(name, value, "a non-empty sequence of numbers")
            if name == "baseline_offset_counts":
                vals = tuple(check_finite(f"{name}[{i}]", v, low=-float(MAX_COUNT),
                                          high=float(MAX_COUNT)) for i, v in enumerate(value))
            else:
                vals = tuple(check_finite(f"{name}[{i}]", v, low=0.0, high=10.0, low_open=True)
                             for i, v in enumerate(value))
            # frozen dataclass: store a hashable tuple of floats whatever was passed
            object.__setattr__(self, name, vals)

    @property
    def response_range(self) -> tuple[float, float]:
        """Largest rise and deepest fall of the film response [counts], both >= 0."""
        return film_response_range(self.film_counts, self.divider_ratio)


#: Allowed :attr:`TactileConfig.torsion_about`.
TORSION_CENTRES = ("patch_centre", "pressure_centre")
#: Allowed :attr:`TactileConfig.mounting`.
MOUNTINGS = ("barrett", "mirrored")

#: The -v1 electrode model (issue 21's calibration on the -v1 grasp, env ids -v1): the
#: TactileConfig fields issue 30 changed. ``dataclasses.replace(TactileConfig(),
#: **V1_TACTILE)`` builds it, for ablations.
V1_TACTILE: Mapping[str, Any] = MappingProxyType({
    "kernel_sigma_m": 0.00465, "normal_gain": 13.0, "shear_gain": -684.0,
    "torsion_gain": 64200.0, "film_counts": 581.0, "divider_ratio": 3.85,
    "baseline_counts": (732.0, 932.0), "lowpass_hz": 49.5, "noise_std_counts": 0.313,
    "drift_std_counts": 0.484, "finger_sensitivity": (1.0, 0.229)})


def film_response_range(film_counts: float, divider_ratio: float) -> tuple[float, float]:
    """Largest rise ``G (1 + kappa)`` and deepest fall ``G (1 + kappa) / kappa`` [counts].

    Parameters
    ----------
    film_counts : float
        ``G``, the drive that closes the film [counts].
    divider_ratio : float
        ``kappa``, the divider's reference against the open film's impedance.
    """
    top = film_counts * (1.0 + divider_ratio)
    return top, top / divider_ratio


class BioTacArray:
    """Electrode signals of ``n_fingers`` BioTac-like fingertips (see the module docstring).

    Parameters
    ----------
    pad_positions : ndarray, shape (n_pads, 3) or (n_fingers, n_pads, 3)
        Skin points of the contact pads in each sensor frame [m]: one layout for every
        finger, or one per finger (fingers that touch the object with different sides).
    pad_normals : ndarray, same shape as ``pad_positions``
        Outward unit normals at those points.
    config : TactileConfig
        Model parameters.
    n_fingers : int
        Number of fingertips; output channels are finger-major (finger 0's 19 first).
    compiled : bool, optional
        Run :meth:`sample` (with contact torques) in the numba kernel of
        :mod:`asm_envs.sim._kernel`, which gives the numpy path's counts bit for bit;
        default: when numba is importable and ``ASM_ENVS_DMP_NUMBA`` is not ``"0"``.

    Notes
    -----
    The shear term uses the tangential part of the fingertip force with respect to each
    finger's contact face, whose normal is the mean outward normal of its pads: the
    normal part is the grip itself, which the pressure kernel already carries.
    """

    def __init__(
        self,
        pad_positions: np.ndarray,
        pad_normals: np.ndarray,
        config: TactileConfig | None = None,
        n_fingers: int = 2,
        *,
        compiled: bool | None = None,
    ) -> None:
        require("n_fingers", n_fingers, n_fingers >= 1, ">= 1")
        if compiled is None:
            compiled = _kernel.enabled()
        elif compiled and not _kernel.enabled():
            raise ValueError("compiled=True needs numba (and ASM_ENVS_DMP_NUMBA != '0')")
        #: True when :meth:`sample` runs in the numba kernel, else in numpy.
        self.compiled = bool(compiled)
        pos = np.asarray(pad_positions, dtype=np.float64)
        nrm = np.asarray(pad_normals, dtype=np.float64)
        if pos.ndim == 2:
            pos = np.broadcast_to(pos, (n_fingers, *pos.shape))
        if nrm.ndim == 2:
            nrm = np.broadcast_to(nrm, (n_fingers, *nrm.shape))
        if pos.ndim != 3 or pos.shape[0] != n_fingers or pos.shape[2] != 3:
            raise ValueError(f"pad_positions has shape {np.shape(pad_positions)}; expected "
                             f"(n_pads, 3) or ({n_fingers}, n_pads, 3)")
        if nrm.shape != pos.shape:
            raise ValueError(
                f"pad_normals has shape {np.shape(pad_normals)}; expected {pos.shape}"
            )
        self.config = config if config is not None else TactileConfig()
        self.n_fingers = n_fingers
        self.n_pads = pos.shape[1]
        self.n_channels = n_fingers * N_ELECTRODES
        cfg = self.config
        e_pos, e_nrm = load_electrodes()
        if cfg.mounting == "mirrored":
            flip = np.array([1.0, -1.0, 1.0])
            e_pos, e_nrm = e_pos * flip, e_nrm * flip
        nrm = nrm / np.linalg.norm(nrm, axis=2, keepdims=True)
        # (n_fingers, n_pads, 19): one batched product per sample does the kernel.
        dist2 = ((pos[:, :, None, :] - e_pos[None, None, :, :]) ** 2).sum(-1)
        align = np.clip(nrm @ e_nrm.T, 0.0, None) ** cfg.normal_power
        self._pressure_kernel = cfg.normal_gain * np.exp(
            -dist2 / (2.0 * cfg.kernel_sigma_m**2)) * align
        face = nrm.mean(axis=1)
        face /= np.linalg.norm(face, axis=1, keepdims=True)
        #: Outward normal of each finger's contact face, sensor frame, (n_fingers, 3).
        self.face_normals = face
        tangential = np.eye(3)[None] - face[:, :, None] * face[:, None, :]
        # (n_fingers, 3, 19): shear drive = tangential force . electrode normal.
        self._shear_kernel = cfg.shear_gain * tangential @ e_nrm.T
        # Torsion about the face normal through the contact centre drags the skin along
        # the rotational field n_f x (r - c); electrode k sees its component along m_k,
        # in units of the skin radius so that the gain is per N m of torsion.
        centre = pos.mean(axis=1)
        #: Centre of each finger's pad patch, sensor frame [m], (n_fingers, 3).
        self.contact_centres = centre
        #: Skin points of the pads in each sensor frame [m], (n_fingers, n_pads, 3).
        self.pad_positions = np.ascontiguousarray(pos)
        self._about_pressure = cfg.torsion_about == "pressure_centre"
        lever = e_pos[None, :, :] - centre[:, None, :]
        field_dir = np.cross(face[:, None, :], lever) / _SKIN_RADIUS_M
        self._torsion_kernel = cfg.torsion_gain * np.einsum("fki,ki->fk", field_dir, e_nrm)
        # Unequal fingers and the skin over each electrode scale the whole drive (pressure,
        # shear and torsion alike): they set how much of the load reaches the film.
        sens = np.ones(n_fingers)
        n_given = min(n_fingers, len(cfg.finger_sensitivity))
        sens[:n_given] = cfg.finger_sensitivity[:n_given]
        gain = sens[:, None] * self._channel_values(cfg.electrode_gain, "electrode_gain", 1.0)
        self._pressure_kernel = self._pressure_kernel * gain[:, None, :]
        self._shear_kernel = self._shear_kernel * gain[:, None, :]
        self._torsion_kernel = self._torsion_kernel * gain
        baseline_rng = np.random.default_rng(np.random.SeedSequence([cfg.sensor_id, 19]))
        self.baseline = baseline_rng.uniform(*cfg.baseline_counts, size=(n_fingers, N_ELECTRODES))
        if cfg.baseline_offset_counts is not None:
            self.baseline = self.baseline + self._channel_values(
                cfg.baseline_offset_counts, "baseline_offset_counts", 0.0)
            top, bottom = cfg.response_range
            if np.any(self.baseline < bottom) or np.any(self.baseline > MAX_COUNT - top):
                raise ValueError(
                    f"baseline_offset_counts moves a resting value outside [{bottom:.0f}, "
                    f"{MAX_COUNT - top:.0f}] counts, where the electrode's range would clip")
        dt = 1.0 / cfg.rate_hz
        self._alpha = 1.0 - math.exp(-2.0 * math.pi * cfg.lowpass_hz * dt)
        self._drift_decay = math.exp(-dt / cfg.drift_time_constant_s)
        self._drift_step = cfg.drift_std_counts * math.sqrt(1.0 - self._drift_decay**2)
        self._filtered = np.zeros((n_fingers, N_ELECTRODES))
        self._drift = np.zeros((n_fingers, N_ELECTRODES))
        self._rng: np.random.Generator | None = None
        self._primed = False
        # the compiled sample's buffers and constants (C-contiguous, as the kernel reads them)
        self._z = np.empty((2, n_fingers, N_ELECTRODES))
        self._kernels = tuple(np.ascontiguousarray(a) for a in (
            self._pressure_kernel, self._shear_kernel, self._torsion_kernel,
            self.contact_centres, self.face_normals, self.baseline))
        g, k = cfg.film_counts, cfg.divider_ratio
        # the scalars exactly as the numpy path computes them (_film, sample_sequence)
        self._film_args = (g, k, g * (1.0 + k) ** 2 / k, self._drift_decay,
                           self._drift_step, self._alpha, cfg.noise_std_counts,
                           float(MAX_COUNT))

    def _channel_values(self, values: tuple[float, ...] | None, name: str, default: float
                        ) -> np.ndarray:
        """``values`` (one per channel, finger-major) as (n_fingers, 19); None -> ``default``."""
        if values is None:
            return np.full((self.n_fingers, N_ELECTRODES), default)
        if len(values) != self.n_channels:
            raise ValueError(f"TactileConfig.{name} has {len(values)} values; expected "
                             f"{self.n_channels} (one per channel)")
        return np.asarray(values, dtype=np.float64).reshape(self.n_fingers, N_ELECTRODES)

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new episode: draw the drift state and clear the filter.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of the episode's drift and noise; derive it from the episode seed.
        """
        self._rng = rng
        self._drift[:] = rng.normal(0.0, self.config.drift_std_counts, self._drift.shape)
        self._primed = False

    def torsion(self, shear_forces: np.ndarray, contact_torques: np.ndarray) -> np.ndarray:
        """Torque about each face normal through its contact centre [N m], (..., n_fingers).

        Parameters
        ----------
        shear_forces : ndarray, shape (..., n_fingers, 3)
            Total contact force on each fingertip, sensor frame [N].
        contact_torques : ndarray, shape (..., n_fingers, 3)
            Contact torque on each fingertip about its sensor origin, sensor frame [N m].
        """
        f = np.asarray(shear_forces, dtype=np.float64)
        tau = np.asarray(contact_torques, dtype=np.float64)
        about_centre = tau - np.cross(self.contact_centres, f)
        return np.einsum("...fi,fi->...f", about_centre, self.face_normals)

    def torque_about_pressure_centre(self, pad_normal_forces: np.ndarray,
                                     shear_forces: np.ndarray, contact_torques: np.ndarray
                                     ) -> np.ndarray:
        """The contact torque shifted so that :meth:`torsion` takes it about the pressure centre.

        :meth:`torsion` returns ``(tau - c x f) . n_f`` about the fixed patch centre
        ``c``; with ``tau' = tau - (p - c) x f``, where ``p`` is the centre of the pads'
        normal forces, it returns ``(tau - p x f) . n_f``. A finger without pad load keeps
        ``p = c``.

        Parameters
        ----------
        pad_normal_forces : ndarray, shape (..., n_fingers, n_pads)
            Normal force on each pad [N].
        shear_forces : ndarray, shape (..., n_fingers, 3)
            Total contact force on each fingertip, sensor frame [N].
        contact_torques : ndarray, shape (..., n_fingers, 3)
            Contact torque about each sensor origin, sensor frame [N m].

        Returns
        -------
        ndarray, shape (..., n_fingers, 3)
        """
        f = np.asarray(pad_normal_forces, dtype=np.float64)
        load = f.sum(axis=-1, keepdims=True)  # (..., n_fingers, 1)
        safe = np.where(load > 0.0, load, 1.0)
        weighted = np.einsum("...fp,fpi->...fi", f, self.pad_positions) / safe
        centre = np.where(load > 0.0, weighted, self.contact_centres)
        shift = centre - self.contact_centres
        return np.asarray(contact_torques, dtype=np.float64) - np.cross(
            shift, np.asarray(shear_forces, dtype=np.float64))

    def response(self, pad_normal_forces: np.ndarray, shear_forces: np.ndarray,
                 contact_torques: np.ndarray | None = None) -> np.ndarray:
        """Noise-free saturated electrode response ``delta`` [counts], before electronics.

        Parameters
        ----------
        pad_normal_forces : ndarray, shape (..., n_fingers, n_pads)
            Normal force on each pad [N] (>= 0); leading axes are a batch (e.g. time).
        shear_forces : ndarray, shape (..., n_fingers, 3)
            Total contact force on each fingertip in its sensor frame [N].
        contact_torques : ndarray, shape (..., n_fingers, 3), optional
            Contact torque on each fingertip about its sensor origin [N m]; None means no
            torsion.

        Returns
        -------
        ndarray, shape (..., n_fingers, 19)
        """
        f = np.asarray(pad_normal_forces, dtype=np.float64)
        t = np.asarray(shear_forces, dtype=np.float64)
        if contact_torques is not None and self._about_pressure:
            contact_torques = self.torque_about_pressure_centre(f, t, contact_torques)
        drive = (np.einsum("...fp,fpk->...fk", f, self._pressure_kernel)
                 + np.einsum("...fi,fik->...fk", t, self._shear_kernel))
        if contact_torques is not None:
            drive = drive + self.torsion(t, contact_torques)[..., None] * self._torsion_kernel
        return self._film(drive)

    def _film(self, drive: np.ndarray) -> np.ndarray:
        """The film-and-divider law of step 4 [counts]."""
        g, k = self.config.film_counts, self.config.divider_ratio
        x = np.maximum(1.0 - drive / g, 0.0)  # film thickness ratio h / h0
        span = g * (1.0 + k) ** 2 / k
        return span * (1.0 / (1.0 + k * x) - 1.0 / (1.0 + k))

    def sample(self, pad_normal_forces: np.ndarray, shear_forces: np.ndarray,
               contact_torques: np.ndarray | None = None, *,
               out: np.ndarray | None = None) -> np.ndarray:
        """One 100 Hz sample of all channels as 12-bit integer counts.

        Parameters
        ----------
        pad_normal_forces : ndarray, shape (n_fingers, n_pads)
            Normal force on each pad [N].
        shear_forces : ndarray, shape (n_fingers, 3)
            Total contact force on each fingertip in its sensor frame [N].
        contact_torques : ndarray, shape (n_fingers, 3), optional
            Contact torque on each fingertip about its sensor origin [N m].
        out : ndarray of int32, shape (n_fingers * 19,), optional
            Where to write the counts (no allocation); returned.

        Returns
        -------
        ndarray of int32, shape (n_fingers * 19,)
            Counts in [0, 4095], finger 0 first.
        """
        if self.compiled and contact_torques is not None:
            return self._sample_compiled(pad_normal_forces, shear_forces, contact_torques, out)
        counts = self.sample_sequence(np.asarray(pad_normal_forces)[None],
                                    np.asarray(shear_forces)[None],
                                    None if contact_torques is None
                                    else np.asarray(contact_torques)[None])[0]
        if out is None:
            return counts
        out[:] = counts
        return out

    def sample_into(self, pad_normal_forces: np.ndarray, shear_forces: np.ndarray,
                    contact_torques: np.ndarray, out: np.ndarray) -> None:
        """:meth:`sample` into ``out`` in the numba kernel, without argument checks.

        For a caller that owns correctly shaped buffers (the simulator's 100 Hz pass):
        C-contiguous float64 ``(n_fingers, n_pads)``, ``(n_fingers, 3)``, ``(n_fingers, 3)``
        and a contiguous int32 ``out`` of ``n_fingers * 19``. Without :attr:`compiled` it is
        :meth:`sample` (numpy) copied into ``out``.
        """
        if not self.compiled:
            out[:] = self.sample(pad_normal_forces, shear_forces, contact_torques)
            return
        if self._rng is None:
            raise RuntimeError("BioTacArray.sample called before reset(rng)")
        if self._about_pressure:
            contact_torques = self.torque_about_pressure_centre(
                pad_normal_forces, shear_forces, contact_torques)
        # The same draw as sample_sequence's standard_normal((1, 2, n_fingers, 19)): the
        # generator fills the buffer in C order, drift innovations first, then the noise.
        self._rng.standard_normal(out=self._z)
        _kernel.tactile_sample(pad_normal_forces, shear_forces, contact_torques,
                               *self._kernels, self._drift, self._filtered, self._z,
                               self._primed, *self._film_args, out)
        self._primed = True

    def _sample_compiled(self, pad_normal_forces: np.ndarray, shear_forces: np.ndarray,
                         contact_torques: np.ndarray, out: np.ndarray | None) -> np.ndarray:
        """:meth:`sample` in the numba kernel: the same counts, drift and filter state."""
        if self._rng is None:
            raise RuntimeError("BioTacArray.sample called before reset(rng)")
        shape = (self.n_fingers, self.n_pads)
        f = np.ascontiguousarray(pad_normal_forces, dtype=np.float64)
        t = np.ascontiguousarray(shear_forces, dtype=np.float64)
        q = np.ascontiguousarray(contact_torques, dtype=np.float64)
        if f.shape != shape or t.shape != (self.n_fingers, 3) or q.shape != t.shape:
            raise ValueError(f"pad forces {f.shape}, fingertip forces {t.shape} and torques "
                             f"{q.shape} must be {shape}, ({self.n_fingers}, 3), "
                             f"({self.n_fingers}, 3)")
        if out is None:
            out = np.empty(self.n_channels, dtype=np.int32)
        elif out.dtype != np.int32 or out.shape != (self.n_channels,) \
                or not out.flags.c_contiguous:
            raise ValueError(f"out must be a contiguous int32 array of shape "
                             f"({self.n_channels},)")
        self.sample_into(f, t, q, out)
        return out

    def sample_sequence(self, pad_normal_forces: np.ndarray, shear_forces: np.ndarray,
                        contact_torques: np.ndarray | None = None) -> np.ndarray:
        """``T`` successive 100 Hz samples, as ``T`` calls of :meth:`sample` would give.

        The electrode response of all samples is one batched array operation; only the
        recursive electronics (drift, low-pass) step through the samples. Each sample
        draws its drift innovation, then its noise, from the episode's generator, in the
        order :meth:`sample` draws them.

        Parameters
        ----------
        pad_normal_forces : ndarray, shape (T, n_fingers, n_pads)
            Normal force on each pad per sample [N].
        shear_forces : ndarray, shape (T, n_fingers, 3)
            Total contact force on each fingertip per sample, sensor frame [N].
        contact_torques : ndarray, shape (T, n_fingers, 3), optional
            Contact torque on each fingertip about its sensor origin [N m].

        Returns
        -------
        ndarray of int32, shape (T, n_fingers * 19)
            Counts in [0, 4095], finger 0 first.
        """
        if self._rng is None:
            raise RuntimeError("BioTacArray.sample called before reset(rng)")
        delta = self.response(pad_normal_forces, shear_forces, contact_torques)
        n = delta.shape[0]
        z = self._rng.standard_normal((n, 2, *self._drift.shape))
        noise = self.config.noise_std_counts
        out = np.empty((n, self.n_channels), dtype=np.int32)
        for i in range(n):
            self._drift *= self._drift_decay
            self._drift += self._drift_step * z[i, 0]
            raw = self.baseline + delta[i] + self._drift
            if self._primed:
                self._filtered += self._alpha * (raw - self._filtered)
            else:
                # Start the filter at its input, as a sensor that has been powered for a while.
                self._filtered[:] = raw
                self._primed = True
            noisy = self._filtered + noise * z[i, 1]
            out[i] = np.clip(np.rint(noisy), 0, MAX_COUNT).ravel()
        return out

