"""Associative skill memory: per-primitive DMPs plus the expected sensor traces.

Pipeline steps 3 and 4 (``docs/architecture.md``, section "Data flow"; Sutanto et al.,
ICRA 2018, Sec. "Learning Pipeline Details"):

* **Nominal DMPs.** Each nominal demo is split into its three primitives by its
  ZVC ``segments``; per primitive, one 3-D position :class:`~asm_envs.dmp.DMP`
  and one :class:`~asm_envs.dmp.QuaternionDMP` are fitted to all demos at once.
* **Expected sensor traces.** The nominal plan is unrolled at 0 deg with the z
  force control on; the tactile traces of those unrolls are split by the *plan*
  boundaries (known exactly, so phase-aligned by construction) and each of the
  38 electrodes becomes one dimension of a 38-D sensor-trace DMP on the same
  canonical system, with ``tau`` the primitive's ``tau``. Rolling it out gives
  ``S_expected(p)``.

Timing convention
-----------------
Each primitive's ``tau`` is the mean demo duration rounded to a whole number of
tactile periods, so that a primitive spans ``N_i = tau_i / dt`` control steps
with ``N_i`` a multiple of ``tactile_dt / dt`` (= 3). The primitive boundaries
of the plan then fall on tactile samples and on 100 Hz env steps: the tactile
sample taken ``j`` tactile periods after a primitive starts is exactly at phase
``p(j tactile_dt)``. Primitive ``i`` occupies plan steps ``[s_i, s_i + N_i)``
and primitive ``i + 1`` starts from the DMP state at ``t = tau_i``; the plan
has one extra final sample (primitive 3 at ``t = tau_3``), so a recorded unroll
also carries the tactile sample at the very end.

Initial evolving goal of the pose DMPs
--------------------------------------
The plan starts primitive 1 from rest (the robot is still when a skill starts), which
by the Nemec & Ude rule of the DMP core means ``g_0 = y_0``; primitives 2 and 3 start
from the previous primitive's end state. Primitive 1 is therefore fitted with each
demo's evolving goal starting at its first sample too (see :func:`_fit_from_rest`),
not by the rule applied to the demo's first finite differences: the rule puts ``g_0``
``tau^2 ddy_0 / (a b)`` (~0.04 s^2 x ddy_0 for tau ~ 2.6 s) away from ``y_0``, so any
start-up motion in the recording (a hand settling under the payload feed-forward, a
teacher plan that starts off the rest pose) would become a goal offset of several cm
that the forcing term learns to cancel -- and that the plan, started from rest, does
not have, so the cancellation itself becomes a transient of the same size. Primitives
2 and 3 keep the rule: their plan starts inherit the previous primitive's motion.

Sensor-trace DMPs start at rest at the mean first sample. Their initial evolving
goal ``g_0`` is not set by the Nemec & Ude rule, which would amplify the tactile
noise through second differences (about 10^3 x); it is fitted by least squares
together with the weights, in trajectory space (see :func:`_fit_sensor_dmp`):
the rollout is linear in both, and the goal term lets the DMP follow the fast
tactile rise at a primitive's start, where the forcing term vanishes with ``u``.
All unrolls have the same length, so the fit is to their mean trace.
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from asm_envs.dmp import DMP, CanonicalSystem, QuaternionDMP
from asm_envs.dmp.base import ridge_solve
from asm_envs.errors import DataError
from asm_envs.skills.io import content_digest, read_skill_file, write_skill_file
from asm_envs.skills.plan import N_PRIMITIVES, Plan

__all__ = ["N_PRIMITIVES", "PrimitiveSkill", "SkillMemory"]

_DIMS = ("orientation", "position")


@dataclass
class PrimitiveSkill:
    """One movement primitive of the skill.

    Attributes
    ----------
    pos : DMP
        3-D position DMP of the tool centre point [m].
    quat : QuaternionDMP
        Orientation DMP (w, x, y, z).
    sensor : DMP or None
        38-D expected-tactile DMP [counts] on the same canonical system, sampled at
        the tactile period; None until :meth:`SkillMemory.fit_expected_traces`.
    n_steps : int
        Control steps of the primitive, ``N = tau / dt`` (a multiple of the
        tactile decimation).
    sensor_g0 : ndarray or None, shape (38,)
        Initial evolving goal of the sensor DMP [counts] (fitted, see
        :func:`_fit_sensor_dmp`); the sensor DMP starts at rest at ``sensor.y0``.
    """

    pos: DMP
    quat: QuaternionDMP
    sensor: DMP | None
    n_steps: int
    sensor_g0: np.ndarray | None = None

    @property
    def tau(self) -> float:
        """Time constant = duration of the primitive [s]."""
        return float(self.pos.tau)

    @property
    def canonical(self) -> CanonicalSystem:
        """The canonical system shared by the three DMPs."""
        return self.pos.cs


class SkillMemory:
    """The learned scraping skill: three primitives with their expected tactile traces.

    Build it with :meth:`fit` (or :func:`asm_envs.demos.build_skill`), store it
    with :meth:`save` / :meth:`load`.

    Parameters
    ----------
    primitives : sequence of PrimitiveSkill
        The three primitives, in execution order.
    dt : float
        Control / pose period [s] (1/300).
    tactile_dt : float
        Tactile period [s] (1/100); an integer multiple of ``dt``.
    metadata : dict, optional
        Free-form provenance (seed, number of demos, ...); JSON-serialisable.

    Attributes
    ----------
    primitives : tuple of PrimitiveSkill
    dt, tactile_dt : float
    tactile_every : int
        ``tactile_dt / dt``.
    start_pose : ndarray, shape (7,)
        Start of primitive 1 (mean over the nominal demos) ``[x y z qw qx qy qz]``.
    """

    def __init__(self, primitives: Sequence[PrimitiveSkill], dt: float, tactile_dt: float,
                 metadata: dict | None = None) -> None:
        self.primitives = tuple(primitives)
        if len(self.primitives) != N_PRIMITIVES:
            raise ValueError(f"primitives has {len(self.primitives)} entries; allowed: "
                             f"{N_PRIMITIVES}")
        self.dt = float(dt)
        self.tactile_dt = float(tactile_dt)
        self.tactile_every = _decimation(self.dt, self.tactile_dt)
        for i, prim in enumerate(self.primitives):
            if prim.n_steps % self.tactile_every:
                raise ValueError(f"primitive {i + 1} has n_steps={prim.n_steps}; allowed: a "
                                 f"multiple of tactile_every={self.tactile_every}")
        self.metadata = dict(metadata or {})
        self._expected: list[np.ndarray | None] = [None] * N_PRIMITIVES
        self._plan: Plan | None = None

    # ------------------------------------------------------------------ fitting
    @classmethod
    def fit(cls, nominal_demos: Sequence, expected_unrolls: Sequence | None = None, *,
            n_basis: int = 25, alpha: float = 25.0, alpha_u: float = 25.0,
            width_scale: float = 0.55, dt: float | None = None,
            tactile_dt: float | None = None, metadata: dict | None = None) -> SkillMemory:
        """Fit the per-primitive position and quaternion DMPs (pipeline step 3).

        Parameters
        ----------
        nominal_demos : sequence of Demo
            Nominal demonstrations (0 deg); each is split by its ``segments``.
        expected_unrolls : sequence of Demo, optional
            Unrolls of this skill's nominal plan; if given, :meth:`fit_expected_traces`
            is called with them. (They can only exist after the plan does, so usually
            this is a second call; see :func:`asm_envs.demos.build_skill`.)
        n_basis : int, default 25
            Basis functions per DMP (and phase kernels of the PMNNs).
        alpha, alpha_u, width_scale : float
            DMP gain a, canonical gain a_u and basis width scale (see
            :class:`~asm_envs.dmp.CanonicalSystem`).
        dt, tactile_dt : float, optional
            Pose and tactile periods [s]; default from the demos' time stamps.
        metadata : dict, optional
            Provenance stored with the skill.

        Returns
        -------
        SkillMemory
        """
        demos = list(nominal_demos)
        if not demos:
            raise ValueError("nominal_demos is empty; allowed: at least 1 demo")
        bad = [k for k, d in enumerate(demos) if getattr(d, "sim_unstable", False)]
        if bad:
            raise ValueError(f"nominal_demos {bad} are marked sim_unstable; discard them first")
        dt = _period("dt", dt, demos[0].t_pose)
        tactile_dt = _period("tactile_dt", tactile_dt, demos[0].t_tactile)
        every = _decimation(dt, tactile_dt)
        cs = CanonicalSystem(n_basis=n_basis, alpha_u=alpha_u, width_scale=width_scale)
        prims = []
        for i in range(N_PRIMITIVES):
            segs = [d.pose[d.primitive_slice(i)] for d in demos]
            short = [k for k, s in enumerate(segs) if s.shape[0] < 20]
            if short:
                raise ValueError(f"primitive {i + 1} of demos {short} has < 20 pose samples; "
                                 "check the segmentation")
            pos = DMP(3, alpha=alpha, canonical=cs).fit([s[:, :3] for s in segs], dt)
            quat = QuaternionDMP(alpha=alpha, canonical=cs).fit([s[:, 3:] for s in segs], dt)
            if i == 0:  # the plan starts primitive 1 from rest (see the module docstring)
                _fit_from_rest(pos, [s[:, :3] for s in segs], dt)
                _fit_from_rest(quat, [s[:, 3:] for s in segs], dt)
            # Round tau to whole tactile periods (see the module docstring).
            n = every * max(1, round(pos.tau / (every * dt)))
            pos.tau = quat.tau = n * dt
            prims.append(PrimitiveSkill(pos=pos, quat=quat, sensor=None, n_steps=n))
        meta = {"n_nominal_demos": len(demos)}
        meta.update(metadata or {})
        skill = cls(prims, dt, tactile_dt, meta)
        if expected_unrolls is not None:
            skill.fit_expected_traces(expected_unrolls)
        return skill

    def fit_expected_traces(self, unrolls: Sequence) -> None:
        """Fit ``S_expected`` from unrolls of this skill's nominal plan (pipeline step 4).

        Parameters
        ----------
        unrolls : sequence of Demo
            Executions of :meth:`plan` at 0 deg with the z force control on (no roll
            compliance), e.g. from :func:`asm_envs.demos.run_episode`. Each is split
            by the plan boundaries; primitive ``i`` uses the tactile samples at plan
            steps ``s_i, s_i + 3, ..., s_i + N_i`` (both ends included).
        """
        unrolls = list(unrolls)
        if not unrolls:
            raise ValueError("unrolls is empty; allowed: at least 1 unroll")
        starts = self.primitive_starts()
        # the sensor's channels (38 with the BioTacs): the unrolls' tactile columns
        n_ch = np.asarray(unrolls[0].tactile).shape[1]
        for k, d in enumerate(unrolls):
            if getattr(d, "sim_unstable", False):
                raise ValueError(f"unrolls[{k}] is marked sim_unstable; discard it first")
            if tuple(int(b) for b in d.plan_boundaries) != tuple(starts[1:3]):
                raise ValueError(f"unrolls[{k}].plan_boundaries={tuple(d.plan_boundaries)} do "
                                 f"not match this skill's plan {tuple(starts[1:3])}; unroll "
                                 "SkillMemory.plan()")
        for i, prim in enumerate(self.primitives):
            m = prim.n_steps // self.tactile_every + 1
            j0 = starts[i] // self.tactile_every
            traces = []
            for k, d in enumerate(unrolls):
                tr = np.asarray(d.tactile, dtype=np.float64)[j0:j0 + m]
                t = np.asarray(d.t_tactile)[j0:j0 + m]
                t_ref = (starts[i] + np.arange(m) * self.tactile_every) * self.dt
                if tr.shape != (m, n_ch) or not np.allclose(t, t_ref, atol=1e-6):
                    raise ValueError(f"unrolls[{k}] lacks the tactile samples of primitive "
                                     f"{i + 1} (need {m} samples from t={t_ref[0]:.4f} s at "
                                     f"{self.tactile_dt} s); was it cut short?")
                traces.append(tr)
            prim.sensor, prim.sensor_g0 = _fit_sensor_dmp(
                traces, prim.canonical, self.tactile_dt, prim.tau, prim.pos.alpha)
        self.metadata["n_expected_unrolls"] = len(unrolls)
        self._expected = [None] * N_PRIMITIVES

    def with_expected_traces(self, unrolls: Sequence, *,
                             metadata: Mapping | None = None) -> SkillMemory:
        """A skill with this one's motion and ``S_expected`` fitted to ``unrolls``.

        The motion (each primitive's position and quaternion DMP, ``tau`` and step count,
        hence :meth:`plan`, :meth:`phase` and :meth:`coupling_target`) is this skill's;
        only the expectation of the touch is new. This is how a session of the robot gets
        its own ``S_expected`` while it runs the shipped skill: the same plan, unrolled in
        that session (:func:`asm_envs.demos.session_expected_skill`). This skill is not
        changed.

        Parameters
        ----------
        unrolls : sequence of Demo
            Executions of this skill's :meth:`plan`, as for :meth:`fit_expected_traces`
            (which fits them, by the same code path).
        metadata : mapping, optional
            Entries added to the copy's metadata (JSON-serialisable), e.g. the session the
            unrolls ran in.

        Returns
        -------
        SkillMemory
            A new skill; its :meth:`digest` differs from this one's (the sensor DMPs
            differ), its motion DMPs are copies of this one's (equal arrays).
        """
        # copies, not shared objects, so nothing reaches this skill through the new one;
        # one deepcopy of all of them keeps the canonical system they share a shared one
        motion = copy.deepcopy([(p.pos, p.quat) for p in self.primitives])
        prims = [PrimitiveSkill(pos=pos, quat=quat, sensor=None, n_steps=p.n_steps)
                 for (pos, quat), p in zip(motion, self.primitives, strict=True)]
        out = type(self)(prims, self.dt, self.tactile_dt, {**self.metadata, **(metadata or {})})
        # the same DMPs give the same plan bit for bit; Plan is frozen, so share the cache
        out._plan = self._plan
        out.fit_expected_traces(unrolls)
        return out

    # ------------------------------------------------------------------ queries
    @property
    def has_expected_traces(self) -> bool:
        """True once every primitive has its sensor-trace DMP."""
        return all(p.sensor is not None for p in self.primitives)

    @property
    def start_pose(self) -> np.ndarray:
        """Mean start of primitive 1 ``[x y z qw qx qy qz]`` [m] (a new array)."""
        p = self.primitives[0]
        return np.concatenate([p.pos.y0, p.quat.Q0])

    def primitive_starts(self) -> tuple[int, int, int, int]:
        """Plan steps ``(0, s_2, s_3, s_3 + N_3)`` where primitives 2 and 3 start and 3 ends."""
        n = [p.n_steps for p in self.primitives]
        return (0, n[0], n[0] + n[1], n[0] + n[1] + n[2])

    def _check_primitive(self, primitive: int) -> PrimitiveSkill:
        if isinstance(primitive, bool) or primitive not in (1, 2, 3):
            raise ValueError(f"primitive={primitive!r} is out of range; allowed: 1, 2, 3")
        return self.primitives[int(primitive) - 1]

    def plan(self) -> Plan:
        """Nominal desired-pose plan: primitives 1-3 unrolled in sequence at ``dt``.

        Primitive 1 starts at rest at the mean demo start (``g_0 = y_0``, as it was
        fitted); each later primitive starts from the previous one's state at ``t = tau``
        (position, velocity, acceleration; the evolving goal starts by the Nemec & Ude
        rule of the DMP core), so the plan is continuous. ``boundaries`` are the first steps of
        primitives 2 and 3; the plan has ``N_1 + N_2 + N_3 + 1`` steps (the last one is
        primitive 3 at ``t = tau_3``). Computed once and cached.

        Returns
        -------
        Plan
        """
        if self._plan is None:
            pieces = []
            y0 = dy0 = ddy0 = None
            Q0 = w0 = dw0 = None
            for i, prim in enumerate(self.primitives):
                n = prim.n_steps + 1
                tp = prim.pos.rollout(n, self.dt, y0=y0, dy0=dy0, ddy0=ddy0)
                tq = prim.quat.rollout(n, self.dt, Q0=Q0, omega0=w0, domega0=dw0)
                piece = np.concatenate([tp.y, tq.Q], axis=1)
                pieces.append(piece if i == N_PRIMITIVES - 1 else piece[:-1])
                y0, dy0, ddy0 = tp.y[-1], tp.dy[-1], tp.ddy[-1]
                Q0, w0, dw0 = tq.Q[-1], tq.omega[-1], tq.domega[-1]
            s = self.primitive_starts()
            self._plan = Plan(np.concatenate(pieces), boundaries=(s[1], s[2]))
        return self._plan

    def expected_tactile(self, primitive: int) -> np.ndarray:
        """``S_expected`` of a primitive at the tactile rate [counts].

        Parameters
        ----------
        primitive : {1, 2, 3}

        Returns
        -------
        ndarray, shape (N_i / 3 + 1, 38), float64
            Samples at ``t = 0, tactile_dt, ..., tau_i`` since the primitive's start
            (both ends included; the last one is the next primitive's first).
        """
        prim = self._check_primitive(primitive)
        if prim.sensor is None:
            raise ValueError("this skill has no expected traces yet; call "
                             "fit_expected_traces(unrolls) first")
        i = int(primitive) - 1
        out = self._expected[i]
        if out is None:
            m = prim.n_steps // self.tactile_every + 1
            out = prim.sensor.rollout(m, self.tactile_dt, g0=prim.sensor_g0).y
            out.setflags(write=False)
            self._expected[i] = out
        return out

    def phase(self, primitive: int, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Phase ``p`` and phase velocity ``u`` at times ``t`` [s] since the primitive's start."""
        prim = self._check_primitive(primitive)
        return prim.canonical.phase(t, prim.tau)

    def coupling_target(self, pose: np.ndarray, primitive: int, *,
                        dims: str = "orientation") -> np.ndarray:
        """Target coupling term along a demonstrated pose segment of one primitive.

        ``C_target = -a (b 2 log(Qg o Q^*) - tau omega) + tau^2 domega - f`` (eq.
        OriDMPCouplingTermExtraction) against the primitive's nominal forcing term,
        with its ``tau`` and steady-state goal; the evolving goal starts by the Nemec &
        Ude rule from the segment's first samples. ``dims="position"`` gives the
        position analogue.

        Parameters
        ----------
        pose : ndarray, shape (n, 7)
            Pose samples ``[x y z qw qx qy qz]`` at ``dt`` from the primitive's start.
        primitive : {1, 2, 3}
        dims : {"orientation", "position"}

        Returns
        -------
        ndarray, shape (n, 3)
            [rad] (orientation) or [m] (position): units of ``tau^2`` times the
            angular / linear acceleration.
        """
        prim = self._check_primitive(primitive)
        if dims not in _DIMS:
            raise ValueError(f"dims={dims!r} is not supported; allowed: {_DIMS}")
        pose = np.asarray(pose, dtype=np.float64)
        if pose.ndim != 2 or pose.shape[1] != 7:
            raise ValueError(f"pose has shape {pose.shape}; allowed: (n, 7)")
        if dims == "orientation":
            return prim.quat.coupling_target(pose[:, 3:], self.dt, tau=prim.tau)
        return prim.pos.coupling_target(pose[:, :3], self.dt, tau=prim.tau)

    # ------------------------------------------------------------------ files
    def to_arrays(self) -> dict[str, np.ndarray]:
        """All the content of the skill as named float64 / int64 / str arrays.

        The layout of a skill file (:mod:`asm_envs.skills.io`) without its ``format``,
        ``version`` and checksums: what :meth:`save` writes and :meth:`digest` hashes.
        """
        p0 = self.primitives[0]
        cs = p0.canonical
        out: dict[str, np.ndarray] = {
            "dt": np.array(self.dt),
            "tactile_dt": np.array(self.tactile_dt),
            "n_basis": np.array(cs.n_basis, dtype=np.int64),
            "alpha": np.array(p0.pos.alpha),
            "alpha_u": np.array(cs.alpha_u),
            "width_scale": np.array(cs.width_scale),
            "metadata_json": np.array(json.dumps(self.metadata, sort_keys=True)),
        }
        for i, prim in enumerate(self.primitives, start=1):
            out[f"p{i}_n_steps"] = np.array(prim.n_steps, dtype=np.int64)
            out[f"p{i}_pos_weights"] = np.asarray(prim.pos.weights, dtype=np.float64)
            out[f"p{i}_pos_y0"] = np.asarray(prim.pos.y0, dtype=np.float64)
            out[f"p{i}_pos_goal"] = np.asarray(prim.pos.goal, dtype=np.float64)
            out[f"p{i}_quat_weights"] = np.asarray(prim.quat.weights, dtype=np.float64)
            out[f"p{i}_quat_Q0"] = np.asarray(prim.quat.Q0, dtype=np.float64)
            out[f"p{i}_quat_goal"] = np.asarray(prim.quat.goal, dtype=np.float64)
            if prim.sensor is not None:
                out[f"p{i}_sensor_weights"] = np.asarray(prim.sensor.weights, dtype=np.float64)
                out[f"p{i}_sensor_y0"] = np.asarray(prim.sensor.y0, dtype=np.float64)
                out[f"p{i}_sensor_goal"] = np.asarray(prim.sensor.goal, dtype=np.float64)
                out[f"p{i}_sensor_g0"] = np.asarray(prim.sensor_g0, dtype=np.float64)
        return out

    @classmethod
    def _from_arrays(cls, arrays: Mapping[str, np.ndarray],
                     source: str | os.PathLike) -> SkillMemory:
        """The skill held by validated arrays (:func:`~asm_envs.skills.io.read_skill_file`).

        ``source`` names the file in a :class:`~asm_envs.errors.DataError`.
        """
        dt = float(arrays["dt"])
        tactile_dt = float(arrays["tactile_dt"])
        alpha = float(arrays["alpha"])
        try:
            cs = CanonicalSystem(n_basis=int(arrays["n_basis"]),
                                 alpha_u=float(arrays["alpha_u"]),
                                 width_scale=float(arrays["width_scale"]))
        except ValueError as exc:
            raise DataError(source, f"canonical system rejected: {exc}") from None
        prims = []
        for i in range(1, N_PRIMITIVES + 1):
            n = int(arrays[f"p{i}_n_steps"])
            tau = n * dt
            pos = _loaded_dmp(DMP(3, alpha=alpha, canonical=cs), arrays, f"p{i}_pos", tau, dt)
            quat = QuaternionDMP(alpha=alpha, canonical=cs)
            quat.weights = arrays[f"p{i}_quat_weights"]
            quat.Q0 = arrays[f"p{i}_quat_Q0"]
            quat.goal = arrays[f"p{i}_quat_goal"]
            quat.tau, quat.dt, quat.fitted = tau, dt, True
            sensor = sensor_g0 = None
            if f"p{i}_sensor_weights" in arrays:
                n_ch = int(np.shape(arrays[f"p{i}_sensor_y0"])[0])
                sensor = _loaded_dmp(DMP(n_ch, alpha=alpha, canonical=cs),
                                     arrays, f"p{i}_sensor", tau, tactile_dt)
                sensor_g0 = arrays[f"p{i}_sensor_g0"]
            prims.append(PrimitiveSkill(pos=pos, quat=quat, sensor=sensor, n_steps=n,
                                        sensor_g0=sensor_g0))
        try:
            return cls(prims, dt, tactile_dt, json.loads(str(arrays["metadata_json"])))
        except ValueError as exc:
            raise DataError(source, f"is inconsistent: {exc}") from None

    def save(self, path: str | os.PathLike) -> None:
        """Write the skill to a versioned ``.npz`` file (atomically, no pickle).

        The format is :mod:`asm_envs.skills.io`'s; the arrays are :meth:`to_arrays`.
        """
        write_skill_file(path, self.to_arrays())

    @classmethod
    def load(cls, path: str | os.PathLike) -> SkillMemory:
        """Read a skill written by :meth:`save`, validating every field.

        Raises
        ------
        DataError
            If the file is not a valid skill file (see
            :func:`~asm_envs.skills.io.read_skill_file`); a ``ValueError``.
        """
        return cls._from_arrays(read_skill_file(path), path)

    def digest(self) -> str:
        """sha256 (hex) of the skill's content: the arrays, names and dtypes.

        Neither zip bytes nor the container's ``format``/``version`` enter it, so the digest
        names the skill, whatever file format version it was saved in.
        """
        return content_digest(self.to_arrays())

    def __repr__(self) -> str:
        taus = ", ".join(f"{p.tau:.2f}" for p in self.primitives)
        return (f"SkillMemory(tau=[{taus}] s, dt={self.dt:.6g}, tactile_dt={self.tactile_dt:.6g},"
                f" expected_traces={self.has_expected_traces})")


def _period(name: str, value: float | None, times: np.ndarray) -> float:
    if value is not None:
        v = float(value)
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name}={value!r} is out of range; allowed: > 0")
        return v
    times = np.asarray(times, dtype=np.float64)
    if times.shape[0] < 2:
        raise ValueError(f"cannot infer {name} from {times.shape[0]} time stamps; pass {name}")
    return float(np.median(np.diff(times)))


