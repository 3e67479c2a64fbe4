"""The tactile sensor interface of the simulator, and which sensor a config builds.

A sensor turns the loads the simulator reads from the contact list at the tactile rate into
integer counts, one per channel. Anything with the :class:`TactileSensor` methods is one
(a :class:`typing.Protocol`: no base class to inherit). :class:`~asm_envs.sim.SimConfig`
chooses the sensor by the type of its ``tactile`` field: each sensor's config class is
registered once with a builder (:func:`register_sensor`), and :func:`build_sensor` calls it
for the simulator's pad layout. The channel count then flows from the sensor
(``ScrapingSim.tactile``, the skill's ``S_expected``, the env's spaces, the datasets).

The BioTac model (:class:`~asm_envs.sim.tactile.BioTacArray`, config
:class:`~asm_envs.sim.tactile.TactileConfig`) is the first implementation: 19 electrodes
per finger, registered here as :class:`BioTacSensor`, which adds the channel names.
:mod:`asm_envs.sim.force_sensor` is a second, trivial one (4 force channels).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from asm_envs._checks import fail
from asm_envs.constants import ELECTRODES_PER_FINGER
from asm_envs.sim.tactile import BioTacArray, TactileConfig

__all__ = ["BioTacSensor", "SensorBuilder", "SensorConfig", "TactileSensor",
           "biotac_channel_names", "build_sensor", "check_sensor_config", "register_sensor",
           "sensor_config_types"]


@runtime_checkable
class TactileSensor(Protocol):
    """What the simulator needs of a tactile sensor.

    Attributes
    ----------
    n_channels : int
        Channels of one sample (``ScrapingSim.tactile`` has this length).
    channel_names : tuple of str
        One name per channel, in sample order (finger 0's channels first).
    """

    @property
    def n_channels(self) -> int:
        """Channels of one sample."""
        ...

    @property
    def channel_names(self) -> tuple[str, ...]:
        """One name per channel, in sample order."""
        ...

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode; ``rng`` (derived from the episode seed) drives its noise."""
        ...

    def sample_into(self, pad_normal_forces: np.ndarray, shear_forces: np.ndarray,
                    contact_torques: np.ndarray, out: np.ndarray) -> None:
        """One sample from the loads of the last contact read, written into ``out``.

        Parameters
        ----------
        pad_normal_forces : ndarray, shape (n_fingers, n_pads)
            Normal force on each skin pad [N] (C-contiguous float64).
        shear_forces : ndarray, shape (n_fingers, 3)
            Total contact force on each fingertip, its sensor frame [N].
        contact_torques : ndarray, shape (n_fingers, 3)
            Contact torque on each fingertip about its sensor origin [N m].
        out : ndarray of int32, shape (n_channels,)
            Integer counts in ``[0, ADC_MAX_COUNTS]`` (the ADC range every sensor maps
            into: the observation bounds and the dataset checks assume it).
        """
        ...


class SensorConfig(Protocol):
    """What :class:`~asm_envs.sim.SimConfig` reads of a sensor's config (a frozen dataclass).

    Attributes
    ----------
    rate_hz : float
        Sample rate [Hz]; the control rate must be a multiple of it.
    """

    rate_hz: float


#: ``builder(config, pad_positions, pad_normals, *, n_fingers, compiled) -> TactileSensor``:
#: pad layout in each fingertip's sensor frame [m] (``(n_pads, 3)`` positions and unit
#: normals), fingers, and whether to use the numba kernels where the sensor has them.
SensorBuilder = Callable[..., TactileSensor]

_BUILDERS: dict[type, SensorBuilder] = {}


def register_sensor(config_type: type, builder: SensorBuilder) -> None:
    """Make ``SimConfig(tactile=config_type(...))`` build its sensor with ``builder``.

    Parameters
    ----------
    config_type : type
        The sensor's config class (a frozen dataclass with ``rate_hz``; its fields go
        into the datasets' simulator record, so give it a field that names the sensor).
    builder : callable
        See :data:`SensorBuilder`.
    """
    if not isinstance(config_type, type) or not callable(builder):
        raise fail("config_type", config_type, "a config class and a callable builder",
                   problem="is not supported")
    _BUILDERS[config_type] = builder


def sensor_config_types() -> tuple[type, ...]:
    """The registered sensor config classes (the types ``SimConfig.tactile`` accepts)."""
    return tuple(_BUILDERS)


def _builder_for(config: Any) -> SensorBuilder | None:
    """The builder of ``config``'s class or of its nearest registered base class."""
    for cls in type(config).__mro__:
        if cls in _BUILDERS:
            return _BUILDERS[cls]
    return None


def check_sensor_config(name: str, value: Any) -> SensorConfig:
    """``value`` if it is an instance of a registered sensor config class (or a subclass).

    Raises
    ------
    ValueError
        Naming ``name``, the value and the registered classes.
    """
    if _builder_for(value) is None:
        names = " or ".join(f"an asm_envs.sim.{t.__name__}" for t in _BUILDERS)
        raise fail(name, value, f"{names} (a registered sensor config: "
                   "asm_envs.sim.sensor.register_sensor)", problem="is not supported")
    config: SensorConfig = value
    return config


def build_sensor(config: Any, pad_positions: np.ndarray, pad_normals: np.ndarray, *,
                 n_fingers: int = 2, compiled: bool | None = None) -> TactileSensor:
    """The sensor ``config`` stands for, on the given pad layout.

    Parameters
    ----------
    config : registered sensor config
        E.g. a :class:`~asm_envs.sim.tactile.TactileConfig` (the BioTac model).
    pad_positions, pad_normals : ndarray, shape (n_pads, 3)
        Skin points of the contact pads [m] and their outward unit normals, sensor frame.
    n_fingers : int
        Fingertips.
    compiled : bool, optional
        Use the sensor's numba kernels (where it has them).

    Raises
    ------
    ValueError
        If no sensor is registered for ``type(config)``.
    """
    builder = _builder_for(check_sensor_config("tactile", config))
    assert builder is not None  # checked
    return builder(config, pad_positions, pad_normals, n_fingers=n_fingers, compiled=compiled)


def biotac_channel_names(n_fingers: int = 2) -> tuple[str, ...]:
    """``"f0_e1" .. "f0_e19", "f1_e1", ...``: finger, then electrode (1-based, as the manual).

    Which real finger is which is the calibration's choice
    (``asm_envs.calibration.dataset_stats.SIM_CHANNEL_NAMES``: finger 0 is RF).
    """
    return tuple(f"f{f}_e{k}" for f in range(n_fingers)
                 for k in range(1, ELECTRODES_PER_FINGER + 1))


class BioTacSensor(BioTacArray):
    """The BioTac electrode model as a :class:`TactileSensor` (its channel names added).

    The same object as :class:`~asm_envs.sim.tactile.BioTacArray` in every other respect
    (the same counts, bit for bit).
    """

    @property
    def channel_names(self) -> tuple[str, ...]:
        """:func:`biotac_channel_names` of its fingers."""
        return biotac_channel_names(self.n_fingers)


def _build_biotac(config: TactileConfig, pad_positions: np.ndarray, pad_normals: np.ndarray,
                  *, n_fingers: int = 2, compiled: bool | None = None) -> BioTacSensor:
    return BioTacSensor(pad_positions, pad_normals, config, n_fingers=n_fingers,
                        compiled=compiled)


register_sensor(TactileConfig, _build_biotac)
