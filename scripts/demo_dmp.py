#!/usr/bin/env python
"""Fit position + quaternion DMPs to a synthetic scraping-like demo and report errors.

The demo: the hand goes down 87 mm, then strokes 65 mm along y, while the
tool rotates by a few degrees. The script fits one position DMP (3-D) and one
quaternion DMP to the whole motion, rolls them out, and prints the
reproduction errors (position RMSE in mm, orientation error in deg, goal
error). Writes DIR/results.json (atomically) and DIR/demo_dmp.png.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from asm_envs.atomic import atomic_path, atomic_write_json
from asm_envs.dmp import (
    DMP,
    QuaternionDMP,
    quat_angle,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_to_rotvec,
)

RESULTS_VERSION = 1


def scraping_demo(dt: float = 1 / 300, duration: float = 6.0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (T, 3) in m and quaternions (T, 4): down 87 mm, then 65 mm along y."""
    t = np.arange(int(round(duration / dt)) + 1) * dt

    def mj(t0: float, t1: float) -> np.ndarray:
        s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        return 10 * s**3 - 15 * s**4 + 6 * s**5

    down = mj(0.2, 2.6)
    stroke = mj(2.8, 5.8)
    y = np.stack([0.002 * np.sin(np.pi * stroke), 0.065 * stroke, 0.30 - 0.087 * down], axis=1)
    rv = np.radians(np.stack([4.0 * down - 3.0 * stroke, 1.5 * down, 0.5 * stroke], axis=1))
    q0 = quat_from_rotvec(np.array([np.pi, 0.0, 0.0]))  # tool pointing down
    return t, y, quat_mul(quat_from_rotvec(rv), q0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("runs/demo_dmp"),
                    help="output directory for results.json and demo_dmp.png")
    ap.add_argument("--dt", type=float, default=1 / 300, help="sample period, s")
    ap.add_argument("--n-basis", type=int, default=25, help="basis functions per DMP")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    t, y, q = scraping_demo(args.dt)
    pos = DMP(3, n_basis=args.n_basis).fit(y, args.dt)
    rot = QuaternionDMP(n_basis=args.n_basis).fit(q, args.dt)
    rp = pos.rollout(len(t), args.dt)
    rq = rot.rollout(len(t), args.dt)
    elapsed = time.perf_counter() - t0

    pos_rmse_mm = float(np.sqrt(np.mean(np.sum((rp.y - y) ** 2, axis=1)))) * 1e3
    rot_err = np.degrees(quat_angle(rq.Q, q))
    res = {
        "version": RESULTS_VERSION,
        "samples": int(len(t)), "dt_s": args.dt, "n_basis": args.n_basis,
        "position_rmse_mm": pos_rmse_mm,
        "position_rmse_percent_of_range": (100 * np.sqrt(np.mean((rp.y - y) ** 2, axis=0))
                                           / np.maximum(np.ptp(y, axis=0), 1e-12)).tolist(),
        "orientation_rmse_deg": float(np.sqrt(np.mean(rot_err**2))),
        "orientation_max_err_deg": float(rot_err.max()),
        "position_goal_error_mm": float(np.linalg.norm(rp.y[-1] - y[-1]) * 1e3),
        "orientation_goal_error_deg": float(rot_err[-1]),
        "fit_and_rollout_s": elapsed,
    }
    atomic_write_json(args.out / "results.json", res)

    print(f"position RMSE        {pos_rmse_mm:.4f} mm")
    print(f"orientation error    RMSE {res['orientation_rmse_deg']:.4f} deg, "
          f"max {res['orientation_max_err_deg']:.4f} deg")
    print(f"goal error           {res['position_goal_error_mm']:.4f} mm, "
          f"{res['orientation_goal_error_deg']:.4f} deg")
    print(f"fit + rollout        {elapsed * 1e3:.1f} ms")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, lab in enumerate("xyz"):
        axes[0].plot(t, y[:, i] * 1e3, f"C{i}-", lw=2, alpha=0.5, label=f"demo {lab}")
        axes[0].plot(t, rp.y[:, i] * 1e3, f"C{i}--", label=f"DMP {lab}")
    axes[0].set_ylabel("position [mm]")
    axes[0].legend(ncol=2, fontsize=8)
    # orientation relative to the start as a world-frame rotation vector
    rv_demo = np.degrees(quat_to_rotvec(quat_mul(q, quat_conj(q[:1]))))
    rv_dmp = np.degrees(quat_to_rotvec(quat_mul(rq.Q, quat_conj(q[:1]))))
    for i, lab in enumerate("xyz"):
        axes[1].plot(t, rv_demo[:, i], f"C{i}-", lw=2, alpha=0.5, label=f"demo {lab}")
        axes[1].plot(t, rv_dmp[:, i], f"C{i}--", label=f"DMP {lab}")
    axes[1].set_ylabel("rotation from start [deg]")
    axes[1].set_xlabel("time [s]")
    axes[1].legend(ncol=3, fontsize=8)
    fig.suptitle(f"scraping-like demo: pos RMSE {pos_rmse_mm:.3f} mm, "
                 f"ori max err {res['orientation_max_err_deg']:.3f} deg")
    fig.tight_layout()
    with atomic_path(args.out / "demo_dmp.png", suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    print(f"wrote {args.out / 'results.json'} and {args.out / 'demo_dmp.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
