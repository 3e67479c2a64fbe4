"""``ScrapingSim``: the facade over the scene, controllers, tactile and paint models.

One call to :meth:`ScrapingSim.step` is one 300 Hz control step: it maps the desired TCP
pose (plus the force/roll-torque loop offsets) to PD targets, runs ``n_substeps`` physics
steps in C, and every ``tactile_every``-th step (100 Hz) reads the contacts once (one
numpy pass) to update the tactile sample, the paint layer and the contact metrics.

Measured quantities and where they come from
--------------------------------------------
* Wrench: a force/torque sensor whose site sits at the TCP in the hand frame (a wrist
  F/T sensor with its reading transformed to the tool point, as a robot controller does).
  It is gravity compensated with the known payload (hand subtree + tool mass and centre of
  mass, identified once in free air after the grasp settles) and reported as the
  *external* wrench on hand + tool in the hand frame: board contact and any push.
* Tactile: pad normal forces and the total fingertip contact force, from the contact list.
* Metrics: edge sphere normal forces from the contact list; the tilt is never read, except
  by the board's own pose (paint lives in the board frame, the misalignment compares the
  blade's and the board's frames). Contact-derived quantities (pad/edge forces, tactile,
  flat-contact fraction, normal force, misalignment, slip) update at the tactile rate
  (100 Hz) and the paint at 50 Hz, sweeping the path since its last update; the wrench
  updates every control step.
* Instability (NaN/Inf, MuJoCo's bad-qacc/qpos/qvel or full-buffer warnings, or MuJoCo's
  automatic reset) sets ``sim_unstable`` instead of raising.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from asm_envs._checks import check_finite, fail, require
from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.sim import _kernel
from asm_envs.sim._kernel import quat_to_zxy
from asm_envs.sim.controllers import (
    ForceControlConfig,
    PIForceController,
    PIRollTorqueController,
    RollControlConfig,
)
from asm_envs.sim.paint import PaintGrid, edge_half_width
from asm_envs.sim.scene import (
    FINGER_JOINTS,
    HAND_JOINTS,
    PINCH_AXES,
    SceneConfig,
    build_spec,
    pad_layout,
    set_board_tilt,
)
from asm_envs.sim.sensor import TactileSensor, build_sensor, check_sensor_config
from asm_envs.sim.tactile import TactileConfig

_GRAVITY = 9.81
#: Longest grasp settling :attr:`SimConfig.settle_time` accepts [s].
MAX_SETTLE_TIME_S = 10.0
#: Default slip of the tool in the grasp beyond which it counts as lost [mm]: 20 mm is
#: some 30 times the slip of a normal episode (about 0.6 mm) and more than the 15 mm
#: preload travel of the fingers, so the tool is no longer held where the skill expects.
TOOL_LOST_SLIP_MM = 20.0
_WARN_BAD = np.array([
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_CONTACTFULL),
    int(mujoco.mjtWarning.mjWARN_CNSTRFULL),
], dtype=np.int64)


@dataclass(frozen=True)
class SimConfig:
    """Everything the facade needs; every field is a knob.

    Attributes
    ----------
    scene : SceneConfig
        Geometry and physics of the scene.
    tactile : TactileConfig or another registered sensor config
        The tactile sensor, chosen by the config's type, and its parameters
        (:mod:`asm_envs.sim.sensor`): a :class:`~asm_envs.sim.tactile.TactileConfig` is
        the BioTac electrode model (38 channels), a
        :class:`~asm_envs.sim.force_sensor.ForceSensorConfig` the 4 force channels.
    force : ForceControlConfig
        z force loop.
    roll : RollControlConfig
        Roll torque loop.
    control_hz : float
        Control rate [Hz]; ``1 / (control_hz * scene.timestep)`` must be an integer.
        At most ``1 / scene.timestep`` and a multiple of ``tactile.rate_hz``.
    settle_time : float
        Time the grasp settles in free air before each (cached) episode [s], in
        (0, 10].
    edge_load_threshold : float
        Normal force above which an edge sphere counts as loaded [N], in [0, 100].
    paint_length : float
        Length of the painted strip along the path [m], in (0, board length].
    paint_width : float
        Width of the painted strip across the path [m], in (0, board width]. 9 mm, 2 mm
        narrower than the 11 mm edge: the nominal plan varies by about 0.7 mm across
        demos and the tool shifts about 0.4 mm in the grasp once the hand rolls, so a
        strip as wide as the edge would lose a 1 mm column to the lateral jitter alone,
        whatever the roll.
    tactile_average : bool
        Feed the tactile model the contact loads averaged over the control steps of each
        tactile period (a boxcar over 3 steps at 300 Hz) instead of the loads at the
        sample's instant. The skin and fluid respond to the load over the period, not at
        the instant of the 100 Hz reading, and an instant sample aliases contact
        vibrations above 50 Hz (the sprung edge's stick-slip near 80 Hz) into the counts
        (docs/robot_grasp.md). Default True since -v2; False is the -v1 sensor.
    """

    scene: SceneConfig = field(default_factory=SceneConfig)
    tactile: Any = field(default_factory=TactileConfig)
    force: ForceControlConfig = field(default_factory=ForceControlConfig)
    roll: RollControlConfig = field(default_factory=RollControlConfig)
    control_hz: float = 300.0
    settle_time: float = 1.0
    edge_load_threshold: float = 0.01
    paint_length: float = 0.065
    paint_width: float = 0.009
    tactile_average: bool = True

    def __post_init__(self) -> None:
        # The sub-configs first: a dict in their place would fail later with an
        # AttributeError that names neither the field nor what it should be.
        for name, kind in (("scene", SceneConfig), ("force", ForceControlConfig),
                           ("roll", RollControlConfig)):
            value = getattr(self, name)
            if not isinstance(value, kind):
                raise fail(name, value, f"an asm_envs.sim.{kind.__name__}",
                           problem="is not supported")
        # the sensor is chosen by the config's type: one registered with a builder
        tactile = check_sensor_config("tactile", self.tactile)
        timestep = self.scene.timestep
        # 1 / control_hz is a whole number (>= 1) of physics steps: control_hz <= 1/timestep.
        check_finite("control_hz", self.control_hz, low=0.0, high=1.0 / timestep,
                     low_open=True)
        ratio = 1.0 / (self.control_hz * timestep)
        require("control_hz", self.control_hz,
                abs(ratio - round(ratio)) <= 1e-9 and round(ratio) >= 1,
                f"1/(control_hz*timestep) a positive integer (timestep={timestep})")
        tac = self.control_hz / tactile.rate_hz
        require("control_hz", self.control_hz, abs(tac - round(tac)) <= 1e-9 and round(tac) >= 1,
                f"a multiple of the tactile rate {tactile.rate_hz}")
        # The grasp settles once per simulator in plain physics steps: bounded, so a
        # config cannot ask for an hour of settling.
        check_finite("settle_time", self.settle_time, low=0.0, high=MAX_SETTLE_TIME_S,
                     low_open=True)
        check_finite("edge_load_threshold", self.edge_load_threshold, low=0.0, high=100.0)
        # The painted strip lies on the board (its 1 mm grid is sized from these).
        bx, by, _ = self.scene.board_size
        check_finite("paint_length", self.paint_length, low=0.0, high=2.0 * by, low_open=True)
        check_finite("paint_width", self.paint_width, low=0.0, high=2.0 * bx, low_open=True)
        require("tactile_average", self.tactile_average,
                isinstance(self.tactile_average, bool), "True or False")


@dataclass(frozen=True)
class Geometry:
    """Nominal geometry a demonstrator or planner needs (world frame, SI units)."""

    home_pos: np.ndarray  # TCP home position [m]
    home_quat: np.ndarray  # TCP home orientation (w, x, y, z)
    board_surface_z: float  # height of the painted surface at the tilt pivot [m]
    path_start: np.ndarray  # TCP at the start of the stroke, on the surface [m]
    path_end: np.ndarray  # TCP at the end of the stroke [m]
    edge_width: float  # [m]


def zxy_to_quat(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of ``R_z(yaw) R_x(pitch) R_y(roll)`` (angles in rad)."""
    cz, sz = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    cx, sx = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * roll), math.sin(0.5 * roll)
    # qz * qx
    w1, x1, y1, z1 = cz * cx, cz * sx, sz * sx, sz * cx
    # (qz qx) * qy
    return np.array([
        w1 * cy - y1 * sy,
        x1 * cy - z1 * sy,
        w1 * sy + y1 * cy,
        z1 * cy + x1 * sy,
    ])


