"""A trivial second tactile sensor: each fingertip's normal force and one shear force.

Four channels with two fingers (finger 0 first): ``f0_normal, f0_shear, f1_normal,
f1_shear``. The normal channel is the sum of the finger's pad normal forces; the shear
channel is one component of the fingertip's total contact force in its sensor frame (by
default x, the distal axis). Each force ``F`` [N] becomes ``offset_counts +
counts_per_newton * F`` plus white noise, rounded and clipped to the 12-bit range
``[0, ADC_MAX_COUNTS]`` (the offset keeps a pull, a negative shear, inside it).

It exists to show, and test, that nothing downstream assumes the BioTac's 38 channels:
``SimConfig(tactile=ForceSensorConfig())`` runs through the simulator, the skill fit, the
env and the datasets. Registered with :func:`asm_envs.sim.sensor.register_sensor` below.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asm_envs._checks import check_finite, check_int, fail
from asm_envs.constants import ADC_MAX_COUNTS
from asm_envs.sim.sensor import register_sensor

__all__ = ["FORCE_SENSOR", "FingertipForceSensor", "ForceSensorConfig"]

#: The ``sensor`` field of :class:`ForceSensorConfig`: names the sensor in the datasets'
#: record of the simulator configuration.
FORCE_SENSOR = "fingertip_force"


@dataclass(frozen=True)
class ForceSensorConfig:
    """Parameters of :class:`FingertipForceSensor`.

    Attributes
    ----------
    sensor : str
        Always ``"fingertip_force"`` (:data:`FORCE_SENSOR`).
    rate_hz : float
        Sample rate [Hz], in (0, 10000].
    counts_per_newton : float
        Gain [counts / N], in (0, 1e4].
    offset_counts : float
        Reading of a zero force [counts], in [0, 4095].
    shear_axis : int
        Component of the fingertip force (sensor frame: 0 = x distal, 1 = y lateral,
        2 = z) the shear channel reports.
    noise_std_counts : float
        Standard deviation of the white noise [counts], in [0, 4095].
    """

    sensor: str = FORCE_SENSOR
    rate_hz: float = 100.0
    counts_per_newton: float = 100.0
    offset_counts: float = 2048.0
    shear_axis: int = 0
    noise_std_counts: float = 1.0

    def __post_init__(self) -> None:
        if self.sensor != FORCE_SENSOR:
            raise fail("sensor", self.sensor, repr(FORCE_SENSOR), problem="is not supported")
        check_finite("rate_hz", self.rate_hz, low=0.0, high=10_000.0, low_open=True)
        check_finite("counts_per_newton", self.counts_per_newton, low=0.0, high=1e4,
                     low_open=True)
        check_finite("offset_counts", self.offset_counts, low=0.0, high=float(ADC_MAX_COUNTS))
        check_int("shear_axis", self.shear_axis, 0, 2)
        check_finite("noise_std_counts", self.noise_std_counts, low=0.0,
                     high=float(ADC_MAX_COUNTS))


class FingertipForceSensor:
    """Normal and one shear force per fingertip, as 12-bit counts (see the module docstring).

    Parameters
    ----------
    config : ForceSensorConfig
    n_fingers : int
        Fingertips (>= 1); ``2 * n_fingers`` channels.
    """

    def __init__(self, config: ForceSensorConfig, n_fingers: int = 2) -> None:
        self.config = config
        self.n_fingers = check_int("n_fingers", n_fingers, 1)
        self._channels = 2 * self.n_fingers
        self._rng: np.random.Generator | None = None

    @property
    def n_channels(self) -> int:
        """``2 * n_fingers``."""
        return self._channels

    @property
    def channel_names(self) -> tuple[str, ...]:
        """``f0_normal, f0_shear, f1_normal, ...``."""
        return tuple(f"f{f}_{k}" for f in range(self.n_fingers) for k in ("normal", "shear"))

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: the noise comes from ``rng``."""
        self._rng = rng

    def forces(self, pad_normal_forces: np.ndarray, shear_forces: np.ndarray) -> np.ndarray:
        """The noise-free forces [N], ``(n_fingers * 2,)``: normal, shear per finger."""
        normal = np.asarray(pad_normal_forces, dtype=np.float64).sum(axis=1)
        shear = np.asarray(shear_forces, dtype=np.float64)[:, self.config.shear_axis]
        return np.stack([normal, shear], axis=1).ravel()

    def sample_into(self, pad_normal_forces: np.ndarray, shear_forces: np.ndarray,
                    contact_torques: np.ndarray, out: np.ndarray) -> None:
        """One sample into ``out`` (int32 counts; the torques are not read)."""
        if self._rng is None:
            raise RuntimeError("FingertipForceSensor.sample_into called before reset(rng)")
        cfg = self.config
        counts = cfg.offset_counts + cfg.counts_per_newton * self.forces(pad_normal_forces,
                                                                         shear_forces)
        counts += cfg.noise_std_counts * self._rng.standard_normal(self._channels)
        out[:] = np.clip(np.rint(counts), 0, ADC_MAX_COUNTS)


def _build(config: ForceSensorConfig, pad_positions: np.ndarray, pad_normals: np.ndarray,
           *, n_fingers: int = 2, compiled: bool | None = None) -> FingertipForceSensor:
    # the pad layout and the numba switch do not matter to a sum of forces
    return FingertipForceSensor(config, n_fingers=n_fingers)


register_sensor(ForceSensorConfig, _build)
