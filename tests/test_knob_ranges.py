"""The sourced ranges of the calibration's knobs (issue 30, item 3)."""

from __future__ import annotations

import dataclasses

import pytest

from asm_envs.demos.demonstrator import DemonstratorConfig
from asm_envs.sim.knob_ranges import (
    DEMO_KNOB_RANGES,
    SCENE_KNOB_RANGES,
    TACTILE_KNOB_RANGES,
    KnobRange,
    at_bound,
)
from asm_envs.sim.scene import V1_GRASP, SceneConfig
from asm_envs.sim.tactile import V1_TACTILE, TactileConfig


@pytest.mark.parametrize("table, cls", [(TACTILE_KNOB_RANGES, TactileConfig),
                                        (SCENE_KNOB_RANGES, SceneConfig),
                                        (DEMO_KNOB_RANGES, DemonstratorConfig)])
def test_every_range_is_a_field_with_a_meaning_and_a_source(table, cls) -> None:
    fields = {f.name for f in dataclasses.fields(cls)}
    for name, r in table.items():
        assert name in fields, name
        assert r.low < r.high and r.unit and len(r.what) > 20 and len(r.source) > 30, name
        if name in ("film_counts", "divider_ratio"):
            continue  # coupled with the rest levels: the fit checks the pair (_to_config)
        # every value inside the range is one the config accepts
        for v in (r.low, 0.5 * (r.low + r.high), r.high):
            if cls is SceneConfig and name == "blade_offset":
                cls(pinch_axis="x", blade_offset=v)
            else:
                cls(**{name: v})


def test_at_bound_flags_values_at_either_end() -> None:
    r = KnobRange(0.0, 10.0, "-", "a knob for the test only", "no source: a test")
    assert at_bound(0.05, r) == "low" and at_bound(9.95, r) == "high"
    assert at_bound(5.0, r) is None
    assert r.contains(10.0) and not r.contains(10.01)
    with pytest.raises(ValueError, match="below"):
        KnobRange(1.0, 1.0, "-", "x", "y")


def test_the_v1_calibration_lies_outside_two_ranges() -> None:
    """A finding kept visible: the -v1 calibration's normal gain and edge friction are
    below their physical ranges (docs/robot_grasp.md)."""
    assert not TACTILE_KNOB_RANGES["normal_gain"].contains(V1_TACTILE["normal_gain"])
    assert not SCENE_KNOB_RANGES["edge_friction"].contains(V1_GRASP["edge_friction"])


def test_the_v2_defaults_lie_inside_every_range() -> None:
    """Issue 30, item 3: every knob of the -v2 defaults that has a sourced range is inside
    it (the fit's values at a bound are inside, and reported as findings)."""
    tactile, scene = TactileConfig(), SceneConfig()
    for name, r in TACTILE_KNOB_RANGES.items():
        assert r.contains(getattr(tactile, name)), (name, getattr(tactile, name))
    for name, r in SCENE_KNOB_RANGES.items():
        assert r.contains(getattr(scene, name)), (name, getattr(scene, name))
    assert tactile.finger_sensitivity == (1.0, 1.0)
