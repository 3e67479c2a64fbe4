"""Keyword validation and the tilt distribution of the scraping envs.

Every check raises :class:`ValueError` naming the parameter, the value and the
allowed range; config values are never clipped silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asm_envs._checks import check_choice, check_finite
from asm_envs.constants import TILT_LIMIT_DEG

__all__ = ["COUPLING_DIMS", "OBS_MODES", "TILT_LIMIT_DEG", "TiltDistribution",
           "check_choice", "check_finite", "check_primitives"]

#: Coupling mode -> (indices into the 6-D coupling [pos x y z, rot x y z], kind per index).
COUPLING_DIMS: dict[str, tuple[int, ...]] = {
    "roll": (4,),  # rotation about world y, the stroke axis: the paper's roll
    "orientation": (3, 4, 5),
    "pose": (0, 1, 2, 3, 4, 5),
}
OBS_MODES = ("flat", "dict")


def check_primitives(name: str, value, *, allow_empty: bool = False) -> tuple[int, ...]:
    """A strictly increasing tuple of primitive numbers from {1, 2, 3}."""
    try:
        prims = tuple(int(p) for p in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a tuple of primitives; allowed: a subset "
                         "of (1, 2, 3)") from None
    if (not prims and not allow_empty) or any(p not in (1, 2, 3) for p in prims) or \
            list(prims) != sorted(set(prims)):
        raise ValueError(f"{name}={value!r} is out of range; allowed: a non-empty, increasing "
                         "subset of (1, 2, 3)" if not allow_empty else
                         f"{name}={value!r} is out of range; allowed: an increasing subset of "
                         "(1, 2, 3)")
    return prims


def _range(name: str, value) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a (low, high) pair; allowed: within "
                         f"[-{TILT_LIMIT_DEG}, {TILT_LIMIT_DEG}] deg") from None
    for v in (lo, hi):
        check_finite(name, v, low=-TILT_LIMIT_DEG, high=TILT_LIMIT_DEG)
    if lo > hi:
        raise ValueError(f"{name}={value!r} has low > high; allowed: low <= high")
    return lo, hi


@dataclass(frozen=True)
class TiltDistribution:
    """Distribution of the board tilt at reset.

    Parameters
    ----------
    kind : {"uniform", "discrete"}
        ``"uniform"``: roll uniform in ``roll_range_deg``; ``"discrete"``: roll drawn
        uniformly from ``settings_deg``.
    roll_range_deg : (float, float)
        [deg], within [-20, 20].
    settings_deg : tuple of float
        [deg], each within [-20, 20] (used by ``"discrete"``).
    pitch_range_deg : (float, float)
        Pitch uniform in this range [deg] (the paper keeps it at 0).
    """

    kind: str = "uniform"
    roll_range_deg: tuple[float, float] = (0.0, 10.0)
    settings_deg: tuple[float, ...] = (0.0, 2.5, 5.0, 7.5, 10.0)
    pitch_range_deg: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        check_choice("tilt_distribution", self.kind, ("uniform", "discrete"))
        object.__setattr__(self, "roll_range_deg", _range("roll_range_deg",
                                                          self.roll_range_deg))
        object.__setattr__(self, "pitch_range_deg", _range("pitch_range_deg",
                                                           self.pitch_range_deg))
        try:
            settings = tuple(float(s) for s in self.settings_deg)
        except (TypeError, ValueError):
            raise ValueError(f"settings_deg={self.settings_deg!r} is not a tuple of numbers; "
                             f"allowed: values in [-{TILT_LIMIT_DEG}, {TILT_LIMIT_DEG}]") from None
        if not settings:
            raise ValueError("settings_deg=() is empty; allowed: at least one setting")
        for s in settings:
            check_finite("settings_deg", s, low=-TILT_LIMIT_DEG, high=TILT_LIMIT_DEG)
        object.__setattr__(self, "settings_deg", settings)

    def sample(self, rng: np.random.Generator) -> tuple[float, float]:
        """Draw ``(roll_deg, pitch_deg)``."""
        if self.kind == "uniform":
            roll = float(rng.uniform(*self.roll_range_deg))
        else:
            roll = float(self.settings_deg[int(rng.integers(len(self.settings_deg)))])
        pitch = float(rng.uniform(*self.pitch_range_deg))
        return roll, pitch
