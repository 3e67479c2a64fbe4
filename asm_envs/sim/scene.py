"""The scraping scene, built in code with :class:`mujoco.MjSpec`.

Frames and axes (world frame, z up)
-----------------------------------
* The scraping stroke runs along world **+y**; the 11 mm blade edge lies along world **x**.
* Board **roll** is a rotation about world **y** (the stroke axis): it tilts the surface
  *under* the edge, so one end of the edge touches first. Board **pitch** is a rotation
  about world **x** (it tilts the path up/down the stroke). The board orientation is
  ``R_board = R_y(roll) @ R_x(pitch)``; its pivot is the board-frame origin, which lies on
  the painted surface at the middle of the path, so a tilt keeps the path at the same height.
* The board is a static body; :func:`set_board_tilt` edits ``model.body_quat`` (no rebuild).

The hand
--------
Three slides (x, y, z) and three hinges (yaw about z, pitch about x, roll about y, in that
chain order, so ``R_hand = R_z(yaw) @ R_x(pitch) @ R_y(roll)``), each driven by a MuJoCo
position actuator: the Cartesian impedance controller runs in C. All joint axes pass
through the tool centre point (TCP), the nominal centre of the blade edge, so the hand
pose *is* the TCP pose and a roll turns the edge about its own centre.

The hand body carries a wrist force/torque sensor (``force`` + ``torque`` sensors at the
``wrist`` site, placed at the TCP: a wrist sensor whose wrench is expressed at the tool
point) and two fingers. Each finger is a slide along the pinch axis with a position
actuator that squeezes the adapter (grasp compliance). Each fingertip body frame *is* the
BioTac sensor frame (+x distal, contact face -z toward the adapter), with ``force`` and
``torque`` sensors at its origin (the fingertip's total contact wrench, for the shear and
torsion terms of the electrode model). Its skin is a set of small sphere pads at
:func:`asm_envs.sim.tactile.default_pad_layout` points, each inside a site of the same name.

**The robot's grasp** (issue 30, the default since env ids -v2; ``docs/robot_grasp.md``).
The paper robot's own kinematics pinch across the stroke, along world x
(``SceneConfig.pinch_axis="x"``), with the hand tilted forward: the fingers' distal axis
(the palm's approach axis, :func:`approach_axis`) points forward and
:data:`ROBOT_APPROACH_DEG` (33.6 deg) below horizontal, as the real trials' logged palm
pose does. Finger 0 sits at world -x, where the robot's RF is, so a board's roll tilts the
tool *inside* the pinch plane, as on the robot. The adapter's long axis lies along the
approach, and the blade leaves it along the approach (``blade_direction="approach"``, a
straight tool) or straight down (``"vertical"``, an ablation). The TCP stays the centre
of the edge and the hand frame stays world-aligned at the nominal pose, so the skill, the
controller and the coupling term live in the same frame in every grasp. :data:`V1_GRASP`
is the -v1 scene (the pinch along the stroke with the fingers straight down), kept for
ablations.

The tool
--------
A free body: a box-shaped adapter pinched between the fingertips, carrying a thin scraper
blade whose 11 mm edge is a row of 7 small sphere geoms, each on its own sprung slide
(edge compliance), so the load distribution along the edge follows the tilt instead of
collapsing onto one corner. ``touch`` sensors on the pad/edge sites are optional
(``touch_sensors``); the simulator reads the same normal forces from the contact list.

Collision filtering: pads collide only with the adapter, edge spheres only with the board
(contype/conaffinity bits), so nothing else can touch.

Cameras
-------
World-fixed, placed by look-at (:data:`CAMERAS`): ``side`` and ``front`` frame the hand and
the path, ``closeup`` the path, and ``contact`` the blade's edge on the board, looking along
the stroke (+y) from behind its start and a little to +x, so that a roll misalignment shows
as the edge tilting against the board, and the paint left behind (a stripe, when the edge
is not flat) next to the blade. Cameras have no physics: adding one changes no simulated
number.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np

from asm_envs._checks import check_choice, check_finite, check_int, fail, require
from asm_envs.sim.knob_ranges import ROBOT_EDGE_FRICTION
from asm_envs.sim.tactile import default_pad_layout

HAND_JOINTS = ("hand_x", "hand_y", "hand_z", "hand_yaw", "hand_pitch", "hand_roll")
FINGER_JOINTS = ("finger0_slide", "finger1_slide")

_PAD_BIT = 1  # pads <-> adapter
_EDGE_BIT = 2  # edge spheres <-> board

#: Cameras of the scene (world-fixed): ``side`` and ``front`` frame the hand and the path,
#: ``closeup`` the path, ``contact`` the blade's edge on the board along the stroke.
CAMERAS = ("side", "front", "closeup", "contact")
#: Position of the ``contact`` camera [m] (world frame): behind the stroke's start, 22 deg
#: off the stroke axis toward +x.
CONTACT_CAMERA_EYE = (0.05, -0.12, 0.04)
#: Point the ``contact`` camera looks at [m]: the board surface ahead of the blade.
CONTACT_CAMERA_TARGET = (0.0, 0.012, 0.006)
#: Vertical field of view of the ``contact`` camera [deg].
CONTACT_CAMERA_FOVY_DEG = 34.0


#: The paper robot's palm approach axis below horizontal [deg]: the mean over primitives
#: 2 and 3 (the contact primitives) of both shipped real trials' logged palm orientation,
#: each (trial, primitive) weighted equally (34.3, 32.5, 34.6, 32.9 deg; primitive 1 is
#: 32.2-32.6). The logged pose is forward kinematics of the logged joints
#: (docs/robot_grasp.md; ``tests/test_robot_grasp.py`` recomputes it from the trials).
ROBOT_APPROACH_DEG = 33.6


@dataclass(frozen=True)
class SceneConfig:
    """Geometry and physical parameters of the scene (SI units).

    Defaults and why
    ----------------
    * ``timestep`` 1/600 s: two substeps per 300 Hz control step, below the 2 ms bound.
    * **Edge compliance.** The 11 mm edge is 7 spheres (radius 0.9 mm), each on its own
      sprung slide along the blade axis (``edge_stiffness`` 500 N/m per segment, critically
      damped; ``edge_travel`` 3 mm). Under the 1 N contact load a segment flexes by
      ~0.3 mm, comparable with the height drop across the edge at a few degrees of tilt
      (11 mm * sin 2.5 deg = 0.48 mm), so the load spreads over the edge and its centroid
      (and the contact torque) keeps growing over 0-10 deg: all 7 segments loaded at
      2.5 deg, 6 at 5 deg, 4 at 10 deg. A rigid edge (or MuJoCo soft contact alone, whose
      penetration is ~0.1 mm) puts the load on one corner at any tilt: sign only.
    * **Skin.** 10 pads per finger: the two central rows (+-12 deg) of the BioTac face at
      5 stations along it (``pad_n_along``/``pad_n_across``/``pad_x_range``/
      ``pad_half_angle_deg``, via :func:`~asm_envs.sim.tactile.default_pad_layout`); the
      +-36 deg rows of the 6 x 4 default sit 1.2 mm behind the face and never touch the
      flat adapter. Friction 1.2 (silicone on plastic). The contact is stiff-ish
      (``pad_solref`` 5 ms/``pad_solimp``) and ``impratio`` is 100 with elliptic cones:
      MuJoCo's soft friction otherwise *creeps* (a 6 N grip let the tool slide ~2 cm
      during a stroke at impratio 10 with soft pads). With the pinch along the roll axis
      the grasp resists roll by friction alone: at impratio 30 with 10 ms pads the 4 mm
      in-contact shift of primitive 2 turned the tool 1.0 deg in the grasp on a flat
      board; now 0.2 deg, and the slip of an episode is about 0.6 mm. For a rigid
      tool on linear pad springs the pressure *distribution* follows from equilibrium, so
      stiffer pads do not weaken the tactile signal. This is the main physics cost.
    * **Grasp compliance.** Finger slides with ``finger_kp`` 400 N/m squeezing to
      ``grip_force`` 6 N (15 mm preload): the adapter can shift/rotate slightly in the
      pinch, and any lateral load moves force from one finger to the other.
    * **Tool.** 0.2 kg (a metal scraper, 60 % of the mass below the grasp, in a light
      printed adapter). Its weight, seen in the hand frame after the hand rolls to a tilted
      board, shifts the pinch balance by ``m g sin(tilt)`` -- one of the ways the tilt
      magnitude reaches the pads, together with the tilted contact normal and the edge's
      load centroid before the correction.
    * **Hand impedance.** 3000 N/m translational, 30 N m/rad rotational, critically damped
      (MuJoCo position actuators); the known tool weight is fed forward (no sag).
    """

    timestep: float = 1.0 / 600.0
    # Board / tilt stage
    board_size: tuple[float, float, float] = (0.10, 0.12, 0.005)  # half sizes [m]
    board_friction: float = 0.3
    # Nominal hand home: TCP above the board origin [m]
    home_pos: tuple[float, float, float] = (0.0, -0.0325, 0.087)
    # Hand impedance
    hand_kp_lin: float = 3000.0
    hand_kp_rot: float = 30.0
    hand_mass: float = 0.3
    # Tool
    edge_width: float = 0.011
    n_edge: int = 7
    edge_radius: float = 0.0009
    edge_solref: tuple[float, float] = (0.004, 1.0)
    edge_solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    edge_stiffness: float = 500.0  # per edge segment [N/m]
    edge_mass: float = 0.001  # per segment [kg]
    edge_armature: float = 0.001  # [kg], adds inertia to keep the spring stable at dt
    edge_travel: float = 0.003  # max flex of a segment [m]
    # Steel on a painted board: 0.3, inside the published 0.2-0.7 for the materials
    # (asm_envs.sim.knob_ranges.SCENE_KNOB_RANGES, with the source), chosen before any
    # result (issue 30). The -v1 scene's 0.02 was fitted on the other grasp and lay below
    # that range (V1_GRASP; docs/robot_grasp.md).
    edge_friction: float = ROBOT_EDGE_FRICTION
    blade_height: float = 0.040  # edge to adapter bottom [m]
    blade_thickness: float = 0.001
    adapter_half: tuple[float, float, float] = (0.008, 0.006, 0.015)  # half sizes [m]
    adapter_center_z: float = 0.055  # above the TCP [m]
    tool_mass: float = 0.2  # adapter + blade [kg]
    # Blade (and so the tool's mass below the grasp) off the adapter's centre along the pinch
    # axis, toward finger 1 when positive [m]: an asymmetric grasp. 0: the edge centred
    # between the fingers, the robot grasp's stated assumption (the logs cannot tell;
    # docs/robot_grasp.md). The -v1 scene put it at -6 mm, the adapter's face on RF's side.
    blade_offset: float = 0.0
    blade_mass_fraction: float = 0.6  # metal scraper below the grasp, light printed adapter
    # Fingers / skin
    pad_n_along: int = 5
    pad_n_across: int = 2
    pad_x_range: tuple[float, float] = (-0.0145, -0.0001)  # sensor-frame x span [m]
    pad_half_angle_deg: float = 12.0
    pad_radius: float = 0.0015
    pad_solref: tuple[float, float] = (0.005, 1.0)
    pad_solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    pad_friction: float = 1.2  # silicone on the adapter; range 0.25-1.2 (SCENE_KNOB_RANGES)
    finger_mass: float = 0.02
    finger_kp: float = 400.0
    finger_damping: float = 4.0
    grip_force: float = 6.0
    # The pinch runs along world x, across the stroke, with finger 0 (RF) at world -x, as
    # the robot's kinematics give it (docs/robot_grasp.md); "y" (along the stroke and the
    # roll axis) is the -v1 scene, kept as an ablation (V1_GRASP).
    pinch_axis: str = "x"
    # The palm's approach axis (the fingers' distal axis) below horizontal, in the stroke's
    # vertical plane, pointing forward (+y) [deg]: the robot's logged palm pose
    # (ROBOT_APPROACH_DEG, 33.6); 90 hangs the fingers straight down (the -v1 scene).
    approach_deg: float = ROBOT_APPROACH_DEG
    # Which way the blade leaves the adapter: along the approach axis ("approach", a
    # straight tool) or straight down to meet the board square ("vertical"). The same at
    # approach_deg = 90.
    blade_direction: str = "approach"
    # Solver
    impratio: float = 100.0
    iterations: int = 50
    touch_sensors: bool = False
    pad_layout: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        # Every field is checked here, before MuJoCo sees it: MuJoCo accepts NaN friction
        # or a zero gain and fails later (or never), far from the knob that caused it.
        check_finite("timestep", self.timestep, low=0.0, high=0.002, low_open=True)
        _check_vector("board_size", self.board_size, 3, low=0.0, high=1.0, low_open=True)
        _check_vector("home_pos", self.home_pos, 3, low=-1.0, high=1.0)
        _check_vector("adapter_half", self.adapter_half, 3, low=0.0, high=0.1, low_open=True)
        _check_vector("pad_x_range", self.pad_x_range, 2, low=-0.1, high=0.1)
        for name in ("edge_solref", "pad_solref"):
            # MuJoCo's standard form (time constant [s], damping ratio), both positive
            _check_vector(name, getattr(self, name), 2, low=0.0, high=10.0, low_open=True)
        for name in ("edge_solimp", "pad_solimp"):
            _check_solimp(name, getattr(self, name))
        # Gains, masses and lengths: positive (a zero hand gain divides the payload
        # feed-forward by zero, a zero mass fails the compile); frictions and damping >= 0.
        for name, high in (("hand_kp_lin", 1e6), ("hand_kp_rot", 1e4), ("hand_mass", 100.0),
                           ("edge_width", 0.1), ("edge_radius", 0.01),
                           ("edge_stiffness", 1e6), ("edge_mass", 1.0),
                           ("edge_travel", 0.05), ("blade_height", 0.5),
                           ("blade_thickness", 0.01), ("adapter_center_z", 0.5),
                           ("tool_mass", 100.0), ("pad_radius", 0.01), ("finger_mass", 10.0),
                           ("finger_kp", 1e6), ("grip_force", 1e3), ("impratio", 1e4)):
            check_finite(name, getattr(self, name), low=0.0, high=high, low_open=True)
        # within the adapter: the blade must stay between the fingers
        check_finite("blade_offset", self.blade_offset,
                     low=-self.pinch_half_width, high=self.pinch_half_width)
        for name, high in (("board_friction", 10.0), ("edge_friction", 10.0),
                           ("pad_friction", 10.0), ("edge_armature", 1.0),
                           ("finger_damping", 1e4)):
            check_finite(name, getattr(self, name), low=0.0, high=high)
        check_finite("blade_mass_fraction", self.blade_mass_fraction, low=0.0, high=1.0,
                     low_open=True, high_open=True)
        check_finite("pad_half_angle_deg", self.pad_half_angle_deg, low=0.0, high=90.0,
                     low_open=True, high_open=True)
        # Counts bound the model's size (geoms, pads), so a config cannot ask for a
        # model that takes minutes to compile.
        check_int("n_edge", self.n_edge, 2, 64)
        check_int("pad_n_along", self.pad_n_along, 1, 32)
        check_int("pad_n_across", self.pad_n_across, 1, 16)
        check_int("iterations", self.iterations, 1, 10_000)
        check_choice("pinch_axis", self.pinch_axis, PINCH_AXES)
        check_finite("approach_deg", self.approach_deg, low=0.0, high=90.0, low_open=True)
        check_choice("blade_direction", self.blade_direction, BLADE_DIRECTIONS)
        # The pads face each other along the pinch axis, so the finger's distal axis must
        # be perpendicular to it: a finger tilted forward (approach < 90) needs the pinch
        # across the stroke (x), as on the robot.
        require("approach_deg", self.approach_deg,
                self.pinch_axis == "x" or self.approach_deg == 90.0,
                "90 with pinch_axis='y' (the finger axis must be perpendicular to the pinch)")
        require("touch_sensors", self.touch_sensors, isinstance(self.touch_sensors, bool),
                "True or False")

    @property
    def pinch_half_width(self) -> float:
        """The adapter's half size along the pinch axis [m]: how far the blade may sit off
        its centre (``blade_offset``) and stay between the fingers."""
        return self.adapter_half[PINCH_AXES.index(self.pinch_axis)]


def _check_vector(name: str, value: Any, n: int, *, low: float, high: float,
                 low_open: bool = False) -> tuple[float, ...]:
    """``value`` as ``n`` finite floats, each in [low, high] (``(low, high]`` if ``low_open``).

    Parameters
    ----------
    name : str
        Parameter name for the error message (entries are named ``name[i]``).
    value : sequence of float
        The vector.
    n : int
        Required length.
    low, high : float
        Bounds of every entry.
    low_open : bool
        Exclude ``low``.

    Returns
    -------
    tuple of float

    Raises
    ------
    ConfigError
        A ``ValueError`` naming the parameter, its value and the allowed range.
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) \
            or len(value) != n:
        raise fail(name, value, f"{n} numbers in {'(' if low_open else '['}{low}, {high}]")
    return tuple(check_finite(f"{name}[{i}]", v, low=low, high=high, low_open=low_open)
                 for i, v in enumerate(value))


