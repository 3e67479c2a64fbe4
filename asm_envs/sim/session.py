"""Session-level randomisation: what changes when the robot is set up again.

The two real trials (``asm_envs.calibration.real_trial.load_real_trial()`` at +2.5 deg and
``load_real_trial(HAND208_TRIAL_PATH)`` at about +6.25 deg, another session on another
hand) differ 4.4x (primitive 2) and 5.7x (primitive 3) in the RMS of ``dS``, while the
tilt alone accounts for about 2.5x (the simulator's own ratio between the two tilts,
one session: 2.50 / 2.88). The rest is the session: the skin re-seated over the
electrodes, another grasp, the tool held elsewhere. A model trained on one simulated
session never sees that; drawing a session per episode (or per demo) is how the field
handles it, as domain randomisation of the sensor and the grasp.

A session, drawn by :func:`sample_session` around the :class:`~asm_envs.sim.SimConfig` it
is given (never around hard-coded values, so it follows any recalibration of the
defaults), perturbs:

* per electrode, the drive gain (:attr:`TactileConfig.electrode_gain`, multiplicative,
  log-normal) and the resting value (:attr:`TactileConfig.baseline_offset_counts`,
  additive, normal; clipped so that every resting value stays in the ADC-safe range);
* per finger, the sensitivity (:attr:`TactileConfig.finger_sensitivity`, multiplicative,
  log-normal, independent per finger: it changes both the fingers' common scale and
  their ratio);
* the grip force (:attr:`SceneConfig.grip_force`, multiplicative, uniform);
* the tool's place in the grasp (:attr:`SceneConfig.blade_offset`, additive, normal,
  clipped to the adapter).

Every Gaussian draw is truncated at :attr:`SessionRandomization.clip_sigma` standard
deviations, so that no rare session leaves the range the physics was checked in (grip
4.5 and 7.5 N with the blade 3 mm off either way, at -10 and +10 deg: stable, 0.6 mm of
slip, as with the defaults).

Nothing here reads the board's tilt: a session changes the sensor and the grasp, and the
tilt still reaches the counts only through the contact forces the physics produces.

Measured numbers quoted below come from the two shipped real trials (``dS`` as the
authors compute it, :func:`asm_envs.calibration.real_trial.expected_traces`, sampled
once per electrode update) and, for the tilt's own share, from 4 + 4 simulated corrected
demos at 2.5 and 6.25 deg with the default configuration of the time (issue 21, item 4).

What it does to ``dS``
----------------------
The shipped skill's ``S_expected`` is fitted once, in the default session, while on the
robot each session comes with its own (each shipped real trial carries its session's
sensor DMPs). Against the shipped one, a drawn session also moves the *nominal* response
away from ``S_expected``: measured at 0 deg with the default ranges (4 sessions, corrected
demos), the RMS of ``dS`` is then 75-118 counts in primitive 2 and 42-115 in primitive 3,
against 4 and 6 without randomisation, mostly from the electrode gains and the finger
sensitivity scaling the large contact response of the nominal skill (each alone 67-92 and
34-59 counts in primitive 2; the resting shifts 18-30, the grip 8-18, the blade offset
4-8). So a demo or an episode run in a drawn session takes its ``dS`` against that
session's own ``S_expected``, made as the skill's is, from the same plan unrolled in the
session (:func:`asm_envs.demos.session_expected_skill`; the datasets' and the envs'
``randomize_sessions`` do this): then the RMS at 0 deg is 3.2-6.7 counts per demo in
primitive 2 and 5.3-7.2 in primitive 3 (4 sessions), as without randomisation. Relative
to the same session's own 0 deg demo, the deviation's scale varies 1.7-2.6x from session
to session at a tilt, and doubles from 2.5 to 6.25 deg (2.1 / 2.3x).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from asm_envs._checks import check_finite, fail, require
from asm_envs.constants import ADC_MAX_COUNTS, N_FINGERS, N_TACTILE_CHANNELS
from asm_envs.sim.scene import SceneConfig, pad_layout
from asm_envs.sim.simulator import SimConfig
from asm_envs.sim.tactile import BioTacArray, TactileConfig

__all__ = [
    "NO_SESSION_RANDOMIZATION",
    "SessionRandomization",
    "resolve_session_randomization",
    "sample_session",
    "session_values",
]

#: Margin [counts] kept between a drawn resting value and the ADC-safe limits, so that
#: rounding in ``baseline + offset`` cannot put it a hair outside (BioTacArray raises).
_SAFE_MARGIN_COUNTS = 1e-6


@dataclass(frozen=True)
class SessionRandomization:
    """The ranges of a session draw (see :func:`sample_session`); each 0 switches its part off.

    Attributes
    ----------
    electrode_gain_log_std : float
        Standard deviation of ``ln`` of each channel's drive factor (log-normal, median 1),
        dimensionless, in [0, 2]. Default 0.35. Measured: over the 16 channels with an
        RMS ``dS`` above 3 counts in both real trials, the per-electrode ratio of the RMS
        ``dS`` (6.25 deg trial / 2.5 deg trial) has a log standard deviation of 0.64
        (primitive 2) and 0.62 (primitive 3), around a median ratio of 2.09 / 2.01. That
        spread holds the tilt's reshaping of the pattern and two sessions' gains. The
        simulator's tilt alone (one session, 2.5 against 6.25 deg) reshapes it by a log
        standard deviation of 0.17 / 0.43; what is left, ``sqrt(0.64^2 - 0.17^2)`` and
        ``sqrt(0.62^2 - 0.43^2)``, is the difference of two independent sessions, so one
        session's is that over ``sqrt(2)``: 0.44 / 0.32. 0.35 lies between (a judgement:
        one pair of sessions, and the weak channels' noise inflates the spread).
    baseline_offset_std_counts : float
        Standard deviation of each channel's shift of its resting value [counts], in
        [0, 4095]. Default 24. Measured: the resting values (the authors' offset, the
        mean of the first 5 rows with the tool held in free air) of the two real trials
        correlate at 0.84 over the 38 channels (the same electrodes' pattern: RF1 -330 and
        -266 counts), and their difference has a standard deviation of 33.4 counts over
        the channels (mean -1.1: no common shift; robust estimate 1.4826 MAD = 22), so one
        session's is ``33.4 / sqrt(2) = 24``. The BioTac's electrodes read impedances
        through its conductive fluid, so re-seating the skin or a change of fluid moves
        each electrode's resting value (the sensor's principle; the magnitude is the
        measurement above). The dataset's ``dS`` is ``S_actual - S_expected`` without an
        offset removal, so a shift shows in ``dS`` as a constant per channel. With the
        default ``baseline_counts`` (240-440) the lowest resting values sit 18 counts
        above the ADC-safe floor, so about 3 % of the draws are clipped there.
    finger_sensitivity_log_std : float
        Standard deviation of ``ln`` of each finger's drive factor (log-normal, median 1,
        independent per finger), in [0, 2]. Default 0.2. Measured: the ratio of the right
        finger's RMS ``dS`` to the left finger's is 3.65 / 3.75 in the 2.5 deg trial and
        6.55 / 9.01 in the 6.25 deg trial (primitive 2 / 3): a change of ``ln`` by 0.59 /
        0.88. The simulator's tilt alone changes it by 0.12 / 0.03, which leaves 0.47 /
        0.85 to the sessions. With independent finger factors of log std ``s`` and
        electrode gains of log std ``g`` (the right finger's power is mostly RF6's,
        0.69-0.96), one session's log ratio has a variance of about ``2 s^2 + g^2`` and
        two sessions' difference twice that: ``(0.47^2 + 0.85^2) / 2 / 2 = 0.24 = 2 s^2 +
        0.35^2`` gives ``s = 0.24``; 0.2 allows for the blade offset, which moves load
        between the fingers too (a judgement, from one pair of sessions).
    grip_force_scale_range : (float, float)
        Range of the factor on the grip force (uniform), dimensionless, ``0 < low <= high
        <= 10``; ``(1, 1)`` is off. Default (0.75, 1.25). A judgement: no channel of the
        real trials measures the grip (the seven ``sense_proprio`` channels vary by less
        than 0.1 over a trial, like the arm's joint angles), and the resting values above
        hold it only mixed with the skin's seating. A Barrett hand closing on the tool's
        adapter anew each session squeezes it to within about a quarter of its set
        grasp; at 0.75 the default 6 N grip still holds the 0.2 kg tool with a safety
        factor above 5 (4.5 N, pad friction 1.2, two fingers: 10.8 N against 2.0 N).
    blade_offset_std_m : float
        Standard deviation of the shift of the blade along the pinch axis [m], in
        [0, 0.01]; clipped to the adapter's half width. Default 0.001. A judgement: the
        tool is put in the hand by eye each session, to about a millimetre; the adapter
        is 16 mm across the pinch (12 mm in the -v1 grasp), so 3 standard deviations stay
        well inside it.
    clip_sigma : float
        The Gaussian draws are truncated (clipped) at this many standard deviations, in
        (0, 10]. Default 3.
    """

    electrode_gain_log_std: float = 0.35
    baseline_offset_std_counts: float = 24.0
    finger_sensitivity_log_std: float = 0.2
    grip_force_scale_range: tuple[float, float] = (0.75, 1.25)
    blade_offset_std_m: float = 0.001
    clip_sigma: float = 3.0

    def __post_init__(self) -> None:
        for name in ("electrode_gain_log_std", "finger_sensitivity_log_std"):
            check_finite(name, getattr(self, name), low=0.0, high=2.0)
        check_finite("baseline_offset_std_counts", self.baseline_offset_std_counts, low=0.0,
                     high=float(ADC_MAX_COUNTS))
        check_finite("blade_offset_std_m", self.blade_offset_std_m, low=0.0, high=0.01)
        check_finite("clip_sigma", self.clip_sigma, low=0.0, high=10.0, low_open=True)
        value = self.grip_force_scale_range
        allowed = "a (low, high) pair of factors with 0 < low <= high <= 10"
        if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) \
                or len(value) != 2:
            raise fail("grip_force_scale_range", value, allowed, problem="is not a pair")
        lo, hi = (check_finite(f"grip_force_scale_range[{i}]", v, low=0.0, high=10.0,
                               low_open=True) for i, v in enumerate(value))
        require("grip_force_scale_range", value, lo <= hi, allowed)
        # frozen dataclass: store a hashable pair of floats whatever was passed
        object.__setattr__(self, "grip_force_scale_range", (lo, hi))

    @property
    def is_off(self) -> bool:
        """True when every range is zero: :func:`sample_session` returns its config."""
        return (self.electrode_gain_log_std == 0.0 and self.baseline_offset_std_counts == 0.0
                and self.finger_sensitivity_log_std == 0.0
                and self.grip_force_scale_range == (1.0, 1.0) and self.blade_offset_std_m == 0.0)

    def to_dict(self) -> dict[str, Any]:
        """The ranges as JSON-ready data (what a dataset records of how it was made)."""
        out = asdict(self)
        out["grip_force_scale_range"] = list(self.grip_force_scale_range)
        return out


#: Every range zero: a session draw that changes nothing.
NO_SESSION_RANDOMIZATION = SessionRandomization(
    electrode_gain_log_std=0.0, baseline_offset_std_counts=0.0,
    finger_sensitivity_log_std=0.0, grip_force_scale_range=(1.0, 1.0),
    blade_offset_std_m=0.0)


def resolve_session_randomization(name: str, value: Any) -> SessionRandomization | None:
    """The ranges a ``randomize_sessions`` argument asks for, or None when it is off.

    Parameters
    ----------
    name : str
        Parameter name for the error message.
    value : bool, SessionRandomization or None
        False or None: off; True: the default :class:`SessionRandomization`; an instance:
        those ranges.

    Returns
    -------
    SessionRandomization or None

    Raises
    ------
    ConfigError
        A ``ValueError`` naming the parameter and what is allowed.
    """
    if value is None or value is False:
        return None
    if value is True:
        return SessionRandomization()
    if isinstance(value, SessionRandomization):
        return value
    raise fail(name, value, "True, False, None or an asm_envs.sim.SessionRandomization",
               problem="is not supported")


def _padded(values: tuple[float, ...], n: int, fill: float) -> np.ndarray:
    """``values`` extended with ``fill`` to at least ``n`` entries, as float64."""
    out = np.full(max(n, len(values)), fill)
    out[:len(values)] = values
    return out


def _per_channel(tactile: TactileConfig, name: str, default: float) -> np.ndarray:
    """The given per-channel field ``name`` of ``tactile`` (None -> ``default`` on every
    channel), as float64; any other length than one value per channel is refused."""
    given = getattr(tactile, name)
    if given is None:
        return np.full(N_TACTILE_CHANNELS, default)
    if len(given) != N_TACTILE_CHANNELS:
        raise fail(f"config.tactile.{name}", given,
                   f"None or {N_TACTILE_CHANNELS} values (one per channel)")
    return np.asarray(given, dtype=np.float64)


def _resting_limits(tactile: TactileConfig, scene: SceneConfig
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Per channel, the lowest and highest offset [counts] that keep the resting value safe.

    The sensor's own baselines (fixed by ``sensor_id``) come from the electrode model that
    the simulator would build, without any offset; the safe resting range is
    ``[deepest fall, 4095 - largest rise]`` (:attr:`TactileConfig.response_range`).
    """
    plain = replace(tactile, baseline_offset_counts=None)
    pos, nrm = pad_layout(scene)
    baseline = BioTacArray(pos, nrm, plain, n_fingers=N_FINGERS, compiled=False).baseline
    top, bottom = tactile.response_range
    base = baseline.ravel()
    return bottom - base + _SAFE_MARGIN_COUNTS, ADC_MAX_COUNTS - top - base - _SAFE_MARGIN_COUNTS


def sample_session(config: SimConfig, rng: np.random.Generator,
                   ranges: SessionRandomization | None = None) -> SimConfig:
    """A new simulator configuration: ``config`` with one session drawn around it.

    The draws always come in the same order and number (2 finger factors, 38 electrode
    gains, 38 resting shifts, the blade's shift, then the grip factor), so switching one
    range off leaves the others' draws as they were. A range of zero leaves its field
    exactly as given.

    Parameters
    ----------
    config : SimConfig
        The configuration to perturb (its calibrated values are the session's centre).
    rng : numpy.random.Generator
        Source of the draw; derive it from the episode's or the demo's seed.
    ranges : SessionRandomization, optional
        The ranges; default :class:`SessionRandomization` ``()``.

    Returns
    -------
    SimConfig
        With ``tactile.finger_sensitivity``, ``tactile.electrode_gain``,
        ``tactile.baseline_offset_counts``, ``scene.grip_force`` and ``scene.blade_offset``
        drawn: gains multiply the given ones (None counts as 1) and are clipped to the
        model's (0, 10]; resting shifts add to the given ones (None counts as 0) and are
        clipped so that every resting value stays within the ADC-safe range; the blade
        stays within the adapter along the pinch axis.

    Raises
    ------
    ConfigError
        A ``ValueError`` if an argument is of the wrong type, or if a sensor range is not
        zero while ``config.tactile`` is not the BioTac model (:class:`TactileConfig`).
    """
    if not isinstance(config, SimConfig):
        raise fail("config", config, "an asm_envs.sim.SimConfig", problem="is not supported")
    if not isinstance(rng, np.random.Generator):
        raise fail("rng", rng, "a numpy.random.Generator (np.random.default_rng(seed))",
                   problem="is not supported")
    ranges = SessionRandomization() if ranges is None else ranges
    if not isinstance(ranges, SessionRandomization):
        raise fail("ranges", ranges, "an asm_envs.sim.SessionRandomization",
                   problem="is not supported")
    k = ranges.clip_sigma
    z = np.clip(rng.standard_normal(N_FINGERS + 2 * N_TACTILE_CHANNELS + 1), -k, k)
    z_finger = z[:N_FINGERS]
    z_gain = z[N_FINGERS:N_FINGERS + N_TACTILE_CHANNELS]
    z_rest = z[N_FINGERS + N_TACTILE_CHANNELS:-1]
    z_blade = float(z[-1])
    u_grip = float(rng.uniform())

    scene = config.scene
    grip, blade = scene.grip_force, scene.blade_offset
    lo, hi = ranges.grip_force_scale_range
    if (lo, hi) != (1.0, 1.0):
        grip = scene.grip_force * (lo + (hi - lo) * u_grip)
    if ranges.blade_offset_std_m > 0.0:
        half = scene.pinch_half_width
        shifted = scene.blade_offset + ranges.blade_offset_std_m * z_blade
        blade = min(max(shifted, -half), half)
    if (grip, blade) != (scene.grip_force, scene.blade_offset):
        scene = replace(scene, grip_force=grip, blade_offset=blade)

    tactile = config.tactile
    sensor_on = (ranges.electrode_gain_log_std > 0.0 or ranges.baseline_offset_std_counts > 0.0
                 or ranges.finger_sensitivity_log_std > 0.0)
    if sensor_on and not isinstance(tactile, TactileConfig):
        raise fail("config.tactile", type(tactile).__name__,
                   "a TactileConfig (the BioTac model) for the sensor ranges, or "
                   "SessionRandomization(electrode_gain_log_std=0, "
                   "baseline_offset_std_counts=0, finger_sensitivity_log_std=0)",
                   problem="has no electrode gains, offsets or finger sensitivity")
    tactile_changes: dict[str, tuple[float, ...]] = {}
    if ranges.finger_sensitivity_log_std > 0.0:
        sens = _padded(tactile.finger_sensitivity, N_FINGERS, 1.0)
        sens[:N_FINGERS] *= np.exp(ranges.finger_sensitivity_log_std * z_finger)
        tactile_changes["finger_sensitivity"] = tuple(np.minimum(sens, 10.0).tolist())
    if ranges.electrode_gain_log_std > 0.0:
        gain = _per_channel(tactile, "electrode_gain", 1.0)
        gain = np.minimum(gain * np.exp(ranges.electrode_gain_log_std * z_gain), 10.0)
        tactile_changes["electrode_gain"] = tuple(gain.tolist())
    if ranges.baseline_offset_std_counts > 0.0:
        rest = _per_channel(tactile, "baseline_offset_counts", 0.0)
        low, high = _resting_limits(tactile, scene)
        rest = np.clip(rest + ranges.baseline_offset_std_counts * z_rest, low, high)
        tactile_changes["baseline_offset_counts"] = tuple(rest.tolist())
    if tactile_changes:
        tactile = replace(tactile, **tactile_changes)
    if scene is config.scene and tactile is config.tactile:
        return config
    return replace(config, scene=scene, tactile=tactile)


def session_values(config: SimConfig) -> dict[str, Any]:
    """The session's part of ``config`` as JSON-ready data (what a dataset records).

    Parameters
    ----------
    config : SimConfig
        A configuration, e.g. one :func:`sample_session` returned.

    Returns
    -------
    dict
        ``grip_force_n`` [N], ``blade_offset_m`` [m] and, for the BioTac model,
        ``finger_sensitivity`` (per finger), ``electrode_gain`` (38 or None) and
        ``baseline_offset_counts`` (38 [counts] or None).
    """
    if not isinstance(config, SimConfig):
        raise fail("config", config, "an asm_envs.sim.SimConfig", problem="is not supported")
    out: dict[str, Any] = {"grip_force_n": float(config.scene.grip_force),
                           "blade_offset_m": float(config.scene.blade_offset)}
    tac = config.tactile
    if isinstance(tac, TactileConfig):
        out["finger_sensitivity"] = [float(v) for v in tac.finger_sensitivity]
        for name in ("electrode_gain", "baseline_offset_counts"):
            value = getattr(tac, name)
            out[name] = None if value is None else [float(v) for v in value]
    return out