def _decimation(dt: float, tactile_dt: float) -> int:
    r = tactile_dt / dt
    if round(r) < 1 or abs(r - round(r)) > 1e-6:
        raise ValueError(f"tactile_dt={tactile_dt!r} is out of range; allowed: an integer "
                         f"multiple of dt={dt!r}")
    return int(round(r))


def _fit_from_rest(dmp: DMP | QuaternionDMP, demos: list[np.ndarray], dt: float) -> None:
    """Re-fit ``dmp.weights`` with each demo's evolving goal starting at its first sample.

    The rollout from rest (``dy_0 = ddy_0 = 0``) starts its evolving goal at ``y_0``
    (``Qg_0 = Q_0``); this extracts the forcing targets with that same ``g_0``, instead
    of the Nemec & Ude rule on the demo's first finite differences that ``fit`` uses, so
    that the fitted forcing term is the one the rest start needs. Otherwise as ``fit``
    (``tau = (T - 1) dt`` per demo, goal ``G = y[-1]``, one ridge regression over all
    demos, :meth:`~asm_envs.dmp.base.DMPBase.fit_weights`); ``y0``, ``goal`` and ``tau``
    set by ``fit`` are kept.
    """
    targets = []
    for y in demos:
        tau = (y.shape[0] - 1) * dt
        if isinstance(dmp, QuaternionDMP):
            targets.append(dmp.forcing_target(y, dt, tau=tau, Qg0=y[0]))
        else:
            targets.append(dmp.forcing_target(y, dt, tau=tau, g0=y[0]))
    dmp.fit_weights(targets, dt)