def _check_solimp(name: str, value: Any) -> tuple[float, ...]:
    """MuJoCo ``solimp`` ``(dmin, dmax, width, midpoint, power)`` within MuJoCo's ranges.

    ``0 < dmin <= dmax < 1``, ``width > 0`` [m], ``0 < midpoint < 1``, ``power >= 1``.
    """
    allowed = "(dmin, dmax, width, midpoint, power) with 0 < dmin <= dmax < 1, 0 < width " \
              "<= 1, 0 < midpoint < 1, 1 <= power <= 100"
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) \
            or len(value) != 5:
        raise fail(name, value, allowed)
    try:
        dmin, dmax, width, mid, power = (float(v) for v in value)
    except (TypeError, ValueError):
        raise fail(name, value, allowed, problem="is not a number") from None
    ok = (0.0 < dmin <= dmax < 1.0 and 0.0 < width <= 1.0 and 0.0 < mid < 1.0
          and 1.0 <= power <= 100.0)
    require(name, value, ok, allowed)
    return dmin, dmax, width, mid, power


def pad_layout(config: SceneConfig) -> tuple[np.ndarray, np.ndarray]:
    """Pad skin points and outward normals (sensor frame) for ``config``."""
    if config.pad_layout is not None:
        return config.pad_layout
    return default_pad_layout(config.pad_n_along, config.pad_n_across,
                              x_range_m=config.pad_x_range,
                              half_angle_deg=config.pad_half_angle_deg)


