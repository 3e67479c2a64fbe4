"""What the feedback-model subcommands share: the command line they record, the family ids.

:func:`command_line` is the line a results file records (``metadata.command``): the
subcommand and every option whose value differs from its default, whichever way it was
called (the console script, ``python -m asm_envs`` or :func:`asm_envs.cli.main` in a
test), so that running it again redoes the run. :func:`family_choices` lists the
registered feedback-model families for ``--help`` and argparse's ``choices`` when
``feedback_models`` can be imported, and None without torch, so that the missing
``models`` extra is reported by the extras check, not by a traceback.
"""

from __future__ import annotations

import argparse
import shlex
from typing import Any

__all__ = ["command_line", "family_choices", "tunable_choices"]


def _words(value: Any) -> list[str]:
    if isinstance(value, list | tuple):
        return [str(v) for v in value]
    return [str(value)]


def command_line(parser: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """``parser.prog`` and the options of ``args`` that are not their defaults, shell-quoted.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser (``prog`` ``asm-envs NAME``).
    args : argparse.Namespace
        What it parsed.

    Returns
    -------
    str
        E.g. ``asm-envs benchmark --out /tmp/b --quick --families pmnn_100 ffnn``: options
        in the order the parser declares them, each with its first long spelling.
    """
    words = parser.prog.split()
    for action in parser._actions:  # noqa: SLF001 - argparse has no public list of them
        if isinstance(action, argparse._HelpAction | argparse._VersionAction):  # noqa: SLF001
            continue
        if not hasattr(args, action.dest):
            continue
        value = getattr(args, action.dest)
        if not action.option_strings:  # a positional: always given
            words += _words(value)
            continue
        if value == action.default and not action.required:
            continue
        flag = next((o for o in action.option_strings if o.startswith("--")),
                    action.option_strings[0])
        if action.nargs == 0:  # store_true / store_false / store_const
            words.append(flag)
        else:
            words += [flag, *_words(value)]
    return shlex.join(words)


def family_choices() -> tuple[str, ...] | None:
    """The registered feedback-model family ids, or None if ``feedback_models`` (torch) is
    not installed."""
    try:
        from feedback_models.registry import family_ids
    except ImportError:
        return None
    return tuple(family_ids())


def tunable_choices() -> tuple[tuple[str, ...], str] | None:
    """The tunable family ids and their search spaces' description (for ``--help``), or
    None if ``feedback_models`` (torch) is not installed."""
    try:
        from feedback_models.tune import describe_spaces, tunable_families
    except ImportError:
        return None
    return tunable_families(), describe_spaces()
