#!/usr/bin/env python
"""Cross-machine drift: how far the same seeded computation moves on "another machine".

The project's results are bit-exact on one machine. Another x86-64 CPU can round
differently: numba compiles for the host CPU (AVX2 and AVX-512 give different
instruction selection), and OpenBLAS picks its kernels by CPU. This script emulates
"another machine" on this one with the switches that select those code paths, runs the
same seeded work under each in a fresh subprocess, and measures how far it drifts from
the host run, in physical units:

* a full corrected demo at --tilt-deg (the dataset's unit of collection): TCP position
  [mm], orientation [deg], electrode counts, paint fraction;
* the default skill regenerated as scripts/fit_skill.py does (seed 0, 15 demos): the
  plan's position [mm] and orientation [deg], the expected traces ``S_expected``
  [counts];
* closed-loop episodes of TiltBoardScraping-v2 at --tilt-deg: the oracle and an
  open-loop kernel-weights policy; roll misalignment [deg] per step and the paint
  removed [fraction].

The variants (--variants):

* ``host``: no switch (the reference);
* ``host_again``: no switch either, in another process: the same-machine promise, which
  must show no difference at all;
* ``numba_generic``: ``NUMBA_CPU_NAME=generic`` (numba compiles for a generic x86-64);
* ``openblas_<core>``: ``OPENBLAS_CORETYPE=<core>`` (OpenBLAS's kernels for that core);
* ``numpy_simd_baseline``: ``NPY_DISABLE_CPU_FEATURES=X86_V3`` (numpy's ufuncs without
  their AVX2/AVX-512 loops; an AVX-512 machine runs other loops than an AVX2 one);
* ``other_machine``: numba generic and OpenBLAS Prescott at once (what .ci/run uses for
  its second pass);
* ``numpy``: ``ASM_ENVS_DMP_NUMBA=0`` (the numpy fallback paths instead of numba).

The tolerances of the tests that compare with files made elsewhere
(tests/test_cross_machine.py) are taken from these numbers; docs/cross_machine.md lists
them with their source.

Outputs in --out: drift.json, drift.md (the table, also printed) and drift.png.

Examples
--------
  python scripts/measure_machine_drift.py --out runs/drift
  python scripts/measure_machine_drift.py --out /tmp/drift --variants host numba_generic --no-skill
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.skills.drift import pose_difference

#: Extra environment of each variant (on top of the caller's environment).
VARIANTS: dict[str, dict[str, str]] = {
    "host": {},
    "host_again": {},
    "numba_generic": {"NUMBA_CPU_NAME": "generic"},
    "openblas_prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "openblas_sandybridge": {"OPENBLAS_CORETYPE": "SandyBridge"},
    "other_machine": {"NUMBA_CPU_NAME": "generic", "OPENBLAS_CORETYPE": "Prescott"},
    "numpy_simd_baseline": {"NPY_DISABLE_CPU_FEATURES": "X86_V3"},
    "numpy": {"ASM_ENVS_DMP_NUMBA": "0"},
}
DEFAULT_VARIANTS = ("host", "host_again", "numba_generic", "openblas_prescott",
                    "openblas_sandybridge", "numpy_simd_baseline", "other_machine", "numpy")
#: Real changes the tolerances must still catch: a controller gain changed by 1 %
#: (``--with-sensitivity``). Each is (description, SimConfig field path, factor).
SENSITIVITY: dict[str, tuple[str, str, float]] = {
    "hand_kp_lin_+1%": ("hand impedance 3000 -> 3030 N/m", "scene.hand_kp_lin", 1.01),
    "force_kp_+1%": ("z force loop kp +1 %", "force.kp", 1.01),
}
#: Fixed kernel weights of the open-loop episode (drawn once, seed 3, as in the tests).
_WEIGHTS_SEED = 3


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line (see the module docstring)."""
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("runs/drift"),
                   help="output directory (default runs/drift)")
    p.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS),
                   choices=sorted(VARIANTS), metavar="NAME",
                   help=f"variants to run, 'host' first (default: all of "
                        f"{', '.join(DEFAULT_VARIANTS)})")
    p.add_argument("--tilt-deg", type=float, default=7.5,
                   help="board roll of the demo and the episodes [deg] (default 7.5)")
    p.add_argument("--seed", type=int, default=0, help="seed of every run (default 0)")
    p.add_argument("--with-sensitivity", action="store_true",
                   help="also run the host with each controller gain of SENSITIVITY "
                        "changed by 1 %% (the real changes a tolerance must catch)")
    p.add_argument("--no-skill", action="store_true",
                   help="skip regenerating the default skill (about 30 s per variant)")
    p.add_argument("--no-figures", action="store_true", help="write no PNG")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--worker-gain", default=None, help=argparse.SUPPRESS)
    p.add_argument("--worker-out", type=Path, default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker is None and args.variants[0] != "host":
        p.error(f"--variants={args.variants!r} is out of range; allowed: a list that "
                "starts with 'host' (the reference)")
    if abs(args.tilt_deg) > 20:
        p.error(f"--tilt-deg={args.tilt_deg} is out of range; allowed: [-20, 20]")
    return args


# ------------------------------------------------------------------ worker (one variant)
def sim_config_with(gain: str | None):
    """The default SimConfig, or with the SENSITIVITY entry ``gain`` applied."""
    import dataclasses

    from asm_envs.sim.simulator import SimConfig

    cfg = SimConfig()
    if gain is None:
        return cfg
    _, path, factor = SENSITIVITY[gain]
    group, field = path.split(".")
    sub = getattr(cfg, group)
    sub = dataclasses.replace(sub, **{field: getattr(sub, field) * factor})
    return dataclasses.replace(cfg, **{group: sub})


def _episode(policy_kind: str, tilt: float, seed: int, sim_config: Any = None
             ) -> dict[str, np.ndarray]:
    """One TiltBoardScraping-v2 episode: the misalignment per step and the paint removed."""
    import gymnasium as gym

    import asm_envs  # noqa: F401  (registers the ids)
    from asm_envs.envs.policies import KernelWeightsPolicy, OraclePolicy

    env = gym.make("asm_envs/TiltBoardScraping-v2", sim_config=sim_config)
    if policy_kind == "oracle":
        policy = OraclePolicy(env)
    else:
        w = np.random.default_rng(_WEIGHTS_SEED).uniform(-0.3, 0.3, 50)
        policy = KernelWeightsPolicy(w, env)
    obs, info = env.reset(seed=seed, options={"roll_deg": tilt})
    mis, paint = [], 0.0
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs, info))
        mis.append(info["roll_misalignment_deg"])
        paint = info["paint_removed"]
        done = term or trunc
    env.close()
    return {"misalignment_deg": np.asarray(mis), "paint": np.array([paint])}