def _mat_to_quat(mat: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(mat, dtype=np.float64).ravel())
    return q


def _look_at(eye: np.ndarray, target: np.ndarray) -> list[float]:
    """Camera ``xyaxes`` looking from ``eye`` at ``target`` with world z up."""
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    return [*right.tolist(), *up.tolist()]


PINCH_AXES = ("x", "y")
#: Allowed :attr:`SceneConfig.blade_direction`.
BLADE_DIRECTIONS = ("approach", "vertical")

#: The -v1 scene's fields that issue 30 changed (env ids -v1, asm-envs 0.2 unreleased):
#: the pinch along the stroke with the fingers straight down, the blade in the adapter's
#: face on RF's side and the edge friction issue 21 fitted below its published range.
#: ``dataclasses.replace(SceneConfig(), **V1_GRASP)`` builds it, for ablations.
V1_GRASP: Mapping[str, Any] = MappingProxyType(
    {"pinch_axis": "y", "approach_deg": 90.0, "blade_offset": -0.006, "edge_friction": 0.02})


def approach_axis(approach_deg: float = 90.0) -> np.ndarray:
    """The palm's approach axis in the hand frame: forward (+y) and ``approach_deg`` down.

    Parameters
    ----------
    approach_deg : float
        Angle below horizontal [deg], in (0, 90]; 90 is straight down, exactly
        ``(0, 0, -1)``.

    Returns
    -------
    ndarray, shape (3,)
        Unit vector ``(0, cos a, -sin a)``.
    """
    check_finite("approach_deg", approach_deg, low=0.0, high=90.0, low_open=True)
    if approach_deg == 90.0:
        return np.array([0.0, 0.0, -1.0])  # exact: the -v1 scene's numbers are unchanged
    a = math.radians(approach_deg)
    return np.array([0.0, math.cos(a), -math.sin(a)])


