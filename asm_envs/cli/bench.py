"""Speed benchmarks: DMP, simulator, env and parallel scaling.

Each kind is its own subcommand with its own options, results under its --out:

  asm-envs bench dmp --out runs/bench/dmp            DMP rollouts against movement_primitives
  asm-envs bench sim --out runs/bench/sim            simulator real-time factor and its bound
  asm-envs bench sim-cost --out runs/study/sim_cost  where the simulator's time goes
  asm-envs bench env --out runs/bench/env            env steps/s, against Gymnasium's Pusher-v5
  asm-envs bench parallel --out runs/bench/parallel  the job backends' scaling
  asm-envs bench profile --out runs/bench/profile    where one env step's time goes

`make bench` runs the first four.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable

from asm_envs.cli.nested import add_kinds, kind_extras, run_kind

#: ``asm-envs bench KIND`` -> the module (under ``asm_envs.cli``) that parses and runs it.
KINDS: dict[str, str] = {
    "dmp": "bench_dmp",
    "sim": "bench_sim",
    "sim-cost": "bench_sim_cost",
    "env": "bench_env",
    "parallel": "bench_parallel",
    "profile": "bench_profile",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """One sub-subcommand per kind, each with its module's options."""
    add_kinds(parser, KINDS, title="benchmarks")


def needed_extras(args: argparse.Namespace) -> Iterable[str]:
    """The extras of the chosen kind (its module's ``needed_extras``, else none)."""
    return kind_extras(args, KINDS, ())


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the chosen kind, with its own parser for its usage errors."""
    return run_kind(args, parser, KINDS)
