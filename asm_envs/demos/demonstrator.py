"""Scripted stand-in for the human teacher of the scraping task.

Nominal demonstrations (tilt 0)
-------------------------------
Three stages, each a minimum-jerk profile (zero velocity and acceleration at both ends,
so the grasp is not jerked and the ZVC segmentation finds the stage boundaries):

1. down to contact: ~2.6 s, 87 mm down, ~5 deg orientation change (pitch 4 deg, yaw 3 deg).
   The stage starts exactly at the home pose (home position, zero yaw/pitch/roll), where
   the simulated hand rests after :meth:`~asm_envs.sim.ScrapingSim.reset`, and reaches the
   trial's start offsets on the way down: the stage-2 start 4 mm to -x of the strip (the
   lateral pre-offset), the start-point offsets and the small roll offset. So every demo
   starts at rest: a plan that started off the rest pose would be a step at t = 0, the
   hand would jump toward it (jerking the grasp), and the DMP fit would read that
   start-up velocity and acceleration as a far-off initial goal;
2. rotate to flat contact: ~3.7 s, a small lateral shift onto the paint strip (4 mm, plus
   the ~0.5 mm the z force loop settles; the paper's 7 mm is approximated, since a larger
   in-contact shift would drag the edge sideways) and 0.6 deg of pitch -- at the nominal
   tilt the edge is already flat;
3. scrape: ~3.6 s, a 65 mm stroke along +y with ~3 deg of pitch.

Human-like variability per trial (all from the trial's generator): stage durations
+-10 % (uniform), path offsets (start point, contact depth, stroke length), orientation
targets (stage-1 yaw/pitch and roll, later pitches), and a random monotone time warp of
each stage's speed profile. The home pose at t = 0 is the same in every trial; the
variability enters from the end of stage 1 on.

Corrected demonstrations (tilted board)
---------------------------------------
The robot executes a nominal :class:`Plan` with the z force loop on and the roll-torque
loop at 0 N m (primitives 2 and 3). The teacher knows the true tilt (it is the teacher)
and pushes the hand's roll through that compliance with ``external_roll_torque``: a
spring-like push toward flat contact, acting on a delayed view of the hand (reaction
lag), with slowly varying force noise. Its target turns from 0 to the board roll along a
minimum-jerk profile early in primitive 2, then holds it through primitive 3.

Plans
-----
The teacher's trajectory is a :class:`~asm_envs.skills.plan.Plan` (defined on the skills
floor, where the skill's own plan needs it; re-exported here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from asm_envs.sim.simulator import Geometry, quat_to_zxy
from asm_envs.skills.plan import Plan, PlanLike


@dataclass(frozen=True)
class DemonstratorConfig:
    """Calibration of the scripted teacher (SI units; angles in rad unless ``_deg``).

    Stage timing/motion defaults follow the paper's learned primitives (see
    ``docs/architecture.md``, section "The paper's skill").
    """

    durations: tuple[float, float, float] = (2.6, 3.7, 3.6)  # [s]
    duration_jitter: float = 0.10  # +-fraction, uniform
    descent: float = 0.087  # [m]
    contact_depth: float = 0.0005  # planned z below the surface at the end of stage 1 [m]
    lateral_shift: float = 0.004  # stage 2 x shift onto the strip [m]
    stroke: float = 0.065  # stage 3 [m]
    stage1_pitch_deg: float = 4.0
    stage1_yaw_deg: float = 3.0
    stage2_pitch_deg: float = 0.6
    stage3_pitch_deg: float = 3.0
    offset_std: float = 0.0007  # start point x/y [m]
    depth_std: float = 0.0002  # contact depth [m]
    stroke_std: float = 0.001  # stroke length [m]
    angle_std_deg: float = 0.3  # per-stage orientation targets
    warp_max: float = 0.35  # time-warp amplitude (< 1 keeps it monotone)
    # corrected-mode teacher
    push_stiffness: float = 0.4  # [N m / rad]
    push_limit: float = 0.15  # [N m]
    reaction_s: tuple[float, float] = (0.2, 0.45)  # uniform, after contact
    turn_fraction: tuple[float, float] = (0.35, 0.5)  # of stage 2 duration, uniform
    lag_s: tuple[float, float] = (0.08, 0.16)  # perception delay, uniform
    noise_std: float = 0.004  # [N m]
    noise_tau: float = 0.3  # [s]
    # How the push reaches the hand. 0 (default): a pure torque about world y. A lever d
    # > 0 [m]: the teacher presses *down* on the hand at d to the side of the roll axis,
    # on whichever side rolls it toward flat, so the same torque comes with a downward
    # force |tau| / d that the wrist sensor sees and the z force loop answers by pressing
    # the edge harder on the board -- whichever way the board tilts (issue 30, item 4;
    # knob_ranges.ROBOT_PUSH_LEVER, 0.04, in the ablation). The press is not the default:
    # it exists only while a human corrects, so a model trained on it meets a different
    # dS when it corrects alone, where the paper's robot shows the closed loop's dS close
    # to the demos' ("Unrolling the Learned Feedback Model on the Robot", its figure
    # fig:robot_coupling_terms_vs_sensor_traces; docs/robot_grasp.md).
    push_lever: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.duration_jitter < 1:
            raise ValueError(
                f"duration_jitter={self.duration_jitter!r} is out of range; allowed: [0, 1)"
            )
        if not 0 <= self.warp_max < 1:
            raise ValueError(f"warp_max={self.warp_max!r} is out of range; allowed: [0, 1)")
        if any(d <= 0 for d in self.durations):
            raise ValueError(f"durations={self.durations!r} is out of range; allowed: > 0")
        if not (math.isfinite(self.push_lever) and 0.0 <= self.push_lever <= 0.5):
            raise ValueError(f"push_lever={self.push_lever!r} is out of range; allowed: "
                             "[0, 0.5] m (0: a pure torque)")


def minimum_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile ``10u^3 - 15u^4 + 6u^5`` on ``u`` in [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def zxy_to_quat_batch(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) of ``R_z(yaw) R_x(pitch) R_y(roll)``, shape (T, 4)."""
    cz, sz = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    cx, sx = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * roll), np.sin(0.5 * roll)
    w1, x1, y1, z1 = cz * cx, cz * sx, sz * sx, sz * cx
    return np.stack(
        [w1 * cy - y1 * sy, x1 * cy - z1 * sy, w1 * sy + y1 * cy, z1 * cy + x1 * sy], axis=-1
    )