@dataclass(frozen=True)
class FreeAirState:
    """A simulator state reached in free air, from which any episode can resume.

    Captured by :meth:`ScrapingSim.free_air_state` while nothing has touched the board, so
    that nothing in it depends on the board's tilt or on the episode seed, except what
    :meth:`ScrapingSim.resume` recomputes: the tactile electronics (replayed from the
    loads of every sample with the new episode's generator) and the board-frame quantities
    (the paint sweep's last edge points and the misalignment, from world-frame copies).

    Attributes
    ----------
    n_steps : int
        Control steps since :meth:`ScrapingSim.reset`.
    physics : ndarray
        ``mj_getState(..., mjSTATE_INTEGRATION)``: everything the next ``mj_step`` reads.
    controllers : tuple
        ``(meas, integral, offset, active)`` of the force and the roll-torque loop.
    wrench : tuple of float
        The last external wrench (hand frame); ``fz_world`` its world z force.
    loads, shear, torque : ndarray
        The last 100 Hz contact read (pad and edge loads, fingertip forces and torques).
    samples : tuple of (ndarray, ndarray, ndarray)
        Pad forces, fingertip forces and torques of each tactile sample after the reset's.
    paint_phase : int
        Phase of the 50 Hz paint update.
    edge_world : ndarray or None
        World positions of the edge spheres at the last paint update.
    tool_x : tuple of float
        The blade edge's direction (world) at the last 100 Hz pass.
    grasp_slip, normal_force, flat_contact_fraction : float
    new_tactile : bool
    """

    n_steps: int
    physics: np.ndarray
    controllers: tuple[tuple[float, float, float, bool], ...]
    wrench: tuple[float, ...]
    fz_world: float
    loads: np.ndarray
    shear: np.ndarray
    torque: np.ndarray
    samples: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]
    paint_phase: int
    edge_world: np.ndarray | None
    tool_x: tuple[float, float, float]
    grasp_slip: float
    normal_force: float
    flat_contact_fraction: float
    new_tactile: bool


_STATE_SIG = int(mujoco.mjtState.mjSTATE_INTEGRATION)


