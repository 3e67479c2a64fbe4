"""Subcommands with kinds of their own (``asm-envs bench sim``, ``asm-envs rl train``).

A nested subcommand's module holds ``KINDS`` (kind -> the module under ``asm_envs.cli``
that parses and runs it, with the same ``add_arguments`` / ``run`` / optional
``needed_extras`` contract as a subcommand) and delegates to the three functions below.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Iterable, Mapping
from types import ModuleType

__all__ = ["add_kinds", "kind_extras", "run_kind"]


def _kind_module(kinds: Mapping[str, str], kind: str) -> ModuleType:
    return importlib.import_module(f"asm_envs.cli.{kinds[kind]}")


def add_kinds(parser: argparse.ArgumentParser, kinds: Mapping[str, str], *,
              title: str = "kinds") -> None:
    """One sub-parser per kind, its help the first line of the kind module's docstring
    and its epilog the rest, with the module's options."""
    subs = parser.add_subparsers(dest="kind", metavar="KIND", required=True, title=title)
    for kind in kinds:
        module = _kind_module(kinds, kind)
        head, _, rest = (module.__doc__ or "").strip().partition("\n\n")
        p = subs.add_parser(kind, help=" ".join(head.split()), description=head,
                            epilog=rest, formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)


def kind_extras(args: argparse.Namespace, kinds: Mapping[str, str],
                default: Iterable[str] = ()) -> tuple[str, ...]:
    """The chosen kind's extras: its module's ``needed_extras(args)``, else ``default``."""
    hook = getattr(_kind_module(kinds, args.kind), "needed_extras", None)
    return tuple(default) if hook is None else tuple(hook(args))


def _kind_parser(parser: argparse.ArgumentParser, kind: str) -> argparse.ArgumentParser:
    for action in parser._actions:  # noqa: SLF001 - argparse keeps the sub-parsers only there
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            return action.choices[kind]
    raise ValueError(f"{parser.prog} has no kinds")


def run_kind(args: argparse.Namespace, parser: argparse.ArgumentParser,
             kinds: Mapping[str, str]) -> int:
    """Run the chosen kind with its own parser (so its usage errors name ``... KIND``)."""
    return int(_kind_module(kinds, args.kind).run(args, _kind_parser(parser, args.kind)) or 0)