def _stage_profile(n: int, warp: float) -> np.ndarray:
    """Min-jerk progress over ``n`` steps (ending at 1) with a monotone time warp."""
    u = np.arange(1, n + 1) / n
    u = u + warp * np.sin(2.0 * np.pi * u) / (2.0 * np.pi)
    return minimum_jerk(u)


def nominal_trajectory(
    geometry: Geometry,
    dt: float,
    config: DemonstratorConfig | None = None,
    rng: np.random.Generator | None = None,
) -> Plan:
    """The teacher's three-stage trajectory; the mean one when ``rng`` is None.

    Parameters
    ----------
    geometry : Geometry
        Nominal scene geometry (home pose, path).
    dt : float
        Control period [s].
    config : DemonstratorConfig, optional
    rng : numpy.random.Generator, optional
        Source of the trial's variability; None gives the noise-free mean trajectory.

    Returns
    -------
    Plan
        Desired poses at every control step and the stage boundaries.
    """
    cfg = config if config is not None else DemonstratorConfig()
    r = rng
    jit = cfg.duration_jitter

    def unif(lo: float, hi: float) -> float:
        return 0.5 * (lo + hi) if r is None else float(r.uniform(lo, hi))

    def normal(std: float) -> float:
        return 0.0 if r is None else float(r.normal(0.0, std))

    durs = [d * (1.0 + unif(-jit, jit)) for d in cfg.durations]
    ns = [max(2, round(d / dt)) for d in durs]
    warps = [unif(-cfg.warp_max, cfg.warp_max) for _ in range(3)]
    deg = math.radians
    home = geometry.home_pos
    start_y = geometry.path_start[1] + normal(cfg.offset_std)
    x_end = geometry.path_start[0] + normal(cfg.offset_std)
    x_start = x_end - cfg.lateral_shift
    z_top = float(home[2])
    z_contact = geometry.board_surface_z - cfg.contact_depth + normal(cfg.depth_std)
    stroke = cfg.stroke + normal(cfg.stroke_std)
    a = cfg.angle_std_deg
    # (x, y, z, yaw, pitch, roll) waypoints at the stage boundaries
    p1 = deg(cfg.stage1_pitch_deg + normal(a))
    y1 = deg(cfg.stage1_yaw_deg + normal(a))
    p2 = p1 + deg(cfg.stage2_pitch_deg + normal(0.3 * a))
    p3 = p2 + deg(cfg.stage3_pitch_deg + normal(a))
    r0 = deg(normal(0.3 * a))
    # Start exactly where the hand rests at reset (home pose), so the demo starts at rest;
    # the offsets of the end of stage 1 are reached by its minimum-jerk profile.
    yaw0, pitch0, roll0 = quat_to_zxy(*(float(q) for q in geometry.home_quat))
    way = np.array([
        [float(home[0]), float(home[1]), z_top, yaw0, pitch0, roll0],
        [x_start, start_y, z_contact, y1, p1, r0],
        [x_end, start_y, z_contact, y1, p2, r0],
        [x_end, start_y + stroke, z_contact, y1, p3, r0],
    ])
    segs = []
    for i in range(3):
        s = _stage_profile(ns[i], warps[i])[:, None]
        segs.append(way[i] + (way[i + 1] - way[i]) * s)
    traj = np.concatenate([way[:1], *segs], axis=0)
    poses = np.empty((traj.shape[0], 7))
    poses[:, :3] = traj[:, :3]
    poses[:, 3:] = zxy_to_quat_batch(traj[:, 3], traj[:, 4], traj[:, 5])
    b1 = 1 + ns[0]
    b2 = b1 + ns[1]
    return Plan(poses=poses, boundaries=(b1, b2))


