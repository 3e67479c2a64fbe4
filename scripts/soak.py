"""Soak test of the scraping env: many seeded episodes, counting everything that went wrong.

Runs ``--episodes`` whole episodes of ``asm_envs/TiltBoardScraping-v2`` (primitives 1-3),
cycling through three policies:

* ``random``: uniform actions in the action space (a seeded ``np.random.Generator``);
* ``nominal``: zero coupling (:class:`asm_envs.envs.NominalPolicy`);
* ``oracle``: the privileged roll correction (:class:`asm_envs.envs.OraclePolicy`).

Each episode draws its board roll and pitch uniformly in [-20, 20] deg (the env's whole
tilt range, ``reset(options={"roll_deg": ..., "pitch_deg": ...})``) from
``SeedSequence([seed, episode])``, so an episode's tilt, env seed and random actions do
not depend on ``--workers`` or on the order episodes finish in.

Counted per policy and in total:

* ``exceptions``: episodes that raised (the env is rebuilt after one);
* ``nonfinite``: episodes with a NaN or inf in an observation, a reward or a numeric
  ``info`` value;
* ``sim_unstable``: episodes truncated because the physics diverged;
* ``tool_lost``: episodes truncated because the tool slipped out of the grasp
  (``info["tool_lost"]``; ``info["tool_slip_mm"]`` over 20 mm);
* ``warnings``: Python warnings raised during the episodes (recorded with
  ``warnings.catch_warnings(record=True)``, every occurrence);
* ``success``: ``info["is_success"]`` at the end (expected to be low off the teacher's
  pitch 0, where the nominal plan digs into or leaves a pitched board);
* steps and steps/s (episode time only; env construction excluded).

Memory: the resident set size (``/proc/self/statm``; the peak from ``resource.getrusage``
where ``/proc`` is missing) of each process running episodes, after its env is built, after
its first episode (one-time caches: the settled grasp, JIT kernels) and at the end. The
growth from the first episode to the end is what a leak would show.

Writes ``DIR/results.json`` atomically (counts, memory, timing, one record per episode),
prints a table, and exits 0 whatever it counted (the counts are the result).

Example::

    python scripts/soak.py --episodes 1000 --out runs/soak --seed 0 --workers 2
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import platform
import resource
import sys
import time
import traceback
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.atomic import atomic_write_json
from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.envs import make_policy

RESULTS_VERSION = 1
ENV_ID = "asm_envs/TiltBoardScraping-v2"
POLICIES = ("random", "nominal", "oracle")
#: How many distinct warning messages results.json keeps (each with its count).
MAX_WARNING_KINDS = 20


# ---------------------------------------------------------------------------- memory
def rss_mb() -> float:
    """Resident set size of this process [MiB] (peak RSS where /proc is missing)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        # kilobytes on Linux, bytes on macOS
        return peak / (2**20 if sys.platform == "darwin" else 2**10)


# ---------------------------------------------------------------------------- episodes
def episode_plan(seed: int, index: int) -> dict[str, Any]:
    """Policy, tilt [deg] and env seed of episode ``index`` (from ``SeedSequence``)."""
    ss = np.random.SeedSequence([int(seed), int(index)])
    rng = np.random.default_rng(ss)
    roll, pitch = rng.uniform(-TILT_LIMIT_DEG, TILT_LIMIT_DEG, 2).tolist()
    return {"index": int(index), "policy": POLICIES[index % len(POLICIES)],
            "roll_deg": float(roll), "pitch_deg": float(pitch),
            "env_seed": int(rng.integers(2**31)), "action_seed": int(rng.integers(2**31))}


def _finite_info(info: dict[str, Any]) -> bool:
    for value in info.values():
        if isinstance(value, (bool, np.bool_)):
            continue
        if isinstance(value, (int, float, np.number)) and not math.isfinite(float(value)):
            return False
        if isinstance(value, np.ndarray) and value.dtype.kind == "f" \
                and not np.isfinite(value).all():
            return False
    return True


def _finite_obs(obs: Any) -> bool:
    if isinstance(obs, dict):
        return all(bool(np.isfinite(v).all()) for v in obs.values())
    return bool(np.isfinite(obs).all())


