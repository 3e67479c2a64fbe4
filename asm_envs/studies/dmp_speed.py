"""Time asm_envs' position + quaternion DMP against movement-primitives' CartesianDMP.

One synthetic 1001-sample demo is fitted and rolled out by a position (3-D) and a
quaternion DMP, ours and ``movement_primitives.dmp.CartesianDMP``, in the same run; then a
256-trajectory batched rollout (own starts, goals, tau and coupling terms) against
movement-primitives rolling out trajectories one by one (a subset is timed and scaled per
trajectory). Medians over repeats.

``asm-envs bench dmp`` calls :func:`bench_dmp`, prints :func:`format_dmp_table` and draws
:func:`asm_envs.studies.speed_figures.plot_dmp_speedups`.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_write_json
from asm_envs.constants import NUMBA_SWITCH_ENV
from asm_envs.dmp import (
    DMP,
    QuaternionDMP,
    _accel,
    batch_forcing,
    quat_angle,
    quat_from_rotvec,
    quat_mul,
    rollout_batch,
)

__all__ = ["RESULTS_VERSION", "BatchProblem", "MPTiming", "OursTiming", "bench_dmp",
           "dmp_speed_results", "format_dmp_table", "median_time", "speedup_rows",
           "synthetic_demo", "time_movement_primitives", "time_ours"]

RESULTS_VERSION = 1
#: Basis functions per dimension, ours and movement-primitives' alike.
N_BASIS = 25
#: What ``asm-envs bench dmp`` needs for its comparison rows.
MP_MISSING_HINT = "install asm-envs[bench] and pytransform3d"


def synthetic_demo(n: int = 1001, dt: float = 0.001) -> tuple[np.ndarray, np.ndarray, float]:
    """A rest-to-rest 3-D position + orientation demo with a via-point bump.

    Parameters
    ----------
    n : int
        Samples.
    dt : float
        Sample period [s].

    Returns
    -------
    (ndarray, ndarray, float)
        Positions (n, 3) [m], unit quaternions (n, 4) (w first) and ``dt`` [s].
    """
    s = np.linspace(0.0, 1.0, n)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    bump = (s * (1 - s)) ** 3 * 64
    y = np.stack([0.05 * mj, 0.065 * mj + 0.01 * bump, -0.087 * mj], axis=1)
    rv = np.radians([5.0, -3.0, 2.0]) * mj[:, None]
    rv[:, 1] += np.radians(2.0) * bump
    q = quat_mul(quat_from_rotvec(rv), np.array([0.0, 1.0, 0.0, 0.0]))
    return y, q, dt


def median_time(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``repeats`` calls of ``fn`` [s]."""
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


@dataclass(frozen=True)
class BatchProblem:
    """The batched rollouts' per-trajectory inputs (B trajectories of T steps).

    Attributes
    ----------
    taus : ndarray
        (B,) durations [s], all distinct (the expensive case).
    starts, goals : ndarray
        (B, 3) position starts and goals [m].
    qstarts, qgoals : ndarray
        (B, 4) quaternion starts and goals.
    Cp, Cq : ndarray
        (B, T, 3) coupling terms of the position and the quaternion DMP.
    """

    taus: np.ndarray
    starts: np.ndarray
    goals: np.ndarray
    qstarts: np.ndarray
    qgoals: np.ndarray
    Cp: np.ndarray
    Cq: np.ndarray

    @classmethod
    def draw(cls, y: np.ndarray, q: np.ndarray, batch: int, seed: int) -> BatchProblem:
        """Random starts, goals, taus and couplings around the demo ``(y, q)``."""
        n = y.shape[0]
        rng = np.random.default_rng(seed)
        taus = rng.uniform(0.9, 1.1, batch)  # all distinct: the expensive case
        starts = y[0] + rng.normal(size=(batch, 3)) * 0.005
        goals = y[-1] + rng.normal(size=(batch, 3)) * 0.01
        qstarts = quat_mul(quat_from_rotvec(rng.normal(size=(batch, 3)) * 0.02), q[0])
        qgoals = quat_mul(quat_from_rotvec(rng.normal(size=(batch, 3)) * 0.05), q[-1])
        Cp = rng.normal(size=(batch, n, 3)) * 0.01
        Cq = rng.normal(size=(batch, n, 3)) * 0.01
        return cls(taus, starts, goals, qstarts, qgoals, Cp, Cq)

    @property
    def size(self) -> int:
        """B, the number of trajectories."""
        return int(self.taus.shape[0])