class RollTeacher:
    """The corrected-mode teacher's push on the hand's roll (see the module docstring).

    Parameters
    ----------
    roll_target : float
        Hand roll that gives flat contact [rad] -- the true board roll; the teacher knows it.
    contact_step : int
        Step at which primitive 2 starts in the executed plan.
    stage2_steps : int
        Length of primitive 2 in steps.
    dt : float
        Control period [s].
    config : DemonstratorConfig
    rng : numpy.random.Generator
        Source of the teacher's lag, timing and force noise.
    """

    def __init__(self, roll_target: float, contact_step: int, stage2_steps: int, dt: float,
                 config: DemonstratorConfig, rng: np.random.Generator) -> None:
        cfg = config
        self.target = roll_target
        self.dt = dt
        self.k = cfg.push_stiffness
        self.limit = cfg.push_limit
        #: Lever of the teacher's downward press [m]; 0 for a pure torque.
        self.lever = cfg.push_lever
        self.onset = contact_step + round(float(rng.uniform(*cfg.reaction_s)) / dt)
        self.turn = max(1, round(float(rng.uniform(*cfg.turn_fraction)) * stage2_steps))
        self.lag = max(1, round(float(rng.uniform(*cfg.lag_s)) / dt))
        self._buf = [0.0] * (self.lag + 1)
        self._i = 0
        self._noise = 0.0
        self._decay = math.exp(-dt / cfg.noise_tau)
        self._kick = cfg.noise_std * math.sqrt(1.0 - self._decay**2)
        # pre-draw the noise innovations so the per-step work is a list lookup
        self._innov = None
        self._rng = rng

    def prepare(self, n_steps: int) -> None:
        """Pre-draw the force-noise innovations for ``n_steps`` steps."""
        self._innov = self._rng.standard_normal(n_steps).tolist()

    def press_force(self, torque: float) -> float:
        """Downward force [N] that comes with a push of ``torque`` [N m] (0 for no lever)."""
        return abs(torque) / self.lever if self.lever > 0.0 else 0.0

    def __call__(self, step_index: int, hand_roll: float) -> float:
        """Push [N m] about world y at ``step_index`` given the hand's current roll [rad]."""
        buf = self._buf
        buf[self._i] = hand_roll
        self._i = (self._i + 1) % len(buf)
        seen = buf[self._i]  # roll observed ``lag`` steps ago
        self._noise = self._decay * self._noise + self._kick * (
            self._innov[step_index] if self._innov is not None else 0.0
        )
        if step_index < self.onset:
            return 0.0
        u = min(1.0, (step_index - self.onset) / self.turn)
        goal = self.target * u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
        tau = self.k * (goal - seen) + self._noise
        return max(-self.limit, min(self.limit, tau))


__all__ = [
    "DemonstratorConfig",
    "Plan",
    "PlanLike",
    "RollTeacher",
    "minimum_jerk",
    "nominal_trajectory",
    "zxy_to_quat_batch",
]
