"""Keyword validation and the tilt distribution of the scraping envs.

Every check raises :class:`asm_envs.errors.ConfigError` (a ``ValueError``) through
:mod:`asm_envs._checks`, naming the parameter, the value and the allowed range; config
values are never clipped silently.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from asm_envs._checks import check_choice, check_finite, fail, require
from asm_envs.constants import TILT_LIMIT_DEG

__all__ = ["COUPLING_DIMS", "OBS_MODES", "RENDER_PANELS", "TILT_LIMIT_DEG", "TiltDistribution",
           "check_choice", "check_finite", "check_primitives", "check_render_panels"]

#: Coupling mode -> (indices into the 6-D coupling [pos x y z, rot x y z], kind per index).
COUPLING_DIMS: dict[str, tuple[int, ...]] = {
    "roll": (4,),  # rotation about world y, the stroke axis: the paper's roll
    "orientation": (3, 4, 5),
    "pose": (0, 1, 2, 3, 4, 5),
}
OBS_MODES = ("flat", "dict")
#: Panels of a rendered frame, drawn left to right in the order given: the ``camera`` view,
#: the ``contact`` camera on the blade's edge, and the tactile panel with its overlay strip.
RENDER_PANELS = ("scene", "contact", "tactile")


def check_render_panels(name: str, value: Any) -> tuple[str, ...]:
    """A non-empty tuple of distinct panel names from :data:`RENDER_PANELS`.

    Parameters
    ----------
    name : str
        Parameter name for the error message.
    value : sequence of str
        The panels, e.g. ``("scene", "tactile")``. A bare string (``"scene"``) is
        rejected, not split into letters.

    Returns
    -------
    tuple of str

    Raises
    ------
    ConfigError
        A ``ValueError`` naming the parameter, its value and the allowed panels.
    """
    allowed = f"a non-empty tuple of distinct names from {RENDER_PANELS}"
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise fail(name, value, allowed, problem="is not supported")
    panels = tuple(value)
    ok = (len(panels) > 0 and all(isinstance(p, str) and p in RENDER_PANELS for p in panels)
          and len(set(panels)) == len(panels))
    if not ok:
        raise fail(name, value, allowed, problem="is not supported")
    return panels


def check_primitives(name: str, value: Any, *, allow_empty: bool = False) -> tuple[int, ...]:
    """A strictly increasing tuple of primitive numbers from {1, 2, 3}.

    Parameters
    ----------
    name : str
        Parameter name for the error message.
    value : sequence of int
        The primitives, e.g. ``(2, 3)``. A string (``"23"``) or a float (``2.7``) is
        rejected, not converted: ``int()`` would silently turn them into other primitives.
    allow_empty : bool
        Accept ``()``.

    Returns
    -------
    tuple of int

    Raises
    ------
    ConfigError
        A ``ValueError`` naming the parameter, its value and the allowed subsets.
    """
    allowed = ("an increasing tuple of ints from (1, 2, 3)" if allow_empty
               else "a non-empty, increasing tuple of ints from (1, 2, 3)")
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise fail(name, value, allowed, problem="is not a tuple of primitives")
    prims = []
    for p in value:
        if isinstance(p, (bool, np.bool_)) or not isinstance(p, (int, np.integer)):
            raise fail(name, value, allowed, problem="is not a tuple of primitives")
        prims.append(int(p))
    ok = (bool(prims) or allow_empty) and all(p in (1, 2, 3) for p in prims) \
        and prims == sorted(set(prims))
    require(name, value, ok, allowed)
    return tuple(prims)


def _range(name: str, value: Any) -> tuple[float, float]:
    """A ``(low, high)`` tilt range [deg] within the tilt limit, ``low <= high``."""
    allowed = f"a (low, high) pair within [-{TILT_LIMIT_DEG}, {TILT_LIMIT_DEG}] deg"
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) \
            or len(value) != 2:
        raise fail(name, value, allowed, problem="is not a (low, high) pair")
    lo, hi = (check_finite(name, v, low=-TILT_LIMIT_DEG, high=TILT_LIMIT_DEG) for v in value)
    require(name, value, lo <= hi, "low <= high")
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
        if isinstance(self.settings_deg, (str, bytes)) \
                or not isinstance(self.settings_deg, (Sequence, np.ndarray)) \
                or len(self.settings_deg) == 0:
            raise fail("settings_deg", self.settings_deg, "a non-empty tuple of rolls in "
                       f"[-{TILT_LIMIT_DEG}, {TILT_LIMIT_DEG}] deg")
        settings = tuple(check_finite("settings_deg", s, low=-TILT_LIMIT_DEG,
                                      high=TILT_LIMIT_DEG) for s in self.settings_deg)
        object.__setattr__(self, "settings_deg", settings)

    def sample(self, rng: np.random.Generator) -> tuple[float, float]:
        """Draw ``(roll_deg, pitch_deg)``."""
        if self.kind == "uniform":
            roll = float(rng.uniform(*self.roll_range_deg))
        else:
            roll = float(self.settings_deg[int(rng.integers(len(self.settings_deg)))])
        pitch = float(rng.uniform(*self.pitch_range_deg))
        return roll, pitch

    def draw(self, rng: np.random.Generator, options: Any = None) -> tuple[float, float]:
        """The tilt of a reset ``(roll_deg, pitch_deg)``: drawn, or set by ``options``.

        The draw always happens (so a seed gives the same generator state whether or not
        the options set the tilt), then ``options["roll_deg"]`` / ``["pitch_deg"]``
        replace its parts.

        Parameters
        ----------
        rng : numpy.random.Generator
            The env's generator.
        options : dict, optional
            ``reset``'s options: only the keys ``roll_deg`` and ``pitch_deg`` [deg], each
            within [-20, 20].

        Raises
        ------
        ConfigError
            Options that are not a dict, have other keys, or a tilt out of range.
        """
        if options is not None and not isinstance(options, Mapping):
            raise fail("options", options, "None or a dict with keys 'roll_deg', 'pitch_deg'",
                       problem="is not supported")
        options = dict(options or {})
        unknown = sorted(map(str, set(options) - {"roll_deg", "pitch_deg"}))
        if unknown:
            raise fail("options", options, "keys 'roll_deg', 'pitch_deg'",
                       problem=f"has unknown keys {unknown}")
        roll, pitch = self.sample(rng)
        if "roll_deg" in options:
            roll = check_finite("options['roll_deg']", options["roll_deg"], low=-TILT_LIMIT_DEG,
                                high=TILT_LIMIT_DEG)
        if "pitch_deg" in options:
            pitch = check_finite("options['pitch_deg']", options["pitch_deg"],
                                 low=-TILT_LIMIT_DEG, high=TILT_LIMIT_DEG)
        return roll, pitch
