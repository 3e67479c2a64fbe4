"""Online, one-step-at-a-time integration of a skill's DMPs with a coupling term.

The DMP core's ``rollout`` integrates a whole primitive at once. A Gymnasium
step needs the same discrete system advanced a few control steps at a time,
with a coupling term that the agent chooses online. :class:`SkillStepper` does
exactly the core's discretisation (see :mod:`asm_envs.dmp.dmp` and
:mod:`asm_envs.dmp.quaternion_dmp`):

* position: explicit Euler, ``y <- y + dt dy``, ``dy <- dy + dt ddy`` with
  ``tau^2 ddy = a (b (g - y) - tau dy) + f + C`` (the core's
  :func:`~asm_envs.dmp._accel.pos_step`);
* orientation: ``tau^2 domega = a (b 2 log(Qg o Q^*) - tau omega) + f + C``
  (shortest arc, series near the identity), ``Q <- exp(omega dt / 2) o Q``
  renormalised (eq. QuatIntegration), ``omega <- omega + dt domega`` (the core's
  :func:`~asm_envs.dmp._accel.quat_step`);
* phase, forcing term and goal trajectories are the core's closed forms,
  evaluated once per primitive start (they do not depend on the coupling);
* primitives are chained as in :meth:`SkillMemory.plan`: primitive ``i + 1``
  starts from the state at ``t = tau_i``, its evolving goal by the Nemec & Ude
  rule from that state's velocity and acceleration. The acceleration at the
  hand-over includes the coupling term last applied (zero-order hold), as the
  core's ``rollout`` reports ``ddy[-1]`` with ``C[-1]``.

The per-step work is scalar arithmetic: a numba kernel (:mod:`._kernel`, about
0.6 us per control step) when numba is available, else plain Python floats (about
5 us; numpy calls on 3-vectors would cost more than the arithmetic). Both paths
do the same operations in the same order. Stepping with a coupling sequence reproduces the core's
``rollout(coupling=array)`` to rounding (tested to 1e-10).
"""

from __future__ import annotations

import numpy as np

from asm_envs.dmp import quat_conj, quat_log, quat_mul
from asm_envs.dmp._accel import pos_gains_py, pos_step_py, quat_gains_py, quat_step_py
from asm_envs.dmp.goal import goal_trajectory, quat_goal_trajectory
from asm_envs.skills import _kernel
from asm_envs.skills.memory import N_PRIMITIVES, SkillMemory

__all__ = ["SkillStepper"]


