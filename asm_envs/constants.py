"""Constants shared across the package, each defined once (see ``docs/architecture.md``).

This module sits on the lowest floor: it imports nothing, so every other module may use it.
"""

from __future__ import annotations

#: Electrodes of one BioTac fingertip (the sensor's 19 impedance electrodes).
ELECTRODES_PER_FINGER: int = 19
#: Fingers carrying a BioTac (finger 0, then finger 1; the calibration maps finger 0 to
#: the real robot's right finger, RF).
N_FINGERS: int = 2
#: Tactile channels of the whole hand, finger 0's electrodes first: ``dS`` and
#: ``S_expected`` have this many columns.
N_TACTILE_CHANNELS: int = N_FINGERS * ELECTRODES_PER_FINGER
#: Channel of the electrode the paper plots: the right finger's electrode #6 (its robot
#: figure). The calibration maps simulated finger 0 to the right finger
#: (``asm_envs.calibration.dataset_stats.SIM_CHANNEL_NAMES``), so it is channel 5.
PAPER_PLOTTED_ELECTRODE: int = 5
#: Largest count of the BioTac's 12-bit ADC: raw electrode counts lie in ``[0, 4095]``.
ADC_MAX_COUNTS: int = 4095
#: Index of the roll component in a 3-D orientation coupling term ``C`` (rotation about
#: world y, the stroke axis, i.e. the board's roll).
ROLL_AXIS: int = 1
#: Largest board tilt (roll or pitch) the simulator and the envs accept, in degrees.
TILT_LIMIT_DEG: float = 20.0
#: Environment variable that switches the numba kernels (of the DMP core and the skill
#: stepper) off when set to ``"0"``.
NUMBA_SWITCH_ENV: str = "ASM_ENVS_DMP_NUMBA"

__all__ = [
    "ADC_MAX_COUNTS",
    "ELECTRODES_PER_FINGER",
    "NUMBA_SWITCH_ENV",
    "N_FINGERS",
    "N_TACTILE_CHANNELS",
    "PAPER_PLOTTED_ELECTRODE",
    "ROLL_AXIS",
    "TILT_LIMIT_DEG",
]
