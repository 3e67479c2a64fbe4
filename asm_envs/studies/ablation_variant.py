"""What one row of the tactile-pattern ablation runs: its simulator, teacher and protocol.

:class:`AblationOptions` holds the settings every row shares (``asm-envs ablate``'s
options); :func:`variant` builds a row's :class:`~asm_envs.sim.simulator.SimConfig`, its
:class:`~asm_envs.demos.demonstrator.DemonstratorConfig` and whether its nominal unrolls
run the roll-torque loop. The defaults are the robot's grasp (-v2); the -v1 rows rebuild
the -v1 simulator (:data:`~asm_envs.sim.scene.V1_GRASP`,
:data:`~asm_envs.sim.tactile.V1_TACTILE`, a pure-torque teacher, instant tactile loads).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from asm_envs._checks import fail
from asm_envs.demos.demonstrator import DemonstratorConfig
from asm_envs.errors import ConfigError
from asm_envs.sim.knob_ranges import DEMO_KNOB_RANGES, ROBOT_PUSH_LEVER
from asm_envs.sim.scene import V1_GRASP, SceneConfig
from asm_envs.sim.simulator import SimConfig
from asm_envs.sim.tactile import V1_TACTILE, TactileConfig, film_response_range
from asm_envs.studies.ablation_rows import (
    DEFAULT_TILTS,
    ISSUE10_SCENE,
    ISSUE10_TACTILE,
    ROWS_BY_GEOMETRY,
)

__all__ = ["AblationOptions", "check_options", "variant"]


@dataclass(frozen=True)
class AblationOptions:
    """The settings of an ablation run, shared by every row.

    Attributes
    ----------
    geometry : {"robot", "v1"}
        The grasp of the base row: the paper robot's (-v2) or the -v1 scene's.
    rows : tuple of str, optional
        Row ids of :data:`~asm_envs.studies.ablation_rows.ROWS_BY_GEOMETRY`\\ [geometry]
        to run, in order; None for all of the geometry's.
    tilts : tuple of float
        Board rolls of the corrected demos [deg], each in [-20, 20].
    push_lever : float
        Lever of the teacher's press in the robot rows [m], within
        ``DEMO_KNOB_RANGES["push_lever"]``.
    offset_mm : float, optional
        Blade offset along the pinch axis of the base row [mm], in [-6, 6] (negative:
        toward finger 0 = RF); None keeps the geometry's.
    edge_friction : float, optional
        Edge-board friction of the base row, in [0, 10]; None keeps the geometry's.
    overrides : mapping
        ``(group, field) -> value``: a numeric knob overridden in every row, group
        ``"scene"`` (SceneConfig) or ``"tactile"`` (TactileConfig).
    demos : int
        Nominal demos (and unrolls) of each row's skill, >= 1.
    trials : int
        Corrected demos per tilt and row, >= 1.
    seed : int
        Master seed.
    """

    geometry: str = "robot"
    rows: tuple[str, ...] | None = None
    tilts: tuple[float, ...] = DEFAULT_TILTS
    push_lever: float = ROBOT_PUSH_LEVER
    offset_mm: float | None = None
    edge_friction: float | None = None
    overrides: Mapping[tuple[str, str], float] = field(default_factory=dict)
    demos: int = 3
    trials: int = 2
    seed: int = 0

    def row_ids(self) -> list[str]:
        """The rows to run: :attr:`rows`, or every row of the geometry."""
        return list(ROWS_BY_GEOMETRY[self.geometry] if self.rows is None else self.rows)


def check_options(opts: AblationOptions) -> None:
    """Raise :class:`~asm_envs.errors.ConfigError` for any option out of its range."""
    if opts.geometry not in ROWS_BY_GEOMETRY:
        raise fail("geometry", opts.geometry, str(tuple(ROWS_BY_GEOMETRY)),
                   problem="is not supported")
    rows = ROWS_BY_GEOMETRY[opts.geometry]
    wrong = [r for r in opts.row_ids() if r not in rows]
    if wrong:
        raise fail("rows", wrong, f"for geometry {opts.geometry!r}: {', '.join(rows)}")
    if opts.offset_mm is not None and not -6.0 <= opts.offset_mm <= 6.0:
        raise fail("offset_mm", opts.offset_mm, "[-6, 6] (the adapter)")
    if opts.edge_friction is not None and not 0.0 <= opts.edge_friction <= 10.0:
        raise fail("edge_friction", opts.edge_friction, "[0, 10]")
    lever = DEMO_KNOB_RANGES["push_lever"]
    if not lever.contains(opts.push_lever):
        raise fail("push_lever", opts.push_lever, f"[{lever.low:g}, {lever.high:g}] m")
    if any(not -20.0 <= t <= 20.0 for t in opts.tilts):
        raise fail("tilts", list(opts.tilts), "each in [-20, 20] deg")
    for name in ("demos", "trials"):
        if getattr(opts, name) < 1:
            raise fail(name, getattr(opts, name), ">= 1")
    for group, name in opts.overrides:
        if group not in ("scene", "tactile") or not name:
            raise fail("overrides", f"{group}.{name}", "scene.FIELD or tactile.FIELD")


def _row_knobs(row: str, opts: AblationOptions
               ) -> tuple[dict[str, Any], dict[str, Any], float, dict[str, Any]]:
    """A row's scene and tactile changes, its teacher's lever [m] and SimConfig kwargs."""
    scene: dict[str, Any] = {}
    tact: dict[str, Any] = {}
    lever = opts.push_lever
    sim_kw: dict[str, Any] = {}  # the SimConfig defaults: -v2's averaged tactile loads
    if opts.geometry == "v1" or row == "issue21":
        scene, tact, lever = dict(V1_GRASP), dict(V1_TACTILE), 0.0
        sim_kw["tactile_average"] = False
    if opts.offset_mm is not None:
        scene["blade_offset"] = opts.offset_mm * 1e-3
    if opts.edge_friction is not None:
        scene["edge_friction"] = opts.edge_friction
    if row == "no_asymmetry":
        scene["blade_offset"] = 0.0
    elif row == "no_low_friction":
        scene["edge_friction"] = ISSUE10_SCENE["edge_friction"]
    elif row == "equal_fingers":
        tact["finger_sensitivity"] = (1.0, 1.0)
    elif row == "no_shear":
        tact["shear_gain"] = 0.0
    elif row == "no_torsion":
        tact["torsion_gain"] = 0.0
    elif row == "issue10":
        scene, tact = {**V1_GRASP, **ISSUE10_SCENE}, dict(ISSUE10_TACTILE)
    elif row == "no_press":
        lever = 0.0
    elif row == "linear_skin":
        # kappa = 1: the film's largest rise equals its deepest fall
        tact["divider_ratio"] = 1.0
    elif row == "vertical_blade":
        scene["blade_direction"] = "vertical"
    elif row == "mirrored_mounting":
        tact["mounting"] = "mirrored"
    elif row == "pinch_y":
        scene.update(pinch_axis="y", approach_deg=90.0)
    return scene, tact, lever, sim_kw


def variant(row: str, opts: AblationOptions) -> tuple[SimConfig, DemonstratorConfig, bool]:
    """The simulator and teacher of one row, and whether its unrolls run the roll loop.

    Parameters
    ----------
    row : str
        A row id of :data:`~asm_envs.studies.ablation_rows.ROWS_BY_GEOMETRY`.
    opts : AblationOptions
        The run's settings; :attr:`~AblationOptions.overrides` apply to every row, under
        the row's own changes.

    Returns
    -------
    (SimConfig, DemonstratorConfig, bool)
        The row's simulator configuration, its teacher, and True for ``no_protocol``
        (its nominal unrolls run the roll-torque loop, as the corrected demos do).

    Raises
    ------
    ConfigError
        An override naming no field (``--set: ...``), or a row whose knobs are out of range.
    """
    scene, tact, lever, sim_kw = _row_knobs(row, opts)
    extra = {g: {f: v for (gg, f), v in opts.overrides.items() if gg == g}
             for g in ("scene", "tactile")}
    try:
        knobs = {**extra["tactile"], **tact}
        if row == "linear_skin":
            # a symmetric film has a deeper fall: rest the electrodes where it fits the ADC
            base = TactileConfig()
            top, bottom = film_response_range(knobs.get("film_counts", base.film_counts),
                                              knobs["divider_ratio"])
            spread = base.baseline_counts[1] - base.baseline_counts[0]
            knobs["baseline_counts"] = (bottom, min(bottom + spread, 4095.0 - top))
        tcfg = dataclasses.replace(TactileConfig(), **knobs)
        cfg = SimConfig(scene=dataclasses.replace(SceneConfig(), **{**extra["scene"], **scene}),
                        tactile=tcfg, **sim_kw)
    except TypeError as exc:  # an unknown field name
        raise ConfigError(f"--set: {exc}") from None
    except ValueError as exc:
        raise ConfigError(f"row {row}: {exc}") from None
    return cfg, DemonstratorConfig(push_lever=lever), row == "no_protocol"