def finger_sensor_rotation(side: int, pinch_axis: str = "y", approach_deg: float = 90.0
                           ) -> np.ndarray:
    """Rotation hand <- BioTac sensor frame for finger ``side`` (0 on the -, 1 on the + side).

    Sensor +x (distal) runs along the palm's approach axis (:func:`approach_axis`), the
    contact face -z points at the adapter along the hand's ``pinch_axis``, and the lateral
    axis follows from the right-handed frame, ``y_s = z_s x x_s``: the BioTac sits on the
    finger with its face toward the other finger, so nothing else is free. With the pinch
    along x and the fingers tilted forward (the robot), finger 0's electrodes 1-6 (the
    sensor's -y side) face up and forward, toward the middle finger, and finger 1's
    electrodes 11-16 do (docs/robot_grasp.md).
    """
    check_choice("pinch_axis", pinch_axis, PINCH_AXES)
    x_s = approach_axis(approach_deg)
    axis = np.zeros(3)
    axis[PINCH_AXES.index(pinch_axis)] = 1.0
    require("approach_deg", approach_deg, abs(float(x_s @ axis)) < 1e-12,
            "an approach perpendicular to the pinch axis")
    z_s = -axis if side == 0 else axis
    y_s = np.cross(z_s, x_s)
    return np.stack([x_s, y_s, z_s], axis=1)