def run_worker(args: argparse.Namespace) -> int:
    """Compute every quantity under this process's environment and save it (npz)."""
    from asm_envs.demos import build_skill
    from asm_envs.demos.collect import collect_demo
    from asm_envs.demos.records import METRIC_NAMES
    from asm_envs.sim.simulator import ScrapingSim
    from asm_envs.skills import load_default_skill

    cfg = sim_config_with(args.worker_gain)
    out: dict[str, np.ndarray] = {}
    demo = collect_demo(args.tilt_deg, 0, seed=args.seed, mode="corrected",
                        plan=load_default_skill().plan(), sim=ScrapingSim(cfg))
    out["demo_pose"] = demo.pose
    out["demo_tactile"] = demo.tactile.astype(np.float64)
    out["demo_paint"] = demo.metrics[-1:, METRIC_NAMES.index("paint_removed")]
    if not args.no_skill:
        skill = build_skill(seed=0, n_demos=15, progress=False, sim=ScrapingSim(cfg))
        out["skill_pose"] = skill.plan().poses
        out["skill_tactile"] = np.concatenate([skill.expected_tactile(i) for i in (1, 2, 3)])
    for kind in ("oracle", "kernel_weights"):
        ep = _episode(kind, args.tilt_deg, args.seed, cfg)
        out[f"{kind}_misalignment_deg"] = ep["misalignment_deg"]
        out[f"{kind}_paint"] = ep["paint"]
    np.savez(args.worker_out, **out)
    return 0


