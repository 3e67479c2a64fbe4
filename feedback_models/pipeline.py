"""The paper's whole pipeline, end to end, in simulation: :func:`run_pipeline`.

``asm-envs demo`` (what ``make demo`` runs) calls :func:`run_pipeline`, whose stages are:

1. nominal demos at 0 deg and the skill (:func:`asm_envs.demos.build_skill`);
2. the corrected dataset at 2.5, 5, 7.5 and 10 deg
   (:func:`asm_envs.datasets.collection.collect_dataset`);
3. the real-against-simulated tactile calibration figure (:func:`calibration_figure`,
   :func:`asm_envs.studies.calibrate.run_calibration`; skipped with a note if it fails);
4. the leave-one-demo-out NMSE of PMNN-100 (:func:`feedback_models.bench.run_benchmark`,
   honest protocol);
5. PMNN-100 trained on all demos (:func:`feedback_models.final.fit_final_models`), saved as
   a policy bundle;
6. closed-loop evaluation: nominal vs PMNN-adapted vs oracle at trained and unseen tilts
   (:func:`asm_envs.evaluation.evaluate`);
7. the closed-loop figures at 10 deg (:func:`closed_loop_figures`): the traces
   (:func:`feedback_models.closed_loop_figures.plot_traces`) and the side-by-side video
   (:func:`feedback_models.closed_loop_video.side_by_side_video`).

Rendering headless needs ``MUJOCO_GL`` (e.g. ``egl``) set before MuJoCo is first imported,
which importing this module does; ``asm-envs demo`` sets it first.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

import asm_envs  # noqa: F401  (registers the env ids)
from asm_envs.atomic import atomic_write_json
from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.hdf5 import load_dataset
from asm_envs.demos import build_skill
from asm_envs.envs.side_by_side import VideoFiles
from asm_envs.evaluation import (
    EpisodeRecord,
    PolicyFactory,
    builtin,
    evaluate,
    format_summary,
    summarize,
)
from asm_envs.skills import SkillMemory
from asm_envs.studies.calibrate import run_calibration

from .bench import DEFAULT_BUDGET, QUICK_BUDGET, format_tables, run_benchmark
from .closed_loop import bundle_factory
from .closed_loop_figures import plot_traces
from .closed_loop_video import side_by_side_video
from .final import fit_final_models
from .policy import CouplingPolicy

__all__ = ["ENV_ID", "FIGURE_TILT", "PipelineFigures", "calibration_figure",
           "closed_loop_figures", "note", "run_pipeline"]

ENV_ID = "asm_envs/TiltBoardScraping-v2"
#: The board roll of the closed-loop figures [deg].
FIGURE_TILT = 10.0


def note(msg: str) -> None:
    """Print ``note: msg`` (a stage that was skipped, and why)."""
    print(f"note: {msg}", flush=True)


def calibration_figure(out: Path, dataset_path: Path) -> tuple[Path | None, str | None]:
    """Run the tactile calibration (``asm-envs calibrate``) into ``out``.

    Parameters
    ----------
    out : Path
        Output folder (created): ``calibration.png`` and the calibration's tables.
    dataset_path : Path
        The corrected dataset it compares with the real trials.

    Returns
    -------
    (Path or None, str or None)
        The figure's path, or None and why it was skipped (also printed as a note): a
        calibration that raises or returns a non-zero status does not stop the pipeline.
    """
    out.mkdir(parents=True, exist_ok=True)
    try:
        rc = run_calibration(out=out, dataset=dataset_path)
    except Exception as exc:  # the figure is optional: say why, do not fail
        why = f"run_calibration failed ({type(exc).__name__}: {exc})"
        note(f"calibration figure skipped: {why}")
        return None, why
    path = out / "calibration.png"
    if rc not in (0, None) or not path.exists():
        why = (f"run_calibration(out={str(out)!r}, dataset={str(dataset_path)!r}) returned "
               f"{rc!r}" + ("" if path.exists() else f" and wrote no {path}"))
        note(f"calibration figure skipped: {why}")
        return None, why
    return path, None


@dataclass
class PipelineFigures:
    """The figures a pipeline run wrote and those it skipped.

    Attributes
    ----------
    paths : list of Path
        Every figure written, in stage order.
    skipped : dict of str to str
        Figure -> why it was not written (``calibration``, ``side_by_side_gif``,
        ``side_by_side_mp4``).
    video : VideoFiles or None
        The side-by-side video's files, once written.
    """

    paths: list[Path] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    video: VideoFiles | None = None


def closed_loop_figures(figures: PipelineFigures, results: list[EpisodeRecord],
                        dataset_path: Path, policy_dir: Path, skill_path: Path, out: Path,
                        *, quick: bool = False) -> None:
    """Stage 7: the traces at :data:`FIGURE_TILT` and (not with ``quick``) the video.

    The trace figure and the side-by-side video of ``asm-envs closed-loop`` on this run's
    episodes, dataset, skill and policy, added to ``figures``; a video that cannot be
    rendered (e.g. no headless GL) is skipped with a note.
    """
    figures.paths.extend(plot_traces(results, dataset_path, [FIGURE_TILT], out))
    if quick:
        figures.skipped["side_by_side_gif"] = "--quick"
        note("side-by-side GIF skipped in --quick (it renders three full episodes)")
        return
    try:
        video = side_by_side_video(policy_dir, out, tilt=FIGURE_TILT,
                                   env_kwargs={"skill": str(skill_path)})
    except Exception as exc:  # rendering is optional: say why it was skipped
        figures.skipped["side_by_side_gif"] = f"{type(exc).__name__}: {exc}"
        note(f"side-by-side GIF skipped: {type(exc).__name__}: {exc}")
        return
    figures.video = video
    figures.paths.extend(video.paths)
    print(video.describe(), flush=True)
    if video.mp4 is None:
        figures.skipped["side_by_side_mp4"] = video.mp4_skipped or "not written"
        note(f"side-by-side MP4 skipped: {video.mp4_skipped}")


def run_pipeline(out: Path, *, seed: int = 0, quick: bool = False, figures: bool = True,
                 workers: int = 2, progress: bool = True) -> dict[str, Any]:
    """Run the pipeline's stages into ``out`` and write ``out/summary.json``.

    Prints each stage as it starts, then the NMSE table, the closed-loop table and the
    figures. Every stage writes under ``out``; a rerun reuses the skill and resumes the
    dataset collection where it stopped.

    Parameters
    ----------
    out : Path
        Output directory: ``skill.npz``, ``dataset/``, ``calibration/``, ``benchmark/``,
        ``policy_pmnn_100/``, ``traces_10deg.png``, ``side_by_side_10deg.*`` and
        ``summary.json``.
    seed : int
        Master seed.
    quick : bool
        Smoke run: 5 nominal demos, 4 demos per setting, 3 folds, the quick training
        budget, 3 tilts and 2 seeds per tilt; no side-by-side video.
    figures : bool
        Write the figures (stages 3 and 7 and the NMSE figure).
    workers : int
        Worker processes.
    progress : bool
        Progress bars.

    Returns
    -------
    dict
        The ``summary.json`` document: ``nmse`` (the benchmark's results),
        ``closed_loop`` (the summary), ``figures``, ``figures_skipped``, ``timings_s``
        and the paths of the dataset, skill and policy.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n_stages = 7 if figures else 5
    stage_no = iter(range(1, n_stages + 1))
    timings: dict[str, float] = {}
    figs = PipelineFigures()

    def stage(title: str) -> None:
        print(f"[{next(stage_no)}/{n_stages}] {title}", flush=True)

    def timed(key: str, step: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        value = step()
        timings[key] = time.perf_counter() - t0
        return value

    skill_path = out / "skill.npz"

    def skill_stage() -> SkillMemory:
        stage("nominal demos and the skill")
        if skill_path.exists():
            return SkillMemory.load(skill_path)
        skill = build_skill(seed=seed, n_demos=5 if quick else 15, progress=progress)
        skill.save(skill_path)
        return skill

    skill = timed("skill_s", skill_stage)

    def dataset_stage() -> tuple[Path, Any]:
        stage("corrected demonstrations at 2.5, 5, 7.5, 10 deg")
        path = collect_dataset(out / "dataset", demos_per_setting=4 if quick else 15,
                               seed=seed, skill=skill, progress=progress)
        return path, load_dataset(path)

    dataset_path, dataset = timed("dataset_s", dataset_stage)

    if figures:
        def calibration_stage() -> None:
            stage("real against simulated tactile calibration figure")
            fig, why = calibration_figure(out / "calibration", dataset_path)
            if fig is None:
                figs.skipped["calibration"] = str(why)
            else:
                figs.paths.append(fig)

        timed("calibration_s", calibration_stage)

    budget = QUICK_BUDGET if quick else DEFAULT_BUDGET

    def benchmark_stage() -> dict[str, Any]:
        stage("leave-one-demo-out NMSE of PMNN-100")
        doc = run_benchmark(dataset_path, out / "benchmark", families=("pmnn_100",),
                            n_folds=3 if quick else None, seed=seed, budget=budget,
                            workers=workers, progress=progress, figures=figures,
                            command="asm-envs demo")
        if "figure" in doc.get("files", {}):
            figs.paths.append(Path(doc["files"]["figure"]))
        return doc

    bench = timed("benchmark_s", benchmark_stage)

    def policy_stage() -> Path:
        stage("PMNN-100 on all demos")
        models = fit_final_models(dataset, family="pmnn_100", seed=seed, budget=budget)
        env = gym.make(ENV_ID, skill=skill_path)
        path = CouplingPolicy(models, env).save(out / "policy_pmnn_100")
        env.close()
        return path

    policy_dir = timed("final_models_s", policy_stage)

    def closed_loop_stage() -> tuple[list[EpisodeRecord], dict[str, Any]]:
        stage("closed loop: nominal vs PMNN-adapted vs oracle")
        tilts = ((2.5, 10.0, 6.25) if quick
                 else (2.5, 5.0, 7.5, 10.0, 1.25, 6.25, 8.75, 12.0, -5.0))
        factories: dict[str, PolicyFactory] = {"nominal": builtin("nominal"),
                                               "pmnn": bundle_factory(policy_dir),
                                               "oracle": builtin("oracle")}
        records = evaluate(factories, tilts, list(range(2 if quick else 5)),
                           env_kwargs={"skill": str(skill_path)}, workers=workers,
                           progress=progress, keep_traces=True)
        return records, summarize(records)

    results, summary = timed("closed_loop_s", closed_loop_stage)

    if figures:
        def figures_stage() -> None:
            stage(f"closed-loop figures at {FIGURE_TILT:g} deg")
            closed_loop_figures(figs, results, dataset_path, policy_dir, skill_path, out,
                                quick=quick)

        timed("figures_s", figures_stage)

    print("\n== Leave-one-demo-out NMSE (roll coupling term, honest protocol) ==")
    print(format_tables(bench))
    print("\n== Closed loop ==")
    print(format_summary(summary))
    doc = {"quick": quick, "seed": seed, "timings_s": timings, "dataset": str(dataset_path),
           "skill": str(skill_path), "policy": str(policy_dir),
           "nmse": bench.get("results"), "closed_loop": summary,
           "figures": [str(f) for f in figs.paths], "figures_skipped": figs.skipped}
    atomic_write_json(out / "summary.json", doc)
    video = figs.video
    if figs.paths:
        print("\n== Figures ==")
        for f in figs.paths:
            # the videos say how they play: real time, or a stated speed-up
            extra = (f"  ({video.timing})" if video is not None and f in (video.gif, video.mp4)
                     else "")
            print(f"  {f}{extra}")
    total = sum(timings.values())
    print(f"\nwrote {out / 'summary.json'}; stages took {total:.0f} s: "
          + ", ".join(f"{k[:-2]} {v:.0f} s" for k, v in timings.items()))
    return doc