def _loaded_dmp(dmp: DMP, arrays: Mapping[str, np.ndarray], prefix: str, tau: float,
                dt: float) -> DMP:
    """``dmp`` with the weights, start and goal stored under ``prefix``, marked fitted."""
    dmp.weights = arrays[f"{prefix}_weights"]
    dmp.y0 = arrays[f"{prefix}_y0"]
    dmp.goal = arrays[f"{prefix}_goal"]
    dmp.tau, dmp.dt, dmp.fitted = tau, dt, True
    return dmp


def _fit_sensor_dmp(traces: list[np.ndarray], cs: CanonicalSystem, dt: float, tau: float,
                    alpha: float, ridge: float = 1e-9) -> tuple[DMP, np.ndarray]:
    """38-D sensor DMP started at rest, weights and initial goal fitted in trajectory space.

    The rollout from rest at ``y_0`` (the mean first sample) towards ``G`` (the mean
    last sample) is linear in the initial evolving goal ``g_0`` and the weights ``w``:
    ``y = y_base + R [g_0; w]``, with ``R`` (m, 1 + N) the responses of the DMP core's
    rollout to a unit ``g_0`` and to each unit weight. Minimising the *trajectory*
    error ``|y - mean trace|^2`` (not the forcing-term residual, which weights the
    fast tactile transients by 1/dt^2) gives the best ``S_expected`` this DMP can
    represent. ``g_0`` is free because the forcing term vanishes at ``u = 0``; the
    goal term is what follows the fast rise at a primitive's start (tactile reacts
    to the hand's acceleration). Returns the DMP and ``g_0`` (38,).
    """
    n_basis = cs.n_basis
    m = traces[0].shape[0]
    mean = np.mean(traces, axis=0)
    y0, goal = mean[0], mean[-1]
    n_ch = mean.shape[1]
    base = DMP(n_ch, alpha=alpha, canonical=cs).rollout(
        m, dt, y0=y0, goal=goal, tau=tau, g0=np.zeros(n_ch)).y
    resp = DMP(1 + n_basis, alpha=alpha, canonical=cs)
    resp.weights = np.concatenate([np.zeros((n_basis, 1)), np.eye(n_basis)], axis=1)
    g0_unit = np.zeros(1 + n_basis)
    g0_unit[0] = 1.0
    R = resp.rollout(m, dt, y0=np.zeros(1 + n_basis), goal=np.zeros(1 + n_basis), tau=tau,
                     g0=g0_unit).y
    # Scale columns to unit norm so the ridge acts evenly, then undo the scaling.
    norms = np.linalg.norm(R, axis=0)
    norms[norms == 0.0] = 1.0
    sol = ridge_solve(R / norms, mean - base, ridge) / norms[:, None]
    dmp = DMP(n_ch, alpha=alpha, canonical=cs)
    dmp.weights = sol[1:]
    dmp.y0 = y0.copy()
    dmp.goal = goal.copy()
    dmp.tau = tau
    dmp.dt = dt
    dmp.fitted = True
    return dmp, sol[0].copy()
