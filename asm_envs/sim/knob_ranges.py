"""The physical range of every knob a calibration may move, with its source (issue 30).

Each row says what the knob is physically, the range it may take and where that range
comes from: the BioTac's documentation, a materials table, the robot's model, or a
measurement on the shipped real trials (rest levels, white noise, the largest rise). A
calibration searches inside these ranges only (``asm-envs fit-tactile``), and a fitted
value at a range's bound is a finding that the fit reports, never a reason to widen it.

Measured on the shipped trials (``asm_envs.calibration``; ``asm_envs/data/real_robot/``):

* :data:`REAL_LARGEST_RISE_COUNTS`: the largest rise of any sound electrode above its
  rest, 1645 counts (the hand-208 trial);
* :data:`REAL_WHITE_NOISE_COUNTS`: the white noise of the median channel, 0.57-0.70
  counts (first-difference std / sqrt 2 at 100 Hz).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

__all__ = [
    "DEMO_KNOB_RANGES",
    "KnobRange",
    "REAL_LARGEST_RISE_COUNTS",
    "ROBOT_EDGE_FRICTION",
    "ROBOT_PUSH_LEVER",
    "REAL_WHITE_NOISE_COUNTS",
    "SCENE_KNOB_RANGES",
    "TACTILE_KNOB_RANGES",
    "at_bound",
]

#: The largest rise of a sound electrode above its rest on the shipped trials [counts].
REAL_LARGEST_RISE_COUNTS = 1645.0
#: The white noise of the shipped trials' median channel, lowest and highest [counts].
REAL_WHITE_NOISE_COUNTS = (0.57, 0.70)


@dataclass(frozen=True)
class KnobRange:
    """A knob's physical range.

    Attributes
    ----------
    low, high : float
        The range, in the knob's unit (``low < high``).
    unit : str
        The unit.
    what : str
        What the knob is physically.
    source : str
        Where the range comes from.
    """

    low: float
    high: float
    unit: str
    what: str
    source: str

    def __post_init__(self) -> None:
        if not self.low < self.high:
            raise ValueError(f"KnobRange low={self.low!r} must be below high={self.high!r}")

    def contains(self, value: float) -> bool:
        """True if ``low <= value <= high``."""
        return self.low <= value <= self.high


def at_bound(value: float, rng: KnobRange, *, rel: float = 0.01) -> str | None:
    """``"low"`` or ``"high"`` if ``value`` lies within ``rel`` of the range's width of a
    bound, else None: a fitted value there is a finding to report."""
    tol = rel * (rng.high - rng.low)
    if value <= rng.low + tol:
        return "low"
    if value >= rng.high - tol:
        return "high"
    return None


#: The electrode model's knobs (:class:`asm_envs.sim.tactile.TactileConfig`).
TACTILE_KNOB_RANGES: Mapping[str, KnobRange] = MappingProxyType({
    "normal_gain": KnobRange(
        60.0, 1000.0, "counts/N",
        "counts per newton of kernel-weighted pad force on an electrode",
        "low: SynTouch gives the BioTac's force resolution as about 0.01 N, limited by its "
        "sampling electronics, i.e. one noise level (0.6 counts on the shipped trials) per "
        "0.01 N; high: the 6 N grip, about 1.6 N on the most loaded electrode, must not "
        "drive it past the largest real rise, 1645 counts"),
    "shear_gain": KnobRange(
        -REAL_LARGEST_RISE_COUNTS, REAL_LARGEST_RISE_COUNTS, "counts/N",
        "counts per newton of skin drag toward an electrode (signed: whether a drag toward "
        "an electrode thins or thickens its fluid film is not documented)",
        "a 1 N drag (half the tool's 2 N weight on one finger) moves no electrode further "
        "than the largest rise a real electrode shows, 1645 counts"),
    "torsion_gain": KnobRange(
        -3.3e5, 3.3e5, "counts/(N m)",
        "counts per newton-metre of twist about the contact face, for an electrode one skin "
        "radius from the patch's centre (signed: a twist's drag toward an electrode is as "
        "undocumented as a shear's, and need not share its sign)",
        "a twist of 0.005 N m (1 N at the 5 mm scale of the contact patch) moves no "
        "electrode further than the largest real rise, 1645 counts"),
    "film_counts": KnobRange(
        100.0, 1500.0, "counts",
        "the drive that closes the fluid film over an electrode",
        "with divider_ratio it sets the largest rise, G (1 + kappa), which must reach the "
        "largest real rise (1645 counts), and the electrode's whole range must fit the "
        "12-bit ADC (checked with the rest levels)"),
    "divider_ratio": KnobRange(
        0.3, 10.0, "-",
        "the divider's reference against the open film's impedance: the largest rise over "
        "the deepest fall",
        "the whole range, G (1 + kappa) (1 + 1 / kappa), must fit the 12-bit ADC with the "
        "rest levels; no measurement bounds it further"),
    "kernel_sigma_m": KnobRange(
        0.002, 0.007, "m",
        "width of the spatial kernel from a pad's pressure to an electrode",
        "low: the nearest electrodes are 2.8-4.2 mm apart (layout file), and a kernel of "
        "half that loads both neighbours of a pad between them; high: the 7 mm skin "
        "radius"),
    "lowpass_hz": KnobRange(
        5.0, 50.0, "Hz",
        "cut-off of the first-order filter between the skin and the electrode reading",
        "high: the Nyquist limit of the 100 Hz electrode sampling; the skin and fluid pass "
        "vibrations far above it to the BioTac's pressure sensor (Fishel & Loeb 2012), so "
        "a value at the high bound means no filtering, as expected; low: the real top "
        "electrode keeps 0.03-0.3 of its deviation above 1 Hz"),
    "noise_std_counts": KnobRange(
        0.0, REAL_WHITE_NOISE_COUNTS[1], "counts",
        "std of the electronics' white noise",
        "the real white noise, 0.57-0.70 counts, bounds it from above: it also holds the "
        "1-count rounding (0.29 counts) and the contact's jitter"),
    "drift_std_counts": KnobRange(
        0.0, 2.0, "counts",
        "stationary std of the slow drift of an electrode's rest level",
        "no measurement: each shipped trial is one demonstration, so a per-demo offset "
        "cannot be seen on it; 2 counts is about three times the white noise"),
})

#: The contact model's knobs (:class:`asm_envs.sim.scene.SceneConfig`).
SCENE_KNOB_RANGES: Mapping[str, KnobRange] = MappingProxyType({
    "edge_friction": KnobRange(
        0.2, 0.7, "-",
        "friction of the steel blade's edge on the dry-erase board",
        "glass on metal: 0.2-0.3 lubricated, 0.5-0.7 clean and dry (Schneider, coefficient "
        "of friction reference chart); a dry-erase board's glossy coating under dry-erase "
        "ink, whose release agent lubricates, sits at the low end"),
    "pad_friction": KnobRange(
        0.25, 1.2, "-",
        "friction of the BioTac's silicone skin on the tool adapter",
        "silicone rubber: from under 0.25 to over 0.75 coated, about 1.0 for tacky "
        "uncoated silicone (NuSil, via silicone friction tables); 1.2 keeps MuJoCo's soft "
        "friction from creeping (SceneConfig)"),
    "blade_offset": KnobRange(
        -0.008, 0.008, "m",
        "the blade's offset from the adapter's centre along the pinch axis",
        "the adapter's half width along the pinch (SceneConfig.adapter_half)"),
})

#: The edge friction the robot-grasp recordings use (the ablation's base row, the fit's
#: default recording): inside SCENE_KNOB_RANGES["edge_friction"], chosen before any result.
ROBOT_EDGE_FRICTION = 0.3
#: The teacher's press lever the robot-grasp recordings use [m]: inside
#: DEMO_KNOB_RANGES["push_lever"], between the spreading fingers' axes and their knuckles.
ROBOT_PUSH_LEVER = 0.04

#: The teacher's knobs (:class:`asm_envs.demos.demonstrator.DemonstratorConfig`).
DEMO_KNOB_RANGES: Mapping[str, KnobRange] = MappingProxyType({
    "push_lever": KnobRange(
        0.025, 0.075, "m",
        "how far from the roll axis the human presses on the robot's hand",
        "the Barrett hand's spreading fingers turn about axes 0.025 m from the palm's "
        "centre and reach 0.05 m further out with their first link (hand.urdf.xacro of "
        "usc-clmc/usc-arm-calibration)"),
})