@dataclass(frozen=True)
class OursTiming:
    """Our DMPs' median times [s] and accuracy on the demo and the batch.

    Attributes
    ----------
    fit, rollout : float
        Fit and single rollout of both DMPs [s].
    batch_total, batch_shared_total : float
        The whole batch, distinct and shared tau [s].
    pos_rmse_m, rot_max_err_deg : float
        Reproduction error of the demo [m], [deg].
    batch_max_dev : float
        Largest absolute deviation of the first 3 batched rollouts from single ones.
    numba_kernels : bool
        Whether the optional numba kernels ran.
    fallback : dict
        ``ours_rollout`` and ``ours_batch_total`` [s] with the kernels off (empty when
        numba is not installed: then the times above are the fallback's).
    """

    fit: float
    rollout: float
    batch_total: float
    batch_shared_total: float
    pos_rmse_m: float
    rot_max_err_deg: float
    batch_max_dev: float
    numba_kernels: bool
    fallback: dict[str, float] = field(default_factory=dict)


def time_ours(y: np.ndarray, q: np.ndarray, dt: float, problem: BatchProblem, *,
              repeats: int, batch_repeats: int) -> OursTiming:
    """Time fit, rollout and batched rollouts of our DMPs (after a warm-up each).

    Parameters
    ----------
    y, q, dt
        The demo (:func:`synthetic_demo`).
    problem : BatchProblem
        The batch's inputs.
    repeats, batch_repeats : int
        Repeats of the fit/rollout and of the batch.
    """
    n = y.shape[0]

    def ours_fit():
        return DMP(3).fit(y, dt), QuaternionDMP().fit(q, dt)

    pos, rot = ours_fit()

    def ours_rollout():
        return pos.rollout(n, dt), rot.rollout(n, dt)

    ours_rollout()  # warm-up (compiles the optional numba kernels once)
    fit_ours = median_time(ours_fit, repeats)
    roll_ours = median_time(ours_rollout, repeats)
    rp, rq = ours_rollout()
    err_pos = float(np.sqrt(np.mean((rp.y - y) ** 2)))
    err_rot = float(np.degrees(quat_angle(rq.Q, q)).max())

    p = problem
    B = p.size

    def ours_batch():
        p_, u_, f_ = batch_forcing([pos, rot], p.taus, n, dt)  # one basis pass for both
        a = rollout_batch(pos, n, dt, starts=p.starts, goals=p.goals, tau=p.taus,
                          coupling=p.Cp, phase_forcing=(p_, u_, f_[..., :3]))
        b = rollout_batch(rot, n, dt, starts=p.qstarts, goals=p.qgoals, tau=p.taus,
                          coupling=p.Cq, phase_forcing=(p_, u_, f_[..., 3:]))
        return a, b

    ours_batch()  # warm-up
    batch_ours = median_time(ours_batch, batch_repeats)
    # check the batch against single rollouts (a few) so the timing is of correct work
    ba, bb = ours_batch()
    batch_max_dev = 0.0
    for i in range(min(3, B)):
        r1 = pos.rollout(n, dt, y0=p.starts[i], goal=p.goals[i], tau=p.taus[i],
                         coupling=p.Cp[i])
        r2 = rot.rollout(n, dt, Q0=p.qstarts[i], goal=p.qgoals[i], tau=p.taus[i],
                         coupling=p.Cq[i])
        batch_max_dev = max(batch_max_dev, float(np.abs(ba.y[i] - r1.y).max()),
                            float(np.abs(bb.Q[i] - r2.Q).max()))

    # shared-tau variant (e.g. vectorised envs running the same primitive)
    taus_shared = np.full(B, 1.0)

    def ours_batch_shared():
        a = rollout_batch(pos, n, dt, starts=p.starts, goals=p.goals, tau=taus_shared,
                          coupling=p.Cp)
        b = rollout_batch(rot, n, dt, starts=p.qstarts, goals=p.qgoals, tau=taus_shared,
                          coupling=p.Cq)
        return a, b

    ours_batch_shared()
    batch_ours_shared = median_time(ours_batch_shared, batch_repeats)

    # the same with the optional numba kernels disabled (pure numpy/Python)
    accel = _accel.enabled()
    fallback: dict[str, float] = {}
    if accel:
        os.environ[NUMBA_SWITCH_ENV] = "0"
        try:
            fallback = {
                "ours_rollout": median_time(ours_rollout, repeats),
                "ours_batch_total": median_time(ours_batch, batch_repeats),
            }
        finally:
            os.environ.pop(NUMBA_SWITCH_ENV, None)
    return OursTiming(fit_ours, roll_ours, batch_ours, batch_ours_shared, err_pos, err_rot,
                      batch_max_dev, accel, fallback)