class SkillStepper:
    """Advance a skill's primitives one control step (``skill.dt``) at a time.

    Parameters
    ----------
    skill : SkillMemory
    compiled : bool, optional
        Use the numba kernel; default: when numba is importable and
        ``ASM_ENVS_DMP_NUMBA`` is not ``"0"``.

    Attributes
    ----------
    primitive : int
        Current primitive, 1..3.
    k : int
        Step within the primitive (its time is ``k dt``).
    n_steps : int
        Steps of the current primitive ``N``; at ``k == N`` it hands over.
    done : bool
        True once primitive 3 reached ``t = tau_3`` (the plan's last sample).
    acc_pos, acc_rot : tuple of float
        Linear [m/s^2] and angular [rad/s^2] acceleration applied by the last step.

    Examples
    --------
    >>> st = SkillStepper(skill)                       # doctest: +SKIP
    >>> st.reset()
    >>> while not st.done:
    ...     pose = st.pose()                           # desired pose at step k
    ...     st.step(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)      # coupling [m] x3, [rad] x3
    """

    def __init__(self, skill: SkillMemory, *, compiled: bool | None = None) -> None:
        self.skill = skill
        self.dt = skill.dt
        if compiled is None:
            compiled = _kernel.enabled()
        elif compiled and not _kernel.enabled():
            raise ValueError("compiled=True needs numba (and ASM_ENVS_DMP_NUMBA != '0')")
        #: True when steps run in the numba kernel (:mod:`._kernel`), else Python floats.
        self.compiled = bool(compiled)
        self._forcing = []
        for prim in skill.primitives:
            n = prim.n_steps + 1
            self._forcing.append((prim.pos.forcing(n, self.dt, prim.tau),
                                  prim.quat.forcing(n, self.dt, prim.tau)))
        self._s = np.zeros(13)
        self._acc = np.zeros(6)
        self.reset()

    # ------------------------------------------------------------------ control
    def reset(self, primitive: int = 1, state: tuple | None = None) -> None:
        """Start ``primitive`` (1..3), by default from the skill's start pose at rest.

        Parameters
        ----------
        primitive : int
        state : tuple, optional
            ``(y, dy, ddy, Q, omega, domega)`` start state (arrays of 3, 3, 3, 4, 3, 3);
            default: primitive 1's mean start pose with zero velocity/acceleration.
        """
        if isinstance(primitive, bool) or primitive not in (1, 2, 3):
            raise ValueError(f"primitive={primitive!r} is out of range; allowed: 1, 2, 3")
        if state is None:
            p0 = self.skill.primitives[0]
            z = np.zeros(3)
            state = (p0.pos.y0, z, z, p0.quat.Q0, z, z)
        self.done = False
        self._acc[:] = 0.0
        self._acc_l = [0.0] * 6
        self._c_hold = (0.0,) * 6
        self._start(int(primitive), *state)

    def _start(self, primitive: int, y0, dy0, ddy0, Q0, w0, dw0) -> None:
        prim = self.skill.primitives[primitive - 1]
        tau, dt = prim.tau, self.dt
        y0 = np.asarray(y0, dtype=np.float64)
        Q0 = np.asarray(Q0, dtype=np.float64)
        Q0 = Q0 / np.linalg.norm(Q0)
        g0 = prim.pos.initial_goal(y0, tau, np.asarray(dy0, dtype=np.float64),
                                   np.asarray(ddy0, dtype=np.float64))
        Qg0 = prim.quat.initial_goal(Q0, tau, np.asarray(w0, dtype=np.float64),
                                     np.asarray(dw0, dtype=np.float64))
        n = prim.n_steps
        g = goal_trajectory(g0, prim.pos.goal, n + 1, dt, tau, prim.pos.alpha_g)
        qg = quat_goal_trajectory(Qg0, prim.quat.goal, n + 1, dt, tau, prim.quat.alpha_g)
        fp, fq = self._forcing[primitive - 1]
        self._g, self._qg, self._fp, self._fq = g.tolist(), qg.tolist(), fp.tolist(), fq.tolist()
        if self.compiled:
            self._tab = np.ascontiguousarray(np.concatenate([g, fp, qg, fq], axis=1))
        # Gains premultiplied by 1/tau^2 (the core divides the sum by tau^2).
        self._pos_gains = pos_gains_py(prim.pos.alpha, prim.pos.beta, tau)
        self._rot_gains = quat_gains_py(prim.quat.alpha, prim.quat.beta, tau)
        self._gains = np.array(self._pos_gains + self._rot_gains)
        self.primitive = primitive
        self.n_steps = n
        self.k = 0
        self._y = [float(v) for v in y0]
        self._v = [float(v) for v in dy0]
        self._q = [float(v) for v in Q0]
        self._w = [float(v) for v in w0]
        self._s[:] = self._y + self._q + self._v + self._w

    def _lists(self) -> tuple[list[float], list[float], list[float], list[float]]:
        """Current ``y, dy, Q, omega`` as lists (from the kernel's array if compiled)."""
        if self.compiled:
            s = self._s.tolist()
            return s[0:3], s[7:10], s[3:7], s[10:13]
        return self._y, self._v, self._q, self._w

    @property
    def acc_pos(self) -> tuple[float, float, float]:
        a = self._acc.tolist() if self.compiled else self._acc_l
        return (a[0], a[1], a[2])

    @property
    def acc_rot(self) -> tuple[float, float, float]:
        a = self._acc.tolist() if self.compiled else self._acc_l
        return (a[3], a[4], a[5])

    def pose(self) -> tuple[float, float, float, float, float, float, float]:
        """Desired pose at the current step ``(x, y, z, qw, qx, qy, qz)`` [m]."""
        if self.compiled:
            s = self._s[:7].tolist()
            return (s[0], s[1], s[2], s[3], s[4], s[5], s[6])
        y, q = self._y, self._q
        return (y[0], y[1], y[2], q[0], q[1], q[2], q[3])

    def pose_view(self) -> np.ndarray:
        """:meth:`pose` as a (7,) float64 array: a read-only view of the compiled state (no
        copy; the next :meth:`step` changes it), or a new array on the Python path."""
        if self.compiled:
            view = self._s[:7]
            view.flags.writeable = False
            return view
        return np.array(self.pose())

    def pose_array(self) -> np.ndarray:
        """:meth:`pose` as a new (7,) float64 array."""
        return np.array(self.pose())

    def state(self) -> tuple[np.ndarray, ...]:
        """``(y, dy, Q, omega)`` at the current step (new arrays)."""
        return tuple(np.array(x) for x in self._lists())

    def phase(self) -> tuple[float, float]:
        """Phase ``(p, u)`` at the current step (exact closed form)."""
        prim = self.skill.primitives[self.primitive - 1]
        p, u = prim.canonical.phase(self.k * self.dt, prim.tau)
        return float(p), float(u)

    def goal_offset(self) -> np.ndarray:
        """Rotation vector ``2 log(Qg o QG^*)`` [rad] of the evolving goal from the steady one."""
        qg = self._qg[min(self.k, self.n_steps)]
        QG = self.skill.primitives[self.primitive - 1].quat.goal
        return 2.0 * quat_log(quat_mul(np.array(qg), quat_conj(QG)))

    def step(self, c0: float = 0.0, c1: float = 0.0, c2: float = 0.0, c3: float = 0.0,
             c4: float = 0.0, c5: float = 0.0) -> None:
        """Advance one control step with coupling ``C`` (position [m] x3, rotation [rad] x3).

        At the end of a primitive (``k == N``) the next one starts from the reached
        state; after primitive 3, :attr:`done` is set and further calls raise.
        """
        if self.done:
            raise RuntimeError("the skill is complete; call reset()")
        k = self.k
        dt = self.dt
        if self.compiled:
            assert _kernel.advance is not None  # compiled implies numba is present
            _kernel.advance(self._s, self._acc, self._tab, k, self._gains, c0, c1, c2, c3, c4,
                            c5, dt)
        else:
            self._advance_python(k, dt, c0, c1, c2, c3, c4, c5)
        self._c_hold = (c0, c1, c2, c3, c4, c5)
        self.k = k + 1
        if self.k == self.n_steps:
            if self.primitive == N_PRIMITIVES:
                self.done = True
            else:
                self._hand_over()

    def _advance_python(self, k: int, dt: float, c0: float, c1: float, c2: float, c3: float,
                        c4: float, c5: float) -> None:
        """One step in Python floats: the same arithmetic as :func:`_kernel.advance`."""
        # ---- position: explicit Euler, one call per dimension
        y0, y1, y2 = self._y
        v0, v1, v2 = self._v
        g = self._g[k]
        f = self._fp[k]
        kab, kat, it2 = self._pos_gains
        y0, v0, a0 = pos_step_py(y0, v0, g[0], f[0] + c0, kab, kat, it2, dt)
        y1, v1, a1 = pos_step_py(y1, v1, g[1], f[1] + c1, kab, kat, it2, dt)
        y2, v2, a2 = pos_step_py(y2, v2, g[2], f[2] + c2, kab, kat, it2, dt)
        self._y = [y0, y1, y2]
        self._v = [v0, v1, v2]
        # ---- orientation: eq. OriDMPTransformationSystem + eq. QuatIntegration
        qw, qx, qy, qz = self._q
        wx, wy, wz = self._w
        gw, gx, gy, gz = self._qg[k]
        f = self._fq[k]
        kab2, kat, it2 = self._rot_gains
        nqw, nqx, nqy, nqz, nwx, nwy, nwz, ax, ay, az = quat_step_py(
            qw, qx, qy, qz, wx, wy, wz, gw, gx, gy, gz, f[0] + c3, f[1] + c4, f[2] + c5,
            kab2, kat, it2, dt)
        self._q = [nqw, nqx, nqy, nqz]
        self._w = [nwx, nwy, nwz]
        self._acc_l = [a0, a1, a2, ax, ay, az]

    def _accelerations(self) -> tuple[list[float], list[float]]:
        """Accelerations at the current step under the held coupling (no state change)."""
        k = self.k
        c = self._c_hold
        y, v, q, w = self._lists()
        g, f = self._g[k], self._fp[k]
        kab, kat, it2 = self._pos_gains
        ap = [pos_step_py(y[i], v[i], g[i], f[i] + c[i], kab, kat, it2, self.dt)[2]
              for i in range(3)]
        # The orientation part evaluates the transformation system in numpy, not through
        # quat_step: the hand-over acceleration seeds the next primitive's goal, and the
        # closed-loop numbers are pinned to this arithmetic.
        qa = np.array(q)
        qg = np.array(self._qg[k])
        e = 2.0 * quat_log(quat_mul(qg, quat_conj(qa)))
        prim = self.skill.primitives[self.primitive - 1]
        aq, bq, tau = prim.quat.alpha, prim.quat.beta, prim.tau
        f = self._fq[k]
        ar = [(aq * (bq * e[i] - tau * w[i]) + f[i] + c[3 + i]) / (tau * tau)
              for i in range(3)]
        return ap, ar

    def _hand_over(self) -> None:
        ap, ar = self._accelerations()
        y, v, q, w = self._lists()
        self._start(self.primitive + 1, y, v, ap, q, w, ar)
