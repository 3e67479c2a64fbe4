"""Faulty electrode channels of a real trial: duplicates of another channel, and flat ones.

A BioTac logged through a faulty connector or multiplexer can report one electrode's
reading under two names, or a channel that never moves. The hand-208 trial's left finger
does the first (``../shared/data/robot_geometry.md``): its LF channels come in identical
pairs (LF14 = LF16 within 3 counts over the whole trial, while both move 166 counts).
A target computed on such a channel (an RF6 / LF16 ratio, a pattern cosine over all 38
channels) would calibrate the simulator against a wiring fault, so the loader finds them
itself (:func:`detect_channel_faults`) and every target can leave them out.

The two tests, on the raw counts of all primitives pooled:

* **Duplicate.** Two channels ``a`` and ``b`` whose largest difference ``max |a - b|``
  is at most ``duplicate_tol_counts`` (4 counts: the hand-208 pairs differ by 2-4, the
  12-bit ADC's rounding and noise on two conversions of one signal) *and* each of which
  moves at least ``duplicate_range_ratio`` (3) times that difference. The second
  condition keeps two quiet but sound electrodes apart: on the +2.5 deg trial LF12 and
  LF17 stay within 3 counts of each other, but each moves only 3-5 counts, so their
  agreement says nothing; the hand-208 pairs move 11-166 counts, 3.7-83 times their
  difference.
* **Flat.** A channel whose range (max - min) is at most ``flat_range_counts`` (1 count):
  it shows not even the ADC noise (the quietest sound channel of the shipped trials
  moves 3 counts).

Nothing here fits anything; it only reads the counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from asm_envs._checks import check_finite, require

__all__ = ["ChannelFaults", "detect_channel_faults"]


@dataclass(frozen=True)
class ChannelFaults:
    """The faulty channels of a recording.

    Attributes
    ----------
    duplicate_pairs : tuple of (str, str, float)
        ``(first, second, max |a - b| [counts])`` for each pair of channels that
        duplicate each other, in channel order.
    flat : tuple of str
        Channels that do not move.
    unsound : tuple of str
        Every channel a target must not use, in channel order: both members of each
        duplicate pair (which of the two is the real electrode cannot be told) and the
        flat channels.
    """

    duplicate_pairs: tuple[tuple[str, str, float], ...]
    flat: tuple[str, ...]
    unsound: tuple[str, ...]

    @property
    def any(self) -> bool:
        """True if any channel is faulty."""
        return bool(self.unsound)

    def describe(self) -> str:
        """One line naming the faults, e.g. ``"duplicates LF14=LF16 (3 counts); flat: -"``."""
        dup = ", ".join(f"{a}={b} ({d:g} counts)" for a, b, d in self.duplicate_pairs) or "-"
        return f"duplicates {dup}; flat: {', '.join(self.flat) or '-'}"

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready summary: the pairs, the flat and the unsound channels."""
        return {"duplicate_pairs": [list(p) for p in self.duplicate_pairs],
                "flat": list(self.flat), "unsound": list(self.unsound)}


def detect_channel_faults(
    counts: np.ndarray,
    names: Sequence[str],
    *,
    duplicate_tol_counts: float = 4.0,
    duplicate_range_ratio: float = 3.0,
    flat_range_counts: float = 1.0,
) -> ChannelFaults:
    """Find channels that duplicate another and channels that do not move.

    Parameters
    ----------
    counts : ndarray, shape (k, n_channels)
        Raw electrode counts, one row per sample (all primitives of a trial stacked).
    names : sequence of str
        Channel names, one per column.
    duplicate_tol_counts : float, default 4
        Largest difference [counts] two channels may show and still be one signal.
    duplicate_range_ratio : float, default 3
        How many times its difference from the other each channel of a duplicate pair
        must move (its range), so that agreement means something.
    flat_range_counts : float, default 1
        A channel whose range [counts] is at most this is flat.

    Returns
    -------
    ChannelFaults
    """
    x = np.asarray(counts, dtype=np.float64)
    require("counts.shape", x.shape, x.ndim == 2 and x.shape[0] >= 2,
            "(k >= 2, n_channels)")
    require("counts", "non-finite values", bool(np.all(np.isfinite(x))), "finite values")
    names = [str(n) for n in names]
    require("names", len(names), len(names) == x.shape[1], f"{x.shape[1]} (one per column)")
    check_finite("duplicate_tol_counts", duplicate_tol_counts, low=0.0)
    check_finite("duplicate_range_ratio", duplicate_range_ratio, low=0.0)
    check_finite("flat_range_counts", flat_range_counts, low=0.0)
    span = x.max(axis=0) - x.min(axis=0)
    pairs: list[tuple[str, str, float]] = []
    n = x.shape[1]
    for i in range(n - 1):
        # (k, n - i - 1) at a time: one column against every later one
        diff = np.abs(x[:, i + 1:] - x[:, i:i + 1]).max(axis=0)
        for off in np.flatnonzero(diff <= duplicate_tol_counts):
            j = i + 1 + int(off)
            d = float(diff[off])
            if min(span[i], span[j]) >= duplicate_range_ratio * max(d, 1.0):
                pairs.append((names[i], names[j], d))
    flat = tuple(names[i] for i in np.flatnonzero(span <= flat_range_counts))
    bad = {a for a, _, _ in pairs} | {b for _, b, _ in pairs} | set(flat)
    return ChannelFaults(duplicate_pairs=tuple(pairs), flat=flat,
                         unsound=tuple(nm for nm in names if nm in bad))
