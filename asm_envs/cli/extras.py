"""Which optional extras a subcommand needs, checked before it does any work.

A subcommand's extras are its registry row's (:mod:`asm_envs.cli.registry`), plus
``dist`` when it is asked for ``--backend ray``. Each extra is checked by whether the
modules that define it can be found (``importlib.util.find_spec``: nothing is imported),
so a missing one stops the run at once, exit status 1, with the ``pip install`` line that
fixes it.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Iterable

__all__ = ["EXTRA_MODULES", "MissingExtraError", "missing_extras", "require_extras"]

#: The modules each extra of ``pyproject.toml`` provides that a subcommand imports.
EXTRA_MODULES: dict[str, tuple[str, ...]] = {
    "models": ("torch",),
    "rl": ("stable_baselines3", "torch", "cma", "rliable", "yaml"),
    "dist": ("ray", "optuna"),
    "viz": ("matplotlib",),
    "calibration": ("cma",),
    "bench": ("movement_primitives", "pytransform3d"),
    "data": ("minari",),
}


class MissingExtraError(RuntimeError):
    """An optional extra a subcommand needs is not installed.

    Parameters
    ----------
    command : str
        The subcommand, e.g. ``"benchmark"``.
    missing : dict
        Extra -> the modules of it that are missing.
    """

    def __init__(self, command: str, missing: dict[str, list[str]]) -> None:
        self.command = command
        self.missing = missing
        names = ",".join(missing)
        mods = ", ".join(m for ms in missing.values() for m in ms)
        super().__init__(f"asm-envs {command} needs the {names} extra ({mods} not found); "
                         f'install it with: pip install "asm-envs[{names}]"')


def missing_extras(extras: Iterable[str]) -> dict[str, list[str]]:
    """The extras of ``extras`` with modules that cannot be found, with those modules."""
    out: dict[str, list[str]] = {}
    for extra in extras:
        if extra not in EXTRA_MODULES:
            raise KeyError(f"unknown extra {extra!r}; known: {sorted(EXTRA_MODULES)}")
        gone = [m for m in EXTRA_MODULES[extra] if importlib.util.find_spec(m) is None]
        if gone:
            out[extra] = gone
    return out


def require_extras(command: str, extras: Iterable[str]) -> None:
    """Raise :class:`MissingExtraError` if any of ``extras`` is not installed."""
    missing = missing_extras(extras)
    if missing:
        raise MissingExtraError(command, missing)