def _blade_axis(cfg: SceneConfig) -> np.ndarray:
    """Unit vector (hand frame) from the edge up the blade toward the adapter."""
    if cfg.blade_direction == "vertical":
        return np.array([0.0, 0.0, 1.0])
    return -approach_axis(cfg.approach_deg)


def _frame_with_z(z_axis: np.ndarray) -> np.ndarray | None:
    """Rotation whose x is world x and whose z is ``z_axis`` (perpendicular to x).

    None where it would be the identity (``z_axis`` = +z), so the -v1 scene keeps
    identity frames and its numbers bit for bit.
    """
    z = np.asarray(z_axis, dtype=np.float64)
    if np.array_equal(z, [0.0, 0.0, 1.0]):
        return None
    x = np.array([1.0, 0.0, 0.0])
    return np.stack([x, np.cross(z, x), z], axis=1)


def _quat_kw(rot: np.ndarray | None) -> dict[str, list[float]]:
    """``{"quat": ...}`` for a rotation, ``{}`` for None (MuJoCo's identity default)."""
    return {} if rot is None else {"quat": _mat_to_quat(rot).tolist()}


def build_spec(config: SceneConfig | None = None) -> mujoco.MjSpec:
    """Build the scene as an :class:`mujoco.MjSpec` (see the module docstring)."""
    cfg = config if config is not None else SceneConfig()
    spec = mujoco.MjSpec()
    spec.modelname = "tilt_board_scraping"
    spec.compiler.degree = False  # all angles in this file are radians
    opt = spec.option
    opt.timestep = cfg.timestep
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = cfg.impratio
    opt.iterations = cfg.iterations
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.visual.quality.shadowsize = 2048

    world = spec.worldbody
    world.add_light(pos=[0.15, -0.2, 0.5], dir=[-0.3, 0.4, -1.0], diffuse=[0.8, 0.8, 0.8])
    world.add_light(pos=[-0.2, 0.1, 0.6], dir=[0.3, -0.1, -1.0], diffuse=[0.4, 0.4, 0.4])
    world.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.5, 0.5, 0.01], pos=[0, 0, -0.08],
        rgba=[0.85, 0.85, 0.82, 1], contype=0, conaffinity=0,
    )
    # --- board on the tilt stage: static body, orientation edited at reset ---
    stage = world.add_body(name="stage", pos=[0, 0, -0.04])
    stage.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.035, 0], pos=[0, 0, -0.005],
                   rgba=[0.3, 0.3, 0.32, 1], contype=0, conaffinity=0)
    board = world.add_body(name="board", pos=[0, 0, 0])
    bx, by, bz = cfg.board_size
    board.add_geom(
        name="board", type=mujoco.mjtGeom.mjGEOM_BOX, size=[bx, by, bz], pos=[0, 0, -bz],
        rgba=[0.95, 0.95, 0.95, 1], friction=[cfg.board_friction, 0.005, 0.0001],
        contype=0, conaffinity=_EDGE_BIT, condim=3,
    )
    board.add_site(name="board_frame", size=[0.002, 0, 0], rgba=[0, 0, 0, 0])

    # --- hand: 3 slides + 3 hinges, axes through the TCP ---
    parent = world
    axes = {
        "hand_x": (mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
        "hand_y": (mujoco.mjtJoint.mjJNT_SLIDE, [0, 1, 0]),
        "hand_z": (mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1]),
        "hand_yaw": (mujoco.mjtJoint.mjJNT_HINGE, [0, 0, 1]),
        "hand_pitch": (mujoco.mjtJoint.mjJNT_HINGE, [1, 0, 0]),
        "hand_roll": (mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0]),
    }
    link_mass = cfg.hand_mass / 6.0
    for i, name in enumerate(HAND_JOINTS):
        body = parent.add_body(name=name + "_link", pos=list(cfg.home_pos) if i == 0 else [0, 0, 0])
        body.mass = link_mass
        body.inertia = [1e-4, 1e-4, 1e-4]
        body.explicitinertial = True
        body.gravcomp = 1.0
        jtype, axis = axes[name]
        jnt = body.add_joint(name=name, type=jtype, axis=axis, damping=0.0, armature=0.01)
        if jtype == mujoco.mjtJoint.mjJNT_HINGE:
            jnt.range = [-0.7, 0.7]
            jnt.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        parent = body
    hand = parent.add_body(name="hand", gravcomp=1.0)
    hand.add_site(name="tcp", size=[0.001, 0, 0], rgba=[1, 0, 0, 0])
    # F/T sensor site at the TCP: a wrist sensor whose reading is expressed at the tool point
    hand.add_site(name="wrist", pos=[0, 0, 0], size=[0.004, 0, 0], rgba=[0.2, 0.2, 0.2, 0])
    # --- grasp geometry (hand frame): the approach axis, the blade, the adapter ---
    ax, ay, az = cfg.adapter_half
    approach = approach_axis(cfg.approach_deg)
    blade_up = _blade_axis(cfg)
    # The blade runs from the edge (at the TCP) up to the adapter's distal face; the
    # adapter's long axis lies along the approach, centred az behind that face.
    if np.array_equal(blade_up, -approach):
        # a straight tool: the same point, written so the -v1 scene's numbers stay exact
        adapter_c = cfg.adapter_center_z * blade_up
    else:
        adapter_c = (cfg.adapter_center_z - az) * blade_up - az * approach
    adapter_rot = _frame_with_z(-approach)
    blade_rot = _frame_with_z(blade_up)
    # the palm, behind the adapter along the approach (visual; its mass is compensated)
    palm_c = np.array([0.0, 0.0, 0.1]) if adapter_rot is None else \
        adapter_c - (0.1 - cfg.adapter_center_z) * approach
    hand.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.015, 0.012],
                  pos=palm_c.tolist(), rgba=[0.25, 0.27, 0.3, 1], contype=0, conaffinity=0,
                  mass=0.05, **_quat_kw(adapter_rot))

    # --- fingers ---
    pad_pos, pad_nrm = pad_layout(cfg)
    pad_face_z = float(np.min(pad_pos[:, 2]))  # most protruding skin point (sensor -z)
    pinch = PINCH_AXES.index(cfg.pinch_axis)
    half_pinch = (ax, ay)[pinch]  # adapter half-width between the fingers
    for side in (0, 1):
        rot = finger_sensor_rotation(side, cfg.pinch_axis, cfg.approach_deg)
        sign = -1.0 if side == 0 else 1.0
        # sensor origin such that pads centred on the adapter and the skin just touches it
        x_center = 0.5 * (pad_pos[:, 0].min() + pad_pos[:, 0].max())
        origin = adapter_c - x_center * approach
        origin[pinch] = sign * (half_pinch - pad_face_z)
        fbody = hand.add_body(name=f"finger{side}", pos=origin.tolist(),
                              quat=_mat_to_quat(rot).tolist())
        fbody.mass = cfg.finger_mass
        fbody.inertia = [2e-6, 2e-6, 2e-6]
        fbody.explicitinertial = True
        fbody.gravcomp = 1.0
        # slide along -z_sensor: positive q closes the finger onto the adapter
        fbody.add_joint(name=FINGER_JOINTS[side], type=mujoco.mjtJoint.mjJNT_SLIDE,
                        axis=[0, 0, -1], damping=cfg.finger_damping, armature=0.001,
                        range=[-0.01, 0.03], limited=mujoco.mjtLimited.mjLIMITED_TRUE)
        fbody.add_site(name=f"fingertip{side}", size=[0.001, 0, 0], rgba=[0, 0, 0, 0])
        # BioTac body: visual capsule along sensor x
        fbody.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[-0.03, 0, 0, 0.0, 0, 0],
                       size=[0.0068, 0, 0], rgba=[0.85, 0.7, 0.45, 1], contype=0, conaffinity=0,
                       mass=0.0)
        for j, (p, n) in enumerate(zip(pad_pos, pad_nrm, strict=True)):
            c = p - cfg.pad_radius * n
            fbody.add_geom(
                name=f"pad{side}_{j}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[cfg.pad_radius, 0, 0], pos=c.tolist(), rgba=[0.95, 0.8, 0.6, 1],
                contype=_PAD_BIT, conaffinity=0, condim=3, priority=1,
                friction=[cfg.pad_friction, 0.005, 0.0001],
                solref=list(cfg.pad_solref), solimp=list(cfg.pad_solimp), mass=0.0,
            )
            fbody.add_site(name=f"pad{side}_{j}", pos=c.tolist(),
                           size=[1.07 * cfg.pad_radius, 0, 0], rgba=[0, 0, 0, 0])

    # --- tool: free body (adapter + blade + soft edge) ---
    tool = world.add_body(name="tool", pos=list(cfg.home_pos))
    tool.add_freejoint(name="tool_free")
    tool.add_geom(
        name="adapter", type=mujoco.mjtGeom.mjGEOM_BOX, size=[ax, ay, az],
        pos=adapter_c.tolist(), rgba=[0.2, 0.55, 0.3, 1],
        contype=0, conaffinity=_PAD_BIT, condim=3, friction=[cfg.pad_friction, 0.005, 0.0001],
        mass=(1.0 - cfg.blade_mass_fraction) * cfg.tool_mass, **_quat_kw(adapter_rot),
    )
    blade_top = cfg.adapter_center_z - az  # the blade's length from the TCP to the adapter
    blade_len = blade_top - cfg.edge_radius
    off = np.zeros(3)  # the blade off the adapter's centre: along the pinch axis only
    off[pinch] = cfg.blade_offset
    blade_c = off + 0.5 * (blade_top + cfg.edge_radius) * blade_up
    tool.add_geom(
        name="blade", type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5 * cfg.edge_width, 0.5 * cfg.blade_thickness, 0.5 * blade_len],
        pos=blade_c.tolist(), rgba=[0.7, 0.72, 0.75, 1],
        contype=0, conaffinity=0, mass=cfg.blade_mass_fraction * cfg.tool_mass,
        **_quat_kw(blade_rot),
    )
    # The edge spheres' centres sit edge_radius above the TCP in the hand frame, so the
    # edge line touches a flat board at the TCP whichever way the blade runs.
    sphere_local = [0.0, 0.0, cfg.edge_radius] if blade_rot is None else \
        (blade_rot.T @ np.array([0.0, 0.0, cfg.edge_radius])).tolist()
    half = 0.5 * cfg.edge_width - cfg.edge_radius
    for k, x in enumerate(np.linspace(-half, half, cfg.n_edge)):
        # Each edge segment flexes on its own spring (a "bristle" of the blade's edge):
        # a slide along the blade axis with stiffness edge_stiffness, critically damped.
        seg = tool.add_body(name=f"edge{k}", pos=[float(x) + off[0], off[1], 0.0],
                            **_quat_kw(blade_rot))
        seg.mass = cfg.edge_mass
        seg.inertia = [1e-9, 1e-9, 1e-9]
        seg.explicitinertial = True
        meff = cfg.edge_mass + cfg.edge_armature
        seg.add_joint(
            name=f"edge{k}_flex", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1],
            stiffness=cfg.edge_stiffness, damping=2.0 * np.sqrt(cfg.edge_stiffness * meff),
            armature=cfg.edge_armature, range=[-0.0005, cfg.edge_travel],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
        pos = sphere_local
        seg.add_geom(
            name=f"edge{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[cfg.edge_radius, 0, 0],
            pos=pos, rgba=[0.55, 0.55, 0.6, 1], contype=_EDGE_BIT, conaffinity=0, condim=3,
            priority=1, friction=[cfg.edge_friction, 0.005, 0.0001],
            solref=list(cfg.edge_solref), solimp=list(cfg.edge_solimp), mass=0.0,
        )
        seg.add_site(name=f"edge{k}", pos=pos, size=[1.07 * cfg.edge_radius, 0, 0],
                     rgba=[0, 0, 0, 0])
    tool.add_site(name="tool_tcp", size=[0.001, 0, 0], rgba=[0, 0, 0, 0])

    # --- actuators: hand impedance (PD in C) and finger grip ---
    for name in HAND_JOINTS:
        act = spec.add_actuator(name=name, trntype=mujoco.mjtTrn.mjTRN_JOINT, target=name)
        kp = cfg.hand_kp_lin if name in ("hand_x", "hand_y", "hand_z") else cfg.hand_kp_rot
        act.set_to_position(kp=kp, dampratio=1.0)
    for name in FINGER_JOINTS:
        act = spec.add_actuator(name=name, trntype=mujoco.mjtTrn.mjTRN_JOINT, target=name)
        act.set_to_position(kp=cfg.finger_kp, kv=0.0)

    # --- sensors ---
    site = mujoco.mjtObj.mjOBJ_SITE
    spec.add_sensor(name="wrist_force", type=mujoco.mjtSensor.mjSENS_FORCE, objtype=site,
                    objname="wrist")
    spec.add_sensor(name="wrist_torque", type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=site,
                    objname="wrist")
    for side in (0, 1):
        # fingertip force/torque: what the fingertip exerts on the hand (shear for tactile)
        spec.add_sensor(name=f"fingertip{side}_force", type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=site, objname=f"fingertip{side}")
        spec.add_sensor(name=f"fingertip{side}_torque", type=mujoco.mjtSensor.mjSENS_TORQUE,
                        objtype=site, objname=f"fingertip{side}")
    if cfg.touch_sensors:
        # Optional: MuJoCo touch sensors per pad / edge sphere (the simulator reads the
        # same forces from the contact list, which is cheaper than 34 touch sensors).
        for side in (0, 1):
            for j in range(len(pad_pos)):
                spec.add_sensor(name=f"touch_pad{side}_{j}", type=mujoco.mjtSensor.mjSENS_TOUCH,
                                objtype=site, objname=f"pad{side}_{j}")
        for k in range(cfg.n_edge):
            spec.add_sensor(name=f"touch_edge{k}", type=mujoco.mjtSensor.mjSENS_TOUCH,
                            objtype=site, objname=f"edge{k}")

    # --- cameras (look-at placed, so they frame the path, blade and paint) ---
    target = np.array([0.0, 0.0, 0.045])
    for name, eye in (("side", (0.21, -0.19, 0.17)), ("front", (0.0, -0.27, 0.12)),
                      ("closeup", (0.07, -0.085, 0.035))):
        look = target if name != "closeup" else np.array([0.0, -0.02, 0.0])
        world.add_camera(name=name, pos=list(eye), xyaxes=_look_at(np.array(eye), look))
    # The contact view looks along the stroke (+y), so a roll (about y) shows as the
    # blade's edge tilting against the board's surface and the board's far edge. It
    # sits behind the stroke's start and 22 deg to +x: the blade is as wide as the
    # paint strip, so from straight behind it would hide the strip; off to the side it
    # shows the scraped trail (a misaligned edge leaves a stripe of paint) and the
    # paint still ahead.
    contact_eye = np.array(CONTACT_CAMERA_EYE)
    world.add_camera(name="contact", pos=list(CONTACT_CAMERA_EYE),
                     xyaxes=_look_at(contact_eye, np.array(CONTACT_CAMERA_TARGET)),
                     fovy=CONTACT_CAMERA_FOVY_DEG)
    return spec


