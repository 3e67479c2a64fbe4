#!/usr/bin/env python
"""The paper's whole pipeline, end to end, in simulation (what `make demo` runs).

1. nominal demos at 0 deg and the skill: per-primitive position/quaternion DMPs and the
   expected sensor traces from 15 unrolls of the nominal plan (asm_envs.demos.build_skill);
2. the corrected dataset at 2.5, 5, 7.5 and 10 deg (dS, p, u, C_target);
3. the real-against-simulated tactile calibration figure (scripts/calibrate_tactile.py,
   skipped with a note if that script is not there);
4. the leave-one-demo-out NMSE of PMNN-100 (honest protocol: selection by validation);
5. PMNN-100 trained on all demos, per primitive 2 and 3;
6. closed-loop evaluation: nominal vs PMNN-adapted vs oracle at trained and unseen tilts;
7. the closed-loop figures at 10 deg: coupling term and one electrode's deviation against
   the demos, and a video of the nominal, PMNN-adapted and oracle runs side by side, each
   labelled, with its contact view, both fingertips' electrode maps of dS and the overlay
   (coupling term, roll misalignment, paint removed), in real time: a GIF, and an MP4
   when imageio-ffmpeg is installed (the viz extra).

It ends with a summary: the NMSE table, the nominal-vs-adapted table and the paths of the
figures. Every stage writes under --out; rerunning resumes the dataset collection where it
stopped. Files:

  OUT/summary.json                               tables, timings, "figures": the paths below
  OUT/benchmark/nmse_and_dominant_features.png   the paper's NMSE figure (one family)
  OUT/calibration/calibration.png                real vs simulated tactile statistics
  OUT/traces_10deg.png                           closed-loop traces with the demos
  OUT/side_by_side_10deg.gif                     nominal | adapted | oracle (not with --quick)
  OUT/side_by_side_10deg.mp4                     the same as H.264 (with imageio-ffmpeg)
  OUT/side_by_side_10deg.png                     one frame of it, in full colour

--no-figures skips stages 3 and 7 and the NMSE figure. --quick skips the GIF and MP4
(rendering three full episodes costs more than the rest of the figures together); the
PNGs are cheap and are still written. A figure whose stage fails (e.g. no headless GL for
the GIF) is skipped with a note; the tables are still written.

Examples
--------
  python scripts/run_pipeline.py                 # defaults (about 15 min on 2 cores)
  python scripts/run_pipeline.py --quick         # smoke run (a few minutes)
  python scripts/run_pipeline.py --no-figures    # tables only
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path
from types import ModuleType

SCRIPTS = Path(__file__).resolve().parent
ENV_ID = "asm_envs/TiltBoardScraping-v2"
FIGURE_TILT = 10.0


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("runs/pipeline"), metavar="DIR",
                   help="output directory (default: runs/pipeline)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    p.add_argument("--quick", action="store_true",
                   help="smoke run: 5 nominal demos, 4 demos per setting, 3 folds, short "
                        "training, 2 seeds per tilt; the PNG figures are still written, the "
                        "side-by-side GIF and MP4 are skipped")
    p.add_argument("--no-figures", action="store_true",
                   help="write no figures (no calibration, NMSE, trace, GIF or MP4)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default: 2)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    args = p.parse_args(argv)
    if args.workers < 1:
        p.error("--workers must be >= 1")
    return args


def load_script(name: str) -> ModuleType | None:
    """The module of ``scripts/{name}.py``, or None if there is no such file.

    Scripts are top-level modules: running ``python scripts/run_pipeline.py`` puts this
    folder first on ``sys.path``, and the tests put it there too, so a plain import finds
    a sibling and shares one module object with every other importer.
    """
    if not (SCRIPTS / f"{name}.py").exists():
        return None
    if str(SCRIPTS) not in sys.path:  # imported from elsewhere, e.g. an interactive session
        sys.path.insert(0, str(SCRIPTS))
    return importlib.import_module(name)


def note(msg: str) -> None:
    print(f"note: {msg}", flush=True)


def calibration_figure(out: Path, dataset_path: Path) -> Path | None:
    """Run scripts/calibrate_tactile.py into ``out``; the figure's path, or None (noted)."""
    try:
        mod = load_script("calibrate_tactile")
    except Exception as exc:  # its author's file may be mid-edit: say so, do not fail
        note(f"calibration figure skipped: scripts/calibrate_tactile.py does not import "
             f"({type(exc).__name__}: {exc})")
        return None
    if mod is None:
        note("calibration figure skipped: scripts/calibrate_tactile.py does not exist yet")
        return None
    out.mkdir(parents=True, exist_ok=True)
    argv = ["--out", str(out), "--dataset", str(dataset_path)]
    try:
        rc = mod.main(argv)
    except SystemExit as exc:  # argparse errors
        rc = exc.code
    except Exception as exc:
        note(f"calibration figure skipped: calibrate_tactile.main failed "
             f"({type(exc).__name__}: {exc})")
        return None
    path = out / "calibration.png"
    if rc not in (0, None) or not path.exists():
        note(f"calibration figure skipped: calibrate_tactile.main({argv}) returned {rc!r}"
             + ("" if path.exists() else f" and wrote no {path}"))
        return None
    return path


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args))


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`main`, with ``args.out`` locked."""
    # Headless rendering for the GIF; must be chosen before mujoco makes a GL context.
    os.environ.setdefault("MUJOCO_GL", "egl")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    progress = not args.no_progress
    quick = args.quick
    figures_on = not args.no_figures
    n_stages = 7 if figures_on else 5
    stage_no = iter(range(1, n_stages + 1))
    timings: dict[str, float] = {}
    figures: list[Path] = []
    skipped: dict[str, str] = {}
    video = None  # the side-by-side video's files, once written

    def stage(title: str) -> None:
        print(f"[{next(stage_no)}/{n_stages}] {title}", flush=True)

    t0 = time.perf_counter()
    from asm_envs.atomic import atomic_write_json
    from asm_envs.demos import build_skill
    from asm_envs.skills import SkillMemory

    skill_path = out / "skill.npz"
    stage("nominal demos and the skill")
    if skill_path.exists():
        skill = SkillMemory.load(skill_path)
    else:
        skill = build_skill(seed=args.seed, n_demos=5 if quick else 15, progress=progress)
        skill.save(skill_path)
    timings["skill_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    stage("corrected demonstrations at 2.5, 5, 7.5, 10 deg")
    from asm_envs.datasets.collection import collect_dataset
    from asm_envs.datasets.hdf5 import load_dataset

    dataset_path = collect_dataset(out / "dataset", demos_per_setting=4 if quick else 15,
                                   seed=args.seed, skill=skill, progress=progress)
    dataset = load_dataset(dataset_path)
    timings["dataset_s"] = time.perf_counter() - t0

    if figures_on:
        t0 = time.perf_counter()
        stage("real against simulated tactile calibration figure")
        fig = calibration_figure(out / "calibration", dataset_path)
        if fig is None:
            skipped["calibration"] = "scripts/calibrate_tactile.py unavailable or failed"
        else:
            figures.append(fig)
        timings["calibration_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    stage("leave-one-demo-out NMSE of PMNN-100")
    from feedback_models.bench import DEFAULT_BUDGET, QUICK_BUDGET, run_benchmark

    budget = QUICK_BUDGET if quick else DEFAULT_BUDGET
    bench = run_benchmark(dataset_path, out / "benchmark", families=("pmnn_100",),
                          n_folds=3 if quick else None, seed=args.seed, budget=budget,
                          workers=args.workers, progress=progress, figures=figures_on,
                          command="run_pipeline.py")
    if "figure" in bench.get("files", {}):
        figures.append(Path(bench["files"]["figure"]))
    timings["benchmark_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    stage("PMNN-100 on all demos")
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from feedback_models.final import fit_final_models
    from feedback_models.policy import CouplingPolicy

    models = fit_final_models(dataset, family="pmnn_100", seed=args.seed, budget=budget)
    env = gym.make(ENV_ID, skill=skill_path)
    policy_dir = CouplingPolicy(models, env).save(out / "policy_pmnn_100")
    env.close()
    timings["final_models_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    stage("closed loop: nominal vs PMNN-adapted vs oracle")
    from asm_envs.evaluation import builtin, evaluate, format_summary, summarize
    from feedback_models.closed_loop import bundle_factory

    tilts = (2.5, 10.0, 6.25) if quick else (2.5, 5.0, 7.5, 10.0, 1.25, 6.25, 8.75, 12.0, -5.0)
    factories = {"nominal": builtin("nominal"), "pmnn": bundle_factory(policy_dir),
                 "oracle": builtin("oracle")}
    results = evaluate(factories, tilts, list(range(2 if quick else 5)),
                       env_kwargs={"skill": str(skill_path)}, workers=args.workers,
                       progress=progress, keep_traces=True)
    summary = summarize(results)
    timings["closed_loop_s"] = time.perf_counter() - t0

    if figures_on:
        t0 = time.perf_counter()
        stage(f"closed-loop figures at {FIGURE_TILT:g} deg")
        # The plotting code of scripts/evaluate_closed_loop.py (traces_*deg.png and
        # side_by_side_*deg.gif), on this run's episodes, dataset, skill and policy.
        evaluate_script = load_script("evaluate_closed_loop")
        figures.extend(evaluate_script.plot_traces(results, dataset_path, [FIGURE_TILT], out))
        if quick:
            skipped["side_by_side_gif"] = "--quick"
            note("side-by-side GIF skipped in --quick (it renders three full episodes)")
        else:
            try:
                video = evaluate_script.side_by_side_video(
                    policy_dir, out, tilt=FIGURE_TILT, env_kwargs={"skill": str(skill_path)})
            except Exception as exc:  # rendering is optional: say why it was skipped
                skipped["side_by_side_gif"] = f"{type(exc).__name__}: {exc}"
                note(f"side-by-side GIF skipped: {type(exc).__name__}: {exc}")
            else:
                figures.extend(video.paths)
                print(video.describe(), flush=True)
                if video.mp4 is None:
                    skipped["side_by_side_mp4"] = video.mp4_skipped or "not written"
                    note(f"side-by-side MP4 skipped: {video.mp4_skipped}")
        timings["figures_s"] = time.perf_counter() - t0

    from feedback_models.bench import format_tables

    print("\n== Leave-one-demo-out NMSE (roll coupling term, honest protocol) ==")
    print(format_tables(bench))
    print("\n== Closed loop ==")
    print(format_summary(summary))
    doc = {"quick": quick, "seed": args.seed, "timings_s": timings, "dataset": str(dataset_path),
           "skill": str(skill_path), "policy": str(policy_dir),
           "nmse": bench.get("results"), "closed_loop": summary,
           "figures": [str(f) for f in figures], "figures_skipped": skipped}
    atomic_write_json(out / "summary.json", doc)
    if figures:
        print("\n== Figures ==")
        for f in figures:
            # the videos say how they play: real time, or a stated speed-up
            extra = (f"  ({video.timing})" if video is not None and f in (video.gif, video.mp4)
                     else "")
            print(f"  {f}{extra}")
    total = sum(timings.values())
    print(f"\nwrote {out / 'summary.json'}; stages took {total:.0f} s: "
          + ", ".join(f"{k[:-2]} {v:.0f} s" for k, v in timings.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