def run_episode(env: gym.Env, plan: dict[str, Any]) -> dict[str, Any]:
    """Run one episode of ``plan`` on ``env``; never raises (exceptions are recorded).

    Returns
    -------
    dict
        The plan plus ``steps``, ``wall_s``, ``exception`` (``"Type: message"`` or None),
        ``nonfinite``, ``sim_unstable``, ``tool_lost``, ``tool_slip_mm``, ``terminated``,
        ``truncated``, ``success``, ``paint_removed``, ``episode_return`` and
        ``warnings`` (the messages, as ``"Category: message"``).
    """
    rec: dict[str, Any] = {**plan, "steps": 0, "wall_s": 0.0, "exception": None,
                           "nonfinite": False, "sim_unstable": False, "tool_lost": False,
                           "tool_slip_mm": 0.0, "terminated": False, "truncated": False,
                           "success": False, "paint_removed": 0.0, "episode_return": 0.0,
                           "warnings": []}
    rng = np.random.default_rng(plan["action_seed"])
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # count every occurrence, not the first per place
        try:
            obs, info = env.reset(seed=plan["env_seed"], options={
                "roll_deg": plan["roll_deg"], "pitch_deg": plan["pitch_deg"]})
            nonfinite = not (_finite_obs(obs) and _finite_info(info))
            space = env.action_space
            shape = space.shape
            assert shape is not None  # a Box
            policy = None if plan["policy"] == "random" else make_policy(plan["policy"], env)
            total = 0.0
            while True:
                if policy is None:
                    action = rng.uniform(-1.0, 1.0, shape).astype(np.float32)
                else:
                    action = policy(obs, info)
                obs, reward, terminated, truncated, info = env.step(action)
                rec["steps"] += 1
                total += float(reward)
                nonfinite |= not (math.isfinite(float(reward)) and _finite_obs(obs)
                                  and _finite_info(info))
                if terminated or truncated:
                    break
            rec.update(nonfinite=bool(nonfinite), sim_unstable=bool(info["sim_unstable"]),
                       tool_lost=bool(info["tool_lost"]),
                       tool_slip_mm=float(info["tool_slip_mm"]),
                       terminated=bool(terminated), truncated=bool(truncated),
                       success=bool(info["is_success"]),
                       paint_removed=float(info["paint_removed"]),
                       episode_return=total if math.isfinite(total) else None)
        except Exception as exc:  # a soak counts failures; it must not stop at the first
            rec["exception"] = f"{type(exc).__name__}: {exc}"
            rec["traceback"] = traceback.format_exc(limit=8)
    rec["wall_s"] = time.perf_counter() - t0
    rec["warnings"] = [f"{w.category.__name__}: {w.message}" for w in caught]
    return rec


# ---------------------------------------------------------------------------- workers
_ENV: gym.Env | None = None
_MEMORY: dict[str, float] = {}


def _worker_init(env_id: str) -> None:
    global _ENV
    _ENV = gym.make(env_id)
    _MEMORY.clear()
    _MEMORY["rss_start_mb"] = rss_mb()


def _worker_run(task: tuple[str, dict[str, Any]]) -> dict[str, Any]:
    """Run one episode in this process's env (rebuilt after an exception)."""
    global _ENV
    env_id, plan = task
    if _ENV is None:
        _worker_init(env_id)
    assert _ENV is not None
    rec = run_episode(_ENV, plan)
    if rec["exception"] is not None:  # the env may be in any state: start afresh
        _ENV.close()
        _ENV = gym.make(env_id)
    now = rss_mb()
    _MEMORY.setdefault("rss_after_first_mb", now)
    _MEMORY["rss_end_mb"] = now
    rec["pid"] = os.getpid()
    rec["memory"] = dict(_MEMORY)
    return rec


def _run_all(env_id: str, plans: list[dict[str, Any]], workers: int
             ) -> Iterator[dict[str, Any]]:
    tasks = [(env_id, p) for p in plans]
    if workers == 1:
        _worker_init(env_id)
        try:
            for task in tasks:
                yield _worker_run(task)
        finally:
            if _ENV is not None:
                _ENV.close()
        return
    # spawn: a clean interpreter per worker (no forked MuJoCo or GL state)
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=_worker_init, initargs=(env_id,)) as pool:
        yield from pool.imap_unordered(_worker_run, tasks, chunksize=1)


# ---------------------------------------------------------------------------- summary
_COUNTS = ("exceptions", "nonfinite", "sim_unstable", "tool_lost", "warnings", "success")


