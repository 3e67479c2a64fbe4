"""RL baselines: the benchmark over methods and seeds, a single run, or a settings selection.

Three sub-subcommands, each with its own options:

  asm-envs rl benchmark --preset smoke --out runs/rl_smoke     every method, every seed
  asm-envs rl train --method ppo --seed 0 --out runs/rl/ppo_s0  one run, resumable
  asm-envs rl select --grid G.yml --out runs/rl_select/M       settings on validation tilts

The work is in baselines (baselines.benchmark_run, baselines.single_run,
baselines.selection); see docs/baselines.md.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable

from asm_envs.cli.nested import add_kinds, kind_extras, run_kind

#: ``asm-envs rl KIND`` -> the module (under ``asm_envs.cli``) that parses and runs it.
KINDS: dict[str, str] = {
    "benchmark": "rl_benchmark",
    "train": "rl_train",
    "select": "rl_select",
}

#: The presets of ``baselines.config.PRESETS``, for the help texts (listing them from
#: there would import baselines and yaml; ``run`` checks against the real ones, and
#: tests/test_baselines_benchmark.py checks that the two agree).
PRESET_NAMES: tuple[str, ...] = ("smoke", "standard", "validation", "full")
#: The methods of ``baselines.registry.METHODS``, for the help texts (as above).
METHOD_NAMES: tuple[str, ...] = ("ppo", "sac", "ppo_prim3", "sac_prim3", "cmaes", "pi2",
                                 "pmnn", "ppo_pmnn", "residual_sac", "pi2_retrain")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """One sub-subcommand per kind, each with its module's options."""
    add_kinds(parser, KINDS, title="kinds")


def needed_extras(args: argparse.Namespace) -> Iterable[str]:
    """The extras of the chosen kind (its module's ``needed_extras``, else ("rl",))."""
    return kind_extras(args, KINDS, ("rl",))


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the chosen kind, with its own parser for its usage errors."""
    return run_kind(args, parser, KINDS)
