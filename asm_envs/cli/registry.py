"""The one list of ``asm-envs`` subcommands: name, module, extras.

A subcommand is a row of :data:`SUBCOMMANDS` and a module of this folder with a docstring
(its first line is the row's ``help``, which ``asm-envs --help`` lists; the rest is the
subcommand's ``--help`` epilog) and two functions::

    def add_arguments(parser: argparse.ArgumentParser) -> None: ...
    def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int: ...

``add_arguments`` declares the options and imports nothing heavy, so that ``asm-envs
--help`` stays fast and works without the optional extras. ``run`` imports the logic it
calls (from the floors below, or from ``feedback_models`` and ``baselines``), calls it
and returns the exit status. An optional ``needed_extras(args)`` replaces the row's
extras when they depend on the options. ``asm-envs --help`` imports no subcommand
module; ``asm-envs NAME ...`` imports NAME's only. Registering a new subcommand is one row of
:data:`SUBCOMMANDS` (``docs/architecture.md``, "How to add...", "A subcommand"); a
plug-in outside the package calls :func:`register_subcommand` instead.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SUBCOMMANDS", "Subcommand", "all_subcommands", "get_subcommand",
           "register_subcommand"]


@dataclass(frozen=True)
class Subcommand:
    """One ``asm-envs`` subcommand.

    Attributes
    ----------
    name : str
        What the user types: ``asm-envs NAME ...``.
    module : str
        The module holding ``add_arguments`` and ``run``: a name under ``asm_envs.cli``
        (``"fit_skill"``), or a full dotted path (``"my_project.commands.hello"``).
    help : str
        One line for ``asm-envs --help``: the first line of the module's docstring.
    extras : tuple of str
        The ``pip install "asm-envs[EXTRA]"`` extras it cannot run without, checked
        (:mod:`asm_envs.cli.extras`) before any work starts.
    """

    name: str
    module: str
    help: str
    extras: tuple[str, ...] = ()

    @property
    def import_path(self) -> str:
        """The module's full dotted name."""
        return self.module if "." in self.module or self.module == "__main__" \
            else f"asm_envs.cli.{self.module}"


#: Every subcommand, in the order ``asm-envs --help`` lists them (the pipeline's order).
SUBCOMMANDS: tuple[Subcommand, ...] = (
    Subcommand("demo", "pipeline",
               "The paper's whole pipeline, end to end, in simulation (what make demo runs).",
               ("models", "viz")),
    Subcommand("collect", "collect",
               "Collect the corrected demonstrations (dS, p, u, C_target) of the paper's step 3."),
    Subcommand("fit-skill", "fit_skill",
               "Fit the default skill: nominal demos, per-primitive DMPs, expected sensor traces."),
    Subcommand("calibrate", "calibrate",
               "Compare the simulated touch with the authors' real robot trials: tables, figure.",
               ("viz",)),
    Subcommand("fit-tactile", "fit_tactile",
               "Fit the tactile model's knobs to the real trials' statistics (CMA-ES).",
               ("calibration",)),
    Subcommand("ablate", "ablate",
               "Ablate the mechanisms behind the simulated tactile pattern at both tilt signs.",
               ("viz",)),
    Subcommand("benchmark", "benchmark",
               "The paper's leave-one-demo-out NMSE benchmark of the feedback-model families.",
               ("models",)),
    Subcommand("tune", "tune",
               "Hyperparameter search of a feedback-model family with Ray Tune.",
               ("models", "dist")),
    Subcommand("train-policy", "train_policy",
               "Train a feedback model on a dataset and save it as a policy bundle.",
               ("models",)),
    Subcommand("closed-loop", "closed_loop",
               "Closed-loop evaluation of a policy over tilts and seeds, with figures.",
               ("models",)),
    Subcommand("sim-to-real", "sim_to_real",
               "Score simulation-trained feedback models on the authors' real trials.",
               ("models", "viz")),
    Subcommand("rl", "rl",
               "RL baselines: the benchmark over methods and seeds, a single run, or a "
               "settings selection.",
               ("rl",)),
    Subcommand("distillation", "distillation",
               "How much of PI2's gain each distillation option keeps in the PMNN.",
               ("rl",)),
    Subcommand("bench", "bench",
               "Speed benchmarks: DMP, simulator, env and parallel scaling."),
    Subcommand("soak", "soak",
               "Soak test: many seeded episodes at random tilts, counting what went wrong."),
    Subcommand("drift", "drift",
               "Measure how far results drift across CPUs and math libraries.",
               ("viz",)),
    Subcommand("dmp-demo", "dmp_demo",
               "Position and quaternion DMPs on a demo trajectory, with a figure.",
               ("viz",)),
)


#: Subcommands registered at run time (:func:`register_subcommand`), after the built-ins.
_REGISTERED: list[Subcommand] = []


def register_subcommand(sub: Subcommand) -> None:
    """Add ``sub`` to the command (a plug-in's row; a built-in one is a row of
    :data:`SUBCOMMANDS`). ValueError if its name is taken."""
    if any(s.name == sub.name for s in all_subcommands()):
        raise ValueError(f"subcommand {sub.name!r} is already registered")
    _REGISTERED.append(sub)


def all_subcommands() -> tuple[Subcommand, ...]:
    """The built-in subcommands, then the registered ones."""
    return SUBCOMMANDS + tuple(_REGISTERED)


def get_subcommand(name: str) -> Subcommand:
    """The row named ``name``; KeyError (listing the names) if there is none."""
    for sub in all_subcommands():
        if sub.name == name:
            return sub
    raise KeyError(f"no subcommand {name!r}; choose one of "
                   f"{[s.name for s in all_subcommands()]}")