def summarize(records: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per policy and ``"total"``: episodes, the counts, steps, episode time, steps/s."""
    out: dict[str, dict[str, Any]] = {}
    for name in (*POLICIES, "total"):
        rs = [r for r in records if name == "total" or r["policy"] == name]
        steps = sum(r["steps"] for r in rs)
        wall = sum(r["wall_s"] for r in rs)
        out[name] = {
            "episodes": len(rs),
            "exceptions": sum(r["exception"] is not None for r in rs),
            "nonfinite": sum(bool(r["nonfinite"]) for r in rs),
            "sim_unstable": sum(bool(r["sim_unstable"]) for r in rs),
            "tool_lost": sum(bool(r["tool_lost"]) for r in rs),
            "warnings": sum(len(r["warnings"]) for r in rs),
            "success": sum(bool(r["success"]) for r in rs),
            "steps": steps,
            "episode_time_s": wall,
            "steps_per_s": steps / wall if wall > 0 else 0.0,
            "max_tool_slip_mm": max((r["tool_slip_mm"] for r in rs), default=0.0),
        }
    return out


def memory_summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """RSS of every process that ran episodes [MiB], and the largest growths."""
    last: dict[int, dict[str, float]] = {}
    for r in records:  # records of one process arrive in the order it ran them
        last[r["pid"]] = r["memory"]
    procs = []
    for pid, m in sorted(last.items()):
        procs.append({"pid": pid, **m,
                      "growth_mb": m["rss_end_mb"] - m["rss_start_mb"],
                      "growth_after_first_mb": m["rss_end_mb"] - m["rss_after_first_mb"]})
    return {
        "processes": procs,
        "max_growth_mb": max((p["growth_mb"] for p in procs), default=0.0),
        "max_growth_after_first_mb": max((p["growth_after_first_mb"] for p in procs),
                                         default=0.0),
    }


def warning_kinds(records: list[dict[str, Any]]) -> dict[str, int]:
    """Distinct warning messages and their counts (the most frequent first)."""
    counts: dict[str, int] = {}
    for r in records:
        for w in r["warnings"]:
            counts[w] = counts.get(w, 0) + 1
    top = sorted(counts.items(), key=lambda kv: -kv[1])[:MAX_WARNING_KINDS]
    return dict(top)


def format_table(summary: dict[str, dict[str, Any]], memory: dict[str, Any]) -> str:
    """Markdown table of the counts per policy, then the memory line."""
    head = ("| policy | episodes | exceptions | non-finite | sim_unstable | tool_lost | "
            "warnings | success | steps | steps/s |")
    lines = [head, "|" + "---|" * 10]
    for name, s in summary.items():
        lines.append(f"| {name} | {s['episodes']} | {s['exceptions']} | {s['nonfinite']} | "
                     f"{s['sim_unstable']} | {s['tool_lost']} | {s['warnings']} | "
                     f"{s['success']} | {s['steps']} | {s['steps_per_s']:.0f} |")
    lines.append("")
    lines.append(f"RSS growth per process: {memory['max_growth_mb']:.1f} MiB over the run "
                 f"({memory['max_growth_after_first_mb']:.1f} MiB after the first episode), "
                 f"{len(memory['processes'])} process(es)")
    return "\n".join(lines)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is out of range; allowed: >= 1")
    return value


def _jsonable(value: Any) -> Any:
    """``value`` with non-finite floats as None (strict JSON)."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="soak.py", description=__doc__.split("\n\n")[0],
        epilog="\n\n".join(__doc__.split("\n\n")[1:]),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", required=True, type=_positive_int,
                    help="number of episodes, cycling random, nominal, oracle")
    ap.add_argument("--out", required=True, type=Path,
                    help="output directory (results.json is written there)")
    ap.add_argument("--seed", type=int, default=0,
                    help="master seed of the tilts, env seeds and random actions (default 0)")
    ap.add_argument("--workers", type=_positive_int, default=1,
                    help="processes running episodes (default 1: in this process)")
    ap.add_argument("--env-id", default=ENV_ID, help=f"env id (default {ENV_ID})")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args))


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`main`, with ``args.out`` locked (one writer at a time)."""

    plans = [episode_plan(args.seed, i) for i in range(args.episodes)]
    rss_main_start = rss_mb()
    t0 = time.perf_counter()
    records: list[dict[str, Any]] = []
    with tqdm(total=len(plans), desc="soak", unit="ep", disable=args.no_progress) as bar:
        for rec in _run_all(args.env_id, plans, args.workers):
            records.append(rec)
            bar.update(1)
            bar.set_postfix(exc=sum(r["exception"] is not None for r in records),
                            lost=sum(r["tool_lost"] for r in records),
                            unstable=sum(r["sim_unstable"] for r in records))
    wall = time.perf_counter() - t0
    records.sort(key=lambda r: r["index"])
    summary = summarize(records)
    memory = memory_summary(records)
    memory["main_rss_start_mb"] = rss_main_start
    memory["main_rss_end_mb"] = rss_mb()
    results = {
        "version": RESULTS_VERSION,
        "env_id": args.env_id,
        "episodes": args.episodes,
        "seed": args.seed,
        "workers": args.workers,
        "tilt_range_deg": {"roll": [-TILT_LIMIT_DEG, TILT_LIMIT_DEG],
                           "pitch": [-TILT_LIMIT_DEG, TILT_LIMIT_DEG]},
        "wall_time_s": wall,
        "steps_per_s_wall": summary["total"]["steps"] / wall if wall > 0 else 0.0,
        "summary": summary,
        "memory": memory,
        "warning_kinds": warning_kinds(records),
        "python": sys.version.split()[0],
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "records": records,
    }
    atomic_write_json(args.out / "results.json", _jsonable(results), allow_nan=False)
    print(format_table(summary, memory))
    print(f"wall time {wall:.1f} s, {results['steps_per_s_wall']:.0f} steps/s overall "
          f"({args.workers} worker(s)); wrote {args.out / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