class ScrapingSim:
    """Tilted-board scraping simulator (see the module docstring).

    Parameters
    ----------
    config : SimConfig, optional
        All parameters; defaults give the calibrated scene.
    compiled : bool, optional
        Run the 100 Hz contact read and tactile sample in the numba kernels of
        :mod:`asm_envs.sim._kernel` (bit-identical to the numpy path); default: when numba
        is importable and ``ASM_ENVS_DMP_NUMBA`` is not ``"0"``.

    Notes
    -----
    Typical use::

        sim = ScrapingSim()
        sim.reset(roll_deg=5.0, seed=0)
        for pose in plan:                       # (7,) x y z qw qx qy qz at 300 Hz
            sim.step(pose, force_control=True, roll_compliance=False)
            if sim.new_tactile:
                counts = sim.tactile            # (n_channels,) int32, 38 for BioTacs
    """

    def __init__(self, config: SimConfig | None = None, *, compiled: bool | None = None
                 ) -> None:
        if config is not None and not isinstance(config, SimConfig):
            raise fail("config", config, "None or an asm_envs.sim.SimConfig",
                       problem="is not supported")
        if compiled is None:
            compiled = _kernel.enabled()
        elif compiled and not _kernel.enabled():
            raise ValueError("compiled=True needs numba (and ASM_ENVS_DMP_NUMBA != '0')")
        #: True when the 100 Hz contact read and tactile sample run in numba kernels.
        self.compiled = bool(compiled)
        self.config = cfg = config if config is not None else SimConfig()
        scfg = cfg.scene
        pad_pos, pad_nrm = pad_layout(scfg)
        self.scene_config = scfg
        self.pad_positions, self.pad_normals = pad_pos, pad_nrm
        self.n_pads = len(pad_pos)
        self.model = m = build_spec(scfg).compile()
        self.data = d = mujoco.MjData(m)
        self.dt = 1.0 / cfg.control_hz
        self.n_substeps = round(1.0 / (cfg.control_hz * scfg.timestep))
        self.tactile_every = round(cfg.control_hz / cfg.tactile.rate_hz)

        name2id = mujoco.mj_name2id
        obj = mujoco.mjtObj
        self._hand_id = name2id(m, obj.mjOBJ_BODY, "hand")
        self._tool_id = name2id(m, obj.mjOBJ_BODY, "tool")
        self._board_id = name2id(m, obj.mjOBJ_BODY, "board")
        self._finger_ids = [name2id(m, obj.mjOBJ_BODY, f"finger{s}") for s in (0, 1)]
        self._tcp_site = name2id(m, obj.mjOBJ_SITE, "tcp")
        self._hand_act = np.array([name2id(m, obj.mjOBJ_ACTUATOR, n) for n in HAND_JOINTS])
        self._finger_act = np.array([name2id(m, obj.mjOBJ_ACTUATOR, n) for n in FINGER_JOINTS])
        if not np.array_equal(self._hand_act, np.arange(6)):
            raise RuntimeError("hand actuators must be the first six")
        self._hand_qadr = np.array(
            [m.jnt_qposadr[name2id(m, obj.mjOBJ_JOINT, n)] for n in HAND_JOINTS]
        )
        fs = m.sensor_adr[name2id(m, obj.mjOBJ_SENSOR, "wrist_force")]
        ts = m.sensor_adr[name2id(m, obj.mjOBJ_SENSOR, "wrist_torque")]
        self._f_sl = slice(fs, fs + 3)
        self._t_sl = slice(ts, ts + 3)
        # geom -> role lookup tables for the one-pass contact read
        self._pad_lut = np.full(m.ngeom, -1, dtype=np.int64)
        for s in (0, 1):
            for j in range(self.n_pads):
                self._pad_lut[name2id(m, obj.mjOBJ_GEOM, f"pad{s}_{j}")] = s * self.n_pads + j
        self._edge_geoms = np.array(
            [name2id(m, obj.mjOBJ_GEOM, f"edge{k}") for k in range(scfg.n_edge)]
        )
        # one role per geom: pads 0 .. 2*n_pads-1, then edge spheres; -1 for the rest
        self._n_roles = 2 * self.n_pads + scfg.n_edge
        self._role_lut = np.maximum(self._pad_lut, -1)
        self._role_lut[self._edge_geoms] = 2 * self.n_pads + np.arange(scfg.n_edge)
        self._ff_sl = []
        self._ft_sl = []
        for side in (0, 1):
            a = m.sensor_adr[name2id(m, obj.mjOBJ_SENSOR, f"fingertip{side}_force")]
            self._ff_sl.append(slice(a, a + 3))
            a = m.sensor_adr[name2id(m, obj.mjOBJ_SENSOR, f"fingertip{side}_torque")]
            self._ft_sl.append(slice(a, a + 3))
        self._finger_mass = float(m.body_mass[self._finger_ids[0]])
        # the same addresses as arrays, for the compiled contact read
        self._finger_ids_a = np.array(self._finger_ids, dtype=np.int64)
        # MjData's buffers never move: views cached once for the kernels
        self._xmat, self._sensordata = d.xmat, d.sensordata
        self._qpos, self._qacc = d.qpos, d.qacc
        self._warn_number = d.warning.number
        self._loaded = np.zeros(scfg.n_edge, dtype=bool)
        self._hand_rot_t = d.xmat[self._hand_id].reshape(3, 3).T
        self._hand_xpos = d.xpos[self._hand_id]
        self._tool_xpos = d.xpos[self._tool_id]
        self._bad = False
        self._ff_adr = np.array([sl.start for sl in self._ff_sl], dtype=np.int64)
        self._ft_adr = np.array([sl.start for sl in self._ft_sl], dtype=np.int64)
        self._home = np.array(scfg.home_pos, dtype=np.float64)
        # payload feedforward: the controller knows the tool's weight (as a robot does after
        # payload identification), so the hand does not sag by m g / kp
        self._z_ff = float(m.body_subtreemass[self._tool_id]) * _GRAVITY / scfg.hand_kp_lin
        self._home_l = self._home.tolist()

        #: The tactile sensor ``cfg.tactile`` chose (:mod:`asm_envs.sim.sensor`).
        self.tactile_model: TactileSensor = build_sensor(cfg.tactile, pad_pos, pad_nrm,
                                                         n_fingers=2, compiled=self.compiled)
        half_path = 0.5 * cfg.paint_length
        self.geometry = Geometry(
            home_pos=self._home.copy(),
            home_quat=np.array([1.0, 0.0, 0.0, 0.0]),
            board_surface_z=0.0,
            path_start=np.array([0.0, -half_path, 0.0]),
            path_end=np.array([0.0, half_path, 0.0]),
            edge_width=scfg.edge_width,
        )
        # The paint lies where the demonstrator scrapes it: under the *edge's* path, which a
        # blade off the adapter's centre (SceneConfig.blade_offset, along the pinch axis)
        # shifts from the TCP's. Paint has no physics, so this moves no contact.
        edge_shift = [0.0, 0.0]
        edge_shift[PINCH_AXES.index(scfg.pinch_axis)] = scfg.blade_offset
        self.paint = PaintGrid(width_m=cfg.paint_width, length_m=cfg.paint_length,
                               cell_m=0.001, x_center_m=edge_shift[0],
                               y_start_m=-half_path + edge_shift[1], compiled=self.compiled)
        self._edge_hw = edge_half_width(scfg.edge_width, scfg.n_edge)
        #: The z force and roll-torque controllers' state rows (meas, integral, offset,
        #: active), which the compiled control step updates in place.
        self._pi_state = np.zeros((2, 4))
        self.force_ctrl = PIForceController(cfg.force, self.dt, state=self._pi_state[0])
        self.roll_ctrl = PIRollTorqueController(cfg.roll, self.dt, state=self._pi_state[1])
        self._pi_params = np.stack([self.force_ctrl.params, self.roll_ctrl.params])

        # preallocated outputs
        self._tactile = np.zeros(self.tactile_model.n_channels, dtype=np.int32)
        # cached views into MjData (its buffers never move), so the hot path does no lookups
        self._ctrl = d.ctrl
        if self._t_sl.start != self._f_sl.stop:
            raise RuntimeError("wrist force and torque sensors must be adjacent")
        self._ft_view = d.sensordata[self._f_sl.start : self._t_sl.stop]
        self._hand_zrow = d.xmat[self._hand_id, 6:9]
        self._finger_zrows = [d.xmat[i, 6:9] for i in self._finger_ids]
        self._ff_views = [d.sensordata[sl] for sl in self._ff_sl]
        self._fq_views = [d.sensordata[sl] for sl in self._ft_sl]
        self._tool_x = d.xmat[self._tool_id, 0:9:3]  # tool x axis (blade edge) in world
        self._fz_world = 0.0
        self._loads = np.zeros(self._n_roles)
        # views into the one load vector
        self._pad_forces = self._loads[: 2 * self.n_pads].reshape(2, self.n_pads)
        self._edge_forces = self._loads[2 * self.n_pads :]
        self._shear = np.zeros((2, 3))
        self._finger_torque = np.zeros((2, 3))
        #: The period's load sums (pads, shear, torque) when ``config.tactile_average``.
        self._avg: tuple[np.ndarray, np.ndarray, np.ndarray] | None = (
            (np.zeros_like(self._pad_forces), np.zeros((2, 3)), np.zeros((2, 3)))
            if cfg.tactile_average else None)
        self._paint_phase = 0
        self._wrench = np.zeros(6)
        self._prev_edge_xy: np.ndarray | None = None
        self._edge_world: np.ndarray | None = None  # world edge points behind _prev_edge_xy
        self._settled: dict[str, np.ndarray] | None = None
        self._renderer: mujoco.Renderer | None = None
        self._rng: np.random.Generator | None = None
        self.step_count = 0
        self.new_tactile = False
        #: If a list, every tactile sample appends the loads it was computed from:
        #: ``(pad_forces (2, n_pads), fingertip_forces (2, 3), fingertip_torques (2, 3))``,
        #: so a tactile model can be re-evaluated offline on the same physics.
        self.contact_log: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
        self.sim_unstable = False
        self.grasp_slip = 0.0
        self.paint_fraction = 0.0
        self.flat_contact_fraction = 0.0
        self.misalignment_deg = 0.0
        self.normal_force = 0.0
        self.roll_rad = 0.0
        self.pitch_rad = 0.0

    # ------------------------------------------------------------------ reset
    def _settle(self) -> dict[str, np.ndarray]:
        """Close the fingers on the adapter in free air; cache the settled state."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        set_board_tilt(m, d, 0.0, 0.0)
        d.ctrl[:] = 0.0
        grip = self.scene_config.grip_force / self.scene_config.finger_kp
        d.ctrl[self._finger_act] = grip
        # Hold the hand at home with the payload feed-forward it uses in every step, so the
        # episode starts at rest exactly at the home pose (not 0.7 mm below it).
        d.ctrl[self._hand_act[2]] = self._z_ff
        n = max(1, round(self.config.settle_time / m.opt.timestep))
        # First close the grip without gravity (as a hand closes before lifting), then let
        # the payload hang in the grasp.
        gravity = m.opt.gravity.copy()
        m.opt.gravity[:] = 0.0
        try:
            mujoco.mj_step(m, d, n // 2)
        finally:
            m.opt.gravity[:] = gravity
        mujoco.mj_step(m, d, n - n // 2)
        if not np.all(np.isfinite(d.qpos)):
            raise RuntimeError("the grasp did not settle (non-finite state)")
        state = {
            "qpos": d.qpos.copy(), "qvel": d.qvel.copy(), "act": d.act.copy(),
            "ctrl": d.ctrl.copy(), "qacc_warmstart": d.qacc_warmstart.copy(),
        }
        # Payload identification: mass and centre of mass (hand subtree + tool), hand frame.
        rot = d.xmat[self._hand_id].reshape(3, 3)
        org = d.xpos[self._hand_id]
        m_sub = float(m.body_subtreemass[self._hand_id])
        m_tool = float(m.body_subtreemass[self._tool_id])
        com = m_sub * d.subtree_com[self._hand_id] + m_tool * d.subtree_com[self._tool_id]
        com /= m_sub + m_tool
        self._payload_mass = m_sub + m_tool
        self._payload_weight = -_GRAVITY * self._payload_mass
        self._payload_com = (rot.T @ (com - org)).tolist()
        self._payload_com_a = np.array(self._payload_com)
        # Tool pose in the hand frame: the reference for slip.
        self._tool_ref = rot.T @ (d.xpos[self._tool_id] - org)
        return state

    def reset(self, roll_deg: float = 0.0, pitch_deg: float = 0.0,
              seed: int | None = None) -> None:
        """Start an episode with the board at the given tilt.

        Parameters
        ----------
        roll_deg : float
            Board roll about the stroke axis (world y) [deg], in [-20, 20].
        pitch_deg : float
            Board pitch about world x [deg], in [-20, 20]. The scripted teacher and its
            nominal plan assume pitch 0 (as in the paper): a constant-height stroke over a
            board pitched by many degrees digs into it or leaves it.
        seed : int or None
            Seed of the episode's generators (tactile noise and drift).

        Notes
        -----
        The grasp is settled once per simulator (in free air, at the home pose) and cached;
        every reset restores that state exactly, so episodes are bit-reproducible.
        """
        for name, tilt in (("roll_deg", roll_deg), ("pitch_deg", pitch_deg)):
            require(name, tilt,
                    math.isfinite(tilt) and -TILT_LIMIT_DEG <= tilt <= TILT_LIMIT_DEG,
                    f"[-{TILT_LIMIT_DEG}, {TILT_LIMIT_DEG}] deg")
        if self._settled is None:
            self._settled = self._settle()
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        for key, value in self._settled.items():
            getattr(d, key)[:] = value
        self.roll_rad = math.radians(roll_deg)
        self.pitch_rad = math.radians(pitch_deg)
        set_board_tilt(m, d, self.roll_rad, self.pitch_rad)
        mujoco.mj_forward(m, d)
        self._warnings = d.warning
        self._warn0 = d.warning.number[_WARN_BAD].copy()
        self._rng = np.random.default_rng(seed)
        self.tactile_model.reset(np.random.default_rng(self._rng.bit_generator.random_raw()))
        self.paint.reset()
        self.force_ctrl.reset()
        self.roll_ctrl.reset()
        self._board_rot = d.xmat[self._board_id].reshape(3, 3).copy()
        self._board_pos = d.xpos[self._board_id].copy()
        self._board_normal = self._board_rot[:, 2].copy()
        self._nb = self._board_normal.tolist()
        self.paint_fraction = 0.0
        self._paint_phase = 0
        self._prev_edge_xy = None
        self._edge_world = None
        self._push = 0.0
        self._press = 0.0
        if self._avg is not None:
            for acc in self._avg:
                acc[:] = 0.0
        self.data.xfrc_applied[:] = 0.0
        self.step_count = 0
        self.sim_unstable = False
        self.grasp_slip = 0.0
        self._update_wrench()
        self._contact_pass()
        self._sample_tactile()
        self.new_tactile = True
        if not np.isfinite(self._ft_view).all():
            self.sim_unstable = True

    def free_air_state(self, samples: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]
                       ) -> FreeAirState:
        """Capture the state for :meth:`resume` (only valid before any board contact).

        Parameters
        ----------
        samples : sequence of (ndarray, ndarray, ndarray)
            The :attr:`contact_log` entries of the tactile samples since :meth:`reset`,
            without the reset's own sample.

        Raises
        ------
        RuntimeError
            If the edge has touched the board (loads or paint), the physics is unstable,
            the last step was not a tactile sample, or ``samples`` does not hold one entry
            per tactile sample.
        """
        if self.sim_unstable or self.paint_fraction != 0.0 or not self.paint.mask.all() \
                or np.any(self._edge_forces != 0.0):
            raise RuntimeError("free_air_state needs a stable state before board contact")
        if self.step_count % self.tactile_every or \
                len(samples) != self.step_count // self.tactile_every:
            raise RuntimeError(f"{len(samples)} samples for {self.step_count} control steps "
                               "(capture at a tactile sample, one entry per sample)")
        m, d = self.model, self.data
        physics = np.empty(mujoco.mj_stateSize(m, _STATE_SIG))
        mujoco.mj_getState(m, d, physics, _STATE_SIG)
        ctrls = tuple((c.meas, c.integral, c.offset, c.active)
                      for c in (self.force_ctrl, self.roll_ctrl))
        ex, ey, ez = self._tool_x.tolist()
        return FreeAirState(
            n_steps=self.step_count, physics=physics, controllers=ctrls,
            wrench=tuple(self._wrench.tolist()), fz_world=self._fz_world, loads=self._loads.copy(),
            shear=self._shear.copy(), torque=self._finger_torque.copy(),
            samples=tuple((a.copy(), b.copy(), c.copy()) for a, b, c in samples),
            paint_phase=self._paint_phase,
            edge_world=None if self._edge_world is None else self._edge_world.copy(),
            tool_x=(ex, ey, ez), grasp_slip=self.grasp_slip, normal_force=self.normal_force,
            flat_contact_fraction=self.flat_contact_fraction, new_tactile=self.new_tactile)

    def resume(self, state: FreeAirState) -> None:
        """Continue the episode just reset from ``state``, as if its steps had been run.

        Call right after :meth:`reset` (any tilt and seed). The physics, controllers and
        loads are restored; the tactile samples are re-run from their loads with this
        episode's generator; the paint sweep's last points and the misalignment are
        recomputed in this board's frame from their world-frame copies, with the same
        operations as :meth:`_contact_pass`. The result is bit for bit the state that
        stepping would reach, provided the steps did not touch the board at this tilt
        (the caller's proof: ``TiltBoardScrapingEnv`` probes the extreme tilts).

        Parameters
        ----------
        state : FreeAirState
            From :meth:`free_air_state` on a simulator with the same configuration.

        Raises
        ------
        RuntimeError
            If the simulator has stepped since its reset.
        """
        if self.step_count != 0:
            raise RuntimeError("resume() must directly follow reset()")
        mujoco.mj_setState(self.model, self.data, state.physics, _STATE_SIG)
        for c, (meas, integral, offset, active) in zip(
                (self.force_ctrl, self.roll_ctrl), state.controllers, strict=True):
            c.meas, c.integral, c.offset, c.active = meas, integral, offset, active
        self._wrench[:] = state.wrench
        self._fz_world = state.fz_world
        self._loads[:] = state.loads
        self._shear[:] = state.shear
        self._finger_torque[:] = state.torque
        for pad, shear, torque in state.samples:
            # contiguous float64 copies of the simulator's own buffers (free_air_state)
            self.tactile_model.sample_into(pad, shear, torque, self._tactile)
            if self.contact_log is not None:
                self.contact_log.append((pad.copy(), shear.copy(), torque.copy()))
        self.step_count = state.n_steps
        self.new_tactile = state.new_tactile
        self._paint_phase = state.paint_phase
        if state.edge_world is not None:
            world = state.edge_world.copy()
            self._edge_world = world
            self._prev_edge_xy = ((world - self._board_pos) @ self._board_rot)[:, :2].copy()
        ex, ey, ez = state.tool_x
        nb = self._nb
        dot = ex * nb[0] + ey * nb[1] + ez * nb[2]
        self.misalignment_deg = math.degrees(math.asin(max(-1.0, min(1.0, dot))))
        self.grasp_slip = state.grasp_slip
        self.normal_force = state.normal_force
        self.flat_contact_fraction = state.flat_contact_fraction

    @property
    def rng(self) -> np.random.Generator:
        """The episode's generator (for callers that need more seeded randomness)."""
        if self._rng is None:
            raise RuntimeError("call reset() first")
        return self._rng

    # ------------------------------------------------------------------ step
    def step(self, desired_pose: np.ndarray | Sequence[float], *, force_control: bool,
             roll_compliance: bool, external_roll_torque: float = 0.0,
             external_press_force: float = 0.0) -> None:
        """Advance one control step (``1/control_hz`` s).

        Parameters
        ----------
        desired_pose : array_like, shape (7,)
            Desired TCP pose ``[x, y, z, qw, qx, qy, qz]`` [m], world frame.
        force_control : bool
            Run the z force loop (primitives 2 and 3).
        roll_compliance : bool
            Run the roll-torque loop at its set point (demonstration mode).
        external_roll_torque : float
            Pure torque about world y applied to the hand [N m] (a demonstrator's push).
        external_press_force : float
            Downward force on the hand [N], >= 0, at its centre of mass (a demonstrator
            pressing on it; with ``external_roll_torque`` the two are a press off the roll
            axis). The wrist sensor sees it, so the z force loop presses the edge harder.

        Raises
        ------
        ValueError
            If ``desired_pose`` is not finite (the quaternion is renormalised otherwise).

        Notes
        -----
        After a divergence (``sim_unstable``) the call is a no-op until :meth:`reset`.
        """
        if self.sim_unstable:
            return
        if self.compiled:
            self._step_compiled(desired_pose, force_control, roll_compliance,
                                external_roll_torque, external_press_force)
            return
        if isinstance(desired_pose, np.ndarray):
            x, y, z, qw, qx, qy, qz = desired_pose.tolist()
        else:
            x, y, z, qw, qx, qy, qz = map(float, desired_pose)  # cheaper than a genexpr
        n2 = qw * qw + qx * qx + qy * qy + qz * qz
        if not math.isfinite(x + y + z + n2) or n2 < 1e-12:
            raise ValueError(f"desired_pose={desired_pose!r} is not a finite pose with a "
                             "nonzero quaternion")
        if abs(n2 - 1.0) > 1e-12:
            inv = 1.0 / math.sqrt(n2)
            qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv
        yaw, pitch, roll = quat_to_zxy(qw, qx, qy, qz)
        z += self.force_ctrl.update(self._fz_world, force_control)
        roll += self.roll_ctrl.update(self._wrench[4], roll_compliance)
        h = self._home_l
        self._ctrl[:6] = (x - h[0], y - h[1], z - h[2] + self._z_ff, yaw, pitch, roll)
        self._external_loads(external_roll_torque, external_press_force)
        self._advance_physics()

    def _step_compiled(self, desired_pose: np.ndarray | Sequence[float], force_control: bool,
                       roll_compliance: bool, external_roll_torque: float,
                       external_press_force: float) -> None:
        """:meth:`step` with its arithmetic in two kernel calls around ``mj_step``
        (``_kernel.control_targets``, ``_kernel.wrench``; bit for bit the Python path)."""
        pose = desired_pose
        if not (isinstance(pose, np.ndarray) and pose.dtype == np.float64
                and pose.shape == (7,)):
            pose = np.asarray(desired_pose, dtype=np.float64)
            if pose.shape != (7,):
                raise ValueError(f"desired_pose={desired_pose!r} is not a pose of 7 numbers")
        if not _kernel.control_targets(pose, self._home, self._z_ff, self._pi_params,
                                       self._pi_state, self._fz_world, self._wrench[4],
                                       force_control, roll_compliance, self._ctrl):
            raise ValueError(f"desired_pose={desired_pose!r} is not a finite pose with a "
                             "nonzero quaternion")
        self._external_loads(external_roll_torque, external_press_force)
        self._advance_physics()

    def _external_loads(self, external_roll_torque: float, external_press_force: float
                        ) -> None:
        """Apply a demonstrator's torque and press where they changed."""
        if external_roll_torque != self._push:
            self._push = float(external_roll_torque)
            self.data.xfrc_applied[self._hand_id, 4] = self._push
        if external_press_force != self._press:
            if not external_press_force >= 0.0:  # NaN fails too
                raise ValueError(f"external_press_force={external_press_force!r} is out of "
                                 "range; allowed: >= 0 N")
            self._press = float(external_press_force)
            self.data.xfrc_applied[self._hand_id, 2] = -self._press

    def _advance_physics(self) -> None:
        """The substeps, the wrench, and at the tactile rate the contact pass and sample."""
        d = self.data
        t0 = d.time
        mujoco.mj_step(self.model, d, self.n_substeps)
        self.step_count += 1
        if d.time <= t0:  # MuJoCo reset the state after a divergence
            self.sim_unstable = True
        self._update_wrench()
        if self.step_count % self.tactile_every == 0:
            self._contact_pass()
            if self._avg is not None:
                self._average_loads(*self._avg)
            self._sample_tactile()
            self.new_tactile = True
            if self.compiled:
                # the contact kernel ran the warning check of _check_warnings
                self.sim_unstable |= self._bad
            else:
                self._check_warnings()
        else:
            self.new_tactile = False
            if self._avg is not None:
                self._accumulate_loads(*self._avg)

    def _accumulate_loads(self, pads: np.ndarray, shear: np.ndarray, torque: np.ndarray
                          ) -> None:
        """Add this control step's tactile loads to the period's sums (tactile_average)."""
        if self.compiled:
            # one kernel call: the loads of _numpy_loads (contact_pass's sums) added in
            d = self.data
            con = d.contact
            mgf = -_GRAVITY * self._finger_mass
            _kernel.accumulate_loads(
                con.geom, con.efc_address, d.efc_force, self._role_lut, self._loads,
                self._xmat, self._sensordata, self._finger_ids_a, self._ff_adr, self._ft_adr,
                -mgf, self._shear, self._finger_torque, pads, shear, torque)
            return
        self._numpy_loads()
        pads += self._pad_forces
        shear += self._shear
        torque += self._finger_torque

    def _average_loads(self, pads: np.ndarray, shear: np.ndarray, torque: np.ndarray
                       ) -> None:
        """Replace the sample's loads by their mean over the tactile period, then reset."""
        k = float(self.tactile_every)
        if self.compiled:
            _kernel.average_loads(self._loads, self._shear, self._finger_torque, pads, shear,
                                  torque, k)
            return
        self._pad_forces[:] = (pads + self._pad_forces) / k
        self._shear[:] = (shear + self._shear) / k
        self._finger_torque[:] = (torque + self._finger_torque) / k
        pads[:] = 0.0
        shear[:] = 0.0
        torque[:] = 0.0

    def _update_wrench(self) -> None:
        if self.compiled:
            self._fz_world = _kernel.wrench(self._ft_view, self._hand_zrow,
                                            self._payload_weight, self._payload_com_a,
                                            self._wrench)
            return
        fx, fy, fz, tx, ty, tz = self._ft_view.tolist()
        r6, r7, r8 = self._hand_zrow.tolist()  # world z in the hand frame (row 2 of R)
        mg = self._payload_weight
        gx, gy, gz = mg * r6, mg * r7, mg * r8  # payload weight in the hand frame
        cx, cy, cz = self._payload_com
        # The sensor reports the parent's wrench on the hand subtree; external = -(that) -
        # gravity (quasi-static balance of hand subtree + tool).
        ex, ey, ez = -fx - gx, -fy - gy, -fz - gz
        self._wrench[:] = (
            ex, ey, ez,
            -tx - (cy * gz - cz * gy), -ty - (cz * gx - cx * gz), -tz - (cx * gy - cy * gx),
        )
        self._fz_world = r6 * ex + r7 * ey + r8 * ez

    def _check_warnings(self) -> None:
        # one vectorised read of all warning counters (a per-warning loop costs ~5 us)
        counts = self._warnings.number
        if not np.array_equal(counts[_WARN_BAD], self._warn0):
            self.sim_unstable = True
        d = self.data
        if not math.isfinite(d.qpos[0]) or not math.isfinite(d.qacc[0]):
            self.sim_unstable = True

    def _contact_pass(self) -> None:
        """One pass over the contact list: pad and edge normal forces, metrics, paint.

        The fingertip's total contact force comes from a force sensor at its site (the
        finger's interaction with the hand, minus the finger's own weight).
        """
        d = self.data
        mgf = -_GRAVITY * self._finger_mass
        shear = self._shear
        if self.compiled:
            # one kernel call: pad/edge loads from the contact list, fingertip loads from
            # their sensors, the loaded edge spheres, the warning check (bit for bit the
            # numpy path)
            con = d.contact
            n_loaded, self.normal_force, self._bad = _kernel.contact_pass(
                con.geom, con.efc_address, d.efc_force, self._role_lut, self._loads,
                2 * self.n_pads, self.config.edge_load_threshold, self._loaded, self._xmat,
                self._sensordata, self._finger_ids_a, self._ff_adr, self._ft_adr, -mgf,
                shear, self._finger_torque, self._warn_number, _WARN_BAD, self._warn0,
                self._qpos, self._qacc)
            loaded = self._loaded
        else:
            self._numpy_loads()
            edge = self._edge_forces
            loaded = edge > self.config.edge_load_threshold
            n_loaded = int(np.count_nonzero(loaded))
            self.normal_force = float(edge.sum())
        self.flat_contact_fraction = n_loaded / self.scene_config.n_edge
        self._paint_phase ^= 1
        if self._paint_phase or self._prev_edge_xy is None:
            # paint at half the tactile rate, sweeping the interval since the last update
            world = d.geom_xpos[self._edge_geoms]
            self._edge_world = world
            pts = (world - self._board_pos) @ self._board_rot
            xy = pts[:, :2].copy()
            if n_loaded:
                self._scrape(xy, loaded)
            self._prev_edge_xy = xy
        ex, ey, ez = self._tool_x.tolist()
        nb = self._nb
        dot = ex * nb[0] + ey * nb[1] + ez * nb[2]  # blade edge (tool x) . board normal
        self.misalignment_deg = math.degrees(math.asin(max(-1.0, min(1.0, dot))))
        # cached views of the same rows: the same operands, so the same product
        rel = self._hand_rot_t @ (self._tool_xpos - self._hand_xpos) - self._tool_ref
        slip = math.sqrt(float(rel @ rel))
        if slip > self.grasp_slip:
            self.grasp_slip = slip

    def _scrape(self, xy: np.ndarray, loaded: np.ndarray) -> None:
        """Sweep the paint from the last edge points to ``xy``; update the fraction."""
        paint = self.paint
        if not self.compiled:
            paint.scrape(xy, loaded, self._edge_hw, self._prev_edge_xy)
            self.paint_fraction = paint.fraction_removed
            return
        # PaintGrid.scrape's kernel, called directly: the buffers are the simulator's own
        prev = xy if self._prev_edge_xy is None else self._prev_edge_xy
        removed = _kernel.paint_scrape(paint.mask, xy, prev, loaded, self._edge_hw, paint.x0,
                                       paint.y0, 1.0 / paint.cell_m)
        if removed < 0:  # a non-finite point: PaintGrid's Python path raises, as before
            paint.scrape(xy, loaded, self._edge_hw, self._prev_edge_xy)
        if removed:  # recount only when cells went (the simulator alone scrapes its grid)
            self.paint_fraction = paint.fraction_removed

    def _numpy_loads(self) -> None:
        """The reference (numpy) path of the loads :func:`_kernel.contact_loads` computes."""
        d = self.data
        if d.ncon == 0:
            self._loads[:] = 0.0
        else:
            con = d.contact
            geom = con.geom
            lut = self._role_lut
            role = np.maximum(lut[geom[:, 0]], lut[geom[:, 1]])
            keep = role >= 0
            # elliptic cones: the first efc row of each contact is its normal force
            fn = d.efc_force[con.efc_address[keep]]
            self._loads[:] = np.bincount(role[keep], weights=fn, minlength=self._n_roles)
        mgf = -_GRAVITY * self._finger_mass
        shear = self._shear
        for side in (0, 1):
            # external force on the fingertip = -(hand's force on it) - its weight
            np.multiply(self._finger_zrows[side], -mgf, out=shear[side])
            shear[side] -= self._ff_views[side]
            # external torque about the sensor origin (the finger's centre of mass, so its
            # weight has no moment there)
            np.negative(self._fq_views[side], out=self._finger_torque[side])

    def _sample_tactile(self) -> None:
        # the simulator's own buffers have the kernel's shapes: no argument checks
        self.tactile_model.sample_into(self._pad_forces, self._shear, self._finger_torque,
                                       self._tactile)
        if self.contact_log is not None:
            self.contact_log.append((self._pad_forces.copy(), self._shear.copy(),
                                     self._finger_torque.copy()))

    # ------------------------------------------------------------------ readouts
    @property
    def time(self) -> float:
        """Episode time [s] (``step_count / control_hz``)."""
        return self.step_count * self.dt

    @property
    def tool_slip_mm(self) -> float:
        """Largest displacement of the tool in the hand since :meth:`reset` [mm].

        :attr:`grasp_slip` in millimetres (updated at the tactile rate, 100 Hz): about
        0.6 mm in a normal episode; beyond :data:`TOOL_LOST_SLIP_MM` the tool is lost.
        """
        return 1e3 * self.grasp_slip

    @property
    def pose(self) -> np.ndarray:
        """Actual TCP pose ``[x, y, z, qw, qx, qy, qz]`` (world frame), a new array."""
        out = np.empty(7)
        out[:3] = self.data.site_xpos[self._tcp_site]
        out[3:] = self.data.xquat[self._hand_id]
        return out

    def pose_into(self, out: np.ndarray) -> None:
        """Write the actual TCP pose into ``out[:7]`` (no allocation)."""
        out[:3] = self.data.site_xpos[self._tcp_site]
        out[3:7] = self.data.xquat[self._hand_id]

    def record_into(self, pose: np.ndarray, wrench: np.ndarray, metrics: np.ndarray) -> None:
        """Write the pose, the wrench and the six recorded metrics in place (no allocation).

        The values of :attr:`pose`, :attr:`wrench` and ``(paint_fraction,
        flat_contact_fraction, misalignment_deg, normal_force, contact_force_z,
        tool_slip_mm)`` (:data:`asm_envs.demos.records.METRIC_NAMES`), in one call for
        the episode recorder's 300 Hz loop.

        Parameters
        ----------
        pose : ndarray, shape (7,)
        wrench : ndarray, shape (6,)
        metrics : ndarray, shape (6,)
        """
        d = self.data
        pose[:3] = d.site_xpos[self._tcp_site]
        pose[3:7] = d.xquat[self._hand_id]
        w = self._wrench
        wrench[:] = w
        # contact_force_z with Python floats: the same products as the property
        r6, r7, r8 = self._hand_zrow.tolist()
        metrics[:] = (self.paint_fraction, self.flat_contact_fraction, self.misalignment_deg,
                      self.normal_force, r6 * w[0] + r7 * w[1] + r8 * w[2],
                      1e3 * self.grasp_slip)

    @property
    def wrench(self) -> np.ndarray:
        """External wrench on hand + tool at the TCP, hand frame ``[fx fy fz tx ty tz]``."""
        return np.array(self._wrench)

    @property
    def contact_force_z(self) -> float:
        """Measured upward contact force (world z) from the F/T sensor [N]."""
        r = self.data.xmat[self._hand_id]
        w = self._wrench
        return float(r[6] * w[0] + r[7] * w[1] + r[8] * w[2])

    @property
    def roll_torque(self) -> float:
        """Measured external torque about the hand's roll axis at the TCP [N m]."""
        return self._wrench[4]

    @property
    def tactile(self) -> np.ndarray:
        """Latest 100 Hz tactile sample, int32 (n_channels,) counts (finger 0 first). A view.

        38 electrodes with the BioTac sensor; ``tactile_model.n_channels`` in general.
        """
        return self._tactile

    @property
    def pad_forces(self) -> np.ndarray:
        """Latest pad normal forces (2, n_pads) [N] (updated at the tactile rate). A view."""
        return self._pad_forces

    @property
    def fingertip_forces(self) -> np.ndarray:
        """Latest contact force on each fingertip, sensor frame (2, 3) [N]. A view."""
        return self._shear

    @property
    def fingertip_torques(self) -> np.ndarray:
        """Latest contact torque on each fingertip about its sensor origin (2, 3) [N m]."""
        return self._finger_torque

    @property
    def edge_forces(self) -> np.ndarray:
        """Latest normal force on each edge sphere (n_edge,) [N] (tactile rate). A view."""
        return self._edge_forces

    @property
    def hand_roll(self) -> float:
        """Actual hand roll joint angle [rad]."""
        return float(self.data.qpos[self._hand_qadr[5]])

    def metrics(self) -> dict[str, float]:
        """Contact and paint metrics (updated at the tactile rate, 100 Hz)."""
        return {
            "paint_removed": self.paint_fraction,
            "flat_contact_fraction": self.flat_contact_fraction,
            "misalignment_deg": self.misalignment_deg,
            "normal_force": self.normal_force,
            "contact_force_z": self.contact_force_z,
            "grasp_slip": self.grasp_slip,
        }

    # ------------------------------------------------------------------ render
    def render(self, camera: str | int = "side", width: int = 640, height: int = 480
               ) -> np.ndarray:
        """Offscreen RGB frame (uint8, (height, width, 3)) with the remaining paint drawn."""
        if self._renderer is None or (self._renderer.width, self._renderer.height) != (
            width, height
        ):
            if self._renderer is not None:
                self._renderer.close()
            self._renderer = mujoco.Renderer(self.model, height=height, width=width)
        r = self._renderer
        r.update_scene(self.data, camera=camera)
        self.paint.add_to_scene(r.scene, self.data.xpos[self._board_id],
                                self.data.xmat[self._board_id])
        return r.render()

    def close(self) -> None:
        """Release the renderer (if any)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


__all__ = ["MAX_SETTLE_TIME_S", "TOOL_LOST_SLIP_MM", "FreeAirState", "Geometry", "ScrapingSim",
           "SimConfig",
           "quat_to_zxy", "zxy_to_quat"]
