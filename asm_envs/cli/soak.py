"""Soak test: many seeded episodes at random tilts, counting what went wrong.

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

    asm-envs soak --episodes 1000 --out runs/soak --seed 0 --workers 2
"""

from __future__ import annotations

import argparse
from pathlib import Path


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is out of range; allowed: >= 1")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs soak``."""
    ap = parser
    ap.add_argument("--episodes", required=True, type=_positive_int,
                    help="number of episodes, cycling random, nominal, oracle")
    ap.add_argument("--out", required=True, type=Path,
                    help="output directory (results.json is written there)")
    ap.add_argument("--seed", type=int, default=0,
                    help="master seed of the tilts, env seeds and random actions (default 0)")
    ap.add_argument("--workers", type=_positive_int, default=1,
                    help="processes running episodes (default 1: in this process)")
    # default None: asm_envs.studies.soak_plan.ENV_ID, resolved in run (the studies are
    # not imported to build the parser)
    ap.add_argument("--env-id", default=None,
                    help="env id (default asm_envs/TiltBoardScraping-v2)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Soak with ``--out`` locked (one writer at a time), then print the counts."""
    from asm_envs.output_lock import run_locked
    from asm_envs.studies.soak import format_wall_line, run_soak
    from asm_envs.studies.soak_plan import ENV_ID
    from asm_envs.studies.soak_summary import format_table

    env_id = ENV_ID if args.env_id is None else args.env_id

    def work() -> int:
        results = run_soak(args.out, episodes=args.episodes, seed=args.seed,
                           workers=args.workers, env_id=env_id,
                           progress=not args.no_progress)
        print(format_table(results["summary"], results["memory"]))
        print(format_wall_line(results, args.out))
        return 0

    return run_locked(args.out, work)
