#!/usr/bin/env python
"""Closed-loop evaluation: nominal vs learned-feedback-adapted vs oracle scraping.

Unrolls asm_envs/TiltBoardScraping-v2 at the trained tilts and at unseen ones, with the
coupling term computed online by the learned model (a CouplingPolicy bundle directory, as
written by scripts/run_pipeline.py), and compares with the nominal plan (no coupling) and
the privileged oracle. Writes OUT/results.json, OUT/table.md, one PNG per trained setting
in the layout of the paper's robot figure (coupling term on top, one electrode's deviation
below: demos, demo mean +- 1 std, nominal and adapted unrolls), the inference latency, and,
with rendering available, OUT/side_by_side_10deg.gif (and .mp4 with imageio-ffmpeg):
nominal, adapted and oracle side by side, each with its contact view, electrode map of
dS and overlay, in real time. The episodes run through
asm_envs.evaluation (feedback_models.closed_loop.bundle_factory loads the bundles).

Examples
--------
  python scripts/evaluate_closed_loop.py --model runs/pipeline/policy_pmnn_100 --out runs/eval
  python scripts/evaluate_closed_loop.py --model A --ffnn B --dataset runs/dataset/dataset.h5
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from asm_envs.envs.side_by_side import VideoFiles

TRAINED = (2.5, 5.0, 7.5, 10.0)
UNSEEN = (1.25, 6.25, 8.75, 12.0, -5.0)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", type=Path, required=True, metavar="DIR",
                   help="coupling-policy bundle of the PMNN (the 'adapted' policy)")
    p.add_argument("--ffnn", type=Path, default=None, metavar="DIR",
                   help="optional coupling-policy bundle of an FFNN, evaluated alongside")
    p.add_argument("--out", type=Path, default=Path("runs/closed_loop"), metavar="DIR",
                   help="output directory (default: runs/closed_loop)")
    p.add_argument("--dataset", type=Path, default=None, metavar="PATH",
                   help="corrected dataset whose demos the trace plots show (optional)")
    p.add_argument("--seeds", type=int, default=10, help="episodes per tilt (default: 10)")
    p.add_argument("--trained-tilts", type=float, nargs="+", default=list(TRAINED),
                   metavar="DEG", help="tilts the model was trained on (default: 2.5 5 7.5 10)")
    p.add_argument("--unseen-tilts", type=float, nargs="*", default=list(UNSEEN),
                   metavar="DEG", help="unseen tilts (default: 1.25 6.25 8.75 12 -5)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default: 2)")
    p.add_argument("--no-video", action="store_true", help="skip the side-by-side GIF and MP4")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    args = p.parse_args(argv)
    for flag, path in (("--model", args.model), ("--ffnn", args.ffnn), ("--dataset", args.dataset)):
        if path is not None and not path.exists():
            p.error(f"{flag} {path}: no such file or directory")
    if args.seeds < 1 or args.workers < 1:
        p.error("--seeds and --workers must be >= 1")
    bad = [t for t in [*args.trained_tilts, *args.unseen_tilts] if not -20 <= t <= 20]
    if bad:
        p.error(f"tilts {bad} outside the tilt stage's range [-20, 20] deg")
    return args


def policy_latency(model_dir: Path, repeats: int = 5000) -> dict[str, float]:
    """Median and p90 wall time of one control step of the policy at batch 1 [us]."""
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from feedback_models.closed_loop import bundle_factory

    env = gym.make("asm_envs/TiltBoardScraping-v2")
    policy = bundle_factory(model_dir)(env)
    obs, _ = env.reset(seed=0, options={"roll_deg": 10.0})
    for _ in range(300):  # into primitive 2, where the model runs
        obs, *_ = env.step(policy(obs))
    times = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        policy(obs)
        times[i] = time.perf_counter() - t0
    env.close()
    return {"median_us": float(np.median(times) * 1e6),
            "p90_us": float(np.percentile(times, 90) * 1e6), "repeats": repeats}


def plot_traces(results, dataset_path: Path | None, tilts, out: Path) -> list[Path]:
    """Paper-style per-setting figures: coupling term (top), electrode deviation (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from asm_envs.evaluation import TRACE_ELECTRODE

    demos = []
    if dataset_path is not None:
        from asm_envs.datasets.hdf5 import ROLL_AXIS, load_dataset

        for d in load_dataset(dataset_path).demos:
            p2, p3 = d.primitives[2], d.primitives[3]
            t = np.concatenate([p2.t, p3.t + p2.t[-1] + 0.01])
            c = np.concatenate([p2.C_target[:, ROLL_AXIS], p3.C_target[:, ROLL_AXIS]])
            s = np.concatenate([p2.dS[:, TRACE_ELECTRODE], p3.dS[:, TRACE_ELECTRODE]])
            demos.append((d.roll_deg, t, c, s))
    paths = []
    colors = {"nominal": "tab:green", "pmnn": "tab:red", "ffnn": "tab:purple",
              "oracle": "tab:gray"}
    for tilt in tilts:
        fig, axes = plt.subplots(2, 1, figsize=(6, 5.5), sharex=True, constrained_layout=True)
        mine = [x for x in demos if abs(x[0] - tilt) < 1e-9]
        if mine:
            n = min(len(x[1]) for x in mine)
            for row, k in ((0, 2), (1, 3)):
                ys = np.stack([x[k][:n] for x in mine])
                for y in ys:
                    axes[row].plot(mine[0][1][:n], y, color="tab:blue", lw=0.4, alpha=0.5)
                m, sd = ys.mean(0), ys.std(0)
                axes[row].plot(mine[0][1][:n], m, "k--", lw=1.2, label="demo mean")
                axes[row].plot(mine[0][1][:n], m + sd, "k-", lw=0.7, label="demo +- 1 std")
                axes[row].plot(mine[0][1][:n], m - sd, "k-", lw=0.7)
        for r in results:
            if abs(r.tilt_deg - tilt) > 1e-9 or r.seed != results[0].seed:
                continue
            sel = r.trace_primitive >= 2
            t = r.trace_t[sel] - r.trace_t[sel][0]
            color = colors.get(r.policy, None)
            axes[0].plot(t, r.trace_coupling[sel], color=color, lw=1.3, label=r.policy)
            axes[1].plot(t, r.trace_ds[sel], color=color, lw=1.0, label=r.policy)
        axes[0].set_ylabel("roll coupling term [rad]")
        axes[1].set_ylabel(f"dS channel {TRACE_ELECTRODE} [counts]")
        axes[1].set_xlabel("time since primitive 2 started [s]")
        axes[0].set_title(f"board roll {tilt:g} deg")
        handles, labels = axes[0].get_legend_handles_labels()
        uniq = dict(zip(labels, handles, strict=True))
        axes[0].legend(uniq.values(), uniq.keys(), fontsize=7, ncol=3)
        path = out / f"traces_{tilt:g}deg.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


#: The side-by-side video's columns, left to right: policy name (as evaluated), title,
#: what it is, and its colour in the trace figures (plot_traces).
VIDEO_COLUMNS = (
    ("nominal", "nominal", "the skill's plan, no coupling term", (44, 160, 44)),
    ("pmnn", "PMNN-adapted", "coupling term from dS by the learned PMNN", (214, 39, 40)),
    ("oracle", "oracle", "coupling term from the true tilt (privileged)", (127, 127, 127)),
)


def side_by_side_video(model_dir: Path, out: Path, tilt: float = 10.0, every: int = 5,
                       env_kwargs: dict | None = None, *, fps: float = 20.0,
                       mp4: bool = True, seed: int = 0, still_at: float | None = 0.9
                       ) -> VideoFiles:
    """GIF, MP4 and PNG of the nominal, PMNN-adapted and oracle runs at ``tilt``, side by side.

    Each column is one episode (``seed``, board roll ``tilt``) under its title bar, with
    the env's render panels ``("contact", "tactile")`` stacked: the contact camera along
    the stroke above both BioTacs' electrode maps coloured by ``dS`` and the overlay strip
    (primitive, phase, coupling term, roll misalignment, paint removed); see
    :mod:`asm_envs.envs.side_by_side`. A frame is taken every ``every`` env steps and
    played at ``fps``: the env runs at 100 Hz, so the defaults (every 5th step at 20 fps)
    are real time; the caption line says the speed. A column whose episode ends first holds
    its last frame; the last frame is held 1.5 s before the GIF loops. A PNG of one frame
    (``still_at``) goes with them, in full colour, for a document to show.

    Parameters
    ----------
    model_dir : Path
        Coupling-policy bundle of the PMNN (the adapted policy).
    out : Path
        Output folder: ``side_by_side_{tilt:g}deg.gif``, ``.mp4`` and ``.png``.
    tilt : float
        Board roll [deg].
    every : int
        Env steps per frame, >= 1.
    env_kwargs : dict, optional
        Passed to ``gym.make`` (e.g. ``{"skill": path}``, the skill the policy was trained
        on); they may override the panel size (``width``, ``height``: 400 x 300 px by
        default, so three columns are 1200 px wide) and ``render_panels``.
    fps : float
        Frame rate of the video [frames/s].
    mp4 : bool
        Also write the MP4 when imageio-ffmpeg is installed (else ``mp4_skipped`` says
        why there is none).
    seed : int
        Reset seed of the three episodes.
    still_at : float or None
        Where in the video the PNG's frame is, as a fraction of its length in [0, 1]
        (default 0.9: late in the stroke, where the paint left on the board shows each
        policy's result); None writes no PNG.

    Returns
    -------
    asm_envs.envs.side_by_side.VideoFiles
        The GIF, the MP4 (or why not), the PNG, the frame count and the playback speed.
    """
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from asm_envs.envs import side_by_side as sbs
    from asm_envs.evaluation import builtin, rollout_policy
    from feedback_models.closed_loop import bundle_factory

    # the arguments' checks before minutes of rendering
    sbs.playback_speed(every, fps, 100.0)
    if still_at is not None and not 0.0 <= still_at <= 1.0:
        raise ValueError(f"still_at={still_at!r} is out of range; allowed: [0, 1]")
    factories = {"nominal": builtin("nominal"), "pmnn": bundle_factory(model_dir),
                 "oracle": builtin("oracle")}
    kwargs = {"render_mode": "rgb_array", "width": 400, "height": 300,
              "render_panels": sbs.COLUMN_PANELS, **(env_kwargs or {})}
    stores: dict[str, sbs.FrameStore] = {}
    env_hz = 100.0
    for name, _, _, _ in VIDEO_COLUMNS:
        env = gym.make("asm_envs/TiltBoardScraping-v2", **kwargs)
        env_hz = 1.0 / env.unwrapped.dt
        n_panels = len(env.unwrapped.render_panels)
        store = stores[name] = sbs.FrameStore()

        def grab(k: int, done: bool, env=env, store=store, n_panels=n_panels) -> None:
            if k % every == 0 or done:
                store.append(sbs.stack_panels(env.render(), n_panels))

        try:
            rollout_policy(env, factories[name](env), tilt_deg=tilt, seed=seed, name=name,
                           on_step=grab)
        finally:
            env.close()
    timing = sbs.timing_text(every, fps, env_hz)
    caption = (f"board roll {tilt:g} deg, seed {seed}  |  {timing}  |  per column: contact "
               f"camera along the stroke; dS of both BioTacs [counts], saturated ringed")
    return sbs.write_side_by_side(
        [stores[c[0]] for c in VIDEO_COLUMNS], out / f"side_by_side_{tilt:g}deg",
        titles=[c[1] for c in VIDEO_COLUMNS], subtitles=[c[2] for c in VIDEO_COLUMNS],
        accents=[c[3] for c in VIDEO_COLUMNS], caption=caption, fps=fps, timing=timing,
        mp4=mp4, still_at=still_at)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args, argv))


