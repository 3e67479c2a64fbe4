"""Where one env step's time goes: cProfile per function, per env step.

Profiles the env.step calls of zero-action episodes (resets outside the profile) and
divides each function's own and cumulative time and its calls by the env steps; also
times the same episodes without the profiler, whose per-call cost inflates small calls.
Writes DIR/results.json and DIR/table.md (Markdown, the table of docs/speed_profile.md).

Example:
  asm-envs bench profile --out runs/bench/profile
"""

from __future__ import annotations

import argparse
from pathlib import Path

#: The default id, as asm_envs.studies.step_profile's (a test holds the two equal).
DEFAULT_ENV_ID = "asm_envs/TiltBoardScrapingPrim3-v2"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs bench profile``."""
    parser.add_argument("--out", type=Path, default=Path("runs/bench/profile"),
                        help="output directory (default runs/bench/profile)")
    parser.add_argument("--env-id", default=DEFAULT_ENV_ID,
                        help=f"env id (default {DEFAULT_ENV_ID}: the scrape)")
    parser.add_argument("--roll-deg", type=float, default=10.0,
                        help="board roll [deg] (default 10)")
    parser.add_argument("--episodes", type=int, default=3,
                        help="profiled episodes, after one warm-up (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="first episode's seed (default 0)")
    parser.add_argument("--top", type=int, default=25, help="table rows (default 25)")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Profile, write, print."""
    if args.episodes < 1 or args.top < 1:
        parser.error("--episodes and --top must be >= 1")
    if not -20.0 <= args.roll_deg <= 20.0:
        parser.error(f"--roll-deg={args.roll_deg} is out of range; allowed: [-20, 20]")
    from asm_envs.studies.step_profile import (
        format_profile_table,
        profile_env_steps,
        write_profile,
    )

    result = profile_env_steps(args.env_id, roll_deg=args.roll_deg, episodes=args.episodes,
                               seed=args.seed, top=args.top)
    write_profile(args.out, result)
    print(format_profile_table(result))
    print(f"wrote {args.out / 'results.json'} and {args.out / 'table.md'}")
    return 0
