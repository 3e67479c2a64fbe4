#!/usr/bin/env python
"""The paper's whole pipeline, end to end, in simulation (what `make demo` runs).

1. nominal demos at 0 deg and the skill: per-primitive position/quaternion DMPs and the
   expected sensor traces from 15 unrolls of the nominal plan (asm_envs.skills.build_skill);
2. the corrected dataset at 2.5, 5, 7.5 and 10 deg (dS, p, u, C_target);
3. the leave-one-demo-out NMSE of PMNN-100 (honest protocol: selection by validation);
4. PMNN-100 trained on all demos, per primitive 2 and 3;
5. closed-loop evaluation: nominal vs PMNN-adapted vs oracle at trained and unseen tilts.

It ends with a summary: the NMSE table and the nominal-vs-adapted table. Every stage
writes under --out; rerunning resumes the dataset collection where it stopped.

Examples
--------
  python scripts/run_pipeline.py                 # defaults (about 15 min on 2 cores)
  python scripts/run_pipeline.py --quick         # smoke run (a few minutes)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("runs/pipeline"), metavar="DIR",
                   help="output directory (default: runs/pipeline)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    p.add_argument("--quick", action="store_true",
                   help="smoke run: 5 nominal demos, 4 demos per setting, 3 folds, short "
                        "training, 2 seeds per tilt")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default: 2)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    args = p.parse_args(argv)
    if args.workers < 1:
        p.error("--workers must be >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    progress = not args.no_progress
    quick = args.quick
    timings: dict[str, float] = {}

    t0 = time.perf_counter()
    from asm_envs.atomic import atomic_write_json
    from asm_envs.skills import SkillMemory, build_skill

    skill_path = out / "skill.npz"
    if skill_path.exists():
        skill = SkillMemory.load(skill_path)
    else:
        print("[1/5] nominal demos and the skill")
        skill = build_skill(seed=args.seed, n_demos=5 if quick else 15, progress=progress)
        skill.save(skill_path)
    timings["skill_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    print("[2/5] corrected demonstrations at 2.5, 5, 7.5, 10 deg")
    from asm_envs.demos.dataset import load_dataset
    from asm_envs.demos.pipeline import collect_dataset

    dataset_path = collect_dataset(out / "dataset", demos_per_setting=4 if quick else 15,
                                   seed=args.seed, skill=skill, progress=progress)
    dataset = load_dataset(dataset_path)
    timings["dataset_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    print("[3/5] leave-one-demo-out NMSE of PMNN-100")
    from feedback_models.benchmark import DEFAULT_BUDGET, QUICK_BUDGET, run_benchmark

    budget = QUICK_BUDGET if quick else DEFAULT_BUDGET
    bench = run_benchmark(dataset_path, out / "benchmark", families=("pmnn_100",),
                          n_folds=3 if quick else None, seed=args.seed, budget=budget,
                          workers=args.workers, progress=progress, figures=False,
                          command="run_pipeline.py")
    timings["benchmark_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    print("[4/5] PMNN-100 on all demos")
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from feedback_models.final import fit_final_models
    from feedback_models.policy import CouplingPolicy

    models = fit_final_models(dataset, family="pmnn_100", seed=args.seed, budget=budget)
    env = gym.make("asm_envs/TiltBoardScraping-v0", skill=skill_path)
    policy_dir = CouplingPolicy(models, env).save(out / "policy_pmnn_100")
    env.close()
    timings["final_models_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    print("[5/5] closed loop: nominal vs PMNN-adapted vs oracle")
    from feedback_models.closed_loop import evaluate, format_summary, summarize

    tilts = (2.5, 10.0, 6.25) if quick else (2.5, 5.0, 7.5, 10.0, 1.25, 6.25, 8.75, 12.0, -5.0)
    results = evaluate(["nominal", "pmnn", "oracle"], tilts, list(range(2 if quick else 5)),
                       models={"pmnn": policy_dir}, env_kwargs={"skill": str(skill_path)},
                       workers=args.workers, progress=progress)
    summary = summarize(results)
    timings["closed_loop_s"] = time.perf_counter() - t0

    from feedback_models.benchmark import format_tables

    print("\n== Leave-one-demo-out NMSE (roll coupling term, honest protocol) ==")
    print(format_tables(bench))
    print("\n== Closed loop ==")
    print(format_summary(summary))
    doc = {"quick": quick, "seed": args.seed, "timings_s": timings, "dataset": str(dataset_path),
           "skill": str(skill_path), "policy": str(policy_dir),
           "nmse": bench.get("results"), "closed_loop": summary}
    atomic_write_json(out / "summary.json", doc)
    total = sum(timings.values())
    print(f"\nwrote {out / 'summary.json'}; stages took {total:.0f} s: "
          + ", ".join(f"{k[:-2]} {v:.0f} s" for k, v in timings.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
