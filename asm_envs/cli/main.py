"""``asm-envs``: the parser of every subcommand and the dispatch to its ``run``.

Exit statuses, the same for every subcommand:

* 0: done.
* 1: the run failed in a way the message explains: a missing optional extra (checked
  before any work), a file that cannot be trusted, a parameter out of range, failed jobs.
* 2: the run did not start: a usage error (argparse's message: an unknown option, a bad
  value), or an output directory another process holds (the message names the process;
  ``asm_envs.output_lock.run_locked``, which the writing subcommands run under, returns 2
  for it too).
* 130: interrupted (Ctrl-C). Steps that write their work piece by piece (dataset
  collection, the benchmarks' job stores) resume where they stopped when the same command
  is run again.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from types import ModuleType

from asm_envs import __version__
from asm_envs.cli.extras import MissingExtraError, require_extras
from asm_envs.cli.registry import Subcommand, all_subcommands, get_subcommand
from asm_envs.errors import AsmEnvsError, OutputLockedError

__all__ = ["main", "subcommand_parser", "top_parser"]

PROG = "asm-envs"


def _module(sub: Subcommand) -> ModuleType:
    return importlib.import_module(sub.import_path)


def _epilog(module: ModuleType) -> str:
    """A subcommand module's docstring after its first paragraph (its ``--help`` epilog)."""
    return (module.__doc__ or "").strip().partition("\n\n")[2].strip()


def top_parser() -> argparse.ArgumentParser:
    """The ``asm-envs`` parser: ``--version`` and the subcommands with their one-line help.

    It imports no subcommand module: the listing comes from the registry's rows.
    """
    top = argparse.ArgumentParser(
        prog=PROG,
        description="Tilted-board scraping with learned tactile feedback (Sutanto et al., "
                    "ICRA 2018): the pipeline, its studies and benchmarks as one command.",
        epilog="Run `asm-envs COMMAND --help` for a subcommand's options. Exit status: 0 "
               "done, 1 failed (the message says why), 2 not started (a usage error, or "
               "an output directory another run holds), 130 interrupted (rerun the same "
               "command to resume).")
    top.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subs = top.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for sub in all_subcommands():
        subs.add_parser(sub.name, help=sub.help, add_help=False)
    return top


def subcommand_parser(sub: Subcommand) -> tuple[ModuleType, argparse.ArgumentParser]:
    """``sub``'s module and its parser (``prog`` ``asm-envs NAME``), options declared."""
    module = _module(sub)
    parser = argparse.ArgumentParser(prog=f"{PROG} {sub.name}", description=sub.help,
                                     epilog=_epilog(module),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    module.add_arguments(parser)
    return module, parser


def _needed_extras(sub: Subcommand, module: ModuleType, args: argparse.Namespace) -> list[str]:
    """The registry's extras, or the module's ``needed_extras(args)``, plus ``dist`` for
    ``--backend ray``."""
    hook = getattr(module, "needed_extras", None)
    extras = list(hook(args) if hook is not None else sub.extras)
    if getattr(args, "backend", None) == "ray" and "dist" not in extras:
        extras.append("dist")
    return extras


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``asm-envs`` with ``argv`` (default ``sys.argv[1:]``); the exit status.

    Usage errors raise ``SystemExit(2)`` from argparse, as ``--help`` and ``--version``
    raise ``SystemExit(0)``; every other outcome is returned.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    names = {sub.name for sub in all_subcommands()}
    if not argv or argv[0] not in names:
        top = top_parser()
        top.parse_args(argv)  # --help, --version or an unknown command: exits
        top.print_help(sys.stderr)  # no command at all
        return 2
    sub = get_subcommand(argv[0])
    module, parser = subcommand_parser(sub)
    args = parser.parse_args(argv[1:])
    try:
        require_extras(sub.name, _needed_extras(sub, module, args))
        return int(module.run(args, parser) or 0)
    except MissingExtraError as exc:
        print(f"{PROG} {sub.name}: error: {exc}", file=sys.stderr)
        return 1
    except OutputLockedError as exc:  # raised outside run_locked: the same status as in it
        print(f"{PROG} {sub.name}: error: {exc}", file=sys.stderr)
        return 2
    except AsmEnvsError as exc:  # untrusted file, parameter out of range
        print(f"{PROG} {sub.name}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"\n{PROG} {sub.name}: interrupted; what was written is kept, and where the "
              "step is resumable the same command continues from there", file=sys.stderr)
        return 130