# ------------------------------------------------------------------ comparison
def _rms(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return float("inf")
    return float(np.sqrt(np.mean((a - b) ** 2))) if a.size else 0.0


def _max_abs(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return float("inf")
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def compare_skill(ref: dict[str, np.ndarray], other: dict[str, np.ndarray]) -> dict[str, Any]:
    """The drift of a skill's plan and expected traces (``skill_pose``, ``skill_tactile``)."""
    return {**pose_difference(ref["skill_pose"], other["skill_pose"]),
            "pose_max_abs": _max_abs(ref["skill_pose"], other["skill_pose"]),
            "expected_tactile_counts": _max_abs(ref["skill_tactile"], other["skill_tactile"]),
            "expected_tactile_rms_counts": _rms(ref["skill_tactile"], other["skill_tactile"]),
            "bit_identical": bool(np.array_equal(ref["skill_pose"], other["skill_pose"])
                                  and np.array_equal(ref["skill_tactile"],
                                                     other["skill_tactile"]))}


def compare(ref: dict[str, np.ndarray], other: dict[str, np.ndarray]) -> dict[str, Any]:
    """The drift of ``other`` from ``ref`` in physical units, per quantity."""
    d: dict[str, Any] = {
        "demo": {**pose_difference(ref["demo_pose"], other["demo_pose"]),
                 "tactile_counts": _max_abs(ref["demo_tactile"], other["demo_tactile"]),
                 "tactile_rms_counts": _rms(ref["demo_tactile"], other["demo_tactile"]),
                 "paint_fraction": _max_abs(ref["demo_paint"], other["demo_paint"]),
                 "bit_identical": bool(np.array_equal(ref["demo_pose"], other["demo_pose"])
                                       and np.array_equal(ref["demo_tactile"],
                                                          other["demo_tactile"]))},
    }
    if "skill_pose" in ref and "skill_pose" in other:
        d["skill"] = compare_skill(ref, other)
    for kind in ("oracle", "kernel_weights"):
        d[f"episode_{kind}"] = {
            "misalignment_deg": _max_abs(ref[f"{kind}_misalignment_deg"],
                                         other[f"{kind}_misalignment_deg"]),
            "misalignment_rms_deg": _rms(ref[f"{kind}_misalignment_deg"],
                                         other[f"{kind}_misalignment_deg"]),
            "paint_fraction": _max_abs(ref[f"{kind}_paint"], other[f"{kind}_paint"]),
            "n_steps": [int(ref[f"{kind}_misalignment_deg"].size),
                        int(other[f"{kind}_misalignment_deg"].size)],
        }
    return d


def _fmt(x: Any) -> str:
    return "-" if x is None else f"{x:.2g}"


def _row(name: str, switches: str, d: dict[str, Any]) -> str:
    dm, sk = d.get("demo", {}), d.get("skill", d if "expected_tactile_counts" in d else {})
    eo, ek = d.get("episode_oracle", {}), d.get("episode_kernel_weights", {})
    return "| " + " | ".join([
        name, switches, _fmt(dm.get("position_mm")), _fmt(dm.get("orientation_deg")),
        _fmt(dm.get("tactile_counts")), _fmt(dm.get("tactile_rms_counts")),
        _fmt(dm.get("paint_fraction")),
        _fmt(sk.get("position_mm")), _fmt(sk.get("orientation_deg")),
        _fmt(sk.get("expected_tactile_counts")), _fmt(sk.get("expected_tactile_rms_counts")),
        _fmt(eo.get("misalignment_deg")),
        _fmt(eo.get("paint_fraction")), _fmt(ek.get("misalignment_deg")),
        _fmt(ek.get("paint_fraction"))]) + " |"


def format_table(doc: dict[str, Any]) -> str:
    """The drift table in Markdown: each variant, the shipped file, each 1 % gain change."""
    head = ("| variant | switches | demo pos [mm] | demo ori [deg] | demo counts (max) "
            "| demo counts (RMS) | demo paint | skill pos [mm] | skill ori [deg] "
            "| S_expected max [counts] | S_expected RMS [counts] | oracle mis [deg] "
            "| oracle paint | kernel-w mis [deg] | kernel-w paint |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for name, d in doc["drift"].items():
        sw = " ".join(f"{k}={v}" for k, v in VARIANTS[name].items()) or "-"
        lines.append(_row(name, sw, d))
    if doc.get("shipped_skill_vs_host"):
        lines.append(_row("shipped file", "made on the committing machine",
                          doc["shipped_skill_vs_host"]))
    for g, d in doc.get("sensitivity", {}).items():
        lines.append(_row(g, d["change"] + " (a real change)", d))
    return "\n".join(lines)


def plot(out: Path, doc: dict[str, Any]) -> str:
    """Bar chart of each variant's drift per quantity (log scale); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [("demo", "position_mm", "demo pos [mm]"), ("demo", "tactile_counts", "demo counts"),
            ("skill", "position_mm", "skill pos [mm]"),
            ("skill", "expected_tactile_counts", "S_expected [counts]"),
            ("episode_oracle", "misalignment_deg", "oracle mis [deg]"),
            ("episode_kernel_weights", "paint_fraction", "kernel-w paint")]
    rows = {n: d for n, d in doc["drift"].items() if n != "host"}
    if doc.get("shipped_skill_vs_host"):
        rows["shipped file"] = {"skill": doc["shipped_skill_vs_host"]}
    rows.update(doc.get("sensitivity", {}))
    names = list(rows)
    fig, ax = plt.subplots(figsize=(11, 4.8))
    width = 0.8 / max(1, len(names))
    x = np.arange(len(keys))
    for i, n in enumerate(names):
        vals = [rows[n].get(g, {}).get(k, np.nan) for g, k, _ in keys]
        vals = [max(float(v), 1e-16) if v is not None and np.isfinite(v) else np.nan
                for v in vals]
        ax.bar(x + i * width, vals, width, label=n,
               hatch="//" if n in doc.get("sensitivity", {}) else None)
    ax.set_yscale("log")
    ax.set_xticks(x + width * (len(names) - 1) / 2, [lbl for _, _, lbl in keys], rotation=15)
    ax.set_ylabel("max |difference| from host (1e-16 = bit-identical)")
    ax.set_title("Drift of the same seeded runs under other-machine switches")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "drift.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)


def run(args: argparse.Namespace, argv: list[str] | None) -> int:
    """Run every variant in a subprocess, compare with the host, write the outputs."""
    from tqdm.auto import tqdm

    from asm_envs.atomic import atomic_write_json

    args.out.mkdir(parents=True, exist_ok=True)
    raw: dict[str, dict[str, np.ndarray]] = {}
    wall: dict[str, float] = {}
    runs = [(n, None) for n in args.variants]
    if args.with_sensitivity:
        runs += [("host", g) for g in SENSITIVITY]
    for name, gain in tqdm(runs, desc="variants", disable=args.no_progress):
        key = name if gain is None else gain
        env = {**os.environ, **VARIANTS[name]}
        if name != "numpy":
            env.pop("ASM_ENVS_DMP_NUMBA", None)
        # a cache of its own: numba keys its cache by CPU name, but a fresh one proves
        # that no variant runs machine code compiled for another
        env["NUMBA_CACHE_DIR"] = str(args.out / f"numba_cache_{name}")
        path = args.out / f"raw_{key}.npz"
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", name,
               "--worker-out", str(path), "--tilt-deg", str(args.tilt_deg),
               "--seed", str(args.seed), *(["--no-skill"] if args.no_skill else []),
               *(["--worker-gain", gain] if gain is not None else [])]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        wall[key] = time.perf_counter() - t0
        if proc.returncode != 0:
            print(f"error: variant {key!r} failed:\n{proc.stderr[-3000:]}", file=sys.stderr)
            return 1
        with np.load(path, allow_pickle=False) as z:
            raw[key] = {k: z[k] for k in z.files}
        path.unlink()
    ref = raw["host"]
    shipped = None
    if not args.no_skill:
        # The one real other machine at hand: the shipped skill was fitted on the
        # machine that committed it, by the same code and seed.
        from asm_envs.skills import SkillMemory, default_skill_path

        sk = SkillMemory.load(default_skill_path())
        mine = {"skill_pose": ref["skill_pose"], "skill_tactile": ref["skill_tactile"]}
        theirs = {"skill_pose": sk.plan().poses,
                  "skill_tactile": np.concatenate([sk.expected_tactile(i) for i in (1, 2, 3)])}
        shipped = compare_skill(theirs, mine)
    doc: dict[str, Any] = {
        "command": shlex.join([Path(sys.argv[0]).name,
                               *(argv if argv is not None else sys.argv[1:])]),
        "tilt_deg": args.tilt_deg, "seed": args.seed,
        "variants": {n: VARIANTS[n] for n in args.variants},
        "drift": {n: compare(ref, raw[n]) for n in args.variants},
        "shipped_skill_vs_host": shipped,
        "sensitivity": {g: {"change": SENSITIVITY[g][0], **compare(ref, raw[g])}
                        for g in SENSITIVITY if g in raw},
        "wall_s": wall,
    }
    files = {"results": str(args.out / "drift.json"), "table": str(args.out / "drift.md")}
    if not args.no_figures:
        files["figure"] = plot(args.out, doc)
    doc["files"] = files
    table = format_table(doc)
    (args.out / "drift.md").write_text(table + "\n")
    atomic_write_json(args.out / "drift.json", json.loads(json.dumps(doc, default=float)))
    print(table)
    print("wrote", *files.values(), sep="\n  ")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: a worker (one variant, hidden flags) or the whole comparison."""
    args = parse_args(argv)
    if args.worker is not None:
        return run_worker(args)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: run(args, argv))


if __name__ == "__main__":
    sys.exit(main())