def _run(args: argparse.Namespace, argv: list[str] | None) -> int:
    """The work of :func:`main`, with ``args.out`` locked."""
    # Headless rendering for the video; must be chosen before mujoco makes a GL context.
    os.environ.setdefault("MUJOCO_GL", "egl")
    from asm_envs.atomic import atomic_write_json, atomic_write_text
    from asm_envs.evaluation import builtin, evaluate, format_summary, summarize
    from feedback_models.closed_loop import bundle_factory

    args.out.mkdir(parents=True, exist_ok=True)
    factories = {"nominal": builtin("nominal"), "pmnn": bundle_factory(args.model)}
    if args.ffnn is not None:
        factories["ffnn"] = bundle_factory(args.ffnn)
    factories["oracle"] = builtin("oracle")
    policies = list(factories)
    tilts = [*args.trained_tilts, *args.unseen_tilts]
    t0 = time.perf_counter()
    results = evaluate(factories, tilts, list(range(args.seeds)), workers=args.workers,
                       progress=not args.no_progress, keep_traces=True)
    wall = time.perf_counter() - t0
    summary = summarize(results)
    table = format_summary(summary)
    print(table)
    latency = policy_latency(args.model)
    print(f"policy latency at batch 1: median {latency['median_us']:.1f} us "
          f"(p90 {latency['p90_us']:.1f} us)")
    figures = plot_traces(results, args.dataset, args.trained_tilts, args.out)
    video = video_mp4 = None
    if not args.no_video:
        try:
            files = side_by_side_video(args.model, args.out)
        except Exception as exc:  # rendering is optional: say why it was skipped
            print(f"video skipped: {type(exc).__name__}: {exc}", file=sys.stderr)
        else:
            video, video_mp4 = str(files.gif), files.mp4 and str(files.mp4)
            print(files.describe())
    doc = {
        "command": " ".join(
            [Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]),
        "policies": policies, "trained_tilts_deg": args.trained_tilts,
        "unseen_tilts_deg": args.unseen_tilts, "seeds": args.seeds, "wall_time_s": wall,
        "summary": summary, "latency": latency, "figures": [str(f) for f in figures],
        "video": video, "video_mp4": video_mp4,
        "episodes": [{k: getattr(r, k) for k in ("policy", "tilt_deg", "seed",
                                                 "misalignment_p3_mean_deg",
                                                 "misalignment_p3_max_deg", "flat_contact",
                                                 "paint_removed", "success", "unstable")}
                     for r in results],
    }
    atomic_write_json(args.out / "results.json", doc)
    atomic_write_text(args.out / "table.md", table + "\n")
    print(f"wrote {args.out / 'results.json'} ({len(results)} episodes in {wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
