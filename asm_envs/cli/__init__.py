"""The ``asm-envs`` command: the top floor, which parses options and calls the floors below.

Each subcommand is a module of this folder (``fit_skill.py`` for ``asm-envs fit-skill``)
that declares its options and calls the logic, which lives in the package that owns it:
``asm_envs.studies`` (calibration, tactile fit, soak, drift, the speed benchmarks),
``feedback_models`` (benchmark, tuning, closed loop, sim-to-real, the pipeline) and
``baselines`` (the RL benchmark and runs). :data:`registry.SUBCOMMANDS` lists them.
This room is the top floor of the whole project: it may import ``feedback_models`` and
``baselines``, and nothing imports it but ``asm_envs.__main__``.
"""

from asm_envs.cli.main import main, subcommand_parser, top_parser

__all__ = ["main", "subcommand_parser", "top_parser"]
