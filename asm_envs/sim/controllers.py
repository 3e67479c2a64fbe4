"""Controllers that run at the 300 Hz control rate on top of MuJoCo's PD actuators.

The hand's Cartesian impedance controller is the set of MuJoCo position actuators (PD in
C, see :mod:`asm_envs.sim.scene`). The controllers here only *shift the PD targets*:

* :class:`PIForceController` -- the paper's "z 1 N" PI force control: it offsets the
  desired z so the measured upward board force on the tool goes to the set point.
* :class:`PIRollTorqueController` -- the paper's "roll 0 Nm" PI torque control: it offsets
  the desired roll in the direction of the measured roll torque, so the hand yields to a
  torque (admittance), which is what lets a demonstrator push the roll.

Both use plain Python floats: they run once per control step and must cost well under a
microsecond each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from asm_envs._checks import check_finite
from asm_envs.sim._kernel import pi_update


@dataclass(frozen=True)
class ForceControlConfig:
    """Gains of the z force loop.

    Attributes
    ----------
    target_force : float
        Set point of the upward contact force on the tool [N] (the paper's 1 N downward push).
    kp : float
        Proportional gain [m/N]: desired-z offset per newton of force error.
    ki : float
        Integral gain [m/(N s)].
    max_offset : float
        Anti-windup bound on the |z offset| [m].
    filter_hz : float
        Cut-off of the first-order filter on the measured force [Hz].
    """

    target_force: float = 1.0
    kp: float = 2.0e-4
    ki: float = 6.0e-3
    max_offset: float = 0.03
    filter_hz: float = 30.0

    def __post_init__(self) -> None:
        # check_finite rejects NaN and inf, which plain comparisons let through.
        check_finite("target_force", self.target_force, low=0.0, high=100.0)
        check_finite("kp", self.kp, low=0.0, high=1.0)
        check_finite("ki", self.ki, low=0.0, high=100.0)
        check_finite("max_offset", self.max_offset, low=0.0, high=0.5, low_open=True)
        check_finite("filter_hz", self.filter_hz, low=0.0, high=1e4, low_open=True)


@dataclass(frozen=True)
class RollControlConfig:
    """Gains of the roll torque loop (admittance about the hand's roll axis).

    Attributes
    ----------
    target_torque : float
        Set point of the roll torque [N m] (0: compliant).
    kp : float
        Proportional gain [rad/(N m)].
    ki : float
        Integral gain [rad/(N m s)]: roll rate per newton-metre of torque error. With the
        default, the few mN m a tilted board exerts turn the hand by about a degree per
        second, while a demonstrator's push of tens of mN m turns it in a fraction of a
        second -- like a lightly damped real arm.
    max_offset : float
        Anti-windup bound on the |roll offset| [rad].
    filter_hz : float
        Cut-off of the first-order filter on the measured torque [Hz].
    """

    target_torque: float = 0.0
    kp: float = 0.5
    ki: float = 4.0
    max_offset: float = math.radians(25.0)
    filter_hz: float = 30.0

    def __post_init__(self) -> None:
        check_finite("target_torque", self.target_torque, low=-10.0, high=10.0)
        check_finite("kp", self.kp, low=0.0, high=1e3)
        check_finite("ki", self.ki, low=0.0, high=1e4)
        check_finite("max_offset", self.max_offset, low=0.0, high=math.pi, low_open=True)
        check_finite("filter_hz", self.filter_hz, low=0.0, high=1e4, low_open=True)


#: Columns of a controller's parameter row (:attr:`_PI.params`), the compiled control
#: step's layout (``asm_envs.sim._kernel.control_targets``).
PARAM_FIELDS = ("kp", "ki", "target", "limit", "dt", "alpha", "sign")
#: Columns of a controller's state row (:attr:`_PI.state`); ``active`` is 0.0 or 1.0.
STATE_FIELDS = ("meas", "integral", "offset", "active")


class _PI:
    """Discrete PI with a first-order measurement filter and integrator clamping.

    The parameters and the state are rows of float64 arrays (:attr:`params`,
    :attr:`state`; columns :data:`PARAM_FIELDS`, :data:`STATE_FIELDS`), which the compiled
    control step of :class:`~asm_envs.sim.ScrapingSim` updates in place; the attributes of
    the same names read and write them. ``state`` may be a row of the caller's array.
    """

    def __init__(self, kp: float, ki: float, target: float, limit: float, filter_hz: float,
                 dt: float, sign: float, *, state: np.ndarray | None = None) -> None:
        alpha = 1.0 - math.exp(-2.0 * math.pi * filter_hz * dt)
        self.params = np.array([kp, ki, target, limit, dt, alpha, sign], dtype=np.float64)
        self.kp, self.ki, self.target, self.limit, self.dt = kp, ki, target, limit, dt
        self.alpha = alpha
        self.sign = sign
        self.state = np.zeros(len(STATE_FIELDS)) if state is None else state
        self.reset()

    @property
    def meas(self) -> float:
        """Filtered measurement."""
        return float(self.state[0])

    @meas.setter
    def meas(self, value: float) -> None:
        self.state[0] = value

    @property
    def integral(self) -> float:
        """Integral of the error (only while unsaturated)."""
        return float(self.state[1])

    @integral.setter
    def integral(self, value: float) -> None:
        self.state[1] = value

    @property
    def offset(self) -> float:
        """The last target offset."""
        return float(self.state[2])

    @offset.setter
    def offset(self, value: float) -> None:
        self.state[2] = value

    @property
    def active(self) -> bool:
        """Whether the loop ran at the last update."""
        return bool(self.state[3])

    @active.setter
    def active(self, value: bool) -> None:
        self.state[3] = 1.0 if value else 0.0

    def reset(self) -> None:
        self.state[:] = 0.0

    def update(self, measurement: float, on: bool) -> float:
        """Filter ``measurement``; when ``on``, return the new target offset (else 0).

        :func:`asm_envs.sim._kernel.pi_update` on this controller's rows, run as Python
        (the compiled control step runs the same function compiled).
        """
        return float(pi_update(self.params, self.state, measurement, on))


class PIForceController(_PI):
    """PI force control on the desired z: more force needed -> move the target down.

    Parameters
    ----------
    config : ForceControlConfig
    dt : float
        Control period [s].
    """

    def __init__(self, config: ForceControlConfig, dt: float, *,
                 state: np.ndarray | None = None) -> None:
        super().__init__(config.kp, config.ki, config.target_force, config.max_offset,
                         config.filter_hz, dt, sign=-1.0, state=state)
        self.config = config


class PIRollTorqueController(_PI):
    """PI roll-torque control: the desired roll moves with the measured roll torque.

    The measured torque is the external torque on the hand about its roll axis at the TCP
    (board contact plus any push by the demonstrator). Driving its error to zero makes the
    hand comply with it.
    """

    def __init__(self, config: RollControlConfig, dt: float, *,
                 state: np.ndarray | None = None) -> None:
        # err = target - tau; offset = -(kp err + ki int err) moves *with* the torque.
        super().__init__(config.kp, config.ki, config.target_torque, config.max_offset,
                         config.filter_hz, dt, sign=-1.0, state=state)
        self.config = config


__all__ = [
    "PARAM_FIELDS",
    "STATE_FIELDS",
    "ForceControlConfig",
    "PIForceController",
    "PIRollTorqueController",
    "RollControlConfig",
]