def build_scene(config: SceneConfig | None = None) -> mujoco.MjModel:
    """Compile the scene (see the module docstring for frames and parts)."""
    return build_spec(config).compile()


def board_quat(roll: float, pitch: float) -> np.ndarray:
    """Board orientation ``R_y(roll) @ R_x(pitch)`` as a w-first quaternion (angles in rad)."""
    qr = np.array([np.cos(0.5 * roll), 0.0, np.sin(0.5 * roll), 0.0])
    qp = np.array([np.cos(0.5 * pitch), np.sin(0.5 * pitch), 0.0, 0.0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qr, qp)
    return out


def set_board_tilt(model: mujoco.MjModel, data: mujoco.MjData, roll: float, pitch: float) -> None:
    """Set the tilt stage's roll (about world y) and pitch (about world x) [rad], no rebuild."""
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "board")
    model.body_quat[bid] = board_quat(roll, pitch)
    mujoco.mj_kinematics(model, data)


__all__ = [
    "BLADE_DIRECTIONS",
    "CAMERAS",
    "CONTACT_CAMERA_EYE",
    "CONTACT_CAMERA_FOVY_DEG",
    "CONTACT_CAMERA_TARGET",
    "FINGER_JOINTS",
    "HAND_JOINTS",
    "PINCH_AXES",
    "ROBOT_APPROACH_DEG",
    "V1_GRASP",
    "SceneConfig",
    "approach_axis",
    "board_quat",
    "build_scene",
    "build_spec",
    "finger_sensor_rotation",
    "pad_layout",
    "set_board_tilt",
]