@dataclass(frozen=True)
class MPTiming:
    """movement-primitives' median times [s] and accuracy on the same demo and batch.

    Attributes
    ----------
    fit, rollout : float
        Fit and open-loop rollout of its CartesianDMP [s].
    subset_total : float
        ``subset`` trajectories rolled out one by one [s].
    subset : int
        How many of the batch it rolled out.
    pos_rmse_m, rot_max_err_deg : float
        Reproduction error of the demo [m], [deg].
    version : str
        ``movement_primitives.__version__``.
    """

    fit: float
    rollout: float
    subset_total: float
    subset: int
    pos_rmse_m: float
    rot_max_err_deg: float
    version: str

    @property
    def per_traj(self) -> float:
        """Time per trajectory of the one-by-one rollouts [s]."""
        return self.subset_total / self.subset


def _import_movement_primitives() -> Any:
    try:
        import movement_primitives
        from movement_primitives.dmp import CartesianDMP  # noqa: F401
    except ImportError as exc:
        raise ImportError(f"movement-primitives unavailable ({exc}); "
                          f"{MP_MISSING_HINT}") from exc
    return movement_primitives


def time_movement_primitives(y: np.ndarray, q: np.ndarray, dt: float,
                             problem: BatchProblem, *, repeats: int,
                             subset: int) -> MPTiming:
    """Time movement-primitives' CartesianDMP on the demo and on ``subset`` trajectories.

    Parameters
    ----------
    y, q, dt
        The demo (:func:`synthetic_demo`).
    problem : BatchProblem
        The batch (its first ``subset`` trajectories are rolled out, own start, goal, tau;
        no coupling, which favours movement-primitives).
    repeats : int
        Repeats of the fit and the rollout (half as many, at least 1, of the subset).
    subset : int
        Trajectories rolled out one by one (at most the batch's size).

    Raises
    ------
    ImportError
        movement-primitives is not installed (the ``bench`` extra).
    """
    movement_primitives = _import_movement_primitives()
    from movement_primitives.dmp import CartesianDMP

    n = y.shape[0]
    t = np.arange(n) * dt
    Y = np.concatenate([y, q], axis=1)  # pytransform3d quaternions are w-first too

    def mp_make():
        return CartesianDMP(execution_time=(n - 1) * dt, dt=dt, n_weights_per_dim=N_BASIS,
                            int_dt=dt)

    def mp_fit():
        d = mp_make()
        d.imitate(t, Y)
        return d

    mpd = mp_fit()
    fit_mp = median_time(mp_fit, repeats)
    roll_mp = median_time(lambda: mpd.open_loop(), repeats)
    _, Ymp = mpd.open_loop()
    m = min(len(Ymp), n)
    err_pos = float(np.sqrt(np.mean((Ymp[:m, :3] - y[:m]) ** 2)))
    err_rot = float(np.degrees(quat_angle(Ymp[:m, 3:], q[:m])).max())

    p = problem
    k = min(subset, p.size)

    def mp_batch_subset():
        for i in range(k):
            d = mpd
            d.execution_time_ = float(p.taus[i])
            d.configure(start_y=np.concatenate([p.starts[i], p.qstarts[i]]),
                        goal_y=np.concatenate([p.goals[i], p.qgoals[i]]))
            d.open_loop(run_t=(n - 1) * dt)

    subset_time = median_time(mp_batch_subset, max(1, repeats // 2))
    return MPTiming(fit_mp, roll_mp, subset_time, k, err_pos, err_rot,
                    movement_primitives.__version__)


def dmp_speed_results(ours: OursTiming, mp: MPTiming, *, n: int, dt: float, repeats: int,
                      mp_repeats: int, batch: int, batch_repeats: int) -> dict[str, Any]:
    """The results document: speed-ups (movement-primitives' time / ours), medians, setup.

    Parameters
    ----------
    ours, mp
        The two timings.
    n, dt
        Demo samples and sample period [s].
    repeats, mp_repeats, batch, batch_repeats
        The budget they ran with.
    """
    B = batch
    ours_per_traj = ours.batch_total / B
    fallback: dict[str, float] = dict(ours.fallback)
    if fallback:
        fallback["rollout_speedup"] = mp.rollout / fallback["ours_rollout"]
        fallback["batch_speedup"] = mp.per_traj / (fallback["ours_batch_total"] / B)
    k = mp.subset
    mp_info = {"version": mp.version,
               "open_loop_step_function": "default (rk4-cython if compiled)"}
    return {
        "version": RESULTS_VERSION,
        "fit_speedup": mp.fit / ours.fit,
        "rollout_speedup": mp.rollout / ours.rollout,
        "batch_speedup": mp.per_traj / ours_per_traj,
        "batch_speedup_shared_tau": mp.per_traj / (ours.batch_shared_total / B),
        "median_s": {
            "ours_fit": ours.fit, "ours_rollout": ours.rollout,
            "ours_batch_total": ours.batch_total, "ours_batch_per_traj": ours_per_traj,
            "ours_batch_shared_tau_total": ours.batch_shared_total,
            "mp_fit": mp.fit, "mp_rollout": mp.rollout,
            "mp_subset_total": mp.subset_total, "mp_per_traj": mp.per_traj,
        },
        "numba_kernels": ours.numba_kernels,
        "numpy_fallback": fallback or "not measured (numba not installed: results above "
                                      "are the fallback)",
        "accuracy": {
            "ours_pos_rmse_m": ours.pos_rmse_m, "ours_rot_max_err_deg": ours.rot_max_err_deg,
            "mp_pos_rmse_m": mp.pos_rmse_m, "mp_rot_max_err_deg": mp.rot_max_err_deg,
            "batch_vs_single_max_abs_dev": ours.batch_max_dev,
        },
        "setup": {
            "demo_samples": n, "dt_s": dt, "n_basis": N_BASIS,
            "dims": "3-D position + quaternion",
            "repeats": repeats, "mp_repeats": mp_repeats,
            "batch": B, "batch_repeats": batch_repeats,
            "batch_taus": "distinct per trajectory, U(0.9, 1.1) s",
            "batch_coupling": "ours: per-trajectory (B, T, 3) coupling arrays for position "
                              "and orientation; movement-primitives: none (favours it)",
            "mp_subset": k,
            "mp_batch_note": f"movement-primitives rolled out {k} of the {B} trajectories "
                             "one by one (own start, goal, tau); per-trajectory time scaled "
                             "from that subset",
            "movement_primitives": mp_info,
            "python": platform.python_version(), "numpy": np.__version__,
            "machine": platform.machine(), "cpus": os.cpu_count(),
        },
    }


def bench_dmp(out: str | os.PathLike[str], *, repeats: int = 30, mp_repeats: int = 5,
              batch: int = 256, batch_repeats: int = 5, mp_subset: int = 16,
              seed: int = 0) -> dict[str, Any]:
    """Time ours against movement-primitives and write ``out/results.json`` atomically.

    Parameters
    ----------
    out : path-like
        Output directory (created).
    repeats, mp_repeats : int
        Repeats of our and of movement-primitives' fit/rollout, >= 1.
    batch, batch_repeats : int
        Trajectories in the batch and its repeats, >= 1.
    mp_subset : int
        Trajectories movement-primitives rolls out one by one (scaled), >= 1.
    seed : int
        Seed of the batch's starts, goals, taus and couplings.

    Returns
    -------
    dict
        :func:`dmp_speed_results`.

    Raises
    ------
    ImportError
        movement-primitives is not installed (checked before any timing).
    """
    _import_movement_primitives()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    y, q, dt = synthetic_demo()
    problem = BatchProblem.draw(y, q, batch, seed)
    ours = time_ours(y, q, dt, problem, repeats=repeats, batch_repeats=batch_repeats)
    mp = time_movement_primitives(y, q, dt, problem, repeats=mp_repeats, subset=mp_subset)
    res = dmp_speed_results(ours, mp, n=y.shape[0], dt=dt, repeats=repeats,
                            mp_repeats=mp_repeats, batch=batch, batch_repeats=batch_repeats)
    atomic_write_json(out / "results.json", res)
    return res


def speedup_rows(res: dict[str, Any]) -> list[tuple[str, float, float]]:
    """(operation, ours [s], movement-primitives [s]) of a :func:`dmp_speed_results`."""
    ms, B = res["median_s"], res["setup"]["batch"]
    return [
        ("fit (pos+quat, 1001 samples)", ms["ours_fit"], ms["mp_fit"]),
        ("rollout (pos+quat, 1001 steps)", ms["ours_rollout"], ms["mp_rollout"]),
        ("batch per trajectory (distinct tau)", ms["ours_batch_per_traj"], ms["mp_per_traj"]),
        ("batch per trajectory (shared tau)", ms["ours_batch_shared_tau_total"] / B,
         ms["mp_per_traj"]),
    ]


def format_dmp_table(res: dict[str, Any]) -> str:
    """The speed table, the kernels' state, the fallback's speed-ups and the accuracy."""
    lines = [f"{'operation':40s} {'ours [ms]':>11s} {'mp [ms]':>11s} {'speedup':>9s}"]
    for name, a, b in speedup_rows(res):
        lines.append(f"{name:40s} {a * 1e3:11.4f} {b * 1e3:11.3f} {b / a:8.1f}x")
    accel, fallback = res["numba_kernels"], res["numpy_fallback"]
    lines.append(f"optional numba kernels: {'on' if accel else 'off (not installed)'}")
    if isinstance(fallback, dict):
        lines.append(f"numpy fallback: rollout {fallback['rollout_speedup']:.1f}x, "
                     f"batch {fallback['batch_speedup']:.1f}x")
    acc = res["accuracy"]
    lines.append(f"accuracy: ours pos RMSE {acc['ours_pos_rmse_m'] * 1e3:.4f} mm, rot max "
                 f"{acc['ours_rot_max_err_deg']:.4f} deg; mp pos RMSE "
                 f"{acc['mp_pos_rmse_m'] * 1e3:.4f} mm, rot max "
                 f"{acc['mp_rot_max_err_deg']:.4f} deg")
    return "\n".join(lines)
