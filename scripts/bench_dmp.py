#!/usr/bin/env python
"""Benchmark the asm_envs DMP core against movement-primitives' CartesianDMP.

Fits and rolls out a position (3-D) + quaternion DMP on one synthetic
1001-sample demo, with ours and with ``movement_primitives.dmp.CartesianDMP``
in the same run, and a 256-trajectory batched rollout (own starts, goals, tau
and coupling terms) against movement-primitives rolling out trajectories one
by one (a subset is timed and scaled per trajectory). Medians over repeats.

Writes DIR/results.json (atomically) and DIR/bench_dmp.png if matplotlib is
available; prints a table.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from asm_envs.atomic import atomic_path, atomic_write_json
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

RESULTS_VERSION = 1


def synthetic_demo(n: int = 1001, dt: float = 0.001) -> tuple[np.ndarray, np.ndarray, float]:
    """A rest-to-rest 3-D position + orientation demo with a via-point bump."""
    s = np.linspace(0.0, 1.0, n)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    bump = (s * (1 - s)) ** 3 * 64
    y = np.stack([0.05 * mj, 0.065 * mj + 0.01 * bump, -0.087 * mj], axis=1)
    rv = np.radians([5.0, -3.0, 2.0]) * mj[:, None]
    rv[:, 1] += np.radians(2.0) * bump
    q = quat_mul(quat_from_rotvec(rv), np.array([0.0, 1.0, 0.0, 0.0]))
    return y, q, dt


def median_time(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)




def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description="Time fit / rollout / batched rollout of asm_envs' position+quaternion "
                    "DMP against movement-primitives' CartesianDMP on the same demo.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("runs/bench_dmp"),
                    help="output directory for results.json and bench_dmp.png")
    ap.add_argument("--repeats", type=int, default=30, help="repeats for our fit/rollout")
    ap.add_argument("--mp-repeats", type=int, default=5,
                    help="repeats for movement-primitives' fit/rollout")
    ap.add_argument("--batch", type=int, default=256, help="trajectories in the batch")
    ap.add_argument("--batch-repeats", type=int, default=5, help="repeats of the batch")
    ap.add_argument("--mp-subset", type=int, default=16,
                    help="trajectories movement-primitives rolls out one by one (scaled)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    for name in ("repeats", "mp_repeats", "batch", "batch_repeats", "mp_subset"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    args.out.mkdir(parents=True, exist_ok=True)

    y, q, dt = synthetic_demo()
    n = y.shape[0]
    t = np.arange(n) * dt

    # ---------------------------------------------------------------- ours
    def ours_fit():
        return DMP(3).fit(y, dt), QuaternionDMP().fit(q, dt)

    pos, rot = ours_fit()

    def ours_rollout():
        return pos.rollout(n, dt), rot.rollout(n, dt)

    ours_rollout()  # warm-up (compiles the optional numba kernels once)
    fit_ours = median_time(ours_fit, args.repeats)
    roll_ours = median_time(ours_rollout, args.repeats)
    rp, rq = ours_rollout()
    err_pos_ours = float(np.sqrt(np.mean((rp.y - y) ** 2)))
    err_rot_ours = float(np.degrees(quat_angle(rq.Q, q)).max())

    # ---------------------------------------------------------- batched
    rng = np.random.default_rng(args.seed)
    B = args.batch
    taus = rng.uniform(0.9, 1.1, B)  # all distinct: the expensive case
    starts = y[0] + rng.normal(size=(B, 3)) * 0.005
    goals = y[-1] + rng.normal(size=(B, 3)) * 0.01
    qstarts = quat_mul(quat_from_rotvec(rng.normal(size=(B, 3)) * 0.02), q[0])
    qgoals = quat_mul(quat_from_rotvec(rng.normal(size=(B, 3)) * 0.05), q[-1])
    Cp = rng.normal(size=(B, n, 3)) * 0.01
    Cq = rng.normal(size=(B, n, 3)) * 0.01

    def ours_batch():
        p_, u_, f_ = batch_forcing([pos, rot], taus, n, dt)  # one basis pass for both
        a = rollout_batch(pos, n, dt, starts=starts, goals=goals, tau=taus, coupling=Cp,
                          phase_forcing=(p_, u_, f_[..., :3]))
        b = rollout_batch(rot, n, dt, starts=qstarts, goals=qgoals, tau=taus, coupling=Cq,
                          phase_forcing=(p_, u_, f_[..., 3:]))
        return a, b

    ours_batch()  # warm-up
    batch_ours = median_time(ours_batch, args.batch_repeats)
    # check the batch against single rollouts (a few) so the timing is of correct work
    ba, bb = ours_batch()
    batch_max_dev = 0.0
    for i in range(min(3, B)):
        r1 = pos.rollout(n, dt, y0=starts[i], goal=goals[i], tau=taus[i], coupling=Cp[i])
        r2 = rot.rollout(n, dt, Q0=qstarts[i], goal=qgoals[i], tau=taus[i], coupling=Cq[i])
        batch_max_dev = max(batch_max_dev, float(np.abs(ba.y[i] - r1.y).max()),
                            float(np.abs(bb.Q[i] - r2.Q).max()))

    # shared-tau variant (e.g. vectorised envs running the same primitive)
    taus_shared = np.full(B, 1.0)

    def ours_batch_shared():
        a = rollout_batch(pos, n, dt, starts=starts, goals=goals, tau=taus_shared, coupling=Cp)
        b = rollout_batch(rot, n, dt, starts=qstarts, goals=qgoals, tau=taus_shared,
                          coupling=Cq)
        return a, b

    ours_batch_shared()
    batch_ours_shared = median_time(ours_batch_shared, args.batch_repeats)

    # the same with the optional numba kernels disabled (pure numpy/Python)
    accel = _accel.enabled()
    fallback: dict = {}
    if accel:
        os.environ["ASM_ENVS_DMP_NUMBA"] = "0"
        try:
            fallback = {
                "ours_rollout": median_time(ours_rollout, args.repeats),
                "ours_batch_total": median_time(ours_batch, args.batch_repeats),
            }
        finally:
            os.environ.pop("ASM_ENVS_DMP_NUMBA", None)

    # ------------------------------------------------- movement-primitives
    mp_info: dict = {}
    try:
        import movement_primitives
        from movement_primitives.dmp import CartesianDMP
    except ImportError as exc:  # pragma: no cover - depends on the environment
        print(f"movement-primitives unavailable ({exc}); install asm-envs[bench] and "
              "pytransform3d", file=sys.stderr)
        return 2
    Y = np.concatenate([y, q], axis=1)  # pytransform3d quaternions are w-first too

    def mp_make():
        return CartesianDMP(execution_time=(n - 1) * dt, dt=dt, n_weights_per_dim=25,
                            int_dt=dt)

    def mp_fit():
        d = mp_make()
        d.imitate(t, Y)
        return d

    mpd = mp_fit()
    fit_mp = median_time(mp_fit, args.mp_repeats)
    roll_mp = median_time(lambda: mpd.open_loop(), args.mp_repeats)
    _, Ymp = mpd.open_loop()
    m = min(len(Ymp), n)
    err_pos_mp = float(np.sqrt(np.mean((Ymp[:m, :3] - y[:m]) ** 2)))
    err_rot_mp = float(np.degrees(quat_angle(Ymp[:m, 3:], q[:m])).max())

    k = min(args.mp_subset, B)

    def mp_batch_subset():
        for i in range(k):
            d = mpd
            d.execution_time_ = float(taus[i])
            d.configure(start_y=np.concatenate([starts[i], qstarts[i]]),
                        goal_y=np.concatenate([goals[i], qgoals[i]]))
            d.open_loop(run_t=(n - 1) * dt)

    mp_subset_time = median_time(mp_batch_subset, max(1, args.mp_repeats // 2))
    mp_per_traj = mp_subset_time / k
    ours_per_traj = batch_ours / B
    if fallback:
        fallback["rollout_speedup"] = roll_mp / fallback["ours_rollout"]
        fallback["batch_speedup"] = mp_per_traj / (fallback["ours_batch_total"] / B)
    mp_info = {"version": movement_primitives.__version__,
               "open_loop_step_function": "default (rk4-cython if compiled)"}

    res = {
        "version": RESULTS_VERSION,
        "fit_speedup": fit_mp / fit_ours,
        "rollout_speedup": roll_mp / roll_ours,
        "batch_speedup": mp_per_traj / ours_per_traj,
        "batch_speedup_shared_tau": mp_per_traj / (batch_ours_shared / B),
        "median_s": {
            "ours_fit": fit_ours, "ours_rollout": roll_ours,
            "ours_batch_total": batch_ours, "ours_batch_per_traj": ours_per_traj,
            "ours_batch_shared_tau_total": batch_ours_shared,
            "mp_fit": fit_mp, "mp_rollout": roll_mp,
            "mp_subset_total": mp_subset_time, "mp_per_traj": mp_per_traj,
        },
        "numba_kernels": accel,
        "numpy_fallback": fallback or "not measured (numba not installed: results above "
                                      "are the fallback)",
        "accuracy": {
            "ours_pos_rmse_m": err_pos_ours, "ours_rot_max_err_deg": err_rot_ours,
            "mp_pos_rmse_m": err_pos_mp, "mp_rot_max_err_deg": err_rot_mp,
            "batch_vs_single_max_abs_dev": batch_max_dev,
        },
        "setup": {
            "demo_samples": n, "dt_s": dt, "n_basis": 25, "dims": "3-D position + quaternion",
            "repeats": args.repeats, "mp_repeats": args.mp_repeats,
            "batch": B, "batch_repeats": args.batch_repeats,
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
    atomic_write_json(args.out / "results.json", res)

    rows = [
        ("fit (pos+quat, 1001 samples)", fit_ours, fit_mp),
        ("rollout (pos+quat, 1001 steps)", roll_ours, roll_mp),
        ("batch per trajectory (distinct tau)", ours_per_traj, mp_per_traj),
        ("batch per trajectory (shared tau)", batch_ours_shared / B, mp_per_traj),
    ]
    print(f"{'operation':40s} {'ours [ms]':>11s} {'mp [ms]':>11s} {'speedup':>9s}")
    for name, a, b in rows:
        print(f"{name:40s} {a * 1e3:11.4f} {b * 1e3:11.3f} {b / a:8.1f}x")
    print(f"optional numba kernels: {'on' if accel else 'off (not installed)'}")
    if fallback:
        print(f"numpy fallback: rollout {fallback['rollout_speedup']:.1f}x, "
              f"batch {fallback['batch_speedup']:.1f}x")
    print(f"accuracy: ours pos RMSE {err_pos_ours * 1e3:.4f} mm, rot max {err_rot_ours:.4f} "
          f"deg; mp pos RMSE {err_pos_mp * 1e3:.4f} mm, rot max {err_rot_mp:.4f} deg")
    print(f"wrote {args.out / 'results.json'}")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return 0
    fig, ax = plt.subplots(figsize=(7, 3.5))
    names = ["fit", "rollout", "batch/traj\n(distinct tau)", "batch/traj\n(shared tau)"]
    sp = [b / a for _, a, b in rows]
    ax.bar(names, sp, color=["C0", "C1", "C2", "C3"])
    for x, v in enumerate(sp):
        ax.text(x, v, f"{v:.0f}x", ha="center", va="bottom")
    ax.set_yscale("log")
    ax.set_ylim(bottom=1.0)  # bars start at parity (1x)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylabel("speedup vs movement-primitives")
    ax.set_title("asm_envs.dmp vs movement_primitives CartesianDMP")
    fig.tight_layout()
    with atomic_path(args.out / "bench_dmp.png", suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
